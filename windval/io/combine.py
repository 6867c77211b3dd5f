"""Several datasets of one instrument into one dataset along time, with their read reports.

Files are told apart by their paths, never by their names alone: an ASC SoDAR names its
daily files ``MMDD.sdr``, so an archive of two years holds two ``0605.sdr`` (in ``2018/`` and
``2019/``).  Both are kept (their records' own time stamps carry the year), and every listing
of the files in the merged dataset (``raw_files``, the title, the drop reasons and notes per
file) names each by :func:`file_labels`: ``2018/0605.sdr``, ``2019/0605.sdr``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path, PurePath

import numpy as np
import xarray as xr

from windval.contract import append_history
from windval.contract.qc import unify_qc
from windval.errors import DataError

__all__ = ["concat_along_time", "file_labels", "CONCAT_OPTIONS"]

#: How files are concatenated along ``time`` (also for ``xr.open_mfdataset(paths,
#: engine="windval", combine="nested", concat_dim="time", **CONCAT_OPTIONS)``): variables
#: without ``time`` and the station coordinates from the first file, heights joined.
CONCAT_OPTIONS: dict[str, str] = {
    "data_vars": "minimal",
    "coords": "minimal",
    "compat": "override",
    "join": "outer",
    "combine_attrs": "override",
}

_COUNT_ATTRS = ("windval_records_read", "windval_records_flagged", "windval_records_dropped")


def file_labels(paths: Sequence[str | os.PathLike[str]]) -> list[str]:
    """Names that tell the files apart: each file's name, with as many of its folders as
    it takes to be unique among ``paths``.

    Parameters
    ----------
    paths : sequence of path-like

    Returns
    -------
    list of str
        One label per path (POSIX separators); a path given twice keeps its whole text.

    Examples
    --------
    >>> file_labels(["sodar/2018/0605.sdr", "sodar/2019/0605.sdr", "sodar/2019/0606.sdr"])
    ['2018/0605.sdr', '2019/0605.sdr', '0606.sdr']
    >>> file_labels(["a/0605.sdr", "a/0605.sdr"])
    ['a/0605.sdr', 'a/0605.sdr']
    """
    parts = [PurePath(os.fspath(p)).parts for p in paths]

    def tail(i: int, k: int) -> tuple[str, ...]:
        return parts[i][-k:]

    labels = []
    for i, own in enumerate(parts):
        for k in range(1, len(own) + 1):
            if all(tail(j, k) != tail(i, k) for j in range(len(parts)) if j != i):
                labels.append("/".join(tail(i, k)))
                break
        else:
            labels.append(PurePath(os.fspath(paths[i])).as_posix())
    return labels


def _part_labels(parts: Sequence[xr.Dataset]) -> list[str]:
    """Each dataset's files as :func:`file_labels` names them, from the path it was read
    from (``encoding["source"]``); a dataset already merged keeps its ``raw_files``."""
    sources = []
    for ds in parts:
        raw = str(ds.attrs.get("raw_files", ""))
        source = ds.encoding.get("source")
        sources.append(
            os.fspath(source) if source and raw in ("", PurePath(os.fspath(source)).name) else None
        )
    known = [s for s in sources if s is not None]
    labels = iter(file_labels(known))
    return [
        next(labels) if s is not None else str(ds.attrs.get("raw_files", "?"))
        for ds, s in zip(parts, sources, strict=True)
    ]


def concat_along_time(parts: Sequence[xr.Dataset]) -> xr.Dataset:
    """Concatenate datasets of one instrument along ``time``, keeping the read reports.

    Parameters
    ----------
    parts : sequence of xarray.Dataset
        Datasets of one format, each with a ``time`` dimension, in any order.

    Returns
    -------
    xarray.Dataset
        One dataset sorted by time; counts of records read, flagged and dropped are summed,
        and the drop reasons list each file. Repeated time stamps across files are dropped
        (first kept) and counted. The QC variables are put on the union of the files' tests
        (:func:`windval.contract.qc.unify_qc`). Notes that differ between files are listed
        per file. Files are named by :func:`file_labels` of the paths they were read from
        (``raw_files``, title, drop reasons, notes): two of one name in different folders
        are both kept and told apart. Variables without ``time`` and the station
        coordinates are the first file's. Dask-backed parts stay lazy: only the time
        coordinates are read.
    """
    parts = list(parts)
    if len(parts) == 1:
        return parts[0]
    if any("time" not in ds.dims for ds in parts):
        raise DataError("these files have no time dimension and cannot be concatenated")
    by_time = sorted(range(len(parts)), key=lambda i: parts[i]["time"].values[0])
    labels = _part_labels(parts)
    parts, labels = [parts[i] for i in by_time], [labels[i] for i in by_time]
    parts = unify_qc(parts)
    t = np.concatenate([ds["time"].values for ds in parts])
    order = np.argsort(t, kind="stable")
    in_order = not np.any(order != np.arange(order.size))
    n_dup = 0
    if in_order:
        # files one after the other: repeats dropped file by file, so that every file stays
        # one chunk of its own (no index across files for dask to shuffle)
        dup = np.concatenate([[False], t[1:] == t[:-1]])
        n_dup = int(dup.sum())
        edges = np.cumsum([0] + [ds.sizes["time"] for ds in parts])
        parts = [
            ds if not dup[a:b].any() else ds.isel(time=np.flatnonzero(~dup[a:b]))
            for ds, a, b in zip(parts, edges[:-1], edges[1:], strict=True)
        ]
    merged = xr.concat(parts, dim="time", **CONCAT_OPTIONS)
    merged.attrs = dict(parts[0].attrs)
    for key in _COUNT_ATTRS:
        merged.attrs[key] = int(sum(int(ds.attrs.get(key, 0)) for ds in parts))
    reasons = [
        f"{label}: {ds.attrs['windval_drop_reasons']}"
        for ds, label in zip(parts, labels, strict=True)
        if ds.attrs.get("windval_drop_reasons", "none") != "none"
    ]
    merged.attrs["windval_drop_reasons"] = "; ".join(reasons) or "none"
    merged.attrs["raw_files"] = "; ".join(labels)
    if "windval_read_report_of" in merged.attrs:  # the report now covers every file
        merged.attrs["windval_read_report_of"] = merged.attrs["raw_files"]
    _merge_notes(merged, parts, labels)
    first = Path(str(parts[0].attrs.get("raw_files", ""))).name
    title = str(merged.attrs.get("title", ""))
    if first and title.endswith(f" from {first}"):
        title = title.removesuffix(first) + labels[0]
        merged.attrs["title"] = f"{title} to {labels[-1]} ({len(parts)} files)"
    if not in_order:
        merged = merged.isel(time=order)
        t = merged["time"].values
        dup = np.concatenate([[False], t[1:] == t[:-1]])
        n_dup = int(dup.sum())
        if n_dup:
            merged = merged.isel(time=np.flatnonzero(~dup))
    if n_dup:
        merged.attrs["windval_records_dropped"] += n_dup
        merged.attrs["windval_records_read"] -= n_dup
        extra = f"repeated time stamps across files (first kept): {n_dup}"
        old = merged.attrs["windval_drop_reasons"]
        merged.attrs["windval_drop_reasons"] = extra if old == "none" else f"{old}; {extra}"
    append_history(merged, f"concatenated {len(parts)} files along time")
    return merged


def _merge_notes(merged: xr.Dataset, parts: Sequence[xr.Dataset], labels: Sequence[str]) -> None:
    """Notes every file has once; the others with the label of their file (in place)."""
    per_file = [
        [n.strip() for n in str(ds.attrs.get("windval_notes", "")).split(" | ") if n.strip()]
        for ds in parts
    ]
    if not any(per_file):
        return
    common = [n for n in per_file[0] if all(n in notes for notes in per_file)]
    notes = list(common)
    for label, own in zip(labels, per_file, strict=True):
        notes.extend(f"{label}: {n}" for n in own if n not in common)
    merged.attrs["windval_notes"] = " | ".join(notes)
