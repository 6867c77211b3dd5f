"""Issue 17, one truth: the steady inversion of a calibrated descriptor carries the
calibration's errors (its window scatter as the random error of a window mean, the level
error and the descriptor's standard errors as systematic), numbers worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from windval.config.aircraft import Quantity, TiltCalibration, load_aircraft
from windval.uas.baselines import steady_inversion
from windval.uas.calibration import set_model_gains
from windval.uas.models import linear_model, steady_tilt_gains


def _calibrated(level_deg: float | None):
    base = load_aircraft("3dr-solo-2018")
    ac = set_model_gains(base, 50.0, -50.0, k_x_se=0.0, k_y_se=0.0, note="test")
    tc = TiltCalibration(
        curve="linear",
        a=Quantity(value=50.0, se=0.0, units="m/s/rad"),
        b=Quantity(value=0.0, se=0.0, units="m/s"),
        average_s=10.0,
        residual_sigma=Quantity(value=0.3, units="m/s"),
        level_sigma=None if level_deg is None else Quantity(value=level_deg, units="deg"),
    )
    conv = ac.conventions.model_copy(update={"attitude_trim": {}})
    return ac.model_copy(update={"tilt_calibration": tc, "conventions": conv})


def test_the_steady_inversion_carries_the_calibration_errors():
    ac = _calibrated(0.5)
    assert steady_tilt_gains(linear_model(ac, 0.0)).k_x == pytest.approx(50.0)
    n = 200
    t = np.arange(n) * 0.1
    theta = np.full(n, 4.0 / 50.0)  # 4 m/s along the nose (heading north), in calm hover
    zero = np.zeros(n)
    est = steady_inversion(ac, t, zero, theta, zero, zero, zero, zero)
    assert np.allclose(est.wind_speed, 4.0)
    # the level error along the wind: k_x * 0.5 deg = 50 * 0.5 * pi / 180 = 0.4363 m/s (k_x
    # calibrated exactly, so the published SEs of X_theta and X_u are no longer counted)
    assert np.allclose(est.wind_speed_systematic_error, 50.0 * 0.5 * np.pi / 180.0)
    assert "theta_level" in est.systematic_sources
    # the random error: the calibration's 10-s scatter, correlated over its 10-s window
    assert np.allclose(est.eastward_wind_standard_error, 0.3)
    assert np.allclose(est.northward_wind_error_correlation_time, 10.0)


def test_an_uncalibrated_descriptor_has_no_random_error():
    base = load_aircraft("3dr-solo-2018")
    n = 50
    t = np.arange(n) * 0.1
    zero = np.zeros(n)
    est = steady_inversion(base, t, zero, np.full(n, 0.01), zero, zero, zero, zero)
    assert est.eastward_wind_standard_error is None
    assert est.systematic_components is not None


def test_drbwindpros_random_error_takes_the_larger_at_the_calibrations_window():
    # the filter's own error of a 10-s mean is var * tau / 10 (tau its integrated
    # correlation time); the calibration's window scatter is 0.3 m/s over 10 s: the larger
    # one is the random error at that window (both are the scatter of a window mean), never
    # their sum, and the per-sample error never drops below the filter's own
    from windval.uas.uncertainty import wind_errors

    ac = _calibrated(None)
    n = 6
    zero = np.zeros(n)
    v = np.array([0.04, 0.04, 1.0, 1.0, 0.6, 0.6])  # per sample, m2/s2
    tau = np.full(n, 1.0)  # s
    wn = np.array([2.0, 2.0, 2.0, 2.0, 2.0, np.nan])
    err = wind_errors(
        ac, wn=wn, we=zero, psi=zero, var_xy=np.stack([v, v], -1), tau_xy=(tau, tau),
        sigma_psi=0.0, dt=0.1, rates=np.array([0.0]), model_index=np.zeros(n, int),
        theta=zero, phi=zero,
    )  # fmt: skip
    cov, tau_n = err["cov_ne"], err["tau_n"]
    # 0.04 * 1 / 10 = 0.004 < 0.09: the calibration's, correlated over its window
    np.testing.assert_allclose(cov[:2, 0, 0], 0.09)
    np.testing.assert_allclose(tau_n[:2], 10.0)
    # 1.0 * 1 / 10 = 0.1 > 0.09: the filter's own, with its own correlation time
    np.testing.assert_allclose(cov[2:4, 0, 0], 1.0)
    np.testing.assert_allclose(tau_n[2:4], 1.0)
    # 0.6 / 10 = 0.06 < 0.09: per sample the filter's 0.6, correlated so that its 10-s
    # mean has the calibration's 0.09: tau = 10 * 0.09 / 0.6 = 1.5 s
    assert cov[4, 0, 0] == pytest.approx(0.6) and tau_n[4] == pytest.approx(1.5)
    # a sample without a wind keeps no calibration error of its own
    assert cov[5, 0, 0] == pytest.approx(0.6) and tau_n[5] == pytest.approx(1.0)
