"""The DRBWindPro estimator, scheduling, QC flags and the baselines."""

from __future__ import annotations

import numpy as np
import pytest

from windval.config.aircraft import Aircraft, TiltCalibration, load_aircraft
from windval.contract import wind_speed_direction
from windval.errors import DataError, ModelError
from windval.simulate.linear import FlightPlan, SimulatedFlight, simulate_flight
from windval.uas.baselines import ekf_wind, steady_inversion, tilt_method
from windval.uas.drbwindpro import drbwindpro
from windval.uas.models import linear_model, steady_tilt_gains
from windval.uas.result import QC_FLAGS, WindEstimate
from windval.uas.schedule import schedule_models


@pytest.fixture(scope="module")
def solo() -> Aircraft:
    return load_aircraft("3dr-solo-2018")


def _steady(
    solo: Aircraft,
    *,
    speed: float,
    wind_from: float,
    heading: float,
    rate: float = 0.0,
    n: int = 600,
    dt: float = 0.1,
) -> dict[str, np.ndarray]:
    """Noise-free arrays of a vehicle trimmed in a steady wind (hover or steady climb)."""
    m = linear_model(solo, rate)
    g = steady_tilt_gains(m)
    p = m.parameters
    frm, psi = np.radians(wind_from), np.radians(heading)
    wn, we = -speed * np.cos(frm), -speed * np.sin(frm)
    wx = np.cos(psi) * wn + np.sin(psi) * we
    wy = -np.sin(psi) * wn + np.cos(psi) * we
    theta, phi = wx / g.k_x, wy / g.k_y
    one = np.ones(n)
    return {
        "time": np.arange(n) * dt,
        "roll": phi * one,
        "pitch": theta * one,
        "yaw": psi * one,
        "p": 0 * one,
        "q": 0 * one,
        "r": 0 * one,
        "vn": 0 * one,
        "ve": 0 * one,
        "vd": -rate * one,
        "d_roll": -p["L_phi"] * phi / p["L_delta"] * one,
        "d_pitch": -p["M_theta"] * theta / p["M_delta"] * one,
        "throttle": 0 * one,
        "wn": wn,
        "we": we,
    }


def _run(solo: Aircraft, a: dict[str, np.ndarray], **kw: object) -> WindEstimate:
    keys = ("roll", "pitch", "yaw", "p", "q", "r", "vn", "ve", "vd")
    inputs = {k: a[k] for k in ("d_roll", "d_pitch", "throttle") if k in a}
    inputs.update(kw)
    return drbwindpro(solo, a["time"], *(a[k] for k in keys), **inputs)


# -- exactness and signs -----------------------------------------------------------------------


@pytest.mark.parametrize("rate", [0.0, 1.0])
@pytest.mark.parametrize("smooth", [False, True])
def test_noise_free_steady_flight_reproduces_static_inversion(
    solo: Aircraft, rate: float, smooth: bool
) -> None:
    a = _steady(solo, speed=2.5, wind_from=290.0, heading=65.0, rate=rate)
    a["vn"][1::2] = np.nan  # 5 Hz GPS on the 10 Hz grid
    a["ve"][1::2] = np.nan
    a["vd"][1::2] = np.nan
    est = _run(solo, a, smooth=smooth)
    np.testing.assert_allclose(est.northward_wind, a["wn"], atol=1e-9)
    np.testing.assert_allclose(est.eastward_wind, a["we"], atol=1e-9)
    np.testing.assert_allclose(est.wind_speed, 2.5, atol=1e-9)
    np.testing.assert_allclose(est.wind_from_direction, 290.0, atol=1e-7)
    assert np.all(est.ascent_rate_model == rate)
    inv = steady_inversion(
        solo, a["time"], a["roll"], a["pitch"], a["yaw"], a["vn"], a["ve"], a["vd"]
    )
    ok = np.isfinite(a["vn"])
    np.testing.assert_allclose(inv.northward_wind[ok], a["wn"], atol=1e-12)
    np.testing.assert_allclose(inv.eastward_wind[ok], a["we"], atol=1e-12)
    assert np.all(np.isnan(inv.northward_wind[~ok]))


def test_unknown_input_barely_moves_the_mean_wind(solo: Aircraft) -> None:
    a = _steady(solo, speed=2.0, wind_from=200.0, heading=10.0, n=1200)
    del a["d_roll"], a["d_pitch"]
    est = _run(solo, a)
    # a log without any command: no bit on every sample (nothing would be left unflagged),
    # a note that the attitude stood in for the command
    assert not est.flag("input_unknown").any()
    assert "measured attitude stands in" in est.info["input_note"]
    speed = np.mean(est.wind_speed[600:])
    assert speed == pytest.approx(2.0, rel=0.02)
    assert np.mean(est.wind_from_direction[600:]) == pytest.approx(200.0, abs=1.0)


