"""Calibration: autocorrelation-aware standard errors, trim from offsets and from a
turning hover, and the honest transfer report on the real Crowe (2020) Solo data."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import scipy.stats
import xarray as xr

import windval
from windval.config.aircraft import load_aircraft
from windval.errors import ConfigError, DataError
from windval.simulate.linear import FlightPlan, simulate_flight
from windval.uas.calibration import (
    aligned_tilt_and_reference,
    apply_attitude_trim,
    apply_axis_gains,
    calibrate,
    calibration_transfer,
    complete_window_means,
    effective_sample_factor,
    fit_attitude_trim,
    fit_axis_gains,
)
from windval.uas.models import linear_model, steady_tilt_gains
from windval.uas.wind import estimate_wind

CROWE = "uas/crowe2020_solo_sonic/"
START = np.datetime64("2020-03-26T18:00:00", "ns")


@pytest.fixture(scope="module")
def solo():
    return load_aircraft("3dr-solo-2018")


def test_effective_sample_factor_of_known_processes():
    rng = np.random.default_rng(0)
    white = rng.standard_normal(4000)
    assert effective_sample_factor(None, white) < 1.2
    # AR(1) with phi = 0.8: the variance of a mean is (1 + phi) / (1 - phi) = 9 times larger
    ar = np.zeros(4000)
    for k in range(1, ar.size):
        ar[k] = 0.8 * ar[k - 1] + rng.standard_normal()
    assert effective_sample_factor(None, ar) == pytest.approx(9.0, rel=0.3)
    # a slope: x and e both AR(1) with 0.8 -> 1 + 2 sum 0.64^k = (1 + 0.64) / (1 - 0.64)
    x = np.zeros(4000)
    for k in range(1, x.size):
        x[k] = 0.8 * x[k - 1] + rng.standard_normal()
    assert effective_sample_factor(x, ar) == pytest.approx(1.64 / 0.36, rel=0.3)


def _turning_hover(solo, theta0, phi0, *, span_deg=360.0, n=3600, seed=0):
    """A steady hover in a constant wind whose heading turns slowly: the static relation
    of the model plus a body-fixed attitude offset and sensor noise."""
    g = steady_tilt_gains(linear_model(solo, 0.0))
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1.0
    psi = np.radians(span_deg) * t / t[-1]
    wn, we = -2.0, 1.5
    wx = np.cos(psi) * wn + np.sin(psi) * we
    wy = -np.sin(psi) * wn + np.cos(psi) * we
    pitch = wx / g.k_x + theta0 + np.radians(0.3) * rng.standard_normal(n)
    roll = wy / g.k_y + phi0 + np.radians(0.3) * rng.standard_normal(n)
    time = START + (t * 1e9).astype("timedelta64[ns]")
    return xr.Dataset(
        {
            "platform_roll": ("time", np.degrees(roll)),
            "platform_pitch": ("time", np.degrees(pitch)),
            "platform_yaw": ("time", np.degrees(psi) % 360),
            "velocity_north": ("time", 0.05 * rng.standard_normal(n)),
            "velocity_east": ("time", 0.05 * rng.standard_normal(n)),
        },
        coords={"time": time},
    )


def test_trim_from_a_turning_hover(solo):
    theta0, phi0 = np.radians(1.2), np.radians(-0.7)
    ds = _turning_hover(solo, theta0, phi0)
    fit = fit_attitude_trim(ds, solo, average_s=10.0, wind_block_s=600.0)
    assert fit.heading_span > 300
    assert abs(fit.theta - theta0) < 2.5 * fit.theta_se
    assert abs(fit.phi - phi0) < 2.5 * fit.phi_se
    assert fit.theta_se < np.radians(0.1)
    np.testing.assert_allclose(fit.wind_north, -2.0, atol=0.2)
    new = apply_attitude_trim(solo, fit, note="test")
    assert new.conventions.attitude_trim["theta"].si({}) == pytest.approx(fit.theta)
    assert new.conventions.attitude_trim["theta"].se == pytest.approx(np.degrees(fit.theta_se))
    with pytest.raises(DataError, match="heading covers only"):
        fit_attitude_trim(_turning_hover(solo, theta0, phi0, span_deg=40.0), solo)


def test_axis_gain_offsets_become_the_trim(solo):
    bias = np.radians(1.0)

    def wind(h):
        return np.full_like(h, 1.5), np.full_like(h, -2.0)

    sim = simulate_flight(solo, FlightPlan(hover_time=1800.0), wind=wind, seed=3, heading_deg=30)
    fix = np.isfinite(sim.vn)
    vn = np.interp(sim.time, sim.time[fix], sim.vn[fix])
    ve = np.interp(sim.time, sim.time[fix], sim.ve[fix])
    gains = fit_axis_gains(
        sim.time, sim.roll - bias, sim.pitch + bias, sim.yaw, vn, ve,
        sim.wind_north, sim.wind_east, average_s=30.0,
    )  # fmt: skip
    # trim = -offset / gain; at one heading it shares the gain's error (the 30-s gain is
    # 2 % low from the velocity lag, which puts the pitch trim 2.6 of its SEs off):
    # accurate to a few tenths of a degree, not to its SE - fit it from a turning hover
    assert gains.theta_trim == pytest.approx(-gains.c_x / gains.k_x)
    assert abs(gains.theta_trim - bias) < np.radians(0.2)
    assert abs(gains.phi_trim + bias) < np.radians(0.3)
    new = apply_axis_gains(solo, gains, note="test")
    trim = new.conventions.attitude_trim
    assert trim["theta"].value == pytest.approx(np.degrees(gains.theta_trim))
    assert trim["phi"].se == pytest.approx(np.degrees(gains.phi_trim_se))
    assert "attitude trim" in new.history[-1] and "steady gains" in new.history[-2]


def _crowe(samples, name, **options):
    state = windval.open_dataset(samples / CROWE / name, rate_hz=1.0, **options)
    raw = windval.open_dataset(samples / CROWE / name, raw=True, **options)
    ref = xr.Dataset(
        {"wind_speed": ("time", raw["reference_wind_speed"].values)},
        coords={"time": raw["time_reference"].values},
    )
    return state, ref


def test_calibration_transfer_both_ways_on_real_solo_data(samples):
    sets = {
        "march": _crowe(samples, "data_032620-concat-solo.csv"),
        "june": _crowe(samples, "drone_and_sonic_data_060320-concat-solo.csv", utc_offset=0),
    }
    df = calibration_transfer(sets, windows=(10.0, 60.0, 300.0))
    assert len(df) == 3 * 4
    row = df[(df.fit == "march") & (df.check == "june") & (df.window_s == 10.0)].iloc[0]
    back = df[(df.fit == "june") & (df.check == "march") & (df.window_s == 10.0)].iloc[0]
    # measured: March->June bias +0.43 m/s, RMSE 0.69; June->March bias -0.58, RMSE 0.81
    assert row.bias == pytest.approx(0.43, abs=0.05)
    assert back.bias == pytest.approx(-0.58, abs=0.05)
    assert row.rmse == pytest.approx(0.69, abs=0.05)
    assert back.rmse == pytest.approx(0.81, abs=0.05)
    # 10-s windows are autocorrelated: the honest SE is larger than the textbook one
    assert row.a_se > 1.2 * row.a_se_white and row.n_effective < 0.7 * row.n_fit
    # longer windows: a smaller RMSE, but the bias of the transfer stays
    long = df[(df.fit == "march") & (df.check == "june") & (df.window_s == 60.0)].iloc[0]
    assert long.rmse < row.rmse and abs(long.bias) > 0.3
    inside = df[(df.fit == df.check) & (df.window_s == 10.0)]
    assert np.allclose(inside.bias, 0.0, atol=1e-9)


def _another_days_wind(samples, state):
    """The Gill sonic of Cape Verde (2017), moved onto the UAS record: a real wind that the
    aircraft never felt, so no tilt curve can follow it."""
    gill = windval.open_dataset(samples / "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt")
    shift = gill["time"].values[0] - state["time"].values[0]
    return xr.Dataset({"wind_speed": gill["wind_speed"]}).assign_coords(
        time=gill["time"].values - shift
    )


def test_calibrate_refuses_a_fit_that_is_not_significant(samples, solo):
    # Finding 6: a = 1.592 ± 1.451, r 0.13 was written with no warning.
    march, _ = _crowe(samples, "data_032620-concat-solo.csv")
    ref = _another_days_wind(samples, march)
    with pytest.raises(DataError, match=r"tilt fit is not significant: a = -1\.9\d* ± 2\.0"):
        calibrate(march, ref, solo)
    new, report = calibrate(march, ref, solo, force=True)
    fit = report["tilt"]
    # the slope is an ordinary least-squares slope of the 10-s means (scipy as the oracle)
    t = (march["time"].values - march["time"].values[0]) / np.timedelta64(1, "s")
    _, _, speed, tilt = aligned_tilt_and_reference(march, ref)
    frame = pd.DataFrame({"x": np.sqrt(np.tan(tilt)), "y": speed, "w": np.floor(t / 10.0)})
    good = frame.groupby("w").filter(lambda g: g.notna().all().all())
    means = good.groupby("w").mean()
    assert len(means) == fit.n
    oracle = scipy.stats.linregress(means.x, means.y)
    assert fit.a == pytest.approx(oracle.slope, rel=1e-9)
    assert fit.a_se_white == pytest.approx(oracle.stderr, rel=1e-6)
    assert abs(fit.a) < 2 * fit.a_se
    assert report["tilt_weakness"] and new.tilt_calibration.source.startswith("NOT SIGNIFICANT")
    est = estimate_wind(march, new, "tilt")
    assert est.attrs["aircraft_warning"].startswith("Tilt calibration not significant: a = -1.9")


def test_a_tilt_only_calibration_calibrates_the_models_too_and_says_what_is_assumed(samples, solo):
    # Issue 17: a tilt-only calibration (the Crowe files have no heading) left the models
    # at the published gains (5.7-8.2 m/s per rad, 10x the Solo's real 57): DRBWindPro and
    # the steady inversion disagreed with the tilt method about the same aircraft.  Now
    # the models get the linear tilt fit's slope at every rate (isotropic) and the file
    # says which parts are calibrated and which assumed.
    march, march_ref = _crowe(samples, "data_032620-concat-solo.csv")
    new, report = calibrate(march, march_ref, solo, curve="linear")
    assert report["tilt_weakness"] is None and report["tilt"].a > 10 * report["tilt"].a_se
    assert report["axis_gains"] is None
    assert new.warning is None  # the published gains' warning: the models are calibrated
    tc = new.tilt_calibration
    assert any("isotropic" in c for c in tc.calibrated)
    assert any("X_theta" in a and "not identified" in a for a in tc.assumed)
    for rate in new.ascent_rates:
        g = steady_tilt_gains(linear_model(new, rate))
        assert g.k_x == pytest.approx(report["tilt"].a, rel=1e-9)
        assert g.k_y == pytest.approx(-report["tilt"].a, rel=1e-9)
    # the models reproduce the tilt curve on every calibration window
    assert report["steady_state_agreement"]["median"] < 0.02
    assert report["steady_state_agreement"]["largest"] < 0.10
    again, _ = calibrate(march, march_ref, new)
    assert again.warning is None
    bin344 = windval.open_dataset(
        samples / "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"
    )
    model = estimate_wind(bin344, new, "drbwindpro")
    assert "aircraft_warning" not in model.attrs


@pytest.mark.parametrize(
    ("average_s", "match"),
    [
        (float("nan"), "positive number of seconds, not nan"),
        (0.0, "positive number of seconds"),
        (0.001, r"shorter than two samples of the reference \(one every 1 s\); average over 2 s"),
    ],
)
def test_calibrate_refuses_windows_without_two_samples(samples, solo, average_s, match):
    # Findings 8 and 12: nan gave an internal error, 0.001 s on 1 Hz data "2445 windows".
    march, march_ref = _crowe(samples, "data_032620-concat-solo.csv")
    with pytest.raises(ConfigError, match=match):
        calibrate(march, march_ref, solo, average_s=average_s)


@pytest.mark.parametrize(("fit_on", "check_on"), [("mar", "jun"), ("jun", "mar")])
def test_tilt_standard_error_covers_the_cross_day_errors(samples, solo, fit_on, check_on):
    # Issue 17: the tilt method had no SE. Calibrated at 60 s on one Crowe day, checked on
    # the other: +-2 SE (random: the half-width holding 68 % of the fit's window residuals;
    # systematic: the parameter covariance and the assumed 0.5 deg day-to-day level) covers
    # >= 90 % of the 60-s errors both ways. The level SE was chosen on this check
    # (docs/estimator.md 5); June -> March covers 37 of 39 windows (95 %).
    days = {
        "mar": _crowe(samples, "data_032620-concat-solo.csv"),
        "jun": _crowe(samples, "drone_and_sonic_data_060320-concat-solo.csv", utc_offset=0),
    }
    new, _ = calibrate(*days[fit_on], solo, curve="linear", average_s=60.0)
    state, ref = days[check_on]
    est = estimate_wind(state, new, "tilt")
    ts, _, ref_speed, _ = aligned_tilt_and_reference(state, ref)
    speed, rand, sys_, r = complete_window_means(
        ts, est["wind_speed"].values, est["wind_speed_standard_error"].values,
        est["wind_speed_systematic_error"].values, ref_speed, window=60.0,
    )  # fmt: skip
    err = speed - r
    se = np.hypot(rand, sys_)
    assert err.size > 30
    assert np.mean(np.abs(err) <= 2 * se) >= 0.9
    assert np.sqrt(np.mean(err**2)) > 0.4  # the target the cross-day bias does not allow


def test_the_scatters_growth_is_measured_about_the_fit_not_each_halfs_median():
    """A curve that misses the drag's shape leaves the faster half's windows off zero: an
    estimate at that speed is off by as much, so the scatter counts it. By hand: the slower
    half (2 m/s) at +-0.06 m/s, the faster half (5 m/s) all +0.12 m/s (no scatter about its
    own median): s1 = 1.4826 x 0.06 = 0.088956, s2 = 1.4826 x 0.12 = 0.177912,
    rel² = (s2² - s1²) / (5² - 2²) = 0.00113045, floor² = s1² - 4 rel² = 0.00339136."""
    from windval.uas.calibration.stats import scatter_by_speed

    speed = np.r_[np.full(20, 2.0), np.full(20, 5.0)]
    residual = np.r_[np.tile([0.06, -0.06], 10), np.full(20, 0.12)]
    floor, rel = scatter_by_speed(speed, residual)
    assert rel == pytest.approx(np.sqrt(0.00113045), rel=1e-5)
    assert floor == pytest.approx(np.sqrt(0.00339136), rel=1e-5)
    # a faster half that scatters less: no growth, the whole fit's scatter about zero
    floor, rel = scatter_by_speed(speed, np.r_[np.full(20, 0.12), np.tile([0.06, -0.06], 10)])
    assert rel == 0.0 and floor == pytest.approx(1.4826 * 0.09, rel=1e-9)


def test_interval_sigma_is_the_half_width_holding_one_sigma_of_the_values():
    """By hand: |z| sorted 0.2, 0.5, 1, 2, 3; the one-sigma share of scipy's normal,
    0.682689, is at position 4 x 0.682689 = 2.73076, between 1 and 2: 1.73076. For a large
    Gaussian sample it is its sigma (1.96-sigma: 95 %)."""
    from scipy.stats import norm

    from windval.uas.calibration.stats import interval_sigma

    assert interval_sigma(np.array([-1.0, 0.5, 2.0, -0.2, 3.0, np.nan])) == pytest.approx(
        1 + 4 * (norm.cdf(1) - norm.cdf(-1)) - 2, rel=1e-12
    )
    z = np.random.default_rng(1).normal(0.0, 0.3, 200_000)
    assert interval_sigma(z) == pytest.approx(0.3, rel=0.01)
    assert np.isnan(interval_sigma(np.array([np.nan])))
