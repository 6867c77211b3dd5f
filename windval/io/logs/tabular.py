"""Tabular UAS exports (CSV) as UAS streams, with a column mapping.

A CSV export has no fixed layout, so the reader needs a *mapping* from the
canonical ``stream.column`` names of :mod:`windval.io.uas_streams` (e.g.
``attitude.roll``) to the file's column names, with optional unit scale
factors, plus how to read time. The mapping comes from a built-in preset
(:data:`PRESETS`), a YAML file or dict (``mapping=``), or options
(``columns=``, ``time_column=`` ...); later sources override earlier ones.

Example mapping file::

    columns:
      attitude.roll: solo_roll              # degrees already
      attitude.pitch: {column: pitch_rad, scale: 57.29577951308232}
      reference.wind_speed: {column: [sonic_wind, sonic_wspd], optional: true}
    time_column: datetime                   # ISO 8601; zone from the string
    utc_offset: 0                           # for zone-less time stamps (local = UTC + h)

Attitude may also be a quaternion (``attitude.qw/qx/qy/qz``) and velocity a world- or
body-frame vector (``velocity.x/y/z`` with ``velocity_frame``), in the frames the mapping
names (``frames: {world: enu, body: flu}``); any column may carry ``units`` (pint); an
anemometer on the airframe (``anemometer.x/y/z``) gives a reference wind. All frame
conversions go through :func:`windval.io.logs.frames.to_ned_frd`.

``reference.<name>`` entries, and every column the mapping does not use, go to
``native["reference"]`` (e.g. a co-located sonic anemometer's wind) so that
calibration can use them. A file without a time column needs ``start_time``
(UTC of the first row) and ``sample_rate_hz``; an ``index`` column then gives
the row's sample number.

Rows with unparseable times or numbers, or the wrong number of fields, are
dropped and counted with the line of the first one; empty cells and NaN
tokens are missing values, not errors.
"""

from __future__ import annotations

import csv
import io
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from windval.errors import ConfigError, DataError, FormatError
from windval.io.common import (
    OFFSET_NOT_USED,
    as_ns,
    check_options,
    read_bytes,
    resolve_utc_offset,
)
from windval.io.logs.mapping import load_mapping, merge_mappings
from windval.io.logs.streams import (
    STREAM_COLUMNS,
    STREAM_UNITS,
    UasStreams,
    empty_events,
    parse_start_time,
    relative_height,
    time_outliers,
)
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = ["csv_streams", "sniff_uas_csv", "PRESETS", "ColumnSpec", "CsvMapping"]

FORMAT = "uas_csv"

_MISSING = {"", "nan", "na", "n/a", "null", "none"}
_TIME_NAMES = ("datetime", "date_time", "time_utc", "utc", "timestamp", "time", "date")
_ZONE = re.compile(r"(?:Z|[+-]\d{2}:?\d{2})$")
_CROWE_REF = "Crowe, Pamula, Cheung, De Wekker (2020), Sensors 20(19):5638"
_CROWE_NOTES = [
    "Crowe 2020 export: 1 Hz values already averaged and time-matched by the authors, not "
    "raw autopilot logs; roll/pitch sign convention not documented (taken as ArduPilot's: "
    "right wing down, nose up positive); sonic direction taken as meteorological "
    "from-direction",
    "Crowe 2020 060320 files: solo_wind / mav_wind hold the sonic anemometer speed (not a "
    "drone estimate), matched to each drone's rows separately (same values, not row by row); "
    "060320 solo acc_x = acc_y = acc_z and 032620 mav acc_y = acc_z (export bugs)",
]


class ColumnSpec(BaseModel):
    """Where one canonical column comes from.

    Attributes
    ----------
    column : str or list of str
        CSV column name, or candidates (the first present is used).
    scale, offset : float
        ``value = raw * scale + offset`` (unit conversion).
    units : str, optional
        Units of ``raw * scale + offset`` (UDUNITS/pint, e.g. ``rad/s``, ``cm s-1``),
        converted through pint to the canonical column's units.
    optional : bool
        When True a missing column is skipped instead of an error.
    """

    model_config = ConfigDict(extra="forbid")

    column: str | list[str]
    scale: float = 1.0
    offset: float = 0.0
    units: str | None = None
    optional: bool = False


class FramesSpec(BaseModel):
    """The log's frames (``frames: {world: enu, body: flu}``).

    Attributes
    ----------
    world : {"ned", "enu"}
        World frame of the attitude and of world-frame vectors.
    body : {"frd", "flu"}
        Body frame of the attitude, the body rates and body-frame vectors.
    """

    model_config = ConfigDict(extra="forbid")

    world: Literal["ned", "enu"] = "ned"
    body: Literal["frd", "flu"] = "frd"


