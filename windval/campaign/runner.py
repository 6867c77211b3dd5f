"""The campaign runner: raw files to the paper's tables and figures in one call.

:func:`run` reads a campaign file and, on the real data (``data:`` or ``data=``) or, when
that folder is absent, on the campaign's digital twin (simulated once into ``OUT/twin/`` and
reused), runs

1. **read**: every instrument to a CF dataset, the SoDARs' records flagged where the drone
   was in a beam or their SNR and noise jumped during a flight (``netcdf/<name>.nc``);
2. **identify** (``identification:``): the aircraft's models at each ascent rate from the
   identification flights (:func:`windval.uas.sysid.identify`), merged into one descriptor
   (``aircraft/identified.yaml``); or **calibrate** (``calibration:``) against a reference
   on the other days;
3. **estimate**: every flight with every model of ``estimation.models`` (the identified
   one, the published ``3dr-solo-2018`` beside it), ``netcdf/estimates/<flight>.<model>.nc``;
4. **validate**: the comparisons of ``comparisons:`` (:mod:`windval.validation`), the SoDARs'
   reliability, the fused grid and, on the twin, every estimate against the truth;
5. **write**: ``tables/``, ``figures/``, ``report.html`` and ``summary.json``.

Each product is skipped when it is up to date (:mod:`~windval.campaign.products`); stages
run their independent tasks on dask.distributed when given a scheduler or workers
(:mod:`~windval.campaign.executor`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from windval.campaign.executor import make_executor
from windval.campaign.identification import identification_jobs, merge_job
from windval.campaign.plan import Plan, make_plan
from windval.campaign.products import Manifest, Record, config_hash, resolve
from windval.campaign.reads import clear as clear_reads
from windval.campaign.report import assemble
from windval.campaign.schema import Campaign, expand_days, load_campaign, with_days
from windval.campaign.season import SEASON_LAYOUT, season_job, season_tables
from windval.campaign.tasks import (
    Job,
    Layout,
    calibration_job,
    estimate_job,
    instrument_job,
)
from windval.campaign.twin import day_scenarios, simulate_campaign, window_seconds
from windval.campaign.validate import validation_jobs
from windval.errors import ConfigError
from windval.simulate.twin.run import MapTasks, serial_tasks

__all__ = ["run", "CampaignRun", "TWIN_FOLDER"]

#: The twin's folder inside the output folder.
TWIN_FOLDER = "twin"

Progress = Callable[[str, int, int], None]


@dataclass
class CampaignRun:
    """What :func:`run` did.

    Attributes
    ----------
    out : pathlib.Path
        The output folder.
    plan : Plan
        Flights and instruments of the run (``plan.twin``: on the twin).
    records : dict
        Product key -> :class:`~windval.campaign.products.Record` (``status``: ``made`` or
        ``up to date``).
    summary : pathlib.Path
        ``summary.json``.
    """

    out: Path
    plan: Plan
    records: dict[str, Record] = field(default_factory=dict)

    @property
    def summary(self) -> Path:
        return self.out / "summary.json"

    @property
    def report(self) -> Path:
        return self.out / "report.html"

    @property
    def made(self) -> list[str]:
        """Keys of the products made in this run."""
        return [k for k, r in self.records.items() if r.status == "made"]

    @property
    def skipped(self) -> list[str]:
        """Keys of the products that were up to date."""
        return [k for k, r in self.records.items() if r.status != "made"]


def _data_folder(c: Campaign, out: Path, data: str | os.PathLike[str] | None) -> tuple[Path, bool]:
    if data is not None:
        folder = Path(data).resolve()
        if not folder.is_dir():
            raise ConfigError(f"--data: no folder {os.fspath(data)!r}", path=c.path)
        return folder, False
    if c.data_dir.is_dir():
        return c.data_dir, False
    if c.twin is None:
        raise ConfigError(
            f"the campaign's data folder {c.data} does not exist and the campaign has no "
            "twin: section; give the data folder (--data DIR)",
            path=c.path,
        )
    return out / TWIN_FOLDER, True


def _check_outputs(c: Campaign, layout: Layout, twin: Path | None) -> None:
    """Refuse, before anything is written, an output path a campaign name would put outside
    the output folder (the schema refuses such names; this is the second check)."""
    try:
        for name, inst in c.instruments.items():
            layout.instrument(name)
            layout.interference(name)
            if twin is not None and inst.files is not None:
                layout.check(twin / inst.files, f"the twin's files of instrument {name!r}")
        for f in c.flights:
            for model in c.estimation.models:
                layout.estimate(f.name, model)
            if twin is not None:
                layout.check(twin / f.log, f"the twin's log of flight {f.name!r}")
        for comp in c.comparisons:
            layout.check(layout.tables / f"{comp.name}.csv", f"comparison {comp.name!r}")
            layout.check(layout.figures / f"{comp.name}.svg", f"comparison {comp.name!r}")
            layout.check(layout.parts / f"{comp.name}.json", f"comparison {comp.name!r}")
        if twin is not None and c.identification is not None:
            folder = twin / c.identification.folder
            layout.check(folder, "the twin's identification folder")
    except ConfigError as exc:
        raise exc.with_path(c.path) if c.path is not None else exc from None


def _twin(job: Job) -> tuple[list[str], dict[str, Any]]:
    p = job.params
    result = simulate_campaign(
        p["campaign"],
        p["folder"],
        seed=p["seed"],
        only=p["only"],
        window=p["window"],
        progress=p.get("progress"),
        map_tasks=p.get("map_tasks", serial_tasks),
    )
    files = [str(x) for x in (*result.raw, *result.truth)]
    return files, {"raw": len(result.raw), "truth": len(result.truth), "seed": p["seed"]}


def _twin_job(
    c: Campaign,
    layout: Layout,
    folder: Path,
    seed: int,
    window: Any,
    progress: Any,
    map_tasks: MapTasks,
) -> Job:
    needs_identification = "identified" in c.estimation.models and c.identification is not None
    only = None
    if window is not None and needs_identification:
        only = ["flights", "instruments", "identification"]
    elif not needs_identification:
        only = ["flights", "instruments"]
    # the twin is made again only when its scenario changes (not the comparisons, the
    # estimation or the instruments' reader options); arrays are summarised in the repr, but
    # every value they derive from is in it
    scenarios = day_scenarios(c, seed)
    scenario = repr(scenarios[0][0]) if len(scenarios) == 1 else repr(scenarios)
    config = config_hash("twin", scenario, seed, window, only)
    dummy = Plan(c, folder, True, None, (), {})
    return Job(
        key="twin",
        fn=_twin,
        plan=dummy,
        layout=layout,
        inputs=(),
        config=config,
        params={
            "campaign": c,
            "folder": str(folder),
            "seed": seed,
            "only": only,
            "window": window,
            "progress": progress,
            "map_tasks": map_tasks,
        },
        label=f"simulate {c.name}",
    )


def _models_info(plan: Plan, layout: Layout) -> dict[str, dict[str, str]]:
    c = plan.campaign
    out = {}
    for m in c.estimation.models:
        if m == "published":
            out[m] = {
                "aircraft": c.aircraft.descriptor,
                "what": "the published parameters (aircraft.descriptor)",
            }
        elif m == "identified":
            out[m] = {
                "aircraft": "aircraft/identified.yaml",
                "what": "identified from the campaign's identification flights (windval.uas.sysid)",
            }
        else:
            out[m] = {
                "aircraft": "aircraft/calibrated-for-<day>.yaml",
                "what": "calibrated against "
                + (c.calibration.reference if c.calibration else "?")
                + " on the other days (tilt method)",
            }
    return out


def _calibration_table(records: Iterable[Record]) -> dict[str, Any]:
    rows = []
    for r in records:
        i = r.info
        rows.append(
            [
                i["day"],
                ", ".join(i["fit_flights"]),
                i["curve"],
                round(i["a"], 4),
                round(i["a_se"], 4),
                round(i["b"], 4),
                round(i["b_se"], 4),
                i["n"],
                round(i["rmse"], 3),
                round(i["r"], 3),
                round(i["deg_per_mps"], 3),
            ]
        )
    return {
        "title": "Tilt calibration for each day, fitted on the other days",
        "columns": [
            "estimates_for_day",
            "fitted_on",
            "curve",
            "a",
            "a_se",
            "b_m_s",
            "b_se_m_s",
            "n_windows",
            "fit_rmse_m_s",
            "fit_r",
            "tilt_deg_per_m_s",
        ],
        "rows": rows,
    }


def _season(
    ex: Any,
    plan: Plan,
    layout: Layout,
    parts: list[str],
    manifest: Manifest,
    force: bool,
    progress: Progress | None,
) -> Record:
    """Run the season job (a campaign over several days) and return its record."""
    job = Job(
        key="season",
        fn=season_job,
        plan=plan,
        layout=layout,
        inputs=tuple(parts),
        config=config_hash("season", plan.campaign.outputs.model_dump(mode="json"), SEASON_LAYOUT),
        params={"parts": parts},
        label="season tables and figure",
    )
    return ex.run([job], manifest, force=force, progress=progress)["season"]


def run(
    campaign: Campaign | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    data: str | os.PathLike[str] | None = None,
    window: tuple[str, str] | None = None,
    seed: int = 0,
    scheduler: str | None = None,
    workers: int | None = None,
    client: Any = None,
    processes: bool = True,
    force: bool = False,
    progress: Progress | None = None,
    days: int | None = None,
) -> CampaignRun:
    """Run a campaign: read, identify, estimate, validate, write (module documentation).

    Parameters
    ----------
    campaign : Campaign or path-like
        The campaign, its file, or the name of a shipped one (``kentland-2018``).
    out : path-like, optional
        Output folder (default ``./<campaign name>``).
    data : path-like, optional
        The real-data folder (default: the campaign's ``data:``; when that is absent, the
        twin in ``out/twin/``).
    window : tuple of str, optional
        Local ``("HH:MM", "HH:MM")``: a reduced day (flights overlapping it, the instruments'
        records inside it; the twin simulates only that, plus the identification flights).
    seed : int
        The twin's seed.
    scheduler : str, optional
        Address of a dask.distributed scheduler to run the tasks on.
    workers : int, optional
        Run the tasks on a local dask cluster of this many worker processes.
    client : distributed.Client, optional
        An existing client to run the tasks on (left open).
    processes : bool
        Local cluster workers as processes (default) or threads.
    force : bool
        Make every product again, up to date or not.
    progress : callable, optional
        ``progress(description, done, total)`` after each task, and once with ``done = 0``
        when the inputs are checked and the work begins.
    days : int, optional
        Run over this many consecutive days from the campaign's ``date`` (each flight on each
        day; on the twin, an N-day twin); default the campaign's ``dates:``, else its day.
        Over several days ``summary.json`` gains a ``season`` object
        (:mod:`~windval.campaign.season`).

    Returns
    -------
    CampaignRun

    Raises
    ------
    WindvalError
        Bad campaign input (one error naming file, line and field), missing data.

    Examples
    --------
    >>> import windval.campaign
    >>> result = windval.campaign.run("kentland-2018", "out/")  # doctest: +SKIP
    >>> result.summary  # doctest: +SKIP
    PosixPath('out/summary.json')
    """
    c = campaign if isinstance(campaign, Campaign) else load_campaign(campaign)
    c = expand_days(with_days(c, days))
    if out is None:
        # the default ./<name>: inside the working folder, whatever the name
        try:
            Layout(Path.cwd()).check(c.name, f"the output folder of campaign {c.name!r}")
        except ConfigError as exc:
            raise exc.with_path(c.path) if c.path is not None else exc from None
    root = Path(out if out is not None else c.name).resolve()
    try:
        window_seconds(c, window)  # a wrong window is an error before anything is made
    except ConfigError as exc:
        raise exc.with_path(c.path) if c.path is not None else exc from None
    folder, twin = _data_folder(c, root, data)
    _check_outputs(c, Layout(root), folder if twin else None)
    if not twin and root == folder:
        raise ConfigError(
            "the output folder is the data folder; windval never writes over raw data, "
            "choose another --out",
            path=c.path,
        )
    root.mkdir(parents=True, exist_ok=True)
    layout = Layout(root)
    layout.make()
    if progress is not None:
        progress("started", 0, 0)  # the inputs are checked; the work begins
    manifest = Manifest(root)
    records: dict[str, Record] = {}
    models = list(c.estimation.models)
    with make_executor(scheduler, workers, client=client, processes=processes) as ex:
        if twin:
            twin_progress = None
            if progress is not None:

                def twin_progress(what: str, done: int, total: int) -> None:
                    progress(f"twin: {what}", done, total)

            job = _twin_job(c, layout, folder, seed, window, twin_progress, ex.map)
            # the simulation is one job with its own progress; it runs here, its flights
            # and instruments on the executor (the workers, with --workers)
            from_twin = make_executor().run([job], manifest, force=force)
            records.update(from_twin)
        plan = make_plan(c, folder, twin=twin, window=window)
        ident = identification_jobs(plan, layout) if "identified" in models else []
        stage1 = [instrument_job(plan, layout, name) for name in plan.instruments]
        stage1 += ident
        if "published" in models:
            stage1 += [estimate_job(plan, layout, f, "published") for f in plan.flights]
        stage2: list[Job] = []
        if ident:
            stage2.append(merge_job(plan, layout, ident))
        if "calibrated" in models:
            stage2 += [calibration_job(plan, layout, day) for day in plan.days()]
        stage3 = [
            estimate_job(plan, layout, f, m)
            for m in models
            if m != "published"
            for f in plan.flights
        ]
        ex.total = (
            len(stage1)
            + len(stage2)
            + len(stage3)
            + len(validation_jobs(plan, layout, spans=[]))
            + 1
            + (len(c.days) > 1)
        )
        for stage in (stage1, stage2, stage3):
            records.update(ex.run(stage, manifest, force=force, progress=progress))
        checks = validation_jobs(plan, layout)
        # the flight logs this process read (the SoDARs' flags, the estimates) are not read
        # again: the validation reads products. A season's logs filled the read cache
        # (campaign.reads) for nothing but memory
        clear_reads()
        records.update(ex.run(checks, manifest, force=force, progress=progress))
        parts = [
            str(resolve(o, root))
            for j in checks
            for o in records[j.key].outputs
            if o.endswith(".json")
        ]
        params: dict[str, Any] = {"parts": parts, "models": _models_info(plan, layout)}
        tables: dict[str, Any] = {}
        if ident:
            merged = records["identification"]
            params["identification"] = merged.info
            parts += [str(resolve(o, root)) for o in merged.outputs if o.endswith(".json")]
        if "calibrated" in models:
            cal = [records[j.key] for j in stage2 if j.key.startswith("calibration/")]
            params["calibration"] = [r.info for r in cal]
            tables["calibration"] = _calibration_table(cal)
        if len(c.days) > 1:
            season = _season(ex, plan, layout, parts, manifest, force, progress)
            params["season"] = season.info
            tables.update(season_tables(season.info))
            extra_inputs = [str(resolve(o, root)) for o in season.outputs]
        else:
            extra_inputs = []
        params["tables"] = tables
        shown = [
            os.fspath(layout.figures / f["file"])
            for p in parts
            for f in json.loads(Path(p).read_text(encoding="utf-8"))["figures"]
        ]
        report = Job(
            key="report",
            fn=assemble,
            plan=plan,
            layout=layout,
            inputs=tuple(parts) + tuple(shown) + tuple(extra_inputs),
            config=config_hash("report", {k: v for k, v in params.items() if k != "parts"}),
            params=params,
            label="write tables, report.html, summary.json",
        )
        records.update(ex.run([report], manifest, force=force, progress=progress))
    return CampaignRun(root, plan, records)
