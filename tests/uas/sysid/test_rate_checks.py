"""Identification checks itself across rates: hand-worked numbers for the neighbour fit,
the flags and the fallback to the other rates' fit."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from windval.config.aircraft import Quantity, load_aircraft
from windval.uas.sysid.ascent import check_rates, neighbour_fit, pool_rates, replace_flagged
from windval.uas.sysid.identification import required_terms
from windval.uas.sysid.submodels import AXES

RATES = (0.0, 0.5, 1.0, 1.5, 2.0)
# a straight line -0.16 - 0.02 r except 1.5 m/s, 0.06 off
X_U = (-0.16, -0.17, -0.18, -0.13, -0.20)


def _runs(values, rmse=(0.05, 0.05, 0.05, 0.05, 0.05), se=0.005):
    out = []
    for rate, v, e in zip(RATES, values, rmse, strict=True):
        p = SimpleNamespace(value=v, standard_error=se, spread=(v, v))
        ax = SimpleNamespace(parameters={"X_u": p}, validation_rmse={"u": e})
        out.append(SimpleNamespace(ascent_rate=rate, axes={"pitch": ax}))
    return out


def test_neighbour_fit_by_hand():
    # the four other rates lie on the line exactly: prediction -0.19 at 1.5 m/s; equal SEs
    # 0.005, so var = se^2 (1/n + (x - xbar)^2 / Sxx) with xbar 0.875, Sxx 2.1875:
    # se * sqrt(0.25 + 0.390625 / 2.1875) = 0.005 * 0.654654 = 0.0032733
    rates = np.array([0.0, 0.5, 1.0, 2.0])
    pred, se = neighbour_fit(rates, -0.16 - 0.02 * rates, np.full(4, 0.005), 1.5)
    assert pred == pytest.approx(-0.19, abs=1e-12)
    assert se == pytest.approx(0.0032733, rel=1e-4)
    # two points: the weighted mean, SE inflated by the scatter (chi2 = 2 * (0.01/0.005)^2 = 8)
    pred, se = neighbour_fit(np.array([0.0, 1.0]), np.array([-0.15, -0.17]), np.full(2, 0.005), 2)
    assert pred == pytest.approx(-0.16)
    assert se == pytest.approx(0.005 / np.sqrt(2) * np.sqrt(8.0))


def test_the_rate_that_disagrees_with_its_neighbours_is_flagged():
    flags = check_rates(_runs(X_U), ["X_u"])
    assert [(f.rate, f.parameter) for f in flags] == [(1.5, "X_u")]
    f = flags[0]
    # |-0.13 + 0.19| / hypot(0.005, 0.0032733) = 0.06 / 0.0059761 = 10.04 SE
    assert f.expected == pytest.approx(-0.19)
    assert f.sigma == pytest.approx(10.04, abs=0.01)
    assert "1.5 m/s: X_u = -0.13 ± 0.005 disagrees" in f.reason
    # rates on the line are not flagged
    assert check_rates(_runs([-0.16 - 0.02 * r for r in RATES]), ["X_u"]) == []


def test_a_poor_validation_is_flagged():
    flags = check_rates(
        _runs([-0.16 - 0.02 * r for r in RATES], rmse=(0.05, 0.05, 0.2, 0.05, 0.06))
    )
    assert [(f.rate, f.parameter, f.axis) for f in flags] == [(1.0, "rmse_u", "pitch")]
    assert flags[0].sigma == pytest.approx(0.2 / 0.05)


def test_a_flagged_parameter_takes_the_other_rates_fit_and_says_so():
    ac = load_aircraft("3dr-solo-2018")
    entries = [
        e.model_copy(
            update={"parameters": {**e.parameters, "X_u": Quantity(value=v, se=0.005, units="s-1")}}
        )
        for e, v in zip(ac.rates, X_U, strict=True)
    ]
    ac = ac.model_copy(update={"rates": entries})
    # (the published 1 m/s roll validation, v RMSE 0.73 m/s, is 2.1 times the others: flagged too)
    flags = [f for f in check_rates(ac, ["X_u"]) if f.parameter == "X_u"]
    assert [f.rate for f in flags] == [1.5]
    fixed, notes = replace_flagged(ac, flags)
    q = fixed.rate_entry(1.5).parameters["X_u"]
    assert q.value == pytest.approx(-0.19) and q.se == pytest.approx(0.0032733, rel=1e-4)
    assert q.note.startswith("FLAGGED: identified -0.13")
    assert fixed.rate_entry(1.0).parameters["X_u"].value == pytest.approx(-0.18)
    assert any(h.startswith("check: 1.5 m/s: X_u") for h in fixed.history)
    assert notes and "replaced by the fit over the rates 0, 0.5, 1, 2 m/s" in notes[0]


def test_pooled_rates_take_the_weighted_line_through_all_rates():
    ac = load_aircraft("3dr-solo-2018")
    rates = np.array(ac.ascent_rates)
    values = -0.15 - 0.01 * rates + np.array([0.004, -0.006, 0.008, -0.003, 0.0])[: rates.size]
    ses = np.array([0.004, 0.005, 0.008, 0.004, 0.006])[: rates.size]
    entries = [
        e.model_copy(
            update={"parameters": {**e.parameters, "X_u": Quantity(value=v, se=s, units="s-1")}}
        )
        for e, v, s in zip(ac.rates, values, ses, strict=True)
    ]
    ac = ac.model_copy(update={"rates": entries})
    pooled, notes = pool_rates(ac, ["X_u"])
    # the oracle: numpy's weighted least-squares line and its covariance, scaled by the
    # reduced chi-square when above 1
    coef, cov = np.polyfit(rates, values, 1, w=1 / ses, cov="unscaled")
    resid = values - np.polyval(coef, rates)
    chi2 = np.sum((resid / ses) ** 2) / (rates.size - 2)
    for r in rates:
        q = pooled.rate_entry(float(r)).parameters["X_u"]
        assert q.value == pytest.approx(np.polyval(coef, r), rel=1e-12)
        var = r**2 * cov[0, 0] + 2 * r * cov[0, 1] + cov[1, 1]
        assert q.se == pytest.approx(np.sqrt(var * max(1.0, chi2)), rel=1e-9)
        assert q.note.startswith("pooled: the first-order fit over the rates")
    assert notes[0].startswith("pooled X_u over the rates") and notes[0] in pooled.history
    # parameters not named stay as identified
    assert pooled.rate_entry(0.5).parameters["X_theta"] == ac.rate_entry(0.5).parameters["X_theta"]
    # one more point measured otherwise (the drag flight's hover derivative) joins the fit
    extra = {"X_u": (0.0, -0.149, 0.002, "the drag flight")}
    anchored, notes = pool_rates(ac, ["X_u"], extra=extra)
    x2, v2, s2 = np.append(rates, 0.0), np.append(values, -0.149), np.append(ses, 0.002)
    coef2 = np.polyfit(x2, v2, 1, w=1 / s2)
    for r in rates:
        q = anchored.rate_entry(float(r)).parameters["X_u"]
        assert q.value == pytest.approx(np.polyval(coef2, r), rel=1e-12)
    assert "with the drag flight at 0 m/s" in notes[0]


def test_required_terms_are_command_gravity_and_drag():
    assert required_terms(AXES["roll"]) == {"p": ("d_roll",), "v": ("phi", "v")}
    assert required_terms(AXES["yaw"]) == {"r": ("d_yaw",)}
