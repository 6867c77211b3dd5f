"""The list of a run's validation jobs (one per comparison, flight, SoDAR, the grid, the truth)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval.campaign.plan import Plan
from windval.campaign.products import config_hash
from windval.campaign.tasks import Job, Layout
from windval.campaign.validate.fused import fused_inputs, fused_job
from windval.campaign.validate.hover import hover_job
from windval.campaign.validate.profile import profile_job
from windval.campaign.validate.reliability import reliability_heights, reliability_job
from windval.campaign.validate.rows import compared_flights, model_names, span_of
from windval.campaign.validate.series import series_job
from windval.campaign.validate.truth import truth_job

__all__ = ["validation_jobs"]


def _flight_spans(plan: Plan, layout: Layout) -> list[tuple[np.datetime64, np.datetime64]]:
    """Every flight's span (take-off to landing) from its estimate's attributes."""
    model = model_names(plan)[0]
    spans = []
    for f in plan.flights:
        with xr.open_dataset(layout.estimate(f.name, model)) as ds:
            spans.append(span_of(ds, "flight"))
    return spans


def _job(
    plan: Plan,
    layout: Layout,
    key: str,
    fn: Any,
    inputs: Iterable[str],
    label: str,
    *parts: Any,
    **params: Any,
) -> Job:
    return Job(
        key=key,
        fn=fn,
        plan=plan,
        layout=layout,
        inputs=tuple(dict.fromkeys(inputs)),
        config=config_hash(
            "validation", key, plan.campaign.outputs.model_dump(mode="json"), params, *parts
        ),
        params=params,
        label=label,
    )


def validation_jobs(
    plan: Plan, layout: Layout, *, spans: list[list[str]] | None = None
) -> list[Job]:
    """Every validation job of a run (after the instruments and estimates are made).

    ``spans`` (each flight's UTC start and end) default to those of the estimates; pass
    ``[]`` to list the jobs before the estimates exist (for counting).
    """
    jobs: list[Job] = []
    models = model_names(plan)
    products = fused_inputs(plan, layout)
    if spans is None:
        spans = [[str(a), str(b)] for a, b in _flight_spans(plan, layout)] if plan.flights else []
    for comp in plan.campaign.comparisons:
        cfg = comp.model_dump(mode="json")
        if comp.kind == "series":
            assert comp.candidate is not None
            names = [*comp.references, comp.candidate]
            if not all(n in plan.instruments for n in names):
                continue
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"series/{comp.name}",
                    series_job,
                    [os.fspath(layout.instrument(n)) for n in names],
                    f"compare {comp.name}",
                    cfg,
                    comparison=comp.name,
                )
            )
        elif comp.kind == "hover":
            flights = compared_flights(plan, comp)
            if not flights:
                continue
            inputs = [os.fspath(layout.instrument(n)) for n in comp.references]
            inputs += [os.fspath(layout.estimate(f.name, m)) for f in flights for m in models]
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"hover/{comp.name}",
                    hover_job,
                    inputs,
                    f"compare {comp.name}",
                    cfg,
                    [f.name for f in flights],
                    comparison=comp.name,
                )
            )
        else:
            for f in compared_flights(plan, comp):
                inputs = [os.fspath(layout.instrument(n)) for n in comp.references]
                inputs += [
                    os.fspath(layout.estimate(g.name, m)) for g in plan.flights for m in models
                ]
                jobs.append(
                    _job(
                        plan,
                        layout,
                        f"profile/{comp.name}/{f.name}",
                        profile_job,
                        inputs,
                        f"compare {f.name} ({comp.name})",
                        cfg,
                        [g.name for g in plan.flights],
                        comparison=comp.name,
                        flight=f.name,
                        spans=spans,
                    )
                )
    estimates = [os.fspath(layout.estimate(f.name, models[0])) for f in plan.flights]
    for name, inst in plan.instruments.items():
        if inst.kind == "sodar" and plan.flights:
            inputs = [os.fspath(layout.instrument(name)), *estimates]
            if layout.interference(name).exists():
                inputs.append(os.fspath(layout.interference(name)))
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"reliability/{name}",
                    reliability_job,
                    inputs,
                    f"reliability {name}",
                    reliability_heights(plan),
                    name=name,
                    spans=spans,
                )
            )
    if plan.campaign.outputs.netcdf and plan.instruments:
        jobs.append(
            _job(
                plan,
                layout,
                "fused",
                fused_job,
                products,
                "fuse onto one grid",
            )
        )
    if plan.twin:
        hover_period = next(
            (c.period for c in plan.campaign.comparisons if c.kind == "hover"), "300s"
        )
        bins = next((c.bin_m for c in plan.campaign.comparisons if c.kind == "profile"), 10.0)
        for f in plan.flights:
            truth = os.fspath(plan.truth / f"{Path(f.log).stem}.nc")
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"truth/{f.name}",
                    truth_job,
                    [truth, *(os.fspath(layout.estimate(f.name, m)) for m in models)],
                    f"truth {f.name}",
                    period=hover_period,
                    bin_m=bins,
                    flight=f.name,
                )
            )
    return jobs
