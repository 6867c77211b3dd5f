"""Reader of the Remtech PA-0 / PA-X SoDAR daily ``.DAT`` file (format ``remtech_dat``).

A daily file is a series of ten- or fifteen-minute *blocks*. Each block is a
header of label lines, each followed by one line of values, then a body with
one row per range gate, listed top-down::

    $                                                   (NIWE variant only)
       GPS LAT  GPS LONG   ROLL  PITCH AZIMUT   T IN  PmBARS  T OUT    RH%
        8.9636   77.7201   -0.5    1.0    0.0   43.3   998.7   25.1   86.0
       BL# MONTH   DAY  YEAR  HOUR   MIN  VAL1  VAL2  VAL3  VAL4
     19753    12     7  2023     0     0    73    82   121     0
      SPU1  SPU2  SPU3  SPU4 NOIS1 NOIS2 NOIS3 NOIS4 FEMAX SOFTW
         1     0     0     0  4203  4102  4700    18   503  9065
      FE11  FE12  FE21  FE22  SNR1  SNR2  SNR3  SNR4 CHECK   JAM
         8     7     8     8   139   139   139     0    40 11100
       ALT    CT SPEED   DIR     W    SW    SU    SV  ETAM
       200    46   299    46     0     1    19    13     0
       ...

How it is read
--------------
* Blocks start at the ``BL#`` label line (not at ``$``: the NCCOOS files have
  none). Label lines before it (the GPS line) belong to that block; a ``$``
  line ends a block.
* Header lines are read by their labels, whatever labels the file has; labels
  that contain a space (``GPS LAT``, ``T IN``) are matched to their values by
  column alignment (values are right-aligned under their labels).
* Body columns come from the ``ALT ...`` line (any subset and order). Without
  one (the NCCOOS text as quoted on public pages), 5-field rows are read as
  ``ALT CT SPEED DIR W``, the NCCOOS layout.
* ``-9999`` (``reader.fill_value``) becomes NaN, per value.
* SPEED, W, SW, SU, SV are cm/s (``reader.speed_units``) and stored in m/s.
* The file has no time zone: the UTC offset is required (option ``utc_offset``
  or the descriptor's ``reader.utc_offset_h``).

Every dropped block, row or line is counted with its reason and first line in
the :class:`~windval.io.report.ReadReport` stored in the global attributes.
"""

from __future__ import annotations

import datetime as _dt
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.config.instruments import InstrumentDescriptor, load_descriptor
from windval.config.units import conversion_factor
from windval.errors import ConfigError
from windval.io.common import (
    check_options,
    from_direction,
    nothing_left,
    read_bytes,
    resolve_utc_offset,
    sort_and_dedupe_time,
    text_lines,
)
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = [
    "read_remtech_dat",
    "sniff_remtech_dat",
    "READER",
    "FORMAT",
    "DEFAULT_DESCRIPTOR",
    "PROFILE_THRESHOLDS",
]

#: Registered format name.
FORMAT = "remtech_dat"

#: Descriptor used by :func:`windval.open_dataset` when none is given.
DEFAULT_DESCRIPTOR = "remtech-pa0-sr-sodar"

_OPTIONS = {
    "utc_offset": (
        "UTC offset of the SoDAR clock in hours, local = UTC + offset (e.g. -4 for EDT); "
        "required unless the descriptor sets reader.utc_offset_h"
    ),
}

_READER_KEYS = {"utc_offset_h", "fill_value", "speed_units", "antenna_height_m"}
_DEFAULT_FILL = -9999.0

#: Body columns read when a block has no ``ALT ...`` line (NCCOOS layout).
_NCCOOS_COLUMNS = ("ALT", "CT", "SPEED", "DIR", "W")

_TOKEN = re.compile(r"\S+")
# Possessive quantifiers: one way to match each number, so no backtracking blow-up.
_NUM = r"[-+]?+(?:[0-9]++(?:\.[0-9]*+)?+|\.[0-9]++)"
_NUMERIC_LINE = re.compile(rf"\s*+(?:{_NUM}(?!\S)\s*+)++")
_NUMBER_TOKEN = re.compile(rf"(?<!\S){_NUM}(?!\S)")
_BEAM_LABEL = re.compile(r"^(VAL|SPU|NOIS|SNR)([1-9])$")
_TIME_LABELS = ("YEAR", "MONTH", "DAY", "HOUR", "MIN")

_SNIFF_BL = re.compile(r"^\s*BL#\s+MONTH\s+DAY\s+YEAR\b", re.MULTILINE)
_SNIFF_ALT = re.compile(r"^\s*ALT(?:\s+(?:CT|SPEED|DIR|W|SW|SU|SV|ETAM))+\s*$", re.MULTILINE)
_SNIFF_OTHER = re.compile(r"^\s*(?:SPU1\s+SPU2|FE11\s+FE12)\b", re.MULTILINE)

_RAW_SCALE = "raw value as written by the instrument; scale and units not documented"