def test_a_log_without_commands_takes_the_attitude_for_them(solo: Aircraft) -> None:
    # a closed loop that tracks its command (M_delta = -M_theta, L_delta = -L_phi), as an
    # identified model is: the steady command equals the attitude, so the attitude standing
    # in for a command the log lacks gives the commanded estimate; zero commands would make
    # this model explain the whole tilt as wind-free (the twin read 1.3-3.3 m/s low)
    tight = solo
    for rate in solo.ascent_rates:
        p = solo.parameters(rate)
        tight = tight.with_parameter(rate, "M_delta", -p["M_theta"].value)
        tight = tight.with_parameter(rate, "L_delta", -p["L_phi"].value)
    a = _steady(tight, speed=3.0, wind_from=250.0, heading=40.0, n=1200)
    np.testing.assert_allclose(a["d_pitch"], a["pitch"])
    with_cmd = _run(tight, a)
    del a["d_roll"], a["d_pitch"]
    without = _run(tight, a)
    assert without.info["input_note"] and not without.flag("input_unknown").any()
    np.testing.assert_allclose(without.northward_wind, with_cmd.northward_wind, atol=1e-9)
    np.testing.assert_allclose(without.wind_speed[600:], 3.0, atol=1e-6)


@pytest.mark.parametrize(
    ("wind_from", "heading"), [(0.0, 0.0), (90.0, 0.0), (0.0, 90.0), (225.0, 300.0)]
)
def test_direction_conventions(solo: Aircraft, wind_from: float, heading: float) -> None:
    a = _steady(solo, speed=2.0, wind_from=wind_from, heading=heading, n=50)
    if (wind_from, heading) == (0.0, 0.0):
        assert a["pitch"][0] < 0 and a["roll"][0] == 0  # nose down into the wind
    if (wind_from, heading) == (90.0, 0.0):
        assert a["roll"][0] > 0  # right wing down, towards the east
    est = _run(solo, a)
    diff = (est.wind_from_direction - wind_from + 180.0) % 360.0 - 180.0
    np.testing.assert_allclose(diff, 0.0, atol=1e-7)
    # the tilt method assumes isotropic drag: exact on the body axes, biased in between
    # by the anisotropy of k_x and k_y
    tilt = tilt_method(a["time"], a["roll"], a["pitch"], a["yaw"], curve="linear", a=3.0)
    diff = (tilt.wind_from_direction - wind_from + 180.0) % 360.0 - 180.0
    oblique = (wind_from - heading) % 90.0 != 0.0
    np.testing.assert_allclose(diff, 0.0, atol=5.0 if oblique else 1e-9)


# -- closed-loop simulation of the published model ------------------------------------------


@pytest.fixture(scope="module")
def hover(solo: Aircraft) -> SimulatedFlight:
    return simulate_flight(solo, FlightPlan(hover_time=360.0), seed=11)


@pytest.fixture(scope="module")
def climb(solo: Aircraft) -> SimulatedFlight:
    plan = FlightPlan(hover_time=60.0, climb_rate=1.0, top_height=120.0, final_hover=5.0)
    return simulate_flight(solo, plan, seed=12)


def _estimate(solo: Aircraft, s: SimulatedFlight, **kw: object) -> WindEstimate:
    return drbwindpro(
        solo,
        s.time,
        s.roll,
        s.pitch,
        s.yaw,
        s.p,
        s.q,
        s.r,
        s.vn,
        s.ve,
        s.vd,
        d_roll=s.d_roll,
        d_pitch=s.d_pitch,
        throttle=s.throttle,
        **kw,
    )


def _vector_error(est: WindEstimate, s: SimulatedFlight, sel: np.ndarray) -> tuple[float, float]:
    s1, d1 = wind_speed_direction(np.mean(est.northward_wind[sel]), np.mean(est.eastward_wind[sel]))
    s2, d2 = wind_speed_direction(np.mean(s.wind_north[sel]), np.mean(s.wind_east[sel]))
    return float(s1 - s2), float((d1 - d2 + 180.0) % 360.0 - 180.0)


