"""Physical plausibility bounds: the one place they are applied to what a reader returns.

A damaged file (bit flips, scaled numbers, year 9999 ...) can hold values no instrument
measures. :func:`apply_bounds` applies the bounds of the instrument descriptor
(:class:`windval.config.instruments.Bounds`, the ``bounds:`` section of
``instruments/*.yaml``) to every dataset a ground reader returns, and
:func:`bound_streams` the physical limits of a flight log's attitude to its streams;
:func:`windval.io.registry.read` calls them, so no reader applies bounds by hand.

- A record whose time is outside the instrument's era (``years``) or far outside the
  file's own span (``span_margin_h``) is dropped and counted in the read report.
- A wind value outside its range is set to NaN and flagged ``outside_physical_bounds``
  (QC bit); the horizontal wind of a sample (speed, direction, components) goes together.
- A variable the instrument must give (``required``) that is absent or all-missing after
  this is an error, unless ``allow_empty`` is given.
"""

from __future__ import annotations

import datetime as _dt
import os

import numpy as np
import pandas as pd
import xarray as xr

from windval.config.instruments import Bounds, InstrumentDescriptor
from windval.contract.qc import add_qc
from windval.errors import DataError
from windval.io.logs.streams import UasStreams, time_outliers

__all__ = [
    "ATTITUDE_LIMIT_DEG",
    "BOUNDS_FLAG",
    "LOG_BOUNDS",
    "apply_bounds",
    "bound_streams",
    "era",
]

#: QC meaning of a value outside the descriptor's bounds.
BOUNDS_FLAG = "outside_physical_bounds"

#: Largest roll and pitch an attitude can have [degree]: the ranges of the ZYX Euler angles
#: (roll ±180, pitch ±90). A roll between 90 and 180 is a vehicle upside down: real (the
#: 2018-09-17 tlog sample tumbles to 175 deg in its crash), so it is kept.
ATTITUDE_LIMIT_DEG = {"roll": 180.0, "pitch": 90.0}

#: Bounds of flight logs (no instrument descriptor): times from the GPS epoch (1980) to next
#: year; the attitude limits are :data:`ATTITUDE_LIMIT_DEG`.
LOG_BOUNDS = Bounds(years=(1980, None), required=[])

_HORIZONTAL = ("wind_speed", "eastward_wind", "northward_wind", "wind_from_direction")
_VERTICAL = ("upward_air_velocity",)


def era(bounds: Bounds, today: _dt.date | None = None) -> tuple[np.datetime64, np.datetime64]:
    """The instrument's era as ``[start, end)`` in ``datetime64[ns]``.

    Parameters
    ----------
    bounds : Bounds
    today : datetime.date, optional
        The date a ``None`` last year is counted from (default: today, UTC).

    Returns
    -------
    (numpy.datetime64, numpy.datetime64)
        1 January of the first year, and 1 January after the last year.
    """
    first, last = bounds.years
    if last is None:
        last = (today or _dt.datetime.now(_dt.UTC).date()).year + 1
    return (np.datetime64(f"{first:04d}-01-01", "ns"), np.datetime64(f"{last + 1:04d}-01-01", "ns"))


def apply_bounds(
    ds: xr.Dataset,
    descriptor: InstrumentDescriptor | None,
    path: str | os.PathLike[str],
    *,
    allow_empty: bool = False,
) -> xr.Dataset:
    """Apply the descriptor's plausibility bounds to a ground reader's dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        As the reader returned it (read report in its attributes).
    descriptor : InstrumentDescriptor or None
        Its ``bounds``; without one, the defaults of :class:`Bounds` with no required
        variable.
    path : path-like
        The file read, for messages.
    allow_empty : bool
        Return a dataset that lost every value of a required variable instead of raising.

    Returns
    -------
    xarray.Dataset
        ``ds`` with implausible records dropped and implausible values NaN and flagged;
        the read-report attributes (``windval_records_read`` ...) count them.

    Raises
    ------
    DataError
        When no record is left, or a required variable has no valid value (unless
        ``allow_empty``).
    """
    bounds = descriptor.bounds if descriptor is not None else Bounds(required=[])
    dropped: list[tuple[str, int, int | None]] = []
    flagged_before = _flagged_times(ds)
    if "time" in ds.dims and ds.sizes["time"]:
        ds, dropped, keep = _bound_times(ds, bounds)
        flagged_before = flagged_before[keep]
    ds, counts = _bound_values(ds, bounds)
    newly = int((_flagged_times(ds) & ~flagged_before).sum()) if counts else 0
    _update_report(ds, dropped, newly, counts, bounds)
    if "time" in ds.dims and ds.sizes["time"] == 0:
        raise DataError(
            f"no record left within the instrument's bounds ({ds.attrs['windval_drop_reasons']})",
            path=path,
        )
    missing = [v for v in bounds.required if v not in ds or not _any_finite(ds[v])]
    if missing and not allow_empty:
        raise DataError(
            f"no valid {', '.join(missing)} value in the file (drops: "
            f"{ds.attrs.get('windval_drop_reasons', 'none')}); give allow_empty "
            "(--allow-empty) to accept an output without it",
            path=path,
        )
    if missing:
        _note(ds, f"allow_empty: no valid {', '.join(missing)} value in the file")
    return ds


