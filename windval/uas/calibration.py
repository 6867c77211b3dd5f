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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd
import xarray as xr

from windval.config.aircraft import Aircraft, Quantity, TiltCalibration
from windval.errors import ConfigError, DataError

__all__ = [
    "TiltFit",
    "AxisGains",
    "tilt_angle",
    "complete_window_means",
    "fit_tilt_curve",
    "tilt_speed",
    "fit_axis_gains",
    "apply_axis_gains",
    "calibrate",
    "evaluate_tilt",
    "aligned_tilt_and_reference",
    "TrimFit",
    "fit_attitude_trim",
    "apply_attitude_trim",
    "calibration_transfer",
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


def apply_axis_gains(aircraft: Aircraft, gains: AxisGains, *, note: str) -> Aircraft:
    """Scale every rate's ``X_u`` and ``Y_v`` so the steady gains match the fitted ones.

    Parameters
    ----------
    aircraft : Aircraft
        The base descriptor.
    gains : AxisGains
        Fitted at hover; the same relative scale is applied at every ascent rate.
    note : str
        Recorded in the new descriptor's history.

    Returns
    -------
    Aircraft
        A new descriptor (``X_θ``, ``Y_φ`` unchanged).
    """
    hover = aircraft.parameters(min(aircraft.ascent_rates, key=abs))
    k_x0 = hover["X_theta"].value / hover["X_u"].value
    k_y0 = hover["Y_phi"].value / hover["Y_v"].value
    s_x, s_y = gains.k_x / k_x0, gains.k_y / k_y0
    new = aircraft
    for rate in aircraft.ascent_rates:
        p = aircraft.parameters(rate)
        for name, scale, k_se, k in (
            ("X_u", s_x, gains.k_x_se, gains.k_x),
            ("Y_v", s_y, gains.k_y_se, gains.k_y),
        ):
            value = p[name].value / scale
            se = abs(value) * k_se / abs(k) if k else None
            new = new.with_parameter(rate, name, value, se=se)
    if np.isfinite(gains.theta_trim_se) and np.isfinite(gains.phi_trim_se):
        new = _with_trim(new, gains.theta_trim, gains.phi_trim, gains.theta_trim_se,
                         gains.phi_trim_se, note)  # fmt: skip
    return new.model_copy(
        update={
            "history": [
                *new.history,
                f"{note}: X_u scaled by 1/{s_x:.4g}, Y_v by 1/{s_y:.4g} (fitted k_x "
                f"{gains.k_x:.3g}±{gains.k_x_se:.2g}, k_y {gains.k_y:.3g}±{gains.k_y_se:.2g} "
                f"m/s/rad from {gains.n} windows)",
            ]
        }
    )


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
    tc = TiltCalibration(
        curve=fit.curve,
        a=Quantity(value=fit.a, se=fit.a_se, units="m/s" if curve == "sqrt_tan" else "m/s/rad"),
        b=Quantity(value=fit.b, se=fit.b_se, units="m/s"),
        source=source,
    )
    new = aircraft.model_copy(
        update={
            "name": name or f"{aircraft.name}-calibrated",
            "tilt_calibration": tc,
            "history": [*aircraft.history, f"tilt calibration {source}"],
        }
    )
    report: dict[str, object] = {"tilt": fit, "tilt_weakness": weak}
    have_axes = all(v in uas for v in ("platform_yaw", "velocity_north", "velocity_east")) and (
        "wind_from_direction" in reference
    )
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
            report["axis_gains"] = None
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
                report["axis_gains"] = None
                report["axis_gains_skipped"] = (
                    "the axis gains are not significant (" + "; ".join(weak_gains) + ")"
                )
            else:
                new = apply_axis_gains(new, gains, note="axis gains fitted against the reference")
                report["axis_gains"] = gains
    else:
        report["axis_gains"] = None
        report["axis_gains_skipped"] = (
            "the log has no heading or velocity, or the reference no direction"
        )
    if report["axis_gains"] is not None:
        warning = None  # the models' tilt-to-wind gains are calibrated now
    elif aircraft.warning and aircraft.warning.startswith(_MODELS_NOT_CALIBRATED):
        warning = aircraft.warning  # calibrated again, tilt only: the same models
    elif aircraft.warning:
        warning = (
            f"{_MODELS_NOT_CALIBRATED}: this descriptor's calibration fitted the tilt "
            f"curve only (for the tilt method; {report['axis_gains_skipped']}), so the "
            f"model methods use {aircraft.name}'s gains. " + aircraft.warning
        )
    else:
        warning = None
    return new.model_copy(update={"warning": warning}), report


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
