"""Files a run's process has read, kept in memory while they are unchanged.

The jobs of a run read the same files again and again: every flight log is read by the
interference flags of each SoDAR and by each model's estimate, every SoDAR product by every
profile comparison, every estimate by the hover, profile and truth comparisons. Reading a
DataFlash log or a SoDAR NetCDF costs a hundred times more than copying the dataset in
memory, so :func:`open_once` keeps what it read, keyed by the file's absolute path, device
and inode, size, modification and change times and the reader's options, with the same stamp
of any file an option names (a rewritten file is read again), and gives each
caller its own deep copy (a caller may change what it gets). At most :data:`CACHE_BYTES`
are kept, the least recently used dropped first, and a dataset larger than
:data:`LARGEST_KEPT` (a season's instrument file) is not kept at all. Each process (a dask
worker) has its own.
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from typing import Any

import xarray as xr

from windval.api import open_dataset

__all__ = ["CACHE_BYTES", "LARGEST_KEPT", "open_once", "clear"]

#: What the cache holds at most [bytes]. A day's working set is about 35 MB (the LR-SoDAR's
#: product, 27.5 MB on the Kentland day, which every profile job reads, with the job's
#: estimates of a few MB each); a season fills whatever the budget is with estimates and
#: logs read by one job or two, and a day does not: at 64 MB a 30-day twin's peak memory was
#: 1.25 times a day's, at 40 MB 1.19 (``tests/benchmarks/bench_season.py``), the Kentland
#: day as fast (88.9 s against 89.5, serially; docs/performance.md, round 5).
CACHE_BYTES = 40 * 2**20

#: The largest dataset kept [bytes]: the Kentland day's LR-SoDAR product (27.5 MB) is kept,
#: a season's instrument file is read each time instead.
LARGEST_KEPT = 32 * 2**20

_CACHE: OrderedDict[tuple[Any, ...], xr.Dataset] = OrderedDict()
_LOCK = threading.Lock()


def open_once(path: str | os.PathLike[str], *, keep: bool = True, **options: Any) -> xr.Dataset:
    """``windval.open_dataset(path, **options)`` read into memory, from the cache if unchanged.

    Parameters
    ----------
    path : path-like
        Any file :func:`windval.open_dataset` reads.
    keep : bool
        Keep what is read for the next caller (default). False: taken from the cache if
        there, else read and not kept, for a job that reads each of a season's files once
        when the next reader comes too late for the cache to hold it still.
    **options
        The reader's options (``rate_hz``, a mapping, ...).

    Returns
    -------
    xarray.Dataset
        The caller's own (deep) copy.
    """
    try:
        file = _stamp(path)
    except OSError:
        return open_dataset(path, **options).load()  # the reader's own error
    # an option naming a file (a CSV mapping, a descriptor) is part of the key by its stamp
    # too: a notebook that edits the mapping and runs again reads the log again
    named = [
        _stamp(v)
        for v in options.values()
        if isinstance(v, str | os.PathLike) and os.path.isfile(v)
    ]
    key = (os.path.abspath(path), file, repr(sorted(options.items())), tuple(named))
    with _LOCK:
        ds = _CACHE.get(key)
        if ds is not None and keep:
            _CACHE.move_to_end(key)  # a read not kept leaves the order as it was
    if ds is None:
        ds = open_dataset(path, **options).load()
        if not keep or ds.nbytes > LARGEST_KEPT:
            return ds  # too large to keep (a season's instrument file): the caller's own
        with _LOCK:
            _CACHE[key] = ds
            total = sum(d.nbytes for d in _CACHE.values())
            while total > CACHE_BYTES:
                _, dropped = _CACHE.popitem(last=False)
                total -= dropped.nbytes
    return ds.copy(deep=True)


def _stamp(path: str | os.PathLike[str]) -> tuple[int, ...]:
    """What changes when a file is rewritten: an atomic write makes a new inode and change
    time, so a file rewritten with the same size and, on a coarse clock, the same
    modification time is read again."""
    st = os.stat(path)
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def clear() -> None:
    """Forget everything read (tests; a long-lived process that wants the memory back)."""
    with _LOCK:
        _CACHE.clear()
