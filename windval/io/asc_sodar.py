"""Readers for ASC (Atmospheric Systems Corp.) SoDAR ASCII output.

Two unrelated products are read (see ``docs/formats-asc.md``):

``asc_sdr``
    The tagged-record ``.sdr`` file (SodarView, ``SVS 3.1.3.1``): one record per
    averaging period, an ``SDR YYMMDDhhmmss UTC±hh KEY value ...`` header line,
    then rows made of a 3-character tag and 6-character fixed-width fields, one
    per range gate. Read by :func:`read_asc_sdr`.
``asc_minisodar``
    The MiniSoDAR real-time record (``STATION MM/DD/YYYY hh:mm:ss TO ...``, a
    ``HT SPD DIR ...`` column header, one row per gate, fills 99.99/9999). Read
    by :func:`read_asc_minisodar`.

Both return an :class:`xarray.Dataset` on ``(time, height)`` following the
windval data contract (:mod:`windval.schema`), with the read report in the
global attributes.
"""

from __future__ import annotations

import datetime as _dt
import os
import re
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from windval import schema
from windval.descriptors import InstrumentDescriptor, load_descriptor
from windval.errors import ConfigError
from windval.io.common import (
    check_options,
    from_direction,
    nothing_left,
    parse_utc_token,
    read_bytes,
    resolve_utc_offset,
    sort_and_dedupe_time,
    text_lines,
)
from windval.io.registry import Reader, register
from windval.io.report import ReadReport

__all__ = [
    "read_asc_sdr",
    "read_asc_minisodar",
    "sniff_asc_sdr",
    "sniff_asc_minisodar",
    "SDR_FORMAT",
    "MINISODAR_FORMAT",
]

#: Registered format names.
SDR_FORMAT = "asc_sdr"
MINISODAR_FORMAT = "asc_minisodar"

_SDR_OPTIONS = {"utc_offset", "include_raw"}
_MINI_OPTIONS = {"utc_offset", "include_raw"}
_SDR_DESC_READER = {"utc_offset_h", "include_raw"}
_MINI_DESC_READER = {"utc_offset_h", "include_raw", "fill_values"}
_DEFAULT_FILLS = (99.99, 9999.0)

_NUMBER = re.compile(r"^[ \t]*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d{1,3})?[ \t]*\Z")
_DIGITS = re.compile(r"^[0-9]{1,9}$")


# --------------------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------------------


def _number(text: str) -> float | None:
    """Parse a plain decimal number strictly (no ``nan``, ``inf`` or ``1_0``).

    Parameters
    ----------
    text : str

    Returns
    -------
    float or None
        The value, or None when ``text`` is not a finite plain number.
    """
    if not _NUMBER.match(text):
        return None
    value = float(text)
    return value if np.isfinite(value) else None


def _load(
    descriptor: InstrumentDescriptor | str | os.PathLike[str] | None,
) -> InstrumentDescriptor | None:
    if descriptor is None or isinstance(descriptor, InstrumentDescriptor):
        return descriptor
    return load_descriptor(descriptor)


def _descriptor_reader(desc: InstrumentDescriptor | None, allowed: set[str]) -> dict[str, Any]:
    """Return the descriptor's ``reader`` options after checking their names."""
    if desc is None:
        return {}
    unknown = sorted(set(desc.reader) - allowed)
    if unknown:
        raise ConfigError(
            f"descriptor {desc.id!r}: unknown reader option(s) {', '.join(unknown)}; "
            f"known: {', '.join(sorted(allowed))}",
            path=desc.path,
        )
    return dict(desc.reader)


def _flag_option(value: object, name: str) -> bool:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise ConfigError(f"option {name} must be true or false, not {value!r}")


def _qc_number(desc: InstrumentDescriptor | None, key: str) -> float | None:
    if desc is None or desc.qc.get(key) is None:
        return None
    value = desc.qc[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"descriptor {desc.id!r}: qc.{key} must be a number or null", path=desc.path
        )
    return float(value)


