"""The identification stage of a campaign run: the aircraft's models from its own flights.

One task per ascent rate of the campaign's ``identification:`` section runs
:func:`windval.uas.sysid.identify` on that rate's flights (``ident-<rate>-<n>.bin``) and
writes the single-rate descriptor (``aircraft/identified-<rate>.yaml``), the sysid report
(``identification/rate-<rate>/``) and a summary; one more task merges the rates into
``aircraft/identified.yaml`` (:func:`~windval.uas.sysid.merge_descriptors`), draws the
paper's parameter-versus-ascent-rate figure and writes the report's tables (the paper's
parameter tables: value and SE per rate; the validation RMSE; the tilt per m/s of wind).

At hover the four sub-models are identified; when the manoeuvres do not determine one of
them (sysid names it), the task falls back to roll, pitch and plunge, then to roll and pitch
(plunge and yaw then come from the base descriptor, and the summary says so). At a climb only
roll and pitch are identified (the paper's assumption).  The merge checks the rates against
each other (:func:`~windval.uas.sysid.ascent.check_rates`): a roll or pitch parameter that
disagrees with the other rates' fit by more than three standard errors, or an axis whose
velocity validation RMSE is more than twice the other rates' median, is replaced by the other
rates' fit (:func:`~windval.uas.sysid.ascent.replace_flagged`); the descriptor's history, the
parameter's note and the report's notes say so. Then every rate's translational
derivatives (``X_u``, ``Y_v``, ``X_theta``, ``Y_phi``) take the first-order fit over the rates
(``identification.pool_rates``, :func:`~windval.uas.sysid.ascent.pool_rates`), and the drag
flights (``identification.drag_flights``) give the drag curve
(:func:`~windval.uas.sysid.drag.fit_drag_curve`), both noted in the report. The manoeuvres
the campaign file gives (``identification.segments``) replace the detected ones of the
flights they name.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from windval.api import open_dataset
from windval.campaign.plan import Plan
from windval.campaign.products import config_hash
from windval.campaign.render import write_figure
from windval.campaign.tasks import Job, Layout
from windval.config.aircraft import load_aircraft, save_aircraft
from windval.config.yamlfile import find_descriptor
from windval.errors import DataError, ModelError
from windval.io.atomic import write_bytes, write_text
from windval.uas.sysid import (
    ascent_rate_dependence,
    identify,
    merge_descriptors,
    write_report,
)
from windval.uas.sysid.ascent import (
    check_rates,
    plot_ascent_rate_dependence,
    pool_rates,
    replace_flagged,
)
from windval.uas.sysid.data import Manoeuvre
from windval.uas.sysid.drag import DragFit, fit_drag_curve

__all__ = ["identification_jobs", "merge_job", "HOVER_FALLBACKS"]

#: Sub-models tried at hover, in order, when none are configured.
HOVER_FALLBACKS: tuple[tuple[str, ...] | None, ...] = (
    None,
    ("roll", "pitch", "plunge"),
    ("roll", "pitch"),
)


def _rate_dir(layout: Layout, rate: float) -> Path:
    return layout.identification() / f"rate-{rate:.1f}"


def _summary_file(layout: Layout, rate: float) -> Path:
    return _rate_dir(layout, rate) / "summary.json"


def _rate_descriptor(layout: Layout, rate: float) -> Path:
    return layout.aircraft / f"identified-{rate:.1f}.yaml"


def _manoeuvres(plan: Plan, logs: list[str]) -> list[Manoeuvre]:
    """The campaign's hand-given manoeuvres (``identification.segments``) of these logs,
    each with its line in the campaign file for errors."""
    ident = plan.campaign.identification
    assert ident is not None
    stems = {Path(log).stem for log in logs}
    path = plan.campaign.path
    return [
        Manoeuvre(
            flight=seg.stem,
            axis=seg.axis,
            start=seg.start,
            end=seg.end,
            source=None if path is None else os.fspath(path),
            line=ident.segment_line(i),
            field=f"identification.segments.{i}.",
        )
        for i, seg in enumerate(ident.segments)
        if seg.stem in stems
    ]


def _identify(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    ident = plan.campaign.identification
    assert ident is not None
    rate = float(job.params["rate"])
    logs = job.params["logs"]
    states = [open_dataset(log) for log in logs]
    manoeuvres = _manoeuvres(plan, logs)
    base = load_aircraft(plan.campaign.aircraft.descriptor)
    hover = abs(rate) < 1e-9
    options: tuple[tuple[str, ...] | None, ...] = (None,)
    if hover:
        options = (tuple(ident.hover_axes),) if ident.hover_axes else HOVER_FALLBACKS
    tried: list[str] = []
    result = None
    for axes in options:
        try:
            result = identify(
                states,
                ascent_rate=rate,
                axes=None if axes is None else list(axes),
                base=base,
                name=f"{base.name}-identified",
                segments=manoeuvres or None,
            )
        except (DataError, ModelError) as exc:
            tried.append(f"{'all sub-models' if axes is None else ', '.join(axes)}: {exc.message}")
            continue
        break
    if result is None:
        raise DataError(f"identification at {rate:g} m/s failed: " + " | ".join(tried))
    folder = _rate_dir(layout, rate)
    folder.mkdir(parents=True, exist_ok=True)
    descriptor = save_aircraft(result.aircraft, _rate_descriptor(layout, rate))
    report = write_report(result, folder)
    info: dict[str, Any] = {
        "rate": rate,
        "flights": [Path(log).stem for log in logs],
        "axes": list(result.axes),
        "not_identified": tried,
        "validation_kind": sorted({a.validation_kind for a in result.axes.values()}),
        "parameters": {
            name: {
                "value": p.value,
                "se": p.standard_error,
                "unit": p.units,  # UDUNITS string of the parameter
                "per_flight": list(p.per_flight),
            }
            for a in result.axes.values()
            for name, p in a.parameters.items()
        },
        "validation_rmse": {a.axis: dict(a.validation_rmse) for a in result.axes.values()},
        "tilt": {
            ax: {
                "deg_per_mps": t.deg_per_mps,
                "range": list(t.deg_per_mps_range),
                "plausible": t.plausible,
            }
            for ax, t in result.tilt.items()
        },
        "notes": list(result.notes),
        "report": [p.name for p in report],
    }
    summary = write_text(_summary_file(layout, rate), json.dumps(info, indent=1) + "\n")
    return [str(descriptor), str(summary), *(str(p) for p in report)], info


def identification_jobs(plan: Plan, layout: Layout) -> list[Job]:
    """One job per ascent rate of the campaign's identification flights."""
    ident = plan.campaign.identification
    if ident is None:
        return []
    folder = plan.data / ident.folder
    by_rate: dict[float, list[str]] = {}
    for stem, rate, _ in ident.flights():
        by_rate.setdefault(rate, []).append(os.fspath(folder / f"{stem}.bin"))
    missing = [p for logs in by_rate.values() for p in logs if not Path(p).is_file()]
    if missing:
        raise DataError(
            f"{len(missing)} identification log(s) missing in {folder}, e.g. "
            f"{Path(missing[0]).name} (or set estimation.models without 'identified')",
            path=missing[0],
        )
    base = os.fspath(find_descriptor(plan.campaign.aircraft.descriptor))
    jobs = []
    for rate, logs in sorted(by_rate.items()):
        settings = ident.model_dump(mode="json")
        if not settings["segments"]:  # campaigns without segments keep their fingerprint
            del settings["segments"]
        config = config_hash("identification", settings, rate, plan.campaign.aircraft.descriptor)
        jobs.append(
            Job(
                key=f"identification/{rate:.1f}",
                fn=_identify,
                plan=plan,
                layout=layout,
                inputs=(*logs, base),
                config=config,
                params={"rate": rate, "logs": logs},
                label=f"identify at {rate:g} m/s ({len(logs)} flights)",
            )
        )
    return jobs


