"""Model scheduling by the smoothed climb rate, with hysteresis, and the envelope flags."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from windval.config.aircraft import Aircraft
from windval.errors import DataError, ModelError
from windval.uas.result import QC_FLAGS

__all__ = [
    "smooth_climb_rate",
    "schedule_models",
    "dilate",
    "envelope_flags",
    "grid_interval",
    "moving_average",
    "schedule_flight",
    "translation_flags",
    "switch_transients",
    "velocity_gaps",
]

#: A velocity older than this (s) is no velocity: the ``velocity_gap`` bit of DRBWindPro, the
#: ``translation_unchecked`` bit of the tilt method.
_VELOCITY_GAP_S = 1.0

#: Least widening of the translation flag (s), on both sides: a telemetry log's velocity fixes
#: come a second apart and are interpolated in between, so the ground speed crosses the
#: envelope up to a fix interval away from where the interpolated speed does (on the real
#: 2018 tlogs the autopilot's GLOBAL_POSITION_INT speed is above 1.5 m/s at samples where
#: the interpolated speed is 1.39-1.50 m/s); and a tilt-based estimate reads the lean that
#: accelerates and brakes the aircraft as wind.
_TRANSLATION_MARGIN_S = 1.0


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred NaN-aware moving average over n samples (odd)."""
    n = min(n, x.size if x.size % 2 else x.size - 1)  # a kernel longer than x breaks "same"
    if n <= 1:
        return x.copy()
    valid = np.isfinite(x)
    xv = np.where(valid, x, 0.0)
    k = np.ones(n)
    num = np.convolve(xv, k, mode="same")
    den = np.convolve(valid.astype(float), k, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, np.nan)


def smooth_climb_rate(climb_rate: np.ndarray, dt: float, window: float) -> np.ndarray:
    """Centred, NaN-aware moving average of the climb rate.

    Parameters
    ----------
    climb_rate : array_like
        Climb rate (m/s, positive up); NaN where unknown.
    dt : float
        Grid interval (s).
    window : float
        Averaging window (s).

    Returns
    -------
    ndarray
        Smoothed climb rate; gaps are bridged by linear interpolation first.
    """
    c = np.asarray(climb_rate, float)
    valid = np.isfinite(c)
    if not valid.any():
        raise DataError("no valid climb rate (vertical velocity) to schedule the models")
    if not valid.all():
        idx = np.arange(len(c))
        c = np.interp(idx, idx[valid], c[valid])
    n = max(1, int(round(window / dt)))
    return moving_average(c, n | 1)


def schedule_models(climb_rate: np.ndarray, rates: np.ndarray, hysteresis: float) -> np.ndarray:
    """Nearest-rate model index with hysteresis.

    A switch from model ``i`` to a neighbour happens only once the climb rate is more
    than ``hysteresis`` past the midpoint between the two model rates; the first sample
    takes the nearest model.

    Parameters
    ----------
    climb_rate : ndarray
        Smoothed climb rate (m/s).
    rates : ndarray
        Model ascent rates, sorted ascending (m/s).
    hysteresis : float
        Dead band beyond each midpoint (m/s).

    Returns
    -------
    ndarray of int
        Index into ``rates`` per sample.
    """
    rates = np.asarray(rates, float)
    c = np.asarray(climb_rate, float)
    n = len(c)
    if len(rates) == 1:
        return np.zeros(n, dtype=np.int64)
    mids = 0.5 * (rates[1:] + rates[:-1])
    lo = np.searchsorted(mids + hysteresis, c, side="left")  # lowest level allowed
    hi = np.searchsorted(mids - hysteresis, c, side="right")  # highest level allowed
    out = np.empty(n, dtype=np.int64)
    level = int(np.searchsorted(mids, c[0]))
    k = 0
    while k < n:
        # run until the current level leaves the allowed band
        bad = np.flatnonzero((lo[k:] > level) | (hi[k:] < level))
        stop = n if bad.size == 0 else k + int(bad[0])
        out[k:stop] = level
        if stop < n:
            level = int(np.clip(level, lo[stop], hi[stop]))
        k = stop
    return out


def dilate(mask: np.ndarray, n_after: int) -> np.ndarray:
    """Extend each True by n_after samples forward."""
    if n_after <= 0 or not mask.any():
        return mask.copy()
    starts = np.concatenate([[0], np.cumsum(mask)])
    idx = np.arange(len(mask))
    lo = np.maximum(idx - n_after, 0)
    return (starts[idx + 1] - starts[lo]) > 0


