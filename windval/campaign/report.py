"""The run's report: ``summary.json``, ``tables/*.csv`` and a self-contained ``report.html``.

The validation parts (:mod:`~windval.campaign.validate`) hold every summary row, every table
in the paper's layout and the list of figures; this module writes them out:

* ``summary.json``: ``comparisons`` (one object per comparison row, with ``name``,
  ``reference``, ``candidate``, ``height_m``, ``period_s``, ``n``, ``speed_mbe``,
  ``speed_rmse``, ``direction_mbe``, ``direction_rmse`` and more), ``truth`` on the twin
  (every UAS estimate against the twin's truth, named by flight), the models, the
  identification or calibration, and the products written;
* ``tables/<name>.csv``: one table per comparison (and the truth, the reliability study, the
  identification), in the paper's layout;
* ``summary.json``'s ``headline`` (:func:`headline`): the pooled figures the README quotes,
  per kind and model (and ascent rate for profiles) against the twin's truth, per reference
  for the UAS against the ground sensors, and per pair and height for the sensors with the
  IEC-style line (``slope``, ``offset``, ``r2``); ``report.html`` opens with it;
* ``report.html``: the tables and the figures inline (base64), one file to mail or archive,
  from the jinja2 template shipped in ``windval/campaign/templates/``; after the headline, over
  several days, the season (:mod:`~windval.campaign.season`: the daily table and the figure),
  then the list of every figure (file, section, caption) linking to it.
"""

from __future__ import annotations

import base64
import csv
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jinja2

from windval._version import __version__
from windval.campaign.products import clean_json
from windval.campaign.season import season_tables
from windval.campaign.tasks import Job
from windval.contract.attrs import utc_stamp
from windval.io.atomic import write_text
from windval.validation.agreement import pooled

__all__ = ["assemble", "csv_text", "headline", "render_html", "SECTIONS", "SEASON_HEADING"]

#: Report sections in order: part section -> heading.
SECTIONS = {
    "identification": "System identification",
    "series": "Ground-based instruments",
    "hover": "UAS hovers",
    "profile": "UAS profiles against the SoDARs",
    "reliability": "SoDAR reliability under drone operations",
    "truth": "UAS estimates against the digital twin's truth",
    "fused": "All sources on one grid",
}

#: Heading of the season section (a campaign over several days), after the headline.
SEASON_HEADING = "Season"

_MIME = {"png": "image/png", "svg": "image/svg+xml"}


