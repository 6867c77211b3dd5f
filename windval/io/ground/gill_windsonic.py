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

Modules
-------
This module reads serial captures (record selection, the three clocks, conversion) and
dispatches TOA5 tables; the format's settings are in
:mod:`~windval.io.ground.gill_settings`, the message parser in
:mod:`~windval.io.ground.gill_messages`, the TOA5 path in
:mod:`~windval.io.ground.gill_toa5` and the dataset assembly shared by both paths in
:mod:`~windval.io.ground.gill_dataset`.
"""

from __future__ import annotations

import datetime as _dt
import os
import re
from collections import Counter
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from windval.errors import ConfigError, DataError
from windval.io.common import (
    OFFSET_NOT_USED,
    check_options,
    nothing_left,
    read_bytes,
    resolve_utc_offset,
)
from windval.io.ground.campbell_toa5 import (
    is_toa5,
)
from windval.io.ground.gill_dataset import GillWind, build_gill_dataset, drop_masked
from windval.io.ground.gill_messages import (
    MessageBlock,
    ParsedMessages,
    gill_checksum,
    nmea_checksum,
    parse_messages,
)
from windval.io.ground.gill_settings import (
    DEFAULT_UV_POLARITY,
    FORMAT,
    OPTIONS,
    UNIT_TO_M_S,
    UV_POLARITIES,
    GillConfig,
    gill_config,
)
from windval.io.ground.gill_toa5 import read_gill_toa5
from windval.io.reader import Reader
from windval.io.report import ReadReport
from windval.io.stamps import NS_PER_H

__all__ = [
    "DEFAULT_UV_POLARITY",
    "FORMAT",
    "OPTIONS",
    "READER",
    "UNIT_TO_M_S",
    "UV_POLARITIES",
    "gill_checksum",
    "nmea_checksum",
    "read_gill_windsonic",
    "sniff_gill_windsonic",
]


_SNIFF_GILL = re.compile(rb"\x02[A-Z],[^\x02\x03\n]{0,40}\x03")


_SNIFF_BANNER = re.compile(rb"(?i)WINDSONIC \(Gill Instruments")


_SNIFF_NMEA = re.compile(rb"\$(?:II|WI)MWV,")


_SNIFF_TOA5_WIND = re.compile(rb"(?i)wind|sonic|speed|spd|\bws|\bwd|dir")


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


def _select_records(rec: MessageBlock, cfg: GillConfig, report: ReadReport) -> np.ndarray:
    """Drop checksum failures, unknown units and other node addresses; return the mask kept."""
    keep = np.ones(rec.line.size, bool)
    bad_cs = ~rec.cs_ok
    drop_masked(report, "checksum mismatch", bad_cs, rec.line)
    keep &= ~bad_cs
    known = _map_unique(rec.unit, lambda u: u.upper() in UNIT_TO_M_S, bool)
    bad_unit = keep & ~known
    for code in sorted(set(rec.unit[bad_unit].tolist())):
        drop_masked(
            report, f"unknown speed unit code {code!r}", bad_unit & (rec.unit == code), rec.line
        )
    keep &= ~bad_unit
    gill = keep & ~rec.nmea
    if gill.any():
        codes, letters = _factor(rec.addr[gill])
        counts = Counter(dict(zip(letters, np.bincount(codes).tolist(), strict=True)))
        chosen = cfg.node_address or counts.most_common(1)[0][0]
        if len(counts) > 1 or cfg.node_address:
            for other in sorted(a for a in counts if a != chosen):
                mask = gill & (rec.addr == other)
                drop_masked(
                    report,
                    f"node address {other} (kept {chosen}; option node_address)",
                    mask,
                    rec.line,
                )
                keep &= ~mask
        report.notes.append(f"node address {chosen}")
    return keep


def _start_time_ns(cfg: GillConfig, report: ReadReport, path: str | os.PathLike[str]) -> int:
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


def _damaged_stamps(rec: MessageBlock, stamped: np.ndarray, report: ReadReport) -> np.ndarray:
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
    drop_masked(
        report,
        f"damaged host time stamp (fewer stamps or digits than the file's usual {count} "
        f"stamp(s) with {digits} fractional digits)",
        bad,
        rec.line,
    )
    return bad


def _damaged_zones(rec: MessageBlock, stamped: np.ndarray, report: ReadReport) -> np.ndarray:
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
    drop_masked(
        report,
        f"damaged host time stamp (no time zone, where {int(zoned.sum())} lines carry one)",
        bare,
        rec.line,
    )
    return bare


def _times(
    rec: MessageBlock,
    keep: np.ndarray,
    parsed: ParsedMessages,
    cfg: GillConfig,
    report: ReadReport,
    path: str | os.PathLike[str],
) -> tuple[np.ndarray, np.ndarray, str, str]:
    """UTC times (ns) of the records; returns (time_ns, keep, source, comment)."""
    stamped = keep & rec.has_stamp
    source = cfg.time_source
    if source == "auto":
        source = "host" if keep.any() and stamped.sum() * 2 >= keep.sum() else "rate"
    if source == "host":
        drop_masked(
            report, "no host time stamp before the message", keep & ~rec.has_stamp, rec.line
        )
        drop_masked(report, "invalid host time stamp", stamped & ~rec.stamp_ok, rec.line)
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
    rec: MessageBlock,
    keep: np.ndarray,
    time_ns: np.ndarray,
    cfg: GillConfig,
    report: ReadReport,
    comment: str,
) -> GillWind:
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
        drop_masked(report, "direction outside 0-359 deg", bad_dir, r["line"])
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
    return GillWind(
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
    cfg = gill_config(descriptor, options)
    data = read_bytes(path)
    report = ReadReport(path=os.fspath(path), format=FORMAT)
    if is_toa5(data):
        return read_gill_toa5(data, cfg, report, path)
    parsed = parse_messages(data)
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
    return build_gill_dataset(wind, cfg, report, path, how)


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
