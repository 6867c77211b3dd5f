"""Issue 17: one aircraft, one truth.  The descriptor that calibration writes makes the
steady inversion and DRBWindPro reproduce the calibrated tilt relation at steady state,
and the tilt method flags what it was not calibrated on and carries standard errors."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from windval.config.aircraft import load_aircraft
from windval.uas.baselines import steady_inversion, tilt_method
from windval.uas.calibration import calibrate
from windval.uas.drbwindpro import drbwindpro
from windval.uas.result import QC_FLAGS

START = np.datetime64("2021-05-01T12:00:00", "ns")
A_TRUE, B_TRUE = 50.0, 0.4  # m/s per rad, m/s: far from the published 5.7-8.2
LEAN = np.radians(35.0)  # the hover leans nose-down-right: wind from ahead-right


def _hover(n=3600, seed=1, heading=None):
    """A 1 Hz hover whose tilt follows ``speed = A_TRUE tilt + B_TRUE`` along one lean
    direction in the body (theta, phi) plane, with attitude and reference noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    speed = 4.0 + 1.5 * np.sin(2 * np.pi * t / 700.0) + 0.8 * np.sin(2 * np.pi * t / 170.0)
    tilt = (speed - B_TRUE) / A_TRUE
    pitch = -tilt * np.cos(LEAN) + np.radians(0.15) * rng.standard_normal(n)
    roll = tilt * np.sin(LEAN) + np.radians(0.15) * rng.standard_normal(n)
    time = START + (t * 1e9).astype("timedelta64[ns]")
    state = xr.Dataset(
        {
            "platform_roll": ("time", np.degrees(roll)),
            "platform_pitch": ("time", np.degrees(pitch)),
        },
        coords={"time": time},
    )
    ref = xr.Dataset(
        {"wind_speed": ("time", speed + 0.3 * rng.standard_normal(n))}, coords={"time": time}
    )
    return state, ref


@pytest.fixture(scope="module")
def calibrated():
    state, ref = _hover()
    new, report = calibrate(state, ref, load_aircraft("3dr-solo-2018"), curve="linear")
    return new, report, state, ref


def _hand_fit(state, ref):
    """The oracle: numpy's polyfit of 10-s means, averaged with pandas resample."""
    import pandas as pd

    df = (
        pd.DataFrame(
            {
                "tilt": np.arccos(
                    np.cos(np.radians(state["platform_roll"].values))
                    * np.cos(np.radians(state["platform_pitch"].values))
                ),
                "speed": ref["wind_speed"].values,
            },
            index=pd.DatetimeIndex(state["time"].values),
        )
        .resample("10s")
        .mean()
    )
    return np.polyfit(df["tilt"], df["speed"], 1)


def test_fit_matches_an_independent_fit(calibrated):
    new, _, state, ref = calibrated
    a, b = _hand_fit(state, ref)
    assert new.tilt_calibration.a.value == pytest.approx(a, rel=1e-6)
    assert new.tilt_calibration.b.value == pytest.approx(b, abs=1e-6)
    assert a == pytest.approx(A_TRUE, rel=0.03)


@pytest.mark.parametrize("climb", [0.0, 1.0, 2.0])
@pytest.mark.parametrize("tilt_deg", [3.0, 7.0])
@pytest.mark.parametrize("turn_deg", [0.0, 90.0, 180.0])
def test_three_methods_agree_at_steady_state(calibrated, climb, tilt_deg, turn_deg):
    """Also where the wind leans the aircraft another way, relative to its nose, than in
    the calibration (``turn_deg``): the offset ``b`` is the curve's, not a trim along the
    calibration's lean (which read 2b = 0.8 m/s off the other way round)."""
    new, _, state, ref = calibrated
    a, b = _hand_fit(state, ref)
    tau = np.radians(tilt_deg)
    expected = a * tau + b  # the hand-computed tilt relation
    n = 1500  # 150 s at 10 Hz: many wind time constants
    t = np.arange(n) * 0.1
    lean = LEAN + np.radians(turn_deg)
    pitch = np.full(n, -np.arcsin(np.sin(tau) * np.cos(lean)))
    roll = np.full(n, np.arcsin(np.sin(tau) * np.sin(lean) / np.cos(pitch[0])))
    z = np.zeros(n)
    vd = np.full(n, -climb)
    tilt = tilt_method(t, roll, pitch, z, calibration=new.tilt_calibration)
    steady = steady_inversion(new, t, roll, pitch, z, z, z, vd)
    drb = drbwindpro(new, t, roll, pitch, z, z, z, z, z, z, vd)
    drb_in = drbwindpro(new, t, roll, pitch, z, z, z, z, z, z, vd, d_roll=roll, d_pitch=pitch)
    last = slice(-100, None)
    for est in (tilt, steady, drb, drb_in):
        assert np.mean(est.wind_speed[last]) == pytest.approx(expected, rel=0.05), est.method
    # the steady inversion is the tilt curve itself (its lean is the tilt's, no trim)
    assert np.mean(steady.wind_speed[last]) == pytest.approx(expected, rel=1e-3)
    # the directions agree too (all lean the same way)
    for est in (steady, drb):
        assert np.mean(est.wind_from_direction[last]) == pytest.approx(
            np.mean(tilt.wind_from_direction[last]), abs=1.0
        )


