"""Fast, vectorised reader for ArduPilot DataFlash binary logs (``.bin``/``.BIN``).

A DataFlash log is a concatenation of messages ``A3 95 <id> <payload>``; the payload layout of
each ``id`` is declared by an ``FMT`` record (id 128) that may appear anywhere before the first
message of that id, and an id may be re-defined later in the file.  :func:`read_dataflash`

1. finds every ``A3 95`` pair with numpy (one pass over the bytes),
2. registers the FMT records by file position (interleaved FMTs and re-definitions of an id are
   honoured: a message uses the latest FMT of its id written *before* it),
3. links each header to the header that its declared length points at, and keeps the chain of
   messages that tiles the file (vectorised; a short Python walk over the header index is used
   only when the file is damaged), resynchronising after corruption,
4. decodes every message type in one step: a gather of that type's records into an ``(m, length)``
   byte matrix viewed through a numpy structured dtype.  No per-message ``struct`` unpacking.

Scaling (``scaling="si"``, the default)
---------------------------------------
* Format characters ``c C e E`` are raw x 0.01 and ``L`` is raw x 1e-7, computed exactly as
  pymavlink does (``raw / 100.0`` and ``raw / 1e7`` in float64).
* When the log carries ``FMTU``/``UNIT``/``MULT`` (Copter >= 3.5/3.6) the FMTU multiplier is
  applied to the *raw stored value* of every other numeric field (``h``/``f``/``I``...), which
  pymavlink never does.  For ``c C e E L`` the implied centi/1e-7 is the multiplier: it is never
  applied twice (a ``c`` field with multiplier ``B`` is raw x 0.01).  When the FMTU multiplier of
  such a field contradicts its format character (e.g. Plane ``DSTL.Lat`` is ``L`` with ``0``) the
  format character wins and a warning is added to the report.
* Integer fields whose unit is seconds (``TimeUS``, ``TimeMS``, ``GPS.GMS``, ``GPA.SMS``,
  ``GPA.Delta``, ``MAG.S``, ``TSYN.RTT`` ...) keep their exact integer storage (``TimeUS`` as int64
  microseconds); :attr:`DataFlashLog.units` says ``"us"``/``"ms"`` and :meth:`DataFlashLog.seconds`
  converts to float seconds.
* ``scaling="pymavlink"`` reproduces pymavlink's values everywhere; ``scaling="raw"`` returns the
  stored integers/floats untouched.

Where ``scaling="si"`` differs from pymavlink (verified on the Copter 3.6.4 sample)
----------------------------------------------------------------------------------
Fields whose FMTU multiplier pymavlink ignores; here value = pymavlink value x multiplier:

* ``CTUN.TAlt`` (``f``, B), ``CTUN.DCRt``, ``CTUN.CRt`` (``h``, B: cm/s -> m/s)
* ``RATE.ADes``, ``RATE.A`` (``f``, B: cm/s/s -> m/s/s)
* ``PSC.TPX TPY PX PY TVX TVY VX VY TAX TAY AX AY`` (``f``, B: cm -> m ...)
* ``NKF2/NKF7/XKF2/XKF7 .MN ME MD MX MY MZ`` and ``NKF3/NKF8/XKF3/XKF8 .IMX IMY IMZ``
  (``h``, C: mGauss -> Gauss)
* ``MAG/MAG2/MAG3 .MagX MagY MagZ OfsX OfsY OfsZ MOfsX MOfsY MOfsZ`` (``h``, C)
* ``CMD.Lat``, ``CMD.Lng`` (``f``, G: 1e-7 deg -> deg), ``PM.Load`` (``H``, A)
* any other field the log's FMTU gives a multiplier for, e.g. ``BAT.EnrgTot`` (``/`` = 3600),
  ``IMT.DelT`` (F), ``ATUN.Targ``, ``PRX.*``, ``BCN.*``.

Other differences, independent of scaling:

* ``M`` (flight mode) is uint8; pymavlink unpacks it as int8 (differs only for values >= 128).
* ``a`` is an ``(m, 32)`` int16 array instead of one ``array.array('h')`` per message.
* Strings are cut at the first NUL *before* decoding (UTF-8, else Latin-1); pymavlink decodes
  the whole field first, so it differs only if bytes after the NUL are not valid UTF-8 and the
  text before it is non-ASCII.
* Resynchronisation after corruption only accepts ``A3 95 <known id>`` when the header that the
  message's length points at is also valid (or is the end of the file); pymavlink accepts the first
  known id.  On undamaged files both read exactly the same messages.

Units come from each log's own UNIT table (letters changed meaning between firmware versions:
``'U'`` is ``"us"`` in Copter 3.6 but ``"deglongitude"`` in 4.x; the 3.6 table even defines
``'U'`` twice).  A letter defined with several labels is resolved per field: latitude/longitude
style fields (format ``L`` or multiplier 1e-7) get the ``deg...`` label, the others the last
non-degree label.
"""

from __future__ import annotations

import bisect
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
from numpy.lib.stride_tricks import as_strided

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = [
    "DataFlashError",
    "DataFlashLog",
    "DataFlashReport",
    "FORMAT_CHARS",
    "MessageFormat",
    "ParamChange",
    "Scaling",
    "field_scale",
    "format_dtype",
    "read_dataflash",
    "sniff_dataflash",
    "STRING_CHARS",
]

Scaling = Literal["si", "pymavlink", "raw"]


class DataFlashError(ValueError):
    """The bytes are not a readable DataFlash log.

    Attributes
    ----------
    message : str
    path : str or None
    """

    def __init__(self, message: str, path: str | os.PathLike[str] | None = None) -> None:
        self.message = message
        self.path = os.fspath(path) if path is not None else None
        super().__init__(message if self.path is None else f"{self.path}: {message}")


HEADER = b"\xa3\x95"
HEAD1, HEAD2 = 0xA3, 0x95
FMT_ID = 0x80
FMT_LENGTH = 89
META_NAMES = frozenset({"FMT", "FMTU", "UNIT", "MULT"})

