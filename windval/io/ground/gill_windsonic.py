"""Gill WindSonic reader: every serial output mode, and the three usual ways it is logged.

What is read
------------
Messages (one per line, in any mix):

* Gill polar ``<STX>Q,ddd,sss.ss,M,ss,<ETX>hh`` and Gill UV
  ``<STX>Q,+uuu.uu,-vvv.vv,M,ss,<ETX>hh``, continuous or polled (M1-M4), in CSV (O1)
  or fixed-field (O2) layout: an empty direction at low wind (CSV) or a held one
  (fixed), empty wind fields (CSV) or 9-padding (``999``, ``999.99``, fixed) on error;
  any node address letter ``A``-``Z``; units ``M`` m/s, ``N`` knots, ``P`` mph,
  ``K`` km/h, ``F`` ft/min (all converted to m s-1); the XOR checksum after ETX is
  verified when present (lines without one are accepted).
* NMEA 0183 ``$IIMWV`` / ``$WIMWV`` (M5, M14-M16): ``angle,R,speed,units,status*hh``
  with NMEA status ``A``/``V`` or the Gill two-digit code; the ``$..*`` checksum is
  verified when present.

Lines that are not messages are dropped and counted (with the first line number):
the power-up banner (``WINDSONIC (Gill Instruments Ltd)``, ``CHECKSUM ROM:... *PASS*``
...), poll-command echoes (``?``, ``Q``, ``!``, ``&``), configuration-mode dialogue,
blank lines, truncated or garbled lines and checksum failures.

Time, three ways
----------------
a. A host time prefix before each message (``2017-08-30 00:00:02,UTC,2017-08-30T00:00:02.864523
   <STX>Q,...``). The most precise ISO stamp of the prefix is used (the last one on
   ties); a zone on the stamp (``Z``, ``+01:00``) or a ``UTC``/``GMT``/``UTC+hh`` token
   in the prefix is honoured; a prefix with no zone needs ``utc_offset``. A line whose
   prefix lacks the stamp, the precision or the zone that most lines of the file have is
   damaged: it is dropped and counted ("damaged host time stamp").
b. A Campbell Scientific TOA5 table (LoggerNet ASCII, 4 header lines); the logger clock
   has no zone (``utc_offset`` required) and time stamps mark the *end* of the
   logger's interval. Column names are user-defined: map them with ``speed_column``,
   ``direction_column`` (or ``u_column``/``v_column``), ``status_column``.
c. An untimed raw capture: time = ``start_time`` + i / ``output_rate_hz``, where i
   counts the message slots (every message line, good, failing or garbled; banner,
   echo and blank lines do not advance the clock).

UV polarity
-----------
The manual states the UV polarity only in a drawing (its Figure 5) whose text does not
survive, and its tunnel-mode text implies +U = wind from the South. Real data say the
opposite: on the NCAS Cape Verde day (``ncas_cvao_sonic_2017-08-30.txt``, UV mode),
reading +U as wind *from North* and +V as wind *from East* (direction from =
atan2(V, U)) puts 99.6 % of the 4413 good records (4397) between 300 and 60 degrees,
the NE trade winds of that site; the tunnel-text reading would make them SSW. The
default is therefore :data:`DEFAULT_UV_POLARITY` = ``"u_from_north_v_from_east"``;
``reader.uv_polarity`` in the descriptor (or the option) selects any of
:data:`UV_POLARITIES`. Check it with a fan test on the real unit.

Directions are relative to the sensor's North marker; ``reader.north_offset_deg``
(default 0) is the true bearing of the marker and is added to every direction (UV
components are rotated by it).

Speed
-----
Parsing is vectorised. Gill fields are fixed width, so most lines of a file have the
same length and layout: the lines of each frequent length are checked against a
template (built from one line parsed by the general regular expression) and decoded
with numpy digit arithmetic; the few remaining lines go through one compiled regular
expression (``re.findall`` over their joined text). Both paths give identical results.
"""

from __future__ import annotations

import datetime as _dt
import itertools
import math
import os
import re
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from windval import contract
from windval.config.instruments import InstrumentDescriptor, load_descriptor
from windval.config.units import conversion_factor
from windval.errors import ConfigError, DataError
from windval.io.common import (
    OFFSET_NOT_USED,
    check_options,
    nothing_left,
    read_bytes,
    resolve_utc_offset,
    sort_and_dedupe_time,
)
from windval.io.ground.campbell_toa5 import (
    is_toa5,
    toa5_header,
    toa5_numbers,
    toa5_rows,
    toa5_status,
    toa5_times,
)
from windval.io.reader import Reader
from windval.io.report import ReadReport
from windval.io.stamps import NS_PER_H, SIGNS, STAMP, ZONE_TOKEN, compose_ns, zone_hours

#: Registered format name.
FORMAT = "gill_windsonic"


#: UV sign conventions: name -> (s_u, s_v); ``s_u = +1`` means +U is wind *from* North,
#: ``s_v = +1`` means +V is wind *from* East (then northward = -U, eastward = -V).
UV_POLARITIES: dict[str, tuple[float, float]] = {
    "u_from_north_v_from_east": (1.0, 1.0),
    "u_from_south_v_from_west": (-1.0, -1.0),
    "u_from_north_v_from_west": (1.0, -1.0),
    "u_from_south_v_from_east": (-1.0, 1.0),
}


#: Default UV polarity: +U = wind from North, +V = wind from East (evidence: the CVAO
#: day's NE trades; see the module documentation).
DEFAULT_UV_POLARITY = "u_from_north_v_from_east"


#: Speed unit code in the message -> factor to m s-1 (``S``: NMEA statute mph).
UNIT_TO_M_S: dict[str, float] = {
    code: conversion_factor(units, "m s-1")
    for code, units in {
        "M": "m s-1",
        "N": "knot",
        "P": "mile h-1",
        "K": "km h-1",
        "F": "ft min-1",
        "S": "mile h-1",
    }.items()
}


_UNIT_WORDS: dict[str, str] = {
    "m/s": "M",
    "ms-1": "M",
    "m s-1": "M",
    "m/sec": "M",
    "meters/second": "M",
    "metres/second": "M",
    "mps": "M",
    "knots": "N",
    "knot": "N",
    "kts": "N",
    "kn": "N",
    "mph": "P",
    "miles/hour": "P",
    "km/h": "K",
    "kph": "K",
    "kmh": "K",
    "km/hr": "K",
    "ft/min": "F",
    "fpm": "F",
    "feet/minute": "F",
}


#: Reader options (name -> help text).
OPTIONS: dict[str, str] = {
    "utc_offset": "hours, local = UTC + offset, of a host or logger clock with no zone",
    "start_time": "ISO 8601 time of the first message of an untimed capture (with a zone, "
    "or plus utc_offset)",
    "output_rate_hz": "message rate of an untimed capture: the sensor's P setting "
    "(P1 1, P2 2, P3 4, P20 0.25, P21 0.5 Hz)",
    "time_source": "auto (default), host (host time prefix) or rate (start_time + i / rate)",
    "uv_polarity": "UV sign convention: " + ", ".join(UV_POLARITIES),
    "north_offset_deg": "true bearing of the sensor's North marker, added to directions [deg]",
    "node_address": "node address letter to keep when several sensors share the file",
    "speed_column": "TOA5 column holding the wind speed",
    "direction_column": "TOA5 column holding the wind direction (from, deg)",
    "u_column": "TOA5 column holding the Gill U component",
    "v_column": "TOA5 column holding the Gill V component",
    "status_column": "TOA5 column holding the WindSonic status/diagnostic",
    "time_column": "TOA5 time stamp column (default TIMESTAMP)",
    "speed_units": "speed units of a TOA5 table when the header has none (M, N, P, K, F)",
}


_READER_KEYS = {
    "uv_polarity",
    "north_offset_deg",
    "output_rate_hz",
    "utc_offset_h",
    "padding_values",
    "toa5_missing_values",
    "node_address",
    "speed_column",
    "direction_column",
    "u_column",
    "v_column",
    "status_column",
    "time_column",
    "speed_units",
}


_QC_KEYS = {"ok_statuses", "low_wind_threshold_m_s"}


_DEFAULT_PADDING = (999.0, 999.9, 999.99)


_DEFAULT_TOA5_MISSING = ("NAN", "-99999", "INF", "-INF", "")


_DEFAULT_OK = ("00", "A")


_DEFAULT_LOW_WIND = 0.05  # K50, the factory minimum direction velocity [m/s]


#: Lines of one length needed before a fixed-layout template is tried (tests lower it).
_MIN_TEMPLATE_LINES = 64


_MAX_TEMPLATES = 12


_CHUNK_ROWS = 1 << 14


_NUM = r"(?:[+-]?\d{1,5}(?:\.\d{1,4})?)?"


_GILL_RE = (
    r"\x02(?P<gbody>(?P<addr>[A-Z]),(?P<f1>" + _NUM + r"),(?P<f2>" + _NUM + r"),"
    r"(?P<unit>[A-Za-z]),(?P<status>[0-9A-Za-z]{2}),)\x03(?P<gcs>[0-9A-Fa-f]{2})?"
)


_NMEA_RE = (
    r"\$(?P<nbody>(?P<talker>[A-Z]{2})MWV,(?P<angle>" + _NUM + r"),(?P<ref>[RT]),"
    r"(?P<nspeed>" + _NUM + r"),(?P<nunit>[A-Za-z]),(?P<nstatus>[0-9A-Za-z]{1,2}))"
    r"(?:\*(?P<ncs>[0-9A-Fa-f]{2}))?"
)


