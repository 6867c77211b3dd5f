"""Write ArduPilot DataFlash binary logs (for synthetic flights from a digital twin).

The writer produces the same framing as the firmware: ``FMT`` records, then (like Copter >= 3.6)
``UNIT``, ``MULT`` and one ``FMTU`` per format, then the data messages sorted by ``TimeUS``.
Whole columns are written at once: values are converted to the stored representation with numpy,
packed into a structured array whose first three bytes are the ``A3 95 <id>`` header, and the
records of all types are interleaved in time order with one vectorised scatter.

Values are given in the same convention that :func:`windval.io.dataflash.read_dataflash` returns
(``scaling="si"`` by default): degrees for ``c``/``L`` fields (stored x100 / x1e7, rounded to
nearest), and for fields with an FMTU multiplier the physical value (e.g. ``CTUN.CRt`` in m/s is
stored as cm/s).  ``TimeUS`` is integer microseconds.

Example
-------
>>> import tempfile
>>> import numpy as np
>>> t_us = np.arange(0, 1_000_000, 100_000)
>>> roll_deg = pitch_deg = yaw_deg = np.zeros(t_us.size)
>>> w = DataFlashWriter()
>>> w.define_standard("ATT", "PARM")
>>> w.write_columns("ATT", TimeUS=t_us, Roll=roll_deg, Pitch=pitch_deg, Yaw=yaw_deg)
10
>>> w.param("MOT_THST_HOVER", 0.35)
>>> w.message("ArduCopter V3.6.4 (synthetic)")
>>> path = w.save(os.path.join(tempfile.mkdtemp(), "flight.bin"))
>>> path.name, path.stat().st_size > 0
('flight.bin', True)
"""

from __future__ import annotations

import os
import secrets
import stat
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.lib.stride_tricks import as_strided

from windval.io.dataflash.reader import (
    FMT_ID,
    FORMAT_CHARS,
    STRING_CHARS,
    MessageFormat,
    Scaling,
    field_scale,
    format_dtype,
)

__all__ = [
    "COPTER36_FORMATS",
    "COPTER41_FORMATS",
    "COPTER41_UNITS",
    "DEFAULT_MULTS",
    "DEFAULT_UNITS",
    "DataFlashWriter",
]

#: UNIT table written by default: the Copter 3.6 letters, with 'U' = deglongitude and
#: 'Y' = us as in firmware 4.x (3.6.4 logs define 'U' twice, which is ambiguous).
DEFAULT_UNITS: dict[str, str] = {
    "-": "",
    "?": "UNKNOWN",
    "A": "A",
    "d": "deg",
    "b": "B",
    "k": "deg/s",
    "D": "deglatitude",
    "e": "deg/s/s",
    "E": "rad/s",
    "G": "Gauss",
    "h": "degheading",
    "i": "A.s",
    "J": "W.s",
    "L": "rad/s/s",
    "m": "m",
    "n": "m/s",
    "o": "m/s/s",
    "O": "degC",
    "%": "%",
    "S": "satellites",
    "s": "s",
    "q": "rpm",
    "r": "rad",
    "U": "deglongitude",
    "u": "ppm",
    "Y": "us",
    "v": "V",
    "P": "Pa",
    "w": "Ohm",
    "z": "Hz",
}

#: UNIT table of the 4.x layouts: the default plus '#' (an instance number).
COPTER41_UNITS: dict[str, str] = {**DEFAULT_UNITS, "#": "instance"}

#: MULT table written by default (letter -> factor from raw to the UNIT label).
DEFAULT_MULTS: dict[str, float] = {
    "-": 0.0,
    "?": 1.0,
    "2": 1e2,
    "1": 1e1,
    "0": 1e0,
    "A": 1e-1,
    "B": 1e-2,
    "C": 1e-3,
    "D": 1e-4,
    "E": 1e-5,
    "F": 1e-6,
    "G": 1e-7,
    "!": 3.6,
    "/": 3600.0,
}


@dataclass(frozen=True)
class _Std:
    type_id: int
    format: str
    columns: str
    units: str
    mults: str