#: Format character -> numpy dtype of the stored value (little-endian, packed).
FORMAT_CHARS: dict[str, Any] = {
    "a": ("<i2", (32,)),
    "b": "<i1",
    "B": "<u1",
    "c": "<i2",
    "C": "<u2",
    "d": "<f8",
    "e": "<i4",
    "E": "<u4",
    "f": "<f4",
    "g": "<f2",
    "h": "<i2",
    "H": "<u2",
    "i": "<i4",
    "I": "<u4",
    "L": "<i4",
    "M": "<u1",
    "n": "S4",
    "N": "S16",
    "q": "<i8",
    "Q": "<u8",
    "Z": "S64",
}
_CHAR_SIZE = {ch: np.dtype(dt).itemsize for ch, dt in FORMAT_CHARS.items()}
#: Scaling implied by the format character alone (what pymavlink applies).
CHAR_SCALE = {"c": 0.01, "C": 0.01, "e": 0.01, "E": 0.01, "L": 1e-7}
STRING_CHARS = frozenset("nNZ")
_INTEGER_CHARS = frozenset("bBhHiIqQcCeELM")
_UNSCALED_CHARS = STRING_CHARS | {"a", "M"}
_MULT_NONE = frozenset("-?")  # '-' no multiplier, '?' unknown: keep format-char scaling
_PREFIX = {1e-9: "n", 1e-6: "u", 1e-3: "m", 1e-2: "c", 1e-1: "d", 1e2: "h", 1e3: "k"}


# --------------------------------------------------------------------------------------------
# public data classes


@dataclass(frozen=True)
class MessageFormat:
    """Layout of one message type, from its FMT record.

    Attributes
    ----------
    type_id : int
        Message id (third header byte).  Ids are not stable across firmware versions.
    name : str
        Message name (``"ATT"``, ``"GPS2"`` ...).
    length : int
        Record length in bytes **including** the 3-byte header.
    format : str
        Format characters, one per column (see :data:`FORMAT_CHARS`).
    columns : tuple of str
        Column names (made unique and non-empty if the FMT was malformed).
    unit_ids, mult_ids : str
        FMTU letters per column (empty when the log has no FMTU for this type).
    decodable : bool
        False when the format uses unknown characters or is longer than ``length``.
    """

    type_id: int
    name: str
    length: int
    format: str
    columns: tuple[str, ...]
    unit_ids: str = ""
    mult_ids: str = ""
    decodable: bool = True


class ParamChange(NamedTuple):
    """A parameter whose value changed after it was first logged."""

    time_us: int
    name: str
    old: float
    new: float


@dataclass
class DataFlashReport:
    """What the reader found and skipped.

    ``bytes_read + bytes_skipped + truncated_tail_bytes == bytes_total`` always holds.

    Attributes
    ----------
    bytes_total : int
        Size of the input, bytes.
    bytes_read : int
        Bytes in complete messages that were accepted.
    bytes_skipped : int
        Bytes not part of any accepted message (garbage, damaged or unknown-id messages),
        excluding the truncated tail.
    resyncs : int
        Number of times the reader had to search for the next valid header (a garbage prefix
        counts as one).
    truncated_tail_bytes : int
        Bytes of the incomplete last message (header of a known type but the file ends first).
    unknown_id_bytes : int
        Part of ``bytes_skipped`` that starts at ``A3 95 <id>`` with no FMT for ``id`` yet.
    messages_per_type : dict
        Number of accepted messages per message name (all types, even if not decoded).
    skipped_regions : list of (offset, length)
        Byte ranges that were skipped (not including the truncated tail).
    format_redefinitions : int
        FMT records that changed the layout of an already defined id.
    warnings : list of str
        Non-fatal oddities (conflicting multipliers, undecodable formats ...).
    """

    bytes_total: int = 0
    bytes_read: int = 0
    bytes_skipped: int = 0
    resyncs: int = 0
    truncated_tail_bytes: int = 0
    unknown_id_bytes: int = 0
    messages_per_type: dict[str, int] = field(default_factory=dict)
    skipped_regions: list[tuple[int, int]] = field(default_factory=list)
    format_redefinitions: int = 0
    warnings: list[str] = field(default_factory=list)

    @property
    def messages_total(self) -> int:
        """Total number of accepted messages."""
        return sum(self.messages_per_type.values())


