"""xarray backend: ``xr.open_dataset(path, engine="windval")`` uses windval's readers.

xarray imports every installed backend's entry point when it lists its engines, for any
file it opens; the readers are therefore imported inside the methods, on first use only,
so that having windval installed costs other xarray users nothing.

Keywords
--------
* ``decode_times`` -- honoured: ``False`` returns every time variable as the numbers
  windval writes to NetCDF (float64 microseconds since midnight UTC of the first day,
  with ``units`` and ``calendar``), as a NetCDF file opened with ``decode_times=False``
  would.
* ``mask_and_scale`` -- accepted and ignored: windval's readers turn each format's own
  missing-value markers (``-9999``, blank fields, fill codes) into NaN while parsing and
  pack nothing, so there is no ``_FillValue``/``scale_factor`` encoding to undo; what was
  replaced is said in each variable's ``comment`` and the read report.
* Reader options, as for :func:`windval.open_dataset`: ``format``, ``utc_offset``,
  ``descriptor``, and for flight logs ``rate_hz``, ``site_ground_offset``,
  ``start_time`` ... Unknown options are a :class:`~windval.errors.ConfigError`.

Several files
-------------
A flight log's segment table is returned on ``time`` (:func:`windval.state.segments_on_time`)
so that ``xr.open_mfdataset`` over several logs concatenates them along ``time``. Its
combination keeps the *first* file's global attributes, read report included; every
dataset of this backend therefore names the file its report is about
(``windval_read_report_of``), so a merged dataset says which file's counts it holds. To
merge the reports (counts summed, drop reasons listed per file) use
:func:`windval.open_datasets` (in memory) or :func:`windval.open_mfdataset` (lazy);
``combine_attrs="drop_conflicts"`` drops the differing counts instead.

Laziness and memory
-------------------
The text formats windval reads cannot be read in parts: a file is parsed whole. Opening a
file parses it once to learn its structure (dimensions, coordinates, attributes) and keeps
in memory only the index coordinates, the time bounds and the variables without a ``time``
dimension; every variable on ``time`` is returned as a lazily indexed array that, when its
values are needed, takes them from the parsed file (parsing it again if it is no longer
cached). With ``chunks={}`` each variable of each file is one dask chunk, so an archive of
many files is processed one file at a time and the memory needed does not grow with the
number of files (``docs/archives.md``).

Parsed files are kept in a small per-process cache (:data:`PARSED_CACHE_SIZE` files,
least recently used out first; :func:`cache_info`, :func:`cache_clear`). Each variable's
chunk reads its file through that cache, so computing many variables of an archive larger
than the cache can parse a file several times; :func:`open_lazy` (used by
:func:`windval.open_mfdataset`) instead takes every variable of a file from one read task,
one parse per file and computation. A file that changed on disk after it was opened is an
error (:class:`~windval.errors.DataError`), never a silent mix of old and new content.
The lazy arrays pickle (they hold the path and the reader options), so dask.distributed
workers read the files themselves.
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import xarray as xr
from xarray.backends import BackendArray, BackendEntrypoint
from xarray.core import indexing

__all__ = [
    "WindvalBackendEntrypoint",
    "ENGINE_PREFIX",
    "format_engine",
    "PARSED_CACHE_SIZE",
    "cache_info",
    "cache_clear",
    "open_lazy",
]

#: Parsed files each process keeps (least recently used out first). Two dask threads
#: reading two files, plus the files the next tasks will want.
PARSED_CACHE_SIZE = 4


class WindvalBackendEntrypoint(BackendEntrypoint):
    """Open SoDAR, sonic anemometer and UAS log files through windval's readers."""

    description = (
        "SoDAR, sonic anemometer and UAS flight-log files read by windval "
        "(docs/formats.md, docs/uas-logs.md)"
    )
    open_dataset_parameters = (
        "filename_or_obj",
        "drop_variables",
        "decode_times",
        "mask_and_scale",
        "format",
        "utc_offset",
        "descriptor",
    )

    def open_dataset(  # type: ignore[override]
        self,
        filename_or_obj: str | os.PathLike[str],
        *,
        drop_variables: Any = None,
        decode_times: bool | None = None,
        mask_and_scale: bool | None = None,
        format: str | None = None,  # noqa: A002
        utc_offset: float | str | None = None,
        descriptor: Any = None,
        **options: Any,
    ) -> xr.Dataset:
        """Read a file with the windval reader chosen by ``format`` or by content.

        See the module docstring for ``decode_times`` and ``mask_and_scale``; ``options``
        are reader options (``rate_hz`` ... for flight logs).
        """
        del mask_and_scale  # nothing is masked or scaled on disk: see the module docstring
        import windval.accessor  # noqa: F401 (registers ds.windval on the datasets it returns)

        if utc_offset is not None:
            options["utc_offset"] = utc_offset
        if descriptor is not None:
            options["descriptor"] = descriptor
        source = _Source.of(filename_or_obj, format, options, decode_times is False)
        ds = _lazy(source, _parsed(source))
        if drop_variables:
            ds = ds.drop_vars(drop_variables, errors="ignore")
        # the reader has read and closed the file; xarray's open_mfdataset calls every
        # dataset's closer on close(), and a missing one was a TypeError there
        ds.set_close(_nothing_to_close)
        return ds

    def guess_can_open(self, filename_or_obj: Any) -> bool:
        """True when a windval instrument reader recognises the file's content."""
        if not isinstance(filename_or_obj, str | os.PathLike):
            return False
        from windval.errors import WindvalError
        from windval.io.registry import sniff_format

        try:
            return sniff_format(filename_or_obj) != "netcdf"
        except WindvalError:
            return False


