"""A campaign's digital twin: the campaign file turned into a twin scenario, and run.

:func:`simulate_campaign` is what ``windval simulate`` calls; :func:`identification_flights`
gives the identification flights' logs in one call (for system identification).  Raw files
are written where the campaign file looks for them (relative to the output folder instead of
the ``data`` folder), so the same campaign file reads the twin's output; the truth goes to
``truth/`` beside them.

Instrument models take the descriptor's facts (range, gate spacing, averaging) and the
campaign's geometry (position, height, beams); their accuracy is the seed's table read as
"within the stated value" with one sigma half of it: Gill 1 % and 0.5 degree, Remtech
0.2 m/s and 3 degrees, ASC 0.5 m/s (the table's "< 5 m/s" is taken as the typo its
descriptor notes) and 2 degrees.  ``twin:`` under an instrument changes any of its model's
fields.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import fnmatch
import itertools
import os
from collections.abc import Iterable
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from windval.campaign.schema import (
    Campaign,
    InstrumentEntry,
    day_stamp,
    expand_days,
    load_campaign,
    resolve_descriptor,
    with_days,
)
from windval.config.instruments import load_descriptor
from windval.errors import ConfigError
from windval.simulate.twin.airframe import SOLO
from windval.simulate.twin.controller import DEFAULT_GAINS
from windval.simulate.twin.instruments import SodarSetup, SonicSetup
from windval.simulate.twin.missions import (
    HeadingCheck,
    Mission,
    TrimSweep,
    drag_mission,
    hover_mission,
    identification_mission,
    profile_mission,
)
from windval.simulate.twin.run import (
    SELECTIONS,
    MapTasks,
    TwinResult,
    run_twin,
    serial_tasks,
)
from windval.simulate.twin.scenario import (
    FlightTask,
    InstrumentTask,
    Scenario,
    SiteFrame,
    day_seed,
    day_weather,
    task_rng,
)
from windval.simulate.twin.spec import CALM_AIR, parse_clock

__all__ = [
    "scenario_from_campaign",
    "day_scenarios",
    "simulate_campaign",
    "identification_flights",
    "check_selection",
    "check_days_selection",
    "window_seconds",
    "TWIN_KINDS",
    "INSTRUMENT_DEFAULTS",
]

#: Reader format -> the twin's instrument model.
TWIN_KINDS = {"gill_windsonic": "sonic", "asc_sdr": "asc", "remtech_dat": "remtech"}

#: Per model: defaults of the instrument model (see the module documentation).
INSTRUMENT_DEFAULTS: dict[str, dict[str, float]] = {
    "sonic": {"speed_error": 0.005, "direction_error_deg": 0.25},
    "asc": {
        "pulses_per_record": 4,
        "points_per_gate": 1,
        "snr_surface_db": 45.0,
        "absorption_db_per_m": 0.06,
        "snr_threshold_db": -10.0,
        "min_valid_fraction": 0.5,
        "speed_sigma": 0.25,
        "direction_sigma_deg": 1.0,
        "drone_level_db": 62.0,
        "sidelobe_db": -40.0,
    },
    "remtech": {
        "pulses_per_record": 20,
        "points_per_gate": 2,
        "snr_surface_db": 40.0,
        "absorption_db_per_m": 0.10,
        "snr_threshold_db": -3.0,
        "min_valid_fraction": 0.85,
        "speed_sigma": 0.1,
        "direction_sigma_deg": 1.5,
        "drone_level_db": 62.0,
        "sidelobe_db": -40.0,
    },
}


def _file_name(kind: str, name: str, day: object, years: int = 1) -> str:
    """The instrument's daily file name; an ASC day is ``MMDD.sdr`` as the instrument names
    it, ``YYYYMMDD.sdr`` when the campaign's days span more than one year (two years'
    0605.sdr would be one file; the reader dates the records by their own stamps)."""
    if kind == "sonic":
        return f"{name}_{day:%Y%m%d}.txt"  # type: ignore[str-format]
    if kind == "remtech":
        return f"{day:%Y%m%d}.dat"  # type: ignore[str-format]
    if years > 1:
        return f"{day:%Y%m%d}.sdr"  # type: ignore[str-format]
    return f"{day:%m%d}.sdr"  # type: ignore[str-format]


def _output_path(
    campaign: Campaign, name: str, entry: InstrumentEntry, kind: str, day: _dt.date
) -> str:
    assert entry.files is not None
    pattern = PurePosixPath(entry.files)
    folder = PurePosixPath(*[p for p in pattern.parent.parts if not any(c in p for c in "*?[")])
    years = len({d.year for d in campaign.days})
    path = str(folder / _file_name(kind, name, day, years))
    if not fnmatch.fnmatch(path, entry.files):
        raise ConfigError(
            f"instruments.{name}.files: the twin writes {path!r}, which {entry.files!r} does "
            "not match; use a pattern such as "
            f"'{folder}/*{PurePosixPath(path).suffix}'",
            path=campaign.path,
        )
    return path


def _instrument(
    campaign: Campaign,
    name: str,
    entry: InstrumentEntry,
    day: _dt.date | None = None,
    truth: str = "",
) -> InstrumentTask | None:
    if entry.source != "files" or entry.descriptor is None or entry.files is None:
        return None  # a reference inside the flight logs: the twin has no such files
    desc = load_descriptor(resolve_descriptor(campaign, entry.descriptor))
    kind = TWIN_KINDS.get(desc.format)
    if kind is None:
        return None
    period = entry.period or campaign.period
    begin, end = period.seconds()
    spec = desc.specifications
    values: dict[str, object] = dict(INSTRUMENT_DEFAULTS[kind])
    if kind == "sonic":
        values.update(east=entry.position.east, north=entry.position.north, height=entry.height_m)
        if spec.get("averaging_s"):
            values["rate_hz"] = 1.0 / float(spec["averaging_s"])
        values.update(entry.twin)
        setup: SonicSetup | SodarSetup = SonicSetup(**values)  # type: ignore[arg-type]
    else:
        lo, hi = (float(v) for v in spec["range_m"])
        step = float(spec["gate_spacing_m"])
        beams = entry.beams
        assert beams is not None
        values.update(
            kind=kind,
            east=entry.position.east,
            north=entry.position.north,
            azimuths=tuple(beams.azimuths_deg),
            zenith_deg=beams.zenith_deg,
            beam_width_deg=beams.width_deg,
            heights=np.arange(lo, hi + step / 2, step),
            averaging_s=float(spec["averaging_s"]),
        )
        values.update(entry.twin)
        setup = SodarSetup(**values)  # type: ignore[arg-type]
    return InstrumentTask(
        name=name,
        kind=kind,
        setup=setup,
        begin=begin,
        end=end,
        path=_output_path(campaign, name, entry, kind, day or campaign.date),
        descriptor=desc.id,
        height=entry.height_m,
        truth=truth,
    )


def _one_aircraft(flights: list[FlightTask], campaign: Campaign) -> None:
    """Refuse a day whose flights overlap in the air: the campaign has one aircraft.

    The twin flies every flight on its own, so it would fly them as two aircraft, and the
    SoDARs would hear both; the manoeuvres before a measurement (``twin.trim_sweep``,
    ``twin.heading_check``) make every flight take off earlier.
    """
    planned = sorted(
        (f.day, *f.mission.airborne, f.name) for f in flights if f.mission.airborne is not None
    )
    for (day_a, _, land, a), (day_b, up, _, b) in itertools.pairwise(planned):
        if day_a == day_b and up < land:
            raise ConfigError(
                f"flights {a} and {b} overlap in the air on the twin: {b} takes off at "
                f"{_hms(up)}, {land - up:.0f} s before {a} lands at {_hms(land)}, and the "
                "campaign has one aircraft; shorten twin.trim_sweep or twin.heading_check, "
                "or move the flights apart",
                path=campaign.path,
            )


def _after_names(campaign: Campaign) -> None:
    """Refuse a manoeuvre's ``after`` that names a profile (only a hover can fly it after
    its measurement); names of no flight of the campaign are left alone, so that a reduced
    copy of a campaign keeps its twin section."""
    assert campaign.twin is not None
    profiles = {f.name for f in campaign.flights if f.kind != "hover"}
    for key in ("trim_sweep", "heading_check"):
        if wrong := [n for n in getattr(campaign.twin, key).after if n in profiles]:
            raise ConfigError(
                f"twin.{key}.after names {', '.join(wrong)}: only a hover can fly it after its "
                "measurement (a profile flies it before its climb)",
                path=campaign.path,
            )


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600:02d}:{s % 3600 // 60:02d}:{s % 60:02d}"


def scenario_from_campaign(campaign: Campaign, seed: int = 0) -> Scenario:
    """The twin scenario of a campaign (missions, instruments, vehicle, days).

    Parameters
    ----------
    campaign : Campaign
    seed : int
        Seeds the identification pilot's irregularity.

    Returns
    -------
    Scenario
    """
    if campaign.twin is None:
        raise ConfigError(
            "the campaign has no twin: section, so its day cannot be simulated",
            path=campaign.path,
        )
    twin = campaign.twin
    site = SiteFrame(
        latitude=campaign.site.latitude,
        longitude=campaign.site.longitude,
        elevation=campaign.site.elevation_m,
        time_zone=campaign.site.time_zone,
        name=campaign.site.name,
    )
    origin = (campaign.aircraft.take_off.east, campaign.aircraft.take_off.north)
    flights = []
    missions: dict[tuple[Any, ...], Mission] = {}
    ts, hc = twin.trim_sweep, twin.heading_check
    _after_names(campaign)
    for f in campaign.flights:
        start = parse_clock(f.start)
        sweep = (
            TrimSweep(ts.duration_s, ts.turns, ts.settle_s)
            if ts.enabled and f.kind in ts.kinds
            else None
        )
        check = (
            HeadingCheck(
                directions_deg=tuple(hc.directions_deg),
                stick=hc.stick,
                hold_s=hc.hold_s,
                rest_s=hc.rest_s,
                settle_s=hc.settle_s,
            )
            if hc.enabled and f.kind in hc.kinds
            else None
        )
        after = [
            name for name, m in (("trim_sweep", ts), ("heading_check", hc)) if f.name in m.after
        ]
        # one object per distinct mission: a season's days fly the same ones, and a
        # mission's 50-Hz excitation is megabytes (30 days of copies were 0.1 GB)
        if f.kind == "hover":
            assert f.end is not None
            key: tuple[Any, ...] = (start, parse_clock(f.end), f.height_m, sweep, check, *after)
            if key not in missions:
                missions[key] = hover_mission(*key[:5], after=after)
        else:
            assert f.ascent_rate is not None
            key = (start, f.ascent_rate, *f.heights_m, sweep, check)
            if key not in missions:
                missions[key] = profile_mission(
                    start, f.ascent_rate, *f.heights_m, trim_sweep=sweep, heading_check=check
                )
        mission = missions[key]
        flights.append(
            FlightTask(
                f.name, mission, campaign.flight_date(f), f.log, origin, twin.heading_deg, False
            )
        )
    _one_aircraft(flights, campaign)
    ident = campaign.identification
    ident_day = ident.date if ident is not None else campaign.date
    if ident is not None:
        for stem, rate, start in ident.flights():
            rng = task_rng(seed, stem + "/pilot")
            mission = identification_mission(start, rate, rng, angle_max_deg=twin.angle_max_deg)
            path = str(PurePosixPath(ident.folder) / f"{stem}.bin")
            flights.append(
                FlightTask(stem, mission, ident.date, path, origin, twin.heading_deg, True)
            )
        for stem, start in ident.drag_logs():
            mission = drag_mission(
                start, task_rng(seed, stem + "/pilot"), angle_max_deg=twin.angle_max_deg
            )
            path = str(PurePosixPath(ident.folder) / f"{stem}.bin")
            flights.append(
                FlightTask(stem, mission, ident.date, path, origin, twin.heading_deg, True)
            )
    instruments = [
        task
        for name, entry in campaign.instruments.items()
        if (task := _instrument(campaign, name, entry)) is not None
    ]
    gains = dataclasses.replace(DEFAULT_GAINS, angle_max=float(np.radians(twin.angle_max_deg)))
    return Scenario(
        site=site,
        day=campaign.date,
        identification_day=ident_day,
        instruments=instruments,
        flights=flights,
        atmosphere=twin.atmosphere,
        identification_atmosphere=twin.identification_atmosphere or CALM_AIR,
        airframe=SOLO.with_values(**twin.airframe.changes()),
        gains=gains,
        name=campaign.name,
    )


def day_scenarios(campaign: Campaign, seed: int = 0) -> list[tuple[Scenario, int]]:
    """Each day's twin scenario and seed, in order (one pair for a campaign of one day).

    A campaign over several days (``dates:`` or :func:`~windval.campaign.schema.with_days`)
    is expanded (:func:`~windval.campaign.schema.expand_days`); day ``k`` flies that day's
    flights (the identification flights with the first day), its instruments write that
    day's files (the date is in their names) and their truth ``truth/<name>_<YYYYMMDD>.nc``,
    in the weather :func:`~windval.simulate.twin.scenario.day_weather` makes of the schedule,
    seeded by :func:`~windval.simulate.twin.scenario.day_seed`.

    Parameters
    ----------
    campaign : Campaign
    seed : int
        The run's seed.

    Returns
    -------
    list of (Scenario, int)
    """
    c = expand_days(campaign)
    base = scenario_from_campaign(c, seed)
    days = c.days
    if len(days) == 1:
        return [(base, seed)]
    out = []
    for k, day in enumerate(days):
        flights = [
            f
            for f in base.flights
            if (f.identification and k == 0) or (not f.identification and f.day == day)
        ]
        instruments = [
            task
            for name, entry in c.instruments.items()
            if (task := _instrument(c, name, entry, day, f"{name}_{day_stamp(day)}")) is not None
        ]
        scenario = dataclasses.replace(
            base,
            day=day,
            flights=flights,
            instruments=instruments,
            atmosphere=day_weather(base.atmosphere, seed, k),
        )
        out.append((scenario, day_seed(seed, k)))
    return out


def _campaign(campaign: Campaign | str | os.PathLike[str]) -> Campaign:
    return campaign if isinstance(campaign, Campaign) else load_campaign(campaign)


def window_seconds(
    campaign: Campaign, window: tuple[str, str] | None
) -> tuple[float, float] | None:
    """A ``--window`` as seconds after local midnight, checked (the end after the start)."""
    if window is None:
        return None
    try:
        begin, end = parse_clock(window[0]), parse_clock(window[1])
    except ValueError as exc:
        raise ConfigError(f"window: {exc}") from None
    if end <= begin:
        raise ConfigError("window: the end must be after the start")
    return begin, end


def check_selection(scenario: Scenario, only: Iterable[str], campaign: Campaign) -> None:
    """Raise a :class:`ConfigError` for a token of ``only`` that names nothing."""
    known = set(SELECTIONS) | {f.name for f in scenario.flights}
    known |= {i.name for i in scenario.instruments}
    unknown = [o for o in only if o not in known]
    if unknown:
        raise ConfigError(
            f"--only: unknown {', '.join(map(repr, unknown))}; choose from "
            + ", ".join(sorted(known)),
            path=campaign.path,
        )


def check_days_selection(
    scenarios: list[tuple[Scenario, int]], only: Iterable[str], campaign: Campaign
) -> None:
    """:func:`check_selection` against every day's flights and instruments."""
    whole = dataclasses.replace(
        scenarios[0][0],
        flights=[f for s, _ in scenarios for f in s.flights],
        instruments=[i for s, _ in scenarios for i in s.instruments],
    )
    check_selection(whole, only, campaign)