# --------------------------------------------------------------------------- merging


def _tables(infos: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    rates = [i["rate"] for i in infos]
    names: list[str] = []
    units: dict[str, str] = {}
    for i in infos:
        for n, p in i["parameters"].items():
            if n not in names:
                names.append(n)
                units[n] = p["unit"]
    params = []
    for n in names:
        row: list[Any] = [n, units[n]]
        for i in infos:
            p = i["parameters"].get(n)
            row += [None, None] if p is None else [round(p["value"], 4), round(p["se"], 4)]
        params.append(row)
    columns = ["parameter", "units"]
    for r in rates:
        columns += [f"value_{r:g}_m_s", f"se_{r:g}_m_s"]
    rmse = [
        [i["rate"], axis, out, round(v, 4), ", ".join(i["validation_kind"])]
        for i in infos
        for axis, outs in i["validation_rmse"].items()
        for out, v in outs.items()
    ]
    tilt = [
        [
            i["rate"],
            ax,
            round(t["deg_per_mps"], 3),
            round(t["range"][0], 3),
            round(t["range"][1], 3),
            t["plausible"],
        ]
        for i in infos
        for ax, t in i["tilt"].items()
    ]
    return {
        "identification": {
            "title": "Identified parameters (value and standard error per ascent rate)",
            "columns": columns,
            "rows": params,
        },
        "identification_validation": {
            "title": "Validation RMSE of the identified sub-models (SI units)",
            "columns": ["ascent_rate_m_s", "sub_model", "output", "rmse", "kind"],
            "rows": rmse,
        },
        "identification_tilt": {
            "title": "Steady tilt per m/s of wind implied by the identified models",
            "columns": [
                "ascent_rate_m_s",
                "axis",
                "deg_per_m_s",
                "minus_1_se",
                "plus_1_se",
                "plausible",
            ],
            "rows": tilt,
        },
    }


def _merge(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    out = plan.campaign.outputs
    rates = job.params["rates"]
    infos = [json.loads(_summary_file(layout, r).read_text(encoding="utf-8")) for r in rates]
    descriptors = [load_aircraft(_rate_descriptor(layout, r)) for r in rates]
    merged = merge_descriptors(descriptors, name=descriptors[0].name)
    # identification checks itself: a rate whose parameters disagree with the other rates'
    # fit, or whose velocity validation is poor, takes the other rates' fit (and says so)
    flags = check_rates(merged) if len(rates) >= 3 else []
    merged, fallbacks = replace_flagged(merged, flags)
    drag_logs = job.params.get("drag_logs", [])
    drag, drag_notes = _drag(drag_logs)
    extra = None
    if drag is not None and drag.significant:
        merged = merged.model_copy(update={"drag": drag.curve()})
        hover = next((e for e in merged.rates if abs(e.ascent_rate.si()) < 1e-9), None)
        if hover is not None and hover.drag_reference_airspeed is not None:
            # the drag flight's steady translations measure the hover's drag derivatives
            # too: one more point of the fit over the rates
            extra = drag.hover_derivatives(hover.drag_reference_airspeed.si())
    pooled: list[str] = []
    if job.params.get("pool_rates") and len(rates) >= 3:
        merged, pooled = pool_rates(merged, extra=extra)
    path = save_aircraft(merged, layout.aircraft / "identified.yaml")
    outputs = [str(path)]
    figures = []
    if out.figures:
        if len(rates) > 1:
            fig = plot_ascent_rate_dependence(ascent_rate_dependence(merged))
            target = layout.figures / f"identification_ascent_rate.{out.figure_format}"
            write_figure(target, fig, out.figure_format, out.dpi)
            outputs.append(str(target))
            figures.append(
                {
                    "file": target.name,
                    "caption": "Roll and pitch parameters against the ascent rate, with the "
                    "zeroth- and first-order fits (the paper's parameter figure)",
                }
            )
        hover = next((i for i in infos if abs(i["rate"]) < 1e-9), None)
        if hover is not None:
            for name in hover["report"]:
                src = _rate_dir(layout, 0.0) / name
                if src.suffix == ".png" and src.exists():
                    target = layout.figures / f"identification_hover_{name}"
                    write_bytes(target, src.read_bytes())
                    outputs.append(str(target))
                    figures.append(
                        {
                            "file": target.name,
                            "caption": f"Hover model validation ({src.stem}): model output "
                            "against the measured response",
                        }
                    )
    notes = [
        f"{i['rate']:g} m/s: not identified with {t}" for i in infos for t in i["not_identified"]
    ]
    notes += [f"{i['rate']:g} m/s: {n}" for i in infos for n in i["notes"]]
    notes += [f"flagged: {f.reason}" for f in flags]
    notes += [f"fallback: {n}" for n in fallbacks]
    notes += [f"pooling: {n}" for n in pooled]
    notes += drag_notes
    tables = _tables(infos)
    if drag is not None:
        tables["identification_drag"] = _drag_table(drag)
    part = {
        "key": job.key,
        "section": "identification",
        "comparisons": [],
        "truth": [],
        "tables": tables,
        "figures": figures,
        "notes": notes,
    }
    target = layout.parts / "identification.json"
    write_text(target, json.dumps(part, indent=1) + "\n")
    outputs.append(str(target))
    info = {
        "aircraft": merged.name,
        "descriptor": "aircraft/identified.yaml",
        "rates": [float(r) for r in rates],
        "per_rate": infos,
        "flags": [
            {
                "rate": f.rate,
                "parameter": f.parameter,
                "value": f.value,
                "expected": f.expected,
                "sigma": f.sigma,
                "reason": f.reason,
            }
            for f in flags
        ],
        "fallbacks": fallbacks,
        "pooled": pooled,
        "drag": None
        if drag is None
        else {
            "k2": drag.k2,
            "k2_se": drag.k2_se,
            "k1": drag.k1,
            "k1_se": drag.k1_se,
            "max_airspeed": drag.max_airspeed,
            "significant": drag.significant,
            "per_axis": drag.per_axis,
        },
    }
    return outputs, info


def _drag(logs: list[str]) -> tuple[DragFit | None, list[str]]:
    """The drag curve of the drag flights, and what the report says of it."""
    if not logs:
        return None, [
            "drag curve: no drag flights (identification.drag_flights: 0); the drag is taken "
            "as linear in airspeed"
        ]
    try:
        fit = fit_drag_curve([open_dataset(p) for p in logs])
    except (DataError, ModelError) as exc:
        return None, [f"drag curve not fitted: {exc.message}"]
    notes = [
        f"drag curve: k_2 = {fit.k2:.4g} ± {fit.k2_se:.2g} m-1, k_1 = {fit.k1:.4g} ± "
        f"{fit.k1_se:.2g} s-1, up to {fit.max_airspeed:.1f} m/s, from "
        f"{', '.join(fit.flights)}",
        *fit.notes,
    ]
    return fit, notes


def _drag_table(fit: DragFit) -> dict[str, Any]:
    rows: list[list[Any]] = [
        [
            {"x": "pitch (u)", "y": "roll (v)"}[axis],
            round(v["k2"], 5),
            round(v["k2_se"], 5),
            round(v["k1"], 4),
            round(v["k1_se"], 4),
            round(v["gravity"], 3),
            v["n"],
        ]
        for axis, v in fit.per_axis.items()
    ]
    rows.append(
        ["combined", round(fit.k2, 5), round(fit.k2_se, 5), round(fit.k1, 4),
         round(fit.k1_se, 4), None, fit.n]
    )  # fmt: skip
    return {
        "title": "Drag curve from the drag flights: drag -(k1 + k2 |V|) u on each horizontal axis",
        "columns": ["axis", "k2_per_m", "k2_se", "k1_per_s", "k1_se", "attitude_term_m_s2", "n"],
        "rows": rows,
    }


def merge_job(plan: Plan, layout: Layout, jobs: list[Job]) -> Job:
    """The job that merges the per-rate descriptors (after the identification jobs)."""
    rates = [float(j.params["rate"]) for j in jobs]
    inputs = []
    for r in rates:
        inputs += [os.fspath(_rate_descriptor(layout, r)), os.fspath(_summary_file(layout, r))]
    ident = plan.campaign.identification
    drag_logs = []
    if ident is not None:
        folder = plan.data / ident.folder
        drag_logs = [os.fspath(folder / f"{stem}.bin") for stem, _ in ident.drag_logs()]
        missing = [p for p in drag_logs if not Path(p).is_file()]
        if missing:
            raise DataError(
                f"{len(missing)} drag flight log(s) missing in {folder}, e.g. "
                f"{Path(missing[0]).name} (or set identification.drag_flights: 0)",
                path=missing[0],
            )
    inputs += drag_logs
    pool = bool(ident.pool_rates) if ident is not None else False
    return Job(
        key="identification",
        fn=_merge,
        plan=plan,
        layout=layout,
        inputs=tuple(inputs),
        config=config_hash("identification-merge", rates, plan.campaign.outputs.model_dump(), pool),
        params={"rates": rates, "drag_logs": drag_logs, "pool_rates": pool},
        label="merge the identified models and fit the drag curve",
    )
