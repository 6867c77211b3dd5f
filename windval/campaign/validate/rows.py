"""What every validation job shares: reading the run's products, a summary row, a part."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.campaign.plan import FlightPlan, Plan
from windval.campaign.products import clean_json
from windval.campaign.reads import open_once
from windval.campaign.render import write_figure
from windval.campaign.schema import ComparisonEntry
from windval.campaign.tasks import Job, Layout
from windval.io.atomic import write_text
from windval.validation.metrics import (
    ROW_KEYS,
    Comparison,
    summary,
)

__all__ = [
    "open_product",
    "time_between",
    "span_of",
    "has_direction",
    "summary_row",
    "figures_row",
    "rounded",
    "Part",
    "compared_flights",
    "model_names",
    "open_estimate",
    "iso_time",
    "clock_span",
    "job_spans",
    "difference_row",
]


def open_product(path: str | os.PathLike[str], *, keep: bool = True) -> xr.Dataset:
    """A product of the run (NetCDF), read into memory: the caller's own copy
    (:func:`windval.campaign.reads.open_once`, ``keep`` as there)."""
    return open_once(path, keep=keep)


def time_between(ds: xr.Dataset, start: Any, end: Any) -> xr.Dataset:
    """The samples of ``ds`` in [start, end)."""
    t = ds["time"].values
    keep = np.flatnonzero((t >= np.datetime64(start, "ns")) & (t < np.datetime64(end, "ns")))
    return ds.isel(time=keep)


def span_of(ds: xr.Dataset, prefix: str) -> tuple[np.datetime64, np.datetime64]:
    """The UTC span ``<prefix>_start``, ``<prefix>_end`` of a dataset's attributes."""
    return (
        np.datetime64(str(ds.attrs[f"{prefix}_start"]).rstrip("Z"), "ns"),
        np.datetime64(str(ds.attrs[f"{prefix}_end"]).rstrip("Z"), "ns"),
    )


def has_direction(ds: xr.Dataset) -> bool:
    """Whether ``ds`` has any finite wind direction (components or direction), the variables
    found by standard name as validation finds them (:func:`windval.contract.by_standard_name`:
    what :func:`~windval.validation.averages.averaged_variables` reads)."""
    for standard_name in ("eastward_wind", "wind_from_direction"):
        try:
            da = contract.by_standard_name(ds, standard_name)
        except KeyError:
            continue
        if bool(np.isfinite(da.values).any()):
            return True
    return False


def summary_row(c: Comparison, **extra: Any) -> dict[str, Any]:
    """A summary row: the comparison's figures (cleaned) with its name and extras."""
    name = extra.pop("name")
    return {"name": name, **clean_json(c.to_dict()), **clean_json(extra)}


def figures_row(name: str, figures: Mapping[str, Any], **extra: Any) -> dict[str, Any]:
    """A summary row from figures worked out by hand (not a :class:`Comparison`).

    Parameters
    ----------
    name : str
        The row's name.
    figures : mapping
        Values of keys of :data:`windval.validation.metrics.ROW_KEYS`; a key it lacks is
        None, a key not in that list is an error (the list is the one statement of a
        row's figures).
    **extra
        Further keys, after the figures.

    Returns
    -------
    dict
        ``name``, the figures in the order of ``ROW_KEYS``, then ``extra``; NaN is None.
    """
    unknown = set(figures) - set(ROW_KEYS)
    if unknown:
        raise ValueError(f"not summary-row figures: {', '.join(sorted(unknown))}")
    row = {"name": name, **{k: figures.get(k) for k in ROW_KEYS}, **extra}
    return clean_json(row)


def rounded(x: Any, digits: int) -> Any:
    """``x`` rounded to ``digits`` (None for a missing or non-finite value)."""
    x = clean_json(x)
    return None if x is None else round(float(x), digits)


class Part:
    """What a validation job writes: rows, tables, figures (see the module documentation)."""

    def __init__(self, job: Job, section: str) -> None:
        self.job = job
        self.data: dict[str, Any] = {
            "key": job.key,
            "section": section,
            "comparisons": [],
            "truth": [],
            "tables": {},
            "figures": [],
            "notes": [],
        }
        self.outputs: list[str] = []

    def figure(self, fig: Any, stem: str, caption: str) -> None:
        out = self.job.plan.campaign.outputs
        if not out.figures:
            return
        path = self.job.layout.figures / f"{stem}.{out.figure_format}"
        write_figure(path, fig, out.figure_format, out.dpi)
        self.outputs.append(str(path))
        self.data["figures"].append({"file": path.name, "caption": caption})

    def table(self, name: str, title: str, columns: Sequence[str], rows: list[list[Any]]) -> None:
        self.data["tables"][name] = {"title": title, "columns": list(columns), "rows": rows}

    def write(self) -> tuple[list[str], dict[str, Any]]:
        self.data["notes"] = list(dict.fromkeys(self.data["notes"]))
        path = self.job.layout.parts / f"{self.job.key.replace('/', '_')}.json"
        write_text(path, json.dumps(self.data, indent=1, default=str) + "\n")
        return [str(path), *self.outputs], {"rows": len(self.data["comparisons"])}


def compared_flights(plan: Plan, comp: ComparisonEntry) -> list[FlightPlan]:
    """The flights of a comparison's kind that it names (all of them when it names none)."""
    wanted = comp.flights
    return [f for f in plan.flights if f.kind == comp.kind and (wanted is None or f.name in wanted)]


def model_names(plan: Plan) -> list[str]:
    """The models every flight is estimated with (the first is the primary)."""
    return list(plan.campaign.estimation.models)


def open_estimate(layout: Layout, flight: str, model: str, *, keep: bool = True) -> xr.Dataset:
    """A flight's estimate with one model, read into memory (``keep`` as for
    :func:`windval.campaign.reads.open_once`)."""
    return open_product(layout.estimate(flight, model), keep=keep)


def iso_time(t: Any) -> str:
    """A time as ISO 8601 UTC to the second (``...Z``)."""
    return str(np.datetime_as_string(np.datetime64(t, "s"), unit="s")) + "Z"


def clock_span(plan: Plan, f: FlightPlan) -> str:
    """A flight's local clock span as the campaign file gives it."""
    entry = next(e for e in plan.campaign.flights if e.name == f.name)
    return f"{entry.start}-{entry.end}" if entry.end else entry.start


def job_spans(job: Job) -> list[tuple[np.datetime64, np.datetime64]]:
    """The flights' UTC spans a job was given."""
    return [(np.datetime64(a, "ns"), np.datetime64(b, "ns")) for a, b in job.params["spans"]]


def difference_row(
    diff: xr.Dataset, name: str, reference: str, candidate: str, **extra: Any
) -> dict[str, Any]:
    """A summary row from a difference dataset (speed and direction MBE and RMSE)."""
    n, s_mbe, s_rmse = summary(diff["wind_speed_difference"].values)
    n_d, d_mbe, d_rmse = summary(diff["wind_from_direction_difference"].values)
    figures = {
        "reference": reference,
        "candidate": candidate,
        "n": n,
        "speed_mbe": s_mbe,
        "speed_rmse": s_rmse,
        "direction_mbe": d_mbe,
        "direction_rmse": d_rmse,
    }
    return figures_row(name, figures, n_direction=n_d, **extra)