def simulate_campaign(
    campaign: Campaign | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    only: Iterable[str] | None = None,
    window: tuple[str, str] | None = None,
    progress: object = None,
    days: int | None = None,
    map_tasks: MapTasks = serial_tasks,
) -> TwinResult:
    """Simulate a campaign's days (and its identification flights) into ``out``.

    Parameters
    ----------
    campaign : Campaign or path-like
        The campaign, or its file (or the name of a shipped campaign).
    out : path-like
        Output folder: raw files in the campaign's layout, truth in ``truth/``.
    seed : int
        Same seed, same files.
    only : iterable of str, optional
        ``flights``, ``identification``, ``instruments``, or flight and instrument names.
    window : tuple of str, optional
        Local ``("HH:MM", "HH:MM")``: a reduced day (instruments inside it, flights that
        overlap it; no identification flights unless asked for by ``only``).
    progress : callable, optional
        ``progress(description, done, total)``; over several days, per day, the description
        starting with the day.
    days : int, optional
        Simulate this many consecutive days from the campaign's ``date`` (default: its
        ``dates:``, else its one day); see :func:`day_scenarios`.
    map_tasks : callable
        How each day's flights and instruments are run (see
        :func:`~windval.simulate.twin.run.run_twin`): here one after the other, or an
        executor's :meth:`~windval.campaign.executor.Executor.map`.

    Returns
    -------
    TwinResult
        Every day's files.
    """
    c = with_days(_campaign(campaign), days)
    scenarios = day_scenarios(c, seed)
    if only is not None:
        only = list(only)
        check_days_selection(scenarios, only, c)
    span = window_seconds(c, window)
    result = TwinResult()
    for scenario, day_seed_ in scenarios:
        tick = progress
        if progress is not None and len(scenarios) > 1:

            def tick(what: str, done: int, total: int, day: _dt.date = scenario.day) -> None:
                progress(f"{day}: {what}", done, total)  # type: ignore[operator]

        part = run_twin(
            scenario,
            Path(out),
            seed=day_seed_,
            only=only,
            window=span,
            progress=tick,  # type: ignore[arg-type]
            map_tasks=map_tasks,
        )
        result.raw += part.raw
        result.truth += part.truth
    return result


