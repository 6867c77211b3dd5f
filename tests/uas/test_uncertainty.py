"""Honest uncertainty: random error that adapts to the wind, systematic error from the
descriptor's standard errors, their averages; the translation flag; the attitude trim."""

from __future__ import annotations

import numpy as np
import pytest

import windval
from windval import contract
from windval.config.aircraft import Quantity, TiltCalibration, load_aircraft
from windval.errors import DataError
from windval.simulate.linear import FlightPlan, power_law_wind, simulate_flight
from windval.uas.drbwindpro import drbwindpro, wind_process_noise
from windval.uas.kalman import ObserverNoise, estimation_system, kalman_filter
from windval.uas.models import augmented_model, linear_model, steady_tilt_gains
from windval.uas.result import QC_FLAGS
from windval.uas.uncertainty import (
    DEFAULT_EXCLUDE,
    average_uncertainty,
    error_model,
    heading_noise_covariance,
    smoother_error_covariance,
)
from windval.uas.wind import estimate_wind


@pytest.fixture(scope="module")
def solo():
    return load_aircraft("3dr-solo-2018")


@pytest.mark.parametrize(("q_true", "period"), [(0.0, 2), (0.05, 1), (0.05, 2)])
def test_error_model_predicts_the_actual_error_of_a_mistuned_filter(solo, q_true, period):
    """Truth: the filter's own discrete model driven by a random-walk wind of intensity
    q_true (not the filter's q_W), simulated here sample by sample."""
    noise = ObserverNoise.from_aircraft(solo)
    aug = augmented_model(linear_model(solo, 0.0), "reduced")
    qw = wind_process_noise(solo, noise, 0.1, None, None, None)
    sysd = estimation_system(aug, noise, qw).discretize(0.1)
    zero = ObserverNoise(
        noise.measurement_sigma, dict.fromkeys(("position", "attitude", "velocity", "rates"), 0.0)
    )
    q_unit = estimation_system(aug, zero, 1.0).discretize(0.1).Q
    rng = np.random.default_rng(0)
    n = 20000
    chol = np.linalg.cholesky(q_unit * q_true + 1e-14 * np.eye(12))
    r_sd = np.sqrt(np.diag(sysd.R))
    x, xs, zs = np.zeros(12), np.zeros((n, 12)), np.zeros((n, 9))
    for k in range(n):
        xs[k] = x
        zs[k] = sysd.H @ x + r_sd * rng.standard_normal(9)
        if k % period:
            zs[k, 3:6] = np.nan
        x = sysd.F @ x + chol @ rng.standard_normal(12)
    est = kalman_filter(sysd, zs, x0=xs[0])
    em = error_model(sysd, aug, noise, period, lag=12)
    for axis, i in (("x", 9), ("y", 10)):
        err = est.x[500:, i] - xs[500:, i]
        phase = np.arange(n)[500:] % period
        predicted = em.wind_r[axis][phase] + q_true * em.wind_u[axis][phase]
        assert np.var(err) == pytest.approx(predicted.mean(), rel=0.1)
        # and the structure function of the estimate that measures q
        lag = em.lag
        w = est.x[500:, i]
        d2 = np.mean((w[lag:] - w[:-lag]) ** 2)
        assert d2 == pytest.approx(em.structure_r[axis] + q_true * em.structure_u[axis], rel=0.1)


def _coverage(sim, est, skip=600):
    out = {}
    for comp, truth, value, se in (
        ("east", sim.wind_east, est.eastward_wind, est.eastward_wind_standard_error),
        ("north", sim.wind_north, est.northward_wind, est.northward_wind_standard_error),
    ):
        err = np.abs(value[skip:] - truth[skip:])
        out[comp] = (np.mean(err < se[skip:]), np.mean(err < 2 * se[skip:]), np.median(se[skip:]))
    return out


def _run(solo, sim):
    return drbwindpro(
        solo, sim.time, sim.roll, sim.pitch, sim.yaw, sim.p, sim.q, sim.r,
        sim.vn, sim.ve, sim.vd, d_roll=sim.d_roll, d_pitch=sim.d_pitch, throttle=sim.throttle,
    )  # fmt: skip