class CsvMapping(BaseModel):
    """A CSV column mapping (preset, YAML file or options).

    Attributes
    ----------
    columns : dict
        Canonical ``stream.column`` (or ``reference.<name>``) -> CSV column
        name, list of candidates, or :class:`ColumnSpec`.
    time_column : str or list of str, optional
        Time column (candidates); auto-detected (``datetime``, ``time`` ...)
        when omitted.
    time_format : str, optional
        ``None`` (ISO 8601), a ``strftime`` format, ``unix``/``unix_ms``/
        ``unix_us`` (epoch numbers, UTC) or ``elapsed_s`` (seconds after
        ``start_time``).
    utc_offset : float or str, optional
        Hours, local = UTC + offset, for time stamps without a zone.
    sample_rate_hz : float, optional
        Row rate for files without a time column [Hz].
    delimiter : str, optional
        Field separator (default: guessed from the header among ``, ; TAB``).
    source : str, optional
        Vehicle description stored in the streams.
    frames : FramesSpec, optional
        World and body frames of the attitude (quaternion or Euler), the body rates, the
        ``velocity.x/y/z`` and the ``anemometer.x/y/z`` columns; NED/FRD when omitted
        (needed with a quaternion, ``velocity.x/y/z`` or ``anemometer.*``).
    velocity_frame : {"world", "body"}, optional
        Frame of ``velocity.x/y/z`` (required with them).
    description : str
    notes : list of str
        Caveats copied into the read report.
    """

    model_config = ConfigDict(extra="forbid")

    columns: dict[str, str | list[str] | ColumnSpec] = Field(default_factory=dict)
    time_column: str | list[str] | None = None
    time_format: str | None = None
    utc_offset: float | str | None = None
    sample_rate_hz: float | None = Field(default=None, gt=0)
    delimiter: str | None = None
    source: str | None = None
    frames: FramesSpec | None = None
    velocity_frame: Literal["world", "body"] | None = None
    description: str = ""
    notes: list[str] = Field(default_factory=list)


def _crowe(prefix: str, vehicle: str) -> dict[str, Any]:
    return {
        "description": f"{vehicle} 1 Hz attitude beside a sonic anemometer ({_CROWE_REF}; "
        "github asthecroweflies/drone_ml_wind_estimation)",
        "source": f"{vehicle}, 1 Hz averages exported by {_CROWE_REF}",
        "columns": {
            "attitude.roll": f"{prefix}_roll",
            "attitude.pitch": f"{prefix}_pitch",
            "reference.wind_speed": {
                "column": ["sonic_wind", "sonic_wspd", f"{prefix}_wind"],
                "optional": True,
            },
            "reference.wind_from_direction": {
                "column": ["sonic_wind_dir", "sonic_wdir"],
                "optional": True,
            },
        },
        "time_column": ["datetime"],
        "notes": _CROWE_NOTES,
    }


#: Built-in mappings. ``crowe2020_solo``: the 3DR Solo files (``solo_*``);
#: ``crowe2020_mav``: the second drone (``mav_*``; its acc columns are in g, the
#: Solo's in m/s²; both kept unmapped in ``native["reference"]``).
PRESETS: dict[str, dict[str, Any]] = {
    "crowe2020_solo": _crowe("solo", "3DR Solo"),
    "crowe2020_mav": _crowe("mav", "second hovering multirotor ('mav')"),
}


# --------------------------------------------------------------------------------------
# Mapping
# --------------------------------------------------------------------------------------


def _merge(*layers: Mapping[str, Any]) -> CsvMapping:
    return merge_mappings(
        layers, CsvMapping, "columns", "CSV", "stream.column names to CSV columns"
    )


def _check_key(key: str) -> tuple[str, str]:
    stream, _, col = key.partition(".")
    if col in FRAME_INPUTS.get(stream, ()):
        return stream, col
    if stream == "reference" and re.fullmatch(r"[A-Za-z_]\w*", col):
        return stream, col
    if stream in STREAM_COLUMNS and col in STREAM_COLUMNS[stream]:
        return stream, col
    known = ", ".join(f"{s}.{c}" for s, cols in STREAM_COLUMNS.items() for c in cols)
    known += ", " + ", ".join(f"{s}.{c}" for s, cols in FRAME_INPUTS.items() for c in cols)
    raise ConfigError(f"unknown mapping target {key!r}; use reference.<name> or one of: {known}")


def _spec(value: str | list[str] | ColumnSpec) -> ColumnSpec:
    return value if isinstance(value, ColumnSpec) else ColumnSpec(column=value)


def _candidates(column: str | list[str]) -> list[str]:
    return [column] if isinstance(column, str) else list(column)


def _resolve(
    mapping: CsvMapping, header: list[str], path: str
) -> dict[tuple[str, str], tuple[str, ColumnSpec]]:
    """(stream, column) -> (CSV column, spec) for every mapping entry present in the file."""
    out = {}
    for key, value in mapping.columns.items():
        target = _check_key(key)
        spec = _spec(value)
        found = next((c for c in _candidates(spec.column) if c in header), None)
        if found is None:
            if spec.optional:
                continue
            raise ConfigError(
                f"column {spec.column!r} (mapped to {key}) is not in the file; "
                f"columns: {', '.join(header)}",
                path=path,
            )
        out[target] = (found, spec)
    return out


def _preset_for(header: list[str]) -> str | None:
    for name, preset in PRESETS.items():
        cols = preset["columns"]
        required = [v for v in cols.values() if isinstance(v, str)]
        if required and all(c in header for c in required):
            return name
    return None


def _auto_columns(header: list[str]) -> dict[str, str] | None:
    """Map unique ``*roll``/``*pitch``/``*yaw`` columns (e.g. ``solo_roll``) to attitude."""
    out = {}
    for axis in ("roll", "pitch", "yaw"):
        hits = [c for c in header if re.fullmatch(rf"(.*[_.\s])?{axis}(_deg)?", c.lower())]
        if len(hits) == 1:
            out[f"attitude.{axis}"] = hits[0]
    return out if {"attitude.roll", "attitude.pitch"} <= set(out) else None


