"""Calibrating an aircraft against a reference anemometer.

The published 3DR Solo models imply 7–10° of steady tilt per m/s of wind; real
Solo data beside a sonic anemometer show about 1° per m/s. Calibration is what
ties a user's aircraft to real wind:

* :func:`fit_tilt_curve` fits the tilt method's speed curve
  ``speed = a·sqrt(tan(tilt)) + b`` (or ``a·tilt + b``) with standard errors, from
  a hover beside a reference anemometer (attitude only; no heading needed).
* :func:`fit_axis_gains` fits the steady tilt-to-wind gains per axis
  (``W_x − V_x = k_x·θ + c_x``, ``W_y − V_y = k_y·φ + c_y`` in the heading frame)
  when heading and velocity are logged, and :func:`apply_axis_gains` scales the
  models' drag derivatives ``X_u``, ``Y_v`` so that their steady gains
  ``X_θ/X_u``, ``Y_φ/Y_v`` match.
* :func:`calibrate` runs either on a UAS state dataset and a reference wind, and
  returns a new aircraft descriptor with the fit and its uncertainty recorded; the
  offsets of the per-axis fit become the descriptor's ``attitude_trim`` (a 1 deg trim
  error is about 1 m/s of bias once the gains are about 57 m/s per rad).
* :func:`fit_attitude_trim` fits the trim from a hover whose heading turns (no
  reference needed: a body-fixed offset turns with the aircraft, the wind does not).
* :func:`calibration_transfer` reports a calibration honestly: fitted on one data set,
  checked on another and back, per averaging window, bias and RMSE apart.

Standard errors account for autocorrelated windows: consecutive window means of a
hover are not independent (the wind and the aircraft's response have memories of tens
of seconds), so the textbook least-squares errors are inflated by the effective sample
size (Bartlett's factor ``1 + 2 sum_k rho_x(k) rho_e(k)`` for a slope, ``1 + 2 sum_k
rho_e(k)`` for an offset, summed while both autocorrelations are positive).

All functions are pure (no file access); ``windval calibrate`` wraps them.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd
import xarray as xr

from windval.config.aircraft import Aircraft, Quantity, TiltCalibration
from windval.errors import ConfigError, DataError
from windval.state.segments import segment_flight
from windval.uas.models import linear_model, static_inversion

__all__ = [
    "TiltFit",
    "AxisGains",
    "tilt_angle",
    "complete_window_means",
    "fit_tilt_curve",
    "tilt_speed",
    "fit_axis_gains",
    "apply_axis_gains",
    "set_model_gains",
    "steady_state_agreement",
    "calibrate",
    "evaluate_tilt",
    "aligned_tilt_and_reference",
    "TrimFit",
    "fit_attitude_trim",
    "apply_attitude_trim",
    "calibration_transfer",
    "Flight",
    "calibrate_flights",
    "calibration_summary",
    "CLIMB_BINS",
    "effective_sample_factor",
    "slope_weakness",
    "tilt_calibration_weakness",
    "MIN_T_RATIO",
]

#: A fitted slope (the tilt curve's ``a``, an axis gain ``k``) is significant when it is at
#: least this many (autocorrelation-corrected) standard errors away from zero, with the
#: physical sign: about the two-sided 95 % level.
MIN_T_RATIO = 2.0

_MODELS_NOT_CALIBRATED = "The models are not calibrated"

#: Assumed day-to-day standard error of the attitude's level [deg] (IMU level, trim,
#: payload): the tilt estimate's systematic error no single day's fit can see.  0.5 deg
#: makes +-2 SE cover >= 90 % of the Crowe Solo's cross-day 60-s errors both ways (100 %
#: March->June, 95 % June->March; chosen on that check, so not tested by it; on the data
#: set's second aircraft, the "mav", it covers 100 % / 85 %): docs/estimator.md section 5.
DEFAULT_LEVEL_SIGMA_DEG = 0.5

Curve = Literal["sqrt_tan", "linear"]


@dataclass(frozen=True)
class TiltFit:
    """A fitted tilt-to-speed curve.

    Attributes
    ----------
    curve : str
        ``sqrt_tan`` (speed = a·sqrt(tan(tilt)) + b) or ``linear`` (a·tilt + b).
    a, b : float
        Coefficients [m/s; for ``linear`` a is m/s per rad].
    a_se, b_se : float
        Their standard errors, corrected for autocorrelated windows.
    a_se_white, b_se_white : float
        The textbook least-squares standard errors (white residuals assumed).
    n_effective : float
        Effective number of independent windows of the slope.
    rmse, bias, r : float
        In-sample RMSE [m/s], mean error [m/s] and correlation of the fit.
    n : int
        Number of averaging windows used.
    average_s : float
        Averaging window [s].
    """

    curve: str
    a: float
    b: float
    a_se: float
    b_se: float
    rmse: float
    bias: float
    r: float
    n: int
    average_s: float
    a_se_white: float = float("nan")
    b_se_white: float = float("nan")
    n_effective: float = float("nan")
    ab_cov: float = float("nan")

    def weakness(self) -> str | None:
        """Why the fit is not significant (:func:`slope_weakness` of ``a``), else None."""
        return slope_weakness("a", self.a, self.a_se, sign=1.0, r=self.r)

    @property
    def degrees_per_ms(self) -> float:
        """Tilt per m/s of wind at 5 m/s [deg/(m/s)], for comparison with the models."""
        speeds = np.array([4.5, 5.5])
        if self.curve == "linear":
            tilt = (speeds - self.b) / self.a
        else:
            tilt = np.arctan(np.clip((speeds - self.b) / self.a, 0, None) ** 2)
        return float(np.degrees(np.diff(tilt)[0]))


@dataclass(frozen=True)
class AxisGains:
    """Fitted steady tilt-to-wind gains per heading-frame axis.

    Attributes
    ----------
    k_x, k_y : float
        Gains [m/s per rad]: ``W_x − V_x = k_x θ + c_x``, ``W_y − V_y = k_y φ + c_y``.
    k_x_se, k_y_se : float
        Standard errors [m/s per rad] (autocorrelation-corrected).
    c_x, c_y : float
        Offsets [m/s] (attitude trim, mounting): ``theta_0 = -c_x/k_x``.
    n : int
        Windows used.
    theta_trim, phi_trim : float
        The attitude trim the offsets imply [rad].
    theta_trim_se, phi_trim_se : float
        Their standard errors [rad].
    """

    k_x: float
    k_y: float
    k_x_se: float
    k_y_se: float
    c_x: float
    c_y: float
    n: int
    theta_trim: float = 0.0
    phi_trim: float = 0.0
    theta_trim_se: float = float("nan")
    phi_trim_se: float = float("nan")


def slope_weakness(
    name: str, value: float, se: float | None, *, sign: float, r: float | None = None
) -> str | None:
    """Why a fitted slope is not significant, or None when it is.

    A slope is significant when it has the physical ``sign`` and lies at least
    :data:`MIN_T_RATIO` standard errors from zero (the standard errors of this module are
    corrected for autocorrelated windows, so this is a test on the effective number of
    independent windows).

    Parameters
    ----------
    name : str
        The slope's name in the message (``a``, ``k_x``).
    value, se : float
        The slope and its standard error (None or NaN: not testable, None returned).
    sign : float
        +1 or -1: the sign physics requires (more wind, more tilt).
    r : float, optional
        Correlation of the fit, quoted in the message.

    Returns
    -------
    str or None

    Examples
    --------
    >>> slope_weakness("a", 1.592, 1.951, sign=1.0, r=0.13)
    'a = 1.592 ± 1.951 is within 2 standard errors of zero (r 0.13)'
    >>> slope_weakness("a", -9.4, 4.1, sign=1.0)
    'a = -9.4 ± 4.1 has the wrong sign (less tilt in more wind)'
    >>> slope_weakness("a", 22.3, 1.5, sign=1.0) is None
    True
    """
    if se is None or not np.isfinite(se) or not np.isfinite(value):
        return None
    corr = f" (r {r:.2f})" if r is not None and np.isfinite(r) else ""
    if abs(value) < MIN_T_RATIO * se:
        within = f"within {MIN_T_RATIO:g} standard errors of zero"
        return f"{name} = {value:.4g} ± {se:.4g} is {within}{corr}"
    if value * sign <= 0:
        return f"{name} = {value:.4g} ± {se:.4g} has the wrong sign (less tilt in more wind){corr}"
    return None


def tilt_calibration_weakness(calibration: TiltCalibration | None) -> str | None:
    """:func:`slope_weakness` of a descriptor's tilt calibration (None without one)."""
    if calibration is None:
        return None
    return slope_weakness("a", calibration.a.value, calibration.a.se, sign=1.0)