@dataclass
class DataFlashLog:
    """Decoded DataFlash log.

    Attributes
    ----------
    messages : dict
        ``messages[name][column]`` is a 1-D numpy array with one value per message, in file
        order (``a`` columns are ``(m, 32)`` int16).  Instance messages (``GPS2``, ``IMU2``) keep
        their own names.  ``TimeUS`` is int64 microseconds since boot.
    formats : dict
        :class:`MessageFormat` per message name (the last definition if it was re-defined).
    units : dict
        ``units[name][column]``: unit of the values *as returned in* ``messages`` (derived from the
        log's UNIT/MULT tables and the scaling applied, e.g. ``"m/s"``, ``"us"``, ``"cm/s"`` with
        ``scaling="pymavlink"``).  Empty for logs without FMTU.
    multipliers : dict
        ``multipliers[name][column]``: the log's MULT factor (raw -> UNIT label), only for
        columns with a real multiplier (not ``-``/``?``).
    scales : dict
        ``scales[name][column]``: factor applied to the stored value (value = raw x scale).
    offsets : dict
        ``offsets[name]``: byte offset of each message's header in the file (int64).
    params : dict
        Parameter values from PARM (last value wins).
    param_changes : list of ParamChange
        Parameters whose value changed after they were first logged.
    text : list of (int, str)
        ``(TimeUS, Message)`` of every MSG message.
    unit_table, mult_table : dict
        The log's UNIT (letter -> label) and MULT (letter -> factor) tables.
    report : DataFlashReport
        Counts of bytes read, skipped and truncated.
    path : str or None
        Source file, if read from a path.
    scaling : str
        Scaling convention used (``"si"``, ``"pymavlink"`` or ``"raw"``).
    """

    messages: dict[str, dict[str, np.ndarray]]
    formats: dict[str, MessageFormat]
    units: dict[str, dict[str, str]]
    multipliers: dict[str, dict[str, float]]
    scales: dict[str, dict[str, float]]
    offsets: dict[str, np.ndarray]
    params: dict[str, float]
    param_changes: list[ParamChange]
    text: list[tuple[int, str]]
    unit_table: dict[str, str]
    mult_table: dict[str, float]
    report: DataFlashReport
    path: str | None = None
    scaling: str = "si"

    def __getitem__(self, name: str) -> dict[str, np.ndarray]:
        return self.messages[name]

    def __contains__(self, name: object) -> bool:
        return name in self.messages

    @property
    def names(self) -> list[str]:
        """Names of the decoded message types, sorted."""
        return sorted(self.messages)

    def seconds(self, name: str, column: str = "TimeUS") -> np.ndarray:
        """Return a time column of ``name`` as float64 seconds.

        Parameters
        ----------
        name : str
            Message name.
        column : str, default ``"TimeUS"``
            Time column; its unit comes from the log's multiplier, else from the suffix
            (``...US`` microseconds, ``...MS`` milliseconds).

        Returns
        -------
        numpy.ndarray
            Time, s (float64).
        """
        values = self.messages[name][column]
        scale = self.scales.get(name, {}).get(column, 1.0)
        mult = self.multipliers.get(name, {}).get(column)
        if mult is not None and mult != scale:
            factor = mult / scale
        elif column.upper().endswith("US"):
            factor = 1e-6
        elif column.upper().endswith("MS"):
            factor = 1e-3
        else:
            factor = 1.0
        return _apply_scale(values, factor)

    def dataframe(self, name: str, *, time_index: bool = False) -> pd.DataFrame:
        """Return message ``name`` as a :class:`pandas.DataFrame`.

        Parameters
        ----------
        name : str
            Message name.
        time_index : bool, default False
            Index the frame by ``TimeUS`` converted to seconds (named ``"time_s"``).

        Returns
        -------
        pandas.DataFrame
            One column per field; ``a`` arrays are split into ``col[0]`` ... ``col[31]``.
        """
        import pandas as pd

        data: dict[str, np.ndarray] = {}
        for col, values in self.messages[name].items():
            if values.ndim == 2:
                for i in range(values.shape[1]):
                    data[f"{col}[{i}]"] = values[:, i]
            else:
                data[col] = values
        frame = pd.DataFrame(data)
        if time_index and "TimeUS" in self.messages[name]:
            frame.index = pd.Index(self.seconds(name), name="time_s")
        return frame


# --------------------------------------------------------------------------------------------
# public helpers


def sniff_dataflash(head: bytes) -> bool:
    """Return True when ``head`` looks like the start of a DataFlash binary log.

    Parameters
    ----------
    head : bytes
        The first bytes of a file (at least 5; 16 or more make the check stricter).

    Returns
    -------
    bool
        True if ``head`` starts with an FMT record ``A3 95 80`` of length 89 whose name is
        printable ASCII.
    """
    head = bytes(head[:16])
    if len(head) < 5 or head[:3] != b"\xa3\x95\x80" or head[4] != FMT_LENGTH:
        return False
    name = head[5:9].split(b"\0", 1)[0]
    return len(head) < 9 or (len(name) > 0 and all(0x20 < ch < 0x7F for ch in name))


def format_dtype(format_chars: str, columns: Iterable[str], length: int | None = None) -> np.dtype:
    """Return the numpy structured dtype of one whole record (header included).

    Parameters
    ----------
    format_chars : str
        Format characters (see :data:`FORMAT_CHARS`).
    columns : iterable of str
        Unique column names, one per format character.
    length : int, optional
        Record length including the 3-byte header, bytes; default: header + payload size.

    Returns
    -------
    numpy.dtype
        Fields at their packed offsets (starting at byte 3), ``itemsize == length``.
    """
    names, formats, offsets = [], [], []
    offset = 3
    for ch, col in zip(format_chars, columns, strict=True):
        names.append(col)
        formats.append(FORMAT_CHARS[ch])
        offsets.append(offset)
        offset += _CHAR_SIZE[ch]
    itemsize = offset if length is None else length
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": itemsize})


def field_scale(
    char: str,
    mult: float | None,
    unit: str = "",
    scaling: Scaling = "si",
) -> tuple[float, bool]:
    """Return the factor applied to a stored value, and whether the multiplier conflicted.

    Parameters
    ----------
    char : str
        Format character of the field.
    mult : float or None
        The field's FMTU multiplier (None when absent, ``-`` or ``?``).
    unit : str
        The field's unit label (used to keep integer time fields integer).
    scaling : {"si", "pymavlink", "raw"}
        Convention (see module docstring).

    Returns
    -------
    scale : float
        Physical value = stored value x ``scale``.
    conflict : bool
        True when ``mult`` contradicts the scaling implied by a ``c C e E L`` character.
    """
    if char in _UNSCALED_CHARS or scaling == "raw":
        return 1.0, False
    char_scale = CHAR_SCALE.get(char)
    if scaling == "pymavlink" or mult is None:
        return (1.0 if char_scale is None else char_scale), False
    if char_scale is not None:
        return char_scale, not math.isclose(mult, char_scale, rel_tol=1e-6)
    if char in _INTEGER_CHARS and unit == "s":
        return 1.0, False
    return mult, False


# --------------------------------------------------------------------------------------------
# reading


def read_dataflash(
    source: str | os.PathLike[str] | bytes | bytearray | memoryview,
    *,
    types: Iterable[str] | None = None,
    scaling: Scaling = "si",
) -> DataFlashLog:
    """Read an ArduPilot DataFlash binary log.

    Parameters
    ----------
    source : path or bytes
        File to read, or its content.
    types : iterable of str, optional
        Message names to decode (default: all).  FMT/FMTU/UNIT/MULT/PARM/MSG are always parsed
        for the metadata; every type is always counted in the report.
    scaling : {"si", "pymavlink", "raw"}, default "si"
        ``"si"``: format-char scaling plus the log's FMTU multipliers (see module docstring);
        ``"pymavlink"``: format-char scaling only, identical to pymavlink; ``"raw"``: stored values.

    Returns
    -------
    DataFlashLog
        Decoded messages, formats, units, parameters, text and a :class:`DataFlashReport`.

    Raises
    ------
    DataFlashError
        If the bytes are not a DataFlash log (no FMT record) or no complete data message remains.
    OSError
        If ``source`` is a path that cannot be read.
    """
    if scaling not in ("si", "pymavlink", "raw"):
        raise ValueError(f"scaling must be 'si', 'pymavlink' or 'raw', not {scaling!r}")
    path: str | None = None
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source) if not isinstance(source, bytes) else source
    else:
        path = os.fspath(source)
        data = Path(path).read_bytes()
    wanted = None if types is None else ({types} if isinstance(types, str) else set(types))
    return _read(data, wanted, scaling, path)