_MSG_RE = r"(?P<pre>[^\x02$\n]*)(?:" + _GILL_RE + "|" + _NMEA_RE + r")[ \t]*"


_LINE = re.compile(_MSG_RE)


_LINES = re.compile(r"^(?:" + _MSG_RE + r"|(?P<other>.*))$", re.MULTILINE)


_G = {name: i - 1 for name, i in _LINES.groupindex.items()}


_SPECIAL = re.compile(  # the sensor prints these in this case
    r"WINDSONIC|CONFIGURATION MODE|\*FAIL\*|\*PASS\*|Gill Instruments|CHECKSUM|ALIGNMENT|"
    r"FIRMWARE"
)


_CONFIG = re.compile(r"(?:[A-Z]\d{1,4},){3,}|\*[A-Z]?$|[A-Z]\d{1,4}$")


_ECHO = re.compile(r"^[?!&*]{0,3}[A-Z]?[?!&*]{0,3}$")


_REST_STRIP = " \t,;|[]()"


_SNIFF_GILL = re.compile(rb"\x02[A-Z],[^\x02\x03\n]{0,40}\x03")


_SNIFF_BANNER = re.compile(rb"(?i)WINDSONIC \(Gill Instruments")


_SNIFF_NMEA = re.compile(rb"\$(?:II|WI)MWV,")


_SNIFF_TOA5_WIND = re.compile(rb"(?i)wind|sonic|speed|spd|\bws|\bwd|dir")


# byte-class lookup tables for the fixed-layout fast path
_IS_DIGIT = np.zeros(256, bool)


_IS_DIGIT[48:58] = True


_IS_SIGN = np.zeros(256, bool)


_IS_SIGN[[ord("+"), ord("-")]] = True


_IS_ALNUM = _IS_DIGIT.copy()


_IS_ALNUM[65:91] = True


_IS_ALNUM[97:123] = True


_HEX_VALUE = np.full(256, -1, np.int64)


for _i, _c in enumerate("0123456789ABCDEF"):
    _HEX_VALUE[ord(_c)] = _i
    _HEX_VALUE[ord(_c.lower())] = _i


_IS_HEX = _HEX_VALUE >= 0


_LIT, _DIGIT, _SIGN, _ALNUM, _HEX = 0, 1, 2, 3, 4


def gill_checksum(body: str | bytes) -> int:
    """XOR checksum of a Gill message.

    Parameters
    ----------
    body : str or bytes
        The characters strictly between STX and ETX, e.g. ``"Q,229,002.74,M,00,"``.

    Returns
    -------
    int
        0-255; the sensor prints it as two upper-case hex digits after ETX.
    """
    data = body.encode("latin-1") if isinstance(body, str) else body
    value = 0
    for byte in data:
        value ^= byte
    return value


def nmea_checksum(body: str | bytes) -> int:
    """XOR checksum of an NMEA 0183 sentence.

    Parameters
    ----------
    body : str or bytes
        The characters strictly between ``$`` and ``*``, e.g. ``"IIMWV,120,R,002.10,M,A"``.

    Returns
    -------
    int
        0-255.
    """
    return gill_checksum(body)


def _xor_many(bodies: Sequence[str]) -> np.ndarray:
    """XOR checksum of many strings at once (``np.bitwise_xor.reduceat``)."""
    out = np.zeros(len(bodies), np.int64)
    if not bodies:
        return out
    lengths = np.fromiter((len(b) for b in bodies), np.int64, len(bodies))
    buf = np.frombuffer("".join(bodies).encode("latin-1"), np.uint8)
    nonempty = lengths > 0
    if buf.size:
        starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))[nonempty]
        out[nonempty] = np.bitwise_xor.reduceat(buf, starts)
    return out


@dataclass(frozen=True)
class _Config:
    """Resolved reader settings: options over descriptor over documented defaults."""

    reader: dict[str, Any]
    descriptor_id: str | None
    descriptor_height: float | None
    site: Any
    uv_polarity: str
    north_offset_deg: float
    output_rate_hz: float | None
    utc_offset: Any
    start_time: Any
    time_source: str
    node_address: str | None
    padding: np.ndarray
    toa5_missing: tuple[str, ...]
    ok_statuses: tuple[str, ...]
    low_wind_m_s: float
    columns: dict[str, str | None]
    speed_units: str | None


def _load_descriptor(descriptor: Any) -> Any:
    """Return an InstrumentDescriptor (or None) from an object, a name or a path."""
    if descriptor is None or isinstance(descriptor, InstrumentDescriptor):
        return descriptor
    if isinstance(descriptor, str | os.PathLike):
        return load_descriptor(descriptor)
    raise ConfigError(
        f"descriptor must be a name, a path or an InstrumentDescriptor, not "
        f"{type(descriptor).__name__}"
    )


def _as_float(value: Any, name: str) -> float:
    """``value`` as a finite float, or :class:`ConfigError` naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, not {value!r}") from None
    if not math.isfinite(out):
        raise ConfigError(f"{name} must be finite, not {value!r}")
    return out


def _as_list(mapping: Mapping[str, Any], key: str, default: Sequence[Any]) -> list[Any]:
    """``mapping[key]`` as a list (``default`` when absent), or :class:`ConfigError`."""
    value = mapping.get(key)
    if value is None:
        return list(default)
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{key} must be a list, not {value!r}")
    return list(value)


_COLUMN_ROLES = (
    "speed_column",
    "direction_column",
    "u_column",
    "v_column",
    "status_column",
    "time_column",
)


def _descriptor_height(desc: Any) -> float | None:
    """Measurement height above ground [m] from ``specifications.measurement_height_agl_m``."""
    raw = desc.specifications.get("measurement_height_agl_m") if desc is not None else None
    return None if raw is None else _as_float(raw, "measurement_height_agl_m")


def _status_text(value: Any) -> str:
    """A status code from YAML as the sensor prints it (an unquoted ``00`` reads as 0)."""
    return f"{value:02d}" if isinstance(value, int) and not isinstance(value, bool) else str(value)


def _config(descriptor: Any, options: Mapping[str, Any]) -> _Config:
    """Resolve the settings of one read (options win over the descriptor)."""
    desc = _load_descriptor(descriptor)
    reader: dict[str, Any] = dict(desc.reader) if desc is not None else {}
    qc: dict[str, Any] = dict(desc.qc) if desc is not None else {}
    if desc is not None:
        if desc.format != FORMAT:
            raise ConfigError(
                f"descriptor {desc.id!r} is for format {desc.format!r}, not {FORMAT!r}"
            )
        check_options(reader, _READER_KEYS, f"{FORMAT} (descriptor {desc.id} reader)")
        check_options(qc, _QC_KEYS, f"{FORMAT} (descriptor {desc.id} qc)")

    def pick(name: str, default: Any = None) -> Any:
        if options.get(name) is not None:
            return options[name]
        if reader.get(name) is not None:
            return reader[name]
        return default

    polarity = str(pick("uv_polarity", DEFAULT_UV_POLARITY))
    if polarity not in UV_POLARITIES:
        raise ConfigError(f"uv_polarity {polarity!r} is not one of {', '.join(UV_POLARITIES)}")
    rate = pick("output_rate_hz")
    if rate is not None:
        rate = _as_float(rate, "output_rate_hz")
        if not 0.0 < rate <= 100.0:
            raise ConfigError(f"output_rate_hz {rate} must be in (0, 100] Hz")
    time_source = str(options.get("time_source") or "auto")
    if time_source not in ("auto", "host", "rate"):
        raise ConfigError(f"time_source {time_source!r} must be auto, host or rate")
    node = pick("node_address")
    if node is not None and not re.fullmatch(r"[A-Z]", str(node)):
        raise ConfigError(f"node_address {node!r} must be one letter A-Z")
    padding = [
        _as_float(v, "padding_values") for v in _as_list(reader, "padding_values", _DEFAULT_PADDING)
    ]
    missing = _as_list(reader, "toa5_missing_values", _DEFAULT_TOA5_MISSING)
    height = _descriptor_height(desc)
    columns = {key: None if pick(key) is None else str(pick(key)) for key in _COLUMN_ROLES}
    speed_units = pick("speed_units")
    return _Config(
        reader=reader,
        descriptor_id=desc.id if desc is not None else None,
        descriptor_height=height,
        site=desc.site if desc is not None else None,
        uv_polarity=polarity,
        north_offset_deg=_as_float(pick("north_offset_deg", 0.0), "north_offset_deg"),
        output_rate_hz=rate,
        utc_offset=options.get("utc_offset"),
        start_time=options.get("start_time"),
        time_source=time_source,
        node_address=None if node is None else str(node),
        padding=np.abs(np.asarray(padding, dtype=np.float64)),
        toa5_missing=tuple(str(v) for v in missing),
        ok_statuses=tuple(_status_text(v) for v in _as_list(qc, "ok_statuses", _DEFAULT_OK)),
        low_wind_m_s=_as_float(
            qc.get("low_wind_threshold_m_s", _DEFAULT_LOW_WIND), "low_wind_threshold_m_s"
        ),
        columns=columns,
        speed_units=None if speed_units is None else str(speed_units),
    )


@dataclass(frozen=True)
class _PrefixStamp:
    """The chosen time stamp of a host prefix."""

    parts: tuple[int, int, int, int, int, int, int]
    spans: tuple[tuple[int, int], ...]  # Y, Mo, D, h, mi, s, f (f may be (-1, -1))
    digit_spans: tuple[tuple[int, int], ...]  # digits of every stamp in the prefix
    zone_h: float | None
    label: str
    count: int  # ISO stamps found in the prefix
    digits: int  # fractional digits of the chosen stamp


def _parse_prefix(prefix: str) -> _PrefixStamp | None:
    """Find the most precise ISO time stamp of a host prefix and its zone."""
    stamps = list(STAMP.finditer(prefix))
    if not stamps:
        return None
    best_index = max(range(len(stamps)), key=lambda i: (len(stamps[i].group("f") or ""), i))
    best = stamps[best_index]
    frac = best.group("f") or ""
    ns = int(frac.ljust(9, "0")) if frac else 0
    parts = (*(int(best.group(k)) for k in ("Y", "Mo", "D", "h", "mi", "s")), ns)
    spans = tuple(best.span(k) for k in ("Y", "Mo", "D", "h", "mi", "s", "f"))
    digit_spans = tuple(
        m.span(k) for m in stamps for k in ("Y", "Mo", "D", "h", "mi", "s", "f") if m.group(k)
    )
    zone: float | None = None
    if best.group("z"):
        zone = zone_hours(best.group("z"))
    else:
        token = ZONE_TOKEN.search(prefix)
        if token:
            zone = zone_hours(token.group(0))
    digits = len(frac)
    label = (
        f"host time stamp {best_index + 1} of {len(stamps)} in the line prefix "
        f"({digits} fractional digit{'s' if digits != 1 else ''})"
    )
    return _PrefixStamp(parts, spans, digit_spans, zone, label, len(stamps), digits)  # type: ignore[arg-type]


@dataclass
class _Block:
    """Parsed message records (one entry per message line), before any decision."""

    line: np.ndarray  # int64, 1-based
    nmea: np.ndarray  # bool
    addr: np.ndarray  # <U1 ('' for NMEA)
    f1: np.ndarray  # float64: direction (polar/NMEA) or U
    f2: np.ndarray  # float64: speed or V
    f1_empty: np.ndarray
    f2_empty: np.ndarray
    signed: np.ndarray  # bool: a field carries a sign (UV mode)
    unit: np.ndarray  # <U1
    status: np.ndarray  # |S2 (ASCII bytes)
    has_cs: np.ndarray
    cs_ok: np.ndarray
    has_stamp: np.ndarray
    stamp_ok: np.ndarray
    stamp_ns: np.ndarray  # int64 local time
    zone_h: np.ndarray  # float64, NaN = no zone
    stamp_count: np.ndarray  # int64: ISO stamps in the prefix
    stamp_digits: np.ndarray  # int64: fractional digits of the chosen stamp
    stamp_label: str = ""  # how the time stamp was found, for the earliest stamped line
    label_line: int = 0  # that line

    @staticmethod
    def concat(blocks: Sequence[_Block]) -> _Block:
        """Join blocks and order the records by line number."""
        names = [f for f in _Block.__dataclass_fields__ if f not in ("stamp_label", "label_line")]
        joined = {n: np.concatenate([getattr(b, n) for b in blocks]) for n in names}
        labelled = [(b.label_line, b.stamp_label) for b in blocks if b.stamp_label]
        line, label = min(labelled) if labelled else (0, "")
        if not bool(np.all(np.diff(joined["line"]) > 0)):
            order = np.argsort(joined["line"], kind="stable")
            joined = {n: v[order] for n, v in joined.items()}
        return _Block(**joined, stamp_label=label, label_line=line)

    @staticmethod
    def empty() -> _Block:
        """A block with no record."""
        i, b, f = np.zeros(0, np.int64), np.zeros(0, bool), np.zeros(0, np.float64)
        u1, u2 = np.zeros(0, "<U1"), np.zeros(0, "S2")
        return _Block(i, b, u1, f, f, b, b, b, u1, u2, b, b, b, b, i, f, i, i)


def _floats(values: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Float values of numeric strings (NaN for empty ones) and the empty mask."""
    empty = np.fromiter((v == "" for v in values), bool, len(values))
    out = np.array([float(v) if v else np.nan for v in values], dtype=np.float64)
    return out.reshape(len(values)), empty