def test_the_file_says_what_is_calibrated_and_what_is_assumed(calibrated):
    new, report, *_ = calibrated
    tc = new.tilt_calibration
    assert tc.calibrated and tc.assumed
    assert any("k_x = -k_y" in c for c in tc.calibrated)
    assert any("no system identification" in a for a in tc.assumed)
    assert report["calibrated"] == tc.calibrated


def test_tilt_method_flags_outside_its_calibration_envelope(calibrated):
    new, *_ = calibrated
    tc = new.tilt_calibration
    # the hover's data have no vertical speed: the envelope is a hover's
    assert tc.climb_rate_min.value == pytest.approx(-0.25)
    assert tc.climb_rate_max.value == pytest.approx(0.25)
    n = 600
    t = np.arange(n) * 0.1
    roll = np.full(n, np.radians(3.0))
    pitch = np.full(n, np.radians(-3.0))
    z = np.zeros(n)
    vd = np.where(t < 30, 0.0, -3.0)  # hover, then a 3 m/s climb
    est = tilt_method(t, roll, pitch, z, calibration=tc, aircraft=new, vn=z, ve=z, vd=vd)
    out = est.flag("outside_envelope")
    assert not out[:200].any() and out[-200:].all()
    big = tilt_method(t, roll * 4, pitch * 4, z, calibration=tc, aircraft=new, vn=z, ve=z, vd=z)
    assert big.flag("tilt_beyond_linear_range").all()  # beyond the calibrated tilts
    none = tilt_method(t, roll, pitch, z, calibration=tc, aircraft=new, vn=z, ve=z)
    assert "envelope_note" in none.info and not (none.qc & QC_FLAGS["outside_envelope"]).any()


def test_tilt_standard_errors_from_the_fit(calibrated):
    new, report, *_ = calibrated
    tc = new.tilt_calibration
    fit = report["tilt"]
    n = 10
    t = np.arange(n) * 1.0
    tau = np.radians(5.0)
    roll, pitch, z = np.full(n, tau), np.zeros(n), np.zeros(n)
    est = tilt_method(t, roll, pitch, z, calibration=tc)
    # random: the residual scatter of the fit's windows; systematic: [x 1] C [x 1]^T
    # and the level
    assert est.wind_speed_standard_error[0] == pytest.approx(fit.scatter)
    assert tc.residual_sigma.value == pytest.approx(fit.scatter)
    cov = np.array([[fit.a_se**2, fit.ab_cov], [fit.ab_cov, fit.b_se**2]])
    x = np.array([tau, 1.0])
    level = fit.a * np.radians(tc.level_sigma.value)  # the assumed day-to-day level
    assert tc.level_sigma.value == pytest.approx(0.5)
    expected = np.sqrt(x @ cov @ x + level**2)
    assert est.wind_speed_systematic_error[0] == pytest.approx(expected, rel=1e-6)


