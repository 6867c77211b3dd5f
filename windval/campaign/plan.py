"""What a campaign run works on: the flights and instruments taking part, with UTC times.

A :class:`Plan` is the campaign file read against one data folder (the real data or the
twin's) and an optional reduced day (``window``): every flight with its log path and its
UTC span from the campaign's local times, every instrument with its files, the comparison
heights. It is a plain, picklable value, so tasks on dask workers receive it whole.
"""

from __future__ import annotations

import datetime as _dt
import glob
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from windval.campaign.schema import Campaign, FlightEntry, InstrumentEntry, resolve_descriptor
from windval.config.instruments import load_descriptor
from windval.errors import ConfigError, DataError
from windval.simulate.flight_log import local_to_geodetic
from windval.simulate.twin.scenario import SiteFrame
from windval.simulate.twin.spec import parse_clock

__all__ = ["FlightPlan", "InstrumentPlan", "Plan", "make_plan", "site_frame"]


def site_frame(campaign: Campaign) -> SiteFrame:
    """The campaign's site as the twin's :class:`SiteFrame` (local clock -> UTC)."""
    s = campaign.site
    return SiteFrame(
        latitude=s.latitude,
        longitude=s.longitude,
        elevation=s.elevation_m,
        time_zone=s.time_zone,
        name=s.name,
    )


@dataclass(frozen=True)
class FlightPlan:
    """One flight of the run.

    Attributes
    ----------
    name, kind : str
    log : str
        Absolute path of its log.
    day : datetime.date
    start, end : numpy.datetime64
        UTC span from the campaign entry: a hover's start and end; a profile's planned climb
        (``start`` to ``start + (top - bottom) / ascent_rate``).
    height_m : float
        Hover height [m].
    ascent_rate : float or None
    heights_m : tuple of float
        Profile bottom and top [m].
    reader : dict
        Options of the log's reader.
    """

    name: str
    kind: str
    log: str
    day: _dt.date
    start: np.datetime64
    end: np.datetime64
    height_m: float
    ascent_rate: float | None
    heights_m: tuple[float, float]
    reader: dict = field(default_factory=dict)


@dataclass(frozen=True)
class InstrumentPlan:
    """One ground instrument of the run.

    Attributes
    ----------
    name : str
    kind : str
        Descriptor kind (``sodar``, ``sonic_anemometer``).
    source : str
        ``files`` or ``flight_logs``.
    files : tuple of str
        Its raw files (absolute, sorted); for ``flight_logs`` the flights' logs.
    descriptor : str or None
        Descriptor name or path.
    reader : dict
        Reader options.
    height_m : float
    latitude, longitude : float
        Its position [degrees].
    beams : tuple or None
        ``(azimuths, zenith, half width)`` of the tilted beams [degree].
    stamp : str
        What a record's stamp marks (``unknown``, ``start``, ``end``, ``centre``).
    averaging_s : float or None
        A record's averaging period [s].
    """

    name: str
    kind: str
    source: str
    files: tuple[str, ...]
    descriptor: str | None
    reader: dict
    height_m: float
    latitude: float
    longitude: float
    beams: tuple[tuple[float, float], float, float] | None = None
    stamp: str = "unknown"
    averaging_s: float | None = None


@dataclass(frozen=True)
class Plan:
    """A campaign read against a data folder (see the module documentation).

    Attributes
    ----------
    campaign : Campaign
    data : pathlib.Path
        The data folder.
    twin : bool
        Whether the data are the twin's (truth in ``data/truth``).
    window : tuple of numpy.datetime64 or None
        UTC span of a reduced day (the first day's).
    flights : tuple of FlightPlan
    instruments : dict of InstrumentPlan
    windows : tuple of tuple of numpy.datetime64
        The reduced day's UTC span on each of the campaign's days (empty: no window).
    """

    campaign: Campaign
    data: Path
    twin: bool
    window: tuple[np.datetime64, np.datetime64] | None
    flights: tuple[FlightPlan, ...]
    instruments: dict[str, InstrumentPlan]
    windows: tuple[tuple[np.datetime64, np.datetime64], ...] = ()

    @property
    def truth(self) -> Path:
        """The twin's truth folder."""
        return self.data / "truth"

    def flight(self, name: str) -> FlightPlan:
        """The flight of that name (KeyError if it is not part of the run)."""
        for f in self.flights:
            if f.name == name:
                return f
        raise KeyError(name)

    def days(self) -> list[_dt.date]:
        """The days with flights, in order."""
        return sorted({f.day for f in self.flights})


def local_time(campaign: Campaign, day: _dt.date, clock: str | float) -> np.datetime64:
    """UTC of a local clock time (``HH:MM`` or seconds after midnight) on ``day``."""
    seconds = parse_clock(clock) if isinstance(clock, str) else float(clock)
    return np.datetime64(site_frame(campaign).utc(day, seconds), "ns")