#: The threshold attribute of ``qc_<var>`` (``contract/qc_tests.yaml``) of each profile test.
PROFILE_THRESHOLDS = {
    "profile_snr_below_threshold": "fail_profile_snr_min",
    "few_validations": "fail_validations_min",
}


def _cf(name: str, comment: str = _RAW_SCALE, **fields: str) -> tuple[str, dict[str, str]]:
    """A variable name and its catalogue attributes (contract/variables/ground.yaml)."""
    return name, contract.cf_attrs(name, comment=comment, **fields)


#: Per-beam header fields: label stem -> (variable name, attributes).
_BEAM_FIELDS: dict[str, tuple[str, dict[str, str]]] = {
    "VAL": _cf("validations", comment=contract.cf_attrs("validations")["comment"]),
    "SPU": _cf("false_signal_probability"),
    "NOIS": _cf(
        "beam_noise",
        "NCCOOS documents dB, but the NIWE 2023 values (about 4000-6300, SOFTW 9065) "
        "are on another scale than NCCOOS 2007 (about 360, SOFTW 8179); " + _RAW_SCALE,
    ),
    "SNR": _cf(
        "beam_snr",
        "one value per beam and profile, not per gate; NCCOOS documents dB, the NIWE "
        "values of about 130-139 suggest another scale; " + _RAW_SCALE,
    ),
}

#: Scalar header fields: label -> (variable name, attributes).
_HEADER_FIELDS: dict[str, tuple[str, dict[str, str]]] = {
    "BL#": _cf(
        "block_number", "decreases as time increases in the NIWE sample; not used for ordering"
    ),
    "FEMAX": _cf("max_ground_clutter"),
    "SOFTW": _cf("software_version", "e.g. 8179, 9065"),
    "CHECK": _cf("check_value", "meaning not documented"),
    "JAM": _cf("jamming_indicator", "meaning not documented"),
    "GPS LAT": _cf("latitude", "GPS LAT of the SoDAR"),
    "GPS LONG": _cf("longitude", "GPS LONG of the SoDAR"),
    "ROLL": _cf("antenna_roll", "sign convention not documented"),
    "PITCH": _cf("antenna_pitch", "sign convention not documented"),
    "AZIMUT": _cf(
        "antenna_azimuth", "from the built-in compass; reference (true or magnetic) not documented"
    ),
    "T IN": _cf("internal_temperature", "not air temperature"),
    "PmBARS": _cf("air_pressure", "PmBARS (mbar = hPa)"),
    "T OUT": _cf("air_temperature", "T OUT"),
    "RH%": _cf("relative_humidity", "RH%"),
}
for _fe in ("FE11", "FE12", "FE21", "FE22"):
    _HEADER_FIELDS[_fe] = _cf(
        _fe.lower(),
        "NCCOOS calls it 'Number of Frequencies Emitted'; FE may instead mean fixed echo; "
        + _RAW_SCALE,
    )

_SPEED_UNITS_COMMENT = (
    "units not documented by Remtech; read as cm s-1 like SPEED and W (reader.speed_units) and "
    "converted to m s-1. Evidence (NIWE sample 2023-12-07): SU and SV are 2-40, median SU/SPEED "
    "0.07, a plausible turbulence intensity only if both are in the same unit; SW is exactly 1 "
    "in 348 of its 436 valid values (all night blocks), which looks like a floor, and where it "
    "is above 1 the median SW/SU is 0.56, close to the expected sigma-w/sigma-u of about 0.5. "
    "One outlier run (SV 4757-29429, top gates at 11:40 local) is kept raw."
)

#: Body columns: label -> (variable name, scaled by speed units, attributes).
_BODY_FIELDS: dict[str, tuple[str, bool, dict[str, str]]] = {
    "CT": ("echo_strength", False, _cf("echo_strength")[1]),
    "SPEED": ("wind_speed", True, _cf("wind_speed", "SPEED column (cm s-1 in the file)")[1]),
    "DIR": (
        "wind_from_direction",
        False,
        _cf("wind_from_direction", "DIR column (degrees, direction FROM)")[1],
    ),
    "W": (
        "upward_air_velocity",
        True,
        _cf("upward_air_velocity", "W column (cm s-1 in the file)")[1],
    ),
    "SW": ("sigma_w", True, _cf("sigma_w", _SPEED_UNITS_COMMENT, tag="SW, sigma-w")[1]),
    "SU": (
        "sigma_u",
        True,
        _cf(
            "sigma_u", _SPEED_UNITS_COMMENT + " Whether u is east or an antenna axis: undocumented."
        )[1],
    ),
    "SV": (
        "sigma_v",
        True,
        _cf(
            "sigma_v",
            _SPEED_UNITS_COMMENT + " Whether v is north or an antenna axis: undocumented.",
        )[1],
    ),
    "ETAM": ("etam", False, _cf("etam", "meaning not documented; kept raw")[1]),
}

