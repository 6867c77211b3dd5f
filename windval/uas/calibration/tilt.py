"""The tilt method's speed curve: ``speed = a·sqrt(tan(tilt)) + b`` or ``a·tilt + b``,
fitted with standard errors from a hover beside a reference anemometer (attitude only; no
heading needed), and evaluated on other data.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from windval.config.aircraft import TiltCalibration
from windval.errors import DataError
from windval.uas.calibration.stats import complete_window_means, fit_line, window_scatter
from windval.uas.significance import slope_weakness

__all__ = [
    "Curve",
    "TiltFit",
    "tilt_angle",
    "tilt_regressor",
    "tilt_speed",
    "fit_tilt_curve",
    "tilt_fit_of",
    "evaluate_tilt",
]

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
    scatter : float
        Scatter of the window residuals about the fit [m/s]: the half-width about zero that
        holds 68.27 % of them (:func:`~windval.uas.calibration.stats.window_scatter`).  The
        random error the calibrated descriptor carries (``tilt_calibration.residual_sigma``).
    scatter_floor, scatter_relative : float
        The scatter's growth with the wind, ``sigma(U)² = floor² + (relative U)²``, scaled
        so that ±1 ``sigma(U)`` holds 68.27 % of the residuals (NaN with too few windows):
        the random error the descriptor carries at each speed.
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
    scatter: float = float("nan")
    scatter_floor: float = float("nan")
    scatter_relative: float = float("nan")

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


def tilt_angle(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Tilt of the thrust axis from the vertical [rad]: ``arccos(cos φ cos θ)``."""
    return np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))


def tilt_regressor(tilt: np.ndarray, curve: str) -> np.ndarray:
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
    return a * tilt_regressor(np.asarray(tilt, dtype=np.float64), curve) + b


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
        time_s, tilt_regressor(np.asarray(tilt, float), curve), speed, window=average_s
    )
    if reg.size < 5:
        raise DataError(f"only {reg.size} complete {average_s:g}-s windows; need at least 5")
    return _fitted(reg, ref, curve, float(average_s))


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


def tilt_fit_of(windows: pd.DataFrame, curve: Curve) -> TiltFit:
    """:func:`fit_tilt_curve` on window means already made (window length kept)."""
    reg = tilt_regressor(windows["tilt"].to_numpy(), curve)  # mean of tilt, not of reg: small
    ref = windows["speed_ref"].to_numpy()
    if reg.size < 5:
        raise DataError(f"only {reg.size} complete windows; need at least 5")
    return _fitted(reg, ref, curve, float(windows.attrs.get("average_s", np.nan)))


def _fitted(reg: np.ndarray, ref: np.ndarray, curve: Curve, average_s: float) -> TiltFit:
    """The :class:`TiltFit` of window means ``ref`` on the curve's regressor ``reg``."""
    fit = fit_line(reg, ref)
    res, cov, white = fit["residual"], fit["cov"], fit["cov_white"]
    r = float(np.corrcoef(reg, ref)[0, 1]) if np.std(reg) > 0 and np.std(ref) > 0 else float("nan")
    scatter, floor, relative = window_scatter(res, ref - res)
    return TiltFit(
        curve=curve, a=fit["a"], b=fit["b"], a_se=float(np.sqrt(cov[0, 0])),
        b_se=float(np.sqrt(cov[1, 1])), rmse=float(np.sqrt(np.mean(res**2))),
        bias=float(np.mean(-res)), r=r, n=int(reg.size), average_s=average_s,
        a_se_white=float(np.sqrt(white[0, 0])), b_se_white=float(np.sqrt(white[1, 1])),
        n_effective=fit["n_effective"], ab_cov=float(cov[0, 1]),
        scatter=scatter, scatter_floor=floor, scatter_relative=relative,
    )  # fmt: skip