def _bound_times(
    ds: xr.Dataset, bounds: Bounds
) -> tuple[xr.Dataset, list[tuple[str, int, int | None]], np.ndarray]:
    """Drop the records outside the era or the file's span: dataset, drops, kept indices."""
    t = np.asarray(ds["time"].values)
    everything = np.arange(t.size)
    if t.dtype.kind != "M":
        return ds, [], everything
    t = t.astype("datetime64[ns]")
    lo, hi = era(bounds)
    nat = np.isnat(t)
    outside = ~nat & ((t < lo) | (t >= hi))
    far = time_outliers(np.where(outside, np.datetime64("NaT"), t), bounds.span_margin_h * 3600e9)
    dropped = []
    has_lines = "source_line" in ds and ds["source_line"].ndim == 1
    lines = ds["source_line"].values if has_lines else None
    first_year, last_year = lo.astype("datetime64[Y]"), (hi - 1).astype("datetime64[Y]")
    for mask, reason in (
        (outside, f"time outside the instrument's era ({first_year}-{last_year})"),
        (far, f"time more than {bounds.span_margin_h:g} h outside the file's own span"),
        (nat, "time stamp missing"),
    ):
        if mask.any():
            line = int(np.min(lines[mask])) if lines is not None else None
            dropped.append((reason, int(mask.sum()), line))
    if not dropped:
        return ds, [], everything
    keep = np.flatnonzero(~(outside | far | nat))
    return ds.isel(time=keep), dropped, keep


def _limits(name: str, bounds: Bounds) -> tuple[float, float]:
    lo, hi = bounds.wind_speed_m_s
    if name == "wind_speed":
        return lo, hi
    if name in ("eastward_wind", "northward_wind"):
        return -hi, hi
    if name == "wind_from_direction":
        return bounds.direction_deg
    return bounds.vertical_wind_m_s


def _bound_values(ds: xr.Dataset, bounds: Bounds) -> tuple[xr.Dataset, dict[str, int]]:
    """NaN and flag the values outside their bounds; counts of values blanked per group."""
    counts: dict[str, int] = {}
    for group in (_HORIZONTAL, _VERTICAL):
        by_dims: dict[tuple, list[str]] = {}
        for name, var in ds.data_vars.items():
            sn = var.attrs.get("standard_name")
            if sn in group and var.dtype.kind == "f" and "time" in var.dims:
                by_dims.setdefault(var.dims, []).append(str(name))
        for names in by_dims.values():
            bad = np.zeros(ds[names[0]].shape, dtype=bool)
            for name in names:
                lo, hi = _limits(ds[name].attrs["standard_name"], bounds)
                x = np.asarray(ds[name].values)
                with np.errstate(invalid="ignore"):
                    bad |= np.isinf(x) | (np.isfinite(x) & ((x < lo) | (x > hi)))
            if not bad.any():
                continue
            for name in names:
                x = np.array(ds[name].values, dtype=ds[name].dtype)
                if not np.isfinite(x[bad]).any() and not np.isinf(x[bad]).any():
                    continue
                x[bad] = np.nan
                ds[name] = ds[name].copy(data=x)
                text = _describe(ds[name].attrs["standard_name"], bounds)
                add_qc(ds, name, {BOUNDS_FLAG: (bad, text)})
                counts[name] = int(bad.sum())
    return ds, counts


def _describe(name: str, bounds: Bounds) -> str:
    lo, hi = _limits(name, bounds)
    return f"{name} outside the instrument's plausible range {lo:g} to {hi:g}; set to NaN"


def _flagged_times(ds: xr.Dataset) -> np.ndarray:
    n = ds.sizes.get("time", 0)
    out = np.zeros(n, dtype=bool)
    for name, var in ds.data_vars.items():
        if str(name).startswith("qc_") and "time" in var.dims and n:
            v = np.asarray(var.transpose("time", ...).values) != 0
            out |= v.reshape(n, -1).any(axis=1)
    return out


