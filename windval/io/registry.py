"""The reader registry: one table of every format, content sniffing, reading.

A file's format is recognised from its *content* (the first bytes), the extension only
breaking ties, so a renamed file still opens with the right reader. The table lists the
readers of :mod:`windval.io.ground`, :mod:`windval.io.logs` and the NetCDF reader;
:func:`register` adds a reader of one's own (a name already taken is an error unless
``replace=True`` is given).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from windval.config.instruments import load_descriptor
from windval.errors import ConfigError, FormatError, WindvalError
from windval.io import netcdf
from windval.io.bounds import apply_bounds, bound_streams
from windval.io.common import check_options, check_regular_file, read_bytes
from windval.io.ground import GROUND_READERS
from windval.io.logs import LOG_READERS
from windval.io.reader import Reader

__all__ = ["READERS", "SNIFF_BYTES", "register", "sniff_format", "get_reader", "read"]

#: Number of bytes a reader's sniffer gets to look at.
SNIFF_BYTES = 65536

#: All readers, by format name.
READERS: dict[str, Reader] = {}


def register(reader: Reader, *, replace: bool = False) -> Reader:
    """Add a reader to the table and return it.

    Parameters
    ----------
    reader : Reader
    replace : bool
        Replace a reader of the same name (default: a name already taken is an error).

    Raises
    ------
    ConfigError
        When the name is taken and ``replace`` is false.
    """
    if reader.name in READERS and not replace and READERS[reader.name] is not reader:
        raise ConfigError(
            f"a reader named {reader.name!r} is already registered; give replace=True to replace it"
        )
    READERS[reader.name] = reader
    return reader


for _reader in (*GROUND_READERS, *LOG_READERS, netcdf.READER):
    register(_reader)


def sniff_format(path: str | os.PathLike[str]) -> str:
    """Recognise the format of a file from its content.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    str
        The registered format name.

    Raises
    ------
    FormatError
        When no reader recognises the content.
    """
    head = read_bytes(path, SNIFF_BYTES)
    suffix = Path(path).suffix.lower()
    scores = []
    for reader in READERS.values():
        try:
            score = int(reader.sniff(head, os.fspath(path)))
        except Exception:  # a sniffer must never break recognition of other formats
            score = 0
        if score > 0:
            scores.append((score, suffix in reader.extensions, reader.name))
    if not scores:
        known = ", ".join(sorted(READERS))
        raise FormatError(
            f"format not recognised from the content; give --format NAME (one of: {known})",
            path=path,
        )
    scores.sort(reverse=True)
    return scores[0][2]


def get_reader(path: str | os.PathLike[str], format: str | None = None) -> Reader:  # noqa: A002
    """The reader of ``format``, or of the format recognised from the file's content.

    Raises
    ------
    ConfigError
        For an unknown format name.
    FormatError
        When no reader recognises the content, or ``path`` is not a regular file (a FIFO,
        socket or device is refused here, before any reader could block on it).
    """
    check_regular_file(path)
    name = format or sniff_format(path)
    if name not in READERS:
        raise ConfigError(f"unknown format {name!r}; known: {', '.join(sorted(READERS))}")
    return READERS[name]


def read(
    path: str | os.PathLike[str],
    format: str | None = None,  # noqa: A002 (public API name)
    **options: Any,
) -> Any:
    """Read a file with its reader: a dataset, or a flight log's streams.

    Parameters
    ----------
    path : path-like
    format : str, optional
        A registered format name; recognised from the content when omitted.
    **options
        Reader options; ``descriptor`` (a name, path or object) for dataset readers;
        ``allow_empty=True`` accepts a file that gives no valid value of a variable its
        instrument must give (see :func:`windval.io.bounds.apply_bounds`).

    Returns
    -------
    xarray.Dataset or UasStreams
        A dataset for ``dataset`` readers, :class:`~windval.io.logs.streams.UasStreams`
        for flight logs (see :func:`windval.open_dataset` for the state dataset).

    Raises
    ------
    WindvalError
        For unreadable or unusable input (never another exception type for
        bad file content).

    Notes
    -----
    Every record returned has passed the physical plausibility bounds of its instrument
    descriptor (:func:`windval.io.bounds.apply_bounds`) or, for a flight log, the attitude
    limits (:func:`windval.io.bounds.bound_streams`).
    """
    reader = get_reader(path, format)
    options = dict(options)
    allow_empty = bool(options.pop("allow_empty", False))
    try:
        if reader.kind == "log":
            check_options(options, set(reader.options), reader.name)
            streams = reader.read(path, **options)
            if not streams.raw_files:
                streams.raw_files = [Path(path).name]
            return bound_streams(streams)
        descriptor = options.pop("descriptor", None)
        if descriptor is None and reader.instrument:
            descriptor = reader.instrument
        desc_obj = load_descriptor(descriptor) if descriptor is not None else None
        ds = reader.read(path, descriptor=desc_obj, **options)
        if reader.name == netcdf.READER.name:  # windval's own output: bounded when written
            return ds
        return apply_bounds(ds, desc_obj, path, allow_empty=allow_empty)
    except WindvalError as exc:
        raise exc.with_path(path) from None