#: ArduCopter 3.6-style definitions (ids, formats, columns and FMTU letters as written by
#: Copter 3.6.4, except that PWM channels use unit 'Y').
COPTER36_FORMATS: dict[str, _Std] = {
    "CTUN": _Std(
        2,
        "Qffffffefcfhh",
        "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt",
        "s----mmmmmmnn",
        "F----00B0BBBB",
    ),
    "EV": _Std(4, "QB", "TimeUS,Id", "s-", "F-"),
    "NKF1": _Std(
        64,
        "QccCfffffffccce",
        "TimeUS,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH",
        "sddhnnnnmmmkkkm",
        "FBBB0000000BBBB",
    ),
    "NKF2": _Std(
        65,
        "QbccccchhhhhhB",
        "TimeUS,AZbias,GSX,GSY,GSZ,VWN,VWE,MN,ME,MD,MX,MY,MZ,MI",
        "s----nnGGGGGG-",
        "F----BBCCCCCC-",
    ),
    "XKF1": _Std(
        76,
        "QccCfffffffccce",
        "TimeUS,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH",
        "sddhnnnnmmmkkkm",
        "FBBB0000000BBBB",
    ),
    "XKF2": _Std(
        77,
        "QccccchhhhhhB",
        "TimeUS,AX,AY,AZ,VWN,VWE,MN,ME,MD,MX,MY,MZ,MI",
        "s---nnGGGGGG-",
        "F---BBCCCCCC-",
    ),
    "PARM": _Std(129, "QNf", "TimeUS,Name,Value", "s--", "F--"),
    "GPS": _Std(
        130,
        "QBIHBcLLefffB",
        "TimeUS,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,U",
        "s---SmDUmnhn-",
        "F---0BGGB000-",
    ),
    "IMU": _Std(
        133,
        "QffffffIIfBBHH",
        "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
        "sEEEooo--O--zz",
        "F000000-----00",
    ),
    "MSG": _Std(134, "QZ", "TimeUS,Message", "s-", "F-"),
    "RCIN": _Std(
        135,
        "QHHHHHHHHHHHHHH",
        "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14",
        "sYYYYYYYYYYYYYY",
        "F--------------",
    ),
    "RCOU": _Std(
        136,
        "QHHHHHHHHHHHHHH",
        "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14",
        "sYYYYYYYYYYYYYY",
        "F--------------",
    ),
    "BARO": _Std(
        139, "QffcfIff", "TimeUS,Alt,Press,Temp,CRt,SMS,Offset,GndTemp", "smPOnsmO", "F00B0C?0"
    ),
    "ATT": _Std(
        163,
        "QccccCCCC",
        "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw",
        "sddddhhdh",
        "FBBBBBBBB",
    ),
    "MODE": _Std(171, "QMBB", "TimeUS,Mode,ModeNum,Rsn", "s---", "F---"),
    "POS": _Std(182, "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt", "sDUmmm", "FGG000"),
    "GPA": _Std(195, "QCCCCBIH", "TimeUS,VDop,HAcc,VAcc,SAcc,VV,SMS,Delta", "smmmn-ss", "FBBBB-CF"),
    "FMTU": _Std(201, "QBNN", "TimeUS,FmtType,UnitIds,MultIds", "s---", "F---"),
    "UNIT": _Std(202, "QbZ", "TimeUS,Id,Label", "s--", "F--"),
    "MULT": _Std(203, "Qbd", "TimeUS,Id,Mult", "s--", "F--"),
    "RATE": _Std(
        216,
        "Qffffffffffff",
        "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut,ADes,A,AOut",
        "skk-kk-kk-oo-",
        "F?????????BB-",
    ),
}