def _any_finite(var: xr.DataArray) -> bool:
    x = np.asarray(var.values)
    return bool(x.size) and (x.dtype.kind != "f" or bool(np.isfinite(x).any()))


def _note(ds: xr.Dataset, text: str) -> None:
    notes = [n for n in str(ds.attrs.get("windval_notes", "")).split(" | ") if n]
    ds.attrs["windval_notes"] = " | ".join([*notes, text])


def _update_report(
    ds: xr.Dataset,
    dropped: list[tuple[str, int, int | None]],
    newly_flagged: int,
    blanked: dict[str, int],
    bounds: Bounds,
) -> None:
    """Add this step's drops, flags and notes to the read-report attributes."""
    n_dropped = sum(n for _, n, _ in dropped)
    if n_dropped:
        reasons = str(ds.attrs.get("windval_drop_reasons", "none"))
        parts = [] if reasons == "none" else [reasons]
        for reason, n, line in dropped:
            where = f" (first at line {line})" if line is not None else ""
            parts.append(f"{reason}{where}: {n}")
        ds.attrs["windval_drop_reasons"] = "; ".join(parts)
        ds.attrs["windval_records_dropped"] = int(ds.attrs.get("windval_records_dropped", 0)) + (
            n_dropped
        )
    if "windval_records_read" in ds.attrs:
        ds.attrs["windval_records_read"] = int(ds.sizes.get("time", 0))
    if newly_flagged:
        flagged = int(ds.attrs.get("windval_records_flagged", 0)) + newly_flagged
        ds.attrs["windval_records_flagged"] = min(flagged, int(ds.sizes.get("time", 0)))
    if blanked:
        detail = ", ".join(f"{name} {n}" for name, n in blanked.items())
        _note(
            ds,
            f"values outside the descriptor's bounds set to NaN and flagged {BOUNDS_FLAG}: "
            f"{detail}",
        )


def bound_streams(streams: UasStreams) -> UasStreams:
    """Drop flight-log samples beyond physical limits; count them in the report.

    A sample of any stream stamped outside :data:`LOG_BOUNDS`' era (before 1980, the GPS
    epoch, or after next year) is dropped.

    A roll or pitch that is not finite or beyond :data:`ATTITUDE_LIMIT_DEG` (±180, ±90 deg)
    is no attitude at all (damaged log): the sample is dropped from the
    ``attitude`` stream and counted in ``streams.report``, as is an infinite yaw. Samples
    with a roll between 90 and 180 deg (upside down: real in a crash) are kept and counted
    in a note.

    Parameters
    ----------
    streams : UasStreams

    Returns
    -------
    UasStreams
        The same object, its ``attitude`` stream filtered.
    """
    lo, hi = era(LOG_BOUNDS)
    for name, df in list(streams.streams.items()):
        if not isinstance(df.index, pd.DatetimeIndex) or not len(df):
            continue
        t = df.index.to_numpy().astype("datetime64[ns]")
        outside = ~np.isnat(t) & ((t < lo) | (t >= hi))
        if outside.any():
            last = (hi - 1).astype("datetime64[Y]")
            streams.report.drop(
                f"{name}: time outside the flight-log era (GPS epoch 1980 - {last})",
                count=int(outside.sum()),
            )
            streams.streams[name] = df.loc[~outside]
    att = streams.streams.get("attitude")
    if att is None or not len(att):
        return streams
    bad = np.zeros(len(att), dtype=bool)
    for col, limit in ATTITUDE_LIMIT_DEG.items():
        if col in att:
            x = pd.to_numeric(att[col], errors="coerce").to_numpy(dtype=np.float64)
            with np.errstate(invalid="ignore"):
                bad |= ~np.isfinite(x) | (np.abs(x) > limit)
    if "yaw" in att:
        y = pd.to_numeric(att["yaw"], errors="coerce").to_numpy(dtype=np.float64)
        bad |= np.isinf(y)
    if "roll" in att:
        roll = pd.to_numeric(att["roll"], errors="coerce").to_numpy(dtype=np.float64)
        with np.errstate(invalid="ignore"):
            inverted = ~bad & (np.abs(roll) > 90.0)
        if inverted.any():
            streams.report.notes.append(
                f"attitude: {int(inverted.sum())} sample(s) with |roll| over 90 deg (upside "
                "down) kept"
            )
    if bad.any():
        streams.report.drop(
            "attitude: roll beyond ±180 deg, pitch beyond ±90 deg, or not finite",
            count=int(bad.sum()),
        )
        streams.streams["attitude"] = att.loc[~bad]
    return streams