def test_random_error_is_honest_from_calm_air_to_strong_gusts(solo):
    calm = simulate_flight(solo, FlightPlan(hover_time=600.0), seed=11, turbulence=False)
    gusty = simulate_flight(
        solo,
        FlightPlan(hover_time=600.0),
        seed=11,
        wind=lambda h: power_law_wind(h, speed_ref=6.0),
    )
    c_cal, c_gus = _coverage(calm, _run(solo, calm)), _coverage(gusty, _run(solo, gusty))
    for cov in (c_cal, c_gus):
        for one, two, _ in cov.values():
            assert 0.58 <= one <= 0.78
            assert two >= 0.9
    # the error adapts: gusts triple the reported random error
    assert c_gus["east"][2] > 3 * c_cal["east"][2]


def test_systematic_error_is_the_parameter_uncertainty_of_the_steady_gain(solo):
    trimmed = solo.model_copy(deep=True)
    trimmed.conventions.attitude_trim["theta"] = Quantity(value=0.0, se=0.5, units="deg")
    trimmed.conventions.attitude_trim["phi"] = Quantity(value=0.0, se=0.5, units="deg")
    m = linear_model(solo, 0.0)
    g = steady_tilt_gains(m)
    n, psi = 600, np.radians(30.0)
    theta, phi = -0.1, 0.05  # steady tilts: wind x = k_x theta, y = k_y phi
    one = np.ones(n)
    est = drbwindpro(
        trimmed, np.arange(n) * 0.1, phi * one, theta * one, psi * one, 0 * one, 0 * one,
        0 * one, 0 * one, 0 * one, 0 * one,
        d_roll=-m.parameters["L_phi"] * phi / m.parameters["L_delta"] * one,
        d_pitch=-m.parameters["M_theta"] * theta / m.parameters["M_delta"] * one,
    )  # fmt: skip
    assert est.systematic_sources == ("k_x@0", "k_y@0", "theta_trim", "phi_trim", "psi_bias")
    se = m.standard_errors
    kx_se = abs(g.k_x) * np.hypot(
        se["X_theta"] / m.parameters["X_theta"], se["X_u"] / m.parameters["X_u"]
    )
    comps = est.systematic_components[-1]
    c, s = np.cos(psi), np.sin(psi)
    # k_x contributes theta * SE(k_x) along x (north = cos psi, east = sin psi)
    assert comps[0, 0] == pytest.approx(c * theta * kx_se, rel=1e-3)
    assert comps[0, 1] == pytest.approx(s * theta * kx_se, rel=1e-3)
    # the trim contributes k * SE(trim), here along x and y
    assert np.hypot(*comps[2]) == pytest.approx(abs(g.k_x) * np.radians(0.5), rel=1e-6)
    assert np.hypot(*comps[3]) == pytest.approx(abs(g.k_y) * np.radians(0.5), rel=1e-6)
    # a 2-deg heading bias turns the wind: (-east, north) * 2 deg, by hand from the estimate
    wn, we = est.northward_wind[-1], est.eastward_wind[-1]
    assert comps[4, 0] == pytest.approx(-we * np.radians(2.0), rel=1e-9)
    assert comps[4, 1] == pytest.approx(wn * np.radians(2.0), rel=1e-9)
    total_n = np.sqrt(np.sum(comps[:, 0] ** 2))
    assert est.northward_wind_systematic_error[-1] == pytest.approx(total_n)