def _general_records(lines: Sequence[str], numbers: np.ndarray) -> tuple[_Block, list[int]]:
    """Parse lines with the general regular expression.

    Parameters
    ----------
    lines : sequence of str
        Lines without terminators.
    numbers : numpy.ndarray
        Their 1-based line numbers.

    Returns
    -------
    block : _Block
        The lines holding a message.
    unmatched : list of int
        Indexes (into ``lines``) of the other lines.
    """
    if not lines:
        return _Block.empty(), []
    found = _LINES.findall("\n".join(lines))
    if len(found) != len(lines):  # pragma: no cover - defensive: one result per line
        found = [_LINES.fullmatch(s).groups("") for s in lines]  # type: ignore[union-attr]
    g = _G
    is_msg = [bool(t[g["addr"]] or t[g["talker"]]) for t in found]
    unmatched = [i for i, ok in enumerate(is_msg) if not ok]
    rows = [t for t, ok in zip(found, is_msg, strict=True) if ok]
    if not rows:
        return _Block.empty(), unmatched
    cols = list(zip(*rows, strict=True))

    def col(name: str) -> tuple[str, ...]:
        return cols[g[name]]

    nmea = np.array([bool(t) for t in col("talker")], bool)
    f1s = [a if n else b for a, b, n in zip(col("angle"), col("f1"), nmea, strict=True)]
    f2s = [a if n else b for a, b, n in zip(col("nspeed"), col("f2"), nmea, strict=True)]
    f1, f1_empty = _floats(f1s)
    f2, f2_empty = _floats(f2s)
    signed = np.array(
        [a.startswith(SIGNS) or b.startswith(SIGNS) for a, b in zip(f1s, f2s, strict=True)], bool
    )
    unit = np.where(nmea, np.array(col("nunit"), "<U1"), np.array(col("unit"), "<U1"))
    status = np.where(nmea, np.array(col("nstatus"), "S2"), np.array(col("status"), "S2"))
    bodies = [a if n else b for a, b, n in zip(col("nbody"), col("gbody"), nmea, strict=True)]
    css = [a if n else b for a, b, n in zip(col("ncs"), col("gcs"), nmea, strict=True)]
    has_cs = np.array([c != "" for c in css], bool)
    given = np.array([int(c, 16) if c else -1 for c in css], np.int64)
    cs_ok = ~has_cs | (_xor_many(bodies) == given)
    stamps = [_parse_prefix(p) for p in col("pre")]
    has_stamp = np.array([s is not None for s in stamps], bool)
    parts = np.array([s.parts if s else (1970, 1, 1, 0, 0, 0, 0) for s in stamps], np.int64)
    stamp_ns, stamp_ok = compose_ns(parts.T.reshape(7, len(stamps)))
    zone = np.array([s.zone_h if s and s.zone_h is not None else np.nan for s in stamps])
    count = np.array([s.count if s else 0 for s in stamps], np.int64)
    digits = np.array([s.digits if s else 0 for s in stamps], np.int64)
    sel = np.flatnonzero(np.asarray(is_msg))
    first = next((i for i, s in enumerate(stamps) if s is not None), None)
    label = stamps[first].label if first is not None else ""  # type: ignore[union-attr]
    label_line = int(numbers[sel[first]]) if first is not None else 0
    block = _Block(
        line=numbers[sel].astype(np.int64),
        nmea=nmea,
        addr=np.array(col("addr"), "<U1"),
        f1=f1,
        f2=f2,
        f1_empty=f1_empty,
        f2_empty=f2_empty,
        signed=signed,
        unit=unit.astype("<U1"),
        status=status.astype("S2"),
        has_cs=has_cs,
        cs_ok=cs_ok,
        has_stamp=has_stamp,
        stamp_ok=stamp_ok & has_stamp,
        stamp_ns=stamp_ns,
        zone_h=zone.astype(np.float64),
        stamp_count=count,
        stamp_digits=digits,
        stamp_label=label,
        label_line=label_line,
    )
    return block, unmatched


def _horner(mat: np.ndarray, cols: Sequence[int]) -> np.ndarray:
    """Integer value of the decimal digits in columns ``cols`` of every row of ``mat``.

    Parameters
    ----------
    mat : numpy.ndarray
        n x width bytes; the columns hold ASCII digits (checked by the template).
    cols : sequence of int
        Digit columns, most significant first (at most 9).

    Returns
    -------
    numpy.ndarray of int32 or int64
    """
    dtype = np.int32 if len(cols) <= 8 else np.int64  # 57 * 11111111 < 2**31
    acc = mat[:, cols[0]].astype(dtype)
    for col in cols[1:]:
        acc *= 10
        acc += mat[:, col]
    acc -= dtype(48 * int("1" * len(cols)))
    return acc


@dataclass
class _Number:
    """Layout of one fixed-width numeric field of a template."""

    sign_col: int | None
    digit_cols: list[int]
    scale: float

    def decode(self, mat: np.ndarray) -> np.ndarray:
        """Values of the field in every row (same as ``float(text)``)."""
        value = _horner(mat, self.digit_cols) / self.scale
        if self.sign_col is not None:
            value = np.where(mat[:, self.sign_col] == ord("-"), -value, value)
        return value

    @staticmethod
    def of(text: str, start: int) -> _Number:
        """Layout of the numeric text ``text`` found at column ``start``."""
        sign = start if text.startswith(SIGNS) else None
        body = text[1:] if sign is not None else text
        offset = start + (1 if sign is not None else 0)
        int_part, _, dec_part = body.partition(".")
        cols = [offset + i for i in range(len(int_part))]
        cols += [offset + len(int_part) + 1 + i for i in range(len(dec_part))]
        return _Number(sign, cols, float(10 ** len(dec_part)))


