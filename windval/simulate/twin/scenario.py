"""What the twin simulates: the site, its instruments and flights, as plain data.

A :class:`Scenario` is built from a campaign file by :mod:`windval.campaign` (or by hand);
:func:`windval.simulate.twin.run.run_twin` runs it.  Times are seconds after local midnight
of the day a task belongs to; :class:`SiteFrame` converts them to UTC.
"""

from __future__ import annotations

import datetime as _dt
import zlib
from dataclasses import dataclass, field
from zoneinfo import ZoneInfo

import numpy as np

from windval.simulate.twin.airframe import SOLO, Airframe
from windval.simulate.twin.controller import DEFAULT_GAINS, Gains
from windval.simulate.twin.instruments import SodarSetup, SonicSetup
from windval.simulate.twin.missions import Mission
from windval.simulate.twin.sensors import SensorSpec
from windval.simulate.twin.spec import CALM_AIR, AtmosphereSpec

__all__ = [
    "SiteFrame",
    "InstrumentTask",
    "FlightTask",
    "Scenario",
    "task_rng",
    "day_seed",
    "day_weather",
    "DAY_SPEED_SIGMA",
    "DAY_DIRECTION_SIGMA_DEG",
]

#: Spread of one day's weather about the campaign file's schedule (days after the first):
#: the log of the 10-m speed factor, and the direction change [degree].
DAY_SPEED_SIGMA = 0.3
DAY_DIRECTION_SIGMA_DEG = 25.0


@dataclass(frozen=True)
class SiteFrame:
    """The campaign's place and clock.

    Attributes
    ----------
    latitude, longitude : float
        Of the campaign origin [deg].
    elevation : float
        Ground elevation [m above mean sea level].
    time_zone : str
        IANA zone of the local clock (e.g. ``America/New_York``).
    name : str
    """

    latitude: float
    longitude: float
    elevation: float
    time_zone: str
    name: str = ""

    @property
    def geodetic(self) -> tuple[float, float, float]:
        """(latitude, longitude, elevation) of the origin."""
        return (self.latitude, self.longitude, self.elevation)

    def midnight_utc(self, day: _dt.date) -> np.datetime64:
        """UTC instant of local midnight starting ``day``."""
        local = _dt.datetime(day.year, day.month, day.day, tzinfo=ZoneInfo(self.time_zone))
        utc = local.astimezone(_dt.UTC).replace(tzinfo=None)
        return np.datetime64(utc, "us")

    def utc(self, day: _dt.date, seconds: np.ndarray | float) -> np.ndarray:
        """UTC (datetime64[ns]) of local clock ``seconds`` after midnight of ``day``."""
        us = np.round(np.asarray(seconds, float) * 1e6).astype(np.int64)
        return (self.midnight_utc(day) + us.astype("timedelta64[us]")).astype("datetime64[ns]")

    def utc_offset_hours(self, day: _dt.date, seconds: float = 12 * 3600.0) -> float:
        """Local = UTC + offset [h] at ``seconds`` after local midnight of ``day``."""
        t = _dt.datetime(day.year, day.month, day.day, tzinfo=ZoneInfo(self.time_zone))
        t = t + _dt.timedelta(seconds=seconds)
        offset = t.utcoffset()
        return 0.0 if offset is None else offset.total_seconds() / 3600.0


@dataclass(frozen=True)
class InstrumentTask:
    """One ground instrument to simulate and write.

    Attributes
    ----------
    name : str
        The campaign's name of the instrument (also the truth file's stem).
    kind : {"sonic", "asc", "remtech"}
    setup : SonicSetup or SodarSetup
    begin, end : float
        Period of the record [s after local midnight of the campaign day].
    path : str
        Output file, relative to the output folder.
    descriptor : str
        Instrument descriptor id (for the file's metadata and the truth).
    height : float
        Antenna or sensor height above ground [m].
    truth : str
        Stem of the truth file when it is not the name (a day of several: ``sonic_20180606``).
    """

    name: str
    kind: str
    setup: SonicSetup | SodarSetup
    begin: float
    end: float
    path: str
    descriptor: str = ""
    height: float = 0.0
    truth: str = ""

    @property
    def truth_stem(self) -> str:
        """Stem of the truth file (``truth/<stem>.nc``): ``truth``, else the name."""
        return self.truth or self.name


