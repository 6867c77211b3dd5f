"""The fused grid of every instrument and flight (``netcdf/blocks.nc``)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import xarray as xr

from windval.campaign.plan import Plan, local_time
from windval.campaign.tasks import Job, Layout
from windval.campaign.validate.days import Product
from windval.campaign.validate.rows import (
    Part,
    has_direction,
    model_names,
    time_between,
)
from windval.io.netcdf import read_netcdf, to_netcdf
from windval.validation.averages import averaged_variables
from windval.validation.compare import point_height
from windval.validation.fuse import fuse

__all__ = ["fused_job", "fused_inputs"]


def fused_job(job: Job) -> tuple[list[str], dict[str, Any]]:
    """The fused grid job: every instrument and flight on one grid (``netcdf/blocks.nc``)."""
    plan, layout = job.plan, job.layout
    c = plan.campaign
    out = c.outputs
    part = Part(job, "fused")
    products = {
        name: Product(layout.instrument(name), averaged_variables) for name in plan.instruments
    }
    model = model_names(plan)[0]
    heights = out.fuse_heights_m
    if heights is None:
        heights = (
            sorted(
                {h for comp in c.comparisons for h in (comp.heights or [])}
                | {f.height_m for f in plan.flights if f.kind == "hover"}
            )
            or None
        )
    days = plan.days() or [c.date]
    # one grid per local day: fuse refuses sources days apart (a dating mistake); each
    # product's records read a day at a time (a few days at once when small)
    spans = [(lo, lo + np.timedelta64(24, "h")) for lo in (local_time(c, d, 0.0) for d in days)]
    records = {n: p.each([p.span(lo, hi) for lo, hi in spans]) for n, p in products.items()}
    for day in days:
        sources = {}
        for n, each in records.items():
            ds = next(each)
            if not ds.sizes["time"]:
                continue
            if not _has_height(ds):
                part.data["notes"].append(f"{n} is not on the fused grid: its height is unknown")
                continue
            sources[n] = ds
        for f in plan.flights:
            if f.kind == "hover" and f.day == day:
                # read here, not through the read cache: a season's would fill it
                est = read_netcdf(layout.estimate(f.name, model))
                est = time_between(est, f.start, f.end)
                if not has_direction(est):
                    part.data["notes"].append(
                        f"{f.name}.{model} is not on the fused grid: no wind direction"
                    )
                elif not _has_height(est):
                    part.data["notes"].append(
                        f"{f.name}.{model} is not on the fused grid: its height is unknown"
                    )
                else:
                    sources[f"{f.name}.{model}"] = est
        if not sources:
            continue
        fused = fuse(sources, out.fuse_period, heights=heights)
        fused.attrs["campaign"] = c.name
        name = "blocks.nc" if len(days) == 1 else f"blocks-{day.isoformat()}.nc"
        path = to_netcdf(fused, layout.netcdf / name)
        part.outputs.append(str(path))
        part.data["notes"].append(
            f"netcdf/{name}: {len(sources)} sources on {fused.sizes['time']} blocks of "
            f"{out.fuse_period} and {fused.sizes['height']} heights"
        )
    return part.write()


def _has_height(ds: xr.Dataset) -> bool:
    """Whether a source can go on the fused grid: a height dimension or a point height."""
    return "height" in ds.dims or point_height(ds) is not None


def fused_inputs(plan: Plan, layout: Layout, *, estimates: bool = True) -> list[str]:
    """The run's products the fused grid reads (instruments, and estimates)."""
    files = [os.fspath(layout.instrument(n)) for n in plan.instruments]
    if estimates:
        files += [
            os.fspath(layout.estimate(f.name, m)) for f in plan.flights for m in model_names(plan)
        ]
    return files