# --------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------


def _decode(data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _guess_delimiter(line: str) -> str:
    counts = {d: line.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def _rows(text: str, delimiter: str | None, report: ReadReport, path: str):
    """Header, string matrix of the well-formed rows, and their line numbers."""
    lines = text.splitlines()
    first = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if first is None:
        raise FormatError("empty CSV file", path=path)
    delim = delimiter or _guess_delimiter(lines[first])
    reader = csv.reader(io.StringIO("\n".join(lines[first:])), delimiter=delim)
    try:
        header = [h.strip() for h in next(reader)]
    except csv.Error as exc:
        raise FormatError(f"unreadable CSV header: {exc}", path=path, line=first + 1) from None
    if len(header) < 2:
        raise FormatError("the CSV header has fewer than two columns", path=path, line=first + 1)
    dups = sorted({h for h in header if header.count(h) > 1})
    if dups:
        raise FormatError(f"repeated column name(s) {dups}", path=path, line=first + 1)
    rows, numbers = [], []
    while True:
        try:
            row = next(reader)
        except StopIteration:
            break
        except csv.Error:
            report.drop("malformed CSV line", line=first + reader.line_num)
            continue
        line = first + reader.line_num
        if not row or all(not f.strip() for f in row):
            continue
        if len(row) != len(header):
            report.drop("wrong number of fields", line=line)
            continue
        rows.append([f.strip() for f in row])
        numbers.append(line)
    matrix = np.array(rows, dtype=object).reshape(len(rows), len(header))
    return header, matrix, np.asarray(numbers, dtype=np.int64)


def _numeric(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Float values and the mask of unparseable (non-missing, non-numeric) cells."""
    s = pd.Series(values, dtype=object)
    missing = s.str.lower().isin(_MISSING).to_numpy()
    num = pd.to_numeric(s.where(~missing, None), errors="coerce").to_numpy(dtype=np.float64)
    bad = np.isnan(num) & ~missing
    return num, bad


def _parse_times(
    values: np.ndarray,
    time_format: str | None,
    utc_offset: object,
    start_time: object,
    path: str,
) -> tuple[np.ndarray, str]:
    """UTC ``datetime64[ns]`` of each time cell (NaT where unparseable) and a description."""
    if time_format in ("unix", "unix_ms", "unix_us", "elapsed_s"):
        num, _ = _numeric(values)
        factor = {"unix": 1e6, "unix_ms": 1e3, "unix_us": 1.0, "elapsed_s": 1e6}[time_format]
        us = np.round(num * factor)
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(us) & (np.abs(us) < 4e18)  # beyond: an int64 overflow, not a time
        out = np.full(values.size, np.datetime64("NaT"), dtype="datetime64[ns]")
        base = np.datetime64(0, "us")
        what = f"{time_format} numbers"
        if time_format == "elapsed_s":
            if start_time is None:
                raise DataError("time_format elapsed_s needs start_time (UTC of time 0)", path=path)
            base = parse_start_time(start_time).astype("datetime64[us]")
            what = f"seconds after start_time {start_time}"
        out[ok] = as_ns(base + us[ok].astype(np.int64).astype("timedelta64[us]"))
        return out, what
    s = pd.Series(values, dtype=object).astype(str)
    fmt = time_format or "ISO8601"
    zoned = s.str.contains(_ZONE).to_numpy() | ("%z" in fmt)
    out = np.full(values.size, np.datetime64("NaT"), dtype="datetime64[ns]")
    if zoned.any():
        out[zoned] = _parse_stamps(s[zoned], fmt, utc=True)
    what = f"time stamps ({'ISO 8601' if time_format is None else time_format})"
    if (~zoned).any():
        naive = _parse_stamps(s[~zoned], fmt, utc=False)
        if (~np.isnat(naive)).any():
            offset = resolve_utc_offset(
                utc_offset, None, path, required=True, what="the CSV time stamps"
            )
            assert offset is not None
            naive = naive - np.timedelta64(int(round(offset * 3600e6)), "us")
            what += f", local time UTC{offset:+g} h"
        out[~zoned] = naive
    if zoned.any():
        what += ", zone from the strings"
    return out, what


def _parse_stamps(s: pd.Series, fmt: str, *, utc: bool) -> np.ndarray:
    """Strings -> ``datetime64[ns]`` (UTC when ``utc``), NaT where unparseable or unrepresentable.

    A damaged column may defeat pandas' vectorised parse (mixed zones among the naive
    stamps, a mixture of formats): the cells are then parsed one by one, and a cell that
    does not parse, or carries a zone among naive stamps, is NaT (dropped and counted by
    the caller). A year pandas holds but nanoseconds cannot (9999) is NaT, never a wrap.
    """
    try:
        t = pd.to_datetime(s, utc=utc, format=fmt, errors="coerce")
        if utc:
            t = t.dt.tz_convert(None)
        return as_ns(t.to_numpy())
    except (ValueError, TypeError, OverflowError):
        pass
    out = np.full(len(s), np.datetime64("NaT"), dtype="datetime64[ns]")
    for i, text in enumerate(s.to_numpy()):
        try:
            ts = pd.to_datetime(text, utc=utc, format=fmt, errors="coerce")
        except (ValueError, TypeError, OverflowError):
            continue
        if ts is pd.NaT or not isinstance(ts, pd.Timestamp) or (ts.tzinfo is not None) != utc:
            continue
        value = ts.tz_convert(None) if utc else ts
        out[i] = as_ns(np.array([value.to_datetime64()]))[0]
    return out


def _time_column(mapping: CsvMapping, header: list[str], explicit: bool, path: str) -> str | None:
    if mapping.time_column is not None:
        cands = _candidates(mapping.time_column)
        found = next((c for c in cands if c in header), None)
        if found is None and explicit:
            raise ConfigError(
                f"time column {mapping.time_column!r} is not in the file; columns: "
                f"{', '.join(header)}",
                path=path,
            )
        if found is not None:
            return found
    lower = {h.lower(): h for h in header}
    return next((lower[n] for n in _TIME_NAMES if n in lower), None)


def _times(
    mapping: CsvMapping,
    header: list[str],
    matrix: np.ndarray,
    start_time: object,
    explicit_time: bool,
    path: str,
    report: ReadReport,
) -> tuple[np.ndarray, dict[str, object], set[str]]:
    """UTC of each row, time attributes, and the columns used for time."""
    col = _time_column(mapping, header, explicit_time, path)
    if col is not None:
        if start_time is not None and mapping.time_format != "elapsed_s":
            report.notes.append(f"start_time ignored: the file has a time column {col!r}")
        t, what = _parse_times(
            matrix[:, header.index(col)], mapping.time_format, mapping.utc_offset, start_time, path
        )
        if mapping.utc_offset is not None and "local time" not in what:
            report.notes.append(f"{OFFSET_NOT_USED}: the CSV times are {what}")
        return t, {"time_reference": f"CSV column {col!r}: {what}"}, {col}
    if start_time is None or mapping.sample_rate_hz is None:
        raise DataError(
            "the CSV file has no time column; give start_time (UTC of the first row, e.g. "
            "2020-03-26T17:56:05Z) and sample_rate_hz (rows per second), or time_column",
            path=path,
        )
    t0 = parse_start_time(start_time)
    if mapping.utc_offset is not None:
        report.notes.append(f"{OFFSET_NOT_USED}: the times come from start_time (UTC)")
    lower = {h.lower(): h for h in header}
    used: set[str] = set()
    index = np.arange(matrix.shape[0], dtype=np.float64)
    basis = "row number"
    if "index" in lower:
        num, bad = _numeric(matrix[:, header.index(lower["index"])])
        if not bad.any() and np.all(np.isfinite(num)) and np.all(num == np.round(num)):
            index, basis = num, f"column {lower['index']!r}"
            used.add(lower["index"])
    us = np.round(index * 1e6 / mapping.sample_rate_hz).astype(np.int64)
    t = (t0.astype("datetime64[us]") + us.astype("timedelta64[us]")).astype("datetime64[ns]")
    attrs = {
        "time_reference": f"user-given start_time {start_time} + {basis} / sample_rate_hz "
        f"{mapping.sample_rate_hz:g} Hz (the file has no time column)"
    }
    return t, attrs, used


def _drop_rows(report: ReadReport, bad: np.ndarray, lines: np.ndarray, reason: str) -> None:
    if bad.any():
        report.drop(reason, line=int(lines[np.flatnonzero(bad)[0]]), count=int(bad.sum()))


def _identical_columns(frame: pd.DataFrame) -> list[str]:
    groups: list[list[str]] = []
    numeric = [c for c in frame.columns if frame[c].dtype.kind == "f"]
    for i, a in enumerate(numeric):
        if any(a in g for g in groups):
            continue
        same = [b for b in numeric[i + 1 :] if frame[a].equals(frame[b])]
        if same:
            groups.append([a, *same])
    return [" = ".join(g) for g in groups]


# --------------------------------------------------------------------------------------
# Units, frames, quaternions, derived height and an airframe anemometer
# --------------------------------------------------------------------------------------

#: Mapping targets that are not canonical columns but inputs converted into them:
#: a quaternion attitude, a velocity in the world or body frame, and the apparent air
#: velocity measured by an anemometer on the airframe (body frame, air moving-to).
FRAME_INPUTS: dict[str, tuple[str, ...]] = {
    "attitude": ("qw", "qx", "qy", "qz"),
    "velocity": ("x", "y", "z"),
    "anemometer": ("x", "y", "z"),
}
_QUAT = ("qw", "qx", "qy", "qz")
_XYZ = ("x", "y", "z")
#: Units of the reference columns windval knows (other reference columns take no units).
_REFERENCE_UNITS = {"wind_speed": "m s-1", "wind_from_direction": "degree"}


def _canonical_units(stream: str, col: str) -> str | None:
    if stream == "attitude" and col in _QUAT:
        return "1"
    if stream in ("velocity", "anemometer") and col in _XYZ:
        return "m s-1"
    if stream == "reference":
        return _REFERENCE_UNITS.get(col)
    return STREAM_UNITS.get(stream, {}).get(col)


def _in_units(values: np.ndarray, stream: str, col: str, spec: ColumnSpec, path: str) -> np.ndarray:
    """``values`` (in ``spec.units``) converted to the canonical units of ``stream.col``."""
    if spec.units is None:
        return values
    from windval.config.units import conversion_factor, is_angle  # pint: only when used

    target = _canonical_units(stream, col)
    where = f"{stream}.{col} ({spec.column!r})"
    if target is None:
        raise ConfigError(f"{where} has no known units; give scale/offset instead", path=path)
    try:
        factor = conversion_factor(spec.units, target)
    except ValueError as exc:
        raise ConfigError(f"{where}: units {spec.units!r}: {exc}", path=path) from None
    if "degree" in target and not is_angle(f"({spec.units}) / ({target}) * degree"):
        raise ConfigError(
            f"{where}: units {spec.units!r} are not an angle (measure) like {target!r}", path=path
        )
    return values * factor


def _check_frame_targets(targets: Mapping[tuple[str, str], object], cfg: CsvMapping, path: str):
    """Refuse incomplete or contradictory quaternion/velocity/anemometer mappings."""
    have = set(targets)
    quat = {("attitude", c) for c in _QUAT} & have
    euler = {("attitude", c) for c in ("roll", "pitch", "yaw")} & have
    vel = {("velocity", c) for c in _XYZ} & have
    anem = {("anemometer", c) for c in _XYZ} & have
    native = cfg.frames is None or (cfg.frames.world, cfg.frames.body) == ("ned", "frd")
    if quat and len(quat) < 4:
        raise ConfigError("a quaternion attitude needs attitude.qw, qx, qy and qz", path=path)
    if quat and euler:
        raise ConfigError("map the attitude as a quaternion or as roll/pitch/yaw, not both", path)
    if (quat or vel or anem) and cfg.frames is None:
        raise ConfigError(
            "a quaternion, velocity.x/y/z or anemometer.* needs frames: {world: enu|ned, "
            "body: flu|frd} (ROS logs are enu/flu, PX4/ArduPilot ned/frd)",
            path=path,
        )
    if euler and not native and len(euler) < 3:
        raise ConfigError(
            "roll/pitch/yaw in frames other than ned/frd need all three angles", path=path
        )
    if not native and {("attitude", c) for c in ("des_roll", "des_pitch", "des_yaw")} & have:
        raise ConfigError("attitude.des_* are taken only in frames ned/frd", path=path)
    if vel:
        if len(vel) < 3:
            raise ConfigError("velocity.x/y/z need all three components", path=path)
        if {("velocity", c) for c in ("vn", "ve", "vd")} & have:
            raise ConfigError("map velocity.x/y/z or velocity.vn/ve/vd, not both", path=path)
        if cfg.velocity_frame is None:
            raise ConfigError("velocity.x/y/z need velocity_frame: world or body", path=path)
    elif cfg.velocity_frame is not None:
        raise ConfigError("velocity_frame is given but velocity.x/y/z are not mapped", path=path)
    need_att = bool(anem) or (bool(vel) and cfg.velocity_frame == "body")
    if need_att and not quat and len(euler) < 3:
        raise ConfigError(
            "a body-frame velocity or anemometer needs the full attitude (quaternion, or "
            "roll, pitch and yaw)",
            path=path,
        )
    if anem:
        if not {("anemometer", "x"), ("anemometer", "y")} <= have:
            raise ConfigError("an anemometer needs at least anemometer.x and .y", path=path)
        taken = {("reference", c) for c in ("wind_speed", "wind_from_direction")} & have
        if taken:
            raise ConfigError(
                "reference.wind_speed/wind_from_direction come from anemometer.* when it is "
                "mapped; map one or the other",
                path=path,
            )


def _first_line(lines: np.ndarray, mask: np.ndarray) -> int:
    return int(lines[np.flatnonzero(mask)[0]])


def _apply_frames(
    streams: dict[str, dict[str, np.ndarray]],
    reference: dict[str, np.ndarray],
    cfg: CsvMapping,
    lines: np.ndarray,
    path: str,
    report: ReadReport,
) -> dict[str, np.ndarray]:
    """Turn quaternion, xyz-velocity and anemometer inputs into canonical NED/FRD columns.

    Changes ``streams`` and ``reference`` in place; returns per-stream row masks (the
    attitude rows whose quaternion could not be normalised are dropped and counted).
    """
    world = cfg.frames.world if cfg.frames else "ned"
    body = cfg.frames.body if cfg.frames else "frd"
    att = streams.get("attitude", {})
    masks: dict[str, np.ndarray] = {}
    quat = all(c in att for c in _QUAT)
    euler = all(c in att for c in ("roll", "pitch", "yaw"))
    native = (world, body) == ("ned", "frd")
    vel = streams.get("velocity", {})
    anem = streams.pop("anemometer", {})
    body_vel = cfg.velocity_frame == "body" and all(c in vel for c in _XYZ)
    if not (quat or anem or all(c in vel for c in _XYZ) or not native):
        return masks
    kwargs: dict[str, Any] = {"world_vectors": {}, "body_vectors": {}, "body_to_world": {}}
    if quat:
        kwargs["quaternion"] = np.column_stack([att.pop(c) for c in _QUAT])
    elif euler and (not native or anem or body_vel):
        kwargs["euler_deg"] = np.column_stack([att[c] for c in ("roll", "pitch", "yaw")])
    rates = streams.get("rates", {})
    if rates and not native:
        kwargs["body_vectors"]["rates"] = np.column_stack(
            [rates.get(c, np.full(lines.size, np.nan)) for c in ("p", "q", "r")]
        )
    if all(c in vel for c in _XYZ):
        xyz = np.column_stack([vel.pop(c) for c in _XYZ])
        kwargs["body_to_world" if body_vel else "world_vectors"]["velocity"] = xyz
    if anem:
        z = anem.get("z", np.zeros(lines.size))
        if "z" not in anem:
            report.notes.append("anemometer: no anemometer.z, the vertical air velocity taken as 0")
        kwargs["body_to_world"]["air"] = np.column_stack([anem["x"], anem["y"], z])
    from windval.io.logs.frames import to_ned_frd  # scipy: only for logs that need it

    out = to_ned_frd(world, body, **kwargs)
    if out.valid is not None and ("quaternion" in kwargs or "euler_deg" in kwargs):
        att.update({"roll": out.roll, "pitch": out.pitch, "yaw": out.yaw})
        if "quaternion" in kwargs:
            q = kwargs["quaternion"]
            missing = np.isnan(q).all(axis=1)
            bad = ~out.valid & ~missing
            if bad.any():
                report.drop(
                    "attitude quaternion not finite or not normalisable (attitude of the row "
                    "dropped)",
                    line=_first_line(lines, bad),
                    count=int(bad.sum()),
                )
            masks["attitude"] = out.valid
            if out.renormalised:
                lo, hi = out.norm_range or (float("nan"), float("nan"))
                report.notes.append(
                    f"attitude quaternion: {out.renormalised} of norm further than 1e-3 from 1 "
                    f"normalised (norms {lo:.6g} to {hi:.6g})"
                )
        report.notes.append(f"attitude converted from {world.upper()}/{body.upper()} to NED/FRD")
    if "rates" in out.vectors:
        r = out.vectors["rates"]
        for i, c in enumerate(("p", "q", "r")):
            if c in rates:
                rates[c] = r[:, i]
        report.notes.append(f"body rates converted from {body.upper()} to FRD")
    if "velocity" in out.vectors:
        v = out.vectors["velocity"]
        vel.update({"vn": v[:, 0], "ve": v[:, 1], "vd": v[:, 2]})
        frame = f"body frame {body.upper()} rotated by the attitude" if body_vel else world.upper()
        report.notes.append(f"velocity.x/y/z converted from the {frame} to NED")
    if "air" in out.vectors:
        _anemometer_wind(out.vectors["air"], streams.get("velocity"), reference, report)
    return masks


def _anemometer_wind(
    air: np.ndarray,
    vel: Mapping[str, np.ndarray] | None,
    reference: dict[str, np.ndarray],
    report: ReadReport,
) -> None:
    """The wind from an airframe anemometer: apparent air velocity plus ground velocity (NED)."""
    from windval.contract.wind import wind_speed_direction  # the package imports pint

    wind = air.copy()
    if vel is not None and all(c in vel for c in ("vn", "ve", "vd")):
        wind += np.column_stack([vel["vn"], vel["ve"], vel["vd"]])
        report.notes.append(
            "anemometer: wind = apparent air velocity (body frame, rotated to NED) + the "
            "vehicle's ground velocity; rotor downwash and body blockage not corrected"
        )
    else:
        report.notes.append(
            "anemometer: no vehicle velocity mapped, wind taken as the apparent air velocity "
            "alone (valid only while the vehicle holds still); rotor downwash not corrected"
        )
    speed, direction = wind_speed_direction(wind[:, 0], wind[:, 1])
    reference.update(
        {
            "northward_wind": wind[:, 0],
            "eastward_wind": wind[:, 1],
            "upward_air_velocity": -wind[:, 2],
            "wind_speed": np.asarray(speed, dtype=np.float64),
            "wind_from_direction": np.asarray(direction, dtype=np.float64),
        }
    )


def _derive_height(streams: dict[str, dict[str, np.ndarray]], report: ReadReport) -> None:
    """``position.rel_alt`` from ``position.alt`` (else ``gps.alt``) when none is mapped."""
    pos = streams.get("position", {})
    if "rel_alt" in pos:
        return
    for name in ("position", "gps"):
        alt = streams.get(name, {}).get("alt")
        if alt is not None and np.isfinite(alt).any():
            rel, base = relative_height(alt)
            streams.setdefault("position", {})["rel_alt"] = rel
            report.notes.append(
                f"height above take-off: {name}.alt minus its first value ({base:.2f} m; the "
                "log is taken to start on the ground)"
            )
            return


def csv_streams(
    path: str | os.PathLike[str],
    *,
    start_time: object = None,
    preset: str | None = None,
    columns: Mapping[str, Any] | None = None,
    mapping: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    time_column: str | list[str] | None = None,
    time_format: str | None = None,
    utc_offset: float | str | None = None,
    sample_rate_hz: float | None = None,
    delimiter: str | None = None,
    heading_deg: float | None = None,
    **options: object,
) -> UasStreams:
    """Read a tabular UAS export (CSV) into UAS streams on UTC.

    Parameters
    ----------
    path : path-like
        The CSV file (header line first; ``,``/``;``/TAB separated).
    start_time : str or datetime, optional
        UTC of the first row (explicit zone), for files without a time column
        (with ``sample_rate_hz``) or ``time_format="elapsed_s"``.
    preset : str, optional
        A built-in mapping (:data:`PRESETS`: ``crowe2020_solo``,
        ``crowe2020_mav``). Without preset, columns or mapping, a preset whose
        columns are all in the header is used, else unique ``*roll``,
        ``*pitch`` (and ``*yaw``) columns are mapped to attitude [deg].
    columns : mapping, optional
        ``{"attitude.roll": "solo_roll", ...}``; values as in
        :class:`ColumnSpec` (name, candidates, or ``{column, scale, offset,
        optional}``).
    mapping : path-like or mapping, optional
        A YAML file (or dict) with the :class:`CsvMapping` keys.
    time_column, time_format, utc_offset, sample_rate_hz, delimiter
        See :class:`CsvMapping`. ``sample_rate_hz`` is the file's row rate
        (the state grid's ``rate_hz`` is a different option).
    heading_deg : float, optional
        A heading (degrees from north) assumed on every row, for a log that has none
        (e.g. an export of roll and pitch only, flown facing one way). It is an
        assumption, not a measurement: the read report says so, and every direction
        derived from it (the tilt method's) rests on it. Refused when the mapping has a
        heading (``attitude.yaw`` or a quaternion).
    **options
        None other are accepted.

    Returns
    -------
    UasStreams
        Canonical streams of the mapped columns, all on the rows' times;
        ``native["reference"]`` holds the ``reference.*`` columns and every
        column the mapping did not use.

    Raises
    ------
    ConfigError
        For an unknown preset, a bad mapping or a mapped column missing.
    FormatError
        When the file is not a readable CSV table.
    DataError
        When no attitude column is mapped, no row is left, or time needs
        ``start_time``/``sample_rate_hz``/``utc_offset``.
    """
    check_options(options, set(), FORMAT)
    path = os.fspath(path)
    report = ReadReport(path=path, format=FORMAT)
    if preset is not None and preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; known: {', '.join(sorted(PRESETS))}")
    user = {
        "columns": columns,
        "time_column": time_column,
        "time_format": time_format,
        "utc_offset": utc_offset,
        "sample_rate_hz": sample_rate_hz,
        "delimiter": delimiter,
    }
    file_map = load_mapping(mapping, CsvMapping, "CSV")
    header, matrix, lines = _rows(
        _decode(read_bytes(path)), delimiter or file_map.get("delimiter"), report, path
    )
    if preset is None and not columns and not file_map.get("columns"):
        preset = _preset_for(header)
        if preset is not None:
            report.notes.append(f"column mapping: preset {preset} (recognised from the header)")
        elif (auto := _auto_columns(header)) is not None:
            file_map = {**file_map, "columns": auto}
            report.notes.append(
                "column mapping guessed from the header (degrees assumed): "
                + ", ".join(f"{k}<-{v}" for k, v in auto.items())
            )
        else:
            raise ConfigError(
                "no column mapping: give preset=..., columns={'attitude.roll': ..., "
                f"'attitude.pitch': ...}} or mapping=FILE; columns: {', '.join(header)}",
                path=path,
            )
    layers = [PRESETS[preset]] if preset else []
    cfg = _merge(*layers, file_map, user)
    report.notes.extend(cfg.notes)
    targets = _resolve(cfg, header, path)
    _check_frame_targets(targets, cfg, path)
    heading = _assumed_heading(heading_deg, targets, path)
    if not any(stream == "attitude" for stream, _ in targets):
        raise DataError(
            "no attitude column is mapped (attitude.roll / attitude.pitch / attitude.yaw)",
            path=path,
        )
    if matrix.shape[0] == 0:
        raise DataError("the CSV file has no data row", path=path)
    explicit_time = time_column is not None or "time_column" in file_map
    times, time_attrs, time_cols = _times(
        cfg, header, matrix, start_time, explicit_time, path, report
    )
    streams = _assemble(
        header, matrix, lines, times, time_attrs, time_cols, targets, cfg, path, report
    )
    if heading is not None:
        streams.streams["attitude"]["yaw"] = heading
        report.notes.append(
            f"heading assumed {heading:g} deg on every row (option heading_deg): not measured"
        )
    return streams


def _assumed_heading(
    heading_deg: object, targets: Mapping[tuple[str, str], object], path: str
) -> float | None:
    """The ``heading_deg`` option checked: a finite number, for a log without a heading."""
    if heading_deg is None:
        return None
    try:
        value = float(heading_deg)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"heading_deg must be a number, not {heading_deg!r}") from None
    if not np.isfinite(value) or isinstance(heading_deg, bool):
        raise ConfigError(f"heading_deg must be a finite number, not {heading_deg!r}")
    if {("attitude", "yaw"), ("attitude", "qw")} & set(targets):
        raise ConfigError(
            "heading_deg is for a log without a heading; this mapping reads one "
            "(attitude.yaw or a quaternion)",
            path=path,
        )
    return float(np.mod(value, 360.0))


def _assemble(
    header: list[str],
    matrix: np.ndarray,
    lines: np.ndarray,
    times: np.ndarray,
    time_attrs: dict[str, object],
    time_cols: set[str],
    targets: dict[tuple[str, str], tuple[str, ColumnSpec]],
    cfg: CsvMapping,
    path: str,
    report: ReadReport,
) -> UasStreams:
    keep = np.ones(matrix.shape[0], dtype=bool)
    bad_time = np.isnat(times)
    _drop_rows(report, bad_time, lines, "unparseable time")
    keep &= ~bad_time
    far = time_outliers(np.where(keep, times, np.datetime64("NaT")), 3600e9)
    _drop_rows(report, far, lines, "time far outside the file's time span")
    keep &= ~far
    mapped = {src for src, _ in targets.values()}
    values: dict[str, np.ndarray] = {}
    text_cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        if name in time_cols:
            continue
        num, bad = _numeric(matrix[:, j])
        if name not in mapped and bad.sum() > 0.5 * max(int((~np.isnan(num) | bad).sum()), 1):
            text_cols[name] = matrix[:, j]  # a text column: kept as it is
            continue
        bad &= keep
        _drop_rows(report, bad, lines, f"unparseable number in column {name!r}")
        keep &= ~bad
        values[name] = num
    if not keep.any():
        raise DataError(f"no valid row left ({report.reasons_text()})", path=path)
    rows = np.flatnonzero(keep)
    rows = rows[np.argsort(times[rows], kind="stable")]
    t = times[rows].astype("datetime64[us]").astype("datetime64[ns]")
    dup = np.zeros(t.size, dtype=bool)
    dup[1:] = t[1:] == t[:-1]
    if dup.any():
        first = int(lines[rows[np.flatnonzero(dup)[0]]])
        report.drop("repeated time stamp (first row kept)", line=first, count=int(dup.sum()))
    if (np.diff(times[np.flatnonzero(keep)]) < np.timedelta64(0)).any():
        report.notes.append("rows were not in time order; sorted by time")
    rows, t = rows[~dup], t[~dup]
    index = pd.DatetimeIndex(t, name="time")
    streams: dict[str, dict[str, np.ndarray]] = {}
    reference: dict[str, np.ndarray] = {}
    for (stream, col), (src, spec) in targets.items():
        v = _in_units(values[src][rows] * spec.scale + spec.offset, stream, col, spec, path)
        if stream == "attitude" and col in ("yaw", "des_yaw"):
            v = np.mod(v, 360.0)
        (reference if stream == "reference" else streams.setdefault(stream, {}))[col] = v
    for name in header:
        if name in mapped or name in time_cols or name in reference:
            continue
        if name in values:
            reference[name] = values[name][rows]
        elif name in text_cols:
            reference[name] = text_cols[name][rows]
    frames_out = _apply_frames(streams, reference, cfg, lines[rows], path, report)
    _derive_height(streams, report)
    native = {}
    if reference:
        ref = pd.DataFrame(reference, index=index)
        native["reference"] = ref
        for group in _identical_columns(ref):
            report.notes.append(f"columns identical in every row: {group}")
    report.records_read = int(rows.size)
    report.notes.append(
        "mapping: " + ", ".join(f"{s}.{c}<-{src}" for (s, c), (src, _) in targets.items())
    )
    return UasStreams(
        format=FORMAT,
        raw_files=[Path(path).name],
        source=cfg.source or f"tabular UAS export ({Path(path).name})",
        streams={
            name: pd.DataFrame(cols, index=index)[frames_out.get(name, slice(None))]
            for name, cols in streams.items()
        },
        params={},
        events=empty_events(),
        time_attrs=time_attrs,
        report=report,
        native=native,
    )


def sniff_uas_csv(head: bytes, path: str) -> int:
    """Score a file's first bytes as a UAS CSV export: a header with roll and pitch columns.

    Parameters
    ----------
    head : bytes
    path : str
        Unused.

    Returns
    -------
    int
        60 when a preset's columns are all in the header, 30 for other headers
        with ``*roll`` and ``*pitch`` columns, else 0.
    """
    text = head.decode("latin-1").lstrip("\ufeff\xef\xbb\xbf")
    first = next((ln for ln in text.splitlines() if ln.strip()), "")
    header = [h.strip().strip('"') for h in first.split(_guess_delimiter(first))]
    if len(header) < 3 or any(h.replace(".", "").replace("-", "").isdigit() for h in header):
        return 0
    if _preset_for(header) is not None:
        return 60
    return 30 if _auto_columns(header) is not None else 0


READER = Reader(
    name=FORMAT,
    kind="log",
    description=(
        "tabular UAS export (CSV) with a column mapping (presets: crowe2020_solo, crowe2020_mav)"
    ),
    sniff=sniff_uas_csv,
    read=csv_streams,
    extensions=(".csv",),
    options={
        "preset": "built-in column mapping: " + ", ".join(sorted(PRESETS)),
        "columns": "mapping {stream.column: CSV column}, e.g. {attitude.roll: solo_roll}",
        "mapping": "YAML file (or dict) with columns, time_column, time_format ...",
        "time_column": "name of the time column (default: datetime, time ... if present)",
        "time_format": "ISO 8601 (default), a strftime format, unix, unix_ms, unix_us, elapsed_s",
        "utc_offset": "hours, local = UTC + offset, for time stamps without a zone",
        "sample_rate_hz": "row rate [Hz] of files without a time column (with start_time)",
        "delimiter": "field separator (default: guessed)",
        "heading_deg": "a heading [deg] assumed on every row, for a log without one",
    },
)
