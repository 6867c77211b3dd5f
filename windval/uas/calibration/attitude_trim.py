"""The attitude trim from a hover whose heading turns (no reference needed: a body-fixed
offset turns with the aircraft, the wind does not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from windval.config.aircraft import Aircraft
from windval.errors import DataError
from windval.uas.calibration.gains import with_attitude_trim
from windval.uas.calibration.stats import complete_window_means, effective_sample_factor

__all__ = ["TrimFit", "fit_attitude_trim", "apply_attitude_trim"]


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
    return with_attitude_trim(aircraft, fit.theta, fit.phi, fit.theta_se, fit.phi_se, note)