#: ArduCopter 4.1-style definitions: one message per sensor type with an instance column
#: (``I``) or an EKF core column (``C``), ``ATT`` with the active EKF, ``PARM`` with defaults.
#: Ids, formats, columns and FMTU letters follow the firmware's log structures of that series.
COPTER41_FORMATS: dict[str, _Std] = {
    **{k: COPTER36_FORMATS[k] for k in ("EV", "MSG", "RCIN", "RCOU", "MODE", "POS", "RATE")},
    **{k: COPTER36_FORMATS[k] for k in ("FMTU", "UNIT", "MULT")},
    "CTUN": _Std(
        2,
        "Qffffffefffhh",
        "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt",
        "s----mmmmmmnn",
        "F----00B000BB",
    ),
    "XKF1": _Std(
        76,
        "QBccCfffffffccce",
        "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH",
        "s#ddhnnnnmmmkkkm",
        "F-BBB0000000BBBB",
    ),
    "XKF2": _Std(
        77,
        "QBccccchhhhhh",
        "TimeUS,C,AX,AY,AZ,VWN,VWE,MN,ME,MD,MX,MY,MZ",
        "s#---nnGGGGGG",
        "F----BBCCCCCC",
    ),
    "PARM": _Std(129, "QNff", "TimeUS,Name,Value,Default", "s---", "F---"),
    "GPS": _Std(
        130,
        "QBBIHBcLLeffffB",
        "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U",
        "s#---SmDUmnhnh-",
        "F----0BGGB000--",
    ),
    "IMU": _Std(
        133,
        "QBffffffIIfBBHH",
        "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
        "s#EEEooo--O--zz",
        "F-000000-----00",
    ),
    "BARO": _Std(
        139,
        "QBffcfIffB",
        "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health",
        "s#mPOnsmO-",
        "F-00B0C?0-",
    ),
    "ATT": _Std(
        163,
        "QccccCCCCB",
        "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF",
        "sddddhhdh-",
        "FBBBBBBBB-",
    ),
    "GPA": _Std(
        195,
        "QBCCCCfBIH",
        "TimeUS,I,VDop,HAcc,VAcc,SAcc,YAcc,VV,SMS,Delta",
        "s#mmmnd-ss",
        "F-BBBB0-CF",
    ),
}

_TIME_COLUMNS = (("TimeUS", 1), ("TimeMS", 1000))


@dataclass
class _Def:
    fmt: MessageFormat
    dtype: np.dtype
    scales: tuple[float, ...]