def _word_masks(
    classes: np.ndarray, literal: np.ndarray, width: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """uint64 masks checking literal bytes and digit bytes of padded rows, 8 at a time.

    A row conforms when ``row & mask == value`` (literal bytes equal, digit bytes in
    0x30-0x3F) and ``((row & lo) + six) & hi == 0`` (digit low nibbles at most 9).
    """
    mask = np.zeros(width, np.uint8)
    value = np.zeros(width, np.uint8)
    lo = np.zeros(width, np.uint8)
    six = np.zeros(width, np.uint8)
    hi = np.zeros(width, np.uint8)
    n = classes.size
    is_lit = classes == _LIT
    is_dig = classes == _DIGIT
    mask[:n][is_lit], value[:n][is_lit] = 0xFF, literal[is_lit]
    mask[:n][is_dig], value[:n][is_dig] = 0xF0, 0x30
    lo[:n][is_dig], six[:n][is_dig], hi[:n][is_dig] = 0x0F, 0x06, 0xF0
    return tuple(a.view(np.uint64) for a in (mask, value, lo, six, hi))  # type: ignore[return-value]


@dataclass
class _Template:
    """A fixed line layout: byte classes per column and where each field is."""

    length: int
    width: int
    classes: np.ndarray
    literal: np.ndarray
    words: tuple[np.ndarray, ...]
    nmea: bool
    addr: str
    unit: str
    f1: _Number
    f2: _Number
    status_span: tuple[int, int]
    body_span: tuple[int, int]
    cs_span: tuple[int, int] | None
    stamp: _PrefixStamp | None
    signed: bool

    @staticmethod
    def from_line(line: str) -> _Template | None:
        """Build the template of ``line``, or None if it holds no fixed-width message."""
        m = _LINE.fullmatch(line)
        if m is None:
            return None
        nmea = bool(m.group("talker"))
        k1, k2, ks, kb, kc = (
            ("angle", "nspeed", "nstatus", "nbody", "ncs")
            if nmea
            else ("f1", "f2", "status", "gbody", "gcs")
        )
        if not m.group(k1) or not m.group(k2):
            return None
        classes = np.full(len(line), _LIT, np.int8)
        stamp = _parse_prefix(m.group("pre"))
        if stamp is not None:
            for a, b in stamp.digit_spans:
                classes[a:b] = _DIGIT
        for key in (k1, k2):
            a, b = m.span(key)
            for j in range(a, b):
                classes[j] = _SIGN if line[j] in SIGNS else _DIGIT if line[j].isdigit() else _LIT
        a, b = m.span(ks)
        classes[a:b] = _ALNUM
        cs_span = m.span(kc) if m.group(kc) else None
        if cs_span is not None:
            classes[cs_span[0] : cs_span[1]] = _HEX
        literal = np.frombuffer(line.encode("latin-1"), np.uint8).copy()
        width = -(-len(line) // 8) * 8
        return _Template(
            length=len(line),
            width=width,
            classes=classes,
            literal=literal,
            words=_word_masks(classes, literal, width),
            nmea=nmea,
            addr="" if nmea else m.group("addr"),
            unit=m.group("nunit" if nmea else "unit"),
            f1=_Number.of(m.group(k1), m.start(k1)),
            f2=_Number.of(m.group(k2), m.start(k2)),
            status_span=m.span(ks),
            body_span=m.span(kb),
            cs_span=cs_span,
            stamp=stamp,
            signed=m.group(k1).startswith(SIGNS) or m.group(k2).startswith(SIGNS),
        )

    def conforms(self, mat: np.ndarray) -> np.ndarray:
        """True for the rows of ``mat`` (n x width bytes, C order) that follow this layout."""
        words = mat.view(np.uint64)
        mask, value, lo, six, hi = self.words
        ok = np.ones(mat.shape[0], bool)
        for j in range(words.shape[1]):
            column = words[:, j]
            if mask[j]:
                ok &= (column & mask[j]) == value[j]
            if lo[j]:
                ok &= (((column & lo[j]) + six[j]) & hi[j]) == 0
        tables = {_SIGN: _IS_SIGN, _ALNUM: _IS_ALNUM, _HEX: _IS_HEX}
        for col in np.flatnonzero(np.isin(self.classes, list(tables))).tolist():
            ok &= tables[int(self.classes[col])][mat[:, col]]
        return ok

    def xor_of_body(self, mat: np.ndarray) -> np.ndarray:
        """XOR of the checksummed bytes of every row (8 bytes at a time, then folded)."""
        b0, b1 = self.body_span
        span = np.zeros(self.width, np.uint8)
        span[b0:b1] = 0xFF
        span64 = span.view(np.uint64)
        words = mat.view(np.uint64)
        acc = np.zeros(mat.shape[0], np.uint64)
        for j in np.flatnonzero(span64).tolist():
            acc ^= words[:, j] & span64[j]
        for shift in (32, 16, 8):
            acc ^= acc >> np.uint64(shift)
        return (acc & np.uint64(0xFF)).astype(np.int64)

    def extract(self, mat: np.ndarray, lines: np.ndarray) -> _Block:
        """Decode conforming rows into records (same results as the general path)."""
        n = mat.shape[0]
        a, b = self.status_span
        status = np.ascontiguousarray(mat[:, a:b]).view(f"S{b - a}").ravel().astype("S2")
        if self.cs_span is not None:
            c0 = self.cs_span[0]
            given = _HEX_VALUE[mat[:, c0]] * 16 + _HEX_VALUE[mat[:, c0 + 1]]
            cs_ok = self.xor_of_body(mat) == given
        else:
            cs_ok = np.ones(n, bool)
        if self.stamp is not None:
            parts = []
            for j, (s0, s1) in enumerate(self.stamp.spans):
                if s0 < 0:
                    parts.append(np.zeros(n, np.int64))
                    continue
                value = _horner(mat, list(range(s0, s1)))
                parts.append(value * 10 ** (9 - (s1 - s0)) if j == 6 else value)
            stamp_ns, stamp_ok = compose_ns(parts)
            zone, label = self.stamp.zone_h, self.stamp.label
        else:
            stamp_ns, stamp_ok = np.zeros(n, np.int64), np.zeros(n, bool)
            zone, label = None, ""
        return _Block(
            line=lines.astype(np.int64),
            nmea=np.full(n, self.nmea),
            addr=np.full(n, self.addr, "<U1"),
            f1=self.f1.decode(mat),
            f2=self.f2.decode(mat),
            f1_empty=np.zeros(n, bool),
            f2_empty=np.zeros(n, bool),
            signed=np.full(n, self.signed),
            unit=np.full(n, self.unit, "<U1"),
            status=status,
            has_cs=np.full(n, self.cs_span is not None),
            cs_ok=cs_ok,
            has_stamp=np.full(n, self.stamp is not None),
            stamp_ok=stamp_ok & (self.stamp is not None),
            stamp_ns=stamp_ns,
            zone_h=np.full(n, np.nan if zone is None else zone),
            stamp_count=np.full(n, self.stamp.count if self.stamp else 0, np.int64),
            stamp_digits=np.full(n, self.stamp.digits if self.stamp else 0, np.int64),
            stamp_label=label,
            label_line=int(lines[0]) if n else 0,
        )


def _gather_rows(padded: np.ndarray, starts: np.ndarray, length: int, width: int) -> np.ndarray:
    """Copy the lines starting at ``starts`` (sorted) into an n x width C-order array.

    Consecutive lines of one length sit ``length + 1`` bytes apart, so runs of them are
    copied as strided blocks; scattered lines fall back to fancy indexing.
    """
    n = starts.size
    breaks = np.flatnonzero(np.diff(starts) != length + 1) + 1
    if breaks.size > max(16, n // 64):
        return np.lib.stride_tricks.sliding_window_view(padded, width)[starts]
    out = np.empty((n, width), np.uint8)
    bounds = [0, *breaks.tolist(), n]
    for a, b in itertools.pairwise(bounds):
        block = np.lib.stride_tricks.as_strided(
            padded[int(starts[a]) :], shape=(b - a, width), strides=(length + 1, 1), writeable=False
        )
        out[a:b] = block
    return out


def _fast_records(
    data: bytes, starts: np.ndarray, lengths: np.ndarray
) -> tuple[list[_Block], np.ndarray]:
    """Decode the lines of the frequent fixed layouts with numpy.

    Parameters
    ----------
    data : bytes
        The file content with LF line ends.
    starts, lengths : numpy.ndarray
        Offset and length of every line.

    Returns
    -------
    blocks : list of _Block
    handled : numpy.ndarray of bool
        Lines decoded here (the others go to the general path).
    """
    handled = np.zeros(lengths.size, bool)
    blocks: list[_Block] = []
    if lengths.size < _MIN_TEMPLATE_LINES:
        return blocks, handled
    padded = np.frombuffer(data + bytes(8), np.uint8)
    per_length = np.bincount(lengths)
    values = np.flatnonzero(per_length >= _MIN_TEMPLATE_LINES)
    used = misses = 0
    for length in values[np.argsort(-per_length[values], kind="stable")].tolist():
        if used >= _MAX_TEMPLATES or misses >= 8:
            break
        if length == 0:
            continue
        idx = np.flatnonzero(lengths == length)  # line indexes, ascending
        before = used
        for _attempt in range(3):
            remaining = idx[~handled[idx]]
            if remaining.size < _MIN_TEMPLATE_LINES or used >= _MAX_TEMPLATES:
                break
            template = None
            for j in remaining[:16]:
                template = _Template.from_line(
                    data[starts[j] : starts[j] + length].decode("latin-1")
                )
                if template is not None:
                    break
            if template is None:
                break
            for i in range(0, remaining.size, _CHUNK_ROWS):  # cache-sized row blocks
                rows = remaining[i : i + _CHUNK_ROWS]
                mat = _gather_rows(padded, starts[rows], length, template.width)
                ok = template.conforms(mat)
                if ok.any():
                    blocks.append(template.extract(mat[ok], rows[ok] + 1))
                    handled[rows[ok]] = True
            used += 1
        misses = misses + 1 if used == before else 0
    return blocks, handled


@dataclass
class _Parsed:
    """Everything found in a message file."""

    records: _Block
    n_lines: int
    skipped: dict[int, str]  # line number -> reason, for non-message lines
    slot_lines: np.ndarray  # bool per line: occupies a message slot (untimed clock)
    notes: list[str]


def _split_lines(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, bytes]:
    """Line starts and lengths (LF, CRLF or CR terminators)."""
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    buf = np.frombuffer(data, np.uint8)
    newlines = np.flatnonzero(buf == 10)
    starts = np.concatenate(([0], newlines + 1)).astype(np.int64)
    ends = np.concatenate((newlines, [buf.size])).astype(np.int64)
    if data.endswith(b"\n") or not data:
        starts, ends = starts[:-1], ends[:-1]
    return buf, starts, ends - starts, data


def _special_words(lines: Sequence[str]) -> dict[int, str]:
    """Index of each line holding a banner/configuration word -> its first such word."""
    joined = "\n".join(lines)
    starts = np.cumsum([0] + [len(t) + 1 for t in lines[:-1]]) if lines else np.zeros(0)
    words: dict[int, str] = {}
    for m in _SPECIAL.finditer(joined):
        words.setdefault(int(np.searchsorted(starts, m.start(), "right")) - 1, m.group(0).upper())
    return words


def _classify(lines: Sequence[str], numbers: Sequence[int], notes: list[str]) -> dict[int, str]:
    """Reasons for the lines that hold no message.

    A line naming ``WINDSONIC`` opens a banner block: it and the directly following
    non-message lines (at most 8, none with STX/ETX) are banner lines; lines with
    ``CHECKSUM``, ``ALIGNMENT``, ``*PASS*``/``*FAIL*`` ... are banner lines anywhere. Lines
    with STX or ETX are message fragments. A poll-command echo (``?``, ``Q``, ``!``, ``&``)
    or configuration dialogue (``CONFIGURATION MODE``, ``D3``, ``M2,U1,O1,...``) is
    recognised on lines without a host time stamp: after a host prefix a lone letter is a
    message fragment.
    """
    reasons: dict[int, str] = {}
    block_start: int | None = None
    previous = -2
    words = _special_words(lines)
    for i, (text, number) in enumerate(zip(lines, numbers, strict=True)):
        previous, last = number, previous
        if "\x02" in text or "\x03" in text:
            reasons[number] = "truncated or garbled line"
            block_start = None
            continue
        word = words.get(i, "")
        special = bool(word)
        if word == "WINDSONIC":
            block_start = number
        elif block_start is not None and (number != last + 1 or number - block_start > 8):
            block_start = None
        stripped = text.strip(_REST_STRIP)
        if not text.strip():
            reason = "blank line"
        elif word == "CONFIGURATION MODE" or _CONFIG.match(stripped):
            reason = "configuration-mode dialogue"
        elif block_start is not None or special:
            reason = "power-up banner line"
            if "*FAIL*" in text.upper():
                notes.append(
                    f"power-up banner reports a failed checksum (line {number}): "
                    "the sensor used its default settings"
                )
        elif len(stripped) <= 8 and _ECHO.match(stripped):
            reason = "poll command echo"
        else:
            reason = "truncated or garbled line"
        reasons[number] = reason
    return reasons


def _parse_messages(data: bytes) -> _Parsed:
    """Find every message in a raw capture (fast fixed-layout path + general path)."""
    _buf, starts, lengths, data = _split_lines(data)
    blocks, handled = _fast_records(data, starts, lengths)
    rest_idx = np.flatnonzero(~handled)
    rest_lines = [
        data[s : s + n].decode("latin-1")
        for s, n in zip(starts[rest_idx].tolist(), lengths[rest_idx].tolist(), strict=True)
    ]
    general, unmatched = _general_records(rest_lines, rest_idx + 1)
    parts = [b for b in (*blocks, general) if b.line.size] or [general]
    records = parts[0] if len(parts) == 1 else _Block.concat(parts)
    notes: list[str] = []
    numbers = [int(rest_idx[i]) + 1 for i in unmatched]
    skipped = _classify([rest_lines[i] for i in unmatched], numbers, notes)
    slot_lines = np.ones(lengths.size, bool)
    for number, reason in skipped.items():
        if reason != "truncated or garbled line":
            slot_lines[number - 1] = False
    banners = [n for n, r in skipped.items() if r == "power-up banner line"]
    if banners and records.line.size and records.line.min() < min(banners):
        notes.append(f"power-up banner after data (line {min(banners)}): the sensor restarted")
    return _Parsed(records, int(lengths.size), skipped, slot_lines, notes)


def _drop(report: ReadReport, reason: str, mask: np.ndarray, lines: np.ndarray) -> None:
    """Count the records under ``mask`` as dropped for ``reason`` (first line kept)."""
    if mask.any():
        report.drop(reason, line=int(lines[mask].min()), count=int(mask.sum()))


def _factor(values: np.ndarray) -> tuple[np.ndarray, list[Any]]:
    """Codes and distinct values of a short-string array (hash-based, O(n))."""
    views = {("U", 4): np.uint32, ("U", 8): np.uint64, ("S", 1): np.uint8, ("S", 2): np.uint16}
    view = views.get((values.dtype.kind, values.dtype.itemsize))
    if view is None:
        codes, uniq = pd.factorize(values)
        return codes, list(uniq)
    ints = np.ascontiguousarray(values).view(view)
    if ints.size and bool((ints == ints[0]).all()):
        codes, uniq = np.zeros(ints.size, np.intp), ints[:1]
    else:
        codes, uniq = pd.factorize(ints)
    distinct = np.asarray(uniq, ints.dtype).view(values.dtype).tolist()
    return codes, [v.decode("latin-1") if isinstance(v, bytes) else v for v in distinct]


def _map_unique(values: np.ndarray, func: Any, dtype: Any) -> np.ndarray:
    """Apply ``func`` to each distinct value of ``values`` (fast for few distinct values)."""
    if values.size == 0:
        return np.zeros(0, dtype)
    codes, uniques = _factor(values)
    table = np.empty(len(uniques), dtype)
    table[:] = [func(u) for u in uniques]
    return table[codes]


def _select_records(rec: _Block, cfg: _Config, report: ReadReport) -> np.ndarray:
    """Drop checksum failures, unknown units and other node addresses; return the mask kept."""
    keep = np.ones(rec.line.size, bool)
    bad_cs = ~rec.cs_ok
    _drop(report, "checksum mismatch", bad_cs, rec.line)
    keep &= ~bad_cs
    known = _map_unique(rec.unit, lambda u: u.upper() in UNIT_TO_M_S, bool)
    bad_unit = keep & ~known
    for code in sorted(set(rec.unit[bad_unit].tolist())):
        _drop(report, f"unknown speed unit code {code!r}", bad_unit & (rec.unit == code), rec.line)
    keep &= ~bad_unit
    gill = keep & ~rec.nmea
    if gill.any():
        codes, letters = _factor(rec.addr[gill])
        counts = Counter(dict(zip(letters, np.bincount(codes).tolist(), strict=True)))
        chosen = cfg.node_address or counts.most_common(1)[0][0]
        if len(counts) > 1 or cfg.node_address:
            for other in sorted(a for a in counts if a != chosen):
                mask = gill & (rec.addr == other)
                _drop(
                    report,
                    f"node address {other} (kept {chosen}; option node_address)",
                    mask,
                    rec.line,
                )
                keep &= ~mask
        report.notes.append(f"node address {chosen}")
    return keep


def _start_time_ns(cfg: _Config, report: ReadReport, path: str | os.PathLike[str]) -> int:
    """``start_time`` in ns since 1970 UTC (its zone, else ``utc_offset``)."""
    value = cfg.start_time
    if not isinstance(value, str | _dt.datetime | np.datetime64):
        raise ConfigError(f"start_time {value!r} must be an ISO 8601 time string or a datetime")
    try:
        ts = pd.Timestamp(value)
    except (ValueError, TypeError, OverflowError):
        raise ConfigError(f"start_time {value!r} is not an ISO 8601 time") from None
    if ts is pd.NaT or not isinstance(ts, pd.Timestamp):
        raise ConfigError(f"start_time {value!r} is not an ISO 8601 time")
    if not 1970 <= ts.year <= 2200:
        raise ConfigError(f"start_time {value!r} is outside the years 1970-2200")
    if ts.tzinfo is not None:
        if cfg.utc_offset is not None:
            report.notes.append(f"{OFFSET_NOT_USED}: start_time carries its zone")
        return int(ts.tz_convert("UTC").tz_localize(None).as_unit("ns").value)
    offset = resolve_utc_offset(
        cfg.utc_offset, cfg.reader, path, required=True, what="start_time values"
    )
    return int(ts.as_unit("ns").value - round(float(offset) * NS_PER_H))  # type: ignore[arg-type]


def _untimed_message(what: str) -> str:
    """The :class:`DataError` text telling how to time an untimed capture."""
    return (
        f"{what}: give start_time (ISO 8601 time of the first message, with a zone, e.g. "
        "2018-06-05T13:00:00-04:00, or plus utc_offset) and output_rate_hz (the sensor's P "
        "setting: P1 1 Hz, P2 2 Hz, P3 4 Hz), e.g. --option start_time=... --option "
        "output_rate_hz=4, or reader.output_rate_hz in the instrument descriptor"
    )


def _damaged_stamps(rec: _Block, stamped: np.ndarray, report: ReadReport) -> np.ndarray:
    """Host stamps less complete than the file's usual ones: damaged, so dropped and counted.

    The prefix's most precise stamp is used; when damage removes it (a garbled digit makes
    it no stamp at all), a coarser one would stand in silently (a whole-second stamp is up
    to a second or more off). Lines whose prefix holds fewer stamps, or a chosen stamp with
    fewer fractional digits, than most lines of the file are therefore dropped.
    """
    bad = np.zeros(rec.line.size, bool)
    if not stamped.any():
        return bad
    rank = rec.stamp_count[stamped] * 16 + rec.stamp_digits[stamped]
    values, counts = np.unique(rank, return_counts=True)
    usual = int(values[np.argmax(counts)])
    count, digits = divmod(usual, 16)
    bad = stamped & ((rec.stamp_count < count) | (rec.stamp_digits < digits))
    _drop(
        report,
        f"damaged host time stamp (fewer stamps or digits than the file's usual {count} "
        f"stamp(s) with {digits} fractional digits)",
        bad,
        rec.line,
    )
    return bad


def _damaged_zones(rec: _Block, stamped: np.ndarray, report: ReadReport) -> np.ndarray:
    """Host prefixes without the zone most lines of the file carry: damaged, so dropped.

    A file's host logger writes one zone (a ``UTC`` token or a ``Z`` on the stamp) on every
    line; a line that lacks it (``,UXC,`` for ``,UTC,``) has a damaged prefix, not another
    clock. Taking it as zone-less would refuse the whole file for want of ``utc_offset``,
    or, with an offset given, place that one line hours away; it is dropped and counted
    instead. Only where more lines carry a zone than do not.
    """
    zoned = stamped & np.isfinite(rec.zone_h)
    bare = stamped & np.isnan(rec.zone_h)
    if not bare.any() or zoned.sum() <= bare.sum():
        return np.zeros(rec.line.size, bool)
    _drop(
        report,
        f"damaged host time stamp (no time zone, where {int(zoned.sum())} lines carry one)",
        bare,
        rec.line,
    )
    return bare


def _times(
    rec: _Block,
    keep: np.ndarray,
    parsed: _Parsed,
    cfg: _Config,
    report: ReadReport,
    path: str | os.PathLike[str],
) -> tuple[np.ndarray, np.ndarray, str, str]:
    """UTC times (ns) of the records; returns (time_ns, keep, source, comment)."""
    stamped = keep & rec.has_stamp
    source = cfg.time_source
    if source == "auto":
        source = "host" if keep.any() and stamped.sum() * 2 >= keep.sum() else "rate"
    if source == "host":
        _drop(report, "no host time stamp before the message", keep & ~rec.has_stamp, rec.line)
        _drop(report, "invalid host time stamp", stamped & ~rec.stamp_ok, rec.line)
        keep = stamped & rec.stamp_ok
        keep &= ~_damaged_stamps(rec, keep, report)
        keep &= ~_damaged_zones(rec, keep, report)
        zone = rec.zone_h.copy()
        no_zone = keep & np.isnan(zone)
        if no_zone.any():
            offset = resolve_utc_offset(
                cfg.utc_offset,
                cfg.reader,
                path,
                required=True,
                what="host time stamps in the line prefixes",
            )
            zone[no_zone] = offset
            report.notes.append(f"host time stamps without zone taken as UTC{offset:+g} h")
        elif cfg.utc_offset is not None:
            report.notes.append(f"{OFFSET_NOT_USED}: the host time stamps carry their zone")
        zone = np.where(keep, zone, 0.0)
        time_ns = rec.stamp_ns - np.round(zone * NS_PER_H).astype(np.int64)
        label = rec.stamp_label or "host time stamp"
        comment = f"{label}, converted to UTC: when the host logged the line"
        return time_ns, keep, "host time prefix", comment
    if cfg.start_time is None:
        raise DataError(_untimed_message("the messages carry no time stamp"), path=path)
    if cfg.output_rate_hz is None:
        raise DataError(
            _untimed_message("output_rate_hz is unknown for this untimed capture"), path=path
        )
    start = _start_time_ns(cfg, report, path)
    slots = np.cumsum(parsed.slot_lines) - 1
    slot = slots[rec.line - 1] if rec.line.size else np.zeros(0, np.int64)
    step_us = np.round(slot * (1e6 / cfg.output_rate_hz)).astype(np.int64)
    time_ns = start + step_us * 1000
    comment = (
        f"start_time + i / output_rate_hz ({cfg.output_rate_hz:g} Hz), i = message slot "
        "(every message line, good or not; banner, echo and blank lines excluded)"
    )
    return time_ns, keep, "start_time + i / output_rate_hz", comment


@dataclass
class _Wind:
    """Decoded wind records ready for the dataset."""

    line: np.ndarray
    time_ns: np.ndarray
    speed: np.ndarray  # m/s
    dir_instr: np.ndarray  # deg from, relative to the North marker (polar/NMEA)
    u_gill: np.ndarray  # m/s (UV records; NaN otherwise)
    v_gill: np.ndarray
    uv: np.ndarray  # bool
    status: np.ndarray | None  # object array of str
    status_bad: np.ndarray
    void: np.ndarray
    padded: np.ndarray
    dir_missing: np.ndarray
    dir_held: np.ndarray
    time_comment: str


def _padding_masks(
    f1: np.ndarray,
    f2: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    ok: np.ndarray,
    padding: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Which fields are 9-padding: a padding value on an error record, or all fields padded."""
    with np.errstate(invalid="ignore"):
        p1 = ~e1 & np.isin(np.abs(f1), padding)
        p2 = ~e2 & np.isin(np.abs(f2), padding)
    all_pad = (p1 | e1) & (p2 | e2) & (p1 | p2)
    return p1 & (~ok | all_pad), p2 & (~ok | all_pad)


def _wind_from_messages(
    rec: _Block,
    keep: np.ndarray,
    time_ns: np.ndarray,
    cfg: _Config,
    report: ReadReport,
    comment: str,
) -> _Wind:
    """Convert the kept message records to m/s and degrees, with padding and low-wind masks."""
    names = [k for k in rec.__dataclass_fields__ if k not in ("stamp_label", "label_line")]
    r = {k: getattr(rec, k) for k in names}
    r["time_ns"] = time_ns
    if not keep.all():
        r = {k: v[keep] for k, v in r.items()}
    signed, e1, e2 = r["signed"], r["f1_empty"], r["f2_empty"]
    determinable = ~(e1 & e2)
    n_uv = int((signed & determinable).sum())
    n_polar = int((~signed & determinable & ~r["nmea"]).sum())
    uv = signed | (~determinable & ~r["nmea"] & (n_uv > n_polar))
    codes, statuses = _factor(r["status"])
    ok = np.array([c in cfg.ok_statuses for c in statuses], bool)[codes]
    pad1, pad2 = _padding_masks(r["f1"], r["f2"], e1, e2, ok, cfg.padding)
    f1 = np.where(e1 | pad1, np.nan, r["f1"])
    f2 = np.where(e2 | pad2, np.nan, r["f2"])
    with np.errstate(invalid="ignore"):
        bad_dir = ~uv & np.isfinite(f1) & ((f1 < 0) | (f1 >= 360))
    if bad_dir.any():
        _drop(report, "direction outside 0-359 deg", bad_dir, r["line"])
        good = ~bad_dir
        r = {k: v[good] for k, v in r.items()}
        uv, ok, f1, f2, pad1, pad2, codes = (a[good] for a in (uv, ok, f1, f2, pad1, pad2, codes))
        e1 = r["f1_empty"]
    factor: np.ndarray | float = _map_unique(
        r["unit"], lambda u: UNIT_TO_M_S[u.upper()], np.float64
    )
    if factor.size and bool((factor == factor[0]).all()):  # type: ignore[union-attr]
        factor = float(factor[0])  # type: ignore[index]
    all_uv = bool(uv.all())
    u_gill = f1 * factor if all_uv else np.where(uv, f1 * factor, np.nan)
    v_gill = f2 * factor if all_uv else np.where(uv, f2 * factor, np.nan)
    speed = (
        np.hypot(u_gill, v_gill) if all_uv else np.where(uv, np.hypot(u_gill, v_gill), f2 * factor)
    )
    dir_instr = np.full(uv.size, np.nan) if all_uv else np.where(uv, np.nan, f1)
    with np.errstate(invalid="ignore"):
        low = np.isfinite(speed) & (speed < cfg.low_wind_m_s)
    return _Wind(
        line=r["line"],
        time_ns=r["time_ns"],
        speed=speed,
        dir_instr=dir_instr,
        u_gill=u_gill,
        v_gill=v_gill,
        uv=uv,
        status=np.array(statuses, dtype=object)[codes],
        status_bad=~ok,
        void=np.array([c == "V" for c in statuses], bool)[codes],
        padded=pad1 | pad2,
        dir_missing=~uv & e1 & np.isfinite(speed),
        dir_held=~uv & np.isfinite(dir_instr) & low,
        time_comment=comment,
    )


def _wrap360(deg: np.ndarray) -> np.ndarray:
    """Angles in [0, 360) (NaN kept)."""
    out = deg - 360.0 * np.floor(deg / 360.0)
    return np.where(out >= 360.0, out - 360.0, out)


def _instrument_frame(
    w: _Wind, cfg: _Config, mask: np.ndarray | None, uv: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Northward, eastward components and direction (deg) relative to the North marker."""

    def sel(a: np.ndarray) -> np.ndarray:
        return a if mask is None else a[mask]

    speed = sel(w.speed)
    if uv:
        s_u, s_v = UV_POLARITIES[cfg.uv_polarity]
        north, east = -s_u * sel(w.u_gill), -s_v * sel(w.v_gill)
        direction = np.where(speed > 0, np.degrees(np.arctan2(-east, -north)), np.nan)
        return north, east, direction
    direction = sel(w.dir_instr)
    north, east = contract.wind_components(speed, direction)
    return north, east, direction


def _components(w: _Wind, cfg: _Config) -> dict[str, np.ndarray]:
    """Earth-frame components, speed and direction (met convention, [0, 360))."""
    n = w.speed.size
    with np.errstate(invalid="ignore"):
        if w.uv.all() or not w.uv.any():
            north, east, direction = _instrument_frame(w, cfg, None, bool(w.uv.any()))
        else:
            north, east, direction = np.empty(n), np.empty(n), np.empty(n)
            for flag in (True, False):
                mask = w.uv == flag
                north[mask], east[mask], direction[mask] = _instrument_frame(w, cfg, mask, flag)
        direction = _wrap360(direction + cfg.north_offset_deg)
        if cfg.north_offset_deg:
            off = math.radians(cfg.north_offset_deg)
            east, north = (
                east * math.cos(off) + north * math.sin(off),
                -east * math.sin(off) + north * math.cos(off),
            )
        calm = w.uv & (w.speed == 0)
    return {
        "eastward_wind": east + 0.0,
        "northward_wind": north + 0.0,
        "wind_speed": w.speed,
        "wind_from_direction": direction,
        "calm": calm,
    }


_QC_TEXT = {
    "sensor_status_not_ok": "status code other than the OK codes (00, A): axis failure (01, 02, "
    "04), memory checksum (08, 09), maximum gain (10) or NMEA void",
    "nmea_void": "NMEA status V (data void)",
    "error_padding": "value padded with 9s by the sensor on error (fixed-field mode); set to NaN",
    "direction_missing_low_wind": "direction field empty while a speed is given (CSV mode below "
    "the minimum direction velocity K); direction and components NaN",
    "direction_held_low_wind": "direction given with a speed below the minimum direction velocity: "
    "the sensor repeats the last valid direction (fixed-field mode)",
    "direction_undefined_calm": "UV components both zero: direction undefined (NaN)",
}


def _qc_tests(
    names: Sequence[str], masks: Mapping[str, np.ndarray]
) -> dict[str, tuple[np.ndarray, str]]:
    """``contract.add_qc`` tests for the given meanings."""
    return {name: (masks[name], _QC_TEXT[name]) for name in names}


def _build_dataset(
    w: _Wind, cfg: _Config, report: ReadReport, path: str | os.PathLike[str], how: str
) -> xr.Dataset:
    """Assemble the dataset, its QC, the report and the global attributes."""
    comp = _components(w, cfg)
    polarity_note = (
        f"sign convention {cfg.uv_polarity} (+U = wind from "
        f"{'north' if UV_POLARITIES[cfg.uv_polarity][0] > 0 else 'south'}, +V = wind from "
        f"{'east' if UV_POLARITIES[cfg.uv_polarity][1] > 0 else 'west'})"
    )
    north = (
        "relative to the sensor's North marker plus north_offset_deg = "
        f"{cfg.north_offset_deg:g} deg"
    )
    data_vars: dict[str, Any] = {
        "eastward_wind": (
            "time",
            comp["eastward_wind"],
            contract.cf_attrs("eastward_wind", comment=north),
        ),
        "northward_wind": (
            "time",
            comp["northward_wind"],
            contract.cf_attrs("northward_wind", comment=north),
        ),
        "wind_speed": (
            "time",
            comp["wind_speed"],
            contract.cf_attrs(
                "wind_speed",
                comment="speed field (polar, NMEA) or hypot(U, V) (UV), converted to m s-1",
            ),
        ),
        "wind_from_direction": (
            "time",
            comp["wind_from_direction"],
            contract.cf_attrs(
                "wind_from_direction", comment=f"direction the wind comes from, {north}"
            ),
        ),
    }
    has_uv = bool(w.uv.any())
    if has_uv:
        for name, axis in (("u_gill", "U"), ("v_gill", "V")):
            values = w.u_gill if axis == "U" else w.v_gill
            data_vars[name] = (
                "time",
                values,
                contract.cf_attrs(
                    name, comment=f"raw Gill UV output converted to m s-1; {polarity_note}"
                ),
            )
    if w.status is not None:
        data_vars["sensor_status"] = (
            "time",
            w.status,
            contract.cf_attrs(
                "sensor_status",
                comment="00 OK; 01 axis 1 failed; 02 axis 2 failed; 04 both axes failed; 08 NVM "
                "checksum; 09 ROM checksum; 10 maximum gain; A/V NMEA acceptable/void; OK codes: "
                + " ".join(cfg.ok_statuses),
            ),
        )
    data_vars["source_line"] = (
        "time",
        w.line.astype(np.int32),
        contract.cf_attrs("source_line"),
    )
    times = w.time_ns.astype("datetime64[ns]")
    ds = xr.Dataset(data_vars, coords={"time": contract.time_coord(times, comment=w.time_comment)})
    masks = {
        "sensor_status_not_ok": w.status_bad,
        "nmea_void": w.void,
        "error_padding": w.padded,
        "direction_missing_low_wind": w.dir_missing,
        "direction_held_low_wind": w.dir_held,
        "direction_undefined_calm": comp["calm"],
    }
    common = ("sensor_status_not_ok", "nmea_void", "error_padding")
    directional = (
        *common,
        "direction_missing_low_wind",
        "direction_held_low_wind",
        "direction_undefined_calm",
    )
    for name in ("eastward_wind", "northward_wind", "wind_from_direction"):
        contract.add_qc(ds, name, _qc_tests(directional, masks))
    contract.add_qc(ds, "wind_speed", _qc_tests(common, masks))
    if has_uv:
        for name in ("u_gill", "v_gill"):
            contract.add_qc(ds, name, _qc_tests(common, masks))
    ds = sort_and_dedupe_time(ds, report)
    report.records_read = int(ds.sizes["time"])
    flagged = np.zeros(report.records_read, bool)
    for name in ds.data_vars:
        if str(name).startswith("qc_"):
            flagged |= ds[name].values != 0
    report.records_flagged = int(flagged.sum())
    report.notes.append(f"time: {how}")
    if has_uv:
        report.notes.append(f"UV polarity {cfg.uv_polarity}")
    extra: dict[str, Any] = {
        "instrument": cfg.descriptor_id or "Gill WindSonic",
        "uv_polarity": cfg.uv_polarity,
        "north_offset_deg": cfg.north_offset_deg,
        "time_source": how,
    }
    if cfg.descriptor_height is not None:
        extra["measurement_height_agl_m"] = cfg.descriptor_height
    ds.attrs = contract.global_attrs(
        title="Gill WindSonic 2-D sonic anemometer wind",
        source="Gill Instruments WindSonic 2-D ultrasonic anemometer",
        raw_files=[Path(path).name],
        history=f"read {Path(path).name} with windval.io.gill_windsonic ({how})",
        featureType="timeSeries",
        **extra,
    )
    ds = contract.station_layout(
        ds, "timeSeries", station_id=cfg.descriptor_id or "gill-windsonic", site=cfg.site
    )
    return report.apply(ds)


def _toa5_columns(names: Sequence[str], cfg: _Config) -> dict[str, str | None]:
    """Resolve the TOA5 column roles (options/descriptor, else one unambiguous guess)."""
    cols = dict(cfg.columns)
    cols["time_column"] = cols["time_column"] or "TIMESTAMP"
    if (cols["u_column"] is None) != (cols["v_column"] is None):
        raise ConfigError("give both u_column and v_column, or neither")
    if cols["u_column"] and (cols["speed_column"] or cols["direction_column"]):
        raise ConfigError("give either speed_column and direction_column, or u_column and v_column")
    if not cols["u_column"] and not (cols["speed_column"] and cols["direction_column"]):
        guesses = {
            "speed_column": [n for n in names if re.search(r"(?i)speed|spd|^ws", n)],
            "direction_column": [n for n in names if re.search(r"(?i)dir|^wd", n)],
        }
        for key, found in guesses.items():
            if cols[key] is None:
                if len(found) != 1:
                    raise ConfigError(
                        f"TOA5 table: cannot tell which column is the wind {key.split('_')[0]}; "
                        f"give speed_column and direction_column (or u_column and v_column); "
                        f"columns: {', '.join(names)}"
                    )
                cols[key] = found[0]
    for key, name in cols.items():
        if name is not None and name not in names:
            raise ConfigError(
                f"{key} {name!r} is not a column of this TOA5 table; columns: {', '.join(names)}"
            )
    return cols


def _unit_code(text: str | None) -> str | None:
    """Gill unit code (M, N, P, K, F, S) of a code or a units text like ``m/s``."""
    if text is None:
        return None
    t = text.strip()
    if t.upper() in UNIT_TO_M_S:
        return t.upper()
    return _UNIT_WORDS.get(t.lower())


def _toa5_factor(
    cfg: _Config, units: str, column: str, report: ReadReport, path: str | os.PathLike[str]
) -> float:
    """Factor to m s-1 of a TOA5 speed column (option, else the units row, else m/s)."""
    code = _unit_code(cfg.speed_units) or _unit_code(units)
    if code is None:
        if units.strip() or cfg.speed_units:
            raise DataError(
                f"unknown speed units {cfg.speed_units or units.strip()!r} of column "
                f"{column!r}; give speed_units (M, N, P, K or F)",
                path=path,
                line=3,
            )
        report.notes.append(f"no units for column {column}: m s-1 assumed (option speed_units)")
        code = "M"
    return UNIT_TO_M_S[code]


def _toa5_wind(
    column: Any, factor: Any, report: ReadReport, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Speed, direction, U, V (m s-1, deg) and the UV mask of a TOA5 table.

    ``column(role)`` gives a column's numbers (None when unmapped), ``factor(role)`` its
    factor to m s-1.
    """
    u = column("u_column")
    if u is not None:
        fu = factor("u_column")
        u_gill, v_gill = u * fu, column("v_column") * fu
        return np.hypot(u_gill, v_gill), np.full(n, np.nan), u_gill, v_gill, np.ones(n, bool)
    speed = column("speed_column") * factor("speed_column")
    direction = column("direction_column")
    with np.errstate(invalid="ignore"):
        outside = (direction < 0) | (direction > 360)
    if outside.any():
        report.notes.append(f"{int(outside.sum())} directions outside 0-360 deg set to NaN")
    direction = np.where(outside, np.nan, _wrap360(direction))
    return speed, direction, np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, bool)


def _read_toa5(
    data: bytes, cfg: _Config, report: ReadReport, path: str | os.PathLike[str]
) -> xr.Dataset:
    """Read a Campbell TOA5 table holding WindSonic data."""
    lines = data.decode("latin-1").lstrip("\ufeff\xef\xbb\xbf").splitlines()
    _info, names, units, processing = toa5_header(lines, path)
    cols = _toa5_columns(names, cfg)
    offset = resolve_utc_offset(
        cfg.utc_offset, cfg.reader, path, required=True, what="Campbell TOA5 logger time stamps"
    )
    columns, line = toa5_rows(lines, len(names), report)
    if not columns:
        raise nothing_left(path, report, "TOA5 records")
    where = {role: names.index(name) for role, name in cols.items() if name is not None}
    time_ns, keep = toa5_times(columns[where["time_column"]], float(offset))  # type: ignore[arg-type]
    _drop(report, "invalid logger time stamp", ~keep, line)
    if not keep.any():
        raise nothing_left(path, report, "TOA5 records")
    missing = {m.upper() for m in cfg.toa5_missing}
    unparsed = Counter[str]()

    def column(role: str) -> np.ndarray | None:
        if role not in where:
            return None
        values, bad = toa5_numbers(columns[where[role]], missing)
        unparsed[role] += bad
        return values

    def factor(role: str) -> float:
        return _toa5_factor(cfg, units[where[role]], str(cols[role]), report, path)

    n = line.size
    speed, dir_instr, u_gill, v_gill, uv = _toa5_wind(column, factor, report, n)
    if sum(unparsed.values()):
        report.notes.append(f"{sum(unparsed.values())} TOA5 values not numeric: set to NaN")
    status, status_bad = None, np.zeros(n, bool)
    if "status_column" in where:
        status = np.array(
            [toa5_status(v, missing) for v in columns[where["status_column"]]], object
        )
        status_bad = np.array([v not in cfg.ok_statuses and v != "" for v in status], bool)
    with np.errstate(invalid="ignore"):
        dir_missing = ~uv & np.isnan(dir_instr) & np.isfinite(speed) & (speed < cfg.low_wind_m_s)
    mapped = ", ".join(
        f"{role} {names[i]} ({processing[i] or 'no processing'})" for role, i in where.items()
    )
    report.notes.extend(
        [f"TOA5 columns: {mapped}", "time stamps mark the end of the logger interval"]
    )
    k = int(keep.sum())
    w = _Wind(
        line=line[keep],
        time_ns=time_ns[keep],
        speed=speed[keep],
        dir_instr=dir_instr[keep],
        u_gill=u_gill[keep],
        v_gill=v_gill[keep],
        uv=uv[keep],
        status=None if status is None else status[keep],
        status_bad=status_bad[keep],
        void=np.zeros(k, bool),
        padded=np.zeros(k, bool),
        dir_missing=dir_missing[keep],
        dir_held=np.zeros(k, bool),
        time_comment="Campbell logger time stamp converted to UTC: end of the logger's interval",
    )
    return _build_dataset(w, cfg, report, path, f"Campbell TOA5 logger clock UTC{offset:+g} h")


def read_gill_windsonic(
    path: str | os.PathLike[str], *, descriptor: Any = None, **options: Any
) -> xr.Dataset:
    """Read a Gill WindSonic file (serial capture or Campbell TOA5 table).

    Parameters
    ----------
    path : path-like
        The raw file.
    descriptor : InstrumentDescriptor or str or path-like, optional
        Instrument descriptor (``reader``: ``uv_polarity``, ``north_offset_deg``,
        ``output_rate_hz`` [Hz], ``utc_offset_h`` [h], ``padding_values``,
        ``toa5_missing_values``, column names; ``qc``: ``ok_statuses``,
        ``low_wind_threshold_m_s`` [m s-1]). Without one, the documented defaults
        apply (polarity :data:`DEFAULT_UV_POLARITY`, offset 0 deg, rate unknown).
    **options
        See :data:`OPTIONS`; they override the descriptor. ``utc_offset`` [h] (local =
        UTC + offset), ``start_time`` (ISO 8601 or datetime), ``output_rate_hz`` [Hz],
        ``time_source``, ``uv_polarity``, ``north_offset_deg`` [deg], ``node_address``,
        ``speed_column``, ``direction_column``, ``u_column``, ``v_column``,
        ``status_column``, ``time_column``, ``speed_units``.

    Returns
    -------
    xarray.Dataset
        On ``time`` (UTC): ``eastward_wind``, ``northward_wind``, ``wind_speed`` [m s-1],
        ``wind_from_direction`` [degree, from, clockwise from north, in [0, 360)],
        ``u_gill``/``v_gill`` [m s-1] (UV records), ``sensor_status`` (raw code),
        ``source_line``, and ``qc_<var>`` flags; the read report in the attributes.

    Raises
    ------
    FormatError
        The file cannot be read.
    ConfigError
        An option or descriptor value is invalid.
    DataError
        No time reference (host stamps without zone and no ``utc_offset``; an untimed
        capture without ``start_time``/``output_rate_hz``), or no usable record.
    """
    check_options(options, set(OPTIONS), FORMAT)
    cfg = _config(descriptor, options)
    data = read_bytes(path)
    report = ReadReport(path=os.fspath(path), format=FORMAT)
    if is_toa5(data):
        return _read_toa5(data, cfg, report, path)
    parsed = _parse_messages(data)
    report.notes.extend(parsed.notes)
    firsts: dict[str, int] = {}
    counts: Counter[str] = Counter()
    for number, reason in parsed.skipped.items():
        counts[reason] += 1
        firsts[reason] = min(number, firsts.get(reason, number))
    for reason, count in counts.items():
        report.drop(reason, line=firsts[reason], count=count)
    rec = parsed.records
    keep = _select_records(rec, cfg, report)
    if not keep.any():
        raise nothing_left(path, report, "Gill WindSonic messages")
    time_ns, keep, how, comment = _times(rec, keep, parsed, cfg, report, path)
    if not keep.any():
        raise nothing_left(path, report, "Gill WindSonic messages")
    wind = _wind_from_messages(rec, keep, time_ns, cfg, report, comment)
    if wind.line.size == 0:
        raise nothing_left(path, report, "Gill WindSonic messages")
    n_nmea = int(rec.nmea[keep].sum())
    n_uv = int(wind.uv.sum())
    modes = {"Gill UV": n_uv, "Gill polar": wind.uv.size - n_uv - n_nmea, "NMEA MWV": n_nmea}
    report.notes.append("messages: " + ", ".join(f"{m} {c}" for m, c in modes.items() if c))
    report.notes.append(f"lines: {parsed.n_lines}")
    return _build_dataset(wind, cfg, report, path, how)


def sniff_gill_windsonic(head: bytes, path: str) -> int:
    """Score how much ``head`` looks like WindSonic output (0 = not at all).

    Parameters
    ----------
    head : bytes
        The first bytes of the file.
    path : str
        Its path (unused: recognition is by content).

    Returns
    -------
    int
        0-95: Gill STX messages, NMEA MWV sentences, the power-up banner, or a TOA5
        table with a wind-like column.
    """
    if is_toa5(head):
        lines = head.splitlines()
        return 50 if len(lines) > 1 and _SNIFF_TOA5_WIND.search(lines[1]) else 0
    score = 0
    if _SNIFF_BANNER.search(head):
        score = 90
    n_gill = len(_SNIFF_GILL.findall(head))
    if n_gill:
        score = max(score, min(95, 70 + n_gill))
    n_nmea = len(_SNIFF_NMEA.findall(head))
    if n_nmea:
        score = max(score, min(90, 65 + n_nmea))
    return score


READER = Reader(
    name=FORMAT,
    description="Gill WindSonic 2-D sonic anemometer: serial capture (polar, UV, NMEA; "
    "host-time prefix or untimed) or Campbell TOA5 table",
    sniff=sniff_gill_windsonic,
    read=read_gill_windsonic,
    instrument="gill-windsonic",
    extensions=(".txt", ".log", ".dat"),
    options=OPTIONS,
)
