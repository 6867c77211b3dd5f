"""Opening files as datasets: the functions a notebook (and the command line) starts with.

These span layers: a raw ground-sensor file is read by its reader (:mod:`windval.io`), a
flight log is read into streams and put on a uniform grid as the UAS state dataset
(:mod:`windval.state`). Everything below this module works on datasets only.

Options are checked here once for every format:

* ``utc_offset`` is parsed (:func:`windval.io.common.parse_utc_offset`: hours or an ISO 8601
  offset such as ``+05:30``) and rejected when invalid, whatever the format. Where it does not
  apply (flight logs timed by GPS, NetCDF files, time stamps that carry their zone) the dataset
  says so in ``history`` and in the attribute ``windval_options_not_applied``.
* The state options (``rate_hz``, ``site_ground_offset``, ``raw``) belong to flight logs; a
  UAS state NetCDF written by windval is accepted wherever a flight log is (it keeps its own
  grid; a different ``rate_hz`` is noted as not applied), and any other file given state
  options is "not a flight log".
"""

from __future__ import annotations

import glob
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import dask
import numpy as np
import xarray as xr

import windval.accessor  # noqa: F401 (registers the ds.windval accessor)
from windval.backend import open_lazy
from windval.errors import ConfigError, DataError
from windval.io.combine import concat_along_time, file_labels
from windval.io.common import OPTIONS_NOT_APPLIED
from windval.io.registry import READERS, get_reader, sniff_format
from windval.reading import is_uas_state, not_a_log, open_dataset
from windval.validation.reference import point_wind, reference_dataset

__all__ = [
    "open_dataset",
    "open_datasets",
    "open_state",
    "open_reference",
    "is_uas_state",
    "describe",
    "open_mfdataset",
    "check_one_instrument",
]


def open_state(
    path: str | os.PathLike[str],
    format: str | None = None,  # noqa: A002 (public API name)
    **options: Any,
) -> xr.Dataset:
    """Read a flight log, or a UAS state NetCDF written by windval, as the UAS state.

    Parameters
    ----------
    path : path-like
        A flight log (any format of ``windval formats`` marked as a log) or a windval UAS
        state NetCDF (``windval convert`` of a log).
    format : str, optional
        Format name; recognised from the content when omitted.
    **options
        As for :func:`open_dataset` (``rate_hz``, ``utc_offset``, ``start_time`` ...).

    Returns
    -------
    xarray.Dataset
        The UAS state on a uniform UTC grid.

    Raises
    ------
    DataError
        When the file is not a flight log (a SoDAR, a sonic, another NetCDF ...).

    Examples
    --------
    >>> import windval
    >>> state = windval.open_state("flight.bin")  # doctest: +SKIP
    >>> same = windval.open_state("flight-state.nc")  # written by windval convert  # doctest: +SKIP
    """
    reader = get_reader(path, format)
    if reader.kind != "log" and reader.name != "netcdf":
        raise DataError(not_a_log(reader, None, ()), path=path)
    ds = open_dataset(path, format=reader.name, **options)
    if not is_uas_state(ds) and not options.get("raw"):
        raise DataError(not_a_log(reader, ds, ()), path=path)
    return ds