_HORIZONTAL = ("wind_speed", "wind_from_direction", "eastward_wind", "northward_wind")
_VERTICAL = ("upward_air_velocity",)


# --------------------------------------------------------------------------- sniffing


def sniff_remtech_dat(head: bytes, path: str = "") -> int:
    """Score how much the start of a file looks like a Remtech ``.DAT`` file.

    Parameters
    ----------
    head : bytes
        The first bytes of the file.
    path : str
        File name (unused: recognition is by content only).

    Returns
    -------
    int
        0 when no ``BL# MONTH DAY YEAR`` label line and no ``ALT ...`` body
        header is found; up to 90 when both are there with the other header
        labels. ``$`` lines are not needed.
    """
    text = head.decode("latin-1")
    has_bl = _SNIFF_BL.search(text) is not None
    has_alt = _SNIFF_ALT.search(text) is not None
    if not (has_bl or has_alt):
        return 0
    score = (60 if has_bl else 0) + (20 if has_alt else 0)
    if _SNIFF_OTHER.search(text):
        score += 10
    return score


# --------------------------------------------------------------------------- options


@dataclass(frozen=True)
class _Settings:
    utc_offset_h: float
    fill_value: float
    speed_factor: float
    antenna_height_m: float
    qc: Mapping[str, Any]
    descriptor: InstrumentDescriptor | None


def _number(value: Any, key: str, where: str | None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ConfigError(f"{key} must be a finite number, not {value!r}", path=where)
    return float(value)


def _settings(
    path: str | os.PathLike[str],
    descriptor: InstrumentDescriptor | str | os.PathLike[str] | None,
    options: Mapping[str, Any],
) -> _Settings:
    check_options(options, set(_OPTIONS), FORMAT)
    desc = load_descriptor(descriptor) if descriptor is not None else None
    where = desc.path if desc is not None else None
    if desc is not None and desc.format != FORMAT:
        raise ConfigError(
            f"descriptor {desc.id!r} is for format {desc.format!r}, not {FORMAT!r}", path=where
        )
    reader_opts = dict(desc.reader) if desc is not None else {}
    unknown = sorted(set(reader_opts) - _READER_KEYS)
    if unknown:
        raise ConfigError(
            f"unknown reader option(s) for {FORMAT}: {', '.join(unknown)}; "
            f"known: {', '.join(sorted(_READER_KEYS))}",
            path=where,
        )
    fill = reader_opts.get("fill_value", _DEFAULT_FILL)
    fill = _DEFAULT_FILL if fill is None else _number(fill, "reader.fill_value", where)
    units = reader_opts.get("speed_units") or "cm/s"
    try:
        speed_factor = conversion_factor(str(units), "m s-1")
    except ValueError as exc:
        raise ConfigError(
            f"reader.speed_units {units!r}: {exc} (a speed, e.g. cm/s)", path=where
        ) from None
    antenna = reader_opts.get("antenna_height_m")
    antenna = 0.0 if antenna is None else _number(antenna, "reader.antenna_height_m", where)
    # resolve_utc_offset does float(value) unguarded: reject other types here first.
    _check_offset_type(options.get("utc_offset"), "utc_offset", None)
    _check_offset_type(reader_opts.get("utc_offset_h"), "reader.utc_offset_h", where)
    offset = resolve_utc_offset(
        options.get("utc_offset"),
        reader_opts,
        path,
        required=True,
        what="Remtech .DAT time stamps (MONTH DAY YEAR HOUR MIN)",
    )
    qc = dict(desc.qc) if desc is not None else {}
    _check_qc(qc, where)
    return _Settings(float(offset), fill, speed_factor, antenna, qc, desc)  # type: ignore[arg-type]


def _check_offset_type(value: Any, key: str, where: str | None) -> None:
    if value is None or isinstance(value, str):
        return
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"{key} must be a number of hours or a UTC+hh token, not {value!r}", where
        )


def _check_qc(qc: Mapping[str, Any], where: str | None) -> None:
    for key in ("snr_min", "val_min"):
        if qc.get(key) is not None:
            _number(qc[key], f"qc.{key}", where)
    beams = qc.get("tilted_beams")
    if beams is not None and (
        not isinstance(beams, list)
        or not beams
        or not all(isinstance(b, int) and not isinstance(b, bool) for b in beams)
    ):
        raise ConfigError(f"qc.tilted_beams must be a list of beam numbers, not {beams!r}", where)
    vertical = qc.get("vertical_beam")
    if vertical is not None and (isinstance(vertical, bool) or not isinstance(vertical, int)):
        raise ConfigError(f"qc.vertical_beam must be a beam number, not {vertical!r}", where)


# --------------------------------------------------------------------------- line parsing


def _tokens(line: str) -> list[re.Match[str]]:
    return list(_TOKEN.finditer(line))


