"""A season's products a day at a time: what the jobs that span every day share.

A series comparison, the hover comparison and the fused grid need every day of an
instrument's product, but never all its records at once: each day's records are read
(:func:`windval.io.netcdf.read_netcdf` with ``time=``), used and let go, so a job's memory
does not grow with the days of a season (issue 19). Each gives the numbers the whole
product read at once gives: the records of a day are exactly the whole product's records of
that day, and what a job combines over the days (a series' cut at its height, concatenated
before it is averaged) is what it made of the whole.
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import numpy as np
import xarray as xr

from windval.campaign.plan import Plan, local_time
from windval.campaign.validate.rows import has_direction as rows_direction
from windval.io.netcdf import read_netcdf
from windval.validation.averages import has_direction as averages_direction
from windval.validation.averages import speed_only
from windval.validation.compare import at_height

__all__ = ["READ_BYTES", "Product", "DayRecords", "day_starts", "cut_by_day"]

#: The most one read of a product holds [bytes]: several days of a small product are read
#: at once (a 30-day twin's LR-SoDAR, 24 MB, in six reads), a large one a day at a time.
READ_BYTES = 4 * 2**20


def day_starts(plan: Plan) -> list[np.datetime64]:
    """Where one day's records end and the next day's begin.

    Parameters
    ----------
    plan : Plan

    Returns
    -------
    list of numpy.datetime64
        UTC of local midnight of each of the campaign's days but the first.
    """
    c = plan.campaign
    return [local_time(c, day, 0.0) for day in c.days[1:]]


class Product:
    """A NetCDF product of the run, read a span of records at a time.

    Opening reads the coordinates alone (``time``, its bounds, gates, station); the records
    are read by :meth:`records` and :meth:`each`, each call its own dataset.

    Parameters
    ----------
    path : path-like
        A product written by the run (:func:`windval.io.netcdf.to_netcdf`).
    select : callable, optional
        ``dataset -> names``: the data variables read, chosen on the file opened without
        decoding (names and attributes), e.g.
        :func:`~windval.validation.averages.averaged_variables` for a job that averages the
        wind (a SoDAR product's beam-resolved variables and per-gate text are four fifths of
        it); default every variable.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        select: Callable[[xr.Dataset], Sequence[str]] | None = None,
    ) -> None:
        self.path = path
        self.axis = read_netcdf(path, variables=("time_bounds",))
        self.times = self.axis["time"].values
        with xr.open_dataset(path, engine="netcdf4", decode_times=False) as raw:  # no data
            #: the data variables read (None: all)
            self.variables = None if select is None else tuple(select(raw))
            on_time = [
                v
                for name, v in raw.variables.items()
                if "time" in v.dims
                and (self.variables is None or name in self.variables or name in raw.coords)
            ]
            size = sum(v.dtype.itemsize * v.size for v in on_time)
        #: bytes of one record in memory (every variable read on ``time``)
        self.record_bytes = size / max(1, self.times.size)

    def records(self, positions: np.ndarray, **options: Any) -> xr.Dataset:
        """The records at these positions along ``time`` (``read_netcdf(path).isel(time=
        positions)``) of the product's variables; ``variables=`` as for
        :func:`~windval.io.netcdf.read_netcdf` (default the product's ``select``)."""
        positions = np.asarray(positions, dtype=np.int64)
        run = positions.size and np.array_equal(
            positions, np.arange(positions[0], positions[0] + positions.size)
        )
        where = slice(int(positions[0]), int(positions[-1]) + 1) if run else positions
        options.setdefault("variables", self.variables)
        return read_netcdf(self.path, time=where, **options)

    def span(self, start: Any, end: Any) -> np.ndarray:
        """The positions of the records in [start, end) (as
        :func:`~windval.campaign.validate.rows.time_between` selects them)."""
        t = self.times
        return np.flatnonzero((t >= np.datetime64(start, "ns")) & (t < np.datetime64(end, "ns")))

    def each(self, selections: Iterable[np.ndarray], **options: Any) -> Iterator[xr.Dataset]:
        """The records of each selection (positions along ``time``, increasing, the
        selections in order; an empty one gives no record), as :meth:`records` gives
        them; consecutive selections are read together while the span they cover holds at
        most :data:`READ_BYTES` (a file's variable is one compressed chunk: each read
        decompresses it whole)."""
        group: list[np.ndarray] = []
        first: int | None = None
        for sel in selections:
            span = int(sel[-1]) + 1 - first if sel.size and first is not None else 0
            if span * self.record_bytes > READ_BYTES:
                yield from self._group(group, first, **options)
                group, first = [], None
            if sel.size and first is None:
                first = int(sel[0])
            group.append(sel)
        if group:
            yield from self._group(group, first, **options)

    def _group(
        self, group: list[np.ndarray], first: int | None, **options: Any
    ) -> Iterator[xr.Dataset]:
        first = 0 if first is None else first
        end = max([first, *(int(sel[-1]) + 1 for sel in group if sel.size)])
        ds = self.records(np.arange(first, end), **options)
        for sel in group:
            yield ds.isel(time=sel - first)

    def by_day(
        self, starts: Sequence[np.datetime64], keep: np.ndarray | None = None
    ) -> Iterator[np.ndarray]:
        """The positions of the records (of ``keep``, a mask on ``time``) of each day that
        has any, the days split at ``starts`` (:func:`day_starts`)."""
        day = np.searchsorted(np.asarray(starts, dtype="datetime64[ns]"), self.times, "right")
        keep = np.ones(self.times.shape, bool) if keep is None else keep
        for k in range(len(starts) + 1):
            positions = np.flatnonzero(keep & (day == k))
            if positions.size:
                yield positions

    def flags(
        self,
        starts: Sequence[np.datetime64],
        keep: np.ndarray | None = None,
        *,
        scalar: bool = False,
    ) -> tuple[bool, bool]:
        """Whether the records of ``keep`` (all by default) have a direction, by
        :func:`~windval.campaign.validate.rows.has_direction` and by
        :func:`~windval.validation.averages.has_direction` (of their
        :func:`~windval.validation.averages.speed_only` with ``scalar``): what a series job
        and :func:`~windval.validation.compare.compare` decide on the whole product, read a
        day at a time until both are true."""
        found = [False, False]
        for ds in self.each(self.by_day(starts, keep)):
            found[0] = found[0] or rows_direction(ds)
            found[1] = found[1] or averages_direction(speed_only(ds) if scalar else ds)
            if all(found):
                break
        return found[0], found[1]