class DataFlashWriter:
    """Build a DataFlash binary log in memory and write it atomically.

    Parameters
    ----------
    units : mapping of str to str, optional
        UNIT table (letter -> label); default :data:`DEFAULT_UNITS`.
    multipliers : mapping of str to float, optional
        MULT table (letter -> factor); default :data:`DEFAULT_MULTS`.
    fmtu : bool, default True
        Emit UNIT, MULT and FMTU records (as Copter >= 3.6 does).  With False the log looks like
        Copter 3.4 (FMT only) and FMTU multipliers are not applied to written values.
    scaling : {"si", "pymavlink", "raw"}, default "si"
        Convention of the values passed to :meth:`write_columns` (the inverse of the reader's).
    header_time_us : int, default 0
        ``TimeUS`` written in UNIT/MULT/FMTU records, microseconds.
    standard : mapping, optional
        The table of standard definitions :meth:`define_standard` and :meth:`write_columns`
        use: :data:`COPTER36_FORMATS` (default) or :data:`COPTER41_FORMATS` (with
        ``units=COPTER41_UNITS``).
    """

    def __init__(
        self,
        *,
        units: Mapping[str, str] | None = None,
        multipliers: Mapping[str, float] | None = None,
        fmtu: bool = True,
        scaling: Scaling = "si",
        header_time_us: int = 0,
        standard: Mapping[str, _Std] | None = None,
    ) -> None:
        self.standard = dict(COPTER36_FORMATS if standard is None else standard)
        self.unit_table = dict(DEFAULT_UNITS if units is None else units)
        self.mult_table = dict(DEFAULT_MULTS if multipliers is None else multipliers)
        self.fmtu = fmtu
        self.scaling: Scaling = scaling
        self.header_time_us = int(header_time_us)
        self._defs: dict[str, _Def] = {}
        self._ids: dict[int, str] = {FMT_ID: "FMT"}
        self._blocks: list[tuple[np.ndarray, np.ndarray]] = []
        self._last_time = 0
        if fmtu:
            self.define_standard("FMTU", "UNIT", "MULT")

    # ---------------------------------------------------------------- definitions

    @property
    def formats(self) -> dict[str, MessageFormat]:
        """Defined formats by name."""
        return {name: d.fmt for name, d in self._defs.items()}

    def define(
        self,
        name: str,
        format_chars: str,
        columns: str | Iterable[str],
        *,
        units: str = "",
        multipliers: str = "",
        type_id: int | None = None,
    ) -> MessageFormat:
        """Define a message type (emits its FMT, and FMTU if enabled).

        Parameters
        ----------
        name : str
            Message name, 1-4 ASCII characters.
        format_chars : str
            Format characters (at most 16), see :data:`windval.io.dataflash.FORMAT_CHARS`.
        columns : str or iterable of str
            Column names (comma-separated string or sequence), one per format character.
        units, multipliers : str
            FMTU letters, one per column (``-`` = none), looked up in the writer's UNIT/MULT
            tables; padded with ``-``.
        type_id : int, optional
            Message id 0-255 except 128; default: the lowest free id.

        Returns
        -------
        MessageFormat
            The definition.

        Raises
        ------
        ValueError
            On an invalid name, format, column list, letter or a clash with another definition.
        """
        fmt_chars = format_chars
        cols = tuple(columns.split(",") if isinstance(columns, str) else columns)
        self._check_definition(name, fmt_chars, cols, units, multipliers)
        if name in self._defs:
            old = self._defs[name].fmt
            if (old.format, old.columns) == (fmt_chars, cols) and type_id in (None, old.type_id):
                return old
            raise ValueError(f"message {name!r} is already defined differently")
        type_id = self._free_id() if type_id is None else int(type_id)
        if type_id in self._ids or not 0 <= type_id <= 255:
            raise ValueError(f"message id {type_id} is not free")
        dtype = format_dtype(fmt_chars, cols)
        units = units.ljust(len(fmt_chars), "-") if self.fmtu else ""
        mults = multipliers.ljust(len(fmt_chars), "-") if self.fmtu else ""
        fmt = MessageFormat(type_id, name, dtype.itemsize, fmt_chars, cols, units, mults)
        scales = tuple(self._scale(fmt, k) for k in range(len(fmt_chars)))
        self._defs[name] = _Def(fmt, dtype, scales)
        self._ids[type_id] = name
        return fmt

    def define_standard(self, *names: str, as_name: str | None = None) -> None:
        """Define standard messages from the writer's table (:data:`COPTER36_FORMATS` by default).

        Parameters
        ----------
        *names : str
            Names such as ``"ATT"``, ``"IMU"``, ``"XKF1"``.
        as_name : str, optional
            Define the (single) layout under another name, e.g. ``IMU`` as ``"IMU2"``; it gets a
            free id.
        """
        if as_name is not None and len(names) != 1:
            raise ValueError("as_name needs exactly one standard name")
        for name in names:
            if name not in self.standard:
                raise ValueError(f"no standard definition for {name!r}")
            std = self.standard[name]
            target = as_name or name
            if target in self._defs:
                continue
            tid = std.type_id if as_name is None and std.type_id not in self._ids else None
            self.define(
                target,
                std.format,
                std.columns,
                units=std.units,
                multipliers=std.mults,
                type_id=tid,
            )

    def _check_definition(
        self, name: str, chars: str, cols: tuple[str, ...], units: str, mults: str
    ) -> None:
        if not (1 <= len(name) <= 4 and name.isascii() and name.isprintable() and " " not in name):
            raise ValueError(f"message name must be 1-4 printable ASCII characters: {name!r}")
        if name == "FMT":
            raise ValueError("FMT is built in")
        bad = [ch for ch in chars if ch not in FORMAT_CHARS]
        if bad or not 0 < len(chars) <= 16:
            raise ValueError(f"{name}: invalid format {chars!r}")
        if len(cols) != len(chars) or len(set(cols)) != len(cols) or not all(cols):
            raise ValueError(f"{name}: need {len(chars)} unique column names, got {cols!r}")
        if len(",".join(cols)) > 64 or not ",".join(cols).isascii():
            raise ValueError(f"{name}: column list longer than 64 ASCII characters")
        if len(units) > len(chars) or any(u not in self.unit_table and u != "-" for u in units):
            raise ValueError(f"{name}: unit letters {units!r} not in the UNIT table")
        if len(mults) > len(chars) or any(m not in self.mult_table and m != "-" for m in mults):
            raise ValueError(f"{name}: multiplier letters {mults!r} not in the MULT table")

    def _free_id(self) -> int:
        for i in range(1, 256):
            if i not in self._ids and i != FMT_ID:
                return i
        raise ValueError("all 255 message ids are in use")

    def _scale(self, fmt: MessageFormat, k: int) -> float:
        mid = fmt.mult_ids[k] if fmt.mult_ids else "-"
        mult = None if mid in "-?" else self.mult_table.get(mid)
        uid = fmt.unit_ids[k] if fmt.unit_ids else "-"
        unit = self.unit_table.get(uid, "")
        return field_scale(fmt.format[k], mult, unit, self.scaling)[0]

    # ---------------------------------------------------------------- writing

    def write(self, name: str, **values: Any) -> None:
        """Write one message from scalar values (``a`` columns: a sequence of 32 ints).

        Missing columns are written as 0 (numbers) or "" (strings).
        """
        self.write_columns(name, {k: [v] for k, v in values.items()}, length=1)

    def write_columns(
        self,
        name: str,
        columns: Mapping[str, Any] | None = None,
        *,
        length: int | None = None,
        time_us: int | np.ndarray | None = None,
        **kwargs: Any,
    ) -> int:
        """Write many messages of one type from column arrays.

        Parameters
        ----------
        name : str
            A defined message name (standard names are defined on first use).
        columns : mapping of str to array_like, optional
            Values per column (also accepted as keyword arguments).  Scalars broadcast; missing
            columns are 0 (numbers) or "" (strings).  ``a`` columns take ``(m, 32)`` arrays.
        length : int, optional
            Number of messages, if no column is an array.
        time_us : int or array_like, optional
            Sort key for types without a ``TimeUS``/``TimeMS`` column, microseconds; default:
            the latest time written so far.

        Returns
        -------
        int
            Number of messages written.

        Raises
        ------
        ValueError
            On unknown columns, values out of range for their storage type, or strings too long.
        """
        if name not in self._defs and name in self.standard:
            self.define_standard(name)
        d = self._require(name)
        values = dict(columns or {}, **kwargs)
        unknown = set(values) - set(d.fmt.columns)
        if unknown:
            raise ValueError(f"{name}: unknown columns {sorted(unknown)}")
        m = self._length(d, values, length)
        rec = np.zeros(m, dtype=d.dtype)
        head = rec.view(np.uint8).reshape(m, d.fmt.length)
        head[:, 0], head[:, 1], head[:, 2] = 0xA3, 0x95, d.fmt.type_id
        for k, (ch, col) in enumerate(zip(d.fmt.format, d.fmt.columns, strict=True)):
            if col in values:
                rec[col] = _to_raw(values[col], ch, d.scales[k], m, f"{name}.{col}")
        self._append(rec, self._keys(d, rec, m, time_us))
        return m

    def param(self, name: str, value: float, time_us: int | None = None) -> None:
        """Write a PARM message (``time_us`` default: the latest time written)."""
        t = self._last_time if time_us is None else int(time_us)
        self.write_columns("PARM", TimeUS=t, Name=name, Value=value, length=1)

    def params(self, values: Mapping[str, float], time_us: int | None = None) -> None:
        """Write one PARM message per entry of ``values`` (vectorised)."""
        t = self._last_time if time_us is None else int(time_us)
        names = list(values)
        self.write_columns(
            "PARM", TimeUS=t, Name=names, Value=[values[k] for k in names], length=len(names)
        )

    def message(self, text: str, time_us: int | None = None) -> None:
        """Write a MSG text message (at most 64 bytes UTF-8)."""
        t = self._last_time if time_us is None else int(time_us)
        self.write_columns("MSG", TimeUS=t, Message=text, length=1)

    def _require(self, name: str) -> _Def:
        if name not in self._defs:
            raise ValueError(f"message {name!r} is not defined")
        return self._defs[name]

    @staticmethod
    def _length(d: _Def, values: Mapping[str, Any], length: int | None) -> int:
        sizes = set()
        for col, v in values.items():
            ch = d.fmt.format[d.fmt.columns.index(col)]
            shape = np.shape(v)
            if ch == "a":
                if len(shape) == 2:
                    sizes.add(shape[0])
            elif len(shape) == 1:
                sizes.add(shape[0])
            elif len(shape) > 1:
                raise ValueError(f"{d.fmt.name}.{col}: expected a 1-D array, got shape {shape}")
        if length is not None:
            sizes.add(int(length))
        if len(sizes) > 1:
            raise ValueError(f"{d.fmt.name}: columns have different lengths {sorted(sizes)}")
        return sizes.pop() if sizes else 1

    def _keys(self, d: _Def, rec: np.ndarray, m: int, time_us: Any) -> np.ndarray:
        for col, factor in _TIME_COLUMNS:
            if col in d.fmt.columns:
                return rec[col].astype(np.int64) * factor
        if time_us is None:
            return np.full(m, self._last_time, dtype=np.int64)
        return np.broadcast_to(np.asarray(time_us, dtype=np.int64), (m,)).copy()

    def _append(self, rec: np.ndarray, keys: np.ndarray) -> None:
        if rec.size:
            self._blocks.append((rec, keys))
            self._last_time = max(self._last_time, int(keys.max()))

    # ---------------------------------------------------------------- output

    def to_bytes(self) -> bytes:
        """Return the complete log: FMT records, UNIT/MULT/FMTU, then data sorted by time."""
        return self._header() + _interleave(self._blocks)

    def save(self, target: str | os.PathLike[str] | BinaryIO) -> Path | None:
        """Write the log to a path (atomically) or to a binary file object.

        The codec imports nothing of windval, so it has its own small atomic write: a
        temporary file beside the target, created like ``open()`` creates a file (umask
        respected) or with the mode of the file it replaces, then renamed over it. Windval's
        own writers (:func:`windval.simulate.flight_log.write_dataflash_log`) pass the bytes of
        :meth:`to_bytes` to :func:`windval.io.atomic.write_bytes` instead, which also
        follows symbolic links, refuses read-only targets and names write errors.

        Parameters
        ----------
        target : path-like or binary file object
            A path, or an object with ``write(bytes)`` (then nothing is renamed or closed).

        Returns
        -------
        pathlib.Path or None
            The written path (None for a file object).
        """
        data = self.to_bytes()
        if hasattr(target, "write"):
            target.write(data)  # type: ignore[union-attr]
            return None
        path = Path(target)  # type: ignore[arg-type]
        try:
            mode = stat.S_IMODE(os.stat(path).st_mode)
        except FileNotFoundError:
            mode = None
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            if mode is not None:
                os.chmod(tmp, mode)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return path

    def _header(self) -> bytes:
        defs = [d.fmt for d in self._defs.values()]
        fmt_def = MessageFormat(
            FMT_ID, "FMT", 89, "BBnNZ", ("Type", "Length", "Name", "Format", "Columns")
        )
        fmt_rec = _records(
            fmt_def,
            {
                "Type": [f.type_id for f in [fmt_def, *defs]],
                "Length": [f.length for f in [fmt_def, *defs]],
                "Name": [f.name for f in [fmt_def, *defs]],
                "Format": [f.format for f in [fmt_def, *defs]],
                "Columns": [",".join(f.columns) for f in [fmt_def, *defs]],
            },
        )
        parts = [fmt_rec.tobytes()]
        if self.fmtu:
            t = self.header_time_us
            units, mults = list(self.unit_table), list(self.mult_table)
            unit = self._defs["UNIT"].fmt
            mult = self._defs["MULT"].fmt
            fmtu = self._defs["FMTU"].fmt
            parts.append(
                _records(
                    unit,
                    {
                        "TimeUS": t,
                        "Id": [ord(u) for u in units],
                        "Label": list(self.unit_table.values()),
                    },
                ).tobytes()
            )
            parts.append(
                _records(
                    mult,
                    {
                        "TimeUS": t,
                        "Id": [ord(u) for u in mults],
                        "Mult": list(self.mult_table.values()),
                    },
                ).tobytes()
            )
            fmtu_rows = [fmt_def, *defs]
            parts.append(
                _records(
                    fmtu,
                    {
                        "TimeUS": t,
                        "FmtType": [f.type_id for f in fmtu_rows],
                        "UnitIds": [f.unit_ids or "-" * len(f.format) for f in fmtu_rows],
                        "MultIds": [f.mult_ids or "-" * len(f.format) for f in fmtu_rows],
                    },
                ).tobytes()
            )
        return b"".join(parts)