def _kind(line: str) -> str:
    """Classify a line: blank, dollar, numeric (all numbers), label (no number) or mixed."""
    if _NUMERIC_LINE.fullmatch(line):
        return "numeric"
    stripped = line.strip()
    if not stripped:
        return "blank"
    if stripped == "$":
        return "dollar"
    return "mixed" if _NUMBER_TOKEN.search(line) else "label"


def _pair_labels(
    labels: Sequence[re.Match[str]], values: Sequence[re.Match[str]]
) -> list[str] | None:
    """Match label words to value tokens; None when they cannot be matched.

    With as many words as values they pair one to one. Otherwise each value
    takes the words that end after the previous value and no later than it
    (values are right-aligned under their labels, e.g. ``GPS LAT`` over
    ``8.9636``).
    """
    if len(labels) == len(values):
        return [w.group() for w in labels]
    groups: list[list[str]] = [[] for _ in values]
    ends = [v.end() for v in values]
    j = 0
    for word in labels:
        while j < len(ends) and word.end() > ends[j]:
            j += 1
        if j == len(ends):
            return None
        groups[j].append(word.group())
    if any(not g for g in groups):
        return None
    return [" ".join(g) for g in groups]


@dataclass
class _Block:
    """One block as found in the file (lines are 1-based)."""

    line: int
    header: dict[str, float] = field(default_factory=dict)
    columns: tuple[str, ...] | None = None
    implicit: bool = False
    rows: list[tuple[int, list[str], bool]] = field(default_factory=list)  # line, fields, numeric
    problem: str | None = None

    @property
    def in_body(self) -> bool:
        return self.columns is not None or bool(self.rows)


class _Splitter:
    """State machine that cuts the lines into blocks and counts what it drops."""

    def __init__(self, lines: Sequence[str], report: ReadReport, fill: float) -> None:
        self.lines = lines
        self.report = report
        self.fill = fill
        self.blocks: list[_Block] = []
        self.current: _Block | None = None
        self.pending: dict[str, float] = {}

    def run(self) -> list[_Block]:
        i = 0
        n = len(self.lines)
        while i < n:
            kind = _kind(self.lines[i])
            if kind == "label":
                i = self._label(i, _tokens(self.lines[i]))
                continue
            if kind == "dollar":
                self._finish()
            elif kind in ("numeric", "mixed"):
                self._row(i, kind)
            i += 1
        self._finish()
        return self.blocks

    def _finish(self) -> None:
        if self.current is not None:
            self.blocks.append(self.current)
            self.current = None

    def _label(self, i: int, tokens: list[re.Match[str]]) -> int:
        first = tokens[0].group()
        if first == "ALT":
            self._columns(i, tokens)
            return i + 1
        next_line = self.lines[i + 1] if i + 1 < len(self.lines) else ""
        next_kind = _kind(next_line)
        nxt = _tokens(next_line)
        if next_kind not in ("numeric", "mixed"):
            # A label line without its line of values.
            self._header_problem(i, first, "header label line without values")
            return i + 1
        names = _pair_labels(tokens, nxt) if next_kind == "numeric" else None
        if names is None:
            what = "non-numeric" if next_kind == "mixed" else "not aligned with its labels"
            self._header_problem(i, first, f"header values {what}")
            return i + 2
        values = {
            name: (np.nan if v == self.fill else v)
            for name, v in zip(names, (float(t.group()) for t in nxt), strict=True)
        }
        if first == "BL#":
            self._finish()
            self.current = _Block(line=i + 1, header={**self.pending, **values})
            self.pending = {}
        elif self.current is not None and not self.current.in_body:
            self.current.header.update(values)
        else:
            # e.g. the GPS line of the next block.
            self._finish()
            self.pending.update(values)
        return i + 2

    def _header_problem(self, i: int, first: str, reason: str) -> None:
        if first == "BL#":
            self._finish()
            self.current = _Block(line=i + 1, problem=f"block header garbled ({reason})")
            self.pending = {}
        else:
            self.report.drop(f"header line dropped: {reason}", line=i + 1, count=1)

    def _columns(self, i: int, tokens: list[re.Match[str]]) -> None:
        names = tuple(t.group() for t in tokens)
        if self.current is None or self.current.in_body:
            self._finish()
            self.current = _Block(line=i + 1, problem="block without a BL# header line")
            self.pending = {}
        if len(set(names)) != len(names):
            self.current.problem = self.current.problem or "ALT column header line garbled"
        self.current.columns = names

    def _row(self, i: int, kind: str) -> None:
        block = self.current
        if block is None:
            self.report.drop("line outside any block", line=i + 1)
            return
        if kind == "mixed" and not block.in_body:
            self.report.drop("unrecognised line in a block header", line=i + 1)
            return
        if block.columns is None:
            block.implicit = True
        block.rows.append((i + 1, self.lines[i].split(), kind == "numeric"))


# --------------------------------------------------------------------------- blocks


@dataclass
class _Profile:
    """One usable block: local time, header values, gate heights, body columns."""

    line: int
    time: _dt.datetime
    header: dict[str, float]
    heights: np.ndarray
    columns: dict[str, np.ndarray]