class DayRecords:
    """A product's records around flights, a day at a time.

    Each day's span, from its first flight's start to its last flight's end widened by
    ``margin``, is read when a flight of that day asks for it (the days in order, several
    small days in one read: :meth:`Product.each`) and let go when another day is asked for.
    A flight's records in any span inside its day's are those of the whole product.

    Parameters
    ----------
    product : Product
    flights : sequence of FlightPlan
    margin : numpy.timedelta64
    """

    def __init__(self, product: Product, flights: Sequence[Any], margin: np.timedelta64) -> None:
        self.product = product
        self.days = sorted({f.day for f in flights})
        self.spans = [
            (
                min(f.start for f in flights if f.day == day) - margin,
                max(f.end for f in flights if f.day == day) + margin,
            )
            for day in self.days
        ]
        self._at = -1
        self._records: Iterator[xr.Dataset] = iter(())
        self._ds: xr.Dataset | None = None

    def of(self, day: _dt.date) -> xr.Dataset:
        """The records of ``day``'s span."""
        k = self.days.index(day)
        if k < self._at or self._ds is None:
            p = self.product
            self._records = p.each([p.span(*span) for span in self.spans[k:]])
            self._at = k - 1
        while self._at < k:
            self._ds = next(self._records)
            self._at += 1
        assert self._ds is not None
        return self._ds


def cut_by_day(
    product: Product,
    starts: Sequence[np.datetime64],
    heights: Sequence[float | None],
    *,
    keep: np.ndarray | None = None,
    scalar: bool = False,
) -> dict[float | None, tuple[xr.Dataset, str]]:
    """A series cut at heights (:func:`~windval.validation.compare.at_height`), a day at a
    time, the days' cuts joined: what ``at_height`` makes of the whole product (a profiler's
    gate or a point sensor: the cut of each record does not depend on the others).

    Parameters
    ----------
    product : Product
    starts : sequence of numpy.datetime64
        Where the days split (:func:`day_starts`).
    heights : sequence of float or None
    keep : numpy.ndarray, optional
        The records to use (a mask on ``time``), default all.
    scalar : bool
        Make each day :func:`~windval.validation.averages.speed_only` first.

    Returns
    -------
    dict
        Height -> ``(cut, note)``, the note what ``at_height`` selected.
    """
    cuts: dict[float | None, list[xr.Dataset]] = {h: [] for h in heights}
    notes: dict[float | None, str] = {}
    for ds in product.each(_or_none(product.by_day(starts, keep))):
        ds = speed_only(ds) if scalar else ds
        for h in heights:
            cut, notes[h] = at_height(ds, h)
            cuts[h].append(cut)
    return {h: (_joined(parts), notes[h]) for h, parts in cuts.items()}


def _joined(parts: list[xr.Dataset]) -> xr.Dataset:
    """Days' records of one series along ``time``, as they were in the whole product."""
    if len(parts) == 1:
        return parts[0]
    return xr.concat(
        parts,
        dim="time",
        data_vars="minimal",
        coords="minimal",
        compat="override",
        join="outer",
        combine_attrs="override",
    )


def _or_none(days: Iterator[np.ndarray]) -> Iterator[np.ndarray]:
    """The days' positions, or one empty selection when no day has a record (the cut of
    nothing, whose average is the error it was)."""
    empty = True
    for positions in days:
        empty = False
        yield positions
    if empty:
        yield np.zeros(0, dtype=np.int64)
