"""Every twin flight flies its schedule, whatever the seed draws for the sensors' errors.

The oracle is the campaign file's schedule, read here from the campaign itself (not from the
missions built from it): a hover is airborne at its height from ``start`` to ``end`` and
starts its descent at ``end``; a profile starts its climb at ``start``; an identification
flight is at its height (or starts its first climb) at its first sweep.  Arming is the first
log sample and take-off is 20 s later (docs/twin.md).  The review's finding 4: with seed 0,
hover-1819 took off 6.5 min late, because the pilot waited on the ground until the
*estimated* height (the barometer's error) came within 5 cm of zero; with seeds 0-4, 48 of
150 flights took off more than 1 s late and 5 never did.

The default run flies the beginning of every campaign flight for two seeds (to its scheduled
start + 5 s: the record is the full flight's beginning, value for value); the slow tests add
the identification flights' beginnings and fly every flight whole, for five seeds.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from windval.campaign.schema import load_campaign
from windval.campaign.twin import scenario_from_campaign
from windval.simulate.twin.run import _atmosphere, simulate_flight_task
from windval.simulate.twin.spec import parse_clock

CAMPAIGN = Path(__file__).resolve().parents[3] / "campaigns" / "kentland-2018.yaml"
SEEDS = (0, 3)  # 0: the review's seed; 3: hover-1819, profile-1710 and -1720 never flew
SLOW_SEEDS = (0, 1, 2, 3, 4)
TAKEOFF_S = 20.0  # after arming
STEP = 0.02  # one 50 Hz record
HEIGHT_TOL = 2.0  # the pilot flies the estimated height: baro error + drift + control [m]
IDENT_HEIGHT = 10.0


@dataclass(frozen=True)
class Scheduled:
    """One flight as the campaign file schedules it."""

    name: str
    kind: str  # hover, profile, identification
    start: float  # s after local midnight
    end: float | None  # hovers
    height: float  # hover height, or the bottom of the climb
    top: float | None
    rate: float  # ascent rate (0 for hovers)
    tail: float = 0.0  # a hover's manoeuvres after its end, before the descent [s]


def _tail(c, name: str) -> float:
    """What a hover flies after its end: the sweep and hold, the check's pulses and hold."""
    ts, hc = c.twin.trim_sweep, c.twin.heading_check
    tail = ts.duration_s + ts.settle_s if name in ts.after else 0.0
    one = 2 * 1.0 + hc.hold_s + hc.rest_s  # ramps of 1 s (docs/twin.md)
    return tail + (2 * len(hc.directions_deg) * one + hc.settle_s if name in hc.after else 0.0)


def _schedule() -> list[Scheduled]:
    c = load_campaign(CAMPAIGN)
    out = []
    for f in c.flights:
        if f.kind == "hover":
            start, end = parse_clock(f.start), parse_clock(f.end)
            tail = _tail(c, f.name)
            out.append(Scheduled(f.name, "hover", start, end, f.height_m, None, 0, tail))
        else:
            bottom, top = f.heights_m
            out.append(
                Scheduled(f.name, "profile", parse_clock(f.start), None, bottom, top, f.ascent_rate)
            )
    assert c.identification is not None
    for stem, rate, start in c.identification.flights():
        out.append(
            Scheduled(
                stem, "identification", start, None, IDENT_HEIGHT, 120.0 if rate else None, rate
            )
        )
    return out


SCHEDULE = _schedule()


@functools.lru_cache(maxsize=2)
def _day(seed: int):
    scenario = scenario_from_campaign(load_campaign(CAMPAIGN), seed)
    return seed, scenario


@functools.lru_cache(maxsize=4)
def _air(seed: int, identification: bool):
    return _atmosphere(_day(seed)[1], identification, seed)


@pytest.fixture(params=SEEDS, ids=lambda s: f"seed{s}")
def day(request):
    return _day(request.param)


@pytest.fixture(params=SLOW_SEEDS, ids=lambda s: f"seed{s}")
def every_day(request):
    return _day(request.param)


def _fly(day, sched: Scheduled, until: float | None):
    seed, scenario = day
    (task,) = [f for f in scenario.flights if f.name == sched.name]
    duration = None if until is None else until - task.mission.start
    record, _, _ = simulate_flight_task(
        task, scenario, _air(seed, task.identification), seed, duration
    )
    return record


def _leg_start(record, leg: int) -> float:
    """Time [s after local midnight] the pilot's leg index first reaches ``leg``."""
    i = np.flatnonzero(record["leg"] >= leg)
    return float(record.time[i[0]]) if i.size else np.inf