def test_average_uncertainty_separates_random_and_systematic(solo, tmp_path):
    from windval.simulate import write_dataflash_log

    sim = simulate_flight(solo, FlightPlan(hover_time=360.0), seed=4)
    ds = windval.open_dataset(write_dataflash_log(sim, tmp_path / "hover.bin"))
    w = estimate_wind(ds)
    assert w["eastward_wind_systematic_component"].dims == ("wind_error_source", "time")
    means = average_uncertainty(w, 60.0)
    assert means.sizes["time"] == 6
    for base in ("eastward_wind", "wind_speed"):
        np.testing.assert_allclose(
            means[f"{base}_standard_error"],
            np.hypot(means[f"{base}_random_error"], means[f"{base}_systematic_error"]),
        )
    # a mean's random error is far below one sample's (after the filter's first minute);
    # its systematic error is not
    assert float(means.eastward_wind_random_error[1:].max()) < 0.5 * float(
        w.eastward_wind_standard_error.median()
    )
    assert float(means.wind_speed_systematic_error.min()) > 0.5 * float(
        w.wind_speed_systematic_error.median()
    )
    # the systematic error explains the published model's scale problem: the truth lies
    # within the total uncertainty of every 60-s mean
    truth = np.array(
        [np.mean(sim.wind_east[(sim.time >= a) & (sim.time < a + 60)]) for a in range(0, 360, 60)]
    )
    assert means.attrs["windval_average"].startswith("60-s vector means")
    err = np.abs(means.eastward_wind.values - truth)
    full = np.isfinite(err)  # windows mostly flagged (here: tilt beyond 30 deg) are NaN
    assert full.sum() >= 4
    assert np.all(err[full] < 2 * means.eastward_wind_standard_error.values[full])
    assert means["wind_speed_standard_error"].attrs["units"] == "m s-1"
    assert contract.validate(means) == []
    # samples on the ground sense no wind: 60-80 s marked not_airborne leave the second
    # window's mean to the airborne 80-120 s
    secs = (w.time.values - w.time.values[0]) / np.timedelta64(1, "s")
    grounded = w.copy()
    qc = grounded["qc_eastward_wind"].values.copy()
    qc[(secs >= 60) & (secs < 80)] |= QC_FLAGS["not_airborne"]
    grounded["qc_eastward_wind"].values = qc
    before = contract.qc_mask(w, "eastward_wind", list(DEFAULT_EXCLUDE)).values
    sel = (secs >= 80) & (secs < 120) & ~before
    got = average_uncertainty(grounded, 60.0).eastward_wind.values[1]
    assert got == pytest.approx(float(np.mean(w.eastward_wind.values[sel])), rel=1e-12)
    with pytest.raises(DataError, match="lacks"):
        average_uncertainty(estimate_wind(ds, method="steady"), 60.0)


