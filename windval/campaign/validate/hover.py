"""A ``hover`` comparison: each hover's block biases against each reference,
the absolute value average."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from windval.campaign.figures import hover_figure
from windval.campaign.tasks import Job
from windval.campaign.validate.days import DayRecords, Product, day_starts
from windval.campaign.validate.rows import (
    Part,
    clock_span,
    compared_flights,
    figures_row,
    has_direction,
    iso_time,
    model_names,
    open_estimate,
    rounded,
    summary_row,
    time_between,
)
from windval.errors import DataError
from windval.validation.agreement import binned_errors
from windval.validation.averages import averaged_variables, speed_only, track_variable
from windval.validation.compare import at_height, averaged, compare_averaged
from windval.validation.figures import speed_bin_figure
from windval.validation.metrics import (
    Comparison,
    absolute_value_average,
    summary,
)

__all__ = ["hover_job"]

#: Around a hover, the references' own series drawn in its figure.
_MARGIN = np.timedelta64(10, "m")


def _blocks_view(c: Comparison, which: str) -> xr.Dataset:
    b = c.blocks
    out = xr.Dataset(
        {
            "wind_speed": b[f"wind_speed_{which}"],
            "wind_from_direction": b[f"wind_from_direction_{which}"],
        }
    )
    out.attrs["averaging_period_s"] = c.period_s
    return out


def hover_job(job: Job) -> tuple[list[str], dict[str, Any]]:
    """A ``hover`` comparison job: each hover's block biases against each reference."""
    plan, layout = job.plan, job.layout
    comp = plan.campaign.comparison(job.params["comparison"])
    part = Part(job, "hover")
    flights = compared_flights(plan, comp)
    # the references a day at a time: each hover's hour either side (and the figure's ten
    # minutes) from its day's span; whether each has a direction decided on all its days
    products = {
        name: Product(layout.instrument(name), averaged_variables) for name in comp.references
    }
    starts = day_starts(plan)
    directions = {name: p.flags(starts)[0] for name, p in products.items()}
    refs = {name: DayRecords(p, flights, np.timedelta64(1, "h")) for name, p in products.items()}
    table_rows: list[list[Any]] = []
    columns = ["model", "flight", "flight_time", "height_m", "block_start_utc"]
    columns += [f"speed_bias_{r}_m_s" for r in refs] + [f"direction_bias_{r}_deg" for r in refs]
    bins: dict[str, dict[str, list[dict[str, Any]]]] = {r: {} for r in refs}
    options = {"min_coverage": comp.min_coverage}
    # every series is averaged once: each estimate once per model, each reference once per
    # hover (and whether made speed only), whatever it is compared with; the estimates of
    # one hover are kept while it is compared (a season's would add up)
    estimates: dict[tuple[str, str], xr.Dataset] = {}
    # a day's estimates are kept for its truth jobs; a season's are not: its truth jobs come
    # after all its hovers, in day order, and the cache would hold only the last days'
    keep = len({f.day for f in flights}) <= 1
    sides: dict[tuple[str, str, str, bool], tuple[xr.Dataset, str]] = {}

    def estimate(f: Any, model: str) -> xr.Dataset:
        if (f.name, model) not in estimates:
            if any(name != f.name for name, _ in estimates):
                estimates.clear()
            est = open_estimate(layout, f.name, model, keep=keep)
            estimates[f.name, model] = time_between(est, f.start, f.end)
        return estimates[f.name, model]

    for model in model_names(plan):
        biases: dict[str, dict[str, list[float]]] = {r: {"s": [], "d": []} for r in refs}
        pooled: dict[str, list[Comparison]] = {r: [] for r in refs}
        for f in flights:
            est = estimate(f, model)
            height = comp.heights[0] if comp.heights else f.height_m
            per_block: dict[str, dict[np.datetime64, tuple[float, float]]] = {}
            blocks_fig: dict[str, xr.Dataset] = {}
            for ref_name, day in refs.items():
                scalar = not (directions[ref_name] and has_direction(est))
                if ("ref", ref_name, f.name, scalar) not in sides:
                    r = time_between(
                        day.of(f.day),
                        f.start - np.timedelta64(1, "h"),
                        f.end + np.timedelta64(1, "h"),
                    )
                    sides["ref", ref_name, f.name, scalar] = averaged(
                        speed_only(r) if scalar else r, comp.period, height, **options
                    )
                if ("est", model, f.name, scalar) not in sides:
                    sides["est", model, f.name, scalar] = averaged(
                        speed_only(est) if scalar else est, comp.period, height, **options
                    )
                c = compare_averaged(
                    sides["ref", ref_name, f.name, scalar],
                    sides["est", model, f.name, scalar],
                    height=height,
                    min_speed=comp.min_speed,
                    names=(ref_name, f"{f.name}.{model}"),
                    # both series speed only: compare's note, as before they were shared
                    without_direction=(ref_name, f"{f.name}.{model}") if scalar else (),
                )
                if scalar:
                    c.direction_mbe = c.direction_rmse = math.nan
                    c.reference_mean_direction = c.candidate_mean_direction = math.nan
                    c.notes.append("speed only: the estimate has no direction")
                pooled[ref_name].append(c)
                b = c.blocks
                present = b["present"].values
                per_block[ref_name] = {
                    t: (float(ds_), math.nan if scalar else float(dd))
                    for t, ds_, dd, ok in zip(
                        b["time"].values,
                        b["wind_speed_difference"].values,
                        b["wind_from_direction_difference"].values,
                        present,
                        strict=True,
                    )
                    if ok
                }
                biases[ref_name]["s"] += [v[0] for v in per_block[ref_name].values()]
                biases[ref_name]["d"] += [
                    v[1] for v in per_block[ref_name].values() if math.isfinite(v[1])
                ]
                part.data["comparisons"].append(
                    summary_row(
                        c,
                        name=f"{comp.name}/{f.name}/{ref_name}/{model}",
                        comparison=comp.name,
                        kind="hover",
                        flight=f.name,
                        model=model,
                        speed_only=scalar,
                    )
                )
                blocks_fig[ref_name] = _blocks_view(c, "reference")
                blocks_fig[f"UAS {model}"] = _blocks_view(c, "candidate")
            times = sorted({t for d in per_block.values() for t in d})
            shown = height if track_variable(est, "height") is not None else None
            for t in times:
                row = [model, f.name, clock_span(plan, f), shown, iso_time(t)]
                row += [rounded(per_block[r].get(t, (math.nan,))[0], 2) for r in refs]
                row += [rounded(per_block[r].get(t, (0, math.nan))[1], 1) for r in refs]
                table_rows.append(row)
            if model == model_names(plan)[0]:
                ests = {m: estimate(f, m) for m in model_names(plan)}
                own = {}
                for ref_name, day in refs.items():
                    near = time_between(day.of(f.day), f.start - _MARGIN, f.end + _MARGIN)
                    try:
                        own[ref_name] = at_height(near, height)[0]
                    except DataError as exc:
                        note = f"{f.name}: {ref_name}'s own series: {exc.message}"
                        part.data["notes"].append(note)
                fig = hover_figure(
                    ests,
                    blocks_fig,
                    (f.start, f.end),
                    series=own,
                    title=f"{f.name}: UAS at {height:g} m against "
                    + ", ".join(refs)
                    + f" ({clock_span(plan, f)} local)",
                )
                part.figure(
                    fig,
                    f"{comp.name}_{f.name}",
                    f"{f.name}: the UAS estimates ({', '.join(ests)}, 10-s means), the "
                    "references' own series (the sonic's 10-s means, the SoDAR's records at "
                    f"the hover height) and every source's {comp.period_s:g}-s block means; "
                    "shaded: the hover's planned measurement period",
                )
        avg = [model, "absolute value average", "", None, ""]
        avg += [rounded(absolute_value_average(biases[r]["s"]), 2) for r in refs]
        avg += [rounded(absolute_value_average(biases[r]["d"]), 1) for r in refs]
        table_rows.append(avg)
        for ref_name in refs:
            cs = pooled[ref_name]
            bins[ref_name][model] = _pooled_bins(cs)
            n, s_mbe, s_rmse = summary(biases[ref_name]["s"])
            _, d_mbe, d_rmse = summary(biases[ref_name]["d"])
            figures = {
                "reference": ref_name,
                "candidate": f"hovers.{model}",
                "height_m": cs[0].height_m if cs else None,
                "period_s": comp.period_s,
                "n": n,
                "speed_mbe": s_mbe,
                "speed_rmse": s_rmse,
                "direction_mbe": d_mbe,
                "direction_rmse": d_rmse,
            }
            part.data["comparisons"].append(
                figures_row(
                    f"{comp.name}/all/{ref_name}/{model}",
                    figures,
                    n_direction=len(biases[ref_name]["d"]),
                    speed_absolute_value_average=absolute_value_average(biases[ref_name]["s"]),
                    direction_absolute_value_average=absolute_value_average(biases[ref_name]["d"]),
                    comparison=comp.name,
                    kind="hover",
                    flight=None,
                    model=model,
                    flights=[f.name for f in flights],
                    notes=["every hover's blocks pooled; the paper's last row"],
                )
            )
    for ref_name, by_model in bins.items():
        if any(by_model.values()):
            part.figure(
                speed_bin_figure(
                    {f"UAS {m} − {ref_name}": b for m, b in by_model.items()},
                    reference=ref_name,
                    title=f"{comp.title or comp.name}: every hover's {comp.period_s:g}-s "
                    f"blocks against {ref_name}",
                ),
                f"{comp.name}_{ref_name}_speed_bins",
                f"Hovers against {ref_name}: the speed bias (± RMSE) of every hover's "
                f"{comp.period_s:g}-s blocks per 1 m/s bin of {ref_name}'s speed, per model, "
                "with the count per bin",
            )
    part.table(comp.name, comp.title or comp.name, columns, table_rows)
    return part.write()


def _pooled_bins(cs: list[Comparison]) -> list[dict[str, Any]]:
    """The speed bins of the blocks of several comparisons together (every hover pooled)."""
    x = [c.blocks["wind_speed_reference"].values[c.blocks["present"].values] for c in cs]
    y = [c.blocks["wind_speed_candidate"].values[c.blocks["present"].values] for c in cs]
    if not x:
        return []
    ref = np.concatenate(x).astype(float)
    return binned_errors(ref, ref, np.concatenate(y).astype(float), width=1.0)