def _records(fmt: MessageFormat, values: Mapping[str, Any]) -> np.ndarray:
    """Raw records (no scaling) of ``fmt`` with header bytes set."""
    dtype = format_dtype(fmt.format, fmt.columns, fmt.length)
    m = max(np.size(v) if np.ndim(v) else 1 for v in values.values())
    rec = np.zeros(m, dtype=dtype)
    head = rec.view(np.uint8).reshape(m, fmt.length)
    head[:, 0], head[:, 1], head[:, 2] = 0xA3, 0x95, fmt.type_id
    for ch, col in zip(fmt.format, fmt.columns, strict=True):
        if col in values:
            rec[col] = _to_raw(values[col], ch, 1.0, m, f"{fmt.name}.{col}")
    return rec


def _to_raw(value: Any, ch: str, scale: float, m: int, where: str) -> np.ndarray:
    """Convert physical values of one column to its stored dtype (round to nearest)."""
    if ch in STRING_CHARS:
        return _encode_strings(value, np.dtype(FORMAT_CHARS[ch]).itemsize, m, where)
    target = np.dtype(FORMAT_CHARS[ch]) if ch != "a" else np.dtype("<i2")
    shape = (m, 32) if ch == "a" else (m,)
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{where}: expected numbers, got {arr.dtype}")
    arr = np.broadcast_to(arr, shape)
    if scale != 1.0:
        arr = _unscale(arr.astype(np.float64), scale)
    if target.kind == "f":
        return arr.astype(target)
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{where}: NaN or infinite value for integer format '{ch}'")
        arr = np.rint(arr)
    info = np.iinfo(target)
    if arr.size and (arr.min() < info.min or arr.max() > info.max):
        raise ValueError(f"{where}: value out of range for format '{ch}' ({info.min}..{info.max})")
    return arr.astype(target)