def _nothing_to_close() -> None:
    """The closer of a dataset whose file the reader has already closed."""


# --------------------------------------------------------------------------- one engine per format

#: Module attribute of a format's engine: ``windval.backend:engine_<format>`` (the entry
#: points of ``pyproject.toml``, one per reader of :data:`windval.io.registry.READERS`).
ENGINE_PREFIX = "engine_"

_ENGINES: dict[str, type[WindvalBackendEntrypoint]] = {}


def format_engine(name: str) -> type[WindvalBackendEntrypoint]:
    """The xarray engine of one windval format (``xr.open_dataset(path, engine=name)``).

    Every engine is this one class made for a reader's name, so the engines follow the
    registry's table: the engine reads with that reader (no sniffing; a file of another
    format is the reader's :class:`~windval.errors.FormatError`) and takes the same keywords
    as ``engine="windval"``. Making the class imports nothing: the reader is looked up when a
    file is opened, so that xarray's listing of engines stays cheap.

    Parameters
    ----------
    name : str
        A format of :data:`windval.io.registry.READERS` (``"asc_sdr"``, ``"tlog"`` ...).

    Returns
    -------
    type
        A :class:`WindvalBackendEntrypoint` subclass (one per name, cached).
    """
    if name not in _ENGINES:

        class FormatEngine(WindvalBackendEntrypoint):
            description = f"{name} files read by windval's {name} reader (docs/formats.md)"

            def open_dataset(  # type: ignore[override]
                self,
                filename_or_obj: str | os.PathLike[str],
                *,
                format: str | None = None,  # noqa: A002
                **options: Any,
            ) -> xr.Dataset:
                from windval.errors import ConfigError
                from windval.io.registry import READERS

                if name not in READERS:
                    raise ConfigError(f"engine {name!r}: windval has no reader named {name!r}")
                if format not in (None, name):
                    raise ConfigError(f"engine {name!r} reads {name} files, not format={format!r}")
                return super().open_dataset(filename_or_obj, format=name, **options)

            def guess_can_open(self, filename_or_obj: Any) -> bool:
                """False: a format engine is chosen by name, never guessed."""
                return False

        FormatEngine.__name__ = FormatEngine.__qualname__ = f"{name.title()}BackendEntrypoint"
        _ENGINES[name] = FormatEngine
    return _ENGINES[name]