def _decode_unique(
    chars: np.ndarray, decode: Callable[[str], tuple[Any, bool]], fill: Any, dtype: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Decode fixed-width fields by decoding each distinct field once.

    SoDAR rows repeat few distinct field texts, so hashing the fields (as
    64-bit integers) and decoding only the unique ones is several times faster
    than converting every field.

    Parameters
    ----------
    chars : numpy.ndarray
        ``uint8`` array ``(..., w)`` with ``w <= 8``: the bytes of each field.
    decode : callable
        ``decode(text) -> (value, bad)`` for one field text.
    fill : object
        Value used where ``bad``.
    dtype : numpy dtype
        Output dtype.

    Returns
    -------
    values : numpy.ndarray
        Shape ``chars.shape[:-1]``.
    bad : numpy.ndarray of bool
        True where a field could not be decoded.
    """
    shape = chars.shape[:-1]
    width = chars.shape[-1]
    flat = chars.reshape(-1, width)
    if flat.shape[0] == 0:
        return np.empty(shape, dtype=dtype), np.zeros(shape, dtype=bool)
    padded = np.zeros((flat.shape[0], 8), dtype=np.uint8)
    padded[:, :width] = flat
    codes, uniques = pd.factorize(padded.view("<u8").ravel())
    ubytes = np.asarray(uniques, dtype="<u8").view(np.uint8).reshape(-1, 8)[:, :width]
    uvalues = np.empty(len(ubytes), dtype=dtype)
    ubad = np.zeros(len(ubytes), dtype=bool)
    for i, raw in enumerate(ubytes):
        value, bad = decode(raw.tobytes().decode("latin-1"))
        uvalues[i] = fill if bad else value
        ubad[i] = bad
    return uvalues[codes].reshape(shape), ubad[codes].reshape(shape)


def _decode_float(text: str) -> tuple[float, bool]:
    if not text.strip():
        return np.nan, False
    value = _number(text)
    return (np.nan, True) if value is None else (value, False)


def _decode_code(text: str) -> tuple[str, bool]:
    stripped = text.strip()
    if not stripped:
        return "", False
    return (stripped, False) if _DIGITS.match(stripped) else ("", True)


def _parse_float_fields(chars: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parse ``(..., 6)`` field bytes into float64 (blank -> NaN) and a bad mask."""
    return _decode_unique(chars, _decode_float, np.nan, np.float64)


def _parse_code_fields(chars: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parse ``(..., 6)`` digit-string fields into stripped strings (blank -> "")."""
    return _decode_unique(chars, _decode_code, "", "<U6")


def _rows_to_chars(lines: Sequence[str], width: int) -> np.ndarray:
    """Stack text lines into a ``(n, width)`` uint8 array, padded with spaces."""
    if not lines:
        return np.zeros((0, width), dtype=np.uint8)
    joined = b"".join(line.encode("latin-1")[:width].ljust(width) for line in lines)
    return np.frombuffer(joined, dtype=np.uint8).reshape(len(lines), width)


def _constant(values: np.ndarray) -> float | None:
    """The single finite value of an array, or None when it varies or is absent."""
    finite = values[np.isfinite(values)]
    if finite.size == 0 or not np.all(finite == finite[0]):
        return None
    return float(finite[0])


def _interval_text(seconds: float | None) -> str:
    return f"time: mean (interval: {seconds:g} s)" if seconds else "time: mean"


def _offset_text(offset: float) -> str:
    sign = "+" if offset >= 0 else "-"
    hours = abs(offset)
    whole = int(hours)
    minutes = round((hours - whole) * 60)
    return f"UTC{sign}{whole:02d}" + (f":{minutes:02d}" if minutes else "")


def _to_utc(local: np.ndarray, offset_h: np.ndarray) -> np.ndarray:
    """Local ``datetime64[s]`` stamps minus their UTC offsets (hours) -> UTC."""
    shift = np.round(np.asarray(offset_h, dtype=np.float64) * 3600.0).astype(np.int64)
    return local.astype("datetime64[s]") - shift.astype("timedelta64[s]")


_UNPRINTABLE = re.compile(r"[^\x20-\x7e]")


def _printable(text: str) -> str:
    """Replace control and non-ASCII characters (damaged files) by ``?``."""
    return _UNPRINTABLE.sub("?", text)


def _instrument_text(desc: InstrumentDescriptor | None, default: str) -> str:
    """``make model (name)`` of a descriptor, for titles; ``default`` without one."""
    if desc is None:
        return default
    text = f"{desc.make} {desc.model}"
    return text if desc.name in text else f"{text} ({desc.name})"


def _union_heights(groups: Sequence[np.ndarray]) -> np.ndarray:
    if not groups:
        return np.zeros(0)
    return np.unique(np.concatenate(groups))


# --------------------------------------------------------------------------------------
# ASC tagged-record .sdr
# --------------------------------------------------------------------------------------

# Rows the reader turns into variables, by tag.
_SDR_GATE_ROWS: dict[str, tuple[str, bool]] = {
    # tag: (variable name, raw?)
    "VCU": ("eastward_wind", False),
    "VCV": ("northward_wind", False),
    "VCW": ("upward_air_velocity", False),
    "VCL": ("wind_speed", False),
    "DCL": ("wind_from_direction", False),
    "VVU": ("eastward_wind_raw", True),
    "VVV": ("northward_wind_raw", True),
    "VVW": ("upward_air_velocity_raw", True),
    "V  ": ("wind_speed_raw", True),
    "D  ": ("wind_from_direction_raw", True),
}
_BEAMS = (1, 2, 3)
_SDR_BEAM_ROWS: dict[str, str] = {
    "VR": "radial_velocity_of_scatterers_away_from_instrument_raw",
    "VC": "radial_velocity_of_scatterers_away_from_instrument",
    "SN": "signal_to_noise_ratio",
    "P ": "echo_power",
    "R ": "echo_power_r",
}
_SDR_CODE_ROW = "ER"
_SDR_READ_TAGS = (
    {"H  "}
    | set(_SDR_GATE_ROWS)
    | {f"{p}{b}" for p in (*_SDR_BEAM_ROWS, _SDR_CODE_ROW) for b in _BEAMS}
)
_SDR_NOT_READ_TAGS = {"IH1", "IH2", "IH3", "S 1", "S 2", "S 3", "SD ", "DC ", "VCS", "DCS"}
_SPECTRAL_BINS = set("0123456789ABCDEFGHIJKLMNOPQRSTUV")

_SDR_HEAD = re.compile(r"^SDR (\d{12})(?: (UTC(?:[+-]\d{1,2}(?::?\d{2})?)?)(?= |$))?")
_SDR_KEY = re.compile(r" ([A-Z]{3})")

# Header keys: variable name, units, long name, index dimension (None: one value).
_SDR_HEADER_VARS: dict[str, tuple[str, str, str, str | None]] = {
    "AVE": ("averaging_period", "s", "averaging period of the record (header AVE)", None),
    "MIN": ("range_min_setting", "m", "minimum range setting (header MIN; meaning inferred)", None),
    "MAX": ("range_max_setting", "m", "maximum range setting (header MAX; meaning inferred)", None),
    "NOI": (
        "noise_gate_height_setting",
        "m",
        "height of the noise-sampling gates (header NOI; meaning inferred)",
        None,
    ),
    "STP": ("gate_spacing", "m", "range gate spacing (header STP)", None),
    "VOL": (
        "transmit_volume",
        "1",
        "transmit volume or gain per channel (header VOL; 4095 = 12-bit full scale; inferred)",
        "vol_channel",
    ),
    "XMT": (
        "transmit_frequency",
        "Hz",
        "transmit frequencies (header XMT; inferred)",
        "xmt_channel",
    ),
    "MIX": (
        "mixer_frequency",
        "Hz",
        "mixer or receive frequencies (header MIX; inferred)",
        "mix_channel",
    ),
    "SMP": (
        "sampling_parameter",
        "1",
        "sampling-rate parameters (header SMP; inferred)",
        "smp_index",
    ),
    "TMP": ("sdr_tmp", "1", "header TMP values (meaning unknown)", "tmp_index"),
    "FEC": ("sdr_fec", "1", "header FEC value (meaning unknown)", None),
    "DST": ("sdr_dst", "1", "header DST value (meaning unknown)", None),
    "XTL": ("sdr_xtl", "1", "header XTL value (meaning unknown)", None),
    "ACL": ("cleaning_threshold_acl", "1", "cleaning threshold ACL (meaning inferred)", None),
    "RCL": ("cleaning_threshold_rcl", "1", "cleaning threshold RCL (meaning inferred)", None),
    "SCL": (
        "snr_threshold",
        "1",
        "SNR threshold of the instrument's cleaning in dB (header SCL; no accepted value "
        "has SN below it)",
        None,
    ),
    "ICL": ("cleaning_threshold_icl", "1", "cleaning threshold ICL (meaning inferred)", None),
    "ECL": ("cleaning_threshold_ecl", "1", "cleaning threshold ECL (meaning inferred)", None),
    "NCL": ("cleaning_threshold_ncl", "1", "cleaning threshold NCL (meaning inferred)", None),
}
_SDR_BEAM_KEYS = ("AZI", "ZEN")


@dataclass
class _SdrHeader:
    """The parsed tail of an ``SDR`` header (everything after the zone token)."""

    values: dict[str, list[float]]
    svs: str | None
    unreadable: list[str]
    unknown: list[str]


def _parse_sdr_tail(tail: str) -> _SdrHeader:
    """Parse the ``KEY value...`` pairs of an SDR header (3-char keys, 6-char values).

    Parameters
    ----------
    tail : str
        The header after the time stamp and zone token, starting with ``" KEY"``.

    Returns
    -------
    _SdrHeader
    """
    parts = _SDR_KEY.split(tail)
    values: dict[str, list[float]] = {}
    svs = None
    unreadable: list[str] = []
    unknown: list[str] = []
    if parts[0].strip():
        unreadable.append("text before the first key")
    for key, text in zip(parts[1::2], parts[2::2], strict=True):
        if key == "SVS":
            svs = _printable(text.strip()) or None
            continue
        if key not in _SDR_HEADER_VARS and key not in _SDR_BEAM_KEYS:
            unknown.append(key)
            continue
        if len(text) % 6 == 0 and text:
            chunks = [text[i : i + 6] for i in range(0, len(text), 6)]
        else:
            chunks = text.split()
        parsed = [_number(c) if c.strip() else None for c in chunks]
        if not parsed or any(p is None for p in parsed):
            unreadable.append(key)
            continue
        values[key] = [float(p) for p in parsed if p is not None]
    return _SdrHeader(values, svs, unreadable, unknown)


_KIND_OTHER, _KIND_SDR, _KIND_READ, _KIND_NOT_READ, _KIND_SPECTRA, _KIND_BLANK = range(6)


def _tag_kind(tag: str) -> int:
    """What a 3-character line start is: header, row read, row skipped, other."""
    if tag == "SDR":
        return _KIND_SDR
    if tag in _SDR_READ_TAGS:
        return _KIND_READ
    if tag in _SDR_NOT_READ_TAGS:
        return _KIND_NOT_READ
    if len(tag) == 3 and tag[0] == "F" and tag[1] in _SPECTRAL_BINS and tag[2] in "123":
        return _KIND_SPECTRA
    if not tag.strip():
        return _KIND_BLANK
    return _KIND_OTHER


@dataclass
class _SdrIndex:
    """Where the records and their rows are in the file (0-based line indices)."""

    header_at: np.ndarray  # line of each SDR header, in file order
    rows: dict[str, tuple[np.ndarray, np.ndarray]]  # tag -> (record, line), file order
    skipped: Counter[str]  # rows deliberately not read, by kind


def _scan_sdr(lines: Sequence[str], report: ReadReport) -> _SdrIndex:
    """Classify every line by its tag and index the rows of each record.

    The work is vectorised: the tags are hashed once (``pandas.factorize``)
    and only the few distinct tags are classified in Python.

    Parameters
    ----------
    lines : sequence of str
    report : ReadReport
        Receives unrecognised lines and rows outside a record.

    Returns
    -------
    _SdrIndex
    """
    n = len(lines)
    codes, uniques = pd.factorize(np.array([line[:3] for line in lines], dtype=object))
    kinds = np.array([_tag_kind(str(t)) for t in uniques] + [_KIND_OTHER], dtype=np.int8)
    kind = kinds[codes] if n else np.zeros(0, dtype=np.int8)
    for i in np.flatnonzero(kind == _KIND_BLANK):
        if lines[i].strip():
            kind[i] = _KIND_OTHER
    header_at = np.flatnonzero(kind == _KIND_SDR)
    record = np.searchsorted(header_at, np.arange(n), side="right") - 1
    is_row = (kind == _KIND_READ) | (kind == _KIND_NOT_READ) | (kind == _KIND_SPECTRA)
    _drop_lines(report, "row before the first SDR header", is_row & (record < 0))
    _drop_lines(report, "unrecognised line", kind == _KIND_OTHER)
    inside = record >= 0
    skipped: Counter[str] = Counter()
    skipped["spectra"] = int(np.sum(inside & (kind == _KIND_SPECTRA)))
    skipped["blank"] = int(np.sum(kind == _KIND_BLANK))
    rows: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for want, store in ((_KIND_NOT_READ, False), (_KIND_READ, True)):
        at = np.flatnonzero(inside & (kind == want))
        order = np.argsort(codes[at], kind="stable")
        at = at[order]
        split = np.flatnonzero(np.diff(codes[at])) + 1
        for chunk in np.split(at, split) if at.size else []:
            tag = str(uniques[codes[chunk[0]]])
            if store:
                rows[tag] = (record[chunk], chunk)
            else:
                skipped[tag] = int(chunk.size)
    return _SdrIndex(header_at=header_at, rows=rows, skipped=+skipped)


def _drop_lines(report: ReadReport, reason: str, mask: np.ndarray) -> None:
    at = np.flatnonzero(mask)
    if at.size:
        report.drop(reason, int(at[0]) + 1, count=int(at.size))


@dataclass
class _SdrLayout:
    """Kept records, their times and their gate layout."""

    record: np.ndarray  # per kept record: its record number in the file
    position: np.ndarray  # per record in the file: kept index, or -1
    header_line: np.ndarray  # per kept record: 1-based line of its SDR header
    local: np.ndarray  # datetime64[s]
    offset: np.ndarray  # hours, local = UTC + offset
    headers: list[_SdrHeader]
    group: np.ndarray  # per kept record: index into heights
    heights: list[np.ndarray]  # per group: measurement gate heights
    n_full: list[int]  # per group: fields of the H row
    noise: list[np.ndarray]  # per group: noise gate heights

    @property
    def n_records(self) -> int:
        """Number of kept records."""
        return int(self.record.size)


@dataclass
class _HeightLayouts:
    """The distinct gate layouts (H rows) met so far."""

    index: dict[tuple[float, ...], int] = field(default_factory=dict)
    heights: list[np.ndarray] = field(default_factory=list)
    n_full: list[int] = field(default_factory=list)
    noise: list[np.ndarray] = field(default_factory=list)
    cache: dict[tuple[str, float, float], int | str] = field(default_factory=dict)

    def lookup(self, h_line: str, noi: float, mx: float) -> int | str:
        """Layout index of an H row (parsed once per distinct row), or a drop reason."""
        key = (h_line, noi, mx)
        if key not in self.cache:
            self.cache[key] = self._parse(h_line, noi, mx)
        return self.cache[key]

    def _parse(self, h_line: str, noi: float, mx: float) -> int | str:
        """Parse an H row; the gates at or above NOI (or above MAX) are noise gates."""
        text = h_line.rstrip()
        if (len(text) - 3) % 6 != 0 or len(text) <= 3:
            return "H row with a wrong width (not 3 + 6 n characters)"
        n = (len(text) - 3) // 6
        chars = np.frombuffer(text[3:].encode("latin-1"), dtype=np.uint8).reshape(n, 6)
        values, bad = _parse_float_fields(chars)
        if bad.any() or np.isnan(values).any():
            return "H row with a blank or unreadable height"
        if n > 1 and not np.all(np.diff(values) > 0):
            return "H row with heights not increasing"
        if np.isfinite(noi):
            n_meas = int(np.sum(values < noi))
        elif np.isfinite(mx):
            n_meas = int(np.sum(values <= mx))
        else:
            n_meas = n
        if n_meas == 0:
            return "H row without measurement gates below NOI/MAX"
        key = (float(n_meas), *values.tolist())
        if key not in self.index:
            self.index[key] = len(self.heights)
            self.heights.append(values[:n_meas])
            self.noise.append(values[n_meas:])
            self.n_full.append(n)
        return self.index[key]


def _sdr_stamp(stamp: str) -> np.datetime64 | None:
    """``YYMMDDhhmmss`` (2-digit year -> 20yy) as ``datetime64[s]``, None if invalid."""
    try:
        when = _dt.datetime(
            2000 + int(stamp[0:2]),
            int(stamp[2:4]),
            int(stamp[4:6]),
            int(stamp[6:8]),
            int(stamp[8:10]),
            int(stamp[10:12]),
        )
    except ValueError:
        return None
    return np.datetime64(when, "s")


def _sdr_layout(
    index: _SdrIndex,
    lines: Sequence[str],
    option_offset: float | None,
    desc_offset: float | None,
    report: ReadReport,
) -> tuple[_SdrLayout, Counter[str]]:
    """Check each record's header and H row; keep the usable records.

    Returns
    -------
    layout : _SdrLayout
    zones : collections.Counter
        Zone tokens seen in the kept records' headers.
    """
    n_rec = index.header_at.size
    h_rows: dict[int, list[int]] = {}
    if "H  " in index.rows:
        for r, li in zip(*index.rows["H  "], strict=True):
            h_rows.setdefault(int(r), []).append(int(li))
    n_data = np.zeros(n_rec, dtype=np.int64)
    for tag, (rec, _) in index.rows.items():
        if tag != "H  ":
            n_data += np.bincount(rec, minlength=n_rec)
    kept, local, offsets, headers, groups = [], [], [], [], []
    zones: Counter[str] = Counter()
    tails: dict[str, _SdrHeader] = {}
    layouts = _HeightLayouts()
    for r in range(n_rec):
        line_no = int(index.header_at[r]) + 1
        header_line = lines[index.header_at[r]]
        m = _SDR_HEAD.match(header_line)
        if m is None:
            report.drop("record with an unreadable SDR header line", line_no)
            continue
        when = _sdr_stamp(m.group(1))
        if when is None:
            report.drop("record with an invalid SDR time stamp", line_no)
            continue
        zone = parse_utc_token(m.group(2)) if m.group(2) else None
        offset = next((o for o in (option_offset, zone, desc_offset) if o is not None), None)
        if offset is None:
            report.drop(_NO_ZONE, line_no)
            continue
        tail = header_line[m.end() :]
        if tail not in tails:
            tails[tail] = _parse_sdr_tail(tail)
        header = tails[tail]
        group = _sdr_record_heights(h_rows.get(r, []), header, lines, layouts, index, r, report)
        if group is None:
            if r not in h_rows:
                report.drop("record without an H (heights) row", line_no)
            continue
        if n_data[r] == 0:
            report.drop("record without data rows", line_no)
            continue
        kept.append(r)
        local.append(when)
        offsets.append(offset)
        headers.append(header)
        groups.append(group)
        if m.group(2):
            zones[m.group(2)] += 1
    record = np.array(kept, dtype=np.int64)
    position = np.full(n_rec, -1, dtype=np.int64)
    position[record] = np.arange(record.size)
    layout = _SdrLayout(
        record=record,
        position=position,
        header_line=index.header_at[record] + 1,
        local=np.array(local, dtype="datetime64[s]"),
        offset=np.array(offsets, dtype=np.float64),
        headers=headers,
        group=np.array(groups, dtype=np.int64),
        heights=layouts.heights,
        n_full=layouts.n_full,
        noise=layouts.noise,
    )
    return layout, zones


_NO_ZONE = "record without a UTC±hh zone token (give utc_offset)"


def _sdr_record_heights(
    candidates: Sequence[int],
    header: _SdrHeader,
    lines: Sequence[str],
    layouts: _HeightLayouts,
    index: _SdrIndex,
    record: int,
    report: ReadReport,
) -> int | None:
    """The gate layout of one record from its first valid H row (others reported)."""
    noi = header.values.get("NOI", [np.nan])[0]
    mx = header.values.get("MAX", [np.nan])[0]
    group = None
    for li in candidates:
        got = layouts.lookup(lines[li], noi, mx)
        if isinstance(got, str):
            report.drop(got, li + 1)
        elif group is None:
            group = got
        else:
            report.drop("repeated row tag in a record (first kept)", li + 1)
    return group


def _sdr_row_values(
    tag: str,
    layout: _SdrLayout,
    index: _SdrIndex,
    lines: Sequence[str],
    lengths: np.ndarray,
    grid: np.ndarray,
    strict: bool,
    report: ReadReport,
    codes: bool = False,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, int] | None:
    """Parse one tag's rows of all kept records onto the common height grid.

    Parameters
    ----------
    tag : str
        The 3-character row tag.
    layout : _SdrLayout
    index : _SdrIndex
    lines : sequence of str
    lengths : numpy.ndarray
        Length of every line.
    grid : numpy.ndarray
        The common height grid (m).
    strict : bool
        True when the file keeps trailing blanks (full-width rows): a row must
        then hold exactly the measurement gates or all H-row gates. Otherwise a
        row may stop early (missing trailing fields are blank).
    report : ReadReport
        Receives dropped rows.
    codes : bool
        Parse digit strings (ER rows) instead of numbers.

    Returns
    -------
    tuple or None
        ``(values, strings, present, noise_values)``: values ``(time, height)``
        (float, or int32 codes with -1 where blank), strings (codes only), a
        per-record mask of rows read, and the number of non-blank values at
        noise gates. None when no kept record holds a readable row.
    """
    if tag not in index.rows:
        return None
    rec, at = index.rows[tag]
    pos = layout.position[rec]
    sel = pos >= 0
    pos, at = pos[sel], at[sel]
    if not at.size:
        return None
    group = layout.group[pos]
    n_meas = np.array([h.size for h in layout.heights])[group]
    n_all = np.array(layout.n_full)[group]
    if strict:
        width = lengths[at]
        ok = (width == 3 + 6 * n_meas) | (width == 3 + 6 * n_all)
    else:
        width = np.array([len(lines[i].rstrip()) for i in at], dtype=np.int64)
        ok = ((width - 3) % 6 == 0) & (width >= 3) & (width <= 3 + 6 * n_all)
    _drop_lines_at(report, "row with a wrong width (not the gates of the H row)", at[~ok])
    pos, at, group = pos[ok], at[ok], group[ok]
    first = np.unique(pos, return_index=True)[1]
    repeated = np.ones(pos.size, dtype=bool)
    repeated[first] = False
    _drop_lines_at(report, "repeated row tag in a record (first kept)", at[repeated])
    pos, at, group = pos[first], at[first], group[first]
    n_time, n_h = layout.n_records, grid.size
    if codes:
        values = np.full((n_time, n_h), -1, dtype=np.int32)
        strings: np.ndarray | None = np.full((n_time, n_h), "", dtype="<U6")
    else:
        values = np.full((n_time, n_h), np.nan)
        strings = None
    present = np.zeros(n_time, dtype=bool)
    noise_values = 0
    for g in np.unique(group):
        members = group == g
        rows, row_at = pos[members], at[members]
        n_g, n_meas_g = layout.n_full[g], layout.heights[g].size
        chars = _rows_to_chars([lines[i] for i in row_at], 3 + 6 * n_g)
        chars = chars[:, 3:].reshape(rows.size, n_g, 6)
        parsed, bad = (_parse_code_fields if codes else _parse_float_fields)(chars)
        row_bad = bad.any(axis=1)
        _drop_lines_at(report, "row with an unreadable value", row_at[row_bad])
        rows, block = rows[~row_bad], parsed[~row_bad]
        if not rows.size:
            continue
        cols = np.searchsorted(grid, layout.heights[g])
        meas = block[:, :n_meas_g]
        if codes:
            assert strings is not None
            strings[np.ix_(rows, cols)] = meas
            ints = np.full(meas.shape, -1, dtype=np.int32)
            nonblank = meas != ""
            ints[nonblank] = meas[nonblank].astype(np.int64).astype(np.int32)
            values[np.ix_(rows, cols)] = ints
            noise_values += int(np.sum(block[:, n_meas_g:] != ""))
        else:
            values[np.ix_(rows, cols)] = meas
            noise_values += int(np.sum(np.isfinite(block[:, n_meas_g:])))
        present[rows] = True
    if not present.any():
        return None
    return values, strings, present, noise_values


def _drop_lines_at(report: ReadReport, reason: str, at: np.ndarray) -> None:
    if at.size:
        report.drop(reason, int(at.min()) + 1, count=int(at.size))


def _file_is_full_width(index: _SdrIndex, lines: Sequence[str]) -> bool:
    """True when data rows keep their trailing blanks (fixed-width writer)."""
    for tag, (_, at) in index.rows.items():
        if tag != "H  " and any(lines[i].endswith(" ") for i in at[:200]):
            return True
    return False


def _header_array(headers: Sequence[_SdrHeader], key: str) -> np.ndarray:
    """Header values of ``key`` per record, ``(time, n)`` padded with NaN."""
    rows = [h.values.get(key, []) for h in headers]
    width = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


def read_asc_sdr(
    path: str | os.PathLike[str],
    *,
    descriptor: InstrumentDescriptor | str | os.PathLike[str] | None = None,
    **options: Any,
) -> xr.Dataset:
    """Read an ASC tagged-record ``.sdr`` SoDAR file.

    Parameters
    ----------
    path : path-like
        The ``.sdr`` file.
    descriptor : InstrumentDescriptor or str or path-like, optional
        Instrument descriptor (e.g. ``"asc-4000i-lr-sodar"``). Used:
        ``reader.utc_offset_h`` (hours; only for records whose header has no
        ``UTC±hh`` token), ``reader.include_raw`` and ``qc.snr_min_db`` (dB;
        replaces the header's ``SCL`` as the SNR threshold).
    **options
        ``utc_offset`` : float or str
            Hours, local = UTC + offset. When given it overrides the file's
            ``UTC±hh`` token (recorded in ``history``).
        ``include_raw`` : bool, default True
            Keep the raw (unfiltered) u, v, w, speed, direction and radial
            velocities.

    Returns
    -------
    xarray.Dataset
        On ``(time, height)`` and ``(beam, time, height)``: cleaned
        ``eastward_wind``, ``northward_wind``, ``upward_air_velocity``,
        ``wind_speed`` (m s-1), ``wind_from_direction`` (degree) with
        ``qc_*`` flags; their ``*_raw`` counterparts; radial velocities
        (m s-1, positive away from the antenna), ``signal_to_noise_ratio``
        (dB), ``error_code`` / ``error_code_text``, ``echo_power``,
        ``echo_power_r``; header settings on ``time``.

    Raises
    ------
    windval.errors.WindvalError
        ``FormatError`` when the file cannot be read, ``DataError`` when no
        record is usable or no time zone is known, ``ConfigError`` for bad
        options.
    """
    check_options(options, _SDR_OPTIONS, SDR_FORMAT)
    desc = _load(descriptor)
    dreader = _descriptor_reader(desc, _SDR_DESC_READER)
    include_raw = _flag_option(
        options.get("include_raw", dreader.get("include_raw", True)), "include_raw"
    )
    option_offset = None
    if options.get("utc_offset") is not None:
        option_offset = resolve_utc_offset(
            options["utc_offset"], None, path, required=True, what="SDR time stamps"
        )
    desc_offset = resolve_utc_offset(None, dreader, path, required=False, what="SDR time stamps")
    snr_min = _qc_number(desc, "snr_min_db")

    report = ReadReport(path=os.fspath(path), format=SDR_FORMAT)
    lines = text_lines(read_bytes(path))
    index = _scan_sdr(lines, report)
    layout, zones = _sdr_layout(index, lines, option_offset, desc_offset, report)
    if not layout.n_records:
        if report.dropped.get(_NO_ZONE) and report.records_dropped == report.dropped[_NO_ZONE]:
            resolve_utc_offset(None, None, path, required=True, what="the SDR headers")
        raise nothing_left(path, report, "ASC .sdr records")
    ds = _build_sdr(layout, index, lines, include_raw, snr_min, report)
    if ds is None:
        raise nothing_left(path, report, "ASC .sdr records with readable rows")
    _sdr_notes(layout, index.skipped, report, desc)
    ds = _finish_sdr(ds, layout, zones, option_offset, path, desc, report)
    return ds


def _build_sdr(
    layout: _SdrLayout,
    index: _SdrIndex,
    lines: Sequence[str],
    include_raw: bool,
    snr_min: float | None,
    report: ReadReport,
) -> xr.Dataset | None:
    """Parse the rows of the kept records and assemble the dataset (unsorted)."""
    grid = _union_heights(layout.heights)
    strict = _file_is_full_width(index, lines)
    lengths = np.fromiter(map(len, lines), dtype=np.int64, count=len(lines))
    n_time = layout.n_records
    data: dict[str, np.ndarray] = {}
    have: dict[str, np.ndarray] = {}  # variable -> rows read, (time,) or (beam, time)
    have_tag: dict[str, np.ndarray] = {}
    noise_values: Counter[str] = Counter()

    def take(tag: str, codes: bool = False) -> tuple[np.ndarray, np.ndarray | None] | None:
        got = _sdr_row_values(tag, layout, index, lines, lengths, grid, strict, report, codes=codes)
        if got is None:
            return None
        values, strings, rows, n_noise = got
        have_tag[tag.strip()] = rows
        if n_noise:
            noise_values[tag.strip()] += n_noise
        return values, strings

    for tag, (name, _raw) in _SDR_GATE_ROWS.items():
        got = take(tag)
        if got is not None:
            data[name] = got[0]
            if name.startswith("wind_from_direction"):
                data[name] = from_direction(got[0], report, f"row {tag.strip()}")
            have[name] = have_tag[tag.strip()]
    beam_data: dict[str, np.ndarray] = {}
    for prefix, name in _SDR_BEAM_ROWS.items():
        per_beam = [take(f"{prefix}{b}") for b in _BEAMS]
        if all(p is None for p in per_beam):
            continue
        stack = np.full((len(_BEAMS), n_time, grid.size), np.nan)
        rows = np.zeros((len(_BEAMS), n_time), dtype=bool)
        for k, p in enumerate(per_beam):
            if p is not None:
                stack[k] = p[0]
                rows[k] = have_tag[f"{prefix}{_BEAMS[k]}".strip()]
        beam_data[name] = stack
        have[name] = rows
    codes = [take(f"{_SDR_CODE_ROW}{b}", codes=True) for b in _BEAMS]
    present = np.zeros(n_time, dtype=bool)
    for rows in have_tag.values():
        present |= rows
    if not present.any():
        return None
    keep = np.flatnonzero(present)
    for k in np.flatnonzero(~present):
        report.drop("record without readable data rows", int(layout.header_line[k]))
    missing = {t: int((~rows & present).sum()) for t, rows in have_tag.items()}
    missing = {t: n for t, n in missing.items() if n}
    if missing:
        report.notes.append(
            "rows missing or dropped in some records (values NaN, QC bit row_missing): "
            + ", ".join(f"{t} x{n}" for t, n in sorted(missing.items()))
        )
    if noise_values:
        report.notes.append(
            "non-blank values at the noise gates of rows "
            + ", ".join(f"{t} ({n})" for t, n in sorted(noise_values.items()))
            + " are not kept"
        )
    ds = _sdr_dataset(layout, grid, data, beam_data, codes, include_raw)
    _sdr_qc(ds, data, beam_data, have, layout, snr_min, report)
    if keep.size < n_time:
        ds = ds.isel(time=keep)
    report.records_flagged = _flagged_records(ds)
    return ds


def _sdr_dataset(
    layout: _SdrLayout,
    grid: np.ndarray,
    data: Mapping[str, np.ndarray],
    beam_data: Mapping[str, np.ndarray],
    codes: Sequence[tuple[np.ndarray, np.ndarray | None] | None],
    include_raw: bool,
) -> xr.Dataset:
    """Assemble the variables (CF attributes, coordinates, header settings)."""
    times = _to_utc(layout.local, layout.offset)
    ave = _constant(_header_array(layout.headers, "AVE")[:, :1].ravel()) if layout.headers else None
    cell = _interval_text(ave)
    th = ("time", "height")
    thb = ("beam", "time", "height")
    variables: dict[str, xr.Variable] = {}
    for name, values in data.items():
        is_raw = name.endswith("_raw")
        if is_raw and not include_raw:
            continue
        variables[name] = xr.Variable(th, values, attrs=_sdr_gate_attrs(name, cell))
    for name, values in beam_data.items():
        if name.endswith("_raw") and not include_raw:
            continue
        if name.startswith("radial_velocity"):
            values = -values  # file: positive toward the antenna
        variables[name] = xr.Variable(thb, values, attrs=_sdr_beam_attrs(name, cell))
    if any(c is not None for c in codes):
        ints = np.full((len(_BEAMS), layout.n_records, grid.size), -1, dtype=np.int32)
        text = np.full(ints.shape, "", dtype="<U6")
        for k, c in enumerate(codes):
            if c is not None:
                ints[k] = c[0]
                text[k] = c[1]
        text = text.astype(f"<U{max(1, int(np.char.str_len(text).max()))}")
        variables["error_code_text"] = xr.Variable(
            thb,
            text,
            attrs={
                "long_name": "per-beam error or test code as written in the file (ER rows)",
                "comment": "digit string as in the file, leading zeros kept (e.g. 04024); "
                "empty where blank; digit meanings are not documented",
            },
        )
        variables["error_code"] = xr.Variable(
            thb,
            ints,
            attrs={
                "long_name": "per-beam error or test code (ER rows) read as a decimal integer",
                "units": "1",
                "valid_min": np.int32(0),
                "comment": "-1 where the field is blank; see error_code_text for the digits",
            },
        )
    variables.update(_sdr_header_variables(layout))
    coords = {
        "time": schema.time_coord(
            times,
            comment=(
                "SDR header time stamp converted to UTC; whether it marks the start or "
                "the end of the averaging period (AVE) is not documented"
            ),
        ),
        "height": schema.height_coord(
            grid, comment="range gate heights from the H row (measurement gates only)"
        ),
        "beam": xr.Variable(
            "beam",
            np.array(_BEAMS, dtype=np.int32),
            attrs={"long_name": "SoDAR beam number, as in the row tags VR1..VR3"},
        ),
    }
    if any("beam" in v.dims for v in variables.values()):
        coords.update(_sdr_beam_coords(layout))
    else:
        del coords["beam"]
    return xr.Dataset(variables, coords=coords)


def _sdr_gate_attrs(name: str, cell: str) -> dict[str, str]:
    base = name.removesuffix("_raw")
    tag = {v[0]: k.strip() for k, v in _SDR_GATE_ROWS.items()}[name]
    if name == base:
        attrs = schema.cf_attrs(base)
        attrs["comment"] = (
            f"cleaned value (row {tag}); blank in the file (rejected by the instrument) -> NaN"
        )
    else:
        attrs = schema.cf_attrs(base)
        attrs["long_name"] = "raw (unfiltered) " + attrs["long_name"]
        attrs["comment"] = (
            f"row {tag}, before the instrument's cleaning; upper gates often hold noise"
        )
    attrs["cell_methods"] = cell
    return attrs


def _sdr_beam_attrs(name: str, cell: str) -> dict[str, str]:
    if name.startswith("radial_velocity"):
        raw = name.endswith("_raw")
        tag = "VR1..VR3" if raw else "VC1..VC3"
        return {
            "standard_name": "radial_velocity_of_scatterers_away_from_instrument",
            "units": "m s-1",
            "long_name": ("raw (unfiltered) " if raw else "cleaned ")
            + "radial velocity along the beam, positive away from the antenna",
            "comment": f"rows {tag} are positive toward the antenna (VVW = -VR3); stored with "
            "the sign flipped so that positive is away from the instrument"
            + ("" if raw else "; blank (rejected) -> NaN"),
            "cell_methods": cell,
        }
    if name == "signal_to_noise_ratio":
        return {
            "units": "1",
            "long_name": "signal-to-noise ratio per beam and gate in dB (rows SN1..SN3)",
            "comment": "decibels (10 log10 of the power ratio); units are 1 because UDUNITS "
            "has no dB",
            "cell_methods": cell,
        }
    tag = "P" if name == "echo_power" else "R"
    meaning = (
        "signal power per gate and beam (dB-like integers; never-valid gates can hold "
        "large negative values)"
        if tag == "P"
        else "second power or echo measure per gate and beam (meaning unknown; P - R falls "
        "with height)"
    )
    return {
        "units": "1",
        "long_name": f"{meaning} (rows {tag} 1..{tag} 3)",
        "cell_methods": cell,
    }


def _sdr_beam_coords(layout: _SdrLayout) -> dict[str, xr.Variable]:
    coords = {}
    for key, name, long_name in (
        ("AZI", "beam_azimuth", "azimuth of the beam axis, clockwise from north (header AZI)"),
        ("ZEN", "beam_zenith", "zenith angle of the beam axis (header ZEN)"),
    ):
        arr = _header_array(layout.headers, key)
        full = np.full((arr.shape[0], len(_BEAMS)), np.nan)
        width = min(arr.shape[1], len(_BEAMS))
        full[:, :width] = arr[:, :width]
        attrs = {"units": "degree", "long_name": long_name}
        if arr.shape[1] > len(_BEAMS):
            extra = " ".join(f"{v:g}" for v in arr[0, len(_BEAMS) :] if np.isfinite(v))
            attrs["comment"] = (
                f"the header lists {arr.shape[1]} beams; beams 4 and up ({extra}) do not "
                "appear in the data rows"
            )
        same = np.all((full == full[:1]) | (np.isnan(full) & np.isnan(full[:1])), axis=0).all()
        if same:
            coords[name] = xr.Variable("beam", full[0], attrs=attrs)
        else:
            varies = (
                "changes between records (a phased array's beam tilt depends on the speed of sound)"
            )
            attrs["comment"] = attrs["comment"] + "; " + varies if "comment" in attrs else varies
            coords[name] = xr.Variable(("beam", "time"), full.T, attrs=attrs)
    return coords


def _sdr_header_variables(layout: _SdrLayout) -> dict[str, xr.Variable]:
    out: dict[str, xr.Variable] = {}
    for key, (name, units, long_name, dim) in _SDR_HEADER_VARS.items():
        arr = _header_array(layout.headers, key)
        if arr.shape[1] == 0:
            continue
        attrs = {"units": units, "long_name": long_name}
        if key == "XMT":
            attrs["standard_name"] = "sound_frequency"
        if dim is None:
            out[name] = xr.Variable("time", arr[:, 0], attrs=attrs)
        else:
            out[name] = xr.Variable((dim, "time"), arr.T, attrs=attrs)
    return out


_PRIMARY_WINDS = (
    "eastward_wind",
    "northward_wind",
    "wind_speed",
    "wind_from_direction",
    "upward_air_velocity",
)


def _sdr_threshold(layout: _SdrLayout, snr_min: float | None) -> tuple[np.ndarray, str]:
    """SNR threshold per record (dB) and where it comes from."""
    n_time = layout.n_records
    if snr_min is not None:
        return np.full(n_time, snr_min), f"the descriptor's qc.snr_min_db ({snr_min:g} dB)"
    scl = _header_array(layout.headers, "SCL")
    threshold = scl[:, 0] if scl.shape[1] else np.full(n_time, np.nan)
    value = _constant(threshold)
    source = f"the header SCL ({value:g} dB)" if value is not None else "the header SCL per record"
    return threshold, source


def _tilted_beams(layout: _SdrLayout) -> np.ndarray:
    """``(beam, time)`` True for tilted beams (ZEN > 0; beams 1, 2 when ZEN is absent)."""
    zen = _header_array(layout.headers, "ZEN")
    zen3 = np.full((layout.n_records, len(_BEAMS)), np.nan)
    zen3[:, : min(zen.shape[1], len(_BEAMS))] = zen[:, : len(_BEAMS)]
    return np.where(np.isnan(zen3), np.array([True, True, False]), zen3 > 0).T


def _sdr_qc(
    ds: xr.Dataset,
    data: Mapping[str, np.ndarray],
    beam_data: Mapping[str, np.ndarray],
    have: Mapping[str, np.ndarray],
    layout: _SdrLayout,
    snr_min: float | None,
    report: ReadReport,
) -> None:
    """Add the QC bits of the cleaned winds and radial velocities.

    ``rejected_by_instrument``: cleaned value blank while the raw value exists;
    ``snr_below_threshold``: SN of a beam used below the threshold (tilted
    beams for horizontal wind, vertical beam for w); ``row_missing``: the
    record's row was absent or dropped as damaged.
    """
    threshold, source = _sdr_threshold(layout, snr_min)
    snr = beam_data.get("signal_to_noise_ratio")
    low_h = low_v = low_b = None
    if snr is None:
        report.notes.append("no SN rows: the SNR test was not run")
    elif np.isnan(threshold).all():
        report.notes.append("no SCL in the headers and no qc.snr_min_db: the SNR test was not run")
    else:
        below = snr < threshold[None, :, None]  # (beam, time, height); NaN -> False
        tilt = _tilted_beams(layout)[:, :, None]
        low_h = np.any(below & tilt, axis=0)
        low_v = np.any(below & ~tilt, axis=0)
        low_b = below
        report.notes.append(f"SNR threshold from {source}")
    rej_desc = "the instrument's cleaning left the value blank while the raw value exists"
    miss_desc = "the record's row was missing or dropped as damaged (value NaN)"
    snr_text = "SNR (SN, dB) of {} below the threshold from " + source
    raws = {name: name + "_raw" for name in _PRIMARY_WINDS}
    cleaned = "radial_velocity_of_scatterers_away_from_instrument"
    raws[cleaned] = cleaned + "_raw"
    lows = {name: low_h for name in _PRIMARY_WINDS}
    lows["upward_air_velocity"] = low_v
    lows[cleaned] = low_b
    beams = {name: "a tilted beam" for name in _PRIMARY_WINDS}
    beams["upward_air_velocity"] = "the vertical beam"
    beams[cleaned] = "this beam"
    for name, raw in raws.items():
        if name not in ds:
            continue
        values = beam_data[name] if name == cleaned else data[name]
        raw_values = beam_data.get(raw) if name == cleaned else data.get(raw)
        rows = have[name][..., None]
        tests: dict[str, tuple[np.ndarray, str]] = {}
        if raw_values is not None:
            tests["rejected_by_instrument"] = (
                rows & np.isnan(values) & np.isfinite(raw_values),
                rej_desc,
            )
        if lows[name] is not None:
            tests["snr_below_threshold"] = (lows[name], snr_text.format(beams[name]))
        if not rows.all():
            tests["row_missing"] = (np.broadcast_to(~rows, values.shape), miss_desc)
        if tests:
            schema.add_qc(ds, name, tests)
    if not any(raw in data for raw in raws.values()):
        report.notes.append("no raw rows: the rejected_by_instrument test was not run")


def _flagged_records(ds: xr.Dataset) -> int:
    """Number of times with any QC bit set on a primary wind variable."""
    flagged = np.zeros(ds.sizes["time"], dtype=bool)
    for name in _PRIMARY_WINDS:
        qc = f"qc_{name}"
        if qc in ds:
            flagged |= (ds[qc].values != 0).any(axis=1)
    return int(flagged.sum())


def _sdr_notes(
    layout: _SdrLayout,
    skipped: Counter[str],
    report: ReadReport,
    desc: InstrumentDescriptor | None,
) -> None:
    if skipped.get("spectra"):
        report.notes.append(f"Doppler spectra rows (F01..FV3) not read: {skipped['spectra']} rows")
    other = {k: v for k, v in skipped.items() if k not in ("spectra", "blank")}
    if other:
        report.notes.append(
            "rows not read (meaning unknown): "
            + ", ".join(f"{k.strip()} x{v}" for k, v in sorted(other.items()))
        )
    if skipped.get("blank"):
        report.notes.append(f"{skipped['blank']} blank lines ignored")
    noise = sorted({float(h) for g in layout.noise for h in g})
    if noise:
        report.notes.append(
            "noise-sampling gates of the H row ("
            + ", ".join(f"{h:g}" for h in noise)
            + " m) are not on the height axis"
        )
    if len(layout.heights) > 1:
        report.notes.append(
            "the gate heights change between records; height is their union (NaN where a "
            "record has no such gate)"
        )
    unknown = sorted({k for h in layout.headers for k in h.unknown})
    if unknown:
        report.notes.append("unknown header keys ignored: " + ", ".join(unknown))
    unreadable = sorted({k for h in layout.headers for k in h.unreadable})
    if unreadable:
        report.notes.append("unreadable header values ignored: " + ", ".join(unreadable))
    if desc is not None:
        _compare_spec(desc, "gate_spacing_m", _header_array(layout.headers, "STP"), "STP", report)
        _compare_spec(desc, "averaging_s", _header_array(layout.headers, "AVE"), "AVE", report)


def _compare_spec(
    desc: InstrumentDescriptor, key: str, arr: np.ndarray, hkey: str, report: ReadReport
) -> None:
    spec = desc.specifications.get(key)
    if not isinstance(spec, int | float) or arr.shape[1] == 0:
        return
    seen = sorted({float(v) for v in arr[:, 0] if np.isfinite(v)})
    if seen and seen != [float(spec)]:
        report.notes.append(
            f"descriptor {desc.id} gives {key} {spec:g}; the file's {hkey} is "
            + ", ".join(f"{v:g}" for v in seen)
        )


def _finish_sdr(
    ds: xr.Dataset,
    layout: _SdrLayout,
    zones: Counter[str],
    option_offset: float | None,
    path: str | os.PathLike[str],
    desc: InstrumentDescriptor | None,
    report: ReadReport,
) -> xr.Dataset:
    name = Path(path).name
    zone_text = ", ".join(sorted(zones)) or "none"
    if option_offset is not None:
        how = (
            f"utc_offset {option_offset:g} h ({_offset_text(option_offset)}) given by the user, "
            f"overriding the file's zone token(s) {zone_text}"
        )
    elif zones:
        how = f"the file's zone token(s) {zone_text}"
    else:
        how = "the descriptor's reader.utc_offset_h"
    svs = sorted({h.svs for h in layout.headers if h.svs})
    svs_text = ", ".join(svs) or "unknown"
    instrument = _instrument_text(desc, "ASC SoDAR")
    ds = sort_and_dedupe_time(ds, report)
    report.records_read = int(ds.sizes["time"])
    report.records_flagged = _flagged_records(ds)
    ds.attrs = schema.global_attrs(
        title=f"{instrument} wind profiles from {name}",
        source=f"{instrument}, tagged-record .sdr written by SodarView SVS {svs_text}",
        raw_files=[name],
        history=(
            f"read {name} as {SDR_FORMAT} with windval.io.asc_sodar; SDR time stamps "
            f"converted to UTC using {how}"
        ),
        featureType="timeSeriesProfile",
        instrument=desc.id if desc else "asc-sodar",
        comment=(
            "vendor attribution to ASC is inferred (SDR tag, SodarView version); raw and "
            "cleaned values are both kept, the cleaned ones are the primary variables"
        ),
    )
    report.apply(ds)
    return ds


# --------------------------------------------------------------------------------------
# ASC MiniSoDAR real-time record
# --------------------------------------------------------------------------------------

_MINI_PERIOD = re.compile(
    r"^\s*(?:(?P<station>\S+)\s+)?"
    r"(?P<d0>\d{2}/\d{2}/\d{4})\s+(?P<t0>\d{2}:\d{2}:\d{2})\s+TO\s+"
    r"(?P<d1>\d{2}/\d{2}/\d{4})\s+(?P<t1>\d{2}:\d{2}:\d{2})(?P<rest>.*)$"
)
_MINI_CONFIG: dict[str, re.Pattern[str]] = {
    "components": re.compile(r"(\d+)\s+COMPONENT"),
    "n_heights": re.compile(r"(\d+)\s*HTS"),
    "zenith": re.compile(r"ZENITH\s+(\d+(?:\.\d+)?)-(\d+(?:\.\d+)?)"),
    "ara": re.compile(r"ARA\s+(-?\d+(?:\.\d+)?)"),
    "sepang": re.compile(r"SEPANG\s+(-?\d+(?:\.\d+)?)"),
    "mxht": re.compile(r"MXHT\s+(-?\d+(?:\.\d+)?)"),
    "unoise": re.compile(r"UNOISE\s+(-?\d+(?:\.\d+)?)"),
    "vnoise": re.compile(r"VNOISE\s+(-?\d+(?:\.\d+)?)"),
    "wnoise": re.compile(r"WNOISE\s+(-?\d+(?:\.\d+)?)"),
    "battv": re.compile(r"BATTV:\s*(-?\d+(?:\.\d+)?)"),
    "tempc": re.compile(r"TEMPC:\s*(-?\d+(?:\.\d+)?)"),
    "antenna": re.compile(r"ANTENNA STATUS:\s*(\S+)"),
    "ac": re.compile(r"AC STATUS:\s*(\S+)"),
}

# Column name -> (variable, units, long name, standard name or "").
_MINI_COLUMNS: dict[str, tuple[str, str, str, str]] = {
    "SPD": ("wind_speed", "m s-1", "horizontal wind speed", "wind_speed"),
    "DIR": ("wind_from_direction", "degree", "", "wind_from_direction"),
    "W": ("upward_air_velocity", "m s-1", "", "upward_air_velocity"),
    "SDW": ("sigma_w", "m s-1", "standard deviation of the vertical wind (SDW)", ""),
    "IW": ("intensity_w", "mV", "signal return intensity of the vertical beam (IW)", ""),
    "GSPD": ("wind_speed_of_gust", "m s-1", "gust speed (GSPD)", "wind_speed_of_gust"),
    "GDIR": (
        "wind_gust_from_direction",
        "degree",
        "direction the gust comes from (GDIR)",
        "wind_gust_from_direction",
    ),
    "U": (
        "u_antenna",
        "m s-1",
        "wind component along the antenna U axis (not eastward; rotated by ARA)",
        "",
    ),
    "SDU": ("sigma_u_antenna", "m s-1", "standard deviation of the antenna-frame U (SDU)", ""),
    "NU": ("n_accepted_u", "1", "number of accepted samples of U (NU)", ""),
    "IU": ("intensity_u", "mV", "signal return intensity of the U beam (IU)", ""),
    "SNRU": ("snr_u", "1", "signal-to-noise ratio of the U beam (SNRU; no unit given)", ""),
    "V": (
        "v_antenna",
        "m s-1",
        "wind component along the antenna V axis (not northward; rotated by ARA)",
        "",
    ),
    "SDV": ("sigma_v_antenna", "m s-1", "standard deviation of the antenna-frame V (SDV)", ""),
    "NV": ("n_accepted_v", "1", "number of accepted samples of V (NV)", ""),
    "IV": ("intensity_v", "mV", "signal return intensity of the V beam (IV)", ""),
    "SNRV": ("snr_v", "1", "signal-to-noise ratio of the V beam (SNRV; no unit given)", ""),
    "NW": ("n_accepted_w", "1", "number of accepted samples of W (NW)", ""),
    "SNRW": ("snr_w", "1", "signal-to-noise ratio of the vertical beam (SNRW; no unit given)", ""),
    "SDW5": ("sigma_w_5min", "m s-1", "5-minute standard deviation of the vertical wind", ""),
    "SDW10": ("sigma_w_10min", "m s-1", "10-minute standard deviation of the vertical wind", ""),
}
_MINI_RAW = {"u_antenna", "v_antenna"}
_TOKEN_SAFE = re.compile(r"[^A-Za-z0-9_]")


@dataclass
class _MiniRecord:
    """One parsed MiniSoDAR record (times local, values per gate)."""

    line: int
    station: str
    start: np.datetime64
    end: np.datetime64
    rest: str
    config: str
    meta: dict[str, Any]
    heights: np.ndarray
    columns: dict[str, np.ndarray]


def _mini_stamp(date: str, clock: str) -> np.datetime64 | None:
    try:
        month, day, year = (int(x) for x in date.split("/"))
        hh, mm, ss = (int(x) for x in clock.split(":"))
        return np.datetime64(_dt.datetime(year, month, day, hh, mm, ss), "s")
    except ValueError:
        return None


def _mini_meta(text: str) -> dict[str, Any]:
    meta: dict[str, Any] = {}
    for key, pattern in _MINI_CONFIG.items():
        m = pattern.search(text)
        if m is None:
            continue
        if key in ("antenna", "ac"):
            meta[key] = _printable(m.group(1))
        elif key == "zenith":
            meta[key] = (float(m.group(1)), float(m.group(2)))
        else:
            value = _number(m.group(1))
            if value is not None:
                meta[key] = value
    return meta


def _column_spans(header: str, names: list[str]) -> list[tuple[int, int]] | None:
    """Field spans from a right-aligned column header: field i ends where name i ends."""
    ends, pos = [], 0
    for name in names:
        start = header.find(name, pos)
        if start < 0:
            return None
        pos = start + len(name)
        ends.append(pos)
    return [(0 if i == 0 else ends[i - 1], ends[i]) for i in range(len(ends))]


def _mini_row(line: str, spans: list[tuple[int, int]] | None, n: int) -> list[float] | None:
    """Parse one gate row by the header's column spans, or by whitespace if that fails."""
    if spans is not None and len(line.rstrip()) <= spans[-1][1]:
        fields = [line[a:b] for a, b in spans]
        values = [_number(f) for f in fields]
        if all(v is not None for v in values):
            return [float(v) for v in values if v is not None]
    tokens = line.split()
    if len(tokens) != n:
        return None
    values = [_number(t) for t in tokens]
    if any(v is None for v in values):
        return None
    return [float(v) for v in values if v is not None]


def _parse_mini_record(
    lines: Sequence[str], start: int, stop: int, m: re.Match[str], report: ReadReport
) -> _MiniRecord | None:
    """Parse the lines ``[start, stop)`` of one record; None when unusable."""
    t0 = _mini_stamp(m.group("d0"), m.group("t0"))
    t1 = _mini_stamp(m.group("d1"), m.group("t1"))
    if t0 is None or t1 is None or t1 < t0:
        report.drop("record with an invalid averaging period", start + 1)
        return None
    head_at = None
    for i in range(start + 1, stop):
        tokens = lines[i].split()
        if tokens[:1] == ["HT"] and len(tokens) > 1:
            head_at = i
            break
    if head_at is None:
        report.drop("record without the HT column header line", start + 1)
        return None
    names = lines[head_at].split()
    if len(set(names)) != len(names):
        report.drop("record with repeated column names", head_at + 1)
        return None
    between = [lines[i] for i in range(start + 1, head_at)]
    meta = _mini_meta(" ".join(between))
    config = next((b.strip() for b in between if "COMPONENT" not in b and b.strip()), "")
    spans = _column_spans(lines[head_at], names)
    rows: list[list[float]] = []
    for i in range(head_at + 1, stop):
        line = lines[i]
        if not line.strip():
            continue
        row = _mini_row(line, spans, len(names))
        if row is None:
            report.drop("gate row with a wrong field count or unreadable value", i + 1)
            continue
        if any(r[0] == row[0] for r in rows):
            report.drop("repeated gate height in a record (first kept)", i + 1)
            continue
        rows.append(row)
    declared = meta.get("n_heights")
    if declared is not None and len(rows) < declared:
        missing = int(declared) - len(rows)
        report.drop("gate rows missing (fewer than the record's nnHTS)", start + 1, count=missing)
    if not rows:
        report.drop("record without readable gate rows", start + 1)
        return None
    table = np.array(rows, dtype=np.float64)
    order = np.argsort(table[:, 0])
    table = table[order]
    columns = {name: table[:, k] for k, name in enumerate(names) if name != "HT"}
    return _MiniRecord(
        line=start + 1,
        station=_printable(m.group("station") or ""),
        start=t0,
        end=t1,
        rest=_printable(m.group("rest").strip()),
        config=_printable(config),
        meta=meta,
        heights=table[:, 0],
        columns=columns,
    )


def _scan_mini(lines: Sequence[str], report: ReadReport) -> list[_MiniRecord]:
    starts = []
    for i, line in enumerate(lines):
        if "TO" in line:
            m = _MINI_PERIOD.match(line)
            if m is not None:
                starts.append((i, m))
    if starts:
        stray = sum(1 for line in lines[: starts[0][0]] if line.strip())
        if stray:
            report.drop("line before the first record header", 1, count=stray)
    records = []
    for k, (i, m) in enumerate(starts):
        stop = starts[k + 1][0] if k + 1 < len(starts) else len(lines)
        rec = _parse_mini_record(lines, i, stop, m, report)
        if rec is not None:
            records.append(rec)
    return records


def _fill_values(dreader: Mapping[str, Any]) -> tuple[float, ...]:
    fills = dreader.get("fill_values", _DEFAULT_FILLS)
    if fills is None:
        return ()
    if isinstance(fills, int | float) and not isinstance(fills, bool):
        fills = [fills]
    if not isinstance(fills, list | tuple) or not all(
        isinstance(f, int | float) and not isinstance(f, bool) for f in fills
    ):
        raise ConfigError("reader.fill_values must be a number or a list of numbers")
    return tuple(float(f) for f in fills)


def read_asc_minisodar(
    path: str | os.PathLike[str],
    *,
    descriptor: InstrumentDescriptor | str | os.PathLike[str] | None = None,
    **options: Any,
) -> xr.Dataset:
    """Read an ASC MiniSoDAR real-time ASCII record file (one or more records).

    Parameters
    ----------
    path : path-like
        The file.
    descriptor : InstrumentDescriptor or str or path-like, optional
        Instrument descriptor (e.g. ``"asc-minisodar"``). Used:
        ``reader.utc_offset_h`` (hours), ``reader.fill_values`` (default
        ``[99.99, 9999]``), ``reader.include_raw`` and ``qc.snr_min`` (SNR as
        reported, no unit; no SNR test when null).
    **options
        ``utc_offset`` : float or str
            Hours, local = UTC + offset; required here or in the descriptor
            because the file carries no time zone.
        ``include_raw`` : bool, default True
            Keep the antenna-frame components ``u_antenna``, ``v_antenna``.

    Returns
    -------
    xarray.Dataset
        On ``(time, height)``; ``time`` is the end of the averaging period, with
        ``time_bounds``. Variables: ``wind_speed``, ``wind_from_direction``,
        ``eastward_wind``, ``northward_wind`` (rotated by ARA),
        ``upward_air_velocity``, gusts, sigmas, counts, intensities (mV), SNRs,
        noise levels (mV), enclosure temperature, battery voltage, status.

    Raises
    ------
    windval.errors.WindvalError
        ``DataError`` when no UTC offset is known or no record is usable.
    """
    check_options(options, _MINI_OPTIONS, MINISODAR_FORMAT)
    desc = _load(descriptor)
    dreader = _descriptor_reader(desc, _MINI_DESC_READER)
    include_raw = _flag_option(
        options.get("include_raw", dreader.get("include_raw", True)), "include_raw"
    )
    fills = _fill_values(dreader)
    snr_min = _qc_number(desc, "snr_min")
    report = ReadReport(path=os.fspath(path), format=MINISODAR_FORMAT)
    lines = text_lines(read_bytes(path))
    records = _scan_mini(lines, report)
    if not records:
        raise nothing_left(path, report, "ASC MiniSoDAR records")
    offset = resolve_utc_offset(
        options.get("utc_offset"),
        dreader,
        path,
        required=True,
        what="ASC MiniSoDAR real-time time stamps",
    )
    assert offset is not None  # required=True raises otherwise
    ds = _mini_dataset(records, offset, fills, include_raw, report)
    _mini_qc(ds, snr_min)
    ds = sort_and_dedupe_time(ds, report)
    report.records_read = int(ds.sizes["time"])
    report.records_flagged = _flagged_records(ds)
    _mini_notes(records, fills, report)
    name = Path(path).name
    versions = sorted({r.rest.split()[0] for r in records if r.rest.split()})
    instrument = _instrument_text(desc, "ASC MiniSoDAR")
    stations = sorted({r.station for r in records if r.station})
    ds.attrs = schema.global_attrs(
        title=f"{instrument} wind profiles from {name}",
        source=f"{instrument}, real-time ASCII record, software {', '.join(versions) or 'unknown'}",
        raw_files=[name],
        history=(
            f"read {name} as {MINISODAR_FORMAT} with windval.io.asc_sodar; local time stamps "
            f"converted to UTC with utc_offset {offset:g} h ({_offset_text(offset)}); fills "
            f"{', '.join(f'{f:g}' for f in fills) or 'none'} -> NaN; antenna-frame U, V "
            "rotated by ARA to eastward/northward"
        ),
        featureType="timeSeriesProfile",
        instrument=desc.id if desc else "asc-minisodar",
        station=", ".join(stations) or "unknown",
    )
    report.apply(ds)
    return ds


def _mini_dataset(
    records: Sequence[_MiniRecord],
    offset: float,
    fills: Sequence[float],
    include_raw: bool,
    report: ReadReport,
) -> xr.Dataset:
    grid = _union_heights([r.heights for r in records])
    n_t, n_h = len(records), grid.size
    names: list[str] = []
    for r in records:
        names.extend(c for c in r.columns if c not in names)
    arrays = {c: np.full((n_t, n_h), np.nan) for c in names}
    for i, r in enumerate(records):
        cols = np.searchsorted(grid, r.heights)
        for c, values in r.columns.items():
            arrays[c][i, cols] = values
    for arr in arrays.values():
        for f in fills:
            arr[np.isclose(arr, f, rtol=0.0, atol=1e-9)] = np.nan
    for c in ("DIR", "GDIR"):
        if c in arrays:
            arrays[c] = from_direction(arrays[c], report, f"column {c}")
    start = _to_utc(np.array([r.start for r in records]), np.full(n_t, offset))
    end = _to_utc(np.array([r.end for r in records]), np.full(n_t, offset))
    period = _constant((end - start).astype("timedelta64[s]").astype(np.float64))
    cell = _interval_text(period)
    th = ("time", "height")
    variables: dict[str, xr.Variable] = {}
    for c in names:
        name, units, long_name, std = _MINI_COLUMNS.get(
            c,
            (f"column_{_TOKEN_SAFE.sub('_', c).lower()}", "1", f"column {c} (meaning unknown)", ""),
        )
        if name in _MINI_RAW and not include_raw:
            continue
        attrs = schema.cf_attrs(std) if std in schema.VARIABLES else {}
        if std and "standard_name" not in attrs:
            attrs["standard_name"] = std
        attrs["units"] = units
        if long_name:
            attrs["long_name"] = long_name
        attrs["comment"] = f"column {c}; fill values in the file -> NaN"
        attrs["cell_methods"] = (
            cell.replace("mean", "standard_deviation") if name.startswith("sigma") else cell
        )
        if name in ("wind_speed_of_gust", "wind_gust_from_direction"):
            attrs["cell_methods"] = cell.replace("mean", "maximum")
        if name.startswith("n_accepted"):
            attrs["cell_methods"] = cell.replace("mean", "sum")
        variables[name] = xr.Variable(th, arrays[c], attrs=attrs)
    ara = np.array([r.meta.get("ara", np.nan) for r in records])
    if "U" in arrays and "V" in arrays:
        east, north = _rotate(arrays["U"], arrays["V"], ara)
        for name, values in (("eastward_wind", east), ("northward_wind", north)):
            attrs = schema.cf_attrs(name)
            attrs["comment"] = (
                "antenna-frame U, V rotated by the antenna rotation angle ARA: "
                "east = U cos(ARA) + V sin(ARA), north = V cos(ARA) - U sin(ARA)"
            )
            attrs["cell_methods"] = cell
            variables[name] = xr.Variable(th, values, attrs=attrs)
    variables.update(_mini_record_variables(records, ara))
    bounds = np.stack([start, end], axis=1).astype("datetime64[ns]")
    variables["time_bounds"] = xr.Variable(("time", "nv"), schema.to_utc_datetime64(bounds))
    coords = {
        "time": schema.time_coord(
            end,
            bounds="time_bounds",
            comment=(
                "end of the averaging period 'MM/DD/YYYY hh:mm:ss TO MM/DD/YYYY hh:mm:ss' "
                f"(local clock, converted to UTC with utc_offset {offset:g} h); "
                "time_bounds holds start and end"
            ),
        ),
        "height": schema.height_coord(grid, comment="gate heights from the HT column"),
    }
    return xr.Dataset(variables, coords=coords)


def _rotate(u: np.ndarray, v: np.ndarray, ara_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate antenna-frame (U, V) to (east, north) by ARA (degrees, clockwise).

    The record's direction is ``atan2(-U, -V) + ARA``, so the antenna V axis
    points ARA degrees clockwise from north.

    Parameters
    ----------
    u, v : numpy.ndarray
        Antenna-frame components (m s-1), ``(time, height)``.
    ara_deg : numpy.ndarray
        Antenna rotation angle per time (degree).

    Returns
    -------
    east, north : numpy.ndarray
        m s-1.
    """
    a = np.deg2rad(ara_deg)[:, None]
    east = u * np.cos(a) + v * np.sin(a)
    north = v * np.cos(a) - u * np.sin(a)
    return east, north


def _mini_record_variables(
    records: Sequence[_MiniRecord], ara: np.ndarray
) -> dict[str, xr.Variable]:
    def num(key: str) -> np.ndarray:
        return np.array([float(r.meta.get(key, np.nan)) for r in records])

    zen = np.array([r.meta.get("zenith", (np.nan, np.nan)) for r in records], dtype=np.float64)
    out = {
        "antenna_rotation_angle": xr.Variable(
            "time",
            ara,
            {
                "units": "degree",
                "long_name": "antenna rotation angle ARA: azimuth of the antenna V axis, "
                "clockwise from north",
            },
        ),
        "beam_zenith": xr.Variable(
            ("tilted_beam", "time"),
            zen.T,
            {"units": "degree", "long_name": "zenith angle of the two tilted beams (ZENITH a-b)"},
        ),
        "beam_separation_angle": xr.Variable(
            "time",
            num("sepang"),
            {"units": "degree", "long_name": "angle between the tilted beams (SEPANG)"},
        ),
        "mixing_height": xr.Variable(
            "time",
            num("mxht"),
            {
                "units": "m",
                "long_name": "mixing height reported by the instrument (MXHT)",
                "comment": "0 probably means not determined",
            },
        ),
        "noise_u": xr.Variable(
            "time",
            num("unoise"),
            {"units": "mV", "long_name": "noise level of the U component (UNOISE)"},
        ),
        "noise_v": xr.Variable(
            "time",
            num("vnoise"),
            {"units": "mV", "long_name": "noise level of the V component (VNOISE)"},
        ),
        "noise_w": xr.Variable(
            "time",
            num("wnoise"),
            {"units": "mV", "long_name": "noise level of the W component (WNOISE)"},
        ),
        "enclosure_temperature": xr.Variable(
            "time", num("tempc"), {"units": "degC", "long_name": "enclosure temperature (TEMPC)"}
        ),
        "battery_voltage": xr.Variable(
            "time", num("battv"), {"units": "V", "long_name": "battery voltage (BATTV)"}
        ),
        "antenna_status": xr.Variable(
            "time",
            np.array([r.meta.get("antenna", "") for r in records], dtype=str),
            {"long_name": "antenna status string (ANTENNA STATUS:)"},
        ),
        "ac_status": xr.Variable(
            "time",
            np.array([r.meta.get("ac", "") for r in records], dtype=str),
            {"long_name": "AC power status string (AC STATUS:)"},
        ),
        "record_header": xr.Variable(
            "time",
            np.array([r.rest for r in records], dtype=str),
            {"long_name": "first-line text after the averaging period (software, model, settings)"},
        ),
        "configuration": xr.Variable(
            "time",
            np.array([r.config for r in records], dtype=str),
            {"long_name": "second line of the record: configuration values (meanings unknown)"},
        ),
    }
    return out


def _mini_qc(ds: xr.Dataset, snr_min: float | None) -> None:
    """Optional SNR test (descriptor ``qc.snr_min``, SNR as reported)."""
    if snr_min is None:
        return
    low_h = None
    if "snr_u" in ds and "snr_v" in ds:
        low_h = (ds["snr_u"].values < snr_min) | (ds["snr_v"].values < snr_min)
    low_v = ds["snr_w"].values < snr_min if "snr_w" in ds else None
    text = f"SNR as reported below the descriptor's qc.snr_min ({snr_min:g})"
    for name, low in (
        ("wind_speed", low_h),
        ("wind_from_direction", low_h),
        ("eastward_wind", low_h),
        ("northward_wind", low_h),
        ("upward_air_velocity", low_v),
    ):
        if name in ds and low is not None:
            schema.add_qc(ds, name, {"snr_below_threshold": (low, text)})


def _mini_notes(records: Sequence[_MiniRecord], fills: Sequence[float], report: ReadReport) -> None:
    if any("ara" not in r.meta for r in records):
        report.notes.append("ARA missing in some records: eastward/northward wind NaN there")
    report.notes.append("fill values " + (", ".join(f"{f:g}" for f in fills) or "none") + " -> NaN")
    report.notes.append("time is the end of the averaging period; time_bounds holds the period")


# --------------------------------------------------------------------------------------
# Sniffers and registration
# --------------------------------------------------------------------------------------

_SNIFF_SDR = re.compile(rb"(?m)^SDR \d{12}( UTC[+-]?\d{0,2})?")
_SNIFF_SDR_H = re.compile(rb"(?m)^H  (?: {0,5}\d[\d ]{0,5})")
_SNIFF_MINI_PERIOD = re.compile(
    rb"(?m)^\s*\S*\s*\d{2}/\d{2}/\d{4} \d{2}:\d{2}:\d{2} TO \d{2}/\d{2}/\d{4} \d{2}:\d{2}:\d{2}"
)
_SNIFF_MINI_HEAD = re.compile(rb"(?m)^\s*HT\s+SPD\s+DIR\b")


def sniff_asc_sdr(head: bytes, path: str) -> int:
    """Score the first bytes of a file as an ASC ``.sdr`` file.

    Parameters
    ----------
    head : bytes
        The first bytes of the file.
    path : str
        The file name (unused: the content decides).

    Returns
    -------
    int
        90 for ``SDR`` + 12 digits + ``UTC`` token at a line start, 60 without
        the token, +5 with an ``H`` row; 0 otherwise.
    """
    m = _SNIFF_SDR.search(head)
    if m is None:
        return 0
    score = 90 if m.group(1) else 60
    return score + (5 if _SNIFF_SDR_H.search(head) else 0)


def sniff_asc_minisodar(head: bytes, path: str) -> int:
    """Score the first bytes of a file as an ASC MiniSoDAR real-time record.

    Parameters
    ----------
    head : bytes
    path : str
        Unused.

    Returns
    -------
    int
        90 with both the ``MM/DD/YYYY hh:mm:ss TO ...`` line and the
        ``HT SPD DIR`` header, 40 with only one of them, 0 otherwise.
    """
    period = _SNIFF_MINI_PERIOD.search(head) is not None
    columns = _SNIFF_MINI_HEAD.search(head) is not None
    if period and columns:
        return 90
    return 40 if period or columns else 0


register(
    Reader(
        name=SDR_FORMAT,
        description="ASC SoDAR tagged-record .sdr file (SodarView; SDR/H/VCL/DCL/SN/ER rows)",
        sniff=sniff_asc_sdr,
        read=read_asc_sdr,
        instrument="asc-4000i-lr-sodar",
        extensions=(".sdr",),
        options={
            "utc_offset": "hours, local = UTC + offset; overrides the file's UTC±hh token",
            "include_raw": "keep raw (unfiltered) u, v, w, speed, direction, radials (default on)",
        },
    )
)
register(
    Reader(
        name=MINISODAR_FORMAT,
        description="ASC MiniSoDAR real-time ASCII record (HT SPD DIR W ... columns)",
        sniff=sniff_asc_minisodar,
        read=read_asc_minisodar,
        instrument="asc-minisodar",
        extensions=(".txt", ".raw"),
        options={
            "utc_offset": "hours, local = UTC + offset (required: the file has no zone)",
            "include_raw": "keep the antenna-frame U, V components (default true)",
        },
    )
)
