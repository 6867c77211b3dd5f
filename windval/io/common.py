"""Helpers shared by the text readers: bytes, lines, time zones, time order."""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Mapping

import numpy as np
import xarray as xr

from windval.errors import ConfigError, DataError, FormatError
from windval.io.report import ReadReport

__all__ = [
    "check_regular_file",
    "read_bytes",
    "NS_YEARS",
    "as_ns",
    "text_lines",
    "resolve_utc_offset",
    "parse_utc_offset",
    "parse_utc_token",
    "OFFSET_NOT_USED",
    "OPTIONS_NOT_APPLIED",
    "sort_and_dedupe_time",
    "check_options",
    "nothing_left",
    "from_direction",
]


def check_regular_file(path: str | os.PathLike[str]) -> None:
    """Refuse anything that is not a regular file (or a symlink to one), before reading it.

    Every reader entry (:func:`windval.io.registry.get_reader`, :func:`read_bytes`) goes
    through this, so a FIFO, socket or device never blocks a read and a symlink loop, a
    missing file or a directory is one clear error.

    Parameters
    ----------
    path : path-like

    Raises
    ------
    FormatError
        When ``path`` does not exist, cannot be examined or is not a regular file.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FormatError("file not found", path=path) from None
    except OSError as exc:
        raise FormatError(f"cannot read file: {exc.strerror or exc}", path=path) from None
    except ValueError as exc:  # e.g. an embedded NUL in the name
        raise FormatError(f"cannot read file: {exc}", path=path) from None
    _refuse_irregular(st.st_mode, path)


def _refuse_irregular(mode: int, path: str | os.PathLike[str]) -> None:
    if stat.S_ISREG(mode):
        return
    if stat.S_ISDIR(mode):
        raise FormatError("is a directory, not a data file", path=path)
    kind = (
        "a FIFO (named pipe)"
        if stat.S_ISFIFO(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "a device"
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else "not a regular file"
    )
    raise FormatError(f"is {kind}, not a regular data file; give a file", path=path)


def read_bytes(path: str | os.PathLike[str], limit: int | None = None) -> bytes:
    """Read a file (or its first ``limit`` bytes), turning OS errors into :class:`FormatError`.

    This is the one place where a missing, unreadable, directory or non-regular path (FIFO,
    socket, device, symlink loop) becomes a clear windval error; readers, the format sniffer
    and the UAS readers all go through it. The file is opened without blocking and examined
    before any byte is read, so a FIFO never hangs a read.

    Parameters
    ----------
    path : path-like
    limit : int, optional
        Read at most this many bytes (default: the whole file).

    Returns
    -------
    bytes
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except IsADirectoryError:
        raise FormatError("is a directory, not a data file", path=path) from None
    except FileNotFoundError:
        raise FormatError("file not found", path=path) from None
    except OSError as exc:
        raise FormatError(f"cannot read file: {exc.strerror or exc}", path=path) from None
    except ValueError as exc:
        raise FormatError(f"cannot read file: {exc}", path=path) from None
    try:
        _refuse_irregular(os.fstat(fd).st_mode, path)
        with os.fdopen(fd, "rb") as fh:
            fd = -1
            return fh.read() if limit is None else fh.read(limit)
    except OSError as exc:
        raise FormatError(f"cannot read file: {exc.strerror or exc}", path=path) from None
    finally:
        if fd >= 0:
            os.close(fd)


#: Calendar years a time stamp may carry to be held as ``datetime64[ns]`` without wrapping
#: (the representable range is 1677-09-21 .. 2262-04-11; whole years inside it).
NS_YEARS = (1678, 2261)


def as_ns(values: np.ndarray) -> np.ndarray:
    """``datetime64`` of any unit as ``datetime64[ns]``, NaT where it would wrap.

    NumPy's unit conversion overflows silently (year 9999 becomes 1815); every reader that
    converts coarser stamps to nanoseconds goes through this instead.

    Parameters
    ----------
    values : numpy.ndarray of datetime64

    Returns
    -------
    numpy.ndarray of datetime64[ns]
        NaT where the year is outside :data:`NS_YEARS` (or the input is NaT).
    """
    v = np.asarray(values)
    if v.dtype == np.dtype("datetime64[ns]"):
        return v
    years = v.astype("datetime64[Y]").astype(np.int64) + 1970
    ok = ~np.isnat(v) & (years >= NS_YEARS[0]) & (years <= NS_YEARS[1])
    out = np.full(v.shape, np.datetime64("NaT"), dtype="datetime64[ns]")
    out[ok] = v[ok].astype("datetime64[ns]")
    return out


