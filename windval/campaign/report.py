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
* ``report.html``: the tables and the figures inline (base64), one file to mail or archive,
  from the jinja2 template shipped in ``windval/campaign/templates/``.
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
from windval.campaign.tasks import Job
from windval.contract.attrs import utc_stamp
from windval.io.atomic import write_text

__all__ = ["assemble", "csv_text", "render_html", "SECTIONS"]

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
    if plan.twin:
        summary["truth"] = truth
    for key in ("identification", "calibration"):
        if job.params.get(key):
            summary[key] = job.params[key]
    summary["notes"] = [n for p in parts for n in p["notes"]]
    summary["products"] = {
        "netcdf": sorted(
            str(p.relative_to(layout.root)) for p in layout.netcdf.rglob("*.nc") if p.is_file()
        ),
        "tables": sorted(str(p.relative_to(layout.root)) for p in table_files.values()),
        "figures": [f["file"] for p in parts for f in p["figures"]],
    }
    summary = clean_json(summary)
    path = write_text(
        layout.root / "summary.json", json.dumps(summary, indent=1, allow_nan=False) + "\n"
    )
    outputs.insert(0, str(path))
    if out.report:
        sections = []
        for section, heading in SECTIONS.items():
            mine = [p for p in parts if p["section"] == section]
            if not mine:
                continue
            figures = []
            for p in mine:
                for f in p["figures"]:
                    file = layout.figures / f["file"]
                    if file.exists():
                        figures.append({"uri": _data_uri(file), "caption": f["caption"]})
            sec_tables = [
                {
                    "name": stem,
                    "title": t["title"],
                    "columns": t["columns"],
                    "rows": [[_fmt(v) for v in row] for row in t["rows"]],
                }
                for stem, t in tables.items()
                if t["section"] == section
            ]
            notes = [n for p in mine for n in p["notes"]]
            sections.append(
                {"heading": heading, "tables": sec_tables, "figures": figures, "notes": notes}
            )
        pre = []
        for name, t in job.params.get("tables", {}).items():
            pre.append(
                {
                    "name": name,
                    "title": t["title"],
                    "columns": t["columns"],
                    "rows": [[_fmt(v) for v in row] for row in t["rows"]],
                }
            )
        html = render_html(
            {
                "campaign": c,
                "summary": summary,
                "sections": sections,
                "models_tables": pre,
                "version": __version__,
            }
        )
        outputs.append(str(write_text(layout.root / "report.html", html)))
    return outputs, {"comparisons": len(comparisons), "truth": len(truth)}