@pytest.mark.parametrize("smooth", [False, True])
def test_hover_300s_bias(solo: Aircraft, hover: SimulatedFlight, smooth: bool) -> None:
    est = _estimate(solo, hover, smooth=smooth)
    sel = hover.time >= 60.0
    dspeed, ddir = _vector_error(est, hover, sel)
    assert abs(dspeed) < 0.05
    assert abs(ddir) < 1.0
    # the reported standard error is not optimistic (it is conservative when the assumed
    # wind random walk q_W is rougher than the real wind, as with the 1.2 s default)
    err = np.hypot(est.northward_wind - hover.wind_north, est.eastward_wind - hover.wind_east)
    se = np.hypot(est.northward_wind_standard_error, est.eastward_wind_standard_error)
    assert 0.2 < np.sqrt(np.mean(err[sel] ** 2)) / np.sqrt(np.mean(se[sel] ** 2)) < 1.2
    base = steady_inversion(
        solo, hover.time, hover.roll, hover.pitch, hover.yaw, hover.vn, hover.ve, hover.vd
    )
    ok = sel & np.isfinite(base.northward_wind)
    assert abs(_vector_error(base, hover, ok)[0]) < 0.05


def test_smoother_reduces_error(solo: Aircraft, hover: SimulatedFlight) -> None:
    sel = hover.time >= 60.0
    rms = []
    for smooth in (False, True):
        est = _estimate(solo, hover, smooth=smooth)
        err = np.hypot(est.northward_wind - hover.wind_north, est.eastward_wind - hover.wind_east)
        rms.append(np.sqrt(np.mean(err[sel] ** 2)))
    assert rms[1] < 0.8 * rms[0]


def test_climb_profile_10m_bins(solo: Aircraft, climb: SimulatedFlight) -> None:
    est = _estimate(solo, climb)
    assert set(np.unique(est.ascent_rate_model)) == {0.0, 0.5, 1.0}
    climbing = (climb.climb_rate_reference > 0.5) & ~est.flag("model_switch_transient")
    for lo in range(10, 120, 10):
        sel = climbing & (climb.height >= lo) & (climb.height < lo + 10)
        assert sel.sum() >= 20
        dspeed, ddir = _vector_error(est, climb, sel)
        assert abs(dspeed) < 0.2, lo
        assert abs(ddir) < 5.0, lo


def test_gps_gap(solo: Aircraft, hover: SimulatedFlight) -> None:
    s = hover
    vn, ve, vd = s.vn.copy(), s.ve.copy(), s.vd.copy()
    gap = (s.time >= 150.0) & (s.time < 170.0)
    vn[gap] = ve[gap] = vd[gap] = np.nan
    est = drbwindpro(
        solo,
        s.time,
        s.roll,
        s.pitch,
        s.yaw,
        s.p,
        s.q,
        s.r,
        vn,
        ve,
        vd,
        d_roll=s.d_roll,
        d_pitch=s.d_pitch,
        throttle=s.throttle,
    )
    assert np.all(np.isfinite(est.northward_wind))
    flagged = est.flag("velocity_gap")
    assert flagged[gap].mean() > 0.9 and not flagged[s.time < 140].any()
    i_before = np.searchsorted(s.time, 149.0)
    i_end = np.searchsorted(s.time, 169.9)
    assert (
        est.northward_wind_standard_error[i_end] > 2 * est.northward_wind_standard_error[i_before]
    )
    after = (s.time > 200.0) & (s.time < 360.0)
    assert abs(_vector_error(est, s, after)[0]) < 0.05


# -- scheduling and flags ------------------------------------------------------------------------


def test_schedule_with_hysteresis() -> None:
    rates = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    up = np.linspace(0.0, 2.2, 2201)
    c = np.concatenate([up, up[::-1]])
    idx = schedule_models(c, rates, 0.1)
    switches = np.flatnonzero(np.diff(idx)) + 1
    at = c[switches]
    np.testing.assert_allclose(at[:4], [0.351, 0.851, 1.351, 1.851], atol=1.5e-3)
    np.testing.assert_allclose(at[4:], [1.649, 1.149, 0.649, 0.149], atol=1.5e-3)
    assert list(idx[switches]) == [1, 2, 3, 4, 3, 2, 1, 0]
    # noise around a midpoint does not chatter
    wobble = 0.25 + 0.08 * np.sin(np.linspace(0, 60, 3000))
    assert np.unique(schedule_models(wobble, rates, 0.1)).size == 1
    assert schedule_models(np.array([0.3]), rates, 0.1)[0] == 1  # start: nearest