@dataclass(frozen=True)
class FlightTask:
    """One flight to simulate and log.

    Attributes
    ----------
    name : str
        Log stem (``hover-1805``): the truth file is ``truth/<name>.nc``.
    mission : Mission
    day : datetime.date
        Local date of the flight.
    path : str
        Log file, relative to the output folder.
    origin : tuple of float
        Take-off point [m east, m north of the campaign origin].
    heading_deg : float
        Heading the pilot keeps [degree from true north].
    identification : bool
        An identification flight (flown in the identification day's atmosphere).
    """

    name: str
    mission: Mission
    day: _dt.date
    path: str
    origin: tuple[float, float] = (0.0, 0.0)
    heading_deg: float = 300.0
    identification: bool = False


@dataclass
class Scenario:
    """The whole twin: site, days, instruments, flights, vehicle, atmosphere.

    Attributes
    ----------
    site : SiteFrame
    day : datetime.date
        The campaign day.
    identification_day : datetime.date
    instruments : list of InstrumentTask
    flights : list of FlightTask
        Campaign-day and identification flights.
    atmosphere : AtmosphereSpec
        The campaign day.
    identification_atmosphere : AtmosphereSpec
    airframe : Airframe
    gains : Gains
    sensors : SensorSpec
    name : str
        The campaign's name (for file metadata).
    """

    site: SiteFrame
    day: _dt.date
    identification_day: _dt.date
    instruments: list[InstrumentTask]
    flights: list[FlightTask]
    atmosphere: AtmosphereSpec
    identification_atmosphere: AtmosphereSpec = CALM_AIR
    airframe: Airframe = SOLO
    gains: Gains = DEFAULT_GAINS
    sensors: SensorSpec = field(default_factory=SensorSpec)
    name: str = "twin"

    def span(self, identification: bool) -> tuple[float, float]:
        """Time span [s after local midnight] one day's atmosphere must cover."""
        begins, ends = [], []
        for f in self.flights:
            if f.identification == identification:
                begins.append(f.mission.start)
                ends.append(f.mission.start + f.mission.duration)
        if not identification:
            for i in self.instruments:
                begins.append(i.begin - getattr(i.setup, "averaging_s", 0.0))
                ends.append(i.end)
        if not begins:
            return (12 * 3600.0, 12 * 3600.0 + 60.0)
        return (min(begins) - 120.0, max(ends) + 120.0)


def task_rng(seed: int, name: str) -> np.random.Generator:
    """The random generator of one task: a function of the run's seed and the task's name.

    So a task draws the same numbers whatever else is simulated (``--only`` subsets give
    identical files).
    """
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(name.encode("utf-8"))])


def day_seed(seed: int, index: int) -> int:
    """The seed of day ``index`` (0 the campaign's first day) of a run seeded ``seed``.

    Day 0 keeps the run's seed, so the first day of a run over several days is the one-day
    twin; the others are independent streams of :class:`numpy.random.SeedSequence`, a
    function of the seed and the day's place alone (day 3 is the same in a 5- and a 30-day
    run).

    Examples
    --------
    >>> day_seed(7, 0)
    7
    >>> day_seed(7, 1) == day_seed(7, 1) != day_seed(7, 2)
    True
    """
    if index == 0:
        return int(seed)
    state = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(index)]).generate_state(1)
    return int(state[0] & 0x7FFFFFFF)


def day_weather(spec: AtmosphereSpec, seed: int, index: int) -> AtmosphereSpec:
    """The atmosphere of day ``index``: the schedule with that day's speed and direction.

    Day 0 is the schedule as written.  Another day scales every scheduled 10-m speed by one
    factor ``exp(DAY_SPEED_SIGMA * z1)`` (capped at 30 m/s) and turns every direction by
    ``DAY_DIRECTION_SIGMA_DEG * z2`` degrees, ``z1, z2`` standard normal draws of the day's
    generator (:func:`day_seed`); stability and variability stay as scheduled.  The
    turbulence and mesoscale phases differ anyway, the atmosphere being seeded by
    :func:`day_seed`.
    """
    if index == 0:
        return spec
    z = np.random.default_rng([day_seed(seed, index), 4051]).standard_normal(2)
    factor = float(np.exp(DAY_SPEED_SIGMA * z[0]))
    turn = float(DAY_DIRECTION_SIGMA_DEG * z[1])
    schedule = [
        e.model_copy(
            update={
                "speed_10m": min(e.speed_10m * factor, 30.0),
                "direction_10m": float(np.mod(e.direction_10m + turn, 360.0)),
            }
        )
        for e in spec.schedule
    ]
    return spec.model_copy(update={"schedule": schedule})
