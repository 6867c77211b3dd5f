"""The SoDARs' reliability: SNR and noise during and outside flights, and each SoDAR's day
as a time-height view with the flights marked."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from windval.campaign.plan import Plan
from windval.campaign.products import clean_json
from windval.campaign.tasks import Job
from windval.campaign.validate.rows import Part, job_spans, open_product, rounded
from windval.errors import DataError
from windval.io.netcdf import read_netcdf
from windval.validation.averages import wind_only
from windval.validation.figures import snr_noise_figure, time_height_figure
from windval.validation.interference import DEFAULT_INDICATORS

__all__ = ["RELIABILITY_HEIGHTS", "reliability_heights", "reliability_job"]


#: Heights of the reliability tables and figures when the comparisons give none [m].
RELIABILITY_HEIGHTS = (30.0, 70.0, 110.0)


def reliability_heights(plan: Plan) -> list[float]:
    """Heights of the reliability tables: series heights from 20 m, or the defaults."""
    hs = sorted(
        {
            h
            for c in plan.campaign.comparisons
            if c.kind == "series"
            for h in (c.heights or [])
            if h >= 20
        }
    )
    return hs or list(RELIABILITY_HEIGHTS)


def reliability_job(job: Job) -> tuple[list[str], dict[str, Any]]:
    """A SoDAR's reliability job: SNR and noise during and outside the flights."""
    plan, layout = job.plan, job.layout
    name = job.params["name"]
    part = Part(job, "reliability")
    # every day (the figures show them all) of what the figures draw: the wind and the SNR
    # and noise, a fifth of a SoDAR product, read here and not kept in the read cache (a
    # season's SoDAR held there and copied out was twice its size)
    path = layout.instrument(name)
    with xr.open_dataset(path, engine="netcdf4", decode_times=False) as raw:  # names only
        drawn = [*wind_only(raw).data_vars, *(v for v in DEFAULT_INDICATORS if v in raw)]
    ds = read_netcdf(path, variables=drawn)
    spans = job_spans(job)
    heights = reliability_heights(plan)
    try:
        fig = snr_noise_figure(ds, spans, heights=heights)
    except DataError as exc:
        part.data["notes"].append(f"{name}: {exc.message}")
    else:
        part.figure(
            fig, f"reliability_{name}", f"{name}: SNR and noise during (shaded) and outside flights"
        )
    try:
        fig = time_height_figure(ds, spans, title=f"{name}: the day as recorded")
    except DataError as exc:
        part.data["notes"].append(f"{name}: {exc.message}")
    else:
        part.figure(
            fig,
            f"time_height_{name}",
            f"{name}: the day as recorded (time-height view: speed in colour, arrows "
            "pointing downwind, every UAS flight shaded; the QC flags are not applied)",
        )
    rows: list[list[Any]] = []
    path = layout.interference(name)
    if path.exists():
        jumps = open_product(path)
        for var in [
            str(v)[: -len("_statistic")] for v in jumps.data_vars if str(v).endswith("_statistic")
        ]:
            z = jumps[f"{var}_statistic"]
            sel = z
            if "height" in z.dims:
                sel = z.sel(height=heights, method="nearest")
            for idx in np.ndindex(sel.shape):
                coords = {d: sel[d].values[i] for d, i in zip(sel.dims, idx, strict=True)}
                pick = {d: v for d, v in coords.items() if d in jumps[f"{var}_p_value"].dims}
                rows.append(
                    [
                        var,
                        clean_json(coords.get("beam")),
                        clean_json(coords.get("height")),
                        rounded(float(jumps[f"{var}_median_outside"].sel(pick).values), 2),
                        rounded(float(jumps[f"{var}_median_during"].sel(pick).values), 2),
                        rounded(float(sel.values[idx]), 2),
                        rounded(float(jumps[f"{var}_p_value"].sel(pick).values), 4),
                        bool(jumps[f"{var}_interference"].sel(pick).values),
                    ]
                )
    part.table(
        f"reliability_{name}",
        f"{name}: SNR and noise during flights against outside them",
        (
            "indicator",
            "beam",
            "height_m",
            "median_outside",
            "median_during",
            "robust_z",
            "p_value",
            "interference",
        ),
        rows,
    )
    return part.write()
