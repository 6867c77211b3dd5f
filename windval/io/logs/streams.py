"""The common intermediate of every UAS log reader: named streams on UTC.

Each flight-log format (DataFlash ``.bin``, MAVLink ``.tlog``, PX4 ``.ulg``,
tabular CSV exports) is read into a :class:`UasStreams`: a few canonical
streams at their native rates, with canonical column names and units, already
on UTC. :func:`windval.state.build.build_state` (a layer above, which
reads them and writes nothing back) then puts them on one uniform
time grid as the UAS state dataset. Readers only map their format's fields to
the columns below; everything after that is shared.

Canonical streams (each a :class:`pandas.DataFrame` indexed by a UTC
``DatetimeIndex``, sorted, unique; every stream and column is optional except
``attitude``):

=================  ==========================================================
stream             columns [units]
=================  ==========================================================
``attitude``       ``roll``, ``pitch``, ``yaw`` [deg; right wing down, nose up,
                   heading clockwise from true north]; ``des_roll``,
                   ``des_pitch``, ``des_yaw`` [deg] (attitude-controller
                   targets, e.g. ArduPilot ATT.DesRoll)
``rates``          ``p``, ``q``, ``r`` [deg/s] body rates
``velocity``       ``vn``, ``ve``, ``vd`` [m/s] inertial velocity, NED, from
                   the autopilot's navigation filter
``position``       ``lat``, ``lon`` [deg], ``alt`` [m AMSL], ``rel_alt`` [m
                   above home / take-off]
``local_position`` ``pn``, ``pe``, ``pd`` [m] local NED from the filter origin
``gps``            ``lat``, ``lon`` [deg], ``alt`` [m AMSL], ``vn``, ``ve``,
                   ``vd`` [m/s] (or ``speed`` [m/s], ``course`` [deg]),
                   ``status`` (3 = 3-D fix), ``nsats``, ``hdop``
``rc``             ``c1`` ... ``c16`` [µs] pilot stick PWM
``throttle``       ``out`` [0..1] throttle output, ``hover`` [0..1]
``ekf_wind``       ``vwn``, ``vwe`` [m/s] the filter's wind as *moving-to*
                   north/east components (ArduPilot XKF2/NKF2, PX4 ``wind``)
``reported_wind``  ``speed`` [m/s], ``from_direction`` [deg] (MAVLink WIND)
``baro``           ``alt`` [m relative], ``climb`` [m/s up]
=================  ==========================================================

Events (:attr:`UasStreams.events`): a DataFrame with columns ``time``
(UTC), ``kind`` (``mode``, ``armed`` or ``landed``) and ``value`` (mode name,
``armed``/``disarmed``, or the autopilot's landed flag ``landed``/``flying``), plus
``number`` (mode number, -1 when unknown).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from windval.errors import ConfigError
from windval.io.common import read_bytes
from windval.io.report import ReadReport

__all__ = [
    "LOG_OPTIONS",
    "UasStreams",
    "STREAM_COLUMNS",
    "COPTER_MODES",
    "empty_events",
    "check_readable",
    "parse_start_time",
    "time_outliers",
    "stream_frame",
    "events_frame",
    "change_mask",
    "STREAM_UNITS",
    "relative_height",
]

#: Options every flight-log reader accepts (besides its own).
LOG_OPTIONS = {"start_time": "UTC time of the first sample, for logs without GPS time"}

#: Column names allowed in each canonical stream.
STREAM_COLUMNS: dict[str, tuple[str, ...]] = {
    "attitude": ("roll", "pitch", "yaw", "des_roll", "des_pitch", "des_yaw"),
    "rates": ("p", "q", "r"),
    "velocity": ("vn", "ve", "vd"),
    "position": ("lat", "lon", "alt", "rel_alt"),
    "local_position": ("pn", "pe", "pd"),
    "gps": ("lat", "lon", "alt", "vn", "ve", "vd", "speed", "course", "status", "nsats", "hdop"),
    "rc": tuple(f"c{i}" for i in range(1, 17)),
    "throttle": ("out", "hover"),
    "ekf_wind": ("vwn", "vwe"),
    "reported_wind": ("speed", "from_direction"),
    "baro": ("alt", "climb"),
}

#: Units (UDUNITS strings) of each canonical column, for readers converting by units.
STREAM_UNITS: dict[str, dict[str, str]] = {
    "attitude": dict.fromkeys(STREAM_COLUMNS["attitude"], "degree"),
    "rates": dict.fromkeys(STREAM_COLUMNS["rates"], "degree s-1"),
    "velocity": dict.fromkeys(STREAM_COLUMNS["velocity"], "m s-1"),
    "position": {"lat": "degree", "lon": "degree", "alt": "m", "rel_alt": "m"},
    "local_position": dict.fromkeys(STREAM_COLUMNS["local_position"], "m"),
    "gps": {
        **dict.fromkeys(("lat", "lon", "course"), "degree"),
        "alt": "m",
        **dict.fromkeys(("vn", "ve", "vd", "speed"), "m s-1"),
        **dict.fromkeys(("status", "nsats", "hdop"), "1"),
    },
    "rc": dict.fromkeys(STREAM_COLUMNS["rc"], "us"),
    "throttle": dict.fromkeys(STREAM_COLUMNS["throttle"], "1"),
    "ekf_wind": dict.fromkeys(STREAM_COLUMNS["ekf_wind"], "m s-1"),
    "reported_wind": {"speed": "m s-1", "from_direction": "degree"},
    "baro": {"alt": "m", "climb": "m s-1"},
}

#: ArduCopter flight-mode numbers (the MODE message and HEARTBEAT.custom_mode).
COPTER_MODES: dict[int, str] = {
    0: "STABILIZE",
    1: "ACRO",
    2: "ALT_HOLD",
    3: "AUTO",
    4: "GUIDED",
    5: "LOITER",
    6: "RTL",
    7: "CIRCLE",
    8: "POSITION",
    9: "LAND",
    10: "OF_LOITER",
    11: "DRIFT",
    13: "SPORT",
    14: "FLIP",
    15: "AUTOTUNE",
    16: "POSHOLD",
    17: "BRAKE",
    18: "THROW",
    19: "AVOID_ADSB",
    20: "GUIDED_NOGPS",
    21: "SMART_RTL",
    22: "FLOWHOLD",
    23: "FOLLOW",
    24: "ZIGZAG",
    25: "SYSTEMID",
    26: "AUTOROTATE",
    27: "AUTO_RTL",
    28: "TURTLE",
}


@dataclass
class UasStreams:
    """One flight log's streams, on UTC, in canonical names and units.

    Attributes
    ----------
    format : str
        Registered reader format name.
    raw_files : list of str
        Names of the files read.
    source : str
        Vehicle and firmware (e.g. ``"ArduCopter V3.6.4, fmuv5"``).
    streams : dict of str to pandas.DataFrame
        Canonical streams (see the module docstring).
    params : dict of str to float
        Autopilot parameters (last value in the log).
    events : pandas.DataFrame
        Mode changes and arming events.
    time_attrs : dict
        Attributes describing how times were tied to UTC.
    report : ReadReport
        Counts of what was read and dropped.
    native : dict of str to pandas.DataFrame
        Original per-message streams at native rates (for ``raw=True``).
    native_fn : callable, optional
        Builds further native streams on demand (readers with many message types
        use it so that the gridded state does not pay for them).
    """

    format: str
    raw_files: list[str]
    source: str
    streams: dict[str, pd.DataFrame]
    params: dict[str, float]
    events: pd.DataFrame
    time_attrs: dict[str, object]
    report: ReadReport
    native: dict[str, pd.DataFrame] = field(default_factory=dict)
    native_fn: Callable[[], dict[str, pd.DataFrame]] | None = None

    def native_streams(self) -> dict[str, pd.DataFrame]:
        """All native streams: :attr:`native` plus those built by :attr:`native_fn`."""
        return {**self.native, **(self.native_fn() if self.native_fn is not None else {})}

    def stream(self, name: str) -> pd.DataFrame | None:
        """Return a stream, or None when the log does not have it."""
        df = self.streams.get(name)
        return df if df is not None and len(df) else None


def empty_events() -> pd.DataFrame:
    """An events table with no rows and the canonical columns."""
    return pd.DataFrame(
        {
            "time": pd.Series([], dtype="datetime64[ns]"),
            "kind": pd.Series([], dtype=object),
            "value": pd.Series([], dtype=object),
            "number": pd.Series([], dtype="int64"),
        }
    )


# Helpers shared by the UAS readers (dataflash, tlog, ulog, uas_csv)


def check_readable(path: str | os.PathLike[str]) -> str:
    """Return ``path`` as a string, or raise :class:`FormatError` if it cannot be read.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    str
    """
    read_bytes(path, 1)
    return os.fspath(path)


def parse_start_time(value: object) -> np.datetime64:
    """Parse the ``start_time`` option into UTC ``datetime64[ns]``.

    Parameters
    ----------
    value : str, datetime.datetime, pandas.Timestamp or numpy.datetime64
        A time with an explicit zone (``2018-06-05T13:00:00Z``,
        ``...+02:00``); a ``numpy.datetime64`` is taken as UTC.

    Returns
    -------
    numpy.datetime64
        UTC, nanosecond unit.

    Raises
    ------
    ConfigError
        When the value is not a time or has no time zone.
    """
    if isinstance(value, np.datetime64):
        if np.isnat(value):
            raise ConfigError("start_time is NaT")
        return value.astype("datetime64[ns]")
    try:
        ts = pd.Timestamp(value)  # type: ignore[arg-type]
    except (ValueError, TypeError, OverflowError):
        raise ConfigError(
            f"start_time {value!r} is not an ISO 8601 time (e.g. 2018-06-05T13:00:00Z)"
        ) from None
    if ts is pd.NaT:
        raise ConfigError(f"start_time {value!r} is not a time")
    if ts.tzinfo is None:
        raise ConfigError(
            f"start_time {value!r} has no time zone; add Z for UTC or an offset "
            "(e.g. 2018-06-05T13:00:00Z)"
        )
    return np.datetime64(ts.tz_convert("UTC").tz_localize(None).as_unit("ns"), "ns")


def time_outliers(values: np.ndarray, margin: float) -> np.ndarray:
    """Mark values far outside the bulk of a time series (e.g. corrupted time stamps).

    Parameters
    ----------
    values : numpy.ndarray
        Times as numbers (any unit) or ``datetime64``; NaN/NaT are never outliers.
    margin : float
        Slack beyond the 1st..99th percentile range, in the unit of ``values``
        (plus 10 % of that range).

    Returns
    -------
    numpy.ndarray of bool
        True for outliers.
    """
    v = np.asarray(values)
    if v.dtype.kind == "M":
        ok = ~np.isnat(v)
        x = v.astype("datetime64[ns]").astype(np.int64).astype(np.float64)
    else:
        x = v.astype(np.float64)
        ok = np.isfinite(x)
    out = np.zeros(v.shape, dtype=bool)
    if ok.sum() < 3:
        return out
    lo, hi = np.percentile(x[ok], [1.0, 99.0])
    pad = 0.1 * (hi - lo) + margin
    out[ok] = (x[ok] < lo - pad) | (x[ok] > hi + pad)
    return out


def stream_frame(
    times: np.ndarray,
    columns: Mapping[str, np.ndarray],
    report: ReadReport | None = None,
    what: str = "",
) -> pd.DataFrame:
    """Build one canonical stream: UTC index rounded to µs, sorted, unique.

    Parameters
    ----------
    times : numpy.ndarray of datetime64
        UTC of each row; NaT rows are left out.
    columns : mapping of str to numpy.ndarray
        Column values, one per row.
    report : ReadReport, optional
        Receives the count of repeated time stamps dropped.
    what : str
        Name used in the drop reason (e.g. ``"ATTITUDE"``).

    Returns
    -------
    pandas.DataFrame
        Indexed by a ``DatetimeIndex`` named ``time``.
    """
    t = np.asarray(times, dtype="datetime64[ns]").astype("datetime64[us]").astype("datetime64[ns]")
    far = time_outliers(t, 600e9)
    if far.any() and report is not None:
        report.drop(f"{what}: time far outside the log's time span", count=int(far.sum()))
    keep = ~np.isnat(t) & ~far
    order = np.flatnonzero(keep)[np.argsort(t[keep], kind="stable")]
    t = t[order]
    dup = np.zeros(t.size, dtype=bool)
    dup[1:] = t[1:] == t[:-1]
    if dup.any() and report is not None:
        report.drop(f"{what}: repeated time stamp (first kept)", count=int(dup.sum()))
    rows = order[~dup]
    data = {name: np.asarray(values)[rows] for name, values in columns.items()}
    return pd.DataFrame(data, index=pd.DatetimeIndex(t[~dup], name="time"))


def events_frame(
    times: np.ndarray, kinds: np.ndarray, values: np.ndarray, numbers: np.ndarray
) -> pd.DataFrame:
    """Build the events table (``time``, ``kind``, ``value``, ``number``), sorted by time.

    Parameters
    ----------
    times : numpy.ndarray of datetime64
    kinds, values : numpy.ndarray of str
    numbers : numpy.ndarray of int
        Mode numbers, -1 for arming events.

    Returns
    -------
    pandas.DataFrame
    """
    t = np.asarray(times, dtype="datetime64[ns]")
    if t.size == 0:
        return empty_events()
    keep = ~np.isnat(t)
    df = pd.DataFrame(
        {
            "time": t[keep],
            "kind": np.asarray(kinds, dtype=object)[keep],
            "value": np.asarray(values, dtype=object)[keep],
            "number": np.asarray(numbers, dtype=np.int64)[keep],
        }
    )
    return df.sort_values("time", kind="stable").reset_index(drop=True)


def change_mask(*arrays: np.ndarray) -> np.ndarray:
    """True at the first element and wherever any of the arrays changes value."""
    n = len(arrays[0])
    out = np.zeros(n, dtype=bool)
    if n:
        out[0] = True
        for a in arrays:
            a = np.asarray(a)
            out[1:] |= a[1:] != a[:-1]
    return out


def relative_height(alt: np.ndarray) -> tuple[np.ndarray, float]:
    """Height above take-off from an absolute altitude, when no relative one is logged.

    The take-off altitude is the first finite value (the log is taken to start on the
    ground, as the barometric fallback of the state builder does).

    Parameters
    ----------
    alt : numpy.ndarray
        Absolute altitude [m] (AMSL or ellipsoidal), in time order.

    Returns
    -------
    rel_alt : numpy.ndarray
        ``alt`` minus the take-off altitude [m] (all NaN when no value is finite).
    base : float
        The take-off altitude [m] (NaN when no value is finite).
    """
    a = np.asarray(alt, dtype=np.float64)
    finite = np.flatnonzero(np.isfinite(a))
    base = float(a[finite[0]]) if finite.size else float("nan")
    return a - base, base
