"""Hover accuracy and the uncertainty of window means (docs/estimator.md, hover accuracy).

Oracles: the trim is a change of the attitude's zero, so an estimate of a flight whose
attitude and commands both carry a level error, with that error as the trim, is the
estimate of the flight without it (exactly: the filter is linear); the variance of the mean
of a first-order autoregressive series is worked by hand as the double sum
``sigma^2 / n^2 sum_ij a^|i-j|`` (scipy's Toeplitz matrix); and the random error of a mean
of the filter's wind error with Gauss-Markov measurement noise is measured on the filter's
own discrete model driven by such noise (the error model never sees the simulated errors).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import toeplitz
from scipy.signal import lfilter

from windval.config.aircraft import Quantity, load_aircraft
from windval.simulate.linear import FlightPlan, simulate_flight
from windval.uas.drbwindpro import drbwindpro, wind_process_noise
from windval.uas.kalman import ObserverNoise, estimation_system, kalman_filter
from windval.uas.models import augmented_model, linear_model
from windval.uas.uncertainty import correlated_noise_factor, error_model


@pytest.fixture(scope="module")
def solo():
    return load_aircraft("3dr-solo-2018")


def _estimate(ac, sim, droll=0.0, dpitch=0.0):
    return drbwindpro(
        ac, sim.time, sim.roll + droll, sim.pitch + dpitch, sim.yaw, sim.p, sim.q, sim.r,
        sim.vn, sim.ve, sim.vd, d_roll=sim.d_roll + droll, d_pitch=sim.d_pitch + dpitch,
        throttle=sim.throttle,
    )  # fmt: skip


def test_a_level_error_on_attitude_and_commands_is_removed_by_the_trim(solo):
    """The autopilot flies its attitude estimate onto the command: a level error is in both
    (the twin's 0.3-deg attitude bias). With it as the trim, the estimate is unchanged;
    trimming the attitude alone (the old behaviour) moved a 300-s hover mean by about the
    k * trim the seed-0 hovers read high by."""
    sim = simulate_flight(solo, FlightPlan(hover_time=300.0), seed=3)
    ref = _estimate(solo, sim)
    roll0, pitch0 = np.radians(0.3), np.radians(-0.4)
    trimmed = solo.model_copy(deep=True)
    trimmed.conventions.attitude_trim["phi"] = Quantity(value=0.3, se=0.05, units="deg")
    trimmed.conventions.attitude_trim["theta"] = Quantity(value=-0.4, se=0.05, units="deg")
    got = _estimate(trimmed, sim, roll0, pitch0)
    np.testing.assert_allclose(got.eastward_wind, ref.eastward_wind, atol=1e-9)
    np.testing.assert_allclose(got.northward_wind, ref.northward_wind, atol=1e-9)


def test_correlated_noise_factor_is_the_variance_of_an_ar1_mean_by_hand():
    dt, tau, n = 0.1, 1.0, 3000
    a = np.exp(-dt / tau)
    # var(mean) = sigma^2 / n^2 * sum_ij a^|i-j| (sigma = 1): the double sum, by brute force
    exact = toeplitz(a ** np.arange(n)).sum() / n**2
    assert correlated_noise_factor(dt, tau) / n == pytest.approx(exact, rel=0.01)
    assert correlated_noise_factor(dt, tau) == pytest.approx((1 + a) / (1 - a), rel=1e-12)
    assert correlated_noise_factor(dt, 0.0) == 1.0


@pytest.mark.slow
def test_random_error_of_a_mean_with_gauss_markov_measurement_noise(solo):
    """The filter's model, its measurements with 1-s Gauss-Markov noise of the descriptor's
    sigma; the scatter of 60-s means of the wind error against what error_model predicts
    (variance x integrated autocorrelation / samples), with and without the correlation.
    The factor itself holds channel by channel (19-20 measured for 20.0 predicted)."""
    dt = 0.1
    noise = ObserverNoise.from_aircraft(solo)
    aug = augmented_model(linear_model(solo, 0.0), "reduced")
    sysd = estimation_system(aug, noise, wind_process_noise(solo, noise, dt, None, None, None))
    sysd = sysd.discretize(dt)
    rng = np.random.default_rng(1)
    n, m = 60000, 600  # 100 windows of 60 s
    a = np.exp(-dt / 1.0)
    r_sd = np.sqrt(np.diag(sysd.R))
    v = lfilter([np.sqrt(1 - a * a)], [1.0, -a], rng.standard_normal((n, 9)), axis=0) * r_sd
    zs = np.zeros((n, 9)) + v  # truth at rest, no wind: the error is the estimate
    est = kalman_filter(sysd, zs, x0=np.zeros(12))
    em = error_model(sysd, aug, noise, 1, lag=12)
    white = error_model(sysd, aug, noise, 1, lag=12, measurement_correlation_s=0.0)
    for axis, i in (("x", 9), ("y", 10)):
        means = est.x[:, i].reshape(-1, m).mean(axis=1)
        measured = np.var(means)
        predicted = em.wind_r[axis][0] * em.tau_r[axis][0] / m
        # cautious, not exact: the per-axis channel split of error_model overstates the
        # white-noise correlation time (2.3 samples against 1.5 measured on this model)
        assert 0.4 * predicted <= measured <= 1.2 * predicted
        # the white-noise model is a factor ~20 too small for the mean
        assert white.wind_r[axis][0] * white.tau_r[axis][0] / m < 0.2 * measured