def identification_flights(
    campaign: Campaign | str | os.PathLike[str] = "kentland-2018",
    out: str | os.PathLike[str] = ".",
    *,
    seed: int = 0,
    ascent_rates: Iterable[float] | None = None,
    drag: bool = False,
) -> list[Path]:
    """Simulate the campaign's identification flights and return their logs.

    Parameters
    ----------
    campaign : Campaign or path-like
        Default: the shipped Kentland 2018 campaign.
    out : path-like
        Output folder (the logs go to its identification folder, truth to ``truth/``).
    seed : int
    ascent_rates : iterable of float, optional
        Only the flights of these ascent rates (an empty list: none of the sweep flights).
    drag : bool
        Also the drag flights (``identification.drag_flights``), last.

    Returns
    -------
    list of pathlib.Path
        The ``.bin`` logs, in flight order.

    Examples
    --------
    >>> logs = identification_flights(out=tmp_path, ascent_rates=[0.0])  # doctest: +SKIP
    """
    c = _campaign(campaign)
    if c.identification is None:
        raise ConfigError("the campaign has no identification: section", path=c.path)
    names = [
        stem
        for stem, rate, _ in c.identification.flights()
        if ascent_rates is None or any(abs(rate - r) < 1e-9 for r in ascent_rates)
    ]
    if drag:
        names += [stem for stem, _ in c.identification.drag_logs()]
    result = simulate_campaign(c, out, seed=seed, only=names)
    return [p for p in result.raw if p.suffix == ".bin"]
