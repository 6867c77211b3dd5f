"""CF NetCDF output (atomic) and reading windval's own NetCDF files back.

The encoding is chosen so that files pass ``compliance-checker --test=cf:1.8``
with no high-priority failure and reopen into an identical dataset:

* ``time`` (and every other ``datetime64`` variable) as float64 **microseconds since
  midnight UTC of the dataset's first day** (``calendar = "standard"``). The values are
  whole numbers, exact in float64, so windval's reader gets every microsecond stamp back
  exactly. Plain ``xr.open_dataset`` multiplies them by 1000 in float64 to get
  nanoseconds: that is exact below 2**53 ns (104 days after the epoch), which is why the
  epoch is the first day and not 1970 (from 1970 the product is off by up to 128 ns). A
  dataset spanning more than 104 days decodes in plain xarray to within a few ns
  (windval's reader stays exact). int64 would be exact for any span, but CF-1.8 allows
  no 64-bit integers (compliance-checker's cf:1.8 fails them), so it is not used. NaT,
  where a non-coordinate time variable has it, is NaN (the fill value). Files of earlier
  versions (microseconds since 1970) are read exactly too.
* No ``_FillValue`` on coordinate variables or bounds (CF forbids it there); auxiliary
  coordinates (a flight's position, an unknown station position) may hold NaN, with NaN
  fill (CF-1.8 9.6 allows missing values in discrete-sampling-geometry coordinates).
* Integer QC variables without fill values; float data with NaN fill.
* Compression: every variable (coordinates included) is written with zlib level
  :data:`COMPRESSION_LEVEL` and the shuffle filter unless ``compress=False``; strings
  as fixed-width character arrays so that they compress too. The level was chosen with
  ``tests/benchmarks/bench_netcdf.py`` (size and time against the uncompressed write).

Files are written through :func:`windval.io.atomic.atomic_output`: to a temporary file in
the target folder, flushed to disk and renamed over the target, so a reader never sees a
half-written file; new files get the mode ``open()`` would give them (umask respected), a
replaced file keeps its mode; write failures are :class:`~windval.errors.OutputError`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from windval.errors import FormatError
from windval.io.atomic import atomic_output
from windval.io.reader import Reader

__all__ = ["to_netcdf", "read_netcdf", "encode_times", "COMPRESSION_LEVEL"]

_TIME_UNITS = "microseconds since {epoch} 00:00:00"
#: The units windval writes (any epoch date); earlier versions wrote the 1970 epoch.
_TIME_UNITS_RE = re.compile(r"^microseconds since (\d{4}-\d{2}-\d{2})(?:[ T]00:00:00)?$")
#: zlib level of :func:`to_netcdf` (see tests/benchmarks/bench_netcdf.py).
COMPRESSION_LEVEL = 4
#: Attributes that are always arrays in windval datasets, even with one element.
_ARRAY_ATTRS = ("flag_masks", "flag_values", "valid_range", "actual_range")


def _encoding(ds: xr.Dataset, compress: bool) -> dict[str, dict[str, object]]:
    enc: dict[str, dict[str, object]] = {}
    bounds = {v.attrs["bounds"] for v in ds.variables.values() if "bounds" in v.attrs}
    for name, var in ds.variables.items():
        e: dict[str, object] = {}
        is_coord = name in ds.coords or name in bounds
        if var.dtype.kind in "US":
            e["dtype"] = "S1"  # fixed-width characters: compressible, unlike NetCDF-4 vlen
        elif name in ds.coords and name not in ds.dims and var.dtype.kind == "f":
            # auxiliary coordinates (a flight's position, a station's) may miss values (CF 9.6)
            e["_FillValue"] = np.nan if bool(np.isnan(var.values).any()) else None
        elif is_coord or not np.issubdtype(var.dtype, np.floating):
            e["_FillValue"] = None
        if compress and var.ndim > 0:
            e.update(zlib=True, complevel=COMPRESSION_LEVEL, shuffle=True)
        enc[str(name)] = e
    return enc


def _clean_attrs(attrs: dict[object, object]) -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in attrs.items():
        if value is None:
            continue
        if isinstance(value, bool | np.bool_):
            value = int(value)
        elif isinstance(value, list | tuple):
            value = np.asarray(value)
        elif isinstance(value, dict):
            value = str(value)
        out[str(key)] = value
    return out


def _epoch(ds: xr.Dataset) -> np.datetime64:
    """Midnight UTC of the earliest time stamp of any time variable (1970 when none)."""
    firsts = [
        np.nanmin(v.values.astype("datetime64[us]"))
        for v in ds.variables.values()
        if np.issubdtype(v.dtype, np.datetime64) and v.size and not np.isnat(v.values).all()
    ]
    if not firsts:
        return np.datetime64("1970-01-01", "D")
    return min(firsts).astype("datetime64[D]")


def _encode_time(var: xr.Variable, epoch: np.datetime64) -> xr.Variable:
    """datetime64 -> float64 whole microseconds since ``epoch``, exactly."""
    t = var.values.astype("datetime64[us]")
    nat = np.isnat(t)
    us = (t - epoch.astype("datetime64[us]")).astype(np.int64).astype(np.float64)
    us[nat] = np.nan
    attrs = dict(var.attrs, units=_TIME_UNITS.format(epoch=epoch), calendar="standard")
    return xr.Variable(var.dims, us, attrs=attrs)


def encode_times(ds: xr.Dataset) -> xr.Dataset:
    """Every ``datetime64`` variable as the numbers :func:`to_netcdf` writes.

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    xarray.Dataset
        A new dataset: time variables as float64 microseconds since midnight UTC of the
        first day, with ``units`` and ``calendar`` attributes (NaT as NaN).
    """
    epoch = _epoch(ds)
    out = ds.copy(deep=False)
    for name, var in ds.variables.items():
        if np.issubdtype(var.dtype, np.datetime64):
            enc = _encode_time(var, epoch)
            if name in ds.coords:
                out = out.assign_coords({name: enc})
            else:
                out[name] = enc
    return out


def _prepared(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy(deep=False)
    out.attrs = _clean_attrs(dict(ds.attrs))
    epoch = _epoch(ds)
    for name in list(out.variables):
        var = out.variables[name]
        if np.issubdtype(var.dtype, np.datetime64):
            var = _encode_time(var, epoch)
        if var.chunks is not None and var.dtype != object:
            values = var.data  # dask: written chunk by chunk, never whole in memory
        else:
            values = var.values
            if values.dtype == object and all(isinstance(v, str) for v in values.ravel()):
                values = values.astype(str)  # fixed width: compressible (see _encoding)
        var = xr.Variable(var.dims, values, attrs=_clean_attrs(dict(var.attrs)))
        if name in out.coords:
            out = out.assign_coords({name: var})
        else:
            out[name] = var
    return out


def to_netcdf(ds: xr.Dataset, path: str | os.PathLike[str], *, compress: bool = True) -> Path:
    """Write a dataset as CF NetCDF-4, atomically.

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset following the windval data contract.
    path : path-like
        Target file; replaced only once the new file is complete (a symbolic link is
        written through; a read-only file is refused, see :mod:`windval.io.atomic`).
    compress : bool
        zlib (level :data:`COMPRESSION_LEVEL`, shuffle) on every variable (default); False
        writes uncompressed, which is faster to write and to read back.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    OutputError
        When the file cannot be written (folder missing, read-only target, disk full ...).

    Notes
    -----
    Dask-backed variables are computed and written chunk by chunk in one pass (all variables
    together, so shared work is done once); string (object) and time variables are computed
    whole before writing.
    """
    prepared = _prepared(ds)
    encoding = _encoding(prepared, compress)
    # The NetCDF library reports a failed write (disk full, file-size limit) as RuntimeError.
    with atomic_output(path, library_errors=(RuntimeError,)) as tmp:
        prepared.to_netcdf(tmp, format="NETCDF4", engine="netcdf4", encoding=encoding)
    return Path(path)


def read_netcdf(
    path: str | os.PathLike[str],
    *,
    descriptor: object = None,
    time: slice | Sequence[int] | np.ndarray | None = None,
    variables: Iterable[str] | None = None,
) -> xr.Dataset:
    """Read a NetCDF file fully into memory, or some of its records (the file is closed
    afterwards).

    Parameters
    ----------
    path : path-like
    descriptor : ignored
        Accepted for a uniform reader signature.
    time : slice or sequence of int, optional
        Only these records (positions along ``time``), the others not read: the same
        dataset as ``read_netcdf(path).isel(time=time)`` (a season's product a day at a time).
    variables : iterable of str, optional
        Only those of these data variables that the file has, with the coordinates.

    Returns
    -------
    xarray.Dataset
    """
    try:
        with xr.open_dataset(
            path, engine="netcdf4", decode_times=False, mask_and_scale=False
        ) as raw:
            if variables is not None:
                wanted = set(variables)
                raw = raw.drop_vars([v for v in raw.data_vars if v not in wanted])
            if time is not None and "time" in raw.dims:
                raw = raw.isel(time=time)
            raw = raw.load()
        ds = _decode_times(raw)
    except (OSError, ValueError, TypeError) as exc:
        raise FormatError(f"cannot read NetCDF file: {exc}", path=path) from None
    for var in ds.variables.values():
        for key in _ARRAY_ATTRS:
            if key in var.attrs:  # NetCDF returns one-element arrays as scalars
                var.attrs[key] = np.atleast_1d(var.attrs[key])
    return ds


def _decode_times(raw: xr.Dataset) -> xr.Dataset:
    """Decode time variables exactly to the microsecond, then let xarray decode the rest.

    windval writes int64 microseconds (decoded exactly, NaT at the fill value); files of
    earlier versions hold float64 microseconds, which xarray decodes by floating-point
    multiplication (off by up to 128 ns), so they are rounded to whole microseconds here.
    """
    exact = {}
    # CF bounds variables carry no units of their own: they inherit their parent's.
    bounds_of_time = {
        v.attrs["bounds"]
        for v in raw.variables.values()
        if "bounds" in v.attrs and _TIME_UNITS_RE.match(str(v.attrs.get("units", "")))
    }
    for name, var in raw.variables.items():
        units = str(
            var.attrs.get(
                "units",
                raw.variables[_parent(raw, name)].attrs["units"] if name in bounds_of_time else "",
            )
        )
        match = _TIME_UNITS_RE.match(units)
        if match and var.dtype.kind in "fiu":
            epoch = np.datetime64(match.group(1), "D").astype("datetime64[us]")
            values = var.values.astype(np.float64)
            bad = ~np.isfinite(values)
            fill = var.attrs.get("_FillValue")
            if fill is not None and np.isfinite(fill):
                bad |= values == fill
            us = np.round(np.where(bad, 0.0, values)).astype(np.int64)
            times = (epoch + us.astype("timedelta64[us]")).astype("datetime64[ns]")
            times[bad] = np.datetime64("NaT")
            drop = ("units", "calendar", "_FillValue")
            attrs = {k: v for k, v in var.attrs.items() if k not in drop}
            exact[name] = xr.Variable(var.dims, times, attrs=attrs)
            exact[name].encoding = {"units": units, "calendar": "standard", "dtype": "float64"}
    rest = xr.decode_cf(raw.drop_vars(list(exact)), decode_times=True)
    for name, var in exact.items():
        if name in raw.coords:
            rest = rest.assign_coords({name: var})
        else:
            rest[name] = var
    return (
        rest[list(raw.data_vars)]
        .assign_coords({c: rest[c] for c in raw.coords})
        .assign_attrs(rest.attrs)
    )


def _parent(raw: xr.Dataset, bounds: str) -> str:
    """The variable whose ``bounds`` attribute names ``bounds``."""
    return next(str(n) for n, v in raw.variables.items() if v.attrs.get("bounds") == bounds)


def _sniff(head: bytes, path: str) -> int:
    return 100 if head[:4] == b"\x89HDF" or head[:3] == b"CDF" else 0


READER = Reader(
    name="netcdf",
    description="NetCDF file (e.g. one written by windval)",
    sniff=_sniff,
    read=read_netcdf,
    extensions=(".nc", ".nc4", ".cdf"),
)