def _block_time(header: Mapping[str, float]) -> _dt.datetime | None:
    parts = [header.get(k, np.nan) for k in _TIME_LABELS]
    if not all(np.isfinite(p) and float(p).is_integer() for p in parts):
        return None
    year, month, day, hour, minute = (int(p) for p in parts)
    if not 1900 <= year <= 2200:
        return None
    try:
        return _dt.datetime(year, month, day, hour, minute)
    except (ValueError, OverflowError):
        return None


def _parse_body(
    block: _Block, report: ReadReport, fill: float, last_unterminated: int | None
) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
    """Turn a block's body rows into arrays; rows with problems are counted and dropped.

    Returns
    -------
    tuple or None
        Gate heights (m, as in ALT) and column name -> values (fill -> NaN),
        or None when no row is usable.
    """
    columns = _NCCOOS_COLUMNS if block.implicit else block.columns
    if columns is None:  # pragma: no cover - a body always has columns or implicit rows
        return None
    width = len(columns)
    good: list[list[str]] = []
    good_lines: list[int] = []
    for line, fields, numeric in block.rows:
        if line == last_unterminated:
            report.drop("last line without line end (file truncated?)", line=line)
        elif len(fields) != width:
            reason = (
                "body row not in the 5-column NCCOOS layout (block has no ALT line)"
                if block.implicit
                else "body row with wrong number of fields"
            )
            report.drop(reason, line=line)
        elif not numeric:
            report.drop("body row with non-numeric value", line=line)
        else:
            good.append(fields)
            good_lines.append(line)
    if not good:
        return None
    table = np.array(good, dtype=np.float64)
    lines = np.array(good_lines, dtype=np.int64)
    table, lines = _drop_rows(
        table, lines, np.isfinite(table).all(axis=1), report, "body row with out-of-range number"
    )
    table[table == fill] = np.nan
    ialt = columns.index("ALT")
    table, lines = _drop_rows(
        table, lines, np.isfinite(table[:, ialt]), report, "body row without gate height (ALT)"
    )
    _, first = np.unique(table[:, ialt], return_index=True)
    unique = np.zeros(table.shape[0], dtype=bool)
    unique[first] = True
    table, lines = _drop_rows(
        table, lines, unique, report, "body row repeating a gate height of its block"
    )
    if table.shape[0] == 0:
        return None
    values = {c: table[:, k] for k, c in enumerate(columns) if c != "ALT"}
    return table[:, ialt], values


def _drop_rows(
    table: np.ndarray, lines: np.ndarray, keep: np.ndarray, report: ReadReport, reason: str
) -> tuple[np.ndarray, np.ndarray]:
    if not keep.all():
        report.drop(reason, line=int(lines[~keep][0]), count=int((~keep).sum()))
    return table[keep], lines[keep]


def _profiles(
    blocks: Sequence[_Block], report: ReadReport, fill: float, last_unterminated: int | None
) -> list[_Profile]:
    out: list[_Profile] = []
    implicit = 0
    for block in blocks:
        if block.problem is not None:
            report.drop(block.problem, line=block.line)
            continue
        time = _block_time(block.header)
        if time is None:
            report.drop("block without a valid time stamp (MONTH DAY YEAR HOUR MIN)", block.line)
            continue
        if not block.rows:
            report.drop("block without body rows (truncated?)", line=block.line)
            continue
        body = _parse_body(block, report, fill, last_unterminated)
        if body is None:
            report.drop("block without a valid body row", line=block.line)
            continue
        implicit += block.implicit
        out.append(_Profile(block.line, time, block.header, body[0], body[1]))
    if implicit:
        report.notes.append(
            f"{implicit} block(s) had no ALT column line; their 5-field rows were read as "
            "ALT CT SPEED DIR W (NCCOOS layout)"
        )
    return out


# --------------------------------------------------------------------------- dataset


class _Names:
    """Variable names for labels the reader does not know (kept raw)."""

    def __init__(self) -> None:
        self.used: set[str] = set()

    def unknown(self, label: str) -> str:
        stem = re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_").lower() or "field"
        name = f"remtech_{stem}"
        k = 2
        while name in self.used:
            name = f"remtech_{stem}_{k}"
            k += 1
        self.used.add(name)
        return name