def test_model_switch_and_envelope_flags(solo: Aircraft) -> None:
    n, dt = 1200, 0.1
    a = _steady(solo, speed=1.0, wind_from=0.0, heading=0.0, n=n)
    climb = np.zeros(n)
    climb[300:600] = 1.0  # steady 1 m/s climb (the model switches twice on the way up)
    climb[600:800] = 2.6  # too fast
    climb[800:] = -0.6  # descent
    est = _run(solo, a, climb_rate=climb)
    rates = est.ascent_rate_model
    assert rates[0] == 0.0 and rates[450] == 1.0 and rates[700] == 2.0 and rates[1100] == 0.0
    out = est.flag("outside_envelope")
    assert not out[:590].any() and out[620:780].all() and out[820:].all()  # 3-s smoothing
    trans = est.flag("model_switch_transient")
    first = int(np.flatnonzero(np.diff(rates))[0]) + 1
    t63 = max(est.wind_time_constant[float(rates[first])])
    span = int(np.ceil(3.0 * t63 / dt))
    assert trans[first : first + span].all() and not trans[:first].any()
    assert not est.flag("tilt_beyond_linear_range").any()
    assert set(QC_FLAGS) >= {
        "outside_envelope",
        "tilt_beyond_linear_range",
        "model_switch_transient",
        "input_unknown",
    }


def test_tilt_flag_and_input_flag(solo: Aircraft) -> None:
    a = _steady(solo, speed=5.0, wind_from=0.0, heading=0.0, n=100)  # ~50 deg of pitch
    est = _run(solo, a)
    assert est.flag("tilt_beyond_linear_range").all()
    assert not est.flag("input_unknown").any()
    a["d_roll"] = a["d_roll"].copy()
    a["d_roll"][10:20] = np.nan
    est = _run(solo, a)
    assert est.flag("input_unknown")[10:20].all() and not est.flag("input_unknown")[30:].any()


def test_bad_inputs(solo: Aircraft) -> None:
    a = _steady(solo, speed=1.0, wind_from=0.0, heading=0.0, n=50)
    a["time"] = a["time"].copy()
    a["time"][10] += 0.03
    with pytest.raises(DataError, match="uniform"):
        _run(solo, a)
    a = _steady(solo, speed=1.0, wind_from=0.0, heading=0.0, n=50)
    a["roll"] = a["roll"][:-1]
    with pytest.raises(DataError):
        _run(solo, a)
    no_drag = solo.with_parameter(0.0, "X_u", 0.0)
    a = _steady(solo, speed=1.0, wind_from=0.0, heading=0.0, n=50)
    with pytest.raises(ModelError, match="unobservable"):
        _run(no_drag, a, q_w=0.1)


# -- baselines ------------------------------------------------------------------------------------


def test_tilt_method_curves() -> None:
    t = np.arange(3.0)
    roll, pitch = np.zeros(3), np.radians([-5.0, -10.0, -20.0])
    cal = TiltCalibration(
        curve="sqrt_tan", a={"value": 10.0, "units": "m s-1"}, b={"value": 0.5, "units": "m s-1"}
    )
    res = tilt_method(t, roll, pitch, np.zeros(3), calibration=cal)
    np.testing.assert_allclose(res.wind_speed, 10 * np.sqrt(np.tan(-pitch)) + 0.5)
    np.testing.assert_allclose(res.wind_from_direction, 0.0, atol=1e-9)
    lin = tilt_method(t, roll, pitch, np.full(3, np.pi / 2), curve="linear", a=6.0)
    np.testing.assert_allclose(lin.wind_speed, 6.0 * -pitch)
    np.testing.assert_allclose(lin.wind_from_direction, 90.0)  # nose east, nose down
    with pytest.raises(ModelError):
        tilt_method(t, roll, pitch, np.zeros(3))


def test_tilt_method_flags_translation_like_the_models(solo: Aircraft) -> None:
    # Finding: the tilt method's qc was all zero, a 5 m/s mission leg read as wind unflagged.
    n = 480
    t = np.arange(n) * 0.125  # 8 Hz: exact in binary
    roll, pitch, yaw = np.zeros(n), np.full(n, -0.1), np.zeros(n)
    vn = np.where((t >= 20.0) & (t < 30.0), 3.0, 0.5)  # a 10-s dash at 3 m/s
    vn[320:336] = np.nan  # 2 s without a velocity
    ve = np.zeros(n)
    res = tilt_method(t, roll, pitch, yaw, curve="linear", a=6.0, aircraft=solo, vn=vn, ve=ve)
    assert res.qc.dtype == np.uint16
    # the one translation flag of every method: the fast samples and 1 s on both sides
    assert np.flatnonzero(res.flag("translation")).tolist() == list(range(152, 248))
    steady = steady_inversion(solo, t, roll, pitch, yaw, vn, ve, np.zeros(n))
    np.testing.assert_array_equal(res.flag("translation"), steady.flag("translation"))
    # more than 1 s after the last velocity, translation is not known: flagged, not passed
    assert np.flatnonzero(res.flag("translation_unchecked")).tolist() == list(range(328, 336))
    assert QC_FLAGS["translation_unchecked"] == 512
    assert "translation_note" not in res.info
    # without a velocity or an envelope nothing is checked, and the result says so once
    nan = np.full(n, np.nan)
    for kwargs in (
        {},
        {"aircraft": solo},
        {"vn": vn, "ve": ve},
        {"aircraft": solo, "vn": nan, "ve": nan},
    ):
        bare = tilt_method(t, roll, pitch, yaw, curve="linear", a=6.0, **kwargs)
        assert not bare.qc.any()
        assert bare.info["translation_note"].startswith("translation not checked on any sample")


