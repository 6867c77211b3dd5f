"""A ``series`` comparison: two instruments at their heights (e.g. sonic vs SR-SoDAR at 10 m)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from windval.campaign.plan import Plan, local_time
from windval.campaign.schema import ComparisonEntry
from windval.campaign.tasks import Job
from windval.campaign.validate.days import Product, cut_by_day, day_starts
from windval.campaign.validate.rows import Part, rounded, summary_row
from windval.validation.averages import averaged_variables, block_average
from windval.validation.compare import compare_averaged
from windval.validation.figures import comparison_figure, scatter_figure, speed_bin_figure
from windval.validation.metrics import (
    Comparison,
)

__all__ = ["series_job"]


def _local_windows(
    plan: Plan, comp: ComparisonEntry
) -> list[tuple[np.datetime64, np.datetime64]] | None:
    """The comparison's window on each of the campaign's days (UTC)."""
    if comp.window is None:
        return None
    c = plan.campaign
    return [
        (local_time(c, day, comp.window.start), local_time(c, day, comp.window.end))
        for day in c.days
    ]


def _kept(product: Product, spans: list[tuple[np.datetime64, np.datetime64]] | None) -> Any:
    """The records of a product in any of the spans (each ``[start, end)``); None: all."""
    if spans is None:
        return None
    t = product.times
    keep = np.zeros(t.shape, bool)
    for a, b in spans:
        keep |= (t >= a) & (t < b)
    return keep


def _paper_row(sensor: str, height: Any, c: Comparison, which: str) -> list[Any]:
    first = which == "reference"
    mean_s = c.reference_mean_speed if first else c.candidate_mean_speed
    mean_d = c.reference_mean_direction if first else c.candidate_mean_direction
    return [
        sensor,
        height,
        rounded(mean_s, 2),
        rounded(c.speed_mbe, 2) if first else None,
        rounded(c.speed_rmse, 2) if first else None,
        rounded(mean_d, 1),
        rounded(c.direction_mbe, 1) if first else None,
        rounded(c.direction_rmse, 1) if first else None,
        c.n if first else None,
    ]


_PAPER_COLUMNS = (
    "sensor",
    "height_m",
    "speed_mean_m_s",
    "speed_mbe_m_s",
    "speed_rmse_m_s",
    "direction_mean_deg",
    "direction_mbe_deg",
    "direction_rmse_deg",
    "n_blocks",
)


def series_job(job: Job) -> tuple[list[str], dict[str, Any]]:
    """A ``series`` comparison job: two instruments at their heights.

    The products are read a day at a time (:mod:`~windval.campaign.validate.days`): each
    series is cut at its heights day by day and averaged whole, so the comparison is
    :func:`~windval.validation.compare.compare` of the whole products (the same decisions
    on direction, the same blocks) without holding them.
    """
    plan, layout = job.plan, job.layout
    comp = plan.campaign.comparison(job.params["comparison"])
    part = Part(job, "series")
    assert comp.candidate is not None
    spans = _local_windows(plan, comp)
    starts = day_starts(plan)
    heights = comp.heights or [None]
    cand = Product(layout.instrument(comp.candidate), averaged_variables)
    cand_keep = _kept(cand, spans)
    cand_direction = cand.flags(starts, cand_keep)[0]
    cand_sides: dict[tuple[bool, bool], dict[Any, tuple[Any, str]]] = {}
    options = {"min_coverage": comp.min_coverage}
    rows: list[list[Any]] = []
    bins: dict[str, list[dict[str, Any]]] = {}
    for ref_name in comp.references:
        ref = Product(layout.instrument(ref_name), averaged_variables)
        ref_keep = _kept(ref, spans)
        scalar = not (ref.flags(starts, ref_keep)[0] and cand_direction)
        # compare()'s own decision, on the series made speed only or not
        vectors = [
            (ref_name, ref.flags(starts, ref_keep, scalar=scalar)[1]),
            (comp.candidate, cand.flags(starts, cand_keep, scalar=scalar)[1]),
        ]
        both = not all(d for _, d in vectors)
        variant = (scalar, both)
        if variant not in cand_sides:
            cuts = cut_by_day(cand, starts, heights, keep=cand_keep, scalar=scalar or both)
            cand_sides[variant] = {
                h: (block_average(cut, comp.period, **options), note)
                for h, (cut, note) in cuts.items()
            }
        ref_cuts = cut_by_day(ref, starts, heights, keep=ref_keep, scalar=scalar or both)
        for h in heights:
            ref_cut, ref_note = ref_cuts[h]
            c = compare_averaged(
                (block_average(ref_cut, comp.period, **options), ref_note),
                cand_sides[variant][h],
                height=h,
                min_speed=comp.min_speed,
                names=(ref_name, comp.candidate),
                without_direction=[n for n, d in vectors if both and not d],
            )
            at = f"@{h:g}m" if h is not None else ""
            if scalar:
                c.direction_mbe = c.direction_rmse = math.nan
                c.reference_mean_direction = c.candidate_mean_direction = math.nan
                c.notes.append("speed only: block means of speed (no direction in a series)")
            part.data["comparisons"].append(
                summary_row(
                    c,
                    name=f"{comp.name}/{ref_name}{at}",
                    comparison=comp.name,
                    kind="series",
                    speed_only=scalar,
                )
            )
            height = None if h is None else float(h)
            rows.append(_paper_row(ref_name, height, c, "reference"))
            rows.append(_paper_row(comp.candidate, height, c, "candidate"))
            if c.n:
                bins[f"{comp.candidate} − {ref_name}{at.replace('@', ' at ')}"] = c.agreement.get(
                    "speed_bins", []
                )
                fig = comparison_figure(c)
                part.figure(
                    fig,
                    f"{comp.name}_{ref_name}{at.replace('@', '_')}",
                    f"{comp.title or comp.name}: {comp.candidate} against {ref_name}"
                    + (f" at {h:g} m" if h is not None else "")
                    + f", {c.period_s:g}-s blocks (time series and differences)",
                )
                part.figure(
                    scatter_figure(c),
                    f"{comp.name}_{ref_name}{at.replace('@', '_')}_scatter",
                    f"{comp.title or comp.name}: {comp.candidate} against {ref_name}"
                    + (f" at {h:g} m" if h is not None else "")
                    + f", {c.period_s:g}-s blocks: scatter with the 1:1 and least-squares "
                    "lines, and the bias per 1 m/s bin of the reference",
                )
    if any(bins.values()):
        part.figure(
            speed_bin_figure(bins, reference=" / ".join(comp.references), title=comp.title or ""),
            f"{comp.name}_speed_bins",
            f"{comp.title or comp.name}: the speed bias (± RMSE) of {comp.candidate}'s "
            f"{comp.period_s:g}-s blocks per 1 m/s bin of the reference's speed, per pair and "
            "height, with the count per bin",
        )
    part.table(comp.name, comp.title or comp.name, _PAPER_COLUMNS, rows)
    return part.write()
