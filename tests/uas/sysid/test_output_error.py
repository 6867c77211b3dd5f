"""Output error against data simulated by scipy (an independent simulator)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from windval.errors import DataError, ModelError
from windval.uas.sysid.estimation import LinearSubmodel, Segment, output_error, simulate
from windval.uas.sysid.identification import climb_trend_degree

# theta' = q, q' = M_theta theta + M_q q + M_delta d(t - tau)
TRUTH = {"M_theta": -6.0, "M_q": -1.5, "M_delta": 6.6}
ATTITUDE = LinearSubmodel(
    name="attitude",
    states=("theta", "q"),
    inputs=("d",),
    external=(),
    outputs=("theta", "q"),
    kinematics=(("theta", "q"),),
    terms=(("q", "theta", "M_theta"), ("q", "q", "M_q"), ("q", "d", "M_delta")),
    lag="tau",
)


def _flight(seed, *, seconds=90.0, lag=0.05, colour=0.0, bias=0.0):
    """10 Hz samples of the truth simulated at 1 kHz by scipy.signal.lsim."""
    a = np.array([[0.0, 1.0], [TRUTH["M_theta"], TRUTH["M_q"]]])
    b = np.array([[0.0], [TRUTH["M_delta"]]])
    tf = np.arange(0.0, seconds, 0.001)
    cmd = np.radians(6) * scipy.signal.chirp(tf, 0.1, seconds, 1.5, phi=-90)
    delayed = np.interp(tf - lag, tf, cmd, left=0.0)
    u = delayed + bias / TRUTH["M_delta"]
    _, _, x = scipy.signal.lsim((a, b, np.eye(2), np.zeros((2, 1))), u, tf)
    k = slice(None, None, 100)
    rng = np.random.default_rng(seed)
    n = x[k].shape[0]
    sigma = np.radians([0.5, 1.0])
    noise = rng.standard_normal((n, 2))
    if colour:  # AR(1) measurement noise
        for i in range(1, n):
            noise[i] = colour * noise[i - 1] + np.sqrt(1 - colour**2) * noise[i]
    z = x[k] + noise * sigma
    return Segment(tf[k], {"theta": z[:, 0], "q": z[:, 1], "d": cmd[k]}, label=f"seed {seed}")


START = {"M_theta": -4.0, "M_q": -1.0, "M_delta": 5.0}


def test_recovers_a_model_simulated_by_scipy_with_its_dead_time():
    res = output_error(ATTITUDE, [_flight(1)], START)
    assert res.converged
    for name, value in {**TRUTH, "tau": 0.05}.items():
        assert abs(res.values[name] - value) < 2 * res.standard_errors[name], name
    # white noise: the colour correction changes little; R is the noise variance
    assert all(0.8 < f < 1.3 for f in res.colour_factor.values())
    assert res.r["theta"] == pytest.approx(np.radians(0.5) ** 2, rel=0.15)
    assert res.rmse["q"] == pytest.approx(np.radians(1.0), rel=0.1)
    assert np.allclose(np.diag(res.correlation), 1.0)


def test_colour_corrected_errors_match_the_scatter_of_repeated_flights():
    values, plain, corrected = [], [], []
    for seed in range(10):
        res = output_error(ATTITUDE, [_flight(seed, seconds=30.0, colour=0.95)], START)
        values.append(res.values["M_delta"])
        plain.append(res.cramer_rao["M_delta"])
        corrected.append(res.standard_errors["M_delta"])
    scatter = np.std(values, ddof=1)
    # the plain Cramer-Rao bound is optimistic with coloured residuals; the corrected
    # one is close to the actual scatter of the estimates
    assert np.mean(plain) < 0.75 * scatter
    assert 0.6 * scatter < np.mean(corrected) < 1.6 * scatter


def test_several_segments_share_the_model_with_their_own_bias():
    segs = [_flight(3, seconds=50.0), _flight(4, seconds=50.0, bias=0.3)]
    res = output_error(ATTITUDE, segs, START)
    assert res.nuisance[0]["b_q"] == pytest.approx(0.0, abs=0.05)
    assert res.nuisance[1]["b_q"] == pytest.approx(0.3, abs=0.05)
    assert abs(res.values["M_delta"] - TRUTH["M_delta"]) < 2 * res.standard_errors["M_delta"]


def test_fixed_parameters_fit_only_the_nuisance_and_simulate_agrees():
    seg = _flight(5)
    fixed = {**TRUTH, "tau": 0.05}
    res = output_error(ATTITUDE, [seg], fixed, fixed=fixed)
    assert res.values == {}
    assert res.rmse["theta"] == pytest.approx(np.radians(0.5), rel=0.1)
    sim = simulate(ATTITUDE, fixed, seg, res.nuisance[0])
    np.testing.assert_allclose(sim["theta"], res.simulated[0]["theta"])


def test_an_unexcited_input_is_a_clear_error():
    seg = _flight(6)
    seg.signals["d"] = np.zeros_like(seg.signals["d"])
    seg.signals["theta"] = seg.signals["theta"] * 0 + 0.001 * np.arange(seg.time.size) % 0.01
    with pytest.raises(ModelError, match="do not determine"):
        output_error(ATTITUDE, [seg], START)
    with pytest.raises(DataError, match="no segment"):
        output_error(ATTITUDE, [], START)
    bad = _flight(7)
    bad.signals["d"][10] = np.nan
    with pytest.raises(DataError, match="gaps"):
        output_error(ATTITUDE, [bad], START)


@pytest.mark.parametrize("kind", ["cubic", "linear"])
def test_input_interpolations_recover_a_smooth_input_model(kind):
    res = output_error(ATTITUDE, [_flight(8)], START, interpolation=kind)
    assert res.values["M_delta"] == pytest.approx(TRUTH["M_delta"], rel=0.03)


def test_a_zero_order_hold_cannot_fit_a_dead_time():
    with pytest.raises(ModelError, match="zero-order hold"):
        output_error(ATTITUDE, [_flight(8)], START, interpolation="previous")


# u' = X_u u + X_theta theta + f(t): a drifting aircraft's velocity equation, with the
# steady force -X_u W(t) of a wind that grows from 0.3 to 0.8 m/s as it climbs
DRAG = {"X_u": -0.17, "X_theta": -9.8}
VELOCITY = LinearSubmodel(
    name="velocity",
    states=("u",),
    inputs=(),
    external=("theta",),
    outputs=("u",),
    kinematics=(),
    terms=(("u", "u", "X_u"), ("u", "theta", "X_theta")),
)


def _climb(seed, seconds=200.0, profile=None):
    """10 Hz samples of the velocity simulated at 1 kHz by scipy.signal.lsim; the wind
    ``profile(t)``, by default growing linearly from 0.3 to 0.8 m/s."""
    tf = np.arange(0.0, seconds, 0.001)
    theta = np.radians(3) * scipy.signal.chirp(tf, 0.05, seconds, 0.5, phi=-90)
    wind = 0.3 + 0.5 * tf / seconds if profile is None else profile(tf)
    force = -DRAG["X_u"] * wind
    sys = (np.array([[DRAG["X_u"]]]), np.array([[DRAG["X_theta"], 1.0]]), [[1.0]], [[0.0, 0.0]])
    _, y, _ = scipy.signal.lsim(sys, np.column_stack([theta, force]), tf)
    k = slice(None, None, 100)
    z = y[k] + 0.05 * np.random.default_rng(seed).standard_normal(y[k].size)
    return Segment(tf[k], {"u": z, "theta": theta[k]}, label=f"climb {seed}")


def test_a_bias_trend_keeps_a_growing_wind_out_of_the_drag_derivative():
    seg = _climb(11)
    start = {"X_u": -0.1, "X_theta": -9.0}
    plain = output_error(VELOCITY, [seg], start)
    trend = output_error(VELOCITY, [seg], start, trend=True)
    # a constant bias cannot hold the growing force: the drag derivative takes it
    assert abs(plain.values["X_u"] - DRAG["X_u"]) > 3 * plain.standard_errors["X_u"]
    for name, value in DRAG.items():
        assert abs(trend.values[name] - value) < 2 * trend.standard_errors[name], name
    # bias -X_u W at the middle (W = 0.55 m/s), changing by -X_u * 0.25 m/s to the end
    assert trend.nuisance[0]["b_u"] == pytest.approx(0.17 * 0.55, abs=0.01)
    assert trend.nuisance[0]["d_u"] == pytest.approx(0.17 * 0.25, abs=0.01)
    sim = simulate(VELOCITY, trend.values, seg, trend.nuisance[0])
    np.testing.assert_allclose(sim["u"], trend.simulated[0]["u"])


def _log_wind(tf):
    """The wind of a 0.5 m/s climb from 10 m through a logarithmic profile (1.5 m/s at 120 m)."""
    return 1.5 * np.log((10.0 + 0.5 * tf) / 0.3) / np.log(120.0 / 0.3)


def test_a_cubic_bias_trend_holds_a_logarithmic_wind_profile():
    seg = _climb(12, 220.0, _log_wind)
    start = {"X_u": -0.1, "X_theta": -9.0}
    line = output_error(VELOCITY, [seg], start, trend=1)
    cubic = output_error(VELOCITY, [seg], start, trend=3)
    # a straight line in time leaves the curvature of ln(z) to the drag derivative (13 %
    # low here), a cubic holds most of it (2.6 %; quadratic 5.8 %, quartic 1.5 %)
    line_err = abs(line.values["X_u"] / DRAG["X_u"] - 1)
    cubic_err = abs(cubic.values["X_u"] / DRAG["X_u"] - 1)
    assert line_err > 0.10 and line_err > 3 * line.standard_errors["X_u"] / 0.17
    assert cubic_err < 0.04 and cubic_err < line_err / 4
    assert abs(cubic.values["X_theta"] - DRAG["X_theta"]) < 2 * cubic.standard_errors["X_theta"]
    assert {"b_u", "d_u", "d2_u", "d3_u"} <= set(cubic.nuisance[0])
    sim = simulate(VELOCITY, cubic.values, seg, cubic.nuisance[0])
    np.testing.assert_allclose(sim["u"], cubic.simulated[0]["u"])


def test_a_bias_trend_degree_out_of_range_is_refused():
    with pytest.raises(ModelError, match="degree"):
        output_error(VELOCITY, [_climb(11)], {"X_u": -0.1, "X_theta": -9.0}, trend=12)


def test_a_short_climb_gives_its_drag_to_a_cubic_trend():
    # 55 s of climb (2 m/s through 10-120 m) in a wind growing linearly: a cubic trend
    # follows changes of about 3 / (2 * 55 s) = 0.027 Hz, the drag mode's own frequency
    # (0.17 / 2 pi), and takes the slow response X_u is identified from: its standard error
    # grows far more than a linear trend's
    seg = _climb(13, 55.0)
    start = {"X_u": -0.1, "X_theta": -9.0}
    line = output_error(VELOCITY, [seg], start, trend=1)
    cubic = output_error(VELOCITY, [seg], start, trend=3)
    assert abs(line.values["X_u"] - DRAG["X_u"]) < 2 * line.standard_errors["X_u"]
    assert cubic.standard_errors["X_u"] > 1.5 * line.standard_errors["X_u"]  # 1.9x here
    # the default degree at a climb: the drag mode's periods in the manoeuvre
    assert climb_trend_degree(55.0, DRAG["X_u"]) == 1
    assert climb_trend_degree(220.0, DRAG["X_u"]) == 5  # the 0.5 m/s climb above