def _header_variables(
    profiles: Sequence[_Profile], names: _Names, report: ReadReport
) -> tuple[dict[str, xr.Variable], list[int]]:
    labels: list[str] = []
    for p in profiles:
        labels.extend(k for k in p.header if k not in labels)
    beams = sorted({int(m.group(2)) for m in map(_BEAM_LABEL.match, labels) if m})
    out: dict[str, xr.Variable] = {}
    unknown: list[str] = []
    n = len(profiles)
    for stem, (name, attrs) in _BEAM_FIELDS.items():
        if not any(f"{stem}{b}" in labels for b in beams):
            continue
        data = np.full((len(beams), n), np.nan)
        for j, b in enumerate(beams):
            data[j] = [p.header.get(f"{stem}{b}", np.nan) for p in profiles]
        # CF 2.4: dimensions other than T, Z, Y, X go to the left.
        out[name] = xr.Variable(("beam", "time"), data, attrs=dict(attrs))
    for label in labels:
        if label in _TIME_LABELS or _BEAM_LABEL.match(label):
            continue
        if label in _HEADER_FIELDS:
            name, attrs = _HEADER_FIELDS[label]
            attrs = dict(attrs)
        else:
            name = names.unknown(label)
            attrs = contract.cf_attrs(name, what="header field", label=label)
            unknown.append(label)
        data = np.array([p.header.get(label, np.nan) for p in profiles], dtype=np.float64)
        out[name] = xr.Variable("time", data, attrs=attrs)
    if unknown:
        listing = ", ".join(map(repr, unknown))
        report.notes.append(f"header labels of unknown meaning kept raw: {listing}")
    return out, beams


def _body_variables(
    profiles: Sequence[_Profile],
    heights: np.ndarray,
    settings: _Settings,
    names: _Names,
    report: ReadReport,
) -> dict[str, xr.Variable]:
    columns: list[str] = []
    for p in profiles:
        columns.extend(c for c in p.columns if c not in columns)
    grids = {c: np.full((len(profiles), heights.size), np.nan) for c in columns}
    for k, p in enumerate(profiles):
        idx = np.searchsorted(heights, p.heights + settings.antenna_height_m)
        for c, values in p.columns.items():
            grids[c][k, idx] = values
    out: dict[str, xr.Variable] = {}
    unknown = []
    for c in columns:
        if c in _BODY_FIELDS:
            name, scaled, attrs = _BODY_FIELDS[c]
            data = grids[c] * settings.speed_factor if scaled else grids[c]
            if name == "wind_from_direction":
                data = from_direction(data, report, "DIR")
            attrs = dict(attrs)
        else:
            name, data = names.unknown(c), grids[c]
            attrs = contract.cf_attrs(name, what="body column", label=c)
            unknown.append(c)
        out[name] = xr.Variable(("time", "height"), data, attrs=attrs)
    if unknown:
        listing = ", ".join(map(repr, unknown))
        report.notes.append(f"body columns of unknown meaning kept raw: {listing}")
    return out


def _add_components(ds: xr.Dataset) -> None:
    """Add eastward/northward wind from speed and direction (meteorological convention)."""
    if "wind_speed" not in ds or "wind_from_direction" not in ds:
        return
    north, east = contract.wind_components(
        ds["wind_speed"].values, ds["wind_from_direction"].values
    )
    comment = "derived: u = -SPEED sin(DIR), v = -SPEED cos(DIR) (DIR = direction the wind is from)"
    dims = ("time", "height")
    ds["eastward_wind"] = xr.Variable(
        dims, east, contract.cf_attrs("eastward_wind", comment=comment)
    )
    ds["northward_wind"] = xr.Variable(
        dims, north, contract.cf_attrs("northward_wind", comment=comment)
    )


def _time_step_s(times: np.ndarray) -> float | None:
    t = np.unique(times)
    if t.size < 2:
        return None
    return float(np.median(np.diff(t)) / np.timedelta64(1, "s"))


def _time_attrs(ds: xr.Dataset, offset: float) -> float | None:
    step = _time_step_s(ds["time"].values)
    length = (
        f"blocks are about {step:g} s long (median time step)"
        if step is not None
        else "block length unknown (a single block)"
    )
    ds["time"].attrs["comment"] = (
        "time stamp of the block header (MONTH DAY YEAR HOUR MIN), local SoDAR clock converted "
        f"to UTC with utc_offset = {offset:+g} h (local = UTC + offset). Remtech does not "
        f"document whether it marks the start or the end of the averaging block; {length}."
    )
    cell = "time: mean"
    if step is not None:
        cell += f" (interval: {step:g} s comment: block length estimated from the time step)"
    for name in (*_HORIZONTAL, *_VERTICAL, "echo_strength"):
        if name in ds:
            ds[name].attrs["cell_methods"] = cell
    for name in ("sigma_u", "sigma_v", "sigma_w"):
        if name in ds:
            ds[name].attrs["cell_methods"] = cell.replace("mean", "standard_deviation", 1)
    return step


# --------------------------------------------------------------------------- QC


def _tested_beams(ds: xr.Dataset, wanted: Sequence[int] | None, where: str | None) -> list[int]:
    beams = [int(b) for b in ds["beam"].values]
    if wanted is not None:
        missing = sorted(set(wanted) - set(beams))
        if missing:
            raise ConfigError(f"QC beams {missing} are not in the file (beams {beams})", path=where)
        return sorted(set(wanted))
    active = np.zeros(len(beams), dtype=bool)
    for name in ("validations", "beam_snr"):
        if name in ds:
            active |= np.asarray((ds[name] > 0).any("time"))
    return [b for b, a in zip(beams, active, strict=True) if a] or beams