def open_reference(
    path: str | os.PathLike[str],
    format: str | None = None,  # noqa: A002 (public API name)
    *,
    source: str = "auto",
    **options: Any,
) -> xr.Dataset:
    """Read the wind of a reference anemometer as one time series.

    The reference is either a point anemometer's file (a Gill WindSonic, a Campbell TOA5,
    a NetCDF with a ``wind_speed`` on ``time`` ...) or the reference columns of a flight
    log whose authors time-matched one (``reference.wind_speed`` and
    ``reference.wind_from_direction`` of a tabular log, docs/uas-logs.md).

    Parameters
    ----------
    path : path-like
    format : str, optional
        Format name; recognised from the content when omitted.
    source : {"auto", "anemometer", "log"}
        What the file must be: a point anemometer, a flight log with reference columns,
        or either (decided by its format).
    **options
        Reader options (e.g. ``utc_offset``, ``start_time``).

    Returns
    -------
    xarray.Dataset
        ``wind_speed`` on ``time`` and, where the reference has a direction,
        ``wind_from_direction``, ``eastward_wind`` and ``northward_wind``; CF attributes,
        ``raw_files`` naming the file.

    Raises
    ------
    ConfigError
        When the file is a flight log and ``source="anemometer"``, an instrument file and
        ``source="log"``, or when it holds no wind of one point over time (a SoDAR).
    DataError
        When a flight log has no reference columns (a UAS state NetCDF keeps none).

    Examples
    --------
    >>> import windval
    >>> ref = windval.open_reference("sonic.txt")  # doctest: +SKIP
    >>> ref = windval.open_reference("solo_sonic.csv", source="log")  # doctest: +SKIP
    """
    if source not in ("auto", "anemometer", "log"):
        raise ConfigError(f"source must be 'auto', 'anemometer' or 'log', not {source!r}")
    reader = get_reader(path, format)
    as_log = reader.kind == "log" or (reader.name == "netcdf" and source == "log")
    if as_log and source == "anemometer":
        raise ConfigError(
            f"is a flight log ({reader.name}), not a reference anemometer; give a sonic "
            "anemometer file (or a NetCDF of one)",
            path,
        )
    if not as_log and source == "log":
        raise ConfigError(
            f"is a file of format {reader.name}, not a flight log with reference columns", path
        )
    if as_log and reader.name == "netcdf":
        if is_uas_state(open_dataset(path, format=reader.name)):
            raise DataError(
                "a UAS state NetCDF keeps no reference wind columns; give the raw log or a "
                "reference anemometer's file instead",
                path,
            )
        raise ConfigError("is a NetCDF file, not a flight log with reference columns", path)
    if as_log:
        raw = open_dataset(path, format=reader.name, raw=True, **options)
        if "reference_wind_speed" not in raw:
            raise DataError("the log has no reference wind columns (reference.wind_speed)", path)
        time = raw["time_reference"].values
        speed = raw["reference_wind_speed"].values.astype(np.float64)
        direction = (
            raw["reference_wind_from_direction"].values.astype(np.float64)
            if "reference_wind_from_direction" in raw
            else None
        )
        what = f"reference columns of {Path(path).name}"
        attrs = raw.attrs
    else:
        ds = open_dataset(path, format=reader.name, **options)
        time = ds["time"].values
        speed, direction = point_wind(ds, os.fspath(path))
        what = f"reference anemometer {Path(path).name}"
        attrs = ds.attrs
    return reference_dataset(
        time, speed, direction, what=what, attrs=attrs, raw_file=Path(path).name
    )