def inside_data(campaign: Campaign, data: Path, path: str | os.PathLike[str], what: str) -> str:
    """``path`` (absolute) if it is inside the data folder, else a :class:`ConfigError`.

    The rule of docs/campaigns.md: every data path of a campaign file is relative to the data
    folder and stays inside it (the schema refuses absolute paths and ``..``; this checks the
    path actually built, as the files are found).

    Parameters
    ----------
    campaign : Campaign
    data : pathlib.Path
        The data folder (absolute).
    path : path-like
        The path built from the campaign file.
    what : str
        What it is, for the message.

    Returns
    -------
    str
        The normalised absolute path.
    """
    full = os.path.normpath(os.path.join(data, path))
    if not Path(full).is_relative_to(os.path.normpath(data)):
        raise ConfigError(
            f"{what} {os.fspath(path)!r} is outside the data folder {os.fspath(data)!r}; data "
            "paths are relative to the data folder and stay inside it",
            path=campaign.path,
        )
    return full


def _flight_plan(campaign: Campaign, f: FlightEntry, data: Path) -> FlightPlan:
    day = campaign.flight_date(f)
    start = local_time(campaign, day, f.start)
    if f.kind == "hover":
        assert f.end is not None
        end = local_time(campaign, day, f.end)
    else:
        assert f.ascent_rate is not None
        climb = (f.heights_m[1] - f.heights_m[0]) / f.ascent_rate
        end = start + np.timedelta64(int(round(climb * 1e9)), "ns")
    return FlightPlan(
        name=f.name,
        kind=f.kind,
        log=inside_data(campaign, data, f.log, f"flight {f.name}: log"),
        day=day,
        start=start,
        end=end,
        height_m=float(f.height_m),
        ascent_rate=f.ascent_rate,
        heights_m=tuple(float(h) for h in f.heights_m),  # type: ignore[arg-type]
        reader=dict(f.reader),
    )


def _instrument_plan(
    campaign: Campaign,
    name: str,
    entry: InstrumentEntry,
    data: Path,
    flights: tuple[FlightPlan, ...],
) -> InstrumentPlan:
    site = (campaign.site.latitude, campaign.site.longitude, campaign.site.elevation_m)
    lat, lon = local_to_geodetic(entry.position.north, entry.position.east, site)
    desc = None
    if entry.descriptor is not None:
        desc = load_descriptor(resolve_descriptor(campaign, entry.descriptor))
    kind = desc.kind if desc is not None else "sonic_anemometer"
    if entry.source == "flight_logs":
        files = tuple(f.log for f in flights)
    else:
        assert entry.files is not None
        pattern = inside_data(campaign, data, entry.files, f"instrument {name}: files")
        files = tuple(
            inside_data(campaign, data, found, f"instrument {name}: file")
            for found in sorted(glob.glob(pattern))
        )
    averaging = entry.averaging_s
    if averaging is None and desc is not None and desc.specifications.get("averaging_s"):
        averaging = float(desc.specifications["averaging_s"])
    beams = None
    if entry.beams is not None:
        beams = (tuple(entry.beams.azimuths_deg), entry.beams.zenith_deg, entry.beams.width_deg)
    descriptor = entry.descriptor
    if descriptor is not None:
        resolved = resolve_descriptor(campaign, descriptor)
        descriptor = os.fspath(resolved)
    return InstrumentPlan(
        name=name,
        kind=kind,
        source=entry.source,
        files=files,
        descriptor=descriptor,
        reader=dict(entry.reader),
        height_m=float(entry.height_m),
        latitude=float(lat),
        longitude=float(lon),
        beams=beams,  # type: ignore[arg-type]
        stamp=entry.stamp,
        averaging_s=averaging,
    )


def make_plan(
    campaign: Campaign,
    data: str | os.PathLike[str],
    *,
    twin: bool = False,
    window: tuple[str, str] | None = None,
) -> Plan:
    """The run's flights and instruments on a data folder.

    Parameters
    ----------
    campaign : Campaign
    data : path-like
        The data folder (the campaign's layout).
    twin : bool
        The data are the twin's.
    window : tuple of str, optional
        Local ``("HH:MM", "HH:MM")`` on each campaign day: a reduced day (flights whose span
        overlaps it, instruments' records inside it).

    Raises
    ------
    ConfigError
        A bad window.
    DataError
        An instrument without files, or no flight log where the campaign says.
    """
    data = Path(data).resolve()
    spans = []
    if window is not None:
        for day in campaign.days:
            try:
                span = (local_time(campaign, day, window[0]), local_time(campaign, day, window[1]))
            except ValueError as exc:
                raise ConfigError(f"window: {exc}", path=campaign.path) from None
            if span[1] <= span[0]:
                raise ConfigError("window: the end must be after the start", path=campaign.path)
            spans.append(span)
    flights = []
    for f in campaign.flights:
        fp = _flight_plan(campaign, f, data)
        if spans and not any(fp.start <= b and fp.end >= a for a, b in spans):
            continue
        if not Path(fp.log).is_file():
            raise DataError(
                f"flight {f.name}: no log {f.log} in the data folder "
                "(check the campaign's log: entry and the folder)",
                path=fp.log,
            )
        flights.append(fp)
    instruments = {}
    for name, entry in campaign.instruments.items():
        inst = _instrument_plan(campaign, name, entry, data, tuple(flights))
        if not inst.files:
            raise DataError(
                f"instrument {name}: no file matches {entry.files!r} in the data folder",
                path=data,
            )
        instruments[name] = inst
    first = spans[0] if spans else None
    return Plan(campaign, data, twin, first, tuple(flights), instruments, tuple(spans))
