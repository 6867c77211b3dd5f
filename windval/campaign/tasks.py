"""The campaign runner's tasks: one product each, independent, runnable on dask workers.

A :class:`Job` names its product, the function that makes it, its input files and its
configuration hash; :func:`execute` skips it when the manifest's record is up to date
(:mod:`~windval.campaign.products`) and otherwise runs it. Every task reads files and writes
files (through :func:`windval.io.netcdf.to_netcdf` and the atomic writers) and returns a
small :class:`~windval.campaign.products.Record`, so a task pickles cheaply to a worker and
back. Tasks that depend on others' products run in a later stage of the runner.

Tasks here: an instrument's dataset (opened lazily with :func:`windval.open_mfdataset`, so a
season of files is read a file at a time as it is written; QC'd against the drone), a
flight's wind estimate
with one aircraft model, the calibration of the aircraft against a reference on the other
days. System identification is in :mod:`~windval.campaign.identification`.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval._version import __version__
from windval.api import open_dataset, open_mfdataset, open_reference
from windval.campaign.plan import FlightPlan, InstrumentPlan, Plan
from windval.campaign.products import Record, config_hash, relative, stamps, up_to_date
from windval.campaign.reads import open_once
from windval.config.aircraft import load_aircraft, save_aircraft
from windval.config.yamlfile import find_descriptor
from windval.errors import ConfigError, DataError, WindvalError
from windval.io.combine import concat_along_time, file_labels
from windval.io.netcdf import to_netcdf
from windval.uas.calibration import calibrate
from windval.uas.inflight import NOTE_ATTRS, flight_corrections
from windval.uas.wind import estimate_wind
from windval.validation.interference import (
    SodarGeometry,
    beam_volume_test,
    flag_noise_jumps,
    noise_snr_jumps,
)

__all__ = [
    "Layout",
    "Job",
    "execute",
    "estimate_job",
    "instrument_job",
    "calibration_job",
    "model_aircraft",
    "read_reference",
]


@dataclass(frozen=True)
class Layout:
    """Where a run writes (relative to its output folder ``root``).

    Every path built from a name of the campaign file (an instrument's dataset, a flight's
    estimate) is checked by :meth:`check` to resolve inside ``root``; the schema's safe-name
    rule (:func:`windval.campaign.schema.safe_name`) already refuses such names, this is the
    second line of defence (a campaign built in memory skips the schema's file checks).
    """

    root: Path

    def check(self, path: str | os.PathLike[str], what: str = "an output") -> Path:
        """``path`` if it is inside the output folder, else a :class:`ConfigError`.

        Parameters
        ----------
        path : path-like
        what : str
            What the path is, for the message.

        Returns
        -------
        pathlib.Path

        Raises
        ------
        ConfigError
            The path, lexically or with its links resolved, is outside ``root``.
        """
        root = Path(os.path.abspath(self.root))
        real_root = root.resolve()
        full = Path(os.path.abspath(path))
        if not (full.is_relative_to(root) and full.resolve().is_relative_to(real_root)):
            raise ConfigError(
                f"{what} would be written at {os.fspath(path)!r}, outside the output folder "
                f"{os.fspath(self.root)!r}; windval writes only inside it (use safe names: "
                "letters, digits, '.', '_' and '-')"
            )
        return Path(path)

    @property
    def netcdf(self) -> Path:
        return self.root / "netcdf"

    @property
    def tables(self) -> Path:
        return self.root / "tables"

    @property
    def figures(self) -> Path:
        return self.root / "figures"

    @property
    def aircraft(self) -> Path:
        return self.root / "aircraft"

    @property
    def parts(self) -> Path:
        """Per-task results of the validation (JSON), read by the report."""
        return self.root / ".parts"

    def instrument(self, name: str) -> Path:
        return self.check(self.netcdf / f"{name}.nc", f"instrument {name!r}")

    def interference(self, name: str) -> Path:
        return self.check(self.netcdf / f"{name}.interference.nc", f"instrument {name!r}")

    def estimate(self, flight: str, model: str) -> Path:
        path = self.netcdf / "estimates" / f"{flight}.{model}.nc"
        return self.check(path, f"the estimate of flight {flight!r}")

    def identification(self) -> Path:
        return self.root / "identification"

    def make(self) -> None:
        for p in (self.netcdf / "estimates", self.tables, self.figures, self.aircraft, self.parts):
            p.mkdir(parents=True, exist_ok=True)


@dataclass(frozen=True)
class Job:
    """One task of a run.

    Attributes
    ----------
    key : str
        The product's name in the manifest.
    fn : callable
        ``fn(job) -> (outputs, info)``: makes the product, returns the files written and
        small facts (JSON values) for the report.
    plan : Plan
    layout : Layout
    inputs : tuple of str
        Input files (their content decides whether the product is up to date).
    config : str
        Configuration hash.
    params : dict
        The task's arguments.
    label : str
        For progress bars.
    """

    key: str
    fn: Callable[[Job], tuple[list[str], dict[str, Any]]]
    plan: Plan
    layout: Layout
    inputs: tuple[str, ...]
    config: str
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""


def execute(job: Job, previous: Record | None = None, force: bool = False) -> Record:
    """Run a job unless its product is up to date; return its record.

    A :class:`~windval.errors.WindvalError` of the task comes back with the product's key in
    its message, so a failure in a worker says which product it was.
    """
    root = job.layout.root
    inputs = stamps(job.inputs, previous, root, job.plan.campaign.folder)
    if not force and up_to_date(previous, job.config, inputs, root):
        assert previous is not None
        return Record(**{**previous.__dict__, "inputs": inputs, "status": "up to date"})
    started = time.perf_counter()
    try:
        outputs, info = job.fn(job)
        for output in outputs:
            job.layout.check(output, "a product")
    except WindvalError as exc:
        exc.message = f"{job.key}: {exc.message}"
        exc.args = (exc.format(),)
        raise
    return Record(
        key=job.key,
        config=job.config,
        inputs=inputs,
        outputs=[relative(o, root) for o in outputs],
        info=info,
        seconds=round(time.perf_counter() - started, 3),
    )


def _descriptor_file(name_or_path: str) -> str:
    return os.fspath(find_descriptor(name_or_path))


# --------------------------------------------------------------------------- instruments


def read_reference(logs: Sequence[str], readers: Sequence[dict[str, Any]]) -> xr.Dataset:
    """The reference anemometer's columns of flight logs as one wind dataset.

    Tabular logs whose authors time-matched a reference (``reference.wind_speed`` and
    ``reference.wind_from_direction``; docs/uas-logs.md) carry the reference on its own
    time axis; each log's is read and the logs are joined along time.

    Parameters
    ----------
    logs : sequence of str
    readers : sequence of dict
        Each log's reader options.

    Returns
    -------
    xarray.Dataset
        ``wind_speed``, ``wind_from_direction``, ``eastward_wind``, ``northward_wind`` on
        ``time``, a CF time series.
    """
    parts = []
    for log, options in zip(logs, readers, strict=True):
        ds = open_reference(log, source="log", **options)
        for name in ("wind_from_direction", "eastward_wind", "northward_wind"):
            if name not in ds:  # a reference without direction: the series stay aligned
                ds[name] = ("time", np.full(ds.sizes["time"], np.nan), contract.cf_attrs(name))
        parts.append(ds)
    out = parts[0] if len(parts) == 1 else concat_along_time(parts)
    return out


#: Where the averaging period lies relative to the stamp, in periods: (start, end) offsets.
_STAMPS = {"start": (0.0, 1.0), "end": (-1.0, 0.0), "centre": (-0.5, 0.5)}


def stamp_bounds(ds: xr.Dataset, stamp: str, averaging_s: float | None) -> xr.Dataset:
    """Give records ``time_bounds`` from what their stamp marks (``start``, ``end``, ``centre``).

    A dataset that has bounds, an ``unknown`` stamp or no known averaging period is
    returned as it is.

    Examples
    --------
    >>> t = np.array(["2018-06-05T13:05"], "datetime64[ns]")
    >>> ds = xr.Dataset(coords={"time": ("time", t)})
    >>> b = stamp_bounds(ds, "end", 300.0)["time_bounds"].values[0]
    >>> [str(x)[11:19] for x in b]
    ['13:00:00', '13:05:00']
    """
    if stamp not in _STAMPS or not averaging_s or "time_bounds" in ds:
        return ds
    a, b = _STAMPS[stamp]
    t = ds["time"].values.astype("datetime64[ns]")
    step = np.timedelta64(int(round(averaging_s * 1e9)), "ns")
    bounds = np.stack([t + a * step, t + b * step], axis=1).astype("datetime64[ns]")
    out = ds.assign(time_bounds=(("time", "nv"), bounds))
    out["time"].attrs = {
        **ds["time"].attrs,
        "bounds": "time_bounds",
        "comment": f"the {stamp} of each record's {averaging_s:g}-s averaging period "
        "(campaign file); time_bounds holds the period",
    }
    return out


def _window(ds: xr.Dataset, plan: Plan) -> xr.Dataset:
    spans = plan.windows or ((plan.window,) if plan.window is not None else ())
    if not spans or "time" not in ds.dims:
        return ds
    t = ds["time"].values
    inside = np.zeros(t.shape, bool)
    for a, b in spans:
        inside |= (t >= a) & (t <= b)
    return ds.isel(time=np.flatnonzero(inside))


def _flights_of(plan: Plan) -> tuple[list[xr.Dataset], list[tuple[np.datetime64, np.datetime64]]]:
    """Every flight's track (latitude, longitude, height) and span, read from its log."""
    tracks, spans = [], []
    for f in plan.flights:
        state = open_once(f.log, **f.reader)
        spans.append(flight_span(state))
        keep = [n for n in ("latitude", "longitude", "height") if n in state.variables]
        if len(keep) == 3:
            tracks.append(state[keep].reset_coords())
    return tracks, spans


def _geometry(inst: InstrumentPlan, ds: xr.Dataset, plan: Plan) -> SodarGeometry:
    assert inst.beams is not None
    azimuths, zenith, half_width = inst.beams
    q = plan.campaign.interference
    top = float(ds["height"].max()) if "height" in ds.coords else 500.0
    return SodarGeometry(
        latitude=inst.latitude,
        longitude=inst.longitude,
        beam_azimuth=[*azimuths, 0.0],
        beam_zenith=[zenith, zenith, 0.0],
        beam_width=2.0 * q.half_widths * half_width,
        antenna_height=inst.height_m,
        max_range=top / float(np.cos(np.radians(zenith))),
        margin=q.margin_m,
    )


def _instrument(job: Job) -> tuple[list[str], dict[str, Any]]:
    # The records are read lazily and computed when written. Computed in this thread (dask's
    # synchronous scheduler inside the task), the computations' missing-data arithmetic (NaN
    # blocks: empty means, NaN divisions, whose results are NaN by design) stays quiet here
    # as it is on eager data; on dask's threads each warning was printed to the user.
    import dask

    with (
        dask.config.set(scheduler="synchronous"),
        np.errstate(invalid="ignore", divide="ignore"),
        warnings.catch_warnings(),
    ):
        warnings.filterwarnings("ignore", r"(All-NaN slice|Mean of empty slice)", RuntimeWarning)
        return _instrument_records(job)


def _instrument_records(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, name = job.plan, job.params["name"]
    inst = plan.instruments[name]
    if inst.source == "flight_logs":
        ds = read_reference([f.log for f in plan.flights], [f.reader for f in plan.flights])
    else:
        options = dict(inst.reader)
        if inst.descriptor is not None:
            options.setdefault("descriptor", inst.descriptor)
        # lazily: a file is parsed when its records are computed, as they are written
        ds = open_mfdataset(list(inst.files), **options)
    ds = stamp_bounds(_window(ds, plan), inst.stamp, inst.averaging_s)
    if ds.sizes.get("time", 0) == 0:
        raise DataError(f"instrument {name} has no record in the run's span", inst.files[0])
    ds.attrs["campaign"] = plan.campaign.name
    ds.attrs["campaign_instrument"] = name
    if inst.kind != "sodar" and inst.height_m > 0:
        ds.attrs["measurement_height_agl_m"] = inst.height_m  # the campaign's tower height
    info: dict[str, Any] = {"records": int(ds.sizes["time"]), "files": len(inst.files)}
    outputs = []
    if inst.kind == "sodar" and inst.beams is not None:
        tracks, spans = _flights_of(plan)
        if tracks:
            ds = beam_volume_test(ds, tracks, _geometry(inst, ds, plan))
            info["drone_in_beam_volume"] = int((ds["drone_in_beam_volume_count"] > 0).sum())
        if spans and plan.campaign.interference.noise_jumps:
            try:
                jumps = noise_snr_jumps(ds, spans)
            except DataError as exc:
                info["noise_jumps"] = exc.message
            else:
                ds = flag_noise_jumps(ds, spans)
                for var in jumps.data_vars.values():
                    # statistics over time: the indicator's "time: mean" no longer applies
                    if "time" not in var.dims:
                        var.attrs.pop("cell_methods", None)
                jumps.attrs.update(
                    contract.global_attrs(
                        title=f"SNR and noise during and outside flights: {name}",
                        source=str(ds.attrs.get("source", "unknown")),
                        raw_files=file_labels(inst.files),
                        history="windval.validation.interference.noise_snr_jumps "
                        "(windval campaign)",
                    )
                )
                jumps.attrs["campaign"] = plan.campaign.name
                outputs.append(str(to_netcdf(jumps, job.layout.interference(name))))
                info["noise_jump_indicators"] = [
                    str(v)[: -len("_interference")]
                    for v in jumps.data_vars
                    if str(v).endswith("_interference") and bool(jumps[v].any())
                ]
    outputs.insert(0, str(to_netcdf(ds, job.layout.instrument(name))))
    return outputs, info


def flight_span(state: xr.Dataset) -> tuple[np.datetime64, np.datetime64]:
    """A flight's span from its UAS state: first to last armed sample (else the whole log)."""
    t = state["time"].values
    if "armed" in state:
        armed = np.flatnonzero(state["armed"].values > 0.5)
        if armed.size:
            return t[armed[0]], t[armed[-1]]
    return t[0], t[-1]


def instrument_job(plan: Plan, layout: Layout, name: str) -> Job:
    """The job that reads an instrument and flags its records against the drone."""
    inst = plan.instruments[name]
    entry = plan.campaign.instruments[name]
    inputs = list(inst.files)
    if inst.kind == "sodar":
        inputs += [f.log for f in plan.flights]
    if inst.descriptor is not None:
        inputs.append(_descriptor_file(inst.descriptor))
    config = _hash(
        "instrument",
        entry.model_dump(mode="json"),
        plan.campaign.interference.model_dump(mode="json"),
        _window_key(plan),
        [f.name for f in plan.flights],
        [(f.reader) for f in plan.flights],
    )
    return Job(
        key=f"instrument/{name}",
        fn=_instrument,
        plan=plan,
        layout=layout,
        inputs=tuple(dict.fromkeys(inputs)),
        config=config,
        params={"name": name},
        label=f"read {name}",
    )


# --------------------------------------------------------------------------- estimates


def model_aircraft(plan: Plan, layout: Layout, model: str, flight: FlightPlan) -> str:
    """The aircraft descriptor (path or name) of a model for a flight."""
    if model == "published":
        return plan.campaign.aircraft.descriptor
    if model == "identified":
        return os.fspath(layout.aircraft / "identified.yaml")
    if model == "calibrated":
        return os.fspath(layout.aircraft / f"calibrated-for-{flight.day.isoformat()}.yaml")
    raise ValueError(model)


def climb_span(state: xr.Dataset, flight: FlightPlan) -> tuple[np.datetime64, np.datetime64, str]:
    """The profile's climb: the segments climbing near the planned rate (``state.segments``).

    Returns ``(start, end, how)``; without such a segment, the campaign's planned climb.
    """
    rate = flight.ascent_rate or 0.0
    if "segment_kind" in state and state.sizes.get("segment", 0):
        kinds = state["segment_kind"].values.astype(str)
        rates = state["segment_mean_ascent_rate"].values
        mean_h = state["segment_mean_height"].values
        bottom, top = flight.heights_m
        ok = (
            (kinds == "climb")
            & (np.abs(rates - rate) <= 0.5 * rate)
            & (mean_h > bottom)
            & (mean_h < top)
        )
        idx = np.flatnonzero(ok)
        if idx.size:
            start = state["segment_start"].values[idx[0]]
            end = state["segment_end"].values[idx[-1]]
            return start, end, "climb segments of the log"
    return flight.start, flight.end, "the campaign's planned climb (no climb segment found)"


def _estimate(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan = job.plan
    flight = plan.flight(job.params["flight"])
    model = job.params["model"]
    est_cfg = plan.campaign.estimation
    method = "tilt" if model == "calibrated" else est_cfg.method
    aircraft = load_aircraft(job.params["aircraft"])
    state = open_once(flight.log, rate_hz=est_cfg.rate_hz, **flight.reader)
    aircraft, notes = flight_corrections(
        state,
        aircraft,
        method,
        trim=est_cfg.trim == "flight",
        heading=est_cfg.heading == "flight",
    )
    ds = estimate_wind(state, aircraft, method, smooth=est_cfg.smooth)  # type: ignore[arg-type]
    ds.attrs.update({NOTE_ATTRS[k]: note for k, note in notes.items()})
    start, end = flight_span(state)
    ds.attrs.update(
        campaign=plan.campaign.name,
        campaign_flight=flight.name,
        campaign_model=model,
        flight_kind=flight.kind,
        flight_start=_iso(start),
        flight_end=_iso(end),
    )
    info: dict[str, Any] = {"aircraft": aircraft.name, "method": method}
    info.update(notes)
    if flight.kind == "profile":
        start, end, how = climb_span(state, flight)
        ds.attrs["climb_start"] = _iso(start)
        ds.attrs["climb_end"] = _iso(end)
        ds.attrs["climb_from"] = how
        info["climb"] = [_iso(start), _iso(end), how]
    speed = ds["wind_speed"].values
    info["samples"] = int(np.isfinite(speed).sum())
    info["median_speed"] = float(np.nanmedian(speed)) if info["samples"] else None
    path = to_netcdf(ds, job.layout.estimate(flight.name, model))
    return [str(path)], info


def _iso(t: Any) -> str:
    return str(np.datetime_as_string(np.datetime64(t, "ms"), unit="ms")) + "Z"


def estimate_job(plan: Plan, layout: Layout, flight: FlightPlan, model: str) -> Job:
    """The job that estimates one flight's wind with one model."""
    aircraft = model_aircraft(plan, layout, model, flight)
    inputs = [flight.log]
    inputs.append(aircraft if model != "published" else _descriptor_file(aircraft))
    entry = next(f for f in plan.campaign.flights if f.name == flight.name)
    config = _hash(
        "estimate",
        entry.model_dump(mode="json"),
        plan.campaign.estimation.model_dump(mode="json"),
        model,
        aircraft if model == "published" else "",
    )
    return Job(
        key=f"estimate/{flight.name}/{model}",
        fn=_estimate,
        plan=plan,
        layout=layout,
        inputs=tuple(inputs),
        config=config,
        params={"flight": flight.name, "model": model, "aircraft": aircraft},
        label=f"estimate {flight.name} ({model})",
    )


# --------------------------------------------------------------------------- calibration


def _calibrate(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan = job.plan
    cal = plan.campaign.calibration
    assert cal is not None
    fit = [plan.flight(n) for n in job.params["fit"]]
    states = [open_once(f.log, rate_hz=1.0, **f.reader) for f in fit]
    state = states[0] if len(states) == 1 else concat_along_time(states)
    reference = open_dataset(job.layout.instrument(cal.reference))
    base = load_aircraft(plan.campaign.aircraft.descriptor)
    day = job.params["day"]
    new, report = calibrate(
        state,
        reference,
        base,
        curve=cal.curve,
        average_s=cal.average_s,
        name=f"{base.name}-calibrated-for-{day}",
    )
    path = Path(job.params["output"])
    save_aircraft(new, path)
    t = report["tilt"]
    info = {
        "day": day,
        "fit_flights": [f.name for f in fit],
        "curve": t.curve,
        "a": t.a,
        "a_se": t.a_se,
        "b": t.b,
        "b_se": t.b_se,
        "rmse": t.rmse,
        "r": t.r,
        "n": t.n,
        "average_s": t.average_s,
        "deg_per_mps": t.degrees_per_ms,
    }
    return [str(path)], info


def calibration_job(plan: Plan, layout: Layout, day: Any) -> Job:
    """The job that calibrates the aircraft on every day but ``day``."""
    cal = plan.campaign.calibration
    assert cal is not None
    fit = [f for f in plan.flights if f.day != day]
    if not fit:
        raise DataError(
            f"no flight on another day than {day} to calibrate on (a reduced day keeps one)"
        )
    output = layout.aircraft / f"calibrated-for-{day.isoformat()}.yaml"
    inputs = [f.log for f in fit] + [
        os.fspath(layout.instrument(cal.reference)),
        _descriptor_file(plan.campaign.aircraft.descriptor),
    ]
    config = _hash("calibration", cal.model_dump(mode="json"), [f.name for f in fit])
    return Job(
        key=f"calibration/{day.isoformat()}",
        fn=_calibrate,
        plan=plan,
        layout=layout,
        inputs=tuple(inputs),
        config=config,
        params={"day": day.isoformat(), "fit": [f.name for f in fit], "output": str(output)},
        label=f"calibrate for {day.isoformat()}",
    )


# --------------------------------------------------------------------------- helpers


def _window_key(plan: Plan) -> list[str] | None:
    if plan.window is None:
        return None
    return [str(plan.window[0]), str(plan.window[1])]


def _hash(*parts: Any) -> str:
    return config_hash(__version__, *parts)