def text_lines(data: bytes) -> list[str]:
    """Split raw bytes into lines (any of LF, CRLF, CR), decoded as Latin-1.

    Latin-1 maps every byte to a character, so decoding never fails and
    byte-level control characters (STX/ETX) survive for the parsers.

    Parameters
    ----------
    data : bytes

    Returns
    -------
    list of str
        Lines without their terminators; index ``i`` is line ``i + 1``.
    """
    lines = _LINE_BREAK.split(data.decode("latin-1"))
    if lines and lines[-1] == "":
        lines.pop()
    return lines


_LINE_BREAK = re.compile(r"\r\n|\r|\n")
_UTC_TOKEN = re.compile(r"^UTC([+-])(\d{1,2})(?::?(\d{2}))?$")


def parse_utc_token(token: str) -> float | None:
    """Parse a ``UTC±hh[[:]mm]`` zone token into an offset in hours.

    Parameters
    ----------
    token : str
        e.g. ``"UTC-08"``, ``"UTC+05:30"``, ``"UTC"``.

    Returns
    -------
    float or None
        Hours to *add to UTC* to get the local time (``UTC-08`` -> ``-8.0``),
        or None when the token is not a zone token.
    """
    if token == "UTC":
        return 0.0
    m = _UTC_TOKEN.match(token)
    if not m:
        return None
    hours = int(m.group(2)) + int(m.group(3) or 0) / 60.0
    return -hours if m.group(1) == "-" else hours


#: Start of the read-report note of a reader that was given ``utc_offset`` but did not use it
#: (e.g. the time stamps carry their own zone); :func:`windval.open_dataset` copies such a
#: note into the dataset's ``history``.
OFFSET_NOT_USED = "utc_offset not used"

#: Dataset attribute listing the options given but not applied (``name value not applied:
#: why``, separated by ``"; "``); written by :func:`windval.open_dataset`, carried into the
#: wind estimate, each also a line of ``history``.
OPTIONS_NOT_APPLIED = "windval_options_not_applied"

_OFFSET_FORMS = (
    re.compile(r"^(?P<sign>[+-])?(?P<h>\d{1,2}(?:\.\d+)?)$"),  # -4, 5.5
    re.compile(r"^(?P<sign>[+-])?(?P<h>\d{1,2}):(?P<m>\d{2})$"),  # +05:30, -4:00
    re.compile(r"^(?P<sign>[+-])(?P<h>\d{2})(?P<m>\d{2})$"),  # +0530 (ISO 8601 basic)
)

#: Offsets in use range from UTC-12 to UTC+14 (Line Islands).
_OFFSET_RANGE = (-12.0, 14.0)


def parse_utc_offset(value: object) -> float:
    """Parse a UTC offset given by a user into hours (local = UTC + offset).

    Parameters
    ----------
    value : float or int or str
        Hours as a number or text (``-4``, ``5.5``), an ISO 8601 offset (``+05:30``,
        ``-04:00``, ``+0530``), a zone token (``UTC-04``, ``UTC+05:30``, ``GMT+1``), or
        ``Z`` / ``UTC`` / ``GMT`` for 0.

    Returns
    -------
    float
        The offset in hours, between -12 and +14.

    Raises
    ------
    ConfigError
        When ``value`` is not a UTC offset (e.g. ``"abc"``, ``100``, ``+05:75``).

    Examples
    --------
    >>> parse_utc_offset("+05:30"), parse_utc_offset("UTC-04"), parse_utc_offset(-4)
    (5.5, -4.0, -4.0)
    """
    how = "give hours (-4, 5.5) or an ISO 8601 offset (+05:30, -04:00)"
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise ConfigError(f"utc_offset {value!r} is not a UTC offset; {how}")
    if isinstance(value, str):
        text = value.strip().upper()
        if not text:
            raise ConfigError(f"utc_offset {value!r} is empty; {how}")
        for prefix in ("UTC", "GMT"):
            if text.startswith(prefix):
                text = text[len(prefix) :].strip()
        if text in ("", "Z"):
            return 0.0
        for form in _OFFSET_FORMS:
            m = form.match(text)
            if m is not None:
                break
        else:
            raise ConfigError(f"utc_offset {value!r} is not a UTC offset; {how}")
        minutes = int(m.groupdict().get("m") or 0)
        if minutes >= 60:
            raise ConfigError(f"utc_offset {value!r}: minutes must be 00-59")
        hours = float(m.group("h")) + minutes / 60.0
        offset = -hours if m.group("sign") == "-" else hours
    else:
        offset = float(value)
    lo, hi = _OFFSET_RANGE
    if not lo <= offset <= hi:  # also rejects NaN
        raise ConfigError(
            f"utc_offset {value!r} is outside {lo:+g}..{hi:+g} h (the offsets in use); {how}"
        )
    return offset