def __getattr__(attr: str) -> Any:
    """``engine_<format>``: the engine class of that format (:func:`format_engine`)."""
    if attr.startswith(ENGINE_PREFIX) and len(attr) > len(ENGINE_PREFIX):
        return format_engine(attr[len(ENGINE_PREFIX) :])
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


# --------------------------------------------------------------------------- lazy reading


@dataclass(frozen=True)
class _Source:
    """A file and how to read it: everything a process needs to parse it again."""

    path: str
    format: str | None
    options: tuple[tuple[str, Any], ...]
    encode_times: bool
    stamp: tuple[int, int]  # (st_mtime_ns, st_size) when opened

    @classmethod
    def of(
        cls,
        path: str | os.PathLike[str],
        format: str | None,  # noqa: A002
        options: dict[str, Any],
        encode_times: bool,
    ) -> _Source:
        full = os.path.abspath(os.fspath(path))
        return cls(full, format, tuple(sorted(options.items())), encode_times, _stamp(full))

    @property
    def key(self) -> Hashable:
        return (self.path, self.format, repr(self.options), self.encode_times, self.stamp)


def _stamp(path: str) -> tuple[int, int]:
    from windval.errors import FormatError

    try:
        st = os.stat(path)
    except OSError as exc:
        raise FormatError(f"cannot read the file: {exc.strerror}", path=path) from None
    return (st.st_mtime_ns, st.st_size)


def _read(source: _Source) -> xr.Dataset:
    """The whole file as windval reads it, as this backend returns it (in memory)."""
    from windval.io.netcdf import encode_times
    from windval.io.registry import get_reader
    from windval.reading import open_dataset
    from windval.state.segments import segments_on_time

    ds = open_dataset(source.path, format=source.format, **dict(source.options))
    kind = get_reader(source.path, source.format)
    if kind.kind == "log":
        ds = segments_on_time(ds)
    if kind.name != "netcdf":  # a windval NetCDF keeps its own attributes unchanged
        ds.attrs["windval_read_report_of"] = Path(source.path).name
    if source.encode_times:
        ds = encode_times(ds)
    return ds


class CacheInfo(NamedTuple):
    """Statistics of the parsed-file cache (like :func:`functools.lru_cache`'s)."""

    hits: int
    misses: int
    maxsize: int
    currsize: int


_CACHE: OrderedDict[Hashable, xr.Dataset] = OrderedDict()
_CACHE_LOCK = threading.Lock()
_PARSING: dict[Hashable, threading.Lock] = {}
_STATS = {"hits": 0, "misses": 0}


def cache_info() -> CacheInfo:
    """Hits (values served from a parsed file), misses (parses) and size of this process's
    cache of parsed files."""
    with _CACHE_LOCK:
        return CacheInfo(_STATS["hits"], _STATS["misses"], PARSED_CACHE_SIZE, len(_CACHE))


def cache_clear() -> None:
    """Forget every parsed file of this process and reset the statistics."""
    with _CACHE_LOCK:
        _CACHE.clear()
        _STATS.update(hits=0, misses=0)


def _parsed(source: _Source) -> xr.Dataset:
    """The parsed file, from the cache or parsed now (one parse per file at a time)."""
    from windval.errors import DataError

    if _stamp(source.path) != source.stamp:
        raise DataError("the file changed after it was opened; open it again", path=source.path)
    key = source.key
    with _CACHE_LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            _STATS["hits"] += 1
            return _CACHE[key]
        lock = _PARSING.setdefault(key, threading.Lock())
    with lock:  # another thread may be parsing this file: wait for it rather than parse twice
        with _CACHE_LOCK:
            if key in _CACHE:
                _CACHE.move_to_end(key)
                _STATS["hits"] += 1
                return _CACHE[key]
        ds = _read(source)
        with _CACHE_LOCK:
            _STATS["misses"] += 1
            _CACHE[key] = ds
            while len(_CACHE) > max(1, PARSED_CACHE_SIZE):
                _CACHE.popitem(last=False)
            _PARSING.pop(key, None)
    return ds