def _unscale(values: np.ndarray, scale: float) -> np.ndarray:
    """Inverse of the reader's scaling: stored = value / scale (multiplying by 1/scale if exact)."""
    if 0.0 < scale < 1.0:
        inv = 1.0 / scale
        rounded = round(inv)
        if abs(inv - rounded) <= 1e-9 * inv:
            return values * float(rounded)
    return values / scale


def _encode_strings(value: Any, width: int, m: int, where: str) -> np.ndarray:
    items = [value] if isinstance(value, (str, bytes)) else list(np.asarray(value, dtype=object))
    raw = [s if isinstance(s, bytes) else str(s).encode("utf-8") for s in items]
    if any(len(s) > width for s in raw):
        raise ValueError(f"{where}: string longer than {width} bytes")
    arr = np.asarray(raw, dtype=f"S{width}")
    return np.broadcast_to(arr, (m,))


def _interleave(blocks: list[tuple[np.ndarray, np.ndarray]]) -> bytes:
    """Concatenate the records of all blocks sorted by time key (stable: write order on ties)."""
    if not blocks:
        return b""
    keys = np.concatenate([k for _, k in blocks])
    lengths = np.concatenate([np.full(r.size, r.dtype.itemsize, np.int64) for r, _ in blocks])
    order = np.argsort(keys, kind="stable")
    starts_sorted = np.concatenate(([0], np.cumsum(lengths[order])[:-1]))
    starts = np.empty_like(starts_sorted)
    starts[order] = starts_sorted
    total = int(lengths.sum())
    out = np.zeros(total, dtype=np.uint8)
    first = 0
    for rec, _ in blocks:
        size = rec.dtype.itemsize
        view = as_strided(out, shape=(total - size + 1, size), strides=(1, 1))
        view[starts[first : first + rec.size]] = rec.view(np.uint8).reshape(rec.size, size)
        first += rec.size
    return out.tobytes()