def _profile_test(ds: xr.Dataset, var: str, beams: Sequence[int], threshold: float) -> np.ndarray:
    values = ds[var].sel(beam=list(beams))
    return np.asarray((values < threshold).any("beam"))


def _add_profile_qc(ds: xr.Dataset, settings: _Settings, report: ReadReport) -> None:
    """Add the profile-level SNR and validation tests to the wind variables.

    Horizontal-wind variables are tested on ``qc.tilted_beams``, the vertical
    velocity on ``qc.vertical_beam``; when those are not configured, on every
    beam in use in the file (a beam with VAL or SNR above 0 in some block).
    A test whose threshold is not configured is skipped and a note says so.
    """
    qc = settings.qc
    where = settings.descriptor.path if settings.descriptor is not None else None
    tests = (
        ("profile_snr_below_threshold", "snr_min", "beam_snr", "profile SNR (SNRn, raw scale)"),
        ("few_validations", "val_min", "validations", "number of validations (VALn)"),
    )
    vertical = qc.get("vertical_beam")
    groups = (
        (_HORIZONTAL, qc.get("tilted_beams"), "tilted"),
        (_VERTICAL, [vertical] if vertical is not None else None, "vertical"),
    )
    extra: dict[str, dict[str, object]] = {}
    for meaning, key, source, what in tests:
        threshold = qc.get(key)
        if threshold is None:
            report.notes.append(
                f"QC test {meaning} not run: no qc.{key} configured in the descriptor"
            )
            continue
        if source not in ds or "beam" not in ds.coords:
            report.notes.append(f"QC test {meaning} not run: the file has no {source} values")
            continue
        for variables, wanted, role in groups:
            present = [v for v in variables if v in ds]
            if not present:
                continue
            beams = _tested_beams(ds, wanted, where)
            mask = _profile_test(ds, source, beams, float(threshold))[:, None]
            chosen = "as configured" if wanted is not None else "role unknown, all beams in use"
            text = (
                f"{what} of any of beam(s) {' '.join(map(str, beams))} ({role} beams, {chosen}) "
                f"below qc.{key} = {threshold:g}; applies to the whole profile"
            )
            for var in present:
                used = {PROFILE_THRESHOLDS[meaning]: float(threshold)}
                contract.add_qc(ds, var, {meaning: (mask, text, used)})
                attrs = extra.setdefault(f"qc_{var}", {})
                attrs[f"{meaning}_beams"] = np.array(beams, dtype=np.int32)
    for name, attrs in extra.items():
        ds[name].attrs.update(attrs)


def _count_flagged(ds: xr.Dataset) -> int:
    flagged = np.zeros(ds.sizes["time"], dtype=bool)
    for name in ds.data_vars:
        if str(name).startswith("qc_"):
            other = [d for d in ds[name].dims if d != "time"]
            flagged |= np.asarray((ds[name] != 0).any(other) if other else ds[name] != 0)
    return int(flagged.sum())


# --------------------------------------------------------------------------- public


def read_remtech_dat(
    path: str | os.PathLike[str],
    *,
    descriptor: InstrumentDescriptor | str | os.PathLike[str] | None = None,
    **options: Any,
) -> xr.Dataset:
    """Read a Remtech PA-0 / PA-X SoDAR daily ``.DAT`` file.

    Parameters
    ----------
    path : path-like
        The ``.DAT`` file (NIWE variant with ``$`` and GPS lines, or the NCCOOS
        variant without them).
    descriptor : InstrumentDescriptor or str or path-like, optional
        Instrument descriptor (object, name or YAML path). Its ``reader``
        block may set ``utc_offset_h`` (hours), ``fill_value`` (default
        -9999), ``speed_units`` (``cm/s`` default, or ``m/s``) and
        ``antenna_height_m`` (m, added to ALT; default 0); its ``qc`` block
        ``snr_min``, ``val_min`` (raw instrument scale), ``tilted_beams``
        (list of beam numbers) and ``vertical_beam``. Without a descriptor
        those defaults apply and no QC test runs.
    **options
        ``utc_offset``: hours, local = UTC + offset (e.g. ``-4`` for EDT, or
        ``"UTC-04"``); overrides the descriptor.

    Returns
    -------
    xarray.Dataset
        On ``time`` (UTC, sorted) x ``height`` (m above ground, ascending),
        with ``(beam, time)`` for per-beam profile values:

        * ``wind_speed``, ``upward_air_velocity``, ``sigma_u``, ``sigma_v``,
          ``sigma_w`` (m s-1), ``wind_from_direction`` (degree),
          ``eastward_wind``, ``northward_wind`` (m s-1, derived),
          ``echo_strength`` and ``etam`` (raw);
        * per profile: ``validations``, ``false_signal_probability``,
          ``beam_noise``, ``beam_snr`` (beam, time; raw), ``block_number``,
          ``max_ground_clutter``, ``software_version``, ``fe11`` ..
          ``fe22``, ``check_value``, ``jamming_indicator``, and where the file
          has them ``latitude``, ``longitude`` (degrees), ``antenna_roll``,
          ``antenna_pitch``, ``antenna_azimuth`` (degree),
          ``internal_temperature``, ``air_temperature`` (degC),
          ``air_pressure`` (hPa), ``relative_humidity`` (percent);
        * ``qc_<wind variable>`` with ``profile_snr_below_threshold`` and
          ``few_validations`` when their thresholds are configured.

        Labels the reader does not know are kept raw as ``remtech_<label>``.

    Raises
    ------
    DataError
        No UTC offset is known, or no block is usable.
    ConfigError
        Invalid option or descriptor.
    FormatError
        The file cannot be read.
    """
    settings = _settings(path, descriptor, options)
    report = ReadReport(path=os.fspath(path), format=FORMAT)
    data = read_bytes(path)
    lines = text_lines(data)
    unterminated = len(lines) if data and data[-1:] not in (b"\n", b"\r") else None
    blocks = _Splitter(lines, report, settings.fill_value).run()
    profiles = _profiles(blocks, report, settings.fill_value, unterminated)
    if not profiles:
        raise nothing_left(path, report, "Remtech SoDAR blocks (BL# header and body rows)")
    return _build(path, profiles, settings, report)


