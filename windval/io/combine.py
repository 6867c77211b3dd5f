"""Reading several files of one instrument into one dataset along time."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval.errors import ConfigError, DataError
from windval.io.registry import open_dataset, sniff_format
from windval.schema import append_history

__all__ = ["open_datasets"]

_COUNT_ATTRS = ("windval_records_read", "windval_records_flagged", "windval_records_dropped")


def open_datasets(
    paths: Sequence[str | os.PathLike[str]],
    format: str | None = None,  # noqa: A002 (public API name)
    **options: Any,
) -> xr.Dataset:
    """Read files of one instrument and concatenate them along ``time``.

    Parameters
    ----------
    paths : sequence of path-like
        The files, in any order (the result is sorted by time).
    format : str, optional
        Registered format name; recognised from each file's content when
        omitted. All files must be of the same format.
    **options
        Reader options, as for :func:`windval.open_dataset`.

    Returns
    -------
    xarray.Dataset
        One dataset; counts of records read, flagged and dropped are summed,
        and the drop reasons list each file. Repeated time stamps across files
        are dropped (first kept) and counted.
    """
    if not paths:
        raise ConfigError("no input files given")
    if len(paths) == 1:
        return open_dataset(paths[0], format=format, **options)
    formats = {os.fspath(p): (format or sniff_format(p)) for p in paths}
    if len(set(formats.values())) > 1:
        listing = ", ".join(f"{Path(p).name}: {f}" for p, f in formats.items())
        raise ConfigError(f"inputs are of different formats ({listing}); convert them separately")
    fmt = next(iter(formats.values()))
    parts = [open_dataset(p, format=fmt, **dict(options)) for p in paths]
    if any("time" not in ds.dims for ds in parts):
        raise DataError("these files have no time dimension and cannot be concatenated")
    parts.sort(key=lambda ds: ds["time"].values[0])
    merged = xr.concat(
        parts,
        dim="time",
        data_vars="minimal",
        coords="minimal",
        compat="override",
        join="outer",
        combine_attrs="override",
    )
    merged.attrs = dict(parts[0].attrs)
    for key in _COUNT_ATTRS:
        merged.attrs[key] = int(sum(int(ds.attrs.get(key, 0)) for ds in parts))
    reasons = [
        f"{Path(str(ds.attrs.get('raw_files', '?'))).name}: {ds.attrs['windval_drop_reasons']}"
        for ds in parts
        if ds.attrs.get("windval_drop_reasons", "none") != "none"
    ]
    merged.attrs["windval_drop_reasons"] = "; ".join(reasons) or "none"
    merged.attrs["raw_files"] = "; ".join(str(ds.attrs.get("raw_files", "")) for ds in parts)
    merged = merged.isel(time=np.argsort(merged["time"].values, kind="stable"))
    t = merged["time"].values
    dup = np.concatenate([[False], t[1:] == t[:-1]])
    if dup.any():
        merged = merged.isel(time=np.flatnonzero(~dup))
        merged.attrs["windval_records_dropped"] += int(dup.sum())
        merged.attrs["windval_records_read"] -= int(dup.sum())
        extra = f"repeated time stamps across files (first kept): {int(dup.sum())}"
        old = merged.attrs["windval_drop_reasons"]
        merged.attrs["windval_drop_reasons"] = extra if old == "none" else f"{old}; {extra}"
    append_history(merged, f"concatenated {len(parts)} files along time")
    return merged