def test_the_tilt_fits_scatter_is_the_half_width_holding_68_percent_of_its_residuals():
    from scipy.stats import norm

    from windval.uas.calibration.tilt import fit_tilt_curve

    rng = np.random.default_rng(1)
    t = np.arange(0.0, 1200.0, 0.5)
    tilt = np.radians(3.0 + 2.0 * np.sin(t / 50.0))
    speed = 50.0 * tilt + 0.2 + rng.normal(0.0, 0.1, t.size)
    speed[::74] += 4.0  # one gust-like outlier in 37 windows
    fit = fit_tilt_curve(t, tilt, speed, curve="linear", average_s=1.0)
    # by hand: the 1-s window means (pairs of samples), their residuals about the line
    x, y = tilt.reshape(-1, 2).mean(1), speed.reshape(-1, 2).mean(1)
    res = y - (fit.a * x + fit.b)
    # about the line (zero), not about the residuals' median: a curve's misfit is an error;
    # the share +-1 SE claims, scipy's normal within one sigma
    one_sigma = norm.cdf(1.0) - norm.cdf(-1.0)
    assert fit.scatter == pytest.approx(np.quantile(np.abs(res), one_sigma), rel=1e-3)
    assert fit.rmse == pytest.approx(np.sqrt(np.mean(res**2)), rel=1e-9)
    # the bulk's sigma (0.1 / sqrt 2 for a mean of two) and its offset from the line (the
    # outliers, +2 m/s in one window of 37, pull the line 2/37 m/s above the bulk), not
    # widened by the outliers themselves as the RMSE is
    assert fit.scatter == pytest.approx(np.hypot(0.1 / np.sqrt(2.0), 2.0 / 37), rel=0.1)
    assert fit.rmse > 2.0 * fit.scatter


def _hover_with_axes(n=3600, seed=1):
    """A 1 Hz hover as :func:`_hover` with heading, ground velocity and a reference
    direction (so calibrate fits the per-axis gains and their trim), the wind from 30 deg
    right of the nose, swinging by 40 deg."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    speed = 4.0 + 1.5 * np.sin(2 * np.pi * t / 700.0) + 0.8 * np.sin(2 * np.pi * t / 170.0)
    tilt = (speed - B_TRUE) / A_TRUE
    frm = np.radians(30.0 + 40.0 * np.sin(2 * np.pi * t / 450.0))
    pitch = -tilt * np.cos(frm) + np.radians(0.15) * rng.standard_normal(n)
    roll = tilt * np.sin(frm) + np.radians(0.15) * rng.standard_normal(n)
    time = START + (t * 1e9).astype("timedelta64[ns]")
    z = np.zeros(n)
    state = xr.Dataset(
        {
            "platform_roll": ("time", np.degrees(roll)),
            "platform_pitch": ("time", np.degrees(pitch)),
            "platform_yaw": ("time", z),
            "velocity_north": ("time", z),
            "velocity_east": ("time", z),
        },
        coords={"time": time},
    )
    ref = xr.Dataset(
        {
            "wind_speed": ("time", speed + 0.3 * rng.standard_normal(n)),
            "wind_from_direction": ("time", np.degrees(frm)),
        },
        coords={"time": time},
    )
    return state, ref


@pytest.mark.parametrize("tilt_deg", [3.0, 7.0])
@pytest.mark.parametrize("turn_deg", [0.0, 90.0, 180.0])
def test_the_axis_gains_path_reads_the_curve_too(tilt_deg, turn_deg):
    """With heading, velocity and a reference direction calibrate fits per-axis gains; the
    models must still read the tilt curve of the raw tilt at steady state.  Their offsets
    (here 0.19 deg of pitch) were written as an attitude trim, which held part of ``b``
    that the curve added again: +0.16 m/s, 3.5 % median disagreement on the calibration
    windows, before the fix.  The base's trim (zero) stays."""
    state, ref = _hover_with_axes()
    new, report = calibrate(state, ref, load_aircraft("3dr-solo-2018"), curve="linear")
    assert report["axis_gains"] is not None  # the per-axis path
    assert abs(np.degrees(report["axis_gains"].theta_trim)) > 0.05  # offsets to count twice
    assert new.conventions.attitude_trim["theta"].value == 0.0
    a, b = _hand_fit(state, ref)
    tau = np.radians(tilt_deg)
    n = 600
    t = np.arange(n) * 0.1
    lean = np.radians(turn_deg)
    pitch = np.full(n, -np.arcsin(np.sin(tau) * np.cos(lean)))
    roll = np.full(n, np.arcsin(np.sin(tau) * np.sin(lean) / np.cos(pitch[0])))
    z = np.zeros(n)
    steady = steady_inversion(new, t, roll, pitch, z, z, z, z)
    assert steady.wind_speed[-1] == pytest.approx(a * tau + b, rel=1e-3)
    drb = drbwindpro(new, t, roll, pitch, z, z, z, z, z, z, z, d_roll=roll, d_pitch=pitch)
    assert np.mean(drb.wind_speed[-100:]) == pytest.approx(a * tau + b, rel=0.05)
    assert report["steady_state_agreement"]["largest"] < 1e-3