def _read(data: bytes, wanted: set[str] | None, scaling: Scaling, path: str | None) -> DataFlashLog:
    u8 = np.frombuffer(data, dtype=np.uint8)
    pos = _find_headers(u8)
    ids = u8[pos + 2] if pos.size else np.zeros(0, np.uint8)
    fmts, fmt_pos = _scan_formats(u8, pos[ids == FMT_ID])
    chain, flen, fidx, walk = _walk_with_formats(pos, ids, u8, fmts, fmt_pos)
    if not any(mf.type_id >= 0 for mf in fmts[1:]):
        raise DataFlashError("no FMT record found: not an ArduPilot DataFlash binary log", path)
    report = _make_report(u8.size, pos, flen, chain, walk)
    groups = _group_by_format(pos[chain], fidx[chain])
    counts: dict[str, int] = {}
    for i, offs in groups.items():
        counts[fmts[i].name] = counts.get(fmts[i].name, 0) + offs.size
    report.messages_per_type = dict(sorted(counts.items()))
    if not any(name not in META_NAMES for name in counts):
        raise DataFlashError("no complete data message found in the DataFlash log", path)
    report.format_redefinitions = _count_redefinitions(fmts)
    log = _decode_all(u8, fmts, fmt_pos, groups, wanted, scaling, report, path)
    report.warnings[:] = list(dict.fromkeys(report.warnings))
    return log


# --------------------------------------------------------------------------------------------
# header scan and FMT registry


def _find_headers(u8: np.ndarray) -> np.ndarray:
    """Return the offsets (int64) of every ``A3 95`` pair that leaves room for an id byte."""
    if u8.size < 3:
        return np.zeros(0, np.int64)
    hits = np.flatnonzero(u8[:-2] == HEAD1)
    return hits[u8[hits + 1] == HEAD2].astype(np.int64, copy=False)


_FMT_DTYPE = format_dtype("BBnNZ", ("Type", "Length", "Name", "Format", "Columns"))
_DISABLED = MessageFormat(-1, "", 0, "", (), "", "", False)
_BUILTIN_FMT = MessageFormat(
    FMT_ID, "FMT", FMT_LENGTH, "BBnNZ", ("Type", "Length", "Name", "Format", "Columns")
)


def _scan_formats(u8: np.ndarray, cand: np.ndarray) -> tuple[list[MessageFormat], np.ndarray]:
    """Parse every plausible FMT record.

    Returns
    -------
    formats : list of MessageFormat
        ``formats[0]`` is the built-in FMT layout; the others in file order.
    positions : ndarray
        File offset of each entry of ``formats`` (-1 for the built-in).
    """
    formats = [_BUILTIN_FMT]
    positions = [-1]
    cand = cand[cand + FMT_LENGTH <= u8.size]
    if cand.size:
        rec = _gather(u8, cand, FMT_LENGTH).view(_FMT_DTYPE)[:, 0]
        rows = zip(
            cand.tolist(),
            rec["Type"].tolist(),
            rec["Length"].tolist(),
            rec["Name"].tolist(),
            rec["Format"].tolist(),
            rec["Columns"].tolist(),
            strict=True,
        )
        for p, type_id, length, name, fmt, cols in rows:
            mf = _make_format(type_id, length, name, fmt, cols)
            if mf is not None:
                formats.append(mf)
                positions.append(p)
    return formats, np.asarray(positions, dtype=np.int64)


def _printable(raw: bytes, extra: bytes = b"") -> str | None:
    text = raw.split(b"\0", 1)[0]
    if any(not (0x20 < ch < 0x7F) and ch not in extra for ch in text):
        return None
    return text.decode("ascii")


def _make_format(
    type_id: int, length: int, name_b: bytes, fmt_b: bytes, cols_b: bytes
) -> MessageFormat | None:
    """Validate one FMT record; return None if it is implausible (likely a false header)."""
    name = _printable(name_b)
    fmt = _printable(fmt_b)
    cols = _printable(cols_b, extra=b" ")
    if not name or fmt is None or cols is None or length < 3 or type_id == FMT_ID:
        return None
    decodable = all(ch in FORMAT_CHARS for ch in fmt)
    if decodable and 3 + sum(_CHAR_SIZE[ch] for ch in fmt) > length:
        decodable = False
    return MessageFormat(
        type_id, name, length, fmt, _unique_columns(cols, len(fmt)), "", "", decodable
    )


def _unique_columns(cols: str, count: int) -> tuple[str, ...]:
    names = [c.strip() for c in cols.split(",")] if cols else []
    names = (names + [""] * count)[:count]
    out: list[str] = []
    for i, c in enumerate(names):
        c = c or f"field{i}"
        base, k = c, 1
        while c in out:
            c, k = f"{base}_{k}", k + 1
        out.append(c)
    return tuple(out)


def _count_redefinitions(fmts: list[MessageFormat]) -> int:
    seen: dict[int, MessageFormat] = {}
    count = 0
    for mf in fmts[1:]:
        if mf.type_id < 0:
            continue
        old = seen.get(mf.type_id)
        if old is not None and (old.name, old.format, old.columns, old.length) != (
            mf.name,
            mf.format,
            mf.columns,
            mf.length,
        ):
            count += 1
        seen[mf.type_id] = mf
    return count