def tilt_angle(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Tilt of the thrust axis from the vertical [rad]: ``arccos(cos φ cos θ)``."""
    return np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))


def complete_window_means(
    time_s: np.ndarray, *columns: np.ndarray, window: float
) -> list[np.ndarray]:
    """Means of each column over consecutive windows; windows with any NaN are dropped.

    Arrays on seconds from the first sample, for the calibration fits (the UTC-aligned block
    averages of datasets are :func:`windval.validation.averages.block_average`).

    Parameters
    ----------
    time_s : array_like
        Time [s].
    *columns : array_like
        Series on ``time_s``.
    window : float
        Window length [s].

    Returns
    -------
    list of numpy.ndarray
        The window means, one array per column.
    """
    t = np.asarray(time_s, dtype=np.float64)
    idx = np.floor((t - t[0]) / window).astype(np.int64)
    out = []
    valid = np.ones(idx.max() + 1, dtype=bool)
    counts = np.bincount(idx, minlength=valid.size)
    for col in columns:
        c = np.asarray(col, dtype=np.float64)
        bad = np.bincount(idx, weights=~np.isfinite(c), minlength=valid.size) > 0
        valid &= ~bad
    valid &= counts > 0
    for col in columns:
        c = np.nan_to_num(np.asarray(col, dtype=np.float64))
        sums = np.bincount(idx, weights=c, minlength=valid.size)
        out.append((sums / np.maximum(counts, 1))[valid])
    return out


def _autocorrelation(v: np.ndarray, max_lag: int) -> np.ndarray:
    v = np.asarray(v, float) - np.mean(v)
    den = float(v @ v)
    if den <= 0 or v.size < 3:
        return np.zeros(0)
    return np.array([float(v[:-k] @ v[k:]) / den for k in range(1, min(max_lag, v.size - 1) + 1)])


def effective_sample_factor(x: np.ndarray | None, residual: np.ndarray) -> float:
    """Variance inflation of a least-squares slope (``x`` given) or mean (``x`` None)
    from autocorrelated residuals: ``1 + 2 sum_k rho_x(k) rho_e(k)`` (Bartlett), the sum
    truncated by Geyer's initial positive sequence (pairs of lags while their sum stays
    positive); at least 1.

    Examples
    --------
    >>> import numpy as np
    >>> e = np.repeat(np.random.default_rng(0).standard_normal(500), 4)  # blocks of 4
    >>> 3.0 < effective_sample_factor(None, e) < 5.0
    True
    """
    n = np.asarray(residual).size
    lag = max(2, n // 4)
    re = _autocorrelation(residual, lag)
    rx = np.ones_like(re) if x is None else _autocorrelation(x, lag)[: re.size]
    prod = np.concatenate([[1.0], rx[: re.size] * re[: rx.size]])  # lag 0 .. L
    total = -1.0  # sum over pairs (rho_2m + rho_2m+1) counts lag 0 once in 1 + 2 sum
    for m in range(0, prod.size - 1, 2):
        pair = prod[m] + prod[m + 1]
        if pair <= 0:
            break
        total += 2.0 * pair
    return float(max(1.0, total))


def _ols(x: np.ndarray, y: np.ndarray) -> dict[str, object]:
    """``y = a x + b``: coefficients, white and autocorrelation-corrected covariance."""
    a_mat = np.column_stack([x, np.ones_like(x)])
    coef, *_ = np.linalg.lstsq(a_mat, y, rcond=None)
    res = y - a_mat @ coef
    dof = max(x.size - 2, 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(a_mat.T @ a_mat)
    f_a = effective_sample_factor(x, res)
    f_b = effective_sample_factor(None, res)
    scale = np.sqrt(np.array([f_a, f_b]))
    return {
        "a": float(coef[0]),
        "b": float(coef[1]),
        "cov_white": cov,
        "cov": cov * np.outer(scale, scale),
        "residual": res,
        "n_effective": float(x.size / f_a),
    }


def _regressor(tilt: np.ndarray, curve: str) -> np.ndarray:
    if curve == "sqrt_tan":
        return np.sqrt(np.tan(tilt))
    if curve == "linear":
        return tilt
    raise ValueError(f"unknown curve {curve!r}")


def tilt_speed(fit: TiltFit | TiltCalibration, tilt: np.ndarray) -> np.ndarray:
    """Wind speed [m/s] from tilt [rad] with a fitted or stored calibration."""
    if isinstance(fit, TiltCalibration):
        a, b, curve = fit.a.value, fit.b.value, fit.curve
    else:
        a, b, curve = fit.a, fit.b, fit.curve
    return a * _regressor(np.asarray(tilt, dtype=np.float64), curve) + b


def fit_tilt_curve(
    time_s: np.ndarray,
    tilt: np.ndarray,
    speed: np.ndarray,
    *,
    curve: Curve = "sqrt_tan",
    average_s: float = 10.0,
) -> TiltFit:
    """Fit the tilt method's speed curve to a reference wind speed.

    Parameters
    ----------
    time_s : array_like
        Time [s] of both series (already aligned).
    tilt : array_like
        Tilt from the vertical [rad].
    speed : array_like
        Reference wind speed [m/s].
    curve : {"sqrt_tan", "linear"}
    average_s : float
        Both series are averaged over windows of this length before fitting [s].

    Returns
    -------
    TiltFit

    Raises
    ------
    DataError
        With fewer than 5 complete windows.
    """
    reg, ref = complete_window_means(
        time_s, _regressor(np.asarray(tilt, float), curve), speed, window=average_s
    )
    if reg.size < 5:
        raise DataError(f"only {reg.size} complete {average_s:g}-s windows; need at least 5")
    fit = _ols(reg, ref)
    res = fit["residual"]
    cov, white = fit["cov"], fit["cov_white"]
    r = float(np.corrcoef(reg, ref)[0, 1]) if np.std(reg) > 0 and np.std(ref) > 0 else float("nan")
    return TiltFit(
        curve=curve,
        a=fit["a"],
        b=fit["b"],
        a_se=float(np.sqrt(cov[0, 0])),
        b_se=float(np.sqrt(cov[1, 1])),
        rmse=float(np.sqrt(np.mean(res**2))),
        bias=float(np.mean(-res)),
        r=r,
        n=int(reg.size),
        average_s=float(average_s),
        a_se_white=float(np.sqrt(white[0, 0])),
        b_se_white=float(np.sqrt(white[1, 1])),
        n_effective=fit["n_effective"],
        ab_cov=float(cov[0, 1]),
    )


def evaluate_tilt(
    fit: TiltFit, time_s: np.ndarray, tilt: np.ndarray, speed: np.ndarray
) -> dict[str, float]:
    """Error of a tilt calibration against a reference on other data.

    Parameters
    ----------
    fit : TiltFit
    time_s, tilt, speed : array_like
        As for :func:`fit_tilt_curve`; averaged over the fit's window.

    Returns
    -------
    dict
        ``rmse`` and ``bias`` (estimate − reference) [m/s], ``r``, ``n`` windows,
        ``mean_reference`` [m/s].
    """
    est_speed = tilt_speed(fit, np.asarray(tilt, float))
    e, ref = complete_window_means(time_s, est_speed, speed, window=fit.average_s)
    err = e - ref
    r = float(np.corrcoef(e, ref)[0, 1]) if e.size > 2 else float("nan")
    return {
        "rmse": float(np.sqrt(np.mean(err**2))),
        "bias": float(np.mean(err)),
        "r": r,
        "n": int(e.size),
        "mean_reference": float(np.mean(ref)),
    }


def fit_axis_gains(
    time_s: np.ndarray,
    roll: np.ndarray,
    pitch: np.ndarray,
    yaw: np.ndarray,
    vn: np.ndarray,
    ve: np.ndarray,
    wind_north: np.ndarray,
    wind_east: np.ndarray,
    *,
    average_s: float = 10.0,
) -> AxisGains:
    """Fit the steady tilt-to-wind gains per heading-frame axis.

    Parameters
    ----------
    time_s : array_like
        Time [s].
    roll, pitch, yaw : array_like
        Attitude [rad].
    vn, ve : array_like
        Inertial velocity [m/s].
    wind_north, wind_east : array_like
        Reference wind, moving-towards components [m/s].
    average_s : float
        Averaging window [s].

    Returns
    -------
    AxisGains
    """
    c, s = np.cos(yaw), np.sin(yaw)
    wx = c * wind_north + s * wind_east - (c * vn + s * ve)
    wy = -s * wind_north + c * wind_east - (-s * vn + c * ve)
    theta, wxm, phi, wym = complete_window_means(time_s, pitch, wx, roll, wy, window=average_s)
    if theta.size < 5:
        raise DataError(f"only {theta.size} complete {average_s:g}-s windows; need at least 5")
    fx, fy = _ols(theta, wxm), _ols(phi, wym)
    trims = [_trim_of(f) for f in (fx, fy)]
    return AxisGains(
        k_x=fx["a"],
        k_y=fy["a"],
        k_x_se=float(np.sqrt(fx["cov"][0, 0])),
        k_y_se=float(np.sqrt(fy["cov"][0, 0])),
        c_x=fx["b"],
        c_y=fy["b"],
        n=int(theta.size),
        theta_trim=trims[0][0],
        theta_trim_se=trims[0][1],
        phi_trim=trims[1][0],
        phi_trim_se=trims[1][1],
    )


def _trim_of(fit: dict[str, object]) -> tuple[float, float]:
    """Trim angle ``-c/k`` of a fit ``W - V = k angle + c`` and its standard error."""
    k, c, cov = fit["a"], fit["b"], fit["cov"]
    if k == 0:
        return 0.0, float("nan")
    var = cov[1, 1] / k**2 + c**2 * cov[0, 0] / k**4 - 2 * c * cov[0, 1] / k**3
    return float(-c / k), float(np.sqrt(max(var, 0.0)))


def set_model_gains(
    aircraft: Aircraft,
    k_x: float,
    k_y: float,
    *,
    k_x_se: float | None,
    k_y_se: float | None,
    note: str,
) -> Aircraft:
    """Set every rate's ``X_u`` and ``Y_v`` so that each model's steady gains *are* the
    calibrated ones.

    One truth per aircraft: the calibration measured one tilt-to-wind relation, so every
    ascent-rate model gets it, in the descriptor's velocity frame (``body``:
    ``X_θ/X_u + V_zeq = k_x``, ``Y_φ/Y_v − V_zeq = k_y``; ``heading``: ``X_θ/X_u = k_x``).
    Scaling each rate's published ratio by the hover's factor would keep the published
    rate-to-rate differences (5.7 to 8.2 m/s per rad for the Solo's k_x), which no
    calibration measured. ``X_θ``, ``Y_φ`` and every other derivative stay as they were
    (assumed, not calibrated): at steady state only the ratios matter.

    Parameters
    ----------
    aircraft : Aircraft
        The base descriptor.
    k_x, k_y : float
        Calibrated steady gains [m/s per rad] (``k_x > 0``, ``k_y < 0``).
    k_x_se, k_y_se : float or None
        Their standard errors [m/s per rad], carried to ``X_u``/``Y_v`` relatively.
    note : str
        Recorded in the history.

    Returns
    -------
    Aircraft
    """
    body = aircraft.conventions.frame == "body"
    new = aircraft
    changed = []
    for rate in aircraft.ascent_rates:
        p = aircraft.parameters(rate)
        for name, num, k, k_se, shift in (
            ("X_u", "X_theta", k_x, k_x_se, -rate),
            ("Y_v", "Y_phi", k_y, k_y_se, rate),
        ):
            target = k + (shift if body else 0.0)
            if target == 0 or num not in p:
                raise DataError(f"{aircraft.name}: no steady gain {k:.3g} at {rate:g} m/s")
            old = p[name]
            factor = old.si() / old.value if old.value else 1.0  # units of the old entry
            value = p[num].si() / target / factor
            se = abs(value) * k_se / abs(k) if k_se is not None and np.isfinite(k_se) else None
            new = new.with_parameter(rate, name, value, se=se)
            changed.append(f"{name}({rate:g}) {old.value:.4g} -> {value:.4g}")
    return new.model_copy(
        update={
            "history": [
                *new.history,
                f"{note}: steady gains k_x {k_x:.4g}, k_y {k_y:.4g} m/s/rad at every ascent "
                f"rate ({'; '.join(changed)}); X_theta, Y_phi and the attitude, plunge and "
                "yaw derivatives are the base's (assumed, not calibrated)",
            ]
        }
    )


def apply_axis_gains(aircraft: Aircraft, gains: AxisGains, *, note: str) -> Aircraft:
    """Give every rate's model the fitted steady gains, and the offsets as the trim.

    Parameters
    ----------
    aircraft : Aircraft
        The base descriptor.
    gains : AxisGains
        Fitted gains; every ascent rate gets the same (:func:`set_model_gains`).
    note : str
        Recorded in the new descriptor's history.

    Returns
    -------
    Aircraft
        A new descriptor (``X_u``, ``Y_v`` changed; ``X_θ``, ``Y_φ`` unchanged).
    """
    new = set_model_gains(
        aircraft, gains.k_x, gains.k_y, k_x_se=gains.k_x_se, k_y_se=gains.k_y_se,
        note=f"{note} (fitted k_x {gains.k_x:.3g}±{gains.k_x_se:.2g}, k_y "
        f"{gains.k_y:.3g}±{gains.k_y_se:.2g} m/s/rad from {gains.n} windows)",
    )  # fmt: skip
    if np.isfinite(gains.theta_trim_se) and np.isfinite(gains.phi_trim_se):
        new = _with_trim(new, gains.theta_trim, gains.phi_trim, gains.theta_trim_se,
                         gains.phi_trim_se, note)  # fmt: skip
    return new


def _with_trim(
    aircraft: Aircraft, theta: float, phi: float, theta_se: float, phi_se: float, note: str
) -> Aircraft:
    """Copy with ``conventions.attitude_trim`` set (degrees, with standard errors)."""
    trim = {
        "phi": Quantity(value=float(np.degrees(phi)), se=float(np.degrees(phi_se)),
                        units="deg", note=note),
        "theta": Quantity(value=float(np.degrees(theta)), se=float(np.degrees(theta_se)),
                          units="deg", note=note),
    }  # fmt: skip
    conv = aircraft.conventions.model_copy(update={"attitude_trim": trim})
    hist = (
        f"attitude trim phi {np.degrees(phi):+.3f} ± {np.degrees(phi_se):.3f} deg, "
        f"theta {np.degrees(theta):+.3f} ± {np.degrees(theta_se):.3f} deg ({note})"
    )
    return aircraft.model_copy(update={"conventions": conv, "history": [*aircraft.history, hist]})


@dataclass(frozen=True)
class TrimFit:
    """Attitude trim fitted from a hover with a turning heading.

    Attributes
    ----------
    theta, phi : float
        Trim (calm-air level attitude) [rad].
    theta_se, phi_se : float
        Standard errors [rad] (autocorrelation-corrected).
    heading_span : float
        Range of headings covered [deg].
    n : int
        Windows used.
    wind_north, wind_east : ndarray
        Wind fitted per block [m/s] (a by-product).
    rmse : float
        Residual of the fit [m/s].
    """

    theta: float
    phi: float
    theta_se: float
    phi_se: float
    heading_span: float
    n: int
    wind_north: np.ndarray
    wind_east: np.ndarray
    rmse: float


def fit_attitude_trim(
    uas: xr.Dataset,
    aircraft: Aircraft,
    *,
    ascent_rate: float = 0.0,
    average_s: float = 2.0,
    wind_block_s: float = 60.0,
    min_heading_span: float = 90.0,
) -> TrimFit:
    """Fit the attitude trim from a hover whose heading turns (no reference needed).

    In a steady hover ``k_x (theta - theta_0) = W_x - V_x`` and ``k_y (phi - phi_0) =
    W_y - V_y`` (heading frame, gains of the aircraft's model).  The wind is fixed to
    the earth and turns in the heading frame as the aircraft yaws; a trim offset turns
    with the aircraft.  With ``W_N, W_E`` constant over blocks of ``wind_block_s`` the
    least-squares fit of both axes together separates them.

    Parameters
    ----------
    uas : xarray.Dataset
        UAS state (attitude, heading, velocity).
    aircraft : Aircraft
        Its hover model supplies ``k_x``, ``k_y`` (calibrated gains are best).
    ascent_rate : float
        Model rate to use.
    average_s : float
        Averaging window of the equations [s].
    wind_block_s : float
        Length over which the wind is taken as constant [s].
    min_heading_span : float
        Least range of headings [deg]; below it the trim cannot be told from the wind.

    Returns
    -------
    TrimFit

    Raises
    ------
    DataError
        Without heading or velocity, or when the heading turns less than
        ``min_heading_span``.
    """
    need = ("platform_roll", "platform_pitch", "platform_yaw", "velocity_north", "velocity_east")
    missing = [v for v in need if v not in uas]
    if missing:
        raise DataError(f"fitting the trim needs {', '.join(missing)}")
    t = uas["time"].values
    ts = (t - t[0]).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    roll = np.radians(uas["platform_roll"].values.astype(float))
    pitch = np.radians(uas["platform_pitch"].values.astype(float))
    yaw = np.radians(uas["platform_yaw"].values.astype(float))
    vn = uas["velocity_north"].values.astype(float)
    ve = uas["velocity_east"].values.astype(float)
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = c * vn + s * ve, -s * vn + c * ve
    block = np.floor(ts / wind_block_s)
    th, ph, vxm, vym, cm, sm, bm = complete_window_means(
        ts, pitch, roll, vx, vy, c, s, block, window=average_s
    )
    bm = np.floor(bm + 1e-9)
    if th.size < 8:
        raise DataError(f"only {th.size} complete {average_s:g}-s windows to fit the trim")
    ok_heading = np.hypot(cm, sm) > 0.5  # windows turning too fast have no heading
    th, ph, vxm, vym, cm, sm, bm = (v[ok_heading] for v in (th, ph, vxm, vym, cm, sm, bm))
    heading = np.degrees(np.unwrap(np.arctan2(sm, cm)))
    span = float(np.ptp(heading)) if heading.size else 0.0
    if span < min_heading_span:
        raise DataError(
            f"the heading covers only {span:.0f} deg; fitting the trim needs a hover turning "
            f"through at least {min_heading_span:g} deg (e.g. a slow pirouette)"
        )
    kx, ky = _hover_gains(aircraft, ascent_rate)
    blocks, bidx = np.unique(bm, return_inverse=True)
    nb = blocks.size
    n = th.size
    rows_x = np.zeros((n, 2 + 2 * nb))
    rows_y = np.zeros((n, 2 + 2 * nb))
    rows_x[:, 0] = kx
    rows_y[:, 1] = ky
    rows_x[np.arange(n), 2 + 2 * bidx] = cm
    rows_x[np.arange(n), 3 + 2 * bidx] = sm
    rows_y[np.arange(n), 2 + 2 * bidx] = -sm
    rows_y[np.arange(n), 3 + 2 * bidx] = cm
    # k (angle - angle_0) + V = W  ->  k angle + V = k angle_0 + W
    a_mat = np.vstack([rows_x, rows_y])
    rhs = np.concatenate([kx * th + vxm, ky * ph + vym])
    coef, *_ = np.linalg.lstsq(a_mat, rhs, rcond=None)
    res = rhs - a_mat @ coef
    dof = max(rhs.size - coef.size, 1)
    cov = float(res @ res) / dof * np.linalg.pinv(a_mat.T @ a_mat)
    fx = effective_sample_factor(None, res[:n])
    fy = effective_sample_factor(None, res[n:])
    return TrimFit(
        theta=float(coef[0]),
        phi=float(coef[1]),
        theta_se=float(np.sqrt(cov[0, 0] * fx)),
        phi_se=float(np.sqrt(cov[1, 1] * fy)),
        heading_span=span,
        n=int(n),
        wind_north=coef[2::2],
        wind_east=coef[3::2],
        rmse=float(np.sqrt(np.mean(res**2))),
    )


def _hover_gains(aircraft: Aircraft, ascent_rate: float) -> tuple[float, float]:
    p = {k: q.si() for k, q in aircraft.parameters(ascent_rate).items()}
    if not p.get("X_u") or not p.get("Y_v"):
        raise DataError(f"{aircraft.name}: X_u and Y_v are needed for the tilt gains")
    return p["X_theta"] / p["X_u"], p["Y_phi"] / p["Y_v"]


def apply_attitude_trim(aircraft: Aircraft, fit: TrimFit, *, note: str) -> Aircraft:
    """A copy of the descriptor with the fitted ``attitude_trim`` (and its SEs)."""
    return _with_trim(aircraft, fit.theta, fit.phi, fit.theta_se, fit.phi_se, note)


def _on_uas_time(
    ts: np.ndarray, tr: np.ndarray, values: np.ndarray, *, degrees: bool = False
) -> np.ndarray:
    """Reference values interpolated onto the UAS time [s], over their valid samples only.

    NaN outside the reference and inside reference gaps longer than three of its median
    sampling intervals; directions (``degrees``) are interpolated on the unwrapped angle.
    """
    v = np.asarray(values, dtype=np.float64)
    tr = np.asarray(tr, dtype=np.float64)
    ok = np.isfinite(v) & np.isfinite(tr)
    out = np.full(ts.size, np.nan)
    if ok.sum() < 2:
        return out
    order = np.argsort(tr[ok], kind="stable")
    x, y = tr[ok][order], v[ok][order]
    if degrees:
        y = np.degrees(np.unwrap(np.radians(y)))
    out = np.interp(ts, x, y, left=np.nan, right=np.nan)
    max_gap = 3.0 * _median_step(tr)
    idx = np.clip(np.searchsorted(x, ts, side="right"), 1, x.size - 1)
    out[(x[idx] - x[idx - 1]) > max_gap] = np.nan
    return out


def _median_step(t: np.ndarray) -> float:
    """Median positive step of a time axis [s] (0 without one)."""
    steps = np.diff(t[np.isfinite(t)])
    steps = steps[steps > 0]
    return float(np.median(steps)) if steps.size else 0.0


def aligned_tilt_and_reference(
    uas: xr.Dataset, reference: xr.Dataset
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The UAS tilt and the reference speed on the UAS time grid.

    Parameters
    ----------
    uas : xarray.Dataset
        UAS state (``platform_roll``, ``platform_pitch`` [deg]).
    reference : xarray.Dataset
        Reference wind on its own ``time`` with ``wind_speed`` [m/s].

    Returns
    -------
    time_s : numpy.ndarray
        UAS time [s from its first sample].
    reference_time_s : numpy.ndarray
        Reference time on the same origin [s].
    reference_speed : numpy.ndarray
        Reference speed interpolated over its valid samples onto the UAS time [m/s]
        (NaN outside the reference and in its long gaps).
    tilt : numpy.ndarray
        Tilt of the UAS [rad].

    Raises
    ------
    DataError
        When the reference has no valid speed during the UAS record.
    """
    t_uas = uas["time"].values
    t0 = t_uas[0]
    ts = (t_uas - t0).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    tr = (reference["time"].values - t0).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    ref_speed = _on_uas_time(ts, tr, reference["wind_speed"].values)
    if not np.isfinite(ref_speed).any():
        times = reference["time"].values
        span = f"{times[0]} to {times[-1]}" if times.size else "no samples"
        raise DataError(
            f"the reference wind ({span}) has no valid speed during the UAS record "
            f"({t_uas[0]} to {t_uas[-1]}); check the files and their clocks"
        )
    roll = np.radians(uas["platform_roll"].values.astype(float))
    pitch = np.radians(uas["platform_pitch"].values.astype(float))
    return ts, tr, ref_speed, tilt_angle(roll, pitch)


def calibrate(
    uas: xr.Dataset,
    reference: xr.Dataset,
    aircraft: Aircraft,
    *,
    curve: Curve = "sqrt_tan",
    average_s: float = 10.0,
    name: str | None = None,
    force: bool = False,
    level_sigma_deg: float = DEFAULT_LEVEL_SIGMA_DEG,
) -> tuple[Aircraft, dict[str, object]]:
    """Calibrate an aircraft from a hover beside a reference anemometer.

    Parameters
    ----------
    uas : xarray.Dataset
        UAS state (``platform_roll``, ``platform_pitch``; ``platform_yaw`` and
        ``velocity_*`` for the per-axis gains).
    reference : xarray.Dataset
        Reference wind on ``time`` with ``wind_speed`` (and ``wind_from_direction``
        for the per-axis gains); interpolated onto the UAS time.
    aircraft : Aircraft
        Base descriptor.
    curve : {"sqrt_tan", "linear"}
    average_s : float
        Averaging window [s].
    name : str, optional
        Name of the new descriptor (default ``<base>-calibrated``).
    force : bool
        Keep a tilt fit that is not significant (:meth:`TiltFit.weakness`): its source
        then says so, and :func:`windval.uas.wind.estimate_wind` warns with every tilt
        estimate made with it.
    level_sigma_deg : float
        Assumed day-to-day level error [deg] (:data:`DEFAULT_LEVEL_SIGMA_DEG`), written as
        ``tilt_calibration.level_sigma`` and listed among the assumptions.

    Returns
    -------
    aircraft : Aircraft
        New descriptor with ``tilt_calibration`` (and scaled ``X_u``/``Y_v`` when
        the per-axis gains could be fitted and are significant). The base descriptor's
        ``warning`` (about its models) is dropped when the axis gains calibrated the
        models, and kept, saying so, when only the tilt curve was fitted.
    report : dict
        The fits and their statistics (``tilt``, ``axis_gains``, ``axis_gains_skipped``,
        ``tilt_weakness``).

    Raises
    ------
    ConfigError
        An averaging window that is not finite and positive, or shorter than two samples
        of the reference or the UAS state.
    DataError
        A tilt fit that is not significant (the slope ``a`` within 2 standard errors of
        zero, or negative: the tilt does not follow the reference wind), unless ``force``.
    """
    if not (np.isfinite(average_s) and average_s > 0):
        raise ConfigError(
            f"the averaging window must be a positive number of seconds, not {average_s}"
        )
    ts, tr, ref_speed, tilt = aligned_tilt_and_reference(uas, reference)
    steps = {what: _median_step(t) for what, t in (("reference", tr), ("UAS state", ts))}
    coarser = max(steps, key=steps.__getitem__)
    if average_s < 2.0 * steps[coarser]:
        raise ConfigError(
            f"the averaging window ({average_s:g} s) is shorter than two samples of the "
            f"{coarser} (one every {steps[coarser]:.3g} s); average over "
            f"{2.0 * steps[coarser]:.3g} s or more"
        )
    roll = np.radians(uas["platform_roll"].values.astype(float))
    pitch = np.radians(uas["platform_pitch"].values.astype(float))
    fit = fit_tilt_curve(ts, tilt, ref_speed, curve=curve, average_s=average_s)
    weak = fit.weakness()
    if weak and not force:
        raise DataError(
            f"the tilt fit is not significant: {weak}, so the hover's tilt does not follow "
            "the reference wind; hover longer, in stronger or more varied wind, or check the "
            "reference's position and clock (force it with --force / force=True: written "
            "with a warning)"
        )
    source = (
        f"fitted by windval to {uas.attrs.get('raw_files', '?')} against "
        f"{reference.attrs.get('raw_files', '?')}: {fit.n} windows of {average_s:g} s, "
        f"RMSE {fit.rmse:.3f} m/s, r {fit.r:.3f}"
    )
    if weak:
        source = f"NOT SIGNIFICANT ({weak}), kept by force; {source}"
    lin = fit if curve == "linear" else fit_tilt_curve(ts, tilt, ref_speed, average_s=average_s,
                                                        curve="linear")  # fmt: skip
    climb = _climb_of(uas, ts)
    tc = TiltCalibration(
        curve=fit.curve,
        a=Quantity(value=fit.a, se=fit.a_se, units="m/s" if curve == "sqrt_tan" else "m/s/rad"),
        b=Quantity(value=fit.b, se=fit.b_se, units="m/s"),
        source=source,
        average_s=float(average_s),
        residual_sigma=Quantity(value=fit.rmse, units="m/s"),
        ab_correlation=float(np.clip(fit.ab_cov / (fit.a_se * fit.b_se), -1, 1))
        if fit.a_se > 0 and fit.b_se > 0
        else None,
        max_tilt=Quantity(value=float(np.degrees(np.nanmax(tilt))), units="deg"),
        level_sigma=Quantity(
            value=float(level_sigma_deg),
            units="deg",
            note="assumed day-to-day level error (systematic)",
        ),
        **_climb_envelope(climb),
    )
    new = aircraft.model_copy(
        update={
            "name": name or f"{aircraft.name}-calibrated",
            "tilt_calibration": tc,
            "history": [*aircraft.history, f"tilt calibration {source}"],
        }
    )
    report: dict[str, object] = {"tilt": fit, "tilt_weakness": weak, "linear": lin}
    have_axes = all(v in uas for v in ("platform_yaw", "velocity_north", "velocity_east")) and (
        "wind_from_direction" in reference
    )
    gains = None
    if have_axes:
        d = np.radians(_on_uas_time(ts, tr, reference["wind_from_direction"].values, degrees=True))
        wn, we = -ref_speed * np.cos(d), -ref_speed * np.sin(d)
        try:
            gains = fit_axis_gains(
                ts,
                roll,
                pitch,
                np.radians(uas["platform_yaw"].values.astype(float)),
                uas["velocity_north"].values.astype(float),
                uas["velocity_east"].values.astype(float),
                wn,
                we,
                average_s=average_s,
            )
        except DataError as exc:  # e.g. no reference direction: keep the tilt calibration
            report["axis_gains_skipped"] = exc.message
        else:
            hover = aircraft.parameters(min(aircraft.ascent_rates, key=abs))
            tests = (
                ("k_x", gains.k_x, gains.k_x_se, hover["X_theta"].value / hover["X_u"].value),
                ("k_y", gains.k_y, gains.k_y_se, hover["Y_phi"].value / hover["Y_v"].value),
            )
            weak_gains = [
                w for k, v, se, k0 in tests if (w := slope_weakness(k, v, se, sign=np.sign(k0)))
            ]
            if weak_gains:
                gains = None
                report["axis_gains_skipped"] = (
                    "the axis gains are not significant (" + "; ".join(weak_gains) + ")"
                )
    else:
        report["axis_gains_skipped"] = (
            "the log has no heading or velocity, or the reference no direction"
        )
    report["axis_gains"] = gains
    lin_weak = lin.weakness()
    if gains is not None:
        new = apply_axis_gains(new, gains, note="axis gains fitted against the reference")
        calibrated = [
            "k_x, k_y (steady tilt-to-wind gains per axis, heading frame; X_u and Y_v of "
            "every ascent-rate model set from them)",
            "attitude_trim (from the axis fits' offsets)",
            f"tilt_calibration ({fit.curve} curve of the tilt magnitude)",
        ]
    elif lin_weak:
        calibrated = [f"tilt_calibration ({fit.curve} curve, NOT SIGNIFICANT, kept by force)"]
    else:
        new = _isotropic_models(new, lin, ts, roll, pitch, average_s)
        calibrated = [
            f"tilt_calibration ({fit.curve} curve of the tilt magnitude)",
            f"k_x = -k_y = {lin.a:.4g} m/s/rad (the linear tilt fit's slope; isotropic, as "
            "the data hold no per-axis wind; X_u and Y_v of every ascent-rate model set "
            "from it)",
            "attitude_trim (the linear fit's offset b carried as a trim along the "
            "calibration's mean lean direction: exact while the aircraft leans the same way "
            "relative to its nose)",
        ]
    assumed = [
        "X_theta, Y_phi (so the drag time constants 1/|X_u|, 1/|Y_v|) and the attitude "
        "(M_*, L_*), plunge (Z_*) and yaw (N_*) derivatives: the base "
        f"{aircraft.name}'s, not identified (no system identification manoeuvres)",
        "one tilt-to-wind gain at every ascent rate (the calibration data's climb rates "
        "only are covered: outside them the tilt estimate is flagged outside_envelope)",
        "the observer tuning and measurement noise of the base",
        f"a day-to-day level error of {level_sigma_deg:g} deg (one sigma), in the tilt "
        "method's systematic standard error: one day's data cannot measure it",
    ]
    if curve == "sqrt_tan":
        assumed.append(
            "the model methods use the linear relation (speed = a tilt + b); the tilt "
            "method's sqrt_tan curve matches it near the calibration's mean wind only"
        )
    new.tilt_calibration.calibrated[:] = calibrated
    new.tilt_calibration.assumed[:] = assumed
    report["calibrated"], report["assumed"] = calibrated, assumed
    report["steady_state_agreement"] = steady_state_agreement(new, ts, roll, pitch, average_s)
    if gains is None and lin_weak:
        # a forced, insignificant fit is no gain for the models: they keep the base's, and
        # its warning, saying so
        report["axis_gains_skipped"] = f"the linear tilt slope is not significant ({lin_weak})"
        warning = aircraft.warning
        if warning and not warning.startswith(_MODELS_NOT_CALIBRATED):
            warning = (
                f"{_MODELS_NOT_CALIBRATED}: the tilt fit of this descriptor is not "
                f"significant, so the model methods use {aircraft.name}'s gains. " + warning
            )
        return new.model_copy(update={"warning": warning}), report
    # the models are calibrated now (axis gains, or the isotropic tilt gain): the base's
    # warning about its published gains no longer applies
    return new.model_copy(update={"warning": None}), report


def _climb_of(uas: xr.Dataset, ts: np.ndarray) -> np.ndarray | None:
    """Climb rate [m/s, up] of the state, smoothed over 5 s, or None without one."""
    if "height" in uas and np.isfinite(uas["height"].values).sum() > 2:
        h = pd.Series(uas["height"].values.astype(float)).interpolate(limit_area="inside")
        c = np.gradient(h.to_numpy(), ts)
    elif "velocity_down" in uas and np.isfinite(uas["velocity_down"].values).any():
        c = -uas["velocity_down"].values.astype(float)
    else:
        return None
    n = max(1, int(round(5.0 / max(_median_step(ts), 1e-9))))
    return pd.Series(c).rolling(n, center=True, min_periods=1).mean().to_numpy()


def _climb_envelope(climb: np.ndarray | None) -> dict[str, Quantity]:
    """The calibration data's climb-rate range (2nd to 98th percentile, widened by
    0.25 m/s as the published envelope is); a log without a vertical speed is taken as a
    hover (the Crowe exports), said in the note."""
    if climb is None or not np.isfinite(climb).any():
        note = "no vertical speed in the calibration data: taken as a hover"
        lo = hi = 0.0
    else:
        lo, hi = (float(v) for v in np.nanpercentile(climb, [2, 98]))
        note = "2nd-98th percentile of the calibration data's smoothed climb rate"
    return {
        "climb_rate_min": Quantity(value=round(lo - 0.25, 3), units="m/s", note=note),
        "climb_rate_max": Quantity(value=round(hi + 0.25, 3), units="m/s", note=note),
    }


def _isotropic_models(
    aircraft: Aircraft,
    lin: TiltFit,
    ts: np.ndarray,
    roll: np.ndarray,
    pitch: np.ndarray,
    average_s: float,
) -> Aircraft:
    """Models that reproduce the linear tilt relation ``speed = a·tilt + b`` at steady state.

    Every rate gets ``k_x = a``, ``k_y = -a``; the offset ``b`` becomes an attitude trim
    along the mean lean direction ``e`` of the calibration windows (``(θ, φ)`` unit vector):
    ``trim = -(b/a)·e``, so that ``a·|(θ, φ) − trim| = a·tilt + b`` for leans along ``e``.
    """
    new = set_model_gains(
        aircraft, lin.a, -lin.a, k_x_se=lin.a_se, k_y_se=lin.a_se,
        note="isotropic steady gains from the linear tilt fit",
    )  # fmt: skip
    th, ph = complete_window_means(ts, pitch, roll, window=average_s)
    norm = np.hypot(th, ph)
    ok = norm > 0
    e = np.array([np.mean(th[ok] / norm[ok]), np.mean(ph[ok] / norm[ok])])
    e /= np.hypot(*e)
    offset = -lin.b / lin.a
    offset_se = lin.b_se / lin.a
    return _with_trim(
        new, offset * e[0], offset * e[1], abs(offset_se * e[0]), abs(offset_se * e[1]),
        f"the tilt fit's offset b = {lin.b:.3f} m/s along the mean lean direction",
    )  # fmt: skip


def steady_state_agreement(
    aircraft: Aircraft, ts: np.ndarray, roll: np.ndarray, pitch: np.ndarray, average_s: float
) -> dict[str, float]:
    """How far the models' steady inversion (no ground velocity) is from the tilt curve on
    a calibration's window means, over every model rate: the ``median`` and ``largest``
    relative difference (speeds below 0.5 m/s count as 0.5 m/s).
    """
    tc = aircraft.tilt_calibration
    th, ph = complete_window_means(ts, pitch, roll, window=average_s)
    trim = aircraft.conventions.attitude_trim
    th0 = trim["theta"].si({}) if "theta" in trim else 0.0
    ph0 = trim["phi"].si({}) if "phi" in trim else 0.0
    tilt_speed_ = np.maximum(tilt_speed(tc, tilt_angle(ph, th)), 0.0)
    rel = []
    for rate in aircraft.ascent_rates:
        model = linear_model(aircraft, rate)
        zero = np.zeros_like(th)
        wx, wy, _ = static_inversion(model, th - th0, ph - ph0, zero, zero)
        rel.append(np.abs(np.hypot(wx, wy) - tilt_speed_) / np.maximum(tilt_speed_, 0.5))
    r = np.concatenate(rel) if rel else np.array([np.nan])
    return {"median": float(np.median(r)), "largest": float(np.max(r))}


def calibration_transfer(
    sets: Mapping[str, tuple[xr.Dataset, xr.Dataset]],
    *,
    windows: Sequence[float] = (10.0, 30.0, 60.0, 300.0),
    curve: Curve = "linear",
) -> pd.DataFrame:
    """How a tilt calibration transfers between data sets, per averaging window.

    Every data set is fitted and checked against every data set (itself included:
    the in-sample error), so that both transfer directions are reported, and bias and
    RMSE are kept apart (a calibration can be unbiased and noisy, or the reverse).

    Parameters
    ----------
    sets : mapping of str to (Dataset, Dataset)
        Name -> (UAS state, reference wind with ``wind_speed`` on its own ``time``).
    windows : sequence of float
        Averaging windows [s].
    curve : {"linear", "sqrt_tan"}

    Returns
    -------
    pandas.DataFrame
        One row per (fit set, check set, window): ``a``, ``a_se`` (autocorrelation-
        corrected), ``a_se_white``, ``b``, ``b_se``, ``n_fit``, ``n_effective``,
        ``deg_per_mps``, and on the check set ``bias`` (estimate - reference), ``rmse``,
        ``r``, ``n_check``, ``mean_reference`` [m/s].
    """
    aligned = {name: aligned_tilt_and_reference(u, r) for name, (u, r) in sets.items()}
    rows = []
    for window in windows:
        fits = {}
        for name, (ts, _, ref, tilt) in aligned.items():
            try:
                fits[name] = fit_tilt_curve(ts, tilt, ref, curve=curve, average_s=window)
            except DataError:
                continue
        for fit_name, fit in fits.items():
            for check_name, (ts, _, ref, tilt) in aligned.items():
                ev = evaluate_tilt(fit, ts, tilt, ref)
                rows.append(
                    {
                        "fit": fit_name,
                        "check": check_name,
                        "window_s": float(window),
                        "a": fit.a,
                        "a_se": fit.a_se,
                        "a_se_white": fit.a_se_white,
                        "b": fit.b,
                        "b_se": fit.b_se,
                        "n_fit": fit.n,
                        "n_effective": fit.n_effective,
                        "deg_per_mps": fit.degrees_per_ms,
                        "bias": ev["bias"],
                        "rmse": ev["rmse"],
                        "r": ev["r"],
                        "n_check": ev["n"],
                        "mean_reference": ev["mean_reference"],
                    }
                )
    return pd.DataFrame(rows)


#: Vertical-speed bins of the per-kind fits [m/s, up]: hover is |climb| < 0.5.
CLIMB_BINS = (-4.0, -3.0, -2.0, -1.0, -0.5, 0.5, 1.0, 2.0, 3.0, 4.0)
#: Fewest windows a vertical-speed bin needs for a fit of its own.
MIN_BIN_WINDOWS = 12
_USED_KINDS = ("hover", "climb", "descent")


@dataclass
class Flight:
    """One flight of a multi-flight calibration: its state, reference and name."""

    name: str
    state: xr.Dataset
    reference: xr.Dataset


def _segment_kinds(state: xr.Dataset) -> tuple[np.ndarray, str | None]:
    """Per sample: ``hover``, ``climb``, ``descent`` or ``""`` (not used: take-off,
    landing, translation, excitation, on the ground), from
    :func:`windval.state.segments.segment_flight`; a log without a height or a vertical
    velocity is all ``hover`` (said in the note)."""
    t = state["time"].values
    has_vertical = any(
        v in state and np.isfinite(state[v].values).sum() > 2 for v in ("height", "velocity_down")
    )
    if not has_vertical:
        return np.full(t.size, "hover", dtype=object), (
            "no height or vertical velocity: every sample taken as hover (the segments "
            "could not be told apart)"
        )
    kinds = np.full(t.size, "", dtype=object)
    for row in segment_flight(state).itertuples():
        if row.kind in _USED_KINDS:
            kinds[(t >= row.start) & (t <= row.end)] = row.kind
    return kinds, None


def _window_table(flight: Flight, average_s: float) -> pd.DataFrame:
    """Window means of one flight, on its own clock: tilt, attitude, heading vector,
    climb rate, reference speed and wind components, ground velocity, segment kind."""
    ts, tr, ref_speed, tilt = aligned_tilt_and_reference(flight.state, flight.reference)
    st = flight.state
    kinds, note = _segment_kinds(st)
    roll = np.radians(st["platform_roll"].values.astype(float))
    pitch = np.radians(st["platform_pitch"].values.astype(float))
    nan = np.full(ts.size, np.nan)
    yaw = np.radians(st["platform_yaw"].values.astype(float)) if "platform_yaw" in st else nan
    climb = _climb_of(st, ts)
    climb = nan if climb is None else climb
    if "wind_from_direction" in flight.reference:
        d = np.radians(
            _on_uas_time(ts, tr, flight.reference["wind_from_direction"].values, degrees=True)
        )
    else:
        d = nan
    rn, re_ = -ref_speed * np.cos(d), -ref_speed * np.sin(d)
    vn = st["velocity_north"].values.astype(float) if "velocity_north" in st else nan
    ve = st["velocity_east"].values.astype(float) if "velocity_east" in st else nan
    vd = st["velocity_down"].values.astype(float) if "velocity_down" in st else nan
    idx = np.floor(ts / average_s).astype(np.int64)
    df = pd.DataFrame(
        {
            "w": idx,
            "tilt": tilt,
            "roll": roll,
            "pitch": pitch,
            "cos_yaw": np.cos(yaw),
            "sin_yaw": np.sin(yaw),
            "climb": climb,
            "speed_ref": ref_speed,
            "wn_ref": rn,
            "we_ref": re_,
            "vn": vn,
            "ve": ve,
            "vd": vd,
            "used": kinds != "",
            "kind": kinds,
            "time": st["time"].values,
            "ts": ts,
        }
    )
    df = df[df["used"] & np.isfinite(df["tilt"]) & np.isfinite(df["speed_ref"])]
    num = df.drop(columns=["kind", "time", "used"]).groupby("w")
    out = num.mean()
    out["count"] = num.size()
    out["kind"] = df.groupby("w")["kind"].agg(lambda k: k.value_counts().index[0])
    out["time"] = df.groupby("w")["time"].min()
    out = out[out["count"] >= max(2, 0.5 * average_s / max(_median_step(ts), 1e-9))]
    out["flight"] = flight.name
    out.attrs["note"] = note
    return out.reset_index(drop=True)


def _fit_windows(windows: pd.DataFrame, curve: Curve) -> TiltFit:
    """:func:`fit_tilt_curve` on window means already made (window length kept)."""
    reg = _regressor(windows["tilt"].to_numpy(), curve)  # mean of tilt, not of reg: small
    ref = windows["speed_ref"].to_numpy()
    if reg.size < 5:
        raise DataError(f"only {reg.size} complete windows; need at least 5")
    fit = _ols(reg, ref)
    res, cov, white = fit["residual"], fit["cov"], fit["cov_white"]
    r = float(np.corrcoef(reg, ref)[0, 1]) if np.std(reg) > 0 and np.std(ref) > 0 else float("nan")
    return TiltFit(
        curve=curve, a=fit["a"], b=fit["b"], a_se=float(np.sqrt(cov[0, 0])),
        b_se=float(np.sqrt(cov[1, 1])), rmse=float(np.sqrt(np.mean(res**2))),
        bias=float(np.mean(-res)), r=r, n=int(reg.size),
        average_s=float(windows.attrs.get("average_s", np.nan)),
        a_se_white=float(np.sqrt(white[0, 0])), b_se_white=float(np.sqrt(white[1, 1])),
        n_effective=fit["n_effective"], ab_cov=float(cov[0, 1]),
    )  # fmt: skip


def _tilt_windows(fit: TiltFit, w: pd.DataFrame) -> pd.DataFrame:
    """The tilt method on window means: speed, and the direction from the mean lean and
    heading (NaN without a heading)."""
    speed = np.maximum(tilt_speed(fit, w["tilt"].to_numpy()), 0.0)
    az = np.arctan2(np.sin(w["roll"]), -np.cos(w["roll"]) * np.sin(w["pitch"]))
    frm = np.arctan2(w["sin_yaw"], w["cos_yaw"]) + az
    return pd.DataFrame(
        {"speed": speed, "wn": -speed * np.cos(frm), "we": -speed * np.sin(frm)}, index=w.index
    )


def _model_windows(aircraft: Aircraft, w: pd.DataFrame) -> pd.DataFrame | None:
    """The steady inversion on window means (needs heading and ground velocity)."""
    need = w[["cos_yaw", "sin_yaw", "vn", "ve"]].to_numpy()
    if not np.isfinite(need).all(axis=1).any():
        return None
    trim = aircraft.conventions.attitude_trim
    th0 = trim["theta"].si({}) if "theta" in trim else 0.0
    ph0 = trim["phi"].si({}) if "phi" in trim else 0.0
    rates = np.array(sorted(aircraft.ascent_rates))
    climb = np.nan_to_num(w["climb"].to_numpy())
    idx = np.argmin(np.abs(climb[:, None] - rates[None, :]), axis=1)
    c, s = w["cos_yaw"].to_numpy(), w["sin_yaw"].to_numpy()
    vx = c * w["vn"] + s * w["ve"]
    vy = -s * w["vn"] + c * w["ve"]
    wx, wy = np.full(len(w), np.nan), np.full(len(w), np.nan)
    for i in np.unique(idx):
        sel = idx == i
        m = linear_model(aircraft, float(rates[i]))
        wx[sel], wy[sel], _ = static_inversion(
            m, w["pitch"].to_numpy()[sel] - th0, w["roll"].to_numpy()[sel] - ph0,
            vx.to_numpy()[sel], vy.to_numpy()[sel],
        )  # fmt: skip
    wn, we = c * wx - s * wy, s * wx + c * wy
    return pd.DataFrame({"speed": np.hypot(wn, we), "wn": wn, "we": we}, index=w.index)


def _metrics(est: pd.DataFrame, w: pd.DataFrame) -> dict[str, float | int]:
    """``n``, ``speed_rmse``, ``speed_mbe`` (estimate − reference), ``r`` and
    ``direction_rmse`` [deg] (wrapped differences; NaN where either has no direction)."""
    e = est["speed"].to_numpy()
    ref = w["speed_ref"].to_numpy()
    ok = np.isfinite(e) & np.isfinite(ref)
    err = e[ok] - ref[ok]
    d_est = np.degrees(np.arctan2(-est["we"], -est["wn"]))
    d_ref = np.degrees(np.arctan2(-w["we_ref"], -w["wn_ref"]))
    dd = ((d_est - d_ref + 180.0) % 360.0 - 180.0).to_numpy()
    dd = dd[np.isfinite(dd) & ok & (ref > 1.0)]  # a direction below 1 m/s is no direction
    r = float(np.corrcoef(e[ok], ref[ok])[0, 1]) if ok.sum() > 2 else float("nan")
    return {
        "n": int(ok.sum()),
        "speed_rmse": float(np.sqrt(np.mean(err**2))) if err.size else float("nan"),
        "speed_mbe": float(np.mean(err)) if err.size else float("nan"),
        "r": r,
        "direction_rmse": float(np.sqrt(np.mean(dd**2))) if dd.size else float("nan"),
    }


def _method_metrics(
    fit: TiltFit, aircraft: Aircraft | None, w: pd.DataFrame
) -> dict[str, dict[str, dict[str, float | int]]]:
    """Per method (``tilt``; ``steady`` where heading and velocity are logged) and per
    segment kind (and ``all``), the window metrics against the reference."""
    ests = {"tilt": _tilt_windows(fit, w)}
    if aircraft is not None:
        m = _model_windows(aircraft, w)
        if m is not None:
            ests["steady"] = m
    out: dict[str, dict[str, dict[str, float | int]]] = {}
    for method, est in ests.items():
        out[method] = {"all": _metrics(est, w)}
        for kind in _USED_KINDS:
            sel = (w["kind"] == kind).to_numpy()
            if sel.any():
                out[method][kind] = _metrics(est[sel], w[sel])
    return out


def calibrate_flights(
    flights: Sequence[Flight],
    aircraft: Aircraft,
    *,
    checks: Sequence[Flight] = (),
    curve: Curve = "linear",
    average_s: float = 10.0,
    name: str | None = None,
    force: bool = False,
    level_sigma_deg: float = DEFAULT_LEVEL_SIGMA_DEG,
) -> tuple[Aircraft, dict[str, object]]:
    """Calibrate an aircraft from many flights, each on its own clock and reference.

    Every flight is segmented (:func:`windval.state.segments.segment_flight`): its
    hover, climb and descent segments are used, take-off, landing, translations and
    excitations are not.  Window means of all flights are fitted together (one truth
    per aircraft, :func:`calibrate` on the pooled windows), each vertical-speed bin of
    :data:`CLIMB_BINS` with at least :data:`MIN_BIN_WINDOWS` windows also alone (reported,
    so that a climb that leans differently shows), and the calibration is validated
    leaving one flight out: fitted on the others, checked on it.

    Parameters
    ----------
    flights : sequence of Flight
        The calibration flights (state and reference of each).
    aircraft : Aircraft
        Base descriptor.
    checks : sequence of Flight
        Other flights: the same metrics with the calibration of all ``flights``.
    curve, average_s, name, force, level_sigma_deg
        As for :func:`calibrate`.

    Returns
    -------
    aircraft : Aircraft
    report : dict
        As :func:`calibrate`'s, with ``flights`` (windows per flight and kind),
        ``bins`` (per vertical-speed bin: windows, ``a``, ``b`` and their SEs, or why
        not fitted), ``leave_one_flight_out`` and ``check`` (per method and segment
        kind: ``n``, ``speed_rmse``, ``speed_mbe``, ``r``, ``direction_rmse``), and
        ``notes``.
    """
    if not flights:
        raise ConfigError("calibration needs at least one flight")
    tables = []
    notes = []
    for f in flights:
        w = _window_table(f, average_s)
        if w.attrs.get("note"):
            notes.append(f"{f.name}: {w.attrs['note']}")
        if w.empty:
            notes.append(f"{f.name}: no hover, climb or descent window with a reference")
        tables.append(w)
    allw = pd.concat(tables, ignore_index=True)
    allw.attrs["average_s"] = average_s
    # the pooled fit: the descriptor through calibrate() on the concatenated flights
    state, ref = _concatenated(flights, tables, average_s)
    new, report = calibrate(
        state, ref, aircraft, curve=curve, average_s=average_s, name=name, force=force,
        level_sigma_deg=level_sigma_deg,
    )  # fmt: skip
    report["notes"] = notes
    report["flights"] = {
        f.name: {k: int((t["kind"] == k).sum()) for k in _USED_KINDS}
        for f, t in zip(flights, tables, strict=True)
    }
    bins = []
    climb = allw["climb"].fillna(0.0).to_numpy()
    for lo, hi in itertools.pairwise(CLIMB_BINS):
        sel = (climb >= lo) & (climb < hi)
        row: dict[str, object] = {"climb_min": lo, "climb_max": hi, "n": int(sel.sum())}
        if sel.sum() >= MIN_BIN_WINDOWS:
            sub = allw[sel]
            sub.attrs["average_s"] = average_s
            b = _fit_windows(sub, curve)
            row.update(a=b.a, a_se=b.a_se, b=b.b, b_se=b.b_se, rmse=b.rmse, weakness=b.weakness())
        else:
            row["skipped"] = f"fewer than {MIN_BIN_WINDOWS} windows"
        bins.append(row)
    report["bins"] = bins
    lofo: dict[str, object] = {}
    if len(flights) > 1:
        held = []
        for f, t in zip(flights, tables, strict=True):
            rest = allw[allw["flight"] != f.name]
            rest.attrs["average_s"] = average_s
            if t.empty or len(rest) < 5:
                continue
            fold = _fit_windows(rest, curve)
            ac_fold = _fold_aircraft(aircraft, fold, rest)
            est = _tilt_windows(fold, t)
            m = _model_windows(ac_fold, t)
            held.append((t, est, m))
        lofo = _pooled_metrics(held)
    report["leave_one_flight_out"] = lofo
    check: dict[str, object] = {}
    if checks:
        fit = report["linear"] if curve == "linear" else report["tilt"]
        cw = pd.concat([_window_table(c, average_s) for c in checks], ignore_index=True)
        check = _method_metrics(fit, new, cw)
    report["check"] = check
    return new, report


def _fold_aircraft(aircraft: Aircraft, fold: TiltFit, w: pd.DataFrame) -> Aircraft:
    """The descriptor a fold's tilt fit gives (isotropic models, trim from ``b``)."""
    if fold.curve != "linear":
        w2 = w.copy()
        w2.attrs["average_s"] = w.attrs.get("average_s")
        fold = _fit_windows(w2, "linear")
    new = set_model_gains(aircraft, fold.a, -fold.a, k_x_se=None, k_y_se=None, note="fold")
    th, ph = w["pitch"].to_numpy(), w["roll"].to_numpy()
    norm = np.hypot(th, ph)
    ok = norm > 0
    e = np.array([np.mean(th[ok] / norm[ok]), np.mean(ph[ok] / norm[ok])])
    e /= np.hypot(*e)
    off = -fold.b / fold.a
    return _with_trim(new, off * e[0], off * e[1], 0.0, 0.0, "fold")


def _pooled_metrics(held: list) -> dict[str, dict[str, dict[str, float | int]]]:
    """Metrics over all held-out flights together, per method and kind."""
    w = pd.concat([h[0] for h in held], ignore_index=True)
    ests = {"tilt": pd.concat([h[1] for h in held], ignore_index=True)}
    if all(h[2] is not None for h in held):
        ests["steady"] = pd.concat([h[2] for h in held], ignore_index=True)
    out: dict[str, dict[str, dict[str, float | int]]] = {}
    for method, est in ests.items():
        out[method] = {"all": _metrics(est, w)}
        for kind in _USED_KINDS:
            sel = (w["kind"] == kind).to_numpy()
            if sel.any():
                out[method][kind] = _metrics(est[sel], w[sel])
    return out


def _concatenated(
    flights: Sequence[Flight], tables: Sequence[pd.DataFrame], average_s: float
) -> tuple[xr.Dataset, xr.Dataset]:
    """The flights' used samples one after another on a common pseudo-clock, each flight
    starting on a window boundary after a gap of two windows (no window spans two
    flights), with their references shifted alike: what :func:`calibrate` fits."""
    states, refs = [], []
    t0 = np.datetime64("2000-01-01T00:00:00", "ns")
    for f in flights:
        st = f.state
        kinds, _ = _segment_kinds(st)
        keep = {v: st[v] for v in st.data_vars if st[v].dims == ("time",)}
        part = xr.Dataset(keep, coords={"time": st["time"].values})
        for v in ("platform_roll", "platform_pitch"):
            part[v] = part[v].where(kinds != "")
        shift = t0 - st["time"].values[0]
        part = part.assign_coords(time=st["time"].values + shift)
        r = f.reference
        rt = r["time"].values
        inside = (rt >= st["time"].values[0] - np.timedelta64(60, "s")) & (
            rt <= st["time"].values[-1] + np.timedelta64(60, "s")
        )
        rkeep = {v: r[v] for v in ("wind_speed", "wind_from_direction") if v in r}
        rpart = xr.Dataset(rkeep, coords={"time": rt}).isel(time=np.flatnonzero(inside))
        rpart = rpart.assign_coords(time=rpart["time"].values + shift)
        states.append(part)
        refs.append(rpart)
        span = float((part["time"].values[-1] - t0) / np.timedelta64(1, "s"))
        nxt = (np.ceil(span / average_s) + 2) * average_s
        t0 = t0 + np.timedelta64(int(nxt * 1e9), "ns")
    kw = {"data_vars": "all", "coords": "minimal", "compat": "override", "join": "outer"}
    state = xr.concat(states, dim="time", **kw)
    ref = xr.concat(refs, dim="time", **kw)
    state.attrs["raw_files"] = ", ".join(f.name for f in flights)
    ref.attrs["raw_files"] = "the flights' references"
    return state, ref


def _clean(value: object) -> object:
    """JSON-ready: floats rounded to 4 significant digits, NaN and inf as None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, float | np.floating):
        v = float(value)
        return float(f"{v:.4g}") if np.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def calibration_summary(report: Mapping[str, object]) -> dict[str, object]:
    """The JSON summary of :func:`calibrate_flights`' report: the fit, what is calibrated
    and assumed, the bins, and per method and segment kind the ``n``, ``speed_rmse``,
    ``speed_mbe``, ``r``, ``direction_rmse`` of the leave-one-flight-out validation and of
    the check flights (NaN written as null)."""
    fit = report["tilt"]
    return _clean(
        {
            "tilt": {
                "curve": fit.curve, "a": fit.a, "a_se": fit.a_se, "b": fit.b, "b_se": fit.b_se,
                "n": fit.n, "average_s": fit.average_s, "rmse": fit.rmse, "r": fit.r,
            },
            "calibrated": list(report.get("calibrated", [])),
            "assumed": list(report.get("assumed", [])),
            "steady_state_agreement": report.get("steady_state_agreement", {}),
            "flights": report.get("flights", {}),
            "bins": report.get("bins", []),
            "leave_one_flight_out": report.get("leave_one_flight_out", {}),
            "check": report.get("check", {}),
            "notes": list(report.get("notes", [])),
        }
    )  # fmt: skip
