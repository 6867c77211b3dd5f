"""The common intermediate of every UAS log reader: named streams on UTC.

Each flight-log format (DataFlash ``.bin``, MAVLink ``.tlog``, PX4 ``.ulg``,
tabular CSV exports) is read into a :class:`UasStreams`: a few canonical
streams at their native rates, with canonical column names and units, already
on UTC. :func:`windval.io.uas_state.build_state` then puts them on one uniform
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
(UTC), ``kind`` (``mode`` or ``armed``) and ``value`` (mode name, or
``armed``/``disarmed``), plus ``number`` (mode number, -1 when unknown).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from windval.io.report import ReadReport

__all__ = ["UasStreams", "STREAM_COLUMNS", "COPTER_MODES"]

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
