"""Reader of the ASC (Atmospheric Systems Corp.) SoDAR tagged-record ``.sdr`` file.

The file (SodarView, ``SVS 3.1.3.1``) holds one record per averaging period: an
``SDR YYMMDDhhmmss UTC±hh KEY value ...`` header line, then rows made of a 3-character
tag and 6-character fixed-width fields, one per range gate (see ``docs/formats.md``).
:func:`read_asc_sdr` returns an :class:`xarray.Dataset` on ``(time, height)`` following
the windval data contract, with the read report in the global attributes.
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

from windval import contract
from windval.config.instruments import InstrumentDescriptor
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
from windval.io.ground.asc_common import (
    KIND_BLANK,
    KIND_NOT_READ,
    KIND_OTHER,
    KIND_READ,
    KIND_SDR,
    KIND_SPECTRA,
    PRIMARY_WINDS,
    constant,
    descriptor_reader,
    flag_option,
    flagged_records,
    instrument_text,
    interval_text,
    load,
    offset_text,
    printable,
    qc_number,
    strict_number,
    to_utc,
    union_heights,
)
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = ["READER", "SDR_FORMAT", "read_asc_sdr", "sniff_asc_sdr"]


#: Registered format names.
SDR_FORMAT = "asc_sdr"


_SDR_OPTIONS = {"utc_offset", "include_raw"}


_SDR_DESC_READER = {"utc_offset_h", "include_raw"}


_DIGITS = re.compile(r"^[0-9]{1,9}$")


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
    value = strict_number(text)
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


# Header keys: variable name (CF attributes in contract/variables/ground.yaml), index
# dimension (None: one value).
_SDR_HEADER_VARS: dict[str, tuple[str, str | None]] = {
    "AVE": ("averaging_period", None),
    "MIN": ("range_min_setting", None),
    "MAX": ("range_max_setting", None),
    "NOI": ("noise_gate_height_setting", None),
    "STP": ("gate_spacing", None),
    "VOL": ("transmit_volume", "vol_channel"),
    "XMT": ("transmit_frequency", "xmt_channel"),
    "MIX": ("mixer_frequency", "mix_channel"),
    "SMP": ("sampling_parameter", "smp_index"),
    "TMP": ("sdr_tmp", "tmp_index"),
    "FEC": ("sdr_fec", None),
    "DST": ("sdr_dst", None),
    "XTL": ("sdr_xtl", None),
    "ACL": ("cleaning_threshold_acl", None),
    "RCL": ("cleaning_threshold_rcl", None),
    "SCL": ("snr_threshold", None),
    "ICL": ("cleaning_threshold_icl", None),
    "ECL": ("cleaning_threshold_ecl", None),
    "NCL": ("cleaning_threshold_ncl", None),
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
            svs = printable(text.strip()) or None
            continue
        if key not in _SDR_HEADER_VARS and key not in _SDR_BEAM_KEYS:
            unknown.append(key)
            continue
        if len(text) % 6 == 0 and text:
            chunks = [text[i : i + 6] for i in range(0, len(text), 6)]
        else:
            chunks = text.split()
        parsed = [strict_number(c) if c.strip() else None for c in chunks]
        if not parsed or any(p is None for p in parsed):
            unreadable.append(key)
            continue
        values[key] = [float(p) for p in parsed if p is not None]
    return _SdrHeader(values, svs, unreadable, unknown)


def _tag_kind(tag: str) -> int:
    """What a 3-character line start is: header, row read, row skipped, other."""
    if tag == "SDR":
        return KIND_SDR
    if tag in _SDR_READ_TAGS:
        return KIND_READ
    if tag in _SDR_NOT_READ_TAGS:
        return KIND_NOT_READ
    if len(tag) == 3 and tag[0] == "F" and tag[1] in _SPECTRAL_BINS and tag[2] in "123":
        return KIND_SPECTRA
    if not tag.strip():
        return KIND_BLANK
    return KIND_OTHER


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
    kinds = np.array([_tag_kind(str(t)) for t in uniques] + [KIND_OTHER], dtype=np.int8)
    kind = kinds[codes] if n else np.zeros(0, dtype=np.int8)
    for i in np.flatnonzero(kind == KIND_BLANK):
        if lines[i].strip():
            kind[i] = KIND_OTHER
    header_at = np.flatnonzero(kind == KIND_SDR)
    record = np.searchsorted(header_at, np.arange(n), side="right") - 1
    is_row = (kind == KIND_READ) | (kind == KIND_NOT_READ) | (kind == KIND_SPECTRA)
    _drop_lines(report, "row before the first SDR header", is_row & (record < 0))
    _drop_lines(report, "unrecognised line", kind == KIND_OTHER)
    inside = record >= 0
    skipped: Counter[str] = Counter()
    skipped["spectra"] = int(np.sum(inside & (kind == KIND_SPECTRA)))
    skipped["blank"] = int(np.sum(kind == KIND_BLANK))
    rows: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for want, store in ((KIND_NOT_READ, False), (KIND_READ, True)):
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
    desc = load(descriptor)
    dreader = descriptor_reader(desc, _SDR_DESC_READER)
    include_raw = flag_option(
        options.get("include_raw", dreader.get("include_raw", True)), "include_raw"
    )
    option_offset = None
    if options.get("utc_offset") is not None:
        option_offset = resolve_utc_offset(
            options["utc_offset"], None, path, required=True, what="SDR time stamps"
        )
    desc_offset = resolve_utc_offset(None, dreader, path, required=False, what="SDR time stamps")
    snr_min = qc_number(desc, "snr_min_db")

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
    grid = union_heights(layout.heights)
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
    report.records_flagged = flagged_records(ds)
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
    times = to_utc(layout.local, layout.offset)
    ave = constant(_header_array(layout.headers, "AVE")[:, :1].ravel()) if layout.headers else None
    cell = interval_text(ave)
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
            attrs=contract.cf_attrs("error_code_text"),
        )
        variables["error_code"] = xr.Variable(
            thb,
            ints,
            attrs=contract.cf_attrs("error_code", valid_min=np.int32(0)),
        )
    variables.update(_sdr_header_variables(layout))
    coords = {
        "time": contract.time_coord(
            times,
            comment=(
                "SDR header time stamp converted to UTC; whether it marks the start or "
                "the end of the averaging period (AVE) is not documented"
            ),
        ),
        "height": contract.height_coord(
            grid, comment="range gate heights from the H row (measurement gates only)"
        ),
        "beam": xr.Variable(
            "beam",
            np.array(_BEAMS, dtype=np.int32),
            attrs=contract.cf_attrs("beam", labels="row tags VR1..VR3"),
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
    attrs = contract.cf_attrs(name)
    if name == base:
        attrs["comment"] = (
            f"cleaned value (row {tag}); blank in the file (rejected by the instrument) -> NaN"
        )
    else:
        attrs["comment"] = (
            f"row {tag}, before the instrument's cleaning; upper gates often hold noise"
        )
    attrs["cell_methods"] = cell
    return attrs


def _sdr_beam_attrs(name: str, cell: str) -> dict[str, str]:
    attrs = contract.cf_attrs(name, cell_methods=cell)
    if name.startswith("radial_velocity"):
        raw = name.endswith("_raw")
        tag = "VR1..VR3" if raw else "VC1..VC3"
        attrs["comment"] = (
            f"rows {tag} are positive toward the antenna (VVW = -VR3); stored with "
            "the sign flipped so that positive is away from the instrument"
            + ("" if raw else "; blank (rejected) -> NaN")
        )
    return attrs


def _sdr_beam_coords(layout: _SdrLayout) -> dict[str, xr.Variable]:
    coords = {}
    for key, name in (("AZI", "beam_azimuth"), ("ZEN", "beam_zenith")):
        arr = _header_array(layout.headers, key)
        full = np.full((arr.shape[0], len(_BEAMS)), np.nan)
        width = min(arr.shape[1], len(_BEAMS))
        full[:, :width] = arr[:, :width]
        attrs = contract.cf_attrs(name, **({"tag": "header ZEN"} if key == "ZEN" else {}))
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
    for key, (name, dim) in _SDR_HEADER_VARS.items():
        arr = _header_array(layout.headers, key)
        if arr.shape[1] == 0:
            continue
        attrs = contract.cf_attrs(name)
        if dim is None:
            out[name] = xr.Variable("time", arr[:, 0], attrs=attrs)
        else:
            out[name] = xr.Variable((dim, "time"), arr.T, attrs=attrs)
    return out


def _sdr_threshold(layout: _SdrLayout, snr_min: float | None) -> tuple[np.ndarray, str]:
    """SNR threshold per record (dB) and where it comes from."""
    n_time = layout.n_records
    if snr_min is not None:
        return np.full(n_time, snr_min), f"the descriptor's qc.snr_min_db ({snr_min:g} dB)"
    scl = _header_array(layout.headers, "SCL")
    threshold = scl[:, 0] if scl.shape[1] else np.full(n_time, np.nan)
    value = constant(threshold)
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
    raws = {name: name + "_raw" for name in PRIMARY_WINDS}
    cleaned = "radial_velocity_of_scatterers_away_from_instrument"
    raws[cleaned] = cleaned + "_raw"
    lows = {name: low_h for name in PRIMARY_WINDS}
    lows["upward_air_velocity"] = low_v
    lows[cleaned] = low_b
    beams = {name: "a tilted beam" for name in PRIMARY_WINDS}
    beams["upward_air_velocity"] = "the vertical beam"
    beams[cleaned] = "this beam"
    for name, raw in raws.items():
        if name not in ds:
            continue
        values = beam_data[name] if name == cleaned else data[name]
        raw_values = beam_data.get(raw) if name == cleaned else data.get(raw)
        rows = have[name][..., None]
        tests: dict[str, tuple[Any, ...]] = {}
        if raw_values is not None:
            tests["rejected_by_instrument"] = (
                rows & np.isnan(values) & np.isfinite(raw_values),
                rej_desc,
            )
        if lows[name] is not None:
            tests["snr_below_threshold"] = (
                lows[name],
                snr_text.format(beams[name]),
                {"fail_snr_min": constant(threshold)},  # None: it differs between records
            )
        if not rows.all():
            tests["row_missing"] = (np.broadcast_to(~rows, values.shape), miss_desc)
        if tests:
            contract.add_qc(ds, name, tests)
    if not any(raw in data for raw in raws.values()):
        report.notes.append("no raw rows: the rejected_by_instrument test was not run")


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
            f"utc_offset {option_offset:g} h ({offset_text(option_offset)}) given by the user, "
            f"overriding the file's zone token(s) {zone_text}"
        )
    elif zones:
        how = f"the file's zone token(s) {zone_text}"
    else:
        how = "the descriptor's reader.utc_offset_h"
    svs = sorted({h.svs for h in layout.headers if h.svs})
    svs_text = ", ".join(svs) or "unknown"
    instrument = instrument_text(desc, "ASC SoDAR")
    ds = sort_and_dedupe_time(ds, report)
    report.records_read = int(ds.sizes["time"])
    report.records_flagged = flagged_records(ds)
    ds.attrs = contract.global_attrs(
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
    ds = contract.station_layout(
        ds,
        "timeSeriesProfile",
        station_id=desc.id if desc else "asc-sodar",
        site=desc.site if desc else None,
    )
    report.apply(ds)
    return ds


_SNIFF_SDR = re.compile(rb"(?m)^SDR \d{12}( UTC[+-]?\d{0,2})?")


_SNIFF_SDR_H = re.compile(rb"(?m)^H  (?: {0,5}\d[\d ]{0,5})")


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


READER = Reader(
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
