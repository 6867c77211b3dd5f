"""Honest uncertainty: random error that adapts to the wind, systematic error from the
descriptor's standard errors, their averages; the translation flag; the attitude trim."""

from __future__ import annotations

import numpy as np
import pytest

import windval
from windval import contract
from windval.config.aircraft import Quantity, load_aircraft
from windval.errors import DataError
from windval.simulate.linear import FlightPlan, power_law_wind, simulate_flight
from windval.uas.drbwindpro import _q_w, drbwindpro
from windval.uas.kalman import ObserverNoise, estimation_system, kalman_filter
from windval.uas.models import augmented_model, linear_model, steady_tilt_gains
from windval.uas.result import QC_FLAGS
from windval.uas.uncertainty import average_uncertainty, error_model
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
    qw = _q_w(solo, noise, 0.1, None, None, None)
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
    assert est.systematic_sources == ("k_x@0", "k_y@0", "theta_trim", "phi_trim")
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
    with pytest.raises(DataError, match="lacks"):
        average_uncertainty(estimate_wind(ds, method="steady"), 60.0)


def test_translation_is_flagged_on_every_fast_sample_of_real_auto_missions(samples):
    for name in (
        "copter-3.5.7_pixhawk_auto_2018-09-17.tlog",
        "copter-3.5.7_pixhawk_auto_2018-09-25.tlog",
        "quadplane-3.10dev_sitl_vtol_2018-08-08.tlog",
    ):
        ds = windval.open_dataset(samples / "uas/mavlink_tlog" / name)
        w = estimate_wind(ds, force_vehicle=name.startswith("quadplane"))  # a VTOL: refused
        speed = np.hypot(ds.velocity_north.values, ds.velocity_east.values)
        limit = load_aircraft("3dr-solo-2018").envelope.max_ground_speed_si()
        flagged = contract.qc_mask(w, "eastward_wind", ["translation"]).values.astype(bool)
        fast = speed > limit
        assert fast.sum() > 100, name
        assert np.all(flagged[fast]), name
        # the estimate there is mostly the aircraft's own ground velocity
        ratio = np.hypot(w.eastward_wind, w.northward_wind).values[fast] / speed[fast]
        assert np.nanmedian(ratio) > 0.5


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
    plain = drbwindpro(solo, *args, d_roll=0 * one, d_pitch=0 * one)
    assert abs(plain.northward_wind[-1]) == pytest.approx(g.k_x * bias, rel=0.01)
    trimmed = solo.model_copy(deep=True)
    trimmed.conventions.attitude_trim["theta"] = Quantity(value=1.0, units="deg")
    fixed = drbwindpro(trimmed, *args, d_roll=0 * one, d_pitch=0 * one)
    assert abs(fixed.northward_wind[-1]) < 1e-3