def _airborne(record, begin: float, end: float) -> bool:
    sel = (record.time >= begin) & (record.time <= end)
    return bool(sel.any() and np.all(record["landed"][sel] < 0.5) and np.all(record["armed"][sel]))


def _height_ok(record, begin: float, end: float, height: float) -> bool:
    sel = (record.time >= begin) & (record.time <= end)
    return bool(np.all(np.abs(record.height[sel] - height) < HEIGHT_TOL))


def _beginning_faults(record, s: Scheduled) -> list[str]:
    """What is wrong with a flight's take-off and the start of its scheduled window."""
    faults = []
    armed = record.time[0]
    if abs(_leg_start(record, 1) - (armed + TAKEOFF_S)) > STEP:
        faults.append(f"take-off at {_leg_start(record, 1) - armed:.1f} s after arming")
    if not _airborne(record, armed + TAKEOFF_S + 1.0, s.start + 5.0):
        faults.append("on the ground between take-off and its scheduled start")
    if not _height_ok(record, s.start, s.start + (5.0 if s.rate == 0 else 0.0), s.height):
        faults.append(f"not at {s.height} m at its scheduled start")
    if s.rate > 0:
        if abs(_leg_start(record, 2) - s.start) > STEP:
            faults.append(f"climb starts {_leg_start(record, 2) - s.start:+.2f} s off schedule")
        at = np.interp([s.start, s.start + 5.0], record.time, record.height)
        if not 0.6 * s.rate * 5.0 < at[1] - at[0] < 1.2 * s.rate * 5.0:
            faults.append(f"climbs {at[1] - at[0]:.1f} m in the first 5 s at {s.rate} m/s")
    return faults


def _beginnings(day, flights: list[Scheduled]) -> dict[str, list[str]]:
    faults = {}
    for s in flights:
        record = _fly(day, s, s.start + 5.0)
        if found := _beginning_faults(record, s):
            faults[s.name] = found
    return faults


def test_every_campaign_flight_takes_off_on_time_and_is_at_its_height_at_its_start(day):
    faults = _beginnings(day, [s for s in SCHEDULE if s.kind != "identification"])
    assert not faults, f"seed {day[0]}: {faults}"


@pytest.mark.slow
def test_every_identification_flight_takes_off_on_time(every_day):
    faults = _beginnings(every_day, [s for s in SCHEDULE if s.kind == "identification"])
    assert not faults, f"seed {every_day[0]}: {faults}"


def test_a_short_flight_is_the_beginning_of_the_full_flight():
    (s,) = [s for s in SCHEDULE if s.name == "profile-1836"]
    full = _fly(_day(SEEDS[0]), s, None)
    short = _fly(_day(SEEDS[0]), s, s.start + 5.0)
    assert short.data.shape[0] < full.data.shape[0]
    np.testing.assert_array_equal(short.data, full.data[: short.data.shape[0]])


@pytest.mark.slow
def test_every_whole_flight_covers_its_scheduled_window(every_day):
    day = every_day
    faults: dict[str, list[str]] = {}
    for s in SCHEDULE:
        record = _fly(day, s, None)
        found = _beginning_faults(record, s)
        if s.kind == "hover":
            assert s.end is not None
            if not (
                _airborne(record, s.start, s.end) and _height_ok(record, s.start, s.end, s.height)
            ):
                found.append(f"not hovering at {s.height} m over [start, end]")
            if abs(_leg_start(record, 2) - s.end - s.tail) > STEP:
                late = _leg_start(record, 2) - s.end - s.tail
                found.append(f"descent starts {late:+.2f} s off end + {s.tail:g} s")
        elif s.top is not None:
            climb = (s.top - s.height) / s.rate
            top = np.interp(s.start + climb + 5.0, record.time, record.height)
            if top < s.top - HEIGHT_TOL:
                found.append(f"at {top:.1f} m, not the top, 5 s after the scheduled climb")
        # every leg of the mission begins within 2 s of the previous leg's end (later only
        # when the climb before it took longer than planned); landed and disarmed at the end
        (task,) = [f for f in day[1].flights if f.name == s.name]
        for k, leg in enumerate(task.mission.legs[:-1], start=1):
            late = _leg_start(record, k) - (task.mission.start + leg.until)
            if not -STEP <= late < 2.0:
                found.append(f"leg {k} begins {late:+.2f} s off its mission time")
        if record["armed"][-1] > 0.5 or record["landed"][-1] < 0.5:
            found.append("not landed and disarmed at the end of the log")
        if found:
            faults[s.name] = found
    assert not faults, f"seed {day[0]}: {faults}"
