"""Stepwise regression against hand-computed statistics, and frequency-domain data."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from windval.errors import DataError
from windval.uas.sysid.data import frequency_domain_data
from windval.uas.sysid.estimation import Segment
from windval.uas.sysid.stepwise import (
    coloured_information,
    residual_autocovariance,
    stepwise_regression,
)

# A tiny regression worked by hand: z = 1 + 2 x1 + small error; x2 is unrelated.
X1 = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
X2 = np.array([2.0, -1.0, 0.0, 1.0, -2.0, 0.0])
Z = np.array([3.1, 4.9, 7.2, 8.8, 11.1, 13.0])


def _simple_regression_f(x, z):
    """Partial F of one regressor entering a bias-only model, from the textbook sums."""
    n = x.size
    sxx = np.sum((x - x.mean()) ** 2)
    sxz = np.sum((x - x.mean()) * (z - z.mean()))
    sst = np.sum((z - z.mean()) ** 2)
    sse = sst - sxz**2 / sxx
    return (sst - sse) / (sse / (n - 2)), 1 - sse / sst, sxz / sxx


def test_first_step_f_ratios_and_r2_equal_the_hand_computed_ones():
    res = stepwise_regression({"x1": X1, "x2": X2}, Z, colour_correction=False, min_r2_gain=0.0)
    f1, r2, slope = _simple_regression_f(X1, Z)
    f2, _, _ = _simple_regression_f(X2, Z)
    start = res.steps[0]
    assert start.candidate_f["x1"] == pytest.approx(f1, rel=1e-10)
    assert start.candidate_f["x2"] == pytest.approx(f2, rel=1e-10)
    first = res.steps[1]
    assert (first.action, first.regressor) == ("enter", "x1")
    assert first.r2 == pytest.approx(r2, rel=1e-12)
    assert first.coefficients["x1"] == pytest.approx(slope, rel=1e-12)
    # PSE = SSE/N + sigma_max^2 p/N with sigma_max^2 = SST/N and p = 2 terms
    sst = np.sum((Z - Z.mean()) ** 2)
    sse = sst * (1 - r2)
    assert first.pse == pytest.approx(sse / 6 + (sst / 6) * 2 / 6, rel=1e-12)


def test_partial_f_of_a_second_regressor_is_the_sse_drop_over_the_residual_variance():
    res = stepwise_regression(
        {"x1": X1, "x2": X2}, Z, colour_correction=False, min_r2_gain=0.0, f_in=0.0, f_out=0.0
    )
    one = np.column_stack([X1, np.ones(6)])
    two = np.column_stack([X1, X2, np.ones(6)])
    sse1 = np.sum((Z - one @ np.linalg.lstsq(one, Z, rcond=None)[0]) ** 2)
    coef2 = np.linalg.lstsq(two, Z, rcond=None)[0]
    sse2 = np.sum((Z - two @ coef2) ** 2)
    f = (sse1 - sse2) / (sse2 / (6 - 3))
    assert res.steps[1].candidate_f["x2"] == pytest.approx(f, rel=1e-9)
    both = res.steps[2]
    assert both.selected == ("x1", "x2")
    assert both.coefficients["x2"] == pytest.approx(coef2[1], rel=1e-9)
    assert both.coefficients["bias"] == pytest.approx(coef2[2], rel=1e-9)
    assert both.partial_f["x2"] == pytest.approx(f, rel=1e-9)


def test_f_in_and_the_r2_gain_keep_a_useless_regressor_out():
    res = stepwise_regression({"x1": X1, "x2": X2}, Z, colour_correction=False)
    assert res.selected == ("x1",)
    assert res.steps[-1].candidate_f["x2"] < 4.0
    assert "| 1 | enter | x1 |" in res.table()


def test_a_regressor_that_loses_significance_is_removed():
    # a = b + c + noise correlates best with z = b + c and enters first; once b and c
    # are in, it explains nothing more and leaves (backward elimination by F_out)
    rng = np.random.default_rng(3)
    b, c, e, h = rng.standard_normal((4, 400))
    z = b + c + 0.1 * e
    a = b + c + 0.7 * h
    res = stepwise_regression({"a": a, "b": b, "c": c}, z, colour_correction=False)
    actions = [(s.action, s.regressor) for s in res.steps[1:]]
    assert actions[0] == ("enter", "a")
    assert actions[-1] == ("remove", "a")
    assert res.steps[-1].f_ratio < 4.0
    assert res.selected == ("b", "c")
    assert res.coefficients["b"] == pytest.approx(1.0, abs=0.02)


def test_a_forced_regressor_is_in_from_the_start_and_never_leaves():
    # x2 explains nothing (it would never enter); forced, it is in the model at step 0 and
    # stays, and x1 is still selected around it with the coefficients of the joint fit
    res = stepwise_regression({"x1": X1, "x2": X2}, Z, colour_correction=False, force=("x2",))
    assert res.steps[0].selected == ("x2",) and res.steps[0].action == "start"
    assert res.selected == ("x1", "x2")
    assert res.steps[-1].partial_f["x2"] < 4.0  # below F_out, kept all the same
    two = np.column_stack([X1, X2, np.ones(6)])
    coef = np.linalg.lstsq(two, Z, rcond=None)[0]
    assert res.coefficients["x1"] == pytest.approx(coef[0], rel=1e-10)
    assert res.coefficients["x2"] == pytest.approx(coef[1], rel=1e-10)
    # the regressor that loses significance still leaves; the forced one does not
    rng = np.random.default_rng(3)
    b, c, e, h, g = rng.standard_normal((5, 400))
    z = b + c + 0.1 * e
    res = stepwise_regression(
        {"a": b + c + 0.7 * h, "b": b, "c": c, "g": g}, z, colour_correction=False, force=("g",)
    )
    assert ("remove", "a") in [(s.action, s.regressor) for s in res.steps]
    assert res.selected == ("b", "c", "g")
    with pytest.raises(DataError, match="x3 does not vary in the data"):
        stepwise_regression({"x1": X1, "x3": np.full(6, 2.0)}, Z, force=("x3",))
    with pytest.raises(DataError, match="not among the candidates"):
        stepwise_regression({"x1": X1}, Z, force=("x9",))


def test_colour_correction_inflates_the_variance_by_the_residual_correlation():
    # residuals in blocks of 10 equal values: the variance of a mean is 10x the white one
    rng = np.random.default_rng(0)
    v = np.repeat(rng.standard_normal(300), 10)
    x = np.ones((v.size, 1))
    c, lag = residual_autocovariance(v, max_lag=30)
    info = coloured_information(x, c)[0, 0] / v.size
    white = np.mean(v**2)
    assert lag == 30
    assert 6.0 < info / white < 12.0
    # brute-force double sum on a short piece
    vs, xs = v[:40], rng.standard_normal((40, 2))
    cs, lag_s = residual_autocovariance(vs, max_lag=5)
    full = np.zeros((2, 2))
    for i in range(40):
        for j in range(40):
            k = j - i
            if abs(k) <= lag_s:
                full += np.outer(xs[i], xs[j]) * cs[lag_s + k]
    np.testing.assert_allclose(coloured_information(xs, cs), full, rtol=1e-10)


def test_bad_input():
    with pytest.raises(DataError, match="too few"):
        stepwise_regression({"a": np.ones(3), "b": np.ones(3)}, np.ones(3))
    with pytest.raises(DataError, match="finite"):
        stepwise_regression({"a": np.r_[np.ones(9), np.nan]}, np.ones(10))


def test_frequency_domain_derivative_of_a_sinusoid_is_the_transform_of_its_derivative():
    dt, n = 0.1, 600
    t = np.arange(n) * dt
    w0 = 2 * np.pi * 0.3
    x = np.sin(w0 * t) + 0.2 * np.cos(2 * w0 * t) + 0.1 * t  # with a ramp: x(T) != x(0)
    dx = w0 * np.cos(w0 * t) - 0.4 * w0 * np.sin(2 * w0 * t) + 0.1
    seg = Segment(t, {"x": x, "dx": dx})
    z, reg, nb = frequency_domain_data([seg], "x", ["dx"], band=(0.05, 1.0))
    record = (n - 1) * dt
    assert nb == int(np.floor(1.0 * record + 1e-9) - np.ceil(0.05 * record - 1e-9) + 1)
    # the transform of the analytic derivative on the same bins (trapezoid: O((w dt)^2))
    np.testing.assert_allclose(z, reg["dx"], atol=0.01 * np.abs(reg["dx"]).max())
    # a constant has no transform on the natural frequencies: trims drop out
    _, reg2, _ = frequency_domain_data(
        [Segment(t, {"x": x, "one": np.ones(n)})], "x", ["one"], band=(0.05, 1.0)
    )
    assert np.abs(reg2["one"]).max() < 1e-9


def test_frequency_domain_stepwise_finds_a_second_order_structure():
    # q' = -6 theta - 1.5 q + 6.6 d, simulated by scipy (an independent simulator)
    a = np.array([[0, 1.0], [-6.0, -1.5]])
    b = np.array([[0.0], [6.6]])
    tf = np.arange(0, 120, 0.01)
    d = 0.1 * scipy.signal.chirp(tf, 0.05, 120, 1.5)
    _, _, x = scipy.signal.lsim((a, b, np.eye(2), np.zeros((2, 1))), d, tf)
    rng = np.random.default_rng(1)
    k = slice(None, None, 10)
    sig = {
        "theta": x[k, 0] + 0.005 * rng.standard_normal(x[k].shape[0]),
        "q": x[k, 1] + 0.01 * rng.standard_normal(x[k].shape[0]),
        "d": d[k],
        "junk": rng.standard_normal(x[k].shape[0]),
    }
    seg = Segment(tf[k], sig)
    z, reg, _ = frequency_domain_data([seg], "q", ["theta", "q", "d", "junk"])
    res = stepwise_regression(reg, z, intercept=False, colour_correction=False)
    assert res.selected == ("theta", "q", "d")
    assert res.coefficients["theta"] == pytest.approx(-6.0, rel=0.05)
    assert res.coefficients["d"] == pytest.approx(6.6, rel=0.05)
