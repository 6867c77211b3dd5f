"""A reference anemometer's wind on the UAS time grid."""

from __future__ import annotations

import numpy as np
import xarray as xr

from windval.errors import DataError
from windval.uas.calibration.tilt import tilt_angle

__all__ = ["reference_on_uas_time", "median_step", "aligned_tilt_and_reference"]


def reference_on_uas_time(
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
    max_gap = 3.0 * median_step(tr)
    idx = np.clip(np.searchsorted(x, ts, side="right"), 1, x.size - 1)
    out[(x[idx] - x[idx - 1]) > max_gap] = np.nan
    return out


def median_step(t: np.ndarray) -> float:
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
    ref_speed = reference_on_uas_time(ts, tr, reference["wind_speed"].values)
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