def _lengths(
    pos: np.ndarray,
    ids: np.ndarray,
    fmts: list[MessageFormat],
    fmt_pos: np.ndarray,
    use: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Length and format index of every header, from the latest FMT of its id before it.

    Returns
    -------
    flen : ndarray of int64
        Record length (0 when the id has no FMT before this header).
    fidx : ndarray of int32
        Index into ``fmts`` (-1 when unknown; 0 for FMT records).
    """
    by_id: dict[int, list[int]] = {}
    for i in np.flatnonzero(use[1:]) + 1:
        by_id.setdefault(fmts[i].type_id, []).append(int(i))
    table = np.full(256, -1, dtype=np.int32)
    first = np.full(256, np.iinfo(np.int64).max, dtype=np.int64)
    table[FMT_ID], first[FMT_ID] = 0, -1
    multi = []
    for type_id, idx in by_id.items():
        table[type_id], first[type_id] = idx[0], fmt_pos[idx[0]]
        if len(idx) > 1:
            multi.append((type_id, idx))
    fidx = table[ids]
    fidx[pos <= first[ids]] = -1  # used before its FMT: unknown at that point
    for type_id, idx in multi:  # re-defined ids: the latest FMT before each header
        sel = np.flatnonzero(ids == type_id)
        starts = fmt_pos[idx]
        k = np.searchsorted(starts, pos[sel], side="left") - 1
        fidx[sel] = np.where(k >= 0, np.asarray(idx, dtype=np.int32)[np.maximum(k, 0)], -1)
    lengths = np.asarray([mf.length for mf in fmts] + [0], dtype=np.int64)
    return lengths[fidx], fidx


# --------------------------------------------------------------------------------------------
# walking the message chain


@dataclass
class _Walk:
    chain: np.ndarray  # indices into the header arrays, in file order
    skipped: list[tuple[int, int]]
    resyncs: int
    tail: int  # bytes of the truncated last message


def _walk_with_formats(
    pos: np.ndarray, ids: np.ndarray, u8: np.ndarray, fmts: list[MessageFormat], fmt_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, _Walk]:
    """Walk the log, dropping FMT records that turn out not to lie on the message chain.

    A plausible-looking FMT inside another message's payload would otherwise define a bogus
    length; the walk is repeated without such records until the set is stable (1-2 rounds).
    """
    use = np.ones(len(fmts), dtype=bool)
    fmt_hdr = np.searchsorted(pos, fmt_pos[1:])
    for _ in range(4):
        flen, fidx = _lengths(pos, ids, fmts, fmt_pos, use)
        walk = _walk(pos, flen, u8)
        on_chain = np.zeros(pos.size, dtype=bool)
        on_chain[walk.chain] = True
        new_use = use.copy()
        new_use[1:] &= on_chain[fmt_hdr]
        if np.array_equal(new_use, use):
            break
        use = new_use
    used = np.zeros(len(fmts), dtype=bool)
    used[fidx[fidx >= 0]] = True
    for i in np.flatnonzero(~use & ~used):
        fmts[i] = _DISABLED
    return walk.chain, flen, fidx, walk


def _walk(pos: np.ndarray, flen: np.ndarray, u8: np.ndarray, *, fast: bool = True) -> _Walk:
    """Find the chain of messages that tiles the file, resyncing after damage.

    A header is *complete* if its id has a format and the record fits in the file.  From a
    complete header the chain continues at ``pos + length``.  After a break the walk resumes
    at the first complete header whose own successor is a valid header (or end of file, or a
    truncated last message).  The message just before a break is kept unless such a resync
    point lies inside it (then its header was damaged, e.g. a corrupted id whose length
    swallows intact messages, and it is dropped).
    """
    nc, n = pos.size, u8.size
    end = pos + flen
    empty = np.zeros(0, np.int64)
    if nc == 0:
        return _finish_walk(empty, [], 0, pos, flen, end, u8)
    known = flen > 0
    complete = known & (end <= n)
    j = _successor(pos, end)
    jc = np.minimum(j, nc - 1)
    at_header = (j < nc) & (pos[jc] == end) & complete
    next_ok = at_header & complete[jc]
    next_tail = at_header & known[jc] & ~complete[jc]
    good = next_ok | next_tail | (complete & (end == n))
    gidx = np.flatnonzero(good)
    if gidx.size == 0:
        return _finish_walk(empty, [], 0, pos, flen, end, u8)
    if fast:
        chain = _fast_chain(gidx, complete, next_ok, jc, pos, end)
        if chain is not None:
            g0 = int(pos[gidx[0]])
            skipped = [(0, g0)] if g0 > 0 else []
            return _finish_walk(chain, skipped, int(g0 > 0), pos, flen, end, u8)
    return _slow_chain(gidx, good, next_ok, jc, pos, flen, end, u8)


def _successor(pos: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Index of the first header at or after ``end`` (usually simply the next header)."""
    j = np.arange(1, pos.size + 1, dtype=np.int64)
    miss = np.flatnonzero(end[:-1] != pos[1:])
    miss = np.append(miss, pos.size - 1)
    j[miss] = np.searchsorted(pos, end[miss])
    return j


def _fast_chain(
    gidx: np.ndarray,
    complete: np.ndarray,
    next_ok: np.ndarray,
    jc: np.ndarray,
    pos: np.ndarray,
    end: np.ndarray,
) -> np.ndarray | None:
    """Vectorised chain for undamaged logs: headers with an incoming link must tile the file.

    Returns None when the candidate set is not one contiguous linked chain (damaged file, or a
    false ``A3 95`` inside a payload that happens to be linked); the caller then walks.
    """
    g0 = gidx[0]
    mask = np.zeros(pos.size, dtype=bool)
    mask[jc[next_ok]] = True
    mask &= complete
    mask[g0] = True
    chain = np.flatnonzero(mask)
    if chain[0] != g0:
        return None
    head = chain[:-1]
    if not (np.all(next_ok[head]) and np.array_equal(jc[head], chain[1:])):
        return None
    if gidx[-1] > chain[-1]:  # a resync point after the last chain start: walk instead
        return None
    return chain


def _slow_chain(
    gidx: np.ndarray,
    good: np.ndarray,
    next_ok: np.ndarray,
    jc: np.ndarray,
    pos: np.ndarray,
    flen: np.ndarray,
    end: np.ndarray,
    u8: np.ndarray,
) -> _Walk:
    """Walk link by link (Python loop over the header index; used for damaged files)."""
    nxt = np.where(next_ok, jc, -1).tolist()
    goodl = good.tolist()
    gpos = pos[gidx].tolist()
    glist = gidx.tolist()
    endl = end.tolist()
    posl = pos.tolist()
    chain: list[int] = []
    skipped: list[tuple[int, int]] = []
    resyncs = 0
    e = 0
    while True:
        r = bisect.bisect_left(gpos, e)
        if r >= len(glist):
            break
        k = glist[r]
        if posl[k] > e:
            skipped.append((e, posl[k] - e))
            resyncs += 1
        while True:
            chain.append(k)
            nk = nxt[k]
            if nk < 0:
                break
            k = nk
        if not goodl[k]:  # broken successor: is this message itself damaged?
            r = bisect.bisect_right(gpos, posl[k])
            if r < len(gpos) and gpos[r] < endl[k]:
                chain.pop()
                e = posl[k]
                continue
        e = endl[k]
    return _finish_walk(np.asarray(chain, np.int64), skipped, resyncs, pos, flen, end, u8)


def _finish_walk(
    chain: np.ndarray,
    skipped: list[tuple[int, int]],
    resyncs: int,
    pos: np.ndarray,
    flen: np.ndarray,
    end: np.ndarray,
    u8: np.ndarray,
) -> _Walk:
    """Account for the bytes after the last accepted message (truncated tail or garbage)."""
    n = u8.size
    e = int(end[chain[-1]]) if chain.size else 0
    tail = 0
    if e < n:
        first = int(np.searchsorted(pos, e))
        rest_pos, rest_len = pos[first:], flen[first:]
        trunc = np.flatnonzero((rest_len > 0) & (rest_pos + rest_len > n))
        if trunc.size:
            q = int(rest_pos[trunc[0]])
            if q > e:
                skipped.append((e, q - e))
            tail = n - q
        elif n - e <= 2 and HEADER.startswith(u8[e:].tobytes()):
            tail = n - e  # the file ends inside a header
        else:
            skipped.append((e, n - e))
    return _Walk(chain, skipped, resyncs, tail)


# --------------------------------------------------------------------------------------------
# report


def _make_report(
    n: int, pos: np.ndarray, flen: np.ndarray, chain: np.ndarray, walk: _Walk
) -> DataFlashReport:
    return DataFlashReport(
        bytes_total=n,
        bytes_read=int(flen[chain].sum()) if chain.size else 0,
        bytes_skipped=sum(length for _, length in walk.skipped),
        resyncs=walk.resyncs,
        truncated_tail_bytes=walk.tail,
        unknown_id_bytes=_unknown_id_bytes(pos, flen, walk.skipped),
        skipped_regions=walk.skipped,
    )


def _unknown_id_bytes(pos: np.ndarray, flen: np.ndarray, regions: list[tuple[int, int]]) -> int:
    """Bytes of skipped regions that start at a header whose id has no format yet."""
    total = 0
    for start, length in regions:
        stop = start + length
        lo, hi = np.searchsorted(pos, [start, stop])
        if hi <= lo:
            continue
        p = pos[lo:hi]
        nxt = np.append(p[1:], stop)
        unknown = flen[lo:hi] == 0
        total += int((nxt - p)[unknown].sum())
    return total


# --------------------------------------------------------------------------------------------
# decoding


def _gather(u8: np.ndarray, offsets: np.ndarray, length: int) -> np.ndarray:
    """Copy the records starting at ``offsets`` into an ``(m, length)`` uint8 matrix."""
    rows = as_strided(u8, shape=(u8.size - length + 1, length), strides=(1, 1), writeable=False)
    return rows[offsets]


def _group_by_format(chain_pos: np.ndarray, chain_fidx: np.ndarray) -> dict[int, np.ndarray]:
    """Offsets of the accepted messages per format index, in file order."""
    if chain_pos.size == 0:
        return {}
    small = chain_fidx.astype(np.int16) if chain_fidx.max() < 2**15 else chain_fidx
    order = np.argsort(small, kind="stable")  # radix sort for 16-bit keys
    f_sorted = chain_fidx[order]
    cuts = np.flatnonzero(np.diff(f_sorted)) + 1
    starts = np.concatenate(([0], cuts))
    stops = np.concatenate((cuts, [f_sorted.size]))
    return {int(f_sorted[a]): chain_pos[order[a:b]] for a, b in zip(starts, stops, strict=True)}


def _apply_scale(values: np.ndarray, scale: float) -> np.ndarray:
    """Return ``values x scale`` in float64, dividing by the inverse when that is exact-ish.

    Division by 100 or 1e7 (as pymavlink does) is correctly rounded, which matters for exact
    equality with pymavlink and for round-tripping.
    """
    if scale == 1.0:
        return values
    raw = values.astype(np.float64)
    if 0.0 < scale < 1.0 and math.isfinite(1.0 / scale):
        inv = 1.0 / scale
        rounded = round(inv)
        if abs(inv - rounded) <= 1e-9 * inv:
            inv = float(rounded)
        return raw / inv
    return raw * scale


def _decode_strings(raw: np.ndarray) -> np.ndarray:
    """Decode fixed-width NUL-padded byte strings to a numpy unicode array (cut at first NUL)."""
    width = raw.dtype.itemsize
    b = np.ascontiguousarray(raw).view(np.uint8).reshape(-1, width)
    after_nul = np.logical_or.accumulate(b == 0, axis=1)
    b = np.where(after_nul, np.uint8(0), b)
    s = b.view(f"S{width}").reshape(-1)
    if not (b >= 0x80).any():
        return s.astype(f"U{width}")
    out = []
    for item in s.tolist():
        try:
            out.append(item.decode("utf-8"))
        except UnicodeDecodeError:
            out.append(item.decode("latin-1"))
    return np.asarray(out, dtype=f"U{width}")


@dataclass
class _Meta:
    unit_table: dict[str, str]
    unit_alts: dict[str, list[str]]
    mult_table: dict[str, float]
    fmtu: dict[int, tuple[str, str]]  # format index -> (unit ids, mult ids)


def _decode_all(
    u8: np.ndarray,
    fmts: list[MessageFormat],
    fmt_pos: np.ndarray,
    groups: dict[int, np.ndarray],
    wanted: set[str] | None,
    scaling: Scaling,
    report: DataFlashReport,
    path: str | None,
) -> DataFlashLog:
    by_name: dict[str, list[int]] = {}
    for i in sorted(groups, key=lambda i: int(groups[i][0])):
        by_name.setdefault(fmts[i].name, []).append(i)
    meta_raw = {}
    for name in ("UNIT", "MULT", "FMTU"):
        decoded = _decode_name(u8, fmts, groups, by_name.get(name, []), None, "raw", report)
        if decoded is not None:
            meta_raw[name] = decoded
    meta = _read_meta(meta_raw, fmts, fmt_pos)
    for i, (uids, mids) in meta.fmtu.items():
        fmts[i] = replace(fmts[i], unit_ids=uids, mult_ids=mids)
    messages: dict[str, dict[str, np.ndarray]] = {}
    offsets: dict[str, np.ndarray] = {}
    units: dict[str, dict[str, str]] = {}
    mults: dict[str, dict[str, float]] = {}
    scales: dict[str, dict[str, float]] = {}
    for name, idxs in by_name.items():
        needed = wanted is None or name in wanted or name in ("PARM", "MSG")
        decoded = _decode_name(u8, fmts, groups, idxs, meta, scaling, report) if needed else None
        if decoded is None:
            continue
        cols, offs, sc, un, mu = decoded
        messages[name], offsets[name], scales[name] = cols, offs, sc
        if un:
            units[name] = un
        if mu:
            mults[name] = mu
    params, changes = _params(messages.get("PARM"))
    text = _text(messages.get("MSG"))
    for name in ("PARM", "MSG"):
        if wanted is not None and name not in wanted and name in messages:
            for d in (messages, offsets, scales, units, mults):
                d.pop(name, None)
    formats = {"FMT": fmts[0]}
    for mf in fmts[1:]:
        if mf.type_id >= 0:
            formats[mf.name] = mf  # the last definition in the file wins
    return DataFlashLog(
        messages=messages,
        formats=dict(sorted(formats.items())),
        units=units,
        multipliers=mults,
        scales=scales,
        offsets=offsets,
        params=params,
        param_changes=changes,
        text=text,
        unit_table=meta.unit_table,
        mult_table=meta.mult_table,
        report=report,
        path=path,
        scaling=scaling,
    )


def _read_meta(
    meta_raw: Mapping[str, tuple], fmts: list[MessageFormat], fmt_pos: np.ndarray
) -> _Meta:
    """Build the UNIT and MULT tables and map each FMTU to the format it describes."""
    unit_table: dict[str, str] = {}
    unit_alts: dict[str, list[str]] = {}
    mult_table: dict[str, float] = {}
    cols = meta_raw["UNIT"][0] if "UNIT" in meta_raw else {}
    if _kinds(cols, Id="iu", Label="U"):
        for uid, label in zip(cols["Id"].tolist(), cols["Label"].tolist(), strict=True):
            key = chr(int(uid) & 0xFF)
            unit_table[key] = str(label)
            alts = unit_alts.setdefault(key, [])
            if str(label) not in alts:
                alts.append(str(label))
    cols = meta_raw["MULT"][0] if "MULT" in meta_raw else {}
    if _kinds(cols, Id="iu", Mult="iuf"):
        for mid, value in zip(cols["Id"].tolist(), cols["Mult"].tolist(), strict=True):
            if math.isfinite(value):
                # logged as a float cast to double: round to 7 significant digits
                mult_table[chr(int(mid) & 0xFF)] = float(f"{value:.7g}")
    fmtu: dict[int, tuple[str, str]] = {}
    cols, offs = meta_raw["FMTU"][:2] if "FMTU" in meta_raw else ({}, None)
    if _kinds(cols, FmtType="iu", UnitIds="U", MultIds="U"):
        current = _format_lookup(fmts, fmt_pos)
        rows = zip(
            offs.tolist(),
            cols["FmtType"].tolist(),
            cols["UnitIds"].tolist(),
            cols["MultIds"].tolist(),
            strict=True,
        )
        for p, t, uids, mids in rows:
            i = current(int(t), int(p))
            if i is not None:
                fmtu[i] = (str(uids), str(mids))
    return _Meta(unit_table, unit_alts, mult_table, fmtu)


def _kinds(cols: Mapping[str, np.ndarray], **kinds: str) -> bool:
    """True if every named column exists, is 1-D and has one of the given dtype kinds."""
    return all(
        c in cols and cols[c].ndim == 1 and cols[c].dtype.kind in k for c, k in kinds.items()
    )


def _times_us(cols: Mapping[str, np.ndarray], n: int) -> list[int]:
    """``TimeUS`` as Python ints (zeros if the column is missing or not an integer)."""
    t = cols.get("TimeUS")
    if t is None or t.ndim != 1 or t.dtype.kind not in "iu":
        return [0] * n
    return t.tolist()


def _format_lookup(fmts: list[MessageFormat], fmt_pos: np.ndarray):
    """Return ``f(type_id, offset)`` -> index of the FMT in force for ``type_id`` at ``offset``."""
    defs: dict[int, tuple[list[int], list[int]]] = {}
    for i in range(1, len(fmts)):
        if fmts[i].type_id >= 0:
            starts, idx = defs.setdefault(fmts[i].type_id, ([], []))
            starts.append(int(fmt_pos[i]))
            idx.append(i)

    def current(type_id: int, offset: int) -> int | None:
        if type_id == FMT_ID:
            return 0
        if type_id not in defs:
            return None
        starts, idx = defs[type_id]
        k = bisect.bisect_left(starts, offset) - 1
        return idx[max(k, 0)]

    return current


def _decode_name(
    u8: np.ndarray,
    fmts: list[MessageFormat],
    groups: dict[int, np.ndarray],
    idxs: list[int],
    meta: _Meta | None,
    scaling: Scaling,
    report: DataFlashReport,
) -> tuple | None:
    """Decode all messages of one name (possibly several format definitions); None if none."""
    segments = []
    for i in idxs:
        mf = fmts[i]
        if not mf.decodable:
            report.warnings.append(f"{mf.name}: format {mf.format!r} cannot be decoded; skipped")
            continue
        segments.append(_decode_format(u8, mf, groups[i], meta, scaling, report))
    if len(segments) <= 1:
        return segments[0] if segments else None
    return _merge_segments(segments)


def _decode_format(
    u8: np.ndarray,
    mf: MessageFormat,
    offs: np.ndarray,
    meta: _Meta | None,
    scaling: Scaling,
    report: DataFlashReport,
) -> tuple:
    rec = _gather(u8, offs, mf.length).view(format_dtype(mf.format, mf.columns, mf.length))[:, 0]
    cols: dict[str, np.ndarray] = {}
    scales: dict[str, float] = {}
    units: dict[str, str] = {}
    mults: dict[str, float] = {}
    for k, (ch, col) in enumerate(zip(mf.format, mf.columns, strict=True)):
        unit, mult = _field_meta(mf, k, ch, meta)
        scale, conflict = field_scale(ch, mult, unit or "", scaling)
        if conflict:
            report.warnings.append(
                f"{mf.name}.{col}: multiplier {mult:g} contradicts format '{ch}'; kept {scale:g}"
            )
        cols[col] = _column(rec[col], ch, col, scale)
        if ch not in STRING_CHARS:
            scales[col] = scale
        if mult is not None:
            mults[col] = mult
        if unit:
            units[col] = _value_unit(unit, mult, scale)
    return cols, offs, scales, units, mults


def _column(raw: np.ndarray, ch: str, col: str, scale: float) -> np.ndarray:
    if ch in STRING_CHARS:
        return _decode_strings(raw)
    if ch == "Q" and col == "TimeUS":
        return raw.astype(np.int64)
    if scale == 1.0:
        return np.ascontiguousarray(raw)
    return _apply_scale(raw, scale)


def _field_meta(
    mf: MessageFormat, k: int, ch: str, meta: _Meta | None
) -> tuple[str | None, float | None]:
    """Unit label and multiplier of column ``k`` from the log's FMTU/UNIT/MULT."""
    if meta is None or (not mf.unit_ids and not mf.mult_ids):
        return None, None
    mid = mf.mult_ids[k] if k < len(mf.mult_ids) else "-"
    mult = None if mid in _MULT_NONE else meta.mult_table.get(mid)
    uid = mf.unit_ids[k] if k < len(mf.unit_ids) else "-"
    alts = meta.unit_alts.get(uid, [])
    if len(alts) > 1:
        degree_like = ch == "L" or (mult is not None and math.isclose(mult, 1e-7, rel_tol=1e-6))
        pick = [a for a in alts if a.startswith("deg") == degree_like]
        label = pick[-1] if pick else meta.unit_table.get(uid, "")
    else:
        label = meta.unit_table.get(uid, "")
    return (label or None), mult


def _value_unit(unit: str, mult: float | None, scale: float) -> str:
    """Unit of ``raw x scale`` given that ``raw x mult`` is in ``unit``."""
    if mult is None or mult == 0:
        return unit
    ratio = mult / scale
    if math.isclose(ratio, 1.0, rel_tol=1e-6):
        return unit
    for value, prefix in _PREFIX.items():
        if math.isclose(ratio, value, rel_tol=1e-6):
            return prefix + unit
    return f"{ratio:.6g} {unit}"


def _merge_segments(segments: list[tuple]) -> tuple:
    """Merge decoded segments of one name that used different format definitions."""
    offs = np.concatenate([seg[1] for seg in segments])
    order = np.argsort(offs, kind="stable")
    names: list[str] = []
    for seg in segments:
        names.extend(c for c in seg[0] if c not in names)
    cols: dict[str, np.ndarray] = {}
    for c in names:
        parts = []
        present = [seg[0][c] for seg in segments if c in seg[0]]
        proto = present[0]
        for seg in segments:
            m = seg[1].size
            if c in seg[0]:
                parts.append(seg[0][c])
            elif proto.dtype.kind == "U":
                parts.append(np.full(m, "", dtype=proto.dtype))
            else:
                parts.append(np.full((m, *proto.shape[1:]), np.nan))
        if {p.shape[1:] for p in parts} != {proto.shape[1:]}:
            continue  # incompatible shapes (e.g. 'a' vs scalar): drop the column
        try:
            cols[c] = np.concatenate(parts)[order]
        except TypeError:  # e.g. text in one definition, numbers in the other
            continue
    scales: dict[str, float] = {}
    units: dict[str, str] = {}
    mults: dict[str, float] = {}
    for seg in segments:
        scales.update(seg[2])
        units.update(seg[3])
        mults.update(seg[4])
    return cols, offs[order], scales, units, mults


def _params(parm: dict[str, np.ndarray] | None) -> tuple[dict[str, float], list[ParamChange]]:
    """Parameter values (last wins) and the changes after first appearance."""
    params: dict[str, float] = {}
    changes: list[ParamChange] = []
    if not parm or not _kinds(parm, Name="U", Value="iuf"):
        return params, changes
    names = parm["Name"].tolist()
    for t, name, value in zip(
        _times_us(parm, len(names)), names, parm["Value"].tolist(), strict=True
    ):
        value = float(value)
        old = params.get(name)
        if old is not None and not (old == value or (math.isnan(old) and math.isnan(value))):
            changes.append(ParamChange(int(t), name, old, value))
        params[name] = value
    return params, changes


def _text(msg: dict[str, np.ndarray] | None) -> list[tuple[int, str]]:
    """``(TimeUS, text)`` of the MSG messages."""
    if not msg or not _kinds(msg, Message="U"):
        return []
    texts = msg["Message"].tolist()
    return [(int(t), str(x)) for t, x in zip(_times_us(msg, len(texts)), texts, strict=True)]