def grid_interval(time: np.ndarray) -> float:
    if len(time) < 2:
        raise DataError("need at least two samples")
    d = np.diff(time)
    dt = float(np.median(d))
    if not dt > 0 or np.any(np.abs(d - dt) > 1e-6 * max(1.0, abs(dt)) + 1e-9):
        raise DataError("time must be a uniform, increasing grid (resample first)")
    return dt


def schedule_flight(
    aircraft: Aircraft,
    dt: float,
    climb: np.ndarray,
    fixed_ascent_rate: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sorted rates, model index per sample, smoothed climb)."""
    rates = np.array(sorted(aircraft.ascent_rates))
    obs = aircraft.observer
    smoothed = smooth_climb_rate(climb, dt, obs.climb_rate_smoothing.si())
    if fixed_ascent_rate is not None:
        i = int(np.argmin(np.abs(rates - fixed_ascent_rate)))
        if abs(rates[i] - fixed_ascent_rate) > 1e-6:
            raise ModelError(
                f"no model at ascent rate {fixed_ascent_rate} m/s (available {list(rates)})"
            )
        return rates, np.full(len(climb), i, dtype=np.int64), smoothed
    idx = schedule_models(smoothed, rates, obs.schedule_hysteresis.si())
    return rates, idx, smoothed


def envelope_flags(
    aircraft: Aircraft, climb: np.ndarray, roll: np.ndarray, pitch: np.ndarray
) -> np.ndarray:
    env = aircraft.envelope
    qc = np.zeros(len(climb), dtype=np.uint8)
    out = (climb < env.climb_rate_min.si()) | (climb > env.climb_rate_max.si())
    qc[out] |= QC_FLAGS["outside_envelope"]
    with np.errstate(invalid="ignore"):
        tilt = np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))
        qc[tilt > env.max_tilt.si({})] |= QC_FLAGS["tilt_beyond_linear_range"]
    return qc


def translation_flags(
    aircraft: Aircraft, vn: np.ndarray, ve: np.ndarray, span: int, dt: float
) -> np.ndarray:
    """Samples with a ground speed above the envelope (raw or held over gaps), widened by
    ``span`` samples on both sides (the acceleration before, the estimate's lag after), and
    by at least :data:`_TRANSLATION_MARGIN_S`: the one translation flag of every method."""
    speed = np.hypot(vn, ve)
    ok = np.isfinite(speed)
    if not ok.any():
        return np.zeros(speed.size, dtype=bool)
    idx = np.where(ok, np.arange(speed.size), -1)
    last = np.maximum.accumulate(idx)
    held = np.where(last >= 0, speed[np.maximum(last, 0)], np.nan)
    first = int(np.flatnonzero(ok)[0])
    held[:first] = speed[first]
    fast = held > aircraft.envelope.max_ground_speed_si()
    span = max(span, int(round(_TRANSLATION_MARGIN_S / dt)))
    return dilate(fast, span) | dilate(fast[::-1], span)[::-1]


def velocity_gaps(have_velocity: np.ndarray, dt: float) -> np.ndarray:
    """Samples before the first velocity, or more than :data:`_VELOCITY_GAP_S` after the last."""
    n = have_velocity.size
    last = np.maximum.accumulate(np.where(have_velocity, np.arange(n), -1))
    return (last < 0) | ((np.arange(n) - last) * dt > _VELOCITY_GAP_S)


def switch_transients(
    model_index: np.ndarray,
    rates: np.ndarray,
    settle_s: Mapping[float, Sequence[float]],
    factor: float,
    dt: float,
) -> np.ndarray:
    """Samples within ``factor`` settling times after each model switch (the
    ``model_switch_transient`` bit of DRBWindPro, batch and live).

    Parameters
    ----------
    model_index : ndarray of int
        Model of each sample (:func:`schedule_flight`).
    rates : ndarray
        Ascent rate of each model.
    settle_s : mapping of float to sequence of float
        Settling times (s) of the models used, by ascent rate (the wind estimate's t63 per
        axis): the longest counts.  A rate never switched into needs no entry.
    factor : float
        Settling times flagged after a switch (``observer.switch_transient``).
    dt : float
        Grid interval (s).

    Returns
    -------
    ndarray of bool

    Examples
    --------
    >>> idx = np.array([0, 0, 1, 1, 1, 1])
    >>> switch_transients(idx, np.array([0.0, 1.0]), {1.0: (1.0, 2.0)}, 1.0, 1.0)
    array([False, False,  True,  True, False, False])
    """
    idx = np.asarray(model_index)
    out = np.zeros(idx.size, bool)
    for k in np.flatnonzero(np.diff(idx)) + 1:
        longest = max(settle_s[float(rates[idx[k]])])
        out[k : k + int(np.ceil(factor * longest / dt))] = True
    return out