class _FileArray(BackendArray):
    """One variable of one file, read from the parsed file when indexed."""

    def __init__(self, source: _Source, name: Hashable, shape: tuple[int, ...], dtype: Any):
        self.source = source
        self.name = name
        self.shape = shape
        self.dtype = np.dtype(dtype)

    def __getitem__(self, key: indexing.ExplicitIndexer) -> np.ndarray:
        return indexing.explicit_indexing_adapter(
            key, self.shape, indexing.IndexingSupport.BASIC, self._raw_indexing_method
        )

    def _raw_indexing_method(self, key: tuple[Any, ...]) -> np.ndarray:
        return _values(_parsed(self.source), self.name, self.shape, self.dtype, key)


def _values(
    ds: xr.Dataset,
    name: Hashable,
    shape: tuple[int, ...],
    dtype: Any,
    key: tuple[Any, ...] = (),
) -> np.ndarray:
    """A copy of ``ds[name][key]``, checked against the shape and type seen at opening."""
    from windval.errors import DataError

    var = ds.variables.get(name)
    if var is None or var.shape != shape or var.dtype != dtype:
        raise DataError(
            f"variable {name} is not as it was when the file was opened; open it again",
            path=str(ds.encoding.get("source", "")) or None,
        )
    # a copy: whoever receives it may write to it; the cached parse stays as read
    return np.array(var.values[key] if key else var.values, copy=True)


def open_lazy(
    path: str | os.PathLike[str],
    format: str | None = None,  # noqa: A002
    **options: Any,
) -> xr.Dataset:
    """A file as a dask-backed dataset whose variables come from one task reading the file.

    Unlike ``xr.open_dataset(path, engine="windval", chunks={})``, where each variable's
    chunk reads the file for itself (through the parsed-file cache), every variable here is
    taken from the output of a single read task, so a computation parses each file exactly
    once whatever the order dask runs its tasks in. Used by :func:`windval.open_mfdataset`.

    Parameters
    ----------
    path : path-like
    format : str, optional
    **options
        Reader options.

    Returns
    -------
    xarray.Dataset
        One chunk per variable; index coordinates, time bounds and variables without
        ``time`` in memory.
    """
    source = _Source.of(path, format, options, False)
    return _lazy(source, _parsed(source), dask_arrays=True)


def _lazy(source: _Source, ds: xr.Dataset, dask_arrays: bool = False) -> xr.Dataset:
    """``ds`` with every variable on ``time`` (but the index and its bounds) made lazy:
    lazily indexed backend arrays, or dask arrays taken from one task reading the file."""
    bounds = ds["time"].attrs.get("bounds") if "time" in ds.variables else None
    keep = {*ds.xindexes, bounds}
    if dask_arrays:
        import dask
        import dask.array as da

        token = dask.base.tokenize(source.key)
        read = dask.delayed(_parsed, pure=True)(source, dask_key_name=f"windval-read-{token}")
    out: dict[Hashable, xr.Variable] = {}
    for name, var in ds.variables.items():
        if name in keep or "time" not in var.dims:
            out[name] = var.copy(deep=False)
            out[name].attrs = dict(var.attrs)
        elif dask_arrays:
            values = dask.delayed(_values, pure=True)(
                read, name, var.shape, var.dtype, dask_key_name=f"windval-{name}-{token}"
            )
            data = da.from_delayed(values, var.shape, var.dtype, name=f"windval-{name}-{token}-c")
            out[name] = xr.Variable(var.dims, data, attrs=dict(var.attrs))
        else:
            data = indexing.LazilyIndexedArray(_FileArray(source, name, var.shape, var.dtype))
            out[name] = xr.Variable(var.dims, data, attrs=dict(var.attrs))
        out[name].encoding = dict(var.encoding)
    lazy = xr.Dataset(
        {name: out[name] for name in ds.data_vars},
        coords={name: out[name] for name in ds.coords},
        attrs=dict(ds.attrs),
    )
    lazy.encoding = dict(ds.encoding)
    return lazy
