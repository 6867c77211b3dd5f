"""The reader registry: format names, content sniffing and ``open_dataset``.

Each reader module registers a :class:`Reader` at import time. A file's format
is recognised from its *content* (the first bytes), the extension only breaking
ties, so a renamed file still opens with the right reader.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import xarray as xr

from windval.errors import ConfigError, FormatError, WindvalError
from windval.io.common import read_bytes

__all__ = ["Reader", "register", "READERS", "sniff_format", "open_dataset", "SNIFF_BYTES"]

#: Number of bytes a reader's sniffer gets to look at.
SNIFF_BYTES = 65536


@dataclass(frozen=True)
class Reader:
    """A registered file format.

    Attributes
    ----------
    name : str
        Format name used by ``format=`` and ``--format``.
    description : str
        One line shown by ``windval formats`` and ``windval info``.
    sniff : callable
        ``sniff(head: bytes, path: str) -> int``: a confidence score, 0 when the
        content is not this format; higher wins.
    read : callable
        ``read(path, *, descriptor=None, **options) -> xarray.Dataset``.
    instrument : str or None
        Name of the default instrument descriptor.
    extensions : tuple of str
        Usual file extensions (lower case, with dot); break ties only.
    options : mapping
        Option name -> help text; the options ``read`` accepts.
    """

    name: str
    description: str
    sniff: Callable[[bytes, str], int]
    read: Callable[..., xr.Dataset]
    instrument: str | None = None
    extensions: tuple[str, ...] = ()
    options: Mapping[str, str] = field(default_factory=dict)


#: All registered readers, by format name.
READERS: dict[str, Reader] = {}


def register(reader: Reader) -> Reader:
    """Register a reader (replacing one of the same name) and return it."""
    READERS[reader.name] = reader
    return reader


def _head(path: str | os.PathLike[str]) -> bytes:
    return read_bytes(path, SNIFF_BYTES)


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
    head = _head(path)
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


def open_dataset(
    path: str | os.PathLike[str],
    format: str | None = None,  # noqa: A002 (public API name)
    **options: Any,
) -> xr.Dataset:
    """Read a raw instrument file (or a windval NetCDF file) into a dataset.

    Parameters
    ----------
    path : path-like
        The file.
    format : str, optional
        A registered format name; recognised from the content when omitted.
    **options
        Reader options, e.g. ``utc_offset`` (hours, local = UTC + offset) or
        ``descriptor`` (an instrument descriptor name, path or object).
        Unknown options raise :class:`ConfigError`.

    Returns
    -------
    xarray.Dataset
        A dataset following the windval data contract.

    Raises
    ------
    WindvalError
        For unreadable or unusable input (never another exception type for
        bad file content).
    """
    from windval.descriptors import load_descriptor  # local: avoids an import cycle

    name = format or sniff_format(path)
    if name not in READERS:
        raise ConfigError(f"unknown format {name!r}; known: {', '.join(sorted(READERS))}")
    reader = READERS[name]
    descriptor = options.pop("descriptor", None)
    if descriptor is None and reader.instrument:
        descriptor = reader.instrument
    desc_obj = load_descriptor(descriptor) if descriptor is not None else None
    try:
        return reader.read(path, descriptor=desc_obj, **options)
    except WindvalError as exc:
        raise exc.with_path(path) from None