def _autopilot_ground_speed(path):
    """pymavlink as the oracle: the autopilot's ground speed (GLOBAL_POSITION_INT vx, vy),
    whether it is airborne (armed, HEARTBEAT, and more than 1 m above home) at each
    message, on UTC from the SYSTEM_TIME of the same boot."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path))
    boot, last, rows, offsets, armed = 0, -1.0, [], {}, False
    kinds = ["GLOBAL_POSITION_INT", "SYSTEM_TIME", "HEARTBEAT"]
    while (msg := log.recv_match(type=kinds)) is not None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) != (1, 1):
            continue
        if msg.get_type() == "HEARTBEAT":
            armed = bool(msg.base_mode & 128)  # MAV_MODE_FLAG_SAFETY_ARMED
            continue
        t_boot = msg.time_boot_ms / 1000.0
        boot += t_boot < last - 5.0  # the autopilot rebooted (the 09-17 and quadplane logs)
        last = t_boot
        if msg.get_type() == "SYSTEM_TIME":
            if msg.time_unix_usec > 0:
                offsets.setdefault(boot, []).append(msg.time_unix_usec / 1e6 - t_boot)
        else:
            speed = np.hypot(msg.vx, msg.vy) / 100.0
            rows.append((boot, t_boot, speed, armed and msg.relative_alt > 1000))
    rows = [(t + np.median(offsets[b]), v, h) for b, t, v, h in rows if b in offsets]
    return np.array(rows).T


#: A tilt calibration for the tilt method (the one ``windval calibrate`` fits on the March
#: Crowe Solo data); the translation flag does not depend on it.
_TILT = TiltCalibration(
    curve="sqrt_tan", a={"value": 30.0, "units": "m s-1"}, b={"value": -4.1, "units": "m s-1"}
)


def test_translation_is_flagged_on_every_fast_sample_of_real_auto_missions(samples):
    aircraft = load_aircraft("3dr-solo-2018").model_copy(update={"tilt_calibration": _TILT})
    limit = aircraft.envelope.max_ground_speed_si()
    for name in (
        "copter-3.5.7_pixhawk_auto_2018-09-17.tlog",
        "copter-3.5.7_pixhawk_auto_2018-09-25.tlog",
        "quadplane-3.10dev_sitl_vtol_2018-08-08.tlog",
    ):
        path = samples / "uas/mavlink_tlog" / name
        ds = windval.open_dataset(path)
        force = name.startswith("quadplane")  # a VTOL: refused unless forced
        w = estimate_wind(ds, aircraft, method="all", force_vehicle=force)
        tilt = estimate_wind(ds, aircraft, method="tilt", force_vehicle=force)
        assert {"wind_speed_steady", "wind_speed_tilt"} <= set(w.data_vars), name
        speed = np.hypot(ds.velocity_north.values, ds.velocity_east.values)
        flagged = contract.qc_mask(w, "eastward_wind", ["translation"]).values.astype(bool)
        fast = speed > limit
        assert fast.sum() > 100, name
        assert np.all(flagged[fast]), name
        # the estimate there is mostly the aircraft's own ground velocity
        ratio = np.hypot(w.eastward_wind, w.northward_wind).values[fast] / speed[fast]
        assert np.nanmedian(ratio) > 0.5

        # every method, checked against the log's own ground speed read by pymavlink, at
        # the state sample nearest each GLOBAL_POSITION_INT message
        utc, gps_speed, airborne = _autopilot_ground_speed(path)
        t = ds["time"].values.astype("datetime64[ns]").astype(np.int64) * 1e-9
        inside = (utc >= t[0]) & (utc <= t[-1])
        k = np.clip(np.searchsorted(t, utc), 1, t.size - 1)
        k = np.where(np.abs(t[k - 1] - utc) < np.abs(t[k] - utc), k - 1, k)
        gps_fast = inside & (gps_speed > limit)
        assert gps_fast.sum() > 100, name
        for est, var in (
            (w, "wind_speed"),
            (w, "wind_speed_steady"),
            (w, "wind_speed_tilt"),
            (tilt, "wind_speed"),
        ):
            estimated = np.isfinite(est[var].values)[k]
            translation = contract.qc_mask(est, var, ["translation"]).values.astype(bool)[k]
            ground = contract.qc_mask(est, var, ["not_airborne"]).values.astype(bool)[k]
            checked = gps_fast & estimated
            assert checked.sum() > 100, (name, est.attrs["method"], var)
            # no airborne sample faster than the envelope leaves without the flag
            assert not (checked & ~ground & ~translation).any(), (name, est.attrs["method"], var)
            flying = checked & (airborne > 0)
            assert flying.sum() > 50, (name, var)
            assert not (flying & ~translation).any(), (name, var)
        assert "translation_unchecked" in tilt["qc_wind_speed"].attrs["flag_meanings"]


def test_a_hover_has_no_translation_flag(solo):
    sim = simulate_flight(solo, FlightPlan(hover_time=120.0), seed=2)
    est = _run(solo, sim)
    assert not est.flag("translation").any()
    assert QC_FLAGS["translation"] == 64


def test_attitude_trim_is_applied(solo):
    m = linear_model(solo, 0.0)
    g = steady_tilt_gains(m)
    n = 600
    one = np.ones(n)
    bias = np.radians(1.0)  # the level attitude reads 1 deg nose up
    args = (
        np.arange(n) * 0.1, 0 * one, bias * one, 0 * one, 0 * one, 0 * one, 0 * one,
        0 * one, 0 * one, 0 * one,
    )  # fmt: skip
    # the autopilot holds its own (biased) attitude on the command: the command reads 1 deg
    # too; without the trim the steady tilt reads as wind, k_x * bias
    plain = drbwindpro(solo, *args, d_roll=0 * one, d_pitch=bias * one)
    assert abs(plain.northward_wind[-1]) == pytest.approx(g.k_x * bias, rel=0.05)
    trimmed = solo.model_copy(deep=True)
    trimmed.conventions.attitude_trim["theta"] = Quantity(value=1.0, units="deg")
    fixed = drbwindpro(trimmed, *args, d_roll=0 * one, d_pitch=bias * one)
    assert abs(fixed.northward_wind[-1]) < 1e-3


def _brute_force_smoother_error(f, h, r, q_filter, q_true, avail, p0, p0_true):
    """Exact smoothed-error covariance from the joint Gaussian (no recursion at all).

    The RTS smoother is the conditional mean of the states given every measurement under
    the filter's model: ``x_hat = S_xz S_zz^-1 z`` with ``S`` the joint covariance of
    the stacked states and the available measurements that model implies.  The truth has
    the other process noise, so the error ``(L H - I) x + L v`` has the covariance
    ``(L H - I) S_xx_true (L H - I)' + L R L'``.
    """
    n_t, n = len(f), p0.shape[0]

    def state_cov(q, p_init):
        # x_k = Phi_k0 x_0 + sum_j Phi_k(j+1) w_j: the map from [x_0, w_0 .. w_{N-2}]
        t = np.zeros((n_t * n, n_t * n))
        for k in range(n_t):
            phi = np.eye(n)
            for j in range(k - 1, -1, -1):
                t[k * n : (k + 1) * n, (j + 1) * n : (j + 2) * n] = phi
                phi = phi @ f[j]
            t[k * n : (k + 1) * n, :n] = phi
        src = np.zeros((n_t * n, n_t * n))
        src[:n, :n] = p_init
        for j in range(n_t - 1):
            src[(j + 1) * n : (j + 2) * n, (j + 1) * n : (j + 2) * n] = q[j]
        return t @ src @ t.T

    rows = [(k, i) for k in range(n_t) for i in range(h[k].shape[0]) if avail[k, i]]
    big_h = np.zeros((len(rows), n_t * n))
    big_r = np.zeros((len(rows), len(rows)))
    for a, (k, i) in enumerate(rows):
        big_h[a, k * n : (k + 1) * n] = h[k][i]
        for b, (k2, i2) in enumerate(rows):
            if k2 == k:
                big_r[a, b] = r[k][i, i2]
    sxx = state_cov(q_filter, p0)
    gain = np.linalg.solve(big_h @ sxx @ big_h.T + big_r, big_h @ sxx).T
    m = gain @ big_h - np.eye(n_t * n)
    cov = m @ state_cov(q_true, p0_true) @ m.T + gain @ big_r @ gain.T
    return np.stack([cov[k * n : (k + 1) * n, k * n : (k + 1) * n] for k in range(n_t)])


def test_smoother_error_covariance_equals_the_joint_gaussian_of_a_time_varying_system():
    """Two models switching, a measurement missing on most samples, a mistuned filter
    (its wind noise 4x too small) and a wrong initial covariance: the recursion of
    windval must equal the brute-force covariance at every sample, ends included."""
    rng = np.random.default_rng(3)
    n_t, n = 36, 3
    models = []
    for _ in range(2):
        a = np.eye(n) + 0.1 * rng.standard_normal((n, n))
        a[2] = [0.0, 0.0, 1.0]  # a random-walk state, like the wind
        models.append(a)
    which = (np.arange(n_t) // 9) % 2
    f = np.stack([models[i] for i in which])
    h = np.stack([np.array([[1.0, 0.0, 0.0], [0.3, 1.0, 0.5]])] * n_t)
    r = np.stack([np.diag([0.2, 0.5])] * n_t)
    avail = np.ones((n_t, 2), bool)
    avail[np.arange(n_t) % 3 != 0, 1] = False  # "GPS" every third sample
    avail[20:24] = False  # a gap: prediction only
    base = np.diag([0.01, 0.02, 0.0])
    unit = np.diag([0.0, 0.0, 1.0])
    q_filter = np.stack([base + 0.05 * unit] * n_t)
    q_true = np.stack([base + (0.2 if k < 18 else 0.0) * unit for k in range(n_t)])
    p0 = np.diag([0.3, 0.3, 1.0])
    p0_true = np.diag([0.5, 0.1, 2.0])
    got = smoother_error_covariance(f, h, r, q_filter, q_true, avail, p0, p0_true)
    want = _brute_force_smoother_error(f, h, r, q_filter, q_true, avail, p0, p0_true)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)  # the stacked solve: ~1e-8
    # the smoother's own covariance is the special case q_true = q (and a right P0)
    own = smoother_error_covariance(f, h, r, q_filter, q_filter, avail, p0)
    np.testing.assert_allclose(
        own, _brute_force_smoother_error(f, h, r, q_filter, q_filter, avail, p0, p0), atol=1e-7
    )
    # and the stationary formula of the old error model would have missed: the truth's
    # wind is 4x the filter's in the first half, the variance there is far from its own
    assert np.all(got[2:16, 2, 2] > 1.5 * own[2:16, 2, 2])


def test_heading_noise_covariance_is_the_scatter_of_a_wind_turned_by_noisy_headings():
    """Oracle: the heading-frame wind rotated with many noisy headings (numpy)."""
    rng = np.random.default_rng(5)
    wx, wy, psi, sigma = 1.0, -2.5, 0.7, np.radians(1.0)
    headings = psi + sigma * rng.standard_normal(400_000)
    wn = np.cos(headings) * wx - np.sin(headings) * wy
    we = np.sin(headings) * wx + np.cos(headings) * wy
    scatter = np.cov(np.stack([wn, we]))
    n0, e0 = np.cos(psi) * wx - np.sin(psi) * wy, np.sin(psi) * wx + np.cos(psi) * wy
    got = heading_noise_covariance(np.array([n0]), np.array([e0]), sigma)[0]
    np.testing.assert_allclose(got, scatter, rtol=0.01, atol=0.01 * scatter.max())


def test_smoothed_random_error_is_honest_in_climbs(solo):
    """The miss of issue 9: the smoothed north component in climbs was within 1 SE
    0.49-0.55 of the time and within 2 SE 0.81-0.87 (the heading noise of the rotation to
    north/east was left out).  Truth: the linear simulator with a plausible translational
    part (1.9 deg of tilt per m/s, as in bench_uncertainty.py), a 3 m/s wind from 290 deg,
    calm and turbulent, 10 -> 80 m at 1 m/s."""
    plausible = solo
    for rate in solo.ascent_rates:
        for name, value in {"X_theta": -9.0, "X_u": -0.3, "Y_phi": 9.0, "Y_v": -0.3}.items():
            plausible = plausible.with_parameter(rate, name, value)
    plan = FlightPlan(hover_time=30.0, climb_rate=1.0, top_height=80.0, final_hover=10.0)
    for seed, turbulence in ((0, False), (1, True)):
        sim = simulate_flight(
            plausible,
            plan,
            seed=seed,
            turbulence=turbulence,
            wind=lambda h: power_law_wind(h, speed_ref=3.0),
        )
        est = drbwindpro(
            plausible, sim.time, sim.roll, sim.pitch, sim.yaw, sim.p, sim.q, sim.r,
            sim.vn, sim.ve, sim.vd, d_roll=sim.d_roll, d_pitch=sim.d_pitch,
            throttle=sim.throttle, smooth=True,
        )  # fmt: skip
        keep = (sim.time >= 30.0) & ((est.qc & ~np.uint8(QC_FLAGS["input_unknown"])) == 0)
        assert keep.sum() > 500
        for truth, value, se in (
            (sim.wind_east, est.eastward_wind, est.eastward_wind_standard_error),
            (sim.wind_north, est.northward_wind, est.northward_wind_standard_error),
        ):
            z = np.abs(value - truth)[keep] / se[keep]
            assert 0.58 <= np.mean(z < 1) <= 0.78
            assert np.mean(z < 2) >= 0.9
