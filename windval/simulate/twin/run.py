"""Run a twin scenario: fly every flight, run every instrument, write raw files and truth.

:func:`run_twin` is deterministic for a seed: each task draws from its own generator, a
function of the seed and the task's name (:func:`~.scenario.task_rng`), and each day's
atmosphere is seeded by the seed alone over the span of the whole scenario, so a subset
(``only``) gives byte-identical raw files for what it simulates (the truth files differ only
in the time stamp of their ``history``).  A ``window`` (a reduced day) samples the same
atmosphere, but its instruments draw their noise for fewer records.

Raw files go where the scenario's tasks say (relative to the output folder: the layout the
campaign file reads); the truth goes to ``truth/``: ``truth/<flight log stem>.nc`` and
``truth/<instrument name>.nc``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval.contract import wind_speed_direction
from windval.io.netcdf import to_netcdf
from windval.io.writers.asc_sdr import write_asc_sdr
from windval.io.writers.gill_windsonic import write_gill_windsonic
from windval.io.writers.remtech_dat import RemtechBlock, write_remtech_dat
from windval.simulate.flight_log import local_to_geodetic, write_messages
from windval.simulate.twin.atmosphere import Atmosphere
from windval.simulate.twin.flight import FlightRecord, fly
from windval.simulate.twin.instruments import (
    DroneTrack,
    SodarRun,
    SodarSetup,
    SonicSetup,
    simulate_sodar,
    simulate_sonic,
)
from windval.simulate.twin.scenario import FlightTask, InstrumentTask, Scenario, task_rng
from windval.simulate.twin.sensors import BOARD, FIRMWARE, build_log, navigation_errors
from windval.simulate.twin.truth import flight_truth, sodar_truth, sonic_truth

__all__ = ["run_twin", "TwinResult", "simulate_flight_task", "serial_tasks", "SELECTIONS"]

#: Tokens of ``only`` besides task names.
SELECTIONS = ("flights", "identification", "instruments")

Progress = Callable[[str, int, int], None]

#: ``map_tasks(fn, common, each)``: see :func:`run_twin`.
MapTasks = Callable[[Callable[..., Any], Sequence[Any], Sequence[Sequence[Any]]], Iterable[Any]]


@dataclass
class TwinResult:
    """What :func:`run_twin` wrote.

    Attributes
    ----------
    raw : list of pathlib.Path
        Raw files (logs, instrument files).
    truth : list of pathlib.Path
        Truth files.
    records : dict
        Flight name -> its 50 Hz :class:`~.flight.FlightRecord` (for tests and notebooks).
    """

    raw: list[Path] = field(default_factory=list)
    truth: list[Path] = field(default_factory=list)
    records: dict[str, FlightRecord] = field(default_factory=dict)


def _selected(task_name: str, group: str, only: set[str] | None) -> bool:
    return only is None or group in only or task_name in only


def _atmosphere(scenario: Scenario, identification: bool, seed: int) -> Atmosphere:
    begin, end = scenario.span(identification)
    spec = scenario.identification_atmosphere if identification else scenario.atmosphere
    return Atmosphere(spec, begin, end, seed=seed + (7919 if identification else 0))


def simulate_flight_task(
    task: FlightTask,
    scenario: Scenario,
    atm: Atmosphere,
    seed: int,
    duration: float | None = None,
) -> tuple[FlightRecord, np.ndarray, np.ndarray]:
    """Fly one task: its record, the navigation errors and the gyro bias it was flown with.

    Parameters
    ----------
    task : FlightTask
    scenario : Scenario
    atm : Atmosphere
    seed : int
        The run's seed.
    duration : float, optional
        Fly only the first ``duration`` seconds of the mission.  The errors and noise are
        drawn for the whole mission, so the record is the beginning of the full flight's,
        value for value (the flight is causal).
    """
    rng = task_rng(seed, task.name)
    m = task.mission
    n50 = int(round(m.duration * 50)) + 2
    nav = navigation_errors(n50, rng, scenario.sensors)
    gyro_bias = np.radians(scenario.sensors.gyro_bias_dps) * rng.standard_normal(3)
    record = fly(
        m.legs,
        airframe=scenario.airframe,
        gains=scenario.gains,
        atmosphere=atm,
        start=m.start,
        duration=m.duration if duration is None else min(float(duration), m.duration),
        origin=task.origin,
        heading=math.radians(task.heading_deg),
        excitation=m.excitation,
        navigation_error=nav,
        gyro_bias=gyro_bias,
        gyro_noise=scenario.sensors.gyro_noise,
        seed=int(rng.integers(0, 2**31 - 1)),
    )
    return record, nav, gyro_bias


def _write_flight(
    task: FlightTask,
    scenario: Scenario,
    atm: Atmosphere,
    record: FlightRecord,
    nav: np.ndarray,
    gyro_bias: np.ndarray,
    out: Path,
    seed: int,
) -> tuple[Path, Path]:
    rng = task_rng(seed, task.name + "/log")
    utc0 = scenario.site.utc(task.day, record.start)
    bundle = build_log(
        record,
        nav,
        utc_start=utc0,
        site=scenario.site.geodetic,
        airframe=scenario.airframe,
        gains=scenario.gains,
        spec=scenario.sensors,
        rng=rng,
        gyro_bias=gyro_bias,
    )
    path = out / task.path
    path.parent.mkdir(parents=True, exist_ok=True)
    write_messages(
        path,
        bundle.messages,
        firmware=FIRMWARE,
        board=BOARD,
        params=bundle.params,
        first_us=bundle.first_us,
        events=bundle.events,
        modes=bundle.modes,
    )
    height = np.interp(bundle.sample_time, record.time, record.height)
    mean = atm.mean_wind(height, bundle.sample_time)
    truth = flight_truth(
        record,
        bundle.sample_time,
        scenario.site.utc(task.day, bundle.sample_time),
        mean,
        lambda north, east: local_to_geodetic(north, east, scenario.site.geodetic),
        log_name=path.name,
        campaign=scenario.name,
        mission=task.mission.kind,
        ascent_rate=task.mission.ascent_rate,
    )
    return path, _write_truth(truth, out, Path(task.path).stem)


def _write_truth(ds: xr.Dataset, out: Path, stem: str) -> Path:
    """Write a truth dataset as ``truth/<stem>.nc``."""
    path = out / "truth" / f"{stem}.nc"
    path.parent.mkdir(parents=True, exist_ok=True)
    return to_netcdf(ds, path)


def _track(record: FlightRecord) -> DroneTrack:
    east0, north0 = record.origin
    step = 10  # 5 Hz is plenty for the geometry
    return DroneTrack(
        time=record.time[::step],
        east=east0 + record["pe"][::step],
        north=north0 + record["pn"][::step],
        up=record.height[::step],
        armed=(record["armed"][::step] > 0.5) & (record["landed"][::step] < 0.5),
    )


# --------------------------------------------------------------------------- instruments


def _run_sonic(
    task: InstrumentTask, scenario: Scenario, atm: Atmosphere, out: Path, seed: int
) -> tuple[Path, Path]:
    assert isinstance(task.setup, SonicSetup)
    rng = task_rng(seed, task.name)
    run = simulate_sonic(task.setup, atm, task.begin, task.end, rng)
    utc = scenario.site.utc(scenario.day, run.time)
    host = scenario.site.utc(scenario.day, run.time + run.host_delay)
    path = out / task.path
    path.parent.mkdir(parents=True, exist_ok=True)
    write_gill_windsonic(path, host, run.direction, run.speed, run.status, keep=run.keep)
    truth = sonic_truth(
        run,
        utc,
        name=task.name,
        raw_file=path.name,
        height=task.setup.height,
        campaign=scenario.name,
        station=_station(task, scenario),
    )
    return path, _write_truth(truth, out, task.truth_stem)


def _station(task: InstrumentTask, scenario: Scenario) -> tuple[float, float]:
    """Latitude and longitude of an instrument [deg]."""
    lat, lon = local_to_geodetic(task.setup.north, task.setup.east, scenario.site.geodetic)
    return float(lat), float(lon)


def _record_ends(task: InstrumentTask) -> np.ndarray:
    assert isinstance(task.setup, SodarSetup)
    ave = task.setup.averaging_s
    first = math.ceil((task.begin + ave) / ave) * ave
    return np.arange(first, task.end + 1e-6, ave)


def _local_stamps(scenario: Scenario, seconds: np.ndarray) -> np.ndarray:
    midnight = np.datetime64(scenario.day.isoformat(), "s")
    return midnight + np.round(seconds).astype(np.int64).astype("timedelta64[s]")


def _asc_rows(run: SodarRun, setup: SodarSetup, noise_gates: int) -> dict[str, np.ndarray]:
    n = run.east.shape[0]
    pad = np.full((n, noise_gates), np.nan)

    def gates(values: np.ndarray) -> np.ndarray:
        return np.concatenate([values, pad], axis=1)

    rows: dict[str, np.ndarray] = {}
    for b in range(3):
        power = run.signal[:, b] + 60.0
        rows[f"P {b + 1}"] = np.concatenate(
            [np.round(power), np.repeat(np.round(run.noise[:, b : b + 1] + 60.0), noise_gates, 1)],
            1,
        )
    for b in range(3):
        rows[f"R {b + 1}"] = gates(
            np.round(run.signal[:, b] + 60.0 - 0.03 * setup.heights[None, :])
        )
    for b in range(3):
        rows[f"VR{b + 1}"] = gates(-run.radial_raw[:, b])
    for b in range(3):
        rows[f"VC{b + 1}"] = gates(-run.radial_clean[:, b])
    rows["VVU"], rows["VVV"], rows["VVW"] = (
        gates(a) for a in (run.east_raw, run.north_raw, run.up_raw)
    )
    rows["VCU"], rows["VCV"], rows["VCW"] = (gates(a) for a in (run.east, run.north, run.up))
    sp_raw, dir_raw = wind_speed_direction(run.north_raw, run.east_raw)
    sp, dr = wind_speed_direction(run.north, run.east)
    rows["V  "], rows["D  "] = gates(sp_raw), gates(np.mod(np.round(dir_raw), 360.0))
    rows["VCL"], rows["DCL"] = gates(sp), gates(np.mod(np.round(dr), 360.0))
    for b in range(3):
        snr = np.round(run.snr[:, b])
        rows[f"SN{b + 1}"] = np.concatenate(
            [snr, np.repeat(np.round(run.snr[:, b, -1:] - 3.0), noise_gates, 1)], 1
        )
    for b in range(3):
        ok = np.isfinite(run.radial_clean[:, b])
        code = np.where(ok, np.where(run.valid_fraction[:, b] > 0.9, "0", "04000"), "04024")
        rows[f"ER{b + 1}"] = np.concatenate([code, np.full((n, noise_gates), "")], 1)
    return rows


def _run_asc(
    task: InstrumentTask, scenario: Scenario, atm: Atmosphere, run: SodarRun, out: Path
) -> Path:
    setup = task.setup
    assert isinstance(setup, SodarSetup)
    step = float(np.diff(setup.heights).mean())
    noi = float(setup.heights[-1] + 2 * step)
    noise_heights = np.array([noi + step, noi + 3 * step])
    heights = np.concatenate([setup.heights, noise_heights])
    az1, az2 = setup.azimuths
    z = setup.zenith_deg
    header = {
        "AVE": [setup.averaging_s],
        "MIN": [float(setup.heights[0])],
        "MAX": [float(setup.heights[-1])],
        "NOI": [noi],
        "STP": [step],
        "VOL": [4095] * 6,
        "XMT": [2200, 2853],
        "MIX": [2196] * 5 + [2842],
        "SMP": [344.5, 689.1],
        "AZI": [az1, az2, 0, (az1 + 180) % 360, (az2 + 180) % 360],
        "ZEN": [z, z, 0, z, z],
        "FEC": [50],
        "DST": [6],
        "ACL": [10],
        "RCL": [25],
        "SCL": [setup.snr_threshold_db],
        "ICL": [6],
        "ECL": [0],
        "NCL": [0],
    }
    offset = scenario.site.utc_offset_hours(scenario.day)
    path = out / task.path
    path.parent.mkdir(parents=True, exist_ok=True)
    write_asc_sdr(
        path,
        list(_local_stamps(scenario, run.end)),
        offset,
        header,
        heights,
        _asc_rows(run, setup, 2),
    )
    return path


def _run_remtech(task: InstrumentTask, scenario: Scenario, run: SodarRun, out: Path) -> Path:
    setup = task.setup
    assert isinstance(setup, SodarSetup)
    order = np.argsort(setup.heights)[::-1]  # top-down
    station = _station(task, scenario)
    stamps = _local_stamps(scenario, run.end)
    sinz = math.sin(math.radians(setup.zenith_deg))
    blocks = []
    for i, t in enumerate(stamps):
        sp, dr = wind_speed_direction(run.north[i], run.east[i])
        gone = ~np.isfinite(sp)
        body = {
            "ALT": setup.heights[order],
            "CT": np.round(10.0 ** (run.signal[i].mean(0)[order] / 20.0)),
            "SPEED": 100.0 * sp[order],
            "DIR": np.mod(np.round(dr[order]), 360.0),
            "W": np.where(gone, np.nan, 100.0 * run.up[i])[order],
            "SW": np.where(gone, np.nan, 100.0 * run.sigma_radial[i, 2])[order],
            "SU": np.where(gone, np.nan, 100.0 * run.sigma_radial[i, 0] / sinz)[order],
            "SV": np.where(gone, np.nan, 100.0 * run.sigma_radial[i, 1] / sinz)[order],
            "ETAM": np.where(gone, np.nan, 0.0)[order],
        }
        pulses = setup.averaging_s / 3.0
        header = {
            **{f"VAL{b + 1}": pulses * run.valid_fraction[i, b].mean() for b in range(3)},
            **{f"SPU{b + 1}": 100.0 * (1.0 - run.valid_fraction[i, b].mean()) for b in range(3)},
            **{f"NOIS{b + 1}": 4000.0 * 10.0 ** (run.noise[i, b] / 20.0) for b in range(3)},
            **{f"SNR{b + 1}": 100.0 + run.snr[i, b].mean() for b in range(3)},
            "NOIS4": 18,
            "FEMAX": 503,
            "SOFTW": 9065,
            "FE11": 8,
            "FE12": 8,
            "FE21": 8,
            "FE22": 8,
            "CHECK": 40,
            "JAM": 11100,
        }
        gps = (*station, 0.0, 0.0, 0.0, 31.0, 943.0, 28.0, 55.0)  # the SoDAR's own GPS
        blocks.append(RemtechBlock(t, i + 1, header, body, gps))
    path = out / task.path
    path.parent.mkdir(parents=True, exist_ok=True)
    write_remtech_dat(path, blocks)
    return path


def _run_sodar(
    task: InstrumentTask,
    scenario: Scenario,
    atm: Atmosphere,
    drones: list[DroneTrack],
    out: Path,
    seed: int,
) -> tuple[Path, Path]:
    setup = task.setup
    assert isinstance(setup, SodarSetup)
    rng = task_rng(seed, task.name)
    ends = _record_ends(task)
    run = simulate_sodar(setup, atm, ends, rng, drones)
    if task.kind == "asc":
        path = _run_asc(task, scenario, atm, run, out)
    else:
        path = _run_remtech(task, scenario, run, out)
    truth = sodar_truth(
        run,
        scenario.site.utc(scenario.day, ends),
        setup.averaging_s,
        setup.heights,
        name=task.name,
        raw_file=path.name,
        campaign=scenario.name,
        station=_station(task, scenario),
    )
    return path, _write_truth(truth, out, task.truth_stem)


# --------------------------------------------------------------------------- the run


def serial_tasks(
    fn: Callable[..., Any], common: Sequence[Any], each: Iterable[Sequence[Any]]
) -> Iterator[Any]:
    """``fn(*common, *args)`` for each ``args`` of ``each``, one after the other, in order.

    The default ``map_tasks`` of :func:`run_twin`; a parallel one (the campaign's
    ``--workers``: :meth:`windval.campaign.executor.Executor.map`) has the same signature
    and yields the results in the same order.
    """
    for args in each:
        yield fn(*common, *args)


def _flight_task(
    scenario: Scenario,
    atm: Atmosphere | None,
    atm_id: Atmosphere | None,
    out: Path,
    seed: int,
    keep_record: bool,
    task: FlightTask,
    write: bool,
) -> tuple[DroneTrack | None, tuple[Path, Path] | None, FlightRecord | None]:
    """Fly one task; write its log and truth when ``write``.

    Returns the drone's track for the SoDARs (campaign flights only), the log and truth
    written (or None) and the 50 Hz record when ``keep_record``.
    """
    air = atm_id if task.identification else atm
    assert air is not None
    record, nav, bias = simulate_flight_task(task, scenario, air, seed)
    track = None if task.identification else _track(record)
    files = _write_flight(task, scenario, air, record, nav, bias, out, seed) if write else None
    return track, files, record if keep_record else None


def _instrument_task(
    scenario: Scenario,
    atm: Atmosphere | None,
    drones: list[DroneTrack],
    out: Path,
    seed: int,
    task: InstrumentTask,
) -> tuple[Path, Path]:
    """Run one instrument (a SoDAR hears the drones' tracks); its raw file and truth."""
    assert atm is not None
    if task.kind == "sonic":
        return _run_sonic(task, scenario, atm, out, seed)
    return _run_sodar(task, scenario, atm, drones, out, seed)


def _twin_task(
    scenario: Scenario,
    atm: Atmosphere | None,
    atm_id: Atmosphere | None,
    drones: Sequence[DroneTrack],
    out: Path,
    seed: int,
    keep_record: bool,
    task: FlightTask | InstrumentTask,
    write: bool,
) -> tuple[DroneTrack | None, tuple[Path, Path] | None, FlightRecord | None]:
    """A flight (:func:`_flight_task`) or an instrument (:func:`_instrument_task`, which hears
    ``drones``), with the flight's return shape: (track, files, record)."""
    if isinstance(task, InstrumentTask):
        return None, _instrument_task(scenario, atm, list(drones), out, seed, task), None
    return _flight_task(scenario, atm, atm_id, out, seed, keep_record, task, write)


def run_twin(
    scenario: Scenario,
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    only: Iterable[str] | None = None,
    window: tuple[float, float] | None = None,
    progress: Progress | None = None,
    keep_records: bool = False,
    map_tasks: MapTasks = serial_tasks,
) -> TwinResult:
    """Simulate and write a scenario.

    Parameters
    ----------
    scenario : Scenario
    out : path-like
        Output folder (created); raw files in the scenario's layout, truth in ``truth/``.
    seed : int
        The run's seed: same seed, same files.
    only : iterable of str, optional
        Simulate only these: ``flights`` (the campaign day's), ``identification``,
        ``instruments``, or task names (a flight's log stem or an instrument's name).
        The SoDARs always hear every campaign flight, simulated or not.
    window : tuple of float, optional
        ``(begin, end)`` [s after local midnight of the campaign day]: instruments record only
        inside it and only flights that start inside it are flown (a reduced day).
    progress : callable, optional
        ``progress(description, done, total)`` after each task.
    keep_records : bool
        Keep the flights' 50 Hz records in the result.
    map_tasks : callable
        ``map_tasks(fn, common, each)`` yields ``fn(*common, *args)`` for each ``args`` of
        ``each``, in order: how the flights (then the instruments) are run. The default,
        :func:`serial_tasks`, runs them here one after the other; the campaign passes its
        executor's :meth:`~windval.campaign.executor.Executor.map` to run them on its
        workers. Whatever runs them, the files are the same.

    Returns
    -------
    TwinResult
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    wanted = None if only is None else set(only)
    result = TwinResult()

    def inside(task: FlightTask) -> bool:
        if window is None or task.identification:
            return True
        return (
            window[0] <= task.mission.start + task.mission.duration
            and task.mission.start <= window[1]
        )

    campaign_flights = [f for f in scenario.flights if not f.identification and inside(f)]
    ident_flights = [f for f in scenario.flights if f.identification]
    if window is not None:
        ident_flights = [
            f
            for f in ident_flights
            if wanted is not None and ("identification" in wanted or f.name in wanted)
        ]
    instruments = []
    for task in scenario.instruments:
        if window is not None:
            begin, end = max(task.begin, window[0]), min(task.end, window[1])
            if end <= begin:
                continue
            task = InstrumentTask(
                task.name,
                task.kind,
                task.setup,
                begin,
                end,
                task.path,
                task.descriptor,
                task.height,
                task.truth,
            )
        instruments.append(task)
    fly_names = {f.name for f in campaign_flights if _selected(f.name, "flights", wanted)}
    ident_names = {f.name for f in ident_flights if _selected(f.name, "identification", wanted)}
    inst_names = {i.name for i in instruments if _selected(i.name, "instruments", wanted)}
    sodars = any(i.kind != "sonic" for i in instruments if i.name in inst_names)
    # the SoDARs hear every campaign flight: fly them even when their logs are not wanted
    to_fly = [f for f in campaign_flights if f.name in fly_names or sodars]
    total = len(to_fly) + len(ident_names) + len(inst_names)
    done = 0
    if progress is not None and total:
        progress("started", 0, total)  # the scenario is checked; the work begins

    def tick(what: str) -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(what, done, total)

    atm = _atmosphere(scenario, False, seed) if (to_fly or inst_names) else None
    # every flight and instrument has its own generator, so they are independent tasks of
    # ``map_tasks`` in any order. The SoDARs hear the campaign flights, so they come after
    # those; the sonic and the identification flights hear nothing and fill the gaps: the
    # first batch is the campaign flights and the sonics, the second the SoDARs (the longest
    # tasks, submitted first) with the identification flights.
    wanted = [task for task in instruments if task.name in inst_names]
    first = [(task, task.name in fly_names) for task in to_fly]
    first += [(task, True) for task in wanted if task.kind == "sonic"]
    second = [(task, True) for task in wanted if task.kind != "sonic"]
    if ident_names:
        second += [(task, True) for task in ident_flights if task.name in ident_names]
    atm_id = _atmosphere(scenario, True, seed) if ident_names else None
    drones: list[DroneTrack] = []
    for batch in (first, second):
        common = (scenario, atm, atm_id, tuple(drones), out, seed, keep_records)
        for (task, _), (track, files, record) in zip(
            batch, map_tasks(_twin_task, common, batch), strict=True
        ):
            if track is not None:
                drones.append(track)
            if record is not None:
                result.records[task.name] = record
            if files is not None:
                result.raw.append(files[0])
                result.truth.append(files[1])
            if isinstance(task, InstrumentTask):
                tick(f"instrument {task.name}")
            elif task.identification:
                tick(f"identification flight {task.name}")
            else:
                tick(f"flight {task.name}")
    return result