@pytest.mark.parametrize("axes", [False, True])
def test_the_models_systematic_error_is_the_curves(calibrated, axes):
    """The models that follow the curve read ``S(tilt)`` at steady state whatever their
    gains (``u/k`` is the lean), so the gains' standard errors move no steady wind: with
    the base's trim (no SE) the steady inversion's systematic speed error is the tilt method's,
    ``sqrt(x² σ_a² + σ_b² + 2 x cov_ab + (a σ_level)²)`` worked by hand from the fit (the
    gains' SEs were counted on top, through the map's Jacobian, before the fix)."""
    if axes:
        state, ref = _hover_with_axes()
        new, report = calibrate(state, ref, load_aircraft("3dr-solo-2018"), curve="linear")
        assert report["axis_gains"] is not None
    else:
        new, report, *_ = calibrated
    fit, tc = report["tilt"], new.tilt_calibration
    tau = np.radians(5.0)
    n = 10
    t = np.arange(n) * 1.0
    pitch, roll, z = np.full(n, -tau * np.cos(LEAN)), np.full(n, tau * np.sin(LEAN)), np.zeros(n)
    x = np.hypot(pitch[0], roll[0])
    level = fit.a * np.radians(tc.level_sigma.value)
    hand = np.sqrt(x**2 * fit.a_se**2 + fit.b_se**2 + 2 * x * fit.ab_cov + level**2)
    steady = steady_inversion(new, t, roll, pitch, z, z, z, z)
    assert steady.wind_speed_systematic_error[0] == pytest.approx(hand, rel=1e-3)
    assert not any(s.startswith(("k_x", "k_y")) for s in steady.systematic_sources)


def test_a_body_frame_descriptor_follows_the_curve_in_the_filter_too():
    """Body-frame models: the filter's ``u, v`` are body-axis; the heading-frame airspeed
    the curve maps is ``u - V θ, v + V φ`` (the steady inversion's ``-k lean`` with ``k``
    holding the ascent rate).  Oracle: numpy's polyfit of ``sqrt(tan tilt)`` on pandas
    10-s means.  At 3 m/s of climb and 8° DRBWindPro read 1.6 % above the curve (its
    body-axis ``u`` taken as the heading-frame airspeed), now 0.4 %: what it reads above
    the steady inversion with a linear curve too, where the two mistakes cancel."""
    import pandas as pd

    base = load_aircraft("3dr-solo-2018")
    base = base.model_copy(
        update={"conventions": base.conventions.model_copy(update={"frame": "body"})}
    )
    state, ref = _hover()
    new, _ = calibrate(state, ref, base, curve="sqrt_tan")
    tilt = np.arccos(
        np.cos(np.radians(state["platform_roll"].values))
        * np.cos(np.radians(state["platform_pitch"].values))
    )
    idx = pd.DatetimeIndex(state["time"].values)
    df = pd.DataFrame({"x": np.sqrt(np.tan(tilt)), "y": ref["wind_speed"].values}, index=idx)
    df = df.resample("10s").mean()
    a, b = np.polyfit(df["x"], df["y"], 1)
    tau = np.radians(8.0)
    n = 1500
    t = np.arange(n) * 0.1
    pitch = np.full(n, -np.arcsin(np.sin(tau) * np.cos(LEAN)))
    roll = np.full(n, np.arcsin(np.sin(tau) * np.sin(LEAN) / np.cos(pitch[0])))
    z = np.zeros(n)
    vd = np.full(n, -3.0)
    expected = a * np.sqrt(np.tan(tau)) + b
    drb = drbwindpro(new, t, roll, pitch, z, z, z, z, z, z, vd, d_roll=roll, d_pitch=pitch)
    assert np.mean(drb.wind_speed[-100:]) == pytest.approx(expected, rel=8e-3)
