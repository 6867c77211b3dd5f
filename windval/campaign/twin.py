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
import fnmatch
import os
from collections.abc import Iterable
from pathlib import Path, PurePosixPath

import numpy as np

from windval.campaign.schema import Campaign, InstrumentEntry, load_campaign, resolve_descriptor
from windval.config.instruments import load_descriptor
from windval.errors import ConfigError
from windval.simulate.twin.airframe import SOLO
from windval.simulate.twin.controller import DEFAULT_GAINS
from windval.simulate.twin.instruments import SodarSetup, SonicSetup
from windval.simulate.twin.missions import (
    TrimSweep,
    hover_mission,
    identification_mission,
    profile_mission,
)
from windval.simulate.twin.run import SELECTIONS, TwinResult, run_twin
from windval.simulate.twin.scenario import (
    FlightTask,
    InstrumentTask,
    Scenario,
    SiteFrame,
    task_rng,
)
from windval.simulate.twin.spec import CALM_AIR, parse_clock

__all__ = [
    "scenario_from_campaign",
    "simulate_campaign",
    "identification_flights",
    "check_selection",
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


def _file_name(kind: str, name: str, day: object) -> str:
    if kind == "sonic":
        return f"{name}_{day:%Y%m%d}.txt"  # type: ignore[str-format]
    if kind == "remtech":
        return f"{day:%Y%m%d}.dat"  # type: ignore[str-format]
    return f"{day:%m%d}.sdr"  # type: ignore[str-format]


def _output_path(campaign: Campaign, name: str, entry: InstrumentEntry, kind: str) -> str:
    assert entry.files is not None
    pattern = PurePosixPath(entry.files)
    folder = PurePosixPath(*[p for p in pattern.parent.parts if not any(c in p for c in "*?[")])
    path = str(folder / _file_name(kind, name, campaign.date))
    if not fnmatch.fnmatch(path, entry.files):
        raise ConfigError(
            f"instruments.{name}.files: the twin writes {path!r}, which {entry.files!r} does "
            "not match; use a pattern such as "
            f"'{folder}/*{PurePosixPath(path).suffix}'",
            path=campaign.path,
        )
    return path


def _instrument(campaign: Campaign, name: str, entry: InstrumentEntry) -> InstrumentTask | None:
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
        path=_output_path(campaign, name, entry, kind),
        descriptor=desc.id,
        height=entry.height_m,
    )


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
    ts = twin.trim_sweep
    for f in campaign.flights:
        start = parse_clock(f.start)
        sweep = (
            TrimSweep(ts.duration_s, ts.turns, ts.settle_s)
            if ts.enabled and f.kind in ts.kinds
            else None
        )
        if f.kind == "hover":
            assert f.end is not None
            mission = hover_mission(start, parse_clock(f.end), f.height_m, sweep)
        else:
            assert f.ascent_rate is not None
            mission = profile_mission(start, f.ascent_rate, *f.heights_m, trim_sweep=sweep)
        flights.append(
            FlightTask(
                f.name, mission, campaign.flight_date(f), f.log, origin, twin.heading_deg, False
            )
        )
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


def simulate_campaign(
    campaign: Campaign | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    only: Iterable[str] | None = None,
    window: tuple[str, str] | None = None,
    progress: object = None,
) -> TwinResult:
    """Simulate a campaign's day (and its identification flights) into ``out``.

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
        ``progress(description, done, total)``.

    Returns
    -------
    TwinResult
    """
    c = _campaign(campaign)
    scenario = scenario_from_campaign(c, seed)
    if only is not None:
        only = list(only)
        check_selection(scenario, only, c)
    return run_twin(
        scenario,
        Path(out),
        seed=seed,
        only=only,
        window=window_seconds(c, window),
        progress=progress,  # type: ignore[arg-type]
    )


def identification_flights(
    campaign: Campaign | str | os.PathLike[str] = "kentland-2018",
    out: str | os.PathLike[str] = ".",
    *,
    seed: int = 0,
    ascent_rates: Iterable[float] | None = None,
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
        Only the flights of these ascent rates.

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
    result = simulate_campaign(c, out, seed=seed, only=names)
    return [p for p in result.raw if p.suffix == ".bin"]
