"""The one reading core: any file windval reads, opened as a dataset.

:func:`open_dataset` is what :mod:`windval.api` offers (and re-exports) and what the xarray
backend (:mod:`windval.backend`) parses each file with: it sits below both, so that neither
imports the other to read a file. A raw ground-sensor file is read by its reader
(:mod:`windval.io`), a flight log is read into streams and put on a uniform grid as the UAS
state dataset (:mod:`windval.state`). Options are checked here once for every format (see
:mod:`windval.api`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import xarray as xr

from windval.contract import append_history
from windval.errors import ConfigError, DataError, WindvalError
from windval.io.common import OFFSET_NOT_USED, OPTIONS_NOT_APPLIED, parse_utc_offset
from windval.io.logs.streams import parse_start_time
from windval.io.reader import Reader
from windval.io.registry import get_reader, read
from windval.state.build import STATE_OPTIONS, build_state, native_dataset

__all__ = ["open_dataset", "is_uas_state", "not_a_log"]


def is_uas_state(ds: xr.Dataset) -> bool:
    """Whether ``ds`` is a UAS state dataset (from a flight log, or its windval NetCDF).

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    bool
        True when it has the state's attitude and grid rate.
    """
    return "platform_roll" in ds.data_vars and "grid_rate_hz" in ds.attrs


def _not_applied(ds: xr.Dataset, notes: Sequence[str]) -> xr.Dataset:
    """Record options that did not apply in ``history`` and ``windval_options_not_applied``."""
    if not notes:
        return ds
    old = str(ds.attrs.get(OPTIONS_NOT_APPLIED, ""))
    ds.attrs[OPTIONS_NOT_APPLIED] = "; ".join([old, *notes] if old else notes)
    for note in notes:
        append_history(ds, f"option {note}")
    return ds


def _offset_option(reader: Reader, options: dict[str, Any], notes: list[str]) -> float | None:
    """Parse ``utc_offset`` (any format); drop it, with a note, where the reader takes none."""
    if options.get("utc_offset") is None:
        options.pop("utc_offset", None)
        return None
    offset = parse_utc_offset(options["utc_offset"])
    if "utc_offset" in reader.options:
        options["utc_offset"] = offset
    else:
        del options["utc_offset"]
        why = (
            "the flight log is timed by its own (GPS) clock"
            if reader.kind == "log"
            else f"{reader.name} files carry UTC time"
        )
        notes.append(f"utc_offset {offset:+g} h not applied: {why}")
    return offset


def _state_file(ds: xr.Dataset, state: dict[str, Any], notes: list[str]) -> xr.Dataset:
    """A UAS state NetCDF given state options: its own grid, with notes; ``raw`` refused."""
    if state.get("raw"):
        raise ConfigError(
            "is a windval UAS state file (gridded), not a flight log with native streams; "
            "open the raw log with raw=True"
        )
    grid = float(ds.attrs["grid_rate_hz"])
    rate = _number(state, "rate_hz", grid)
    if not math.isclose(rate, grid, rel_tol=1e-9):
        notes.append(
            f"rate_hz {rate:g} Hz not applied: the state file is on its {grid:g} Hz grid "
            "(read the raw log again to change it)"
        )
    offset = _number(state, "site_ground_offset", 0.0)
    if offset != 0.0:
        notes.append(
            f"site_ground_offset {offset:g} m not applied: the state file's heights "
            "are already above the site's ground"
        )
    return ds


def _number(options: dict[str, Any], name: str, default: float) -> float:
    """``options[name]`` as a finite float (``default`` when absent), or ConfigError."""
    value = options.get(name)
    if value is None:
        return default
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = math.nan
    if isinstance(value, bool) or not math.isfinite(out):
        raise ConfigError(f"{name} {value!r} is not a number")
    return out


def open_dataset(
    path: str | os.PathLike[str],
    format: str | None = None,  # noqa: A002 (public API name)
    **options: Any,
) -> xr.Dataset:
    """Read a raw instrument file, a flight log or a windval NetCDF file into a dataset.

    Parameters
    ----------
    path : path-like
        The file.
    format : str, optional
        A registered format name (``windval formats``); recognised from the content
        when omitted.
    **options
        Reader options, e.g. ``utc_offset`` (hours or ``±hh:mm``, local = UTC + offset;
        validated for every format, noted in ``history`` where it does not apply) or
        ``descriptor`` (an instrument descriptor name, path or object). Flight logs
        also take ``rate_hz`` (grid rate, default 10 Hz), ``site_ground_offset`` [m]
        and ``raw`` (the native per-message streams instead of the state); so does a
        UAS state NetCDF written by windval (it keeps its grid). Unknown options raise
        :class:`~windval.errors.ConfigError`.

    Returns
    -------
    xarray.Dataset
        A dataset following the windval data contract; for a flight log, the UAS
        state on a uniform UTC grid. ``ds.encoding["source"]`` is the path read and
        ``ds.encoding["windval_reader"]`` the reader's format name.

    Raises
    ------
    WindvalError
        For unreadable or unusable input (never another exception type for
        bad file content).

    Examples
    --------
    >>> import windval
    >>> ds = windval.open_dataset("0101.sdr")  # doctest: +SKIP
    >>> state = windval.open_dataset("flight.bin", rate_hz=10)  # doctest: +SKIP
    """
    try:
        reader = get_reader(path, format)
        notes: list[str] = []
        options = dict(options)
        offset = _offset_option(reader, options, notes)
        state = {k: options.pop(k) for k in list(options) if k in STATE_OPTIONS}
        if reader.kind == "log":
            if options.get("start_time") is not None:
                parse_start_time(options["start_time"])  # checked also where GPS time wins
            streams = read(path, reader.name, **options)
            if state.get("raw"):
                ds = native_dataset(streams)
            else:
                ds = build_state(
                    streams,
                    rate_hz=_number(state, "rate_hz", 10.0),
                    site_ground_offset=_number(state, "site_ground_offset", 0.0),
                )
        else:
            ds = read(path, reader.name, **options)
            if state and is_uas_state(ds):
                ds = _state_file(ds, state, notes)
            elif state:
                raise DataError(not_a_log(reader, ds, sorted(state)))
    except WindvalError as exc:
        raise exc.with_path(path) from None
    if offset is not None and "utc_offset" in reader.options:  # taken, but maybe not used
        read_notes = str(ds.attrs.get("windval_notes", "")).split(" | ")
        notes += [n for n in read_notes if n.startswith(OFFSET_NOT_USED)]
    _not_applied(ds, notes)
    ds.encoding["source"] = os.fspath(path)
    ds.encoding["windval_reader"] = reader.name
    return ds


def not_a_log(reader: Reader, ds: xr.Dataset | None, options: Sequence[str]) -> str:
    """The message for a file that is not a flight log where one is needed."""
    what = f"a file of format {reader.name} ({reader.description})"
    if reader.name == "netcdf" and ds is not None:
        inner = ds.attrs.get("windval_format") or ds.attrs.get("title") or "not a UAS state"
        what = f"a NetCDF file of {inner} data, no windval UAS state"
    need = f" ({', '.join(options)} apply to flight logs only)" if options else ""
    return (
        f"is {what}, not a flight log{need}; give a UAS flight log (windval formats lists "
        "them) or a UAS state NetCDF written by windval convert"
    )