def csv_text(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A CSV table (empty cells for missing values).

    Examples
    --------
    >>> csv_text(["a", "b"], [[1, None], [2.5, "x"]])
    'a,b\\r\\n1,\\r\\n2.5,x\\r\\n'
    """
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(columns)
    for row in rows:
        w.writerow(["" if v is None else v for v in row])
    return buf.getvalue()


def _merge_tables(parts: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Tables by file stem: a part's ``name/flight`` tables join their ``name`` table."""
    tables: dict[str, dict[str, Any]] = {}
    for part in parts:
        for name, t in part["tables"].items():
            stem = name.split("/")[0]
            if stem not in tables:
                tables[stem] = {
                    "title": t["title"],
                    "columns": t["columns"],
                    "rows": [],
                    "section": part["section"],
                }
            tables[stem]["rows"].extend(t["rows"])
    return tables


_HEADLINE_KEYS = (
    "n",
    "speed_rmse",
    "speed_mbe",
    "mean_abs_bias",
    "n_direction",
    "direction_rmse",
)
_LINE_KEYS = ("slope", "offset", "slope_origin", "r2")


def headline(
    truth: Sequence[Mapping[str, Any]], comparisons: Sequence[Mapping[str, Any]]
) -> dict[str, list[dict[str, Any]]]:
    """The pooled figures of a run, from its summary rows.

    Parameters
    ----------
    truth : sequence of mapping
        The ``truth`` rows (twin only): one per flight and model (hovers) or per flight,
        model and height bin set (profiles).
    comparisons : sequence of mapping
        The ``comparisons`` rows.

    Returns
    -------
    dict
        ``truth``: per ``kind`` and ``model`` (and per ``ascent_rate`` for profiles, plus
        all rates together as ``ascent_rate: null``) the pooled ``n``, ``speed_rmse``,
        ``speed_mbe``, ``mean_abs_bias``, ``n_direction``, ``direction_rmse`` and ``flights``
        (:func:`windval.validation.agreement.pooled`); ``references``: the UAS hovers against
        each ground reference, all flights pooled, per model; ``sensors``: every ground-sensor
        pair and height with its line (``slope``, ``offset``, ``slope_origin``, ``r2``) where
        the rows carry it.
    """
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in truth:
        kind, model = r.get("kind"), r.get("model")
        groups.setdefault((kind, model, None), []).append(r)
        if kind == "profile":
            groups.setdefault((kind, model, r.get("ascent_rate")), []).append(r)
    out_truth = []
    for (kind, model, rate), rows in sorted(
        groups.items(), key=lambda kv: (str(kv[0][0]), str(kv[0][1]), kv[0][2] or -1.0)
    ):
        p = pooled(rows)
        out_truth.append(
            {
                "kind": kind,
                "model": model,
                "ascent_rate": rate,
                "flights": len({r.get("flight") for r in rows}),
                **{k: p[k] for k in _HEADLINE_KEYS},
            }
        )
    references = []
    sensors = []
    for r in comparisons:
        if r.get("kind") == "hover" and r.get("flight") is None:
            mab = r.get("speed_absolute_value_average", r.get("mean_abs_bias"))
            references.append(
                {
                    "kind": "hover",
                    "reference": r.get("reference"),
                    "model": r.get("model"),
                    "flights": len(r.get("flights") or []),
                    **{k: r.get(k) for k in _HEADLINE_KEYS if k != "mean_abs_bias"},
                    "mean_abs_bias": mab,
                }
            )
        elif r.get("kind") == "series":
            sensors.append(
                {
                    "name": r.get("name"),
                    "reference": r.get("reference"),
                    "candidate": r.get("candidate"),
                    "height_m": r.get("height_m"),
                    **{k: r.get(k) for k in (*_HEADLINE_KEYS, *_LINE_KEYS) if k in r},
                }
            )
    return {"truth": out_truth, "references": references, "sensors": sensors}


def headline_tables(head: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[dict[str, Any]]:
    """The headline as the report's first tables (title, columns, formatted rows)."""
    specs = {
        "truth": (
            "Every UAS estimate against the twin's truth, pooled",
            ("kind", "model", "ascent_rate", "flights"),
        ),
        "references": (
            "UAS hovers against the ground references, every flight pooled",
            ("kind", "reference", "model", "flights"),
        ),
        "sensors": (
            "Ground sensors against each other (IEC 61400-12-1 Annex L line)",
            ("reference", "candidate", "height_m"),
        ),
    }
    tables = []
    for key, (title, first) in specs.items():
        rows = head.get(key) or []
        if not rows:
            continue
        stats = [k for k in (*_HEADLINE_KEYS, *_LINE_KEYS) if any(k in r for r in rows)]
        columns = [*first, *stats]
        tables.append(
            {
                "title": title,
                "columns": columns,
                "rows": [
                    [
                        _fmt(
                            "all"
                            if c == "ascent_rate"
                            and r.get(c) is None
                            and r.get("kind") == "profile"
                            else r.get(c)
                        )
                        for c in columns
                    ]
                    for r in rows
                ],
            }
        )
    return tables


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("windval.campaign", "templates"),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def _data_uri(path: Path) -> str:
    mime = _MIME.get(path.suffix.lstrip("."), "application/octet-stream")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def render_html(context: Mapping[str, Any]) -> str:
    """The report page from the shipped template (``templates/report.html.j2``)."""
    return _environment().get_template("report.html.j2").render(**context)


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.6g}"
    return str(v)


def _html_table(name: str, table: Mapping[str, Any]) -> dict[str, Any]:
    """A table for the template: its file stem, title, columns and formatted rows."""
    return {
        "name": name,
        "title": table["title"],
        "columns": table["columns"],
        "rows": [[_fmt(v) for v in row] for row in table["rows"]],
    }


def _figure_entries(
    figures: Sequence[Mapping[str, str]],
    heading: str,
    folder: Path,
    figure_list: list[dict[str, Any]],
) -> list[dict[str, Any]]:
    """The figures of one report section that exist in ``folder``, numbered on.

    Each is appended to ``figure_list`` (the report's list of figures) and returned with its
    image inline (``uri``).
    """
    out = []
    for f in figures:
        file = folder / f["file"]
        if not file.exists():
            continue
        number = len(figure_list) + 1
        entry = {
            "number": number,
            "id": f"figure-{number}",
            "file": f"figures/{f['file']}",
            "caption": f["caption"],
            "heading": heading,
        }
        figure_list.append(entry)
        out.append({**entry, "uri": _data_uri(file)})
    return out


def assemble(job: Job) -> tuple[list[str], dict[str, Any]]:
    """Write ``summary.json``, the CSV tables and ``report.html`` from the parts."""
    plan, layout = job.plan, job.layout
    c = plan.campaign
    out = c.outputs
    parts = [json.loads(Path(p).read_text(encoding="utf-8")) for p in job.params["parts"]]
    parts.sort(key=lambda p: (list(SECTIONS).index(p["section"]), p["key"]))
    tables = _merge_tables(parts)
    outputs: list[str] = []
    table_files = {}
    if out.tables:
        extra = job.params.get("tables", {})
        for stem, t in {**tables, **extra}.items():
            path = write_text(layout.tables / f"{stem}.csv", csv_text(t["columns"], t["rows"]))
            table_files[stem] = path
            outputs.append(str(path))
    comparisons = [r for p in parts for r in p["comparisons"]]
    truth = [r for p in parts for r in p["truth"]]
    season = job.params.get("season")
    season_files = season_tables(season) if season else {}
    summary: dict[str, Any] = {
        "campaign": c.name,
        "title": c.title,
        "windval_version": __version__,
        "data": "twin" if plan.twin else str(plan.data),
        "twin": plan.twin,
        "window": None if plan.window is None else [str(t) + "Z" for t in plan.window],
        "generated_utc": utc_stamp(),  # SOURCE_DATE_EPOCH honoured
        "flights": [f.name for f in plan.flights],
        "instruments": list(plan.instruments),
        "models": job.params.get("models", {}),
        "comparisons": comparisons,
    }
    summary["headline"] = headline(truth if plan.twin else [], comparisons)
    if plan.twin:
        summary["truth"] = truth
    for key in ("identification", "calibration", "season"):
        if job.params.get(key):
            summary[key] = job.params[key]
    summary["notes"] = [n for p in parts for n in p["notes"]]
    summary["products"] = {
        "netcdf": sorted(
            str(p.relative_to(layout.root)) for p in layout.netcdf.rglob("*.nc") if p.is_file()
        ),
        "tables": sorted(str(p.relative_to(layout.root)) for p in table_files.values()),
        "figures": [f["file"] for f in (season or {}).get("figures", [])]
        + [f["file"] for p in parts for f in p["figures"]],
    }
    summary = clean_json(summary)
    path = write_text(
        layout.root / "summary.json", json.dumps(summary, indent=1, allow_nan=False) + "\n"
    )
    outputs.insert(0, str(path))
    if out.report:
        figure_list: list[dict[str, Any]] = []
        season_section = None
        if season:
            # after the headline: its figure is the report's first
            figures = _figure_entries(
                season["figures"], SEASON_HEADING, layout.figures, figure_list
            )
            season_section = {
                "heading": SEASON_HEADING,
                "days": season["days"],
                "days_with_flights": season["days_with_flights"],
                "flights": season["flights"],
                "daily": _html_table("season-daily", season_files["season-daily"]),
                "heights": "season-heights",
                "figures": figures,
            }
        sections = []
        for section, heading in SECTIONS.items():
            mine = [p for p in parts if p["section"] == section]
            if not mine:
                continue
            figures = _figure_entries(
                [f for p in mine for f in p["figures"]], heading, layout.figures, figure_list
            )
            sec_tables = [
                _html_table(stem, t) for stem, t in tables.items() if t["section"] == section
            ]
            notes = [n for p in mine for n in p["notes"]]
            sections.append(
                {"heading": heading, "tables": sec_tables, "figures": figures, "notes": notes}
            )
        pre = [
            _html_table(name, t)
            for name, t in job.params.get("tables", {}).items()
            if name not in season_files
        ]
        html = render_html(
            {
                "campaign": c,
                "summary": summary,
                "headline_tables": headline_tables(summary["headline"]),
                "season": season_section,
                "sections": sections,
                "figure_list": figure_list,
                "models_tables": pre,
                "version": __version__,
            }
        )
        outputs.append(str(write_text(layout.root / "report.html", html)))
    return outputs, {"comparisons": len(comparisons), "truth": len(truth)}
