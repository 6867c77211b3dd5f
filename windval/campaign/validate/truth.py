"""On the twin: each flight's estimates against the truth."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from windval.campaign.figures import truth_figure
from windval.campaign.plan import FlightPlan
from windval.campaign.tasks import Job
from windval.campaign.validate.profile import profile_differences
from windval.campaign.validate.rows import (
    Part,
    difference_row,
    model_names,
    open_estimate,
    open_product,
    rounded,
    span_of,
    summary_row,
    time_between,
)
from windval.validation.averages import profile_average
from windval.validation.compare import compare_each

__all__ = ["truth_job", "TRUTH_COLUMNS"]


def truth_job(job: Job) -> tuple[list[str], dict[str, Any]]:
    """A twin flight's estimates against the truth."""
    plan, layout = job.plan, job.layout
    f = plan.flight(job.params["flight"])
    part = Part(job, "truth")
    truth = open_product(plan.truth / f"{Path(f.log).stem}.nc")
    models = model_names(plan)
    ests = {m: open_estimate(layout, f.name, m) for m in models}
    period = job.params["period"]
    rows: list[list[Any]] = []
    if f.kind == "hover":
        t_win = time_between(truth, f.start, f.end)
        e_win = {m: time_between(e, f.start, f.end) for m, e in ests.items()}
        # the truth is averaged once for every model's estimate
        found = compare_each(
            t_win,
            {f"{f.name}.{m}": e for m, e in e_win.items()},
            period,
            height=f.height_m,
            reference_name="truth",
        )
        for m in e_win:
            c = found[f"{f.name}.{m}"]
            row = summary_row(c, name=f.name, kind="hover", flight=f.name, model=m)
            part.data["truth"].append(row)
            rows.append(_truth_table_row(row, f))
        fig = truth_figure(t_win, e_win, title=f"{f.name}: UAS estimates against the twin's truth")
    else:
        span = span_of(ests[models[0]], "climb")
        t_win = time_between(truth, *span)
        e_win = {m: time_between(e, *span) for m, e in ests.items()}
        bins = job.params["bin_m"]
        truth_profile = profile_average(t_win, bins)
        for m, e in e_win.items():
            diff = profile_differences(profile_average(e, bins), truth_profile)
            row = difference_row(
                diff,
                f.name,
                "truth",
                f"{f.name}.{m}",
                kind="profile",
                flight=f.name,
                model=m,
                ascent_rate=f.ascent_rate,
                bin_m=bins,
            )
            part.data["truth"].append(row)
            rows.append(_truth_table_row(row, f))
        fig = truth_figure(
            t_win,
            e_win,
            title=f"{f.name} ({f.ascent_rate:g} m/s): UAS estimates against the twin's truth",
            profile=True,
        )
    part.figure(fig, f"truth_{f.name}", f"{f.name}: estimates against the twin's truth")
    part.table(f"truth/{f.name}", "UAS estimates against the twin's truth", TRUTH_COLUMNS, rows)
    return part.write()


TRUTH_COLUMNS = (
    "flight",
    "kind",
    "ascent_rate_m_s",
    "model",
    "n",
    "speed_mbe_m_s",
    "speed_rmse_m_s",
    "direction_mbe_deg",
    "direction_rmse_deg",
)


def _truth_table_row(row: dict[str, Any], f: FlightPlan) -> list[Any]:
    return [
        f.name,
        f.kind,
        f.ascent_rate,
        row["model"],
        row["n"],
        rounded(row["speed_mbe"], 2),
        rounded(row["speed_rmse"], 2),
        rounded(row["direction_mbe"], 1),
        rounded(row["direction_rmse"], 1),
    ]