def test_ekf_wind_conversion() -> None:
    out = ekf_wind(np.array([-2.0, 0.0, 1.0]), np.array([0.0, -3.0, 1.0]))
    np.testing.assert_allclose(out["northward_wind"], [-2.0, 0.0, 1.0])
    np.testing.assert_allclose(out["eastward_wind"], [0.0, -3.0, 1.0])
    np.testing.assert_allclose(out["wind_speed"], [2.0, 3.0, np.sqrt(2)])
    np.testing.assert_allclose(out["wind_from_direction"], [0.0, 90.0, 225.0])
    assert np.all(np.isnan(ekf_wind(np.zeros(4), np.zeros(4))["wind_speed"]))


def test_velocity_frame_mismatch_is_a_scale_error(solo: Aircraft) -> None:
    """Notes 5.6: body-frame truth seen by a heading-frame observer at 1 m/s: -V_z/(k+V_z)."""
    plan = FlightPlan(hover_time=60.0, climb_rate=1.0, top_height=120.0, final_hover=5.0)
    s = simulate_flight(solo, plan, seed=13, frame="body")
    rel = {}
    for frame in ("heading", "body"):
        est = _estimate(solo, s, frame=frame)
        sel = (s.climb_rate_reference > 0.9) & ~est.flag("model_switch_transient")
        truth = np.hypot(s.wind_north, s.wind_east)[sel]
        rel[frame] = np.mean(est.wind_speed[sel] - truth) / np.mean(truth)
    assert -0.18 < rel["heading"] < -0.08
    assert abs(rel["body"]) < 0.03


# -- an oracle independent of windval.uas.models: the paper's hover pitch table, by hand ---------


def test_hover_pitch_trim_worked_by_hand_from_the_paper_table(solo: Aircraft) -> None:
    """Steady hover, nose north, constant pitch: W_x = (X_theta / X_u) theta.

    Pitch model of the paper (its Table "Nominal pitch model parameter estimates", hover
    column): du/dt = X_theta theta + X_u u, dq/dt = M_theta theta + M_q q + M_delta delta,
    with X_theta = -4.03 m/s^2, X_u = -0.71 1/s, M_theta = -6.23 1/s^2, M_delta = 6.61.
    At rest over ground (u = -W_x, all rates zero) the two equations give
    W_x = (X_theta / X_u) theta = 5.676 m/s/rad * theta and the trim input
    delta = -M_theta theta / M_delta. For theta = -0.05 rad (nose down 2.9 deg):
    W_x = -0.28380 m/s, i.e. air moving south at 0.284 m/s: wind from the north.
    """
    x_theta, x_u, m_theta, m_delta = -4.03, -0.71, -6.23, 6.61
    theta = -0.05
    w_x = (x_theta / x_u) * theta
    assert w_x == pytest.approx(-0.283803, abs=1e-6)
    delta = -m_theta * theta / m_delta  # = -0.047126
    n = 600
    zero, one = np.zeros(n), np.ones(n)
    attitude = (zero, theta * one, zero)  # roll, pitch, yaw (nose north: heading frame = N, E)
    rates = (zero, zero, zero)
    at_rest = (zero, zero, zero)  # vn, ve, vd over ground
    est = drbwindpro(
        solo,
        np.arange(n) * 0.1,
        *attitude,
        *rates,
        *at_rest,
        d_roll=zero,
        d_pitch=delta * one,
        throttle=zero,
    )
    np.testing.assert_allclose(est.northward_wind, -0.283803, atol=1e-6)
    np.testing.assert_allclose(est.eastward_wind, 0.0, atol=1e-9)
    np.testing.assert_allclose(est.wind_speed, 0.283803, atol=1e-6)
    np.testing.assert_allclose(est.wind_from_direction, 0.0, atol=1e-6)