def resolve_utc_offset(
    option: float | str | None,
    descriptor: Mapping[str, object] | None,
    path: str | os.PathLike[str],
    *,
    required: bool,
    what: str,
) -> float | None:
    """Decide the UTC offset of local time stamps, or fail clearly.

    Parameters
    ----------
    option : float or str or None
        ``utc_offset`` given by the user, in any form :func:`parse_utc_offset` accepts.
    descriptor : mapping or None
        The instrument descriptor's ``reader`` options (key ``utc_offset_h``).
    path : path-like
        The file, for the error message.
    required : bool
        When True and no offset is known, raise :class:`DataError`.
    what : str
        Short description of the time stamps (for the message).

    Returns
    -------
    float or None
        Offset in hours, None when unknown and not required.
    """
    for value in (option, (descriptor or {}).get("utc_offset_h")):
        if value is not None:
            return parse_utc_offset(value)
    if required:
        raise DataError(
            f"{what} carry no time zone; give the UTC offset of the instrument clock "
            "(--utc-offset HOURS, local = UTC + HOURS, e.g. -4 for EDT or +05:30 for IST; or "
            "utc_offset_h in the instrument descriptor or campaign file)",
            path=path,
        )
    return None


def sort_and_dedupe_time(ds: xr.Dataset, report: ReadReport) -> xr.Dataset:
    """Sort a dataset by ``time`` and drop repeated time stamps (first kept).

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset with a ``time`` dimension.
    report : ReadReport
        Receives a count of the duplicates dropped (with the first duplicate's line when the
        dataset has a ``source_line`` variable).

    Returns
    -------
    xarray.Dataset
    """
    t = ds["time"].values
    order = np.argsort(t, kind="stable")
    if not np.all(order == np.arange(t.size)):
        report.notes.append("records were not in time order; sorted by time")
        ds = ds.isel(time=order)
        t = ds["time"].values
    if t.size > 1:
        dup = np.concatenate([[False], t[1:] == t[:-1]])
        if dup.any():
            line = None
            if "source_line" in ds:  # readers that keep each record's line number
                line = int(np.min(ds["source_line"].values[dup]))
            report.drop("duplicate time stamp (first record kept)", line=line, count=int(dup.sum()))
            ds = ds.isel(time=np.flatnonzero(~dup))
    return ds


def check_options(options: Mapping[str, object], allowed: set[str], fmt: str) -> None:
    """Reject reader options the reader does not know.

    Parameters
    ----------
    options : mapping
        Options passed by the user.
    allowed : set of str
        Names the reader accepts.
    fmt : str
        Format name, for the message.
    """
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ConfigError(
            f"unknown option(s) for format {fmt!r}: {', '.join(unknown)}; "
            f"known: {', '.join(sorted(allowed)) or 'none'}"
        )


def nothing_left(path: str | os.PathLike[str], report: ReadReport, what: str) -> DataError:
    """Build the error raised when a file held no usable record.

    Parameters
    ----------
    path : path-like
    report : ReadReport
    what : str
        What was expected (e.g. "WindSonic messages").

    Returns
    -------
    DataError
    """
    reasons = report.reasons_text() or "no recognisable records"
    return DataError(f"no valid {what} found ({reasons})", path=path)


def from_direction(values: np.ndarray, report: ReadReport, what: str) -> np.ndarray:
    """Bring a from-direction column (degree) into [0, 360).

    360 (north, as some instruments write it) becomes 0. Values outside
    0-360 cannot be directions: they become NaN and a note counts them.

    Parameters
    ----------
    values : numpy.ndarray
        Directions in degrees as read (NaN where missing).
    report : ReadReport
        Receives a note when values were outside 0-360.
    what : str
        Name of the column, for the note.

    Returns
    -------
    numpy.ndarray
        A new float64 array.
    """
    out = np.array(values, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        outside = (out < 0.0) | (out > 360.0)
    out[outside] = np.nan
    out[out == 360.0] = 0.0
    if outside.any():
        count = int(outside.sum())
        report.notes.append(f"{what}: {count} direction(s) outside 0-360 deg set to NaN")
    return out
