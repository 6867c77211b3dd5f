"""Season-level products of a campaign over several days (``dates:`` or ``--days N``).

After the validation, :func:`season_job` pools its summary rows over the season with
:func:`windval.validation.agreement.pooled` (block-weighted MBE and RMSE, the IEC-style
statistics of the comparisons):

* ``tables/season-daily.csv``: per day and model, the UAS estimates against every
  reference (hover and profile rows of that day's flights) and, on the twin, against the
  truth;
* ``tables/season-heights.csv``: per comparison, reference, model and height, every
  comparison row of the season pooled (the series comparisons already span the season);
* ``figures/season_speed_error.<fmt>``: the speed error (MBE with the RMSE as a bar) per
  day and model, against the references and the truth;

and returns the ``season`` object of ``summary.json`` (days, the two tables' rows, the
figure with its caption).  ``report.html`` shows them in its "Season" section, after the
headline (:func:`windval.campaign.report.assemble`).  A campaign of one day has no season:
its products are those of one day.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from windval.campaign.products import clean_json
from windval.campaign.render import write_figure
from windval.campaign.tasks import Job
from windval.validation.agreement import pooled

__all__ = [
    "season_job",
    "season_tables",
    "daily_rows",
    "height_rows",
    "DAILY_COLUMNS",
    "HEIGHT_COLUMNS",
    "FIGURE_CAPTION",
    "SEASON_LAYOUT",
]

#: The layout of the ``season`` object (2: figures with their captions); part of the season
#: job's configuration, so a run folder made before a change makes its season again.
SEASON_LAYOUT = 2

#: Columns of ``season-daily.csv``.
DAILY_COLUMNS = (
    "day",
    "model",
    "against",
    "flights",
    "rows",
    "n_blocks",
    "speed_mbe_m_s",
    "speed_rmse_m_s",
    "direction_mbe_deg",
    "direction_rmse_deg",
)

#: Caption of ``figures/season_speed_error.<fmt>`` (``summary.json`` and ``report.html``).
FIGURE_CAPTION = (
    "The speed error of the UAS estimates per day and model (MBE, the RMSE as error bar), "
    "against the ground references and, on the twin, against the truth"
)

#: Columns of ``season-heights.csv``.
HEIGHT_COLUMNS = (
    "comparison",
    "kind",
    "reference",
    "model",
    "height_m",
    "days",
    "rows",
    "n_blocks",
    "speed_mbe_m_s",
    "speed_rmse_m_s",
    "mean_abs_bias_m_s",
    "direction_mbe_deg",
    "direction_rmse_deg",
)


def _r(x: Any, digits: int) -> Any:
    x = clean_json(x)
    return None if x is None else round(float(x), digits)


def _figures(p: Mapping[str, Any]) -> list[Any]:
    return [
        p["n"],
        _r(p["speed_mbe"], 3),
        _r(p["speed_rmse"], 3),
        _r(p["direction_mbe"], 2),
        _r(p["direction_rmse"], 2),
    ]


def daily_rows(
    comparisons: Iterable[Mapping[str, Any]],
    truth: Iterable[Mapping[str, Any]],
    day_of: Mapping[str, _dt.date],
) -> list[list[Any]]:
    """Per day, model and what the estimates are compared with: the pooled figures.

    Parameters
    ----------
    comparisons : iterable of mapping
        Summary rows; those with a ``flight`` (hover and profile rows) count.
    truth : iterable of mapping
        The twin's truth rows (``against`` = ``truth``).
    day_of : mapping
        Flight name -> its day.

    Returns
    -------
    list of list
        Rows of :data:`DAILY_COLUMNS`, by day, model, then ``references`` before ``truth``.
    """
    groups: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for against, rows in (("references", comparisons), ("truth", truth)):
        for row in rows:
            flight = row.get("flight")
            if flight not in day_of or row.get("model") is None:
                continue
            key = (day_of[flight].isoformat(), str(row["model"]), against)
            groups.setdefault(key, []).append(row)
    out = []
    for (day, model, against), rows in sorted(groups.items()):
        p = pooled(rows)
        flights = len({r["flight"] for r in rows})
        out.append([day, model, against, flights, p["rows"], *_figures(p)])
    return out


def height_rows(
    comparisons: Iterable[Mapping[str, Any]], day_of: Mapping[str, _dt.date]
) -> list[list[Any]]:
    """Per comparison, reference, model and height: the season's rows pooled.

    Parameters
    ----------
    comparisons : iterable of mapping
        Summary rows (series rows have no flight and no model: ``model`` is their candidate).
    day_of : mapping
        Flight name -> its day (for the number of days a group spans).

    Returns
    -------
    list of list
        Rows of :data:`HEIGHT_COLUMNS`.
    """
    groups: dict[tuple[str, str, str, str, Any], list[Mapping[str, Any]]] = {}
    for row in comparisons:
        model = row.get("model") or row.get("candidate")
        height = row.get("height_m")
        key = (
            str(row.get("comparison")),
            str(row.get("kind")),
            str(row.get("reference")),
            str(model),
            None if height is None else float(height),
        )
        groups.setdefault(key, []).append(row)
    out = []
    for (comp, kind, ref, model, height), rows in sorted(
        groups.items(), key=lambda kv: (*kv[0][:4], -1.0 if kv[0][4] is None else kv[0][4])
    ):
        p = pooled(rows)
        days = {day_of[r["flight"]] for r in rows if r.get("flight") in day_of}
        n_days = len(days) if days else None
        figures = _figures(p)
        mab = _r(p["mean_abs_bias"], 3)
        out.append(
            [comp, kind, ref, model, height, n_days, p["rows"], *figures[:3], mab, *figures[3:]]
        )
    return out


def _speed_error_figure(rows: Sequence[Sequence[Any]], title: str) -> Figure:
    """Speed MBE per day (RMSE as error bar), one line per model and comparison target."""
    fig = Figure(figsize=(8.0, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    series: dict[tuple[str, str], list[tuple[_dt.date, float, float]]] = {}
    for day, model, against, *_, mbe, rmse, _dm, _dr in rows:
        if mbe is None:
            continue
        series.setdefault((model, against), []).append(
            (_dt.date.fromisoformat(day), float(mbe), math.nan if rmse is None else float(rmse))
        )
    for (model, against), points in sorted(series.items()):
        days, mbe, rmse = zip(*points, strict=True)
        ax.errorbar(
            days,
            mbe,
            yerr=rmse,
            marker="o" if against == "references" else "s",
            linestyle="-" if against == "references" else ":",
            capsize=2,
            label=f"{model} vs {against}",
        )
    ax.axhline(0.0, color="0.5", linewidth=0.8)
    ax.set_ylabel("speed error (UAS - other) [m/s]")
    ax.set_xlabel("day (local)")
    ax.set_title(title, fontsize=10)
    if series:
        ax.legend(fontsize=7)
    fig.autofmt_xdate()
    fig.tight_layout()
    return fig


def season_job(job: Job) -> tuple[list[str], dict[str, Any]]:
    """The season's tables and figure from the validation parts (module documentation).

    ``job.params``: ``parts`` (the validation parts' JSON files).  Returns the figure (the
    tables are written by the report, from the info) and the ``season`` object.
    """
    plan, layout = job.plan, job.layout
    c = plan.campaign
    parts = [json.loads(Path(p).read_text(encoding="utf-8")) for p in job.params["parts"]]
    comparisons = [r for p in parts for r in p["comparisons"]]
    truth = [r for p in parts for r in p["truth"]]
    day_of = {f.name: f.day for f in plan.flights}
    daily = daily_rows(comparisons, truth, day_of)
    heights = height_rows(comparisons, day_of)
    outputs, figures = [], []
    if c.outputs.figures and daily:
        fig = _speed_error_figure(daily, f"{c.title or c.name}: speed error per day")
        path = layout.figures / f"season_speed_error.{c.outputs.figure_format}"
        write_figure(path, fig, c.outputs.figure_format, c.outputs.dpi)
        outputs.append(str(path))
        figures.append({"file": path.name, "caption": FIGURE_CAPTION})
    season = {
        "days": [d.isoformat() for d in c.days],
        "days_with_flights": [d.isoformat() for d in plan.days()],
        "flights": len(plan.flights),
        "daily": {"columns": list(DAILY_COLUMNS), "rows": daily},
        "heights": {"columns": list(HEIGHT_COLUMNS), "rows": heights},
        "figures": figures,
    }
    return outputs, clean_json(season)


def season_tables(season: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The season's two tables for ``tables/``, by file stem.

    Parameters
    ----------
    season : mapping
        The ``season`` object of :func:`season_job`.

    Returns
    -------
    dict
        ``season-daily`` and ``season-heights``: ``title``, ``columns``, ``rows``.
    """
    return {
        "season-daily": {
            "title": "The UAS estimates per day and model, pooled over the day's flights",
            **season["daily"],
        },
        "season-heights": {
            "title": "Every comparison pooled over the season, per height",
            **season["heights"],
        },
    }
