"""GPS time to UTC, and the fit of an autopilot's boot clock against GPS.

Two facts drive this module (see ``docs/uas-logs.md``):

* GPS time runs ahead of UTC by the leap seconds inserted since 1980: 17 s
  from 2015-07-01 to 2016-12-31 and 18 s from 2017-01-01 (no leap second
  since). pymavlink assumes 18 s for every log, so its times for 2016 logs are
  a second late; windval uses the table below.
* The autopilot's crystal drifts by tens of ppm against GPS, so one constant
  offset is not enough for a long flight: :func:`fit_boot_clock` fits
  ``UTC = a + b * boot_time`` robustly over every good fix and reports the
  residual scatter.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass

import numpy as np
from scipy.stats import median_abs_deviation

from windval.errors import DataError

__all__ = [
    "utc_days",
    "GPS_EPOCH",
    "LEAP_SECONDS",
    "gps_to_utc",
    "gps_minus_utc",
    "ClockFit",
    "fit_boot_clock",
    "stamp_quantum",
]

#: The GPS time origin, 1980-01-06 00:00:00 (UTC and GPS agreed then).
GPS_EPOCH = np.datetime64("1980-01-06T00:00:00", "ns")

#: (UTC date from which the offset holds, GPS - UTC in seconds).
LEAP_SECONDS: tuple[tuple[str, int], ...] = (
    ("1981-07-01", 1),
    ("1982-07-01", 2),
    ("1983-07-01", 3),
    ("1985-07-01", 4),
    ("1988-01-01", 5),
    ("1990-01-01", 6),
    ("1991-01-01", 7),
    ("1992-07-01", 8),
    ("1993-07-01", 9),
    ("1994-07-01", 10),
    ("1996-01-01", 11),
    ("1997-07-01", 12),
    ("1999-01-01", 13),
    ("2006-01-01", 14),
    ("2009-01-01", 15),
    ("2012-07-01", 16),
    ("2015-07-01", 17),
    ("2017-01-01", 18),
)

# Boot times more than 100 years from the reference map to NaT (corrupt stamps).
_MAX_SPAN_S = 100 * 365.25 * 86400.0
_LEAP_UTC = np.array([np.datetime64(d, "ns") for d, _ in LEAP_SECONDS])
_LEAP_VAL = np.array([n for _, n in LEAP_SECONDS], dtype=np.int64)


def gps_minus_utc(gps_time: np.ndarray) -> np.ndarray:
    """Return GPS − UTC (whole seconds) in force at each GPS time.

    Parameters
    ----------
    gps_time : numpy.ndarray of datetime64[ns]
        Times on the GPS time scale.

    Returns
    -------
    numpy.ndarray of int64
        Leap-second offsets [s].
    """
    gps_time = np.asarray(gps_time, dtype="datetime64[ns]")
    # A leap second applies from its UTC date, i.e. from GPS time date + new offset.
    thresholds = _LEAP_UTC + (_LEAP_VAL * 1_000_000_000).astype("timedelta64[ns]")
    idx = np.searchsorted(thresholds, gps_time, side="right")
    out = np.zeros(gps_time.shape, dtype=np.int64)
    has = idx > 0
    out[has] = _LEAP_VAL[idx[has] - 1]
    return out


def gps_to_utc(week: np.ndarray, ms_of_week: np.ndarray) -> np.ndarray:
    """Convert GPS week and milliseconds of week to UTC.

    Parameters
    ----------
    week : array_like of int
        GPS week number (continuous, not modulo 1024).
    ms_of_week : array_like
        Milliseconds since the start of the GPS week [ms].

    Returns
    -------
    numpy.ndarray of datetime64[ns]
        UTC times.
    """
    week = np.asarray(week, dtype=np.int64)
    ms = np.asarray(ms_of_week, dtype=np.float64)
    ns = week * 604_800 * 1_000_000_000 + np.round(ms * 1e6).astype(np.int64)
    gps = GPS_EPOCH + ns.astype("timedelta64[ns]")
    leap = gps_minus_utc(gps)
    return gps - (leap * 1_000_000_000).astype("timedelta64[ns]")


@dataclass(frozen=True)
class ClockFit:
    """A linear map from autopilot boot time to UTC.

    Attributes
    ----------
    boot_ref_us : int
        Boot time of the reference point [µs].
    utc_ref : numpy.datetime64
        UTC at the reference point.
    rate : float
        UTC seconds per boot second (1 + drift).
    n_used, n_rejected : int
        Fixes used and rejected as outliers.
    residual_std_s, residual_p025_s, residual_p975_s, residual_max_abs_s : float
        Scatter of the residuals of the used fixes [s].
    source : str
        What the fixes were (e.g. ``"GPS GWk/GMS at GPA.SMS"``).
    """

    boot_ref_us: int
    utc_ref: np.datetime64
    rate: float
    n_used: int
    n_rejected: int
    residual_std_s: float
    residual_p025_s: float
    residual_p975_s: float
    residual_max_abs_s: float
    source: str

    @classmethod
    def fixed(cls, boot_ref_us: int, utc_ref: np.datetime64, source: str) -> ClockFit:
        """A clock tied to UTC at one point only (no drift, no scatter), e.g. a user's start time.

        Parameters
        ----------
        boot_ref_us : int
            Boot time of the reference point [µs].
        utc_ref : numpy.datetime64
            UTC at that point.
        source : str
            What the reference is.

        Returns
        -------
        ClockFit
        """
        nan = float("nan")
        return cls(int(boot_ref_us), utc_ref, 1.0, 0, 0, nan, nan, nan, nan, source)

    @property
    def drift_ppm(self) -> float:
        """Clock drift of the autopilot against GPS [ppm] (negative: boot clock fast)."""
        return (self.rate - 1.0) * 1e6

    def to_utc(self, boot_us: np.ndarray) -> np.ndarray:
        """Map boot times [µs] to UTC (``datetime64[ns]``, rounded to µs; NaT for NaN)."""
        dt_s = (np.asarray(boot_us, dtype=np.float64) - self.boot_ref_us) * 1e-6 * self.rate
        bad = ~np.isfinite(dt_s) | (np.abs(dt_s) > _MAX_SPAN_S)
        us = np.round(np.where(bad, 0.0, dt_s) * 1e6).astype(np.int64)
        base = self.utc_ref.astype("datetime64[us]")
        out = (base + us.astype("timedelta64[us]")).astype("datetime64[ns]")
        out[bad] = np.datetime64("NaT")
        return out

    def to_attrs(self) -> dict[str, object]:
        """Global attributes describing the fit."""
        return {
            "time_reference": self.source,
            "time_fit_drift_ppm": round(self.drift_ppm, 3),
            "time_fit_fixes_used": int(self.n_used),
            "time_fit_fixes_rejected": int(self.n_rejected),
            "time_fit_residual_std_s": round(self.residual_std_s, 6),
            "time_fit_residual_p025_s": round(self.residual_p025_s, 6),
            "time_fit_residual_p975_s": round(self.residual_p975_s, 6),
            "time_fit_residual_max_abs_s": round(self.residual_max_abs_s, 6),
        }


def _robust_line(x: np.ndarray, y: np.ndarray, min_span_s: float) -> tuple[float, float]:
    """Intercept and slope of ``y ~ x`` by Theil-Sen (median of pairwise slopes)."""
    if x.size < 2 or np.ptp(x) < min_span_s:
        return float(np.median(y)), 0.0
    idx = np.unique(np.linspace(0, x.size - 1, min(x.size, 400)).round().astype(int))
    xs, ys = x[idx], y[idx]
    i, j = np.triu_indices(xs.size, k=1)
    dx = xs[j] - xs[i]
    ok = dx > 0
    slope = float(np.median((ys[j] - ys[i])[ok] / dx[ok])) if ok.any() else 0.0
    return float(np.median(y - slope * x)), slope


def stamp_quantum(y: np.ndarray) -> float:
    """The step of quantised clock differences [s] (0 when they look continuous).

    Parameters
    ----------
    y : numpy.ndarray
        UTC − boot time of each fix [s], before any fit.

    Returns
    -------
    float
        The median step between the distinct values of ``y`` rounded to µs: 1 ms for
        millisecond stamps, 20 ms where an autopilot stamps fixes on a 50 Hz loop (ArduCopter
        3.6.4's ``GPA.SMS`` steps 180/200/220 ms, so UTC − SMS takes only 0 and ±20 ms), a µs
        or less for stamps that are not quantised. The median keeps a few odd fixes from
        changing it.

    Examples
    --------
    >>> stamp_quantum(np.array([0.0, 0.02, 0.02, -0.02, 0.0, 0.04]))
    0.02
    """
    values = np.unique(np.round(np.asarray(y, dtype=np.float64) * 1e6))
    if values.size < 2:
        return 0.0
    return float(np.median(np.diff(values))) * 1e-6


def _scale(res: np.ndarray, floor: float) -> float:
    """Robust standard deviation (1.4826·MAD, scipy's ``scale="normal"``) of ``res``, at
    least ``floor``."""
    return max(float(median_abs_deviation(res, scale="normal")), floor)


def fit_boot_clock(
    boot_us: np.ndarray,
    utc: np.ndarray,
    *,
    source: str,
    reject_sigma: float = 5.0,
    iterations: int = 4,
    min_span_s: float = 20.0,
    max_drift_ppm: float = 1000.0,
) -> ClockFit:
    """Fit ``UTC = a + b * boot`` over GPS fixes, rejecting outliers.

    Parameters
    ----------
    boot_us : array_like
        Boot-clock time of each fix [µs].
    utc : array_like of datetime64
        UTC of each fix.
    source : str
        Description of the fixes, stored in the result.
    reject_sigma : float
        Fixes farther than this many robust standard deviations (1.4826·MAD, at
        least 1 ms and at least one quantum of the stamps, :func:`stamp_quantum`) from the
        fit are rejected, iteratively. Without the quantum, stamps that take only a few
        values (0 and ±20 ms) have a MAD of 0 and every fix one step off would be rejected.
    iterations : int
        Number of fit/reject rounds.
    min_span_s : float
        Fixes must span at least this long [s] for the drift to be fitted;
        shorter spans fit an offset only (a slope from a few seconds is noise).
    max_drift_ppm : float
        A fitted drift beyond this [ppm] is implausible for a crystal; the fit
        then falls back to an offset only.

    Returns
    -------
    ClockFit

    Raises
    ------
    DataError
        With no usable fix.
    """
    boot = np.asarray(boot_us, dtype=np.float64)
    t = np.asarray(utc, dtype="datetime64[ns]")
    ok = np.isfinite(boot) & ~np.isnat(t)
    boot, t = boot[ok], t[ok]
    if boot.size == 0:
        raise DataError(
            "the log has no GPS fix with a valid time, so its clock cannot be tied to UTC; "
            "give the UTC time of the first sample (start_time option)"
        )
    ref_b = float(np.median(boot))
    ref_i = int(np.argmin(np.abs(boot - ref_b)))
    ref_b = float(boot[ref_i])
    ref_t = t[ref_i]
    x = (boot - ref_b) * 1e-6
    y = (t - ref_t).astype(np.int64) * 1e-9 - x  # UTC - boot, relative [s]
    # Robust start (Theil-Sen on at most 400 fixes), so that even many late fixes (e.g. a
    # third of them 1 s off) cannot pull the first least-squares line away.
    a, c = _robust_line(x, y, min_span_s)
    res = y - (a + c * x)
    floor = max(1e-3, stamp_quantum(y))
    scale = _scale(res, floor)
    use = np.abs(res) <= reject_sigma * scale
    for _ in range(iterations):
        if use.sum() >= 2 and np.ptp(x[use]) >= min_span_s:
            c, a = np.polyfit(x[use], y[use], 1)
        else:
            c, a = 0.0, float(np.median(y[use]))
        res = y - (a + c * x)
        scale = _scale(res[use], floor)
        new_use = np.abs(res) <= reject_sigma * scale
        if new_use.sum() == 0 or np.array_equal(new_use, use):
            use = new_use if new_use.sum() else use
            break
        use = new_use
    if abs(c) * 1e6 > max_drift_ppm:
        c = 0.0
        a = float(np.median(y[use]))
        source += f" (fitted drift beyond {max_drift_ppm:g} ppm rejected; offset only)"
    elif c == 0.0:
        source += " (offset only: fixes span too short to fit the drift)"
    res = (y - (a + c * x))[use]
    rate = 1.0 + c
    utc_ref = ref_t + np.timedelta64(int(round(a * 1e9)), "ns")
    return ClockFit(
        boot_ref_us=int(round(ref_b)),
        utc_ref=utc_ref,
        rate=float(rate),
        n_used=int(use.sum()),
        n_rejected=int((~use).sum()),
        residual_std_s=float(np.std(res)) if res.size > 1 else 0.0,
        residual_p025_s=float(np.percentile(res, 2.5)),
        residual_p975_s=float(np.percentile(res, 97.5)),
        residual_max_abs_s=float(np.max(np.abs(res))),
        source=source,
    )


def utc_days(time: np.ndarray) -> list[datetime.date]:
    """The UTC dates of the times ``time``, sorted (NaT ignored).

    Examples
    --------
    >>> utc_days(np.array(["2026-05-01T23:59", "NaT", "2026-05-02T00:01"], "datetime64[s]"))
    [datetime.date(2026, 5, 1), datetime.date(2026, 5, 2)]
    """
    t = np.asarray(time, dtype="datetime64[ns]")
    t = t[~np.isnat(t)]
    return [d.item() for d in np.unique(t.astype("datetime64[D]"))]