def _build(
    path: str | os.PathLike[str],
    profiles: Sequence[_Profile],
    settings: _Settings,
    report: ReadReport,
) -> xr.Dataset:
    offset = _dt.timedelta(hours=settings.utc_offset_h)
    times = [p.time - offset for p in profiles]
    heights = np.unique(np.concatenate([p.heights for p in profiles])) + settings.antenna_height_m
    names = _Names()
    header, beams = _header_variables(profiles, names, report)
    body = _body_variables(profiles, heights, settings, names, report)
    coords: dict[str, xr.Variable] = {
        "time": contract.time_coord(times),
        "height": contract.height_coord(
            heights,
            comment=(
                "ALT column (gate height above the antenna, top-down in the file) plus "
                f"reader.antenna_height_m = {settings.antenna_height_m:g} m"
            ),
        ),
    }
    if beams:
        coords["beam"] = xr.Variable(
            "beam",
            np.array(beams, dtype=np.int32),
            attrs=contract.cf_attrs("beam", labels="n of VALn, SNRn ..."),
        )
    ds = xr.Dataset({**body, **header}, coords=coords)
    _add_components(ds)
    ds.attrs = _global_attrs(path, ds, settings)
    ds = sort_and_dedupe_time(ds, report)
    step = _time_attrs(ds, settings.utc_offset_h)
    if step is not None:
        ds.attrs["time_coverage_resolution"] = f"PT{step:g}S"
    _add_profile_qc(ds, settings, report)
    if any(v in ds for v in ("sigma_u", "sigma_v", "sigma_w")):
        report.notes.append(
            "SW SU SV read as cm/s like SPEED and W (units not documented; see their comments)"
        )
    report.records_read = int(ds.sizes["time"])
    report.records_flagged = _count_flagged(ds)
    desc = settings.descriptor
    ds = contract.station_layout(
        ds,
        "timeSeriesProfile",
        station_id=desc.id if desc is not None else "remtech-sodar",
        site=desc.site if desc is not None else None,
    )
    return report.apply(ds)


def _global_attrs(
    path: str | os.PathLike[str], ds: xr.Dataset, settings: _Settings
) -> dict[str, object]:
    desc = settings.descriptor
    instrument = (
        f"{desc.make} {desc.model} SoDAR ({desc.name})" if desc is not None else "Remtech SoDAR"
    )
    source = instrument
    if "software_version" in ds:
        versions = np.unique(ds["software_version"].values)
        versions = versions[np.isfinite(versions)]
        if versions.size:
            source += ", software version SOFTW " + ", ".join(f"{v:g}" for v in versions)
    extra: dict[str, object] = {}
    if desc is not None:
        extra["windval_instrument"] = desc.id
    return contract.global_attrs(
        title=f"{instrument} wind profiles from {Path(path).name}",
        source=source,
        raw_files=[Path(path).name],
        history=(
            f"read with windval reader {FORMAT}; local clock converted to UTC with "
            f"utc_offset {settings.utc_offset_h:+g} h"
        ),
        featureType="timeSeriesProfile",
        **extra,
    )


READER = Reader(
    name=FORMAT,
    description="Remtech PA-0/PA-X SoDAR daily .DAT file (BL# blocks; NIWE or NCCOOS variant)",
    sniff=sniff_remtech_dat,
    read=read_remtech_dat,
    instrument=DEFAULT_DESCRIPTOR,
    extensions=(".dat",),
    options=dict(_OPTIONS),
)