def open_datasets(
    paths: Sequence[str | os.PathLike[str]],
    format: str | None = None,  # noqa: A002 (public API name)
    *,
    progress: Callable[[str], None] | None = None,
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
    progress : callable, optional
        Called with each path just before it is read (e.g. to advance a progress bar).
    **options
        Reader options, as for :func:`open_dataset`.

    Returns
    -------
    xarray.Dataset
        One dataset (see :func:`windval.io.combine.concat_along_time`).

    Raises
    ------
    ConfigError
        Files of different formats; flight logs (each is a flight: convert them one by
        one, or estimate them together with :func:`windval.estimate_winds`); files of
        different stations or beam geometries (:func:`check_one_instrument`).
    """
    step = progress or (lambda path: None)
    if not paths:
        raise ConfigError("no input files given")
    if len(paths) == 1:
        step(os.fspath(paths[0]))
        return open_dataset(paths[0], format=format, **options)
    fmt = _one_format(paths, format)
    if READERS[fmt].kind == "log":
        raise ConfigError(_several_flights(paths, "flight logs"))
    parts = []
    for p in paths:
        step(os.fspath(p))
        parts.append(open_dataset(p, format=fmt, **dict(options)))
    check_one_instrument(parts)
    return concat_along_time(parts)


def _several_flights(paths: Sequence[str | os.PathLike[str]], what: str) -> str:
    """Why several flights are not concatenated, and what to do instead."""
    names = [Path(p).name for p in paths]
    listing = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
    return (
        f"{len(names)} {what} are {len(names)} flights, not one instrument's files along "
        f"time ({listing}); convert each on its own (windval convert LOG -o LOG.nc), or "
        "estimate them together (windval estimate LOG... -o wind.nc writes their estimates "
        "as CF trajectories)"
    )


#: Beam directions (coordinates on a beam dimension) that must agree between files of one
#: SoDAR [degrees]. Zenith angles are not compared: a phased array's beam tilt follows the
#: speed of sound (15.5-16.1 deg in the VALCEX files of one day).
_BEAM_AZIMUTH_TOLERANCE_DEG = 1.0


def check_one_instrument(parts: Sequence[xr.Dataset]) -> None:
    """Refuse datasets that are not of one instrument, before they are concatenated.

    Parameters
    ----------
    parts : sequence of xarray.Dataset
        Datasets from :func:`open_dataset`, one per file (``encoding["source"]`` names it).

    Raises
    ------
    ConfigError
        When the datasets are flights (UAS states or wind estimates: CF trajectories),
        or stations that differ in id (``station``), in position (``latitude``,
        ``longitude``) or in beam geometry (``beam_azimuth``; beam coordinates present in
        some files only).

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> a = xr.Dataset(coords={"time": [0], "station": "mcrae"})
    >>> check_one_instrument([a, a.assign_coords(time=[1])])  # one station: fine
    >>> check_one_instrument([a, a.assign_coords(station="primet")])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    windval.errors.ConfigError: the files are not of one instrument: station ids differ (...
    """
    if len(parts) < 2:
        return
    names = file_labels(
        [str(ds.encoding.get("source") or ds.attrs.get("raw_files", "?")) for ds in parts]
    )
    flights = [ds.attrs.get("featureType") == "trajectory" or is_uas_state(ds) for ds in parts]
    if any(flights):
        raise ConfigError(_several_flights(names, "UAS datasets (flight states or estimates)"))

    def listing(values: Sequence[str]) -> str:
        return ", ".join(f"{n}: {v}" for n, v in zip(names, values, strict=True))

    def refuse(what: str, values: Sequence[str]) -> None:
        raise ConfigError(
            f"the files are not of one instrument: {what} ({listing(values)}); convert "
            "each instrument's files on their own (and compare or fuse the results)"
        )

    ids = [str(ds["station"].values) if "station" in ds.coords else "" for ds in parts]
    if len(set(ids)) > 1:
        refuse("station ids differ", ids)
    for name in ("latitude", "longitude"):
        values = [
            float(ds[name].values) if name in ds.coords and ds[name].ndim == 0 else math.nan
            for ds in parts
        ]
        known = [v for v in values if math.isfinite(v)]
        if known and max(known) - min(known) > 1e-3:  # about 100 m
            refuse(f"station {name} differs", [f"{v:.5f}" for v in values])
    beams = [ds["beam_azimuth"] if "beam_azimuth" in ds.coords else None for ds in parts]
    if any(b is not None for b in beams) and not all(b is not None for b in beams):
        refuse(
            "some files record a beam geometry and others none",
            ["beam_azimuth " + _directions(b) if b is not None else "no beams" for b in beams],
        )
    if all(b is not None for b in beams):
        first = np.asarray(beams[0].values, dtype=np.float64)
        for b in beams[1:]:
            other = np.asarray(b.values, dtype=np.float64)
            diff = (
                np.abs((other - first + 180.0) % 360.0 - 180.0)
                if other.shape == first.shape
                else None
            )
            if diff is None or np.nanmax(diff, initial=0.0) > _BEAM_AZIMUTH_TOLERANCE_DEG:
                refuse(
                    "the beam azimuths differ", ["beam_azimuth " + _directions(x) for x in beams]
                )


def _directions(var: xr.DataArray) -> str:
    """Beam directions as text, e.g. ``80/170/0 deg`` (medians over time)."""
    values = np.asarray(var.values, dtype=np.float64)
    if values.ndim > 1:
        values = np.nanmedian(values, axis=tuple(range(1, values.ndim)))
    return "/".join(f"{v:g}" for v in values) + " deg"


def _time_span(ds: xr.Dataset) -> dict[str, Any] | None:
    if "time" not in ds.coords or ds["time"].size == 0:
        return None
    t = ds["time"].values
    return {
        "start": np.datetime_as_string(t[0], unit="us") + "Z",
        "end": np.datetime_as_string(t[-1], unit="us") + "Z",
        "steps": int(t.size),
    }


def _height_range(ds: xr.Dataset) -> dict[str, Any] | None:
    if "height" not in ds.variables:
        return None
    h = ds["height"].values
    h = h[np.isfinite(h)]
    if h.size == 0:
        return None
    out: dict[str, Any] = {"min_m": float(h.min()), "max_m": float(h.max())}
    if ds["height"].dims == ("height",):  # a profiler's levels (a flight's height is on time)
        steps = np.unique(np.round(np.diff(np.sort(h)), 3)) if h.size > 1 else np.array([])
        out["levels"] = int(h.size)
        out["step_m"] = float(steps[0]) if steps.size == 1 else None
    else:
        out["aircraft"] = True
    return out


def _segments(ds: xr.Dataset) -> list[dict[str, Any]]:
    out = []
    for i in range(ds.sizes.get("segment", 0)):
        start = ds["segment_start"].values[i]
        out.append(
            {
                "kind": str(ds["segment_kind"].values[i]),
                "start": np.datetime_as_string(start, unit="s") + "Z",
                "duration_s": _plain(
                    (ds["segment_end"].values[i] - start) / np.timedelta64(1, "s")
                ),
                "mean_ascent_rate_m_s": _plain(float(ds["segment_mean_ascent_rate"].values[i])),
                "mean_height_m": _plain(float(ds["segment_mean_height"].values[i])),
                "flight_mode": str(ds["segment_flight_mode"].values[i]),
            }
        )
    return out


def _plain(value: Any) -> Any:
    """An attribute value as JSON-compatible Python (numpy unpacked, NaN as None)."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


#: Variable attributes :func:`describe` lists (as they are in the dataset).
_SHOWN_ATTRS = ("standard_name", "units")


def describe(ds: xr.Dataset) -> dict[str, Any]:
    """What ``windval info`` shows about a dataset, as JSON-compatible values.

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset from :func:`open_dataset` (its ``encoding`` names the file and reader).

    Returns
    -------
    dict
        ``file``, ``format`` (the reader that read the file) with ``format_description``,
        ``content`` (for a windval NetCDF: what it holds, e.g. ``gill_windsonic data`` or
        ``UAS wind estimate (drbwindpro)``), ``instrument``, ``time`` (start, end, steps),
        ``heights``, ``records`` (read, flagged, dropped, drop_reasons), ``notes``,
        ``options_not_applied``, ``time_reference`` and ``time_fit``, ``segments`` and
        ``variables`` (name, standard_name, units, dims, shape).

    Examples
    --------
    >>> import windval
    >>> from windval.api import describe
    >>> describe(windval.open_dataset("0101.sdr"))["format"]  # doctest: +SKIP
    'asc_sdr'
    """
    attrs = ds.attrs
    name = str(ds.encoding.get("windval_reader") or attrs.get("windval_format") or "unknown")
    reader = READERS.get(name)
    content = None
    if name == "netcdf":
        if "windval_format" in attrs:
            content = f"{attrs['windval_format']} data"
            if is_uas_state(ds):
                content += " (UAS state)"
        elif "method" in attrs and "aircraft" in attrs:
            content = f"UAS wind estimate ({attrs['method']} with {attrs['aircraft']})"
        else:
            content = str(attrs.get("title", "not written by windval"))
    records = None
    if "windval_records_read" in attrs:
        records = {
            "read": _plain(attrs.get("windval_records_read")),
            "flagged": _plain(attrs.get("windval_records_flagged")),
            "dropped": _plain(attrs.get("windval_records_dropped")),
            "drop_reasons": str(attrs.get("windval_drop_reasons", "none")),
        }
    fit = None
    if attrs.get("time_fit_fixes_used"):
        fit = {
            "fixes_used": _plain(attrs["time_fit_fixes_used"]),
            "fixes_rejected": _plain(attrs.get("time_fit_fixes_rejected", 0)),
            "drift_ppm": _plain(attrs.get("time_fit_drift_ppm")),
            "residual_std_s": _plain(attrs.get("time_fit_residual_std_s")),
        }
    return {
        "file": str(ds.encoding.get("source", "")),
        "format": name,
        "format_description": reader.description if reader else None,
        "content": content,
        "instrument": str(attrs.get("source", "unknown")),
        "time": _time_span(ds),
        "heights": _height_range(ds),
        "records": records,
        "notes": [n for n in str(attrs.get("windval_notes", "")).split(" | ") if n],
        "options_not_applied": [
            n for n in str(attrs.get(OPTIONS_NOT_APPLIED, "")).split("; ") if n
        ],
        "time_reference": attrs.get("time_reference"),
        "time_fit": fit,
        "segments": _segments(ds) if "segment_kind" in ds else [],
        "variables": [
            {
                "name": str(vname),
                **{key: var.attrs.get(key) for key in _SHOWN_ATTRS},
                "dims": [str(d) for d in var.dims],
                "shape": [int(n) for n in var.shape],
            }
            for vname, var in ds.data_vars.items()
        ],
    }


def _one_format(paths: Sequence[str | os.PathLike[str]], format: str | None) -> str:  # noqa: A002
    """The format of every file (given, or recognised from each file's content)."""
    formats = {os.fspath(p): (format or sniff_format(p)) for p in paths}
    if len(set(formats.values())) > 1:
        listing = ", ".join(f"{Path(p).name}: {f}" for p, f in formats.items())
        raise ConfigError(f"inputs are of different formats ({listing}); convert them separately")
    return next(iter(formats.values()))


def open_mfdataset(
    paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    format: str | None = None,  # noqa: A002 (public API name)
    *,
    chunks: Mapping[str, int] | str | int | None = None,
    parallel: bool = False,
    **options: Any,
) -> xr.Dataset:
    """Open an archive of files of one instrument lazily, as one dataset along ``time``.

    Each file is opened with :func:`windval.backend.open_lazy`: opening parses it once for
    its structure and keeps only its coordinates; a computation reads it again, once, when
    it needs its data, a file at a time (``docs/archives.md``). The files
    are then combined as :func:`open_datasets` combines them (sorted by time, repeated time
    stamps across files dropped and counted, read reports merged, QC tests unified), so the
    two give identical datasets, one lazy and one in memory.

    Parameters
    ----------
    paths : str, path-like or sequence of path-like
        The files, in any order, or a glob pattern (``"sodar/2018*.dat"``).
    format : str, optional
        Registered format name; recognised from each file's content when omitted. All files
        must be of the same format.
    chunks : mapping, str or int, optional
        Dask chunks of each file's variables (as for :meth:`xarray.Dataset.chunk`); default:
        one chunk per variable and file (a file is parsed whole anyway).
    parallel : bool
        Open the files in parallel as dask tasks (on the current scheduler: threads, or the
        workers of a dask.distributed client).
    **options
        Reader options, as for :func:`open_dataset` (``utc_offset``, ``descriptor`` ...).

    Returns
    -------
    xarray.Dataset
        Dask-backed on ``time`` (the time and other index coordinates in memory).

    Raises
    ------
    ConfigError
        No file, files of different formats, several flight logs, or files of different
        stations or beam geometries (:func:`check_one_instrument`).
    WindvalError
        For a file that cannot be read (at opening), or one that changed on disk after it
        was opened (when its data are computed).

    Examples
    --------
    >>> import windval
    >>> sr = windval.open_mfdataset("sr-sodar/2018*.dat", utc_offset=-4)  # doctest: +SKIP
    >>> blocks = windval.validation.block_average(sr, "300s")  # lazy  # doctest: +SKIP
    >>> windval.to_netcdf(blocks, "sr-300s.nc")  # computed a file at a time  # doctest: +SKIP
    """
    if isinstance(paths, str | os.PathLike):
        pattern = os.path.expanduser(os.fspath(paths))
        files: list[str | os.PathLike[str]] = sorted(glob.glob(pattern)) or [pattern]
        if not glob.has_magic(pattern) and not os.path.exists(pattern):
            raise ConfigError(f"no such file: {pattern}")
        if glob.has_magic(pattern) and not glob.glob(pattern):
            raise ConfigError(f"no file matches {pattern!r}")
    else:
        files = list(paths)
    if not files:
        raise ConfigError("no input files given")
    fmt = _one_format(files, format)
    if READERS[fmt].kind == "log" and len(files) > 1:
        raise ConfigError(_several_flights(files, "flight logs"))

    def one(path: str | os.PathLike[str]) -> xr.Dataset:
        ds = open_lazy(path, fmt, **options)
        return ds if not chunks else ds.chunk(chunks)

    if parallel:
        parts = list(dask.compute(*[dask.delayed(one)(p) for p in files]))
    else:
        parts = [one(p) for p in files]
    check_one_instrument(parts)
    return concat_along_time(parts)
