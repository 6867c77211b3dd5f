"""The campaign file: one YAML file describing a field experiment (``campaigns/*.yaml``).

A campaign names its site (position, elevation, time zone), its instruments (descriptor,
position, height, where their files are), the aircraft and its flights (local times and
ascent rates), the identification flights of the day before, where the real data live, and
the digital twin's day (``twin:``).  :func:`load_campaign` validates it; every error names the
file, the line and the field (``windval: error: kentland-2018.yaml:57: flights.3.ascent_rate:
...``).  Paths are relative to the campaign file.

Adding a section
    Each top-level section is one field of :class:`Campaign` holding a pydantic model.  To
    add one (the validation issue adds ``comparisons:`` and ``outputs:``), define its model
    (``extra="forbid"`` so typos are errors with their line), add the field with a default
    (``None`` or an empty model) so older files stay valid, and, if it refers to instruments or
    flights by name, check those names in :func:`_cross_checks` with the key path of the
    offending entry.  See ``docs/campaigns.md``.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.resources as resources
import os
import re
from pathlib import Path, PurePosixPath
from typing import Annotated, Any, Literal
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    ValidationError,
    field_validator,
)

from windval.config.instruments import load_descriptor
from windval.config.yamlfile import line_of, load_yaml, validation_error
from windval.errors import ConfigError, WindvalError
from windval.simulate.twin.instruments import SodarSetup, SonicSetup
from windval.simulate.twin.spec import TwinSpec, parse_clock
from windval.validation.averages import parse_period

__all__ = [
    "Position",
    "Period",
    "Site",
    "Beams",
    "InstrumentEntry",
    "AircraftEntry",
    "FlightEntry",
    "IdentificationEntry",
    "ManoeuvreEntry",
    "Stationarity",
    "ComparisonEntry",
    "EstimationEntry",
    "CalibrationEntry",
    "InterferenceEntry",
    "OutputsEntry",
    "LOG_SUFFIXES",
    "Campaign",
    "load_campaign",
    "available_campaigns",
    "safe_name",
    "data_path",
    "resolve_descriptor",
    "DateRange",
    "MAX_DAYS",
    "with_days",
    "expand_days",
    "day_stamp",
]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
#: Longest name of a campaign, instrument, flight or comparison (names become file names).
MAX_NAME = 64
#: Shortest and longest block or window of a comparison [s] (blocks must divide 24 h).
MIN_PERIOD_S = 1.0
MAX_PERIOD_S = 86400.0
#: Most days of one campaign (``dates:`` or ``--days``): a year and a day.
MAX_DAYS = 366


def safe_name(value: str, what: str = "a name") -> str:
    """Check a name that becomes a file or folder name of the run's output.

    A safe name is letters, digits, ``.``, ``_`` and ``-``, starts with a letter or a digit
    and has at most :data:`MAX_NAME` characters: no ``/``, no ``..`` of its own, not
    absolute, so every output path built from it stays inside the output folder.

    Examples
    --------
    >>> safe_name("hover-1805")
    'hover-1805'
    >>> safe_name("../x")  # doctest: +IGNORE_EXCEPTION_DETAIL
    Traceback (most recent call last):
    ValueError: a name '../x' is not a safe name: ...
    """
    if not isinstance(value, str) or not _NAME.match(value) or len(value) > MAX_NAME:
        raise ValueError(
            f"{what} {value!r} is not a safe name: letters, digits, '.', '_' and '-', starting "
            f"with a letter or digit, at most {MAX_NAME} characters (it names output files)"
        )
    return value


def data_path(value: str, what: str = "a data path") -> str:
    """Check a path inside the data folder (a flight log, an instrument's files, a folder).

    It is relative to the data folder and stays inside it: not absolute, no drive, no
    ``..`` part (``flights/hover-1805.bin``, ``sonic/*.txt``).

    Examples
    --------
    >>> data_path("flights/hover-1805.bin")
    'flights/hover-1805.bin'
    >>> data_path("/etc/passwd")  # doctest: +IGNORE_EXCEPTION_DETAIL
    Traceback (most recent call last):
    ValueError: a data path '/etc/passwd' is absolute; ...
    """
    parts = re.split(r"[/\\]", value)
    if not value.strip():
        raise ValueError(f"{what} is empty")
    if value.startswith(("/", "\\", "~")) or re.match(r"^[A-Za-z]:", value):
        raise ValueError(
            f"{what} {value!r} is absolute; paths are relative to the data folder and stay "
            "inside it"
        )
    if ".." in parts:
        raise ValueError(
            f"{what} {value!r} leaves the data folder with '..'; paths are relative to the "
            "data folder and stay inside it"
        )
    return value


_InstrumentName = Annotated[str, AfterValidator(lambda v: safe_name(v, "an instrument name"))]

#: File name endings of the flight logs windval reads (DataFlash, MAVLink, PX4, CSV).
LOG_SUFFIXES = (".bin", ".log", ".tlog", ".ulg", ".csv", ".txt")

#: Fields of the twin's instrument models that the campaign's geometry sets.
_GEOMETRY = {"kind", "east", "north", "height", "azimuths", "zenith_deg", "heights", "averaging_s"}


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _clock(value: str) -> str:
    parse_clock(value)
    return value


class Position(_Model):
    """A point on the site, metres east and north of the campaign origin."""

    east: float = 0.0
    north: float = 0.0


class Period(_Model):
    """A span of local clock time on the campaign day (``HH:MM``)."""

    start: str
    end: str

    _start = field_validator("start", "end")(_clock)

    def seconds(self) -> tuple[float, float]:
        """(start, end) in seconds after local midnight."""
        return parse_clock(self.start), parse_clock(self.end)


class Site(_Model):
    """Where the campaign is.

    Attributes
    ----------
    name : str
    latitude, longitude : float
        Of the campaign origin [degree north, degree east].
    elevation_m : float
        Ground elevation [m above mean sea level].
    time_zone : str
        IANA time zone of the local clock times in this file.
    origin : str
        What the origin is (positions are relative to it).
    """

    name: str
    latitude: float = Field(ge=-90.0, le=90.0)
    longitude: float = Field(ge=-180.0, le=180.0)
    elevation_m: float = Field(ge=-500.0, le=9000.0)
    time_zone: str
    origin: str = ""

    @field_validator("time_zone")
    @classmethod
    def _zone(cls, value: str) -> str:
        try:
            ZoneInfo(value)
        except (ZoneInfoNotFoundError, ValueError):
            raise ValueError(f"unknown time zone {value!r} (use an IANA name)") from None
        return value


class Beams(_Model):
    """The beam geometry of a SoDAR: two tilted beams and the vertical one.

    Attributes
    ----------
    azimuths_deg : tuple of float
        Azimuths of tilted beams 1 and 2 [degree clockwise from true north].
    zenith_deg : float
        Zenith angle of the tilted beams [degree].
    width_deg : float
        Half-power half width of a beam [degree].
    """

    azimuths_deg: tuple[float, float]
    zenith_deg: float = Field(gt=0.0, lt=45.0)
    width_deg: float = Field(default=5.0, gt=0.0, lt=30.0)


class InstrumentEntry(_Model):
    """One ground instrument.

    Attributes
    ----------
    descriptor : str, optional
        Instrument descriptor name or path (``instruments/*.yaml``); required for an
        instrument with its own files.
    position : Position
    height_m : float
        Sensor height above ground (the sonic's tower) or antenna height [m].
    files : str, optional
        Glob of its raw files, relative to the ``data`` folder.
    source : {"files", "flight_logs"}
        ``files``: the instrument's own raw files; ``flight_logs``: the reference
        anemometer's columns inside the flight logs (CSV logs whose authors time-matched a
        sonic to the aircraft, e.g. ``reference.wind_speed``).
    reader : dict
        Options for its reader (e.g. ``utc_offset: -4``).
    period : Period, optional
        When it recorded (default: the campaign period).
    beams : Beams, optional
        SoDAR beam geometry.
    stamp : {"unknown", "start", "end", "centre"}
        What a record's time stamp marks in its averaging period. The ASC ``.sdr`` and
        Remtech ``.DAT`` formats do not say (docs/formats.md); with ``start``, ``end`` or
        ``centre`` the runner gives the records ``time_bounds``, so block averages and the
        windows before and after a flight use the exact periods (``unknown``: each record
        counts as possibly covering the averaging period on either side of its stamp).
    averaging_s : float, optional
        Averaging period of a record [s] (default: the descriptor's ``averaging_s``).
    twin : dict
        Changes to the twin's model of this instrument (fields of
        :class:`~windval.simulate.twin.instruments.SonicSetup` or ``SodarSetup``).
    """

    descriptor: str | None = None
    position: Position = Position()
    height_m: float = Field(default=0.0, ge=0.0, le=500.0)
    files: str | None = None
    source: Literal["files", "flight_logs"] = "files"
    reader: dict[str, Any] = Field(default_factory=dict)
    period: Period | None = None
    beams: Beams | None = None
    stamp: Literal["unknown", "start", "end", "centre"] = "unknown"
    averaging_s: float | None = Field(default=None, gt=0.0)
    twin: dict[str, Any] = Field(default_factory=dict)

    @field_validator("files")
    @classmethod
    def _files(cls, value: str | None) -> str | None:
        return None if value is None else data_path(value, "an instrument's files")


class AircraftEntry(_Model):
    """The aircraft.

    Attributes
    ----------
    descriptor : str
        Aircraft descriptor name or path (its identified models, for the estimator).
    take_off : Position
        The flight site.
    """

    descriptor: str
    take_off: Position = Position()


class FlightEntry(_Model):
    """One flight of the campaign day.

    Attributes
    ----------
    name : str
        Short name; by convention the log's stem (``hover-1805``).
    kind : {"hover", "profile"}
    start : str
        Local time: start of the hover, or of the climb from the bottom height.
    end : str, optional
        Local time the hover ends (hovers only).
    height_m : float
        Hover height [m].
    ascent_rate : float, optional
        Climb rate of a profile [m s-1].
    heights_m : tuple of float
        Bottom and top of a profile [m].
    log : str
        The flight log, relative to the ``data`` folder.
    date : datetime.date, optional
        The day of the flight (default: the campaign ``date``).
    reader : dict
        Options for the log's reader (e.g. ``utc_offset: 0`` for zone-less CSV stamps).
    """

    name: str
    kind: Literal["hover", "profile"]
    start: str
    end: str | None = None
    height_m: float = Field(default=10.0, gt=0.0, le=500.0)
    ascent_rate: float | None = Field(default=None, gt=0.0, le=5.0)
    heights_m: tuple[float, float] = (10.0, 120.0)
    log: str
    date: _dt.date | None = None
    reader: dict[str, Any] = Field(default_factory=dict)

    _times = field_validator("start")(_clock)

    @field_validator("end")
    @classmethod
    def _end(cls, value: str | None) -> str | None:
        return None if value is None else _clock(value)

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        return safe_name(value, "a flight name")

    @field_validator("log")
    @classmethod
    def _log(cls, value: str) -> str:
        return data_path(value, "a flight log")


class ManoeuvreEntry(_Model):
    """One identification manoeuvre given by hand, instead of the detected ones.

    Attributes
    ----------
    flight : str
        The identification flight's log, ``ident-<rate>-<n>`` (with or without ``.bin``).
    axis : {"plunge", "yaw", "roll", "pitch"}
        The sub-model the manoeuvre excites.
    start, end : float
        Seconds from the log's start (its first sample).
    """

    flight: str
    axis: Literal["plunge", "yaw", "roll", "pitch"]
    start: float = Field(ge=0.0, allow_inf_nan=False)
    end: float = Field(gt=0.0, allow_inf_nan=False)

    @property
    def stem(self) -> str:
        """The flight's log stem (``ident-0.0-1``)."""
        return self.flight[:-4] if self.flight.lower().endswith(".bin") else self.flight


class IdentificationEntry(_Model):
    """The system-identification flights (calm air, a day before the campaign).

    Attributes
    ----------
    date : datetime.date
    start : str
        Local time of the first flight's first sweep.
    interval_min : float
        Time between the flights' starts [min].
    ascent_rates : list of float
        Equilibrium ascent rates [m s-1] (0: hover).
    repeats : int
        Flights per ascent rate.
    folder : str
        Where their logs are, relative to the ``data`` folder; each log is
        ``ident-<rate>-<n>.bin`` (``ident-1.5-2.bin``).
    hover_axes : list of str, optional
        Sub-models identified at hover (default: all four, falling back to the roll, pitch
        and plunge models, then roll and pitch, when the manoeuvres do not determine one;
        the report says which and why). At a climb only roll and pitch are identified.
    segments : list of ManoeuvreEntry, optional
        The manoeuvres to use instead of the detected ones: a flight named here uses only
        the manoeuvres listed for it (of every sub-model), the others keep their detected
        ones (``windval.uas.sysid.identify(segments=...)``).
    drag_flights : int
        Drag flights after the sweep flights (``ident-drag-<n>.bin``): steady translations
        in calm air at 3-5 m/s, from which the drag's growth with airspeed is fitted
        (:func:`windval.uas.sysid.drag.fit_drag_curve`); 0: none, the drag is taken as
        linear (the models' derivatives) and the descriptor says so.
    pool_rates : bool
        Take every rate's translational derivatives (``X_u``, ``Y_v``, ``X_theta``,
        ``Y_phi``) from the first-order fit over the rates
        (:func:`windval.uas.sysid.ascent.pool_rates`), as the paper's parameter figure
        fits them; False: each rate as identified (after the checks across rates).
    """

    date: _dt.date
    start: str
    interval_min: float = Field(default=12.0, gt=0.0)
    ascent_rates: list[float] = Field(default_factory=lambda: [0.0, 0.5, 1.0, 1.5, 2.0])
    repeats: int = Field(default=3, ge=1, le=20)
    folder: str = "identification"
    hover_axes: list[Literal["plunge", "yaw", "roll", "pitch"]] | None = None
    segments: list[ManoeuvreEntry] = Field(default_factory=list)
    drag_flights: int = Field(default=0, ge=0, le=20)
    pool_rates: bool = True

    _start = field_validator("start")(_clock)
    _lines: list[int | None] = PrivateAttr(default_factory=list)

    @field_validator("folder")
    @classmethod
    def _folder(cls, value: str) -> str:
        return data_path(value, "the identification folder")

    def segment_line(self, index: int) -> int | None:
        """The campaign file's line of ``segments[index]`` (None if not read from a file)."""
        return self._lines[index] if index < len(self._lines) else None

    def flights(self) -> list[tuple[str, float, float]]:
        """(log stem, ascent rate, start [s after local midnight]) of every flight."""
        out = []
        t = parse_clock(self.start)
        for rate in self.ascent_rates:
            for k in range(1, self.repeats + 1):
                out.append((f"ident-{rate:.1f}-{k}", float(rate), t))
                t += self.interval_min * 60.0
        return out

    def drag_logs(self) -> list[tuple[str, float]]:
        """(log stem, start [s after local midnight]) of every drag flight, after the others."""
        t = parse_clock(self.start) + len(self.ascent_rates) * self.repeats * self.interval_min * 60
        return [
            (f"ident-drag-{k}", t + (k - 1) * self.interval_min * 60.0)
            for k in range(1, self.drag_flights + 1)
        ]


def _period_seconds(value: str) -> str:
    """Check a duration such as ``300s`` or ``15min``: from :data:`MIN_PERIOD_S` to a day."""
    seconds = parse_duration(value)
    if not MIN_PERIOD_S <= seconds <= MAX_PERIOD_S:
        raise ValueError(
            f"{value!r}: a block or window is from {MIN_PERIOD_S:g} s to 24 h ({MAX_PERIOD_S:g} s)"
        )
    return value


def parse_duration(value: str | float) -> float:
    """A duration (``"300s"``, ``"15min"``, ``"1h"`` or seconds) in seconds.

    Examples
    --------
    >>> parse_duration("15min"), parse_duration("300s"), parse_duration(60)
    (900.0, 300.0, 60.0)
    """
    if isinstance(value, int | float) and not isinstance(value, bool):
        seconds = float(value)
    else:
        m = _DURATION.match(str(value).strip())
        if m is None:
            raise ValueError(f"{value!r} is not a duration (e.g. 300s, 15min, 1h)")
        seconds = float(m.group(1)) * _UNITS[m.group(2) or "s"]
    if not seconds > 0:
        raise ValueError(f"{value!r}: a duration must be positive")
    return seconds


_DURATION = re.compile(r"^([0-9]*\.?[0-9]+)\s*(s|min|h)?$")
_UNITS = {"s": 1.0, "min": 60.0, "h": 3600.0}


class Stationarity(_Model):
    """Thresholds of the stationarity test of a profile comparison
    (:func:`windval.validation.windows.stationarity_test`).

    Attributes
    ----------
    max_speed_change : float
        [m s-1] (default 1.0: the paper's SA vs SR-SoDAR speed RMSE).
    max_direction_change : float
        [degree] (default 20).
    min_speed : float
        Direction tested only above it [m s-1] (default 2).
    min_records : int
        Valid records needed in each window (default 2).
    """

    max_speed_change: float = Field(default=1.0, gt=0.0)
    max_direction_change: float = Field(default=20.0, gt=0.0, le=180.0)
    min_speed: float = Field(default=2.0, ge=0.0)
    min_records: int = Field(default=2, ge=1)


class ComparisonEntry(_Model):
    """One comparison of the campaign (a table of the paper).

    Attributes
    ----------
    name : str
        Short name: the table's file stem (``tables/<name>.csv``).
    title : str
        Caption in the report.
    kind : {"series", "hover", "profile"}
        ``series``: two instruments' block averages over a span (the sonic against the
        SR-SoDAR; the SoDARs against each other); ``hover``: each hover flight's UAS estimate
        against the references, per block, with the absolute value average; ``profile``:
        each profile's 10-m bins against a SoDAR's records before and after the flight, with
        the stationarity verdict.
    reference : str or list of str
        Instrument name(s); one table row group per reference.
    candidate : str, optional
        ``series``: the instrument compared with the reference. Hovers and profiles compare
        the UAS estimates (every model of ``estimation.models``).
    height_m : float or list of float, optional
        ``series``: comparison height(s) [m]; hovers: default each flight's ``height_m``.
    period : str
        Block length (``300s``; must divide 24 h).
    window : Period, optional
        ``series``: local span compared (default: wherever both have data).
    flights : list of str, optional
        ``hover`` / ``profile``: which flights (default: every flight of that kind).
    min_coverage : float
        Minimum block coverage by valid samples (default 0.75).
    min_speed : float, optional
        Direction differences only where both speeds reach it [m s-1].
    before, after : str
        ``profile``: SoDAR windows before and after the flight (default ``15min``).
    bin_m : float
        ``profile``: height bins of the UAS profile [m] (default 10).
    stationarity : Stationarity
        ``profile``: thresholds of the stationarity test.
    """

    name: str
    title: str = ""
    kind: Literal["series", "hover", "profile"]
    reference: str | list[str]
    candidate: str | None = None
    height_m: float | list[float] | None = None
    period: str = "300s"
    window: Period | None = None
    flights: list[str] | None = None
    min_coverage: float = Field(default=0.75, ge=0.0, le=1.0)
    min_speed: float | None = Field(default=None, ge=0.0)
    before: str = "15min"
    after: str = "15min"
    bin_m: float = Field(default=10.0, gt=0.0, le=100.0)
    stationarity: Stationarity = Stationarity()

    _durations = field_validator("period", "before", "after")(_period_seconds)

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        return safe_name(value, "a comparison name")

    @property
    def references(self) -> list[str]:
        """The reference instrument names as a list."""
        return [self.reference] if isinstance(self.reference, str) else list(self.reference)

    @property
    def heights(self) -> list[float] | None:
        """The comparison heights as a list (None: not given)."""
        if self.height_m is None:
            return None
        return [float(self.height_m)] if not isinstance(self.height_m, list) else self.height_m

    @property
    def period_s(self) -> float:
        """The block length [s]."""
        return parse_duration(self.period)


class EstimationEntry(_Model):
    """How the UAS wind is estimated (:func:`windval.estimate_wind`).

    Attributes
    ----------
    method : {"drbwindpro", "steady", "tilt"}
    models : list of {"identified", "published", "calibrated"}
        Aircraft models to estimate with, each beside the others: ``identified`` from the
        campaign's identification flights (``identification:``), ``published`` the
        ``aircraft.descriptor``, ``calibrated`` against a reference anemometer on the other
        days of the campaign (``calibration:``).
    smooth : bool
        RTS-smoothed estimates.
    rate_hz : float
        Grid rate of the UAS state [Hz].
    trim : {"flight", "descriptor"}
        ``flight``: each flight's attitude trim from its own heading turn where it has one
        (a trim sweep, :mod:`windval.uas.trim`), else the descriptor's; ``descriptor``: the
        descriptor's trim for every flight.
    heading : {"flight", "logged"}
        ``flight``: each flight's compass error from its own heading check where it has one
        (stick pulses in LOITER, :mod:`windval.uas.heading`), taken off its heading for every
        model, with its standard error in the systematic error; ``logged``: the log's heading
        as it is, with the assumed heading bias.
    """

    method: Literal["drbwindpro", "steady", "tilt"] = "drbwindpro"
    models: list[Literal["identified", "published", "calibrated"]] = Field(
        default_factory=lambda: ["identified", "published"], min_length=1
    )
    smooth: bool = False
    rate_hz: float = Field(default=10.0, gt=0.0, le=100.0)
    trim: Literal["flight", "descriptor"] = "flight"
    heading: Literal["flight", "logged"] = "flight"


class CalibrationEntry(_Model):
    """Calibration of the aircraft against a reference anemometer
    (:func:`windval.uas.calibration.calibrate`).

    Each campaign day's flights are estimated with the calibration fitted to the flights of
    the *other* days (leave one day out: with two days, calibration on one and comparison on
    the other, both ways), so no estimate is compared with the data it was fitted to.

    Attributes
    ----------
    reference : str
        Instrument name of the reference anemometer.
    curve : {"sqrt_tan", "linear"}
    average_s : float
        Averaging window of the fit [s].
    """

    reference: str
    curve: Literal["sqrt_tan", "linear"] = "sqrt_tan"
    average_s: float = Field(default=10.0, gt=0.0)


class InterferenceEntry(_Model):
    """QC of the SoDARs against the drone (:mod:`windval.validation.interference`).

    Attributes
    ----------
    half_widths : float
        The beam-volume cone is this many half-power half widths (``beams.width_deg``)
        about each beam's axis (default 3: the main lobe down to about -30 dB for a
        Gaussian lobe).
    margin_m : float
        Added to the cone's radius [m]: the aircraft's half size and a safety distance.
    noise_jumps : bool
        Also flag records during flights whose SNR or noise jumped.
    """

    half_widths: float = Field(default=3.0, gt=0.0, le=20.0)
    margin_m: float = Field(default=1.0, ge=0.0)
    noise_jumps: bool = True


class OutputsEntry(_Model):
    """What the campaign runner writes besides ``summary.json``.

    Attributes
    ----------
    netcdf, tables, figures, report : bool
        ``netcdf/``, ``tables/``, ``figures/``, ``report.html``.
    figure_format : {"png", "svg"}
    dpi : int
        Resolution of PNG figures.
    fuse_heights_m : list of float, optional
        Heights of the fused product ``netcdf/blocks.nc`` (default: the comparison heights).
    fuse_period : str
        Block length of the fused product.
    """

    netcdf: bool = True
    tables: bool = True
    figures: bool = True
    report: bool = True
    figure_format: Literal["png", "svg"] = "png"
    dpi: int = Field(default=100, ge=30, le=600)
    fuse_heights_m: list[float] | None = None
    fuse_period: str = "300s"

    _durations = field_validator("fuse_period")(_period_seconds)


class DateRange(_Model):
    """Consecutive days, ``{start: 2018-06-05, end: 2018-07-04}`` (both included)."""

    start: _dt.date
    end: _dt.date

    @property
    def days(self) -> list[_dt.date]:
        """Every day from ``start`` to ``end``, in order."""
        n = (self.end - self.start).days + 1
        return [self.start + _dt.timedelta(days=k) for k in range(max(n, 0))]


class Campaign(_Model):
    """A campaign file (see the module documentation).

    Attributes
    ----------
    schema_version : int
    kind : "campaign"
    name, title, description, reference : str
    site : Site
    date : datetime.date
        The campaign day (the first day of a campaign over several days).
    dates : list of datetime.date or DateRange, optional
        The days of a campaign over several days, in order, the first one ``date``; every
        flight (which then has no ``date`` of its own) is flown on each of them.
    period : Period
        The campaign's span of local time.
    data : str
        Folder of the real data, relative to the campaign file.
    instruments : dict of InstrumentEntry
        By name.
    aircraft : AircraftEntry
    flights : list of FlightEntry
    identification : IdentificationEntry, optional
    twin : TwinSpec, optional
        The digital twin's day.
    comparisons : list of ComparisonEntry
        The comparisons (tables) of the campaign runner.
    estimation : EstimationEntry
    calibration : CalibrationEntry, optional
    interference : InterferenceEntry
    outputs : OutputsEntry
    """

    schema_version: Literal[1]
    kind: Literal["campaign"]
    name: str
    title: str = ""
    description: str = ""
    reference: str = ""
    site: Site
    date: _dt.date
    dates: (
        Annotated[
            Annotated[list[_dt.date], Tag("list")] | Annotated[DateRange, Tag("range")],
            Discriminator(lambda v: "range" if isinstance(v, dict | DateRange) else "list"),
        ]
        | None
    ) = None
    period: Period
    data: str
    instruments: dict[_InstrumentName, InstrumentEntry] = Field(min_length=1)
    aircraft: AircraftEntry
    flights: list[FlightEntry] = Field(default_factory=list)
    identification: IdentificationEntry | None = None
    twin: TwinSpec | None = None
    comparisons: list[ComparisonEntry] = Field(default_factory=list)
    estimation: EstimationEntry = EstimationEntry()
    calibration: CalibrationEntry | None = None
    interference: InterferenceEntry = InterferenceEntry()
    outputs: OutputsEntry = OutputsEntry()

    _path: Path | None = PrivateAttr(default=None)

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        return safe_name(value, "a campaign name")

    @property
    def path(self) -> Path | None:
        """The campaign file (None for a campaign built in memory)."""
        return self._path

    @property
    def folder(self) -> Path:
        """The folder the campaign file's relative paths start from."""
        return self._path.parent if self._path is not None else Path(".")

    @property
    def data_dir(self) -> Path:
        """The real-data folder (absolute)."""
        return (self.folder / self.data).resolve()

    @property
    def days(self) -> list[_dt.date]:
        """The campaign's days: ``dates`` (a list or a range), else ``[date]``."""
        if self.dates is None:
            return [self.date]
        return self.dates.days if isinstance(self.dates, DateRange) else list(self.dates)

    def flight_date(self, flight: FlightEntry) -> _dt.date:
        """The day of a flight (its own ``date``, else the campaign's)."""
        return flight.date or self.date

    def comparison(self, name: str) -> ComparisonEntry:
        """The comparison of that name (KeyError if none)."""
        for comp in self.comparisons:
            if comp.name == name:
                return comp
        raise KeyError(name)


def _cross_checks(campaign: Campaign) -> list[tuple[tuple[str | int, ...], str]]:
    """Problems the field types cannot see, with the key path of each."""
    problems: list[tuple[tuple[str | int, ...], str]] = []
    names: dict[str, int] = {}
    for i, f in enumerate(campaign.flights):
        if f.name in names:
            problems.append((("flights", i, "name"), f"flight name {f.name!r} used twice"))
        names[f.name] = i
        if f.kind == "hover":
            if f.end is None:
                problems.append((("flights", i, "end"), "a hover needs an end time"))
            elif parse_clock(f.end) <= parse_clock(f.start):
                problems.append((("flights", i, "end"), "the hover ends before it starts"))
        if f.kind == "profile":
            if f.ascent_rate is None:
                problems.append((("flights", i, "ascent_rate"), "a profile needs an ascent rate"))
            if f.heights_m[1] <= f.heights_m[0]:
                problems.append((("flights", i, "heights_m"), "top must be above bottom"))
        if not f.log.lower().endswith(LOG_SUFFIXES):
            problems.append(
                (("flights", i, "log"), "a flight log is a " + ", ".join(LOG_SUFFIXES) + " file")
            )
    problems.extend(_date_checks(campaign))
    start, end = campaign.period.seconds()
    if end <= start:
        problems.append((("period", "end"), "the campaign period ends before it starts"))
    kinds: dict[str, str] = {}
    for name, inst in campaign.instruments.items():
        if inst.source == "files":
            for key in ("descriptor", "files"):
                if getattr(inst, key) is None:
                    problems.append(
                        (("instruments", name), f"an instrument with its own files needs {key}:")
                    )
            if inst.descriptor is None:
                continue
        elif inst.descriptor is None:
            kinds[name] = "sonic_anemometer"
            continue
        try:
            desc = load_descriptor(resolve_descriptor(campaign, inst.descriptor))
        except WindvalError as exc:
            problems.append((("instruments", name, "descriptor"), exc.message))
            continue
        kinds[name] = desc.kind
        if desc.kind == "sodar" and inst.beams is None:
            problems.append((("instruments", name, "beams"), "a SoDAR needs its beam geometry"))
        model = SodarSetup if desc.kind == "sodar" else SonicSetup
        allowed = {f.name for f in dataclasses.fields(model)} - _GEOMETRY
        for key in inst.twin:
            if key not in allowed:
                problems.append(
                    (
                        ("instruments", name, "twin", key),
                        f"not a field of the twin's {desc.kind} model; known: "
                        + ", ".join(sorted(allowed)),
                    )
                )
        if inst.period is not None:
            a, b = inst.period.seconds()
            if b <= a:
                problems.append((("instruments", name, "period", "end"), "ends before it starts"))
    if campaign.identification is not None and campaign.identification.date >= campaign.date:
        problems.append((("identification", "date"), "identification flights precede the campaign"))
    if campaign.identification is not None:
        stems = [stem for stem, _, _ in campaign.identification.flights()]
        for i, seg in enumerate(campaign.identification.segments):
            at = ("identification", "segments", i)
            if seg.stem not in stems:
                problems.append(
                    (
                        (*at, "flight"),
                        f"{seg.flight!r} is none of the identification flights "
                        f"({stems[0]} .. {stems[-1]})"
                        if stems
                        else f"{seg.flight!r}: the identification section has no flights",
                    )
                )
            if seg.end <= seg.start:
                problems.append(((*at, "end"), f"{seg.end:g} s is not after the start"))
    problems.extend(_comparison_checks(campaign, kinds))
    models = campaign.estimation.models
    if "identified" in models and campaign.identification is None:
        problems.append(
            (
                ("estimation", "models"),
                "the 'identified' model needs an identification: section (or drop it)",
            )
        )
    if "calibrated" in models and campaign.calibration is None:
        problems.append(
            (
                ("estimation", "models"),
                "the 'calibrated' model needs a calibration: section (or drop it)",
            )
        )
    if campaign.calibration is not None:
        ref = campaign.calibration.reference
        if ref not in campaign.instruments:
            problems.append((("calibration", "reference"), _unknown("instrument", ref, kinds)))
        days = {campaign.flight_date(f) for f in campaign.flights}
        if campaign.dates is not None and campaign.flights:
            days = set(campaign.days)  # every flight is flown on each day
        if len(days) < 2:
            problems.append(
                (
                    ("calibration",),
                    "calibration on the other days needs flights on at least two days",
                )
            )
    return problems


def _date_checks(campaign: Campaign) -> list[tuple[tuple[str | int, ...], str]]:
    """Problems of ``dates:`` (reversed or empty ranges, repeated or unordered days, too many,
    a first day other than ``date``, flights with their own ``date``)."""
    dates = campaign.dates
    if dates is None:
        return []
    if isinstance(dates, DateRange):
        if dates.end < dates.start:
            return [(("dates", "end"), f"the range ends ({dates.end}) before it starts")]
        span = (dates.end - dates.start).days + 1
        if span > MAX_DAYS:
            return [(("dates",), f"{span} days; a campaign has at most {MAX_DAYS}")]
        first: tuple[str | int, ...] = ("dates", "start")
    else:
        if not dates:
            return [(("dates",), "an empty list; give at least one day, or leave dates: out")]
        if len(dates) > MAX_DAYS:
            return [(("dates",), f"{len(dates)} days; a campaign has at most {MAX_DAYS}")]
        for i in range(1, len(dates)):
            if dates[i] == dates[i - 1] or dates[i] in dates[:i]:
                return [(("dates", i), f"{dates[i]} is listed twice")]
            if dates[i] < dates[i - 1]:
                return [(("dates", i), f"{dates[i]} comes before {dates[i - 1]}: list in order")]
        first = ("dates", 0)
    problems: list[tuple[tuple[str | int, ...], str]] = []
    if campaign.days[0] != campaign.date:
        problems.append(
            (first, f"the first day is {campaign.days[0]}, not the campaign date {campaign.date}")
        )
    for i, f in enumerate(campaign.flights):
        if f.date is not None:
            problems.append(
                (
                    ("flights", i, "date"),
                    "with dates: every flight is flown on each day; give no date of its own",
                )
            )
    return problems


def with_days(campaign: Campaign, days: int | None) -> Campaign:
    """The campaign over ``days`` consecutive days from its ``date`` (``--days N``).

    Parameters
    ----------
    campaign : Campaign
    days : int or None
        Number of days; None keeps the campaign's own ``dates`` (or its one day).

    Returns
    -------
    Campaign
        ``dates`` set to the range (one day: ``dates`` removed, the campaign as written).

    Raises
    ------
    ConfigError
        Fewer than 1 or more than :data:`MAX_DAYS` days, or flights with their own date.

    Examples
    --------
    >>> c = with_days(load_campaign("kentland-2018"), 3)
    >>> [str(d) for d in c.days]
    ['2018-06-05', '2018-06-06', '2018-06-07']
    """
    if days is None:
        return campaign
    if isinstance(days, bool) or not isinstance(days, int) or not 1 <= days <= MAX_DAYS:
        raise ConfigError(
            f"--days: {days!r} is not a whole number of days from 1 to {MAX_DAYS}",
            path=campaign.path,
        )
    if days == 1:
        dates = None
    else:
        dates = DateRange(start=campaign.date, end=campaign.date + _dt.timedelta(days=days - 1))
    if dates is not None and any(f.date is not None for f in campaign.flights):
        raise ConfigError(
            "--days: the campaign's flights have their own dates; --days repeats every "
            "flight on each day and needs flights without a date",
            path=campaign.path,
        )
    out = campaign.model_copy(update={"dates": dates})
    out._path = campaign._path
    return out


def day_stamp(day: _dt.date) -> str:
    """The day as it appears in names and file names (``20180605``)."""
    return f"{day:%Y%m%d}"


def expand_days(campaign: Campaign) -> Campaign:
    """A campaign over several days with each flight repeated on each day.

    Flight ``hover-1805`` on 6 June 2018 becomes ``hover-1805-20180606`` with its log
    ``flights/hover-1805-20180606.bin`` and its ``date``; the comparisons' ``flights:``
    lists and the twin's ``trim_sweep.after`` and ``heading_check.after`` name every day's
    copy.  A campaign of one day (or one already expanded) is
    returned as it is, so one day keeps its names, paths and products.

    Parameters
    ----------
    campaign : Campaign

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        A day's flight name would be longer than :data:`MAX_NAME`.
    """
    days = campaign.days
    if len(days) == 1 or all(f.date is not None for f in campaign.flights):
        return campaign
    flights, copies = [], {}
    for f in campaign.flights:
        copies[f.name] = []
        for day in days:
            name = f"{f.name}-{day_stamp(day)}"
            if len(name) > MAX_NAME:
                raise ConfigError(
                    f"flight {f.name!r}: the day's name {name!r} is longer than {MAX_NAME} "
                    "characters",
                    path=campaign.path,
                )
            log = PurePosixPath(f.log)
            log = log.with_name(f"{name}{log.suffix}")
            flights.append(f.model_copy(update={"name": name, "log": str(log), "date": day}))
            copies[f.name].append(name)
    comparisons = [
        c
        if c.flights is None
        else c.model_copy(update={"flights": [n for old in c.flights for n in copies[old]]})
        for c in campaign.comparisons
    ]
    update: dict[str, Any] = {"flights": flights, "comparisons": comparisons}
    if campaign.twin is not None:  # a manoeuvre flown after a hover: after each day's copy
        twin = campaign.twin
        update["twin"] = twin.model_copy(
            update={
                key: getattr(twin, key).model_copy(
                    update={
                        "after": [
                            n for old in getattr(twin, key).after for n in copies.get(old, [old])
                        ]
                    }
                )
                for key in ("trim_sweep", "heading_check")
            }
        )
    out = campaign.model_copy(update=update)
    out._path = campaign._path
    return out


def _unknown(what: str, name: str, known: Any) -> str:
    return f"unknown {what} {name!r}; known: " + (", ".join(sorted(known)) or "none")


def _comparison_checks(
    campaign: Campaign, kinds: dict[str, str]
) -> list[tuple[tuple[str | int, ...], str]]:
    problems: list[tuple[tuple[str | int, ...], str]] = []
    seen: set[str] = set()
    flights = {f.name: f for f in campaign.flights}
    for i, comp in enumerate(campaign.comparisons):
        at: tuple[str | int, ...] = ("comparisons", i)
        if comp.name in seen:
            problems.append(((*at, "name"), f"comparison name {comp.name!r} used twice"))
        seen.add(comp.name)
        for j, ref in enumerate(comp.references):
            where = (*at, "reference") + ((j,) if isinstance(comp.reference, list) else ())
            if ref not in campaign.instruments:
                problems.append((where, _unknown("instrument", ref, kinds)))
            elif comp.kind == "profile" and kinds.get(ref) not in (None, "sodar"):
                problems.append((where, f"{ref!r} is no profiler (a SoDAR)"))
        if comp.kind == "series":
            if comp.candidate is None:
                problems.append(((*at, "candidate"), "a series comparison needs a candidate"))
            elif comp.candidate not in campaign.instruments:
                problems.append(((*at, "candidate"), _unknown("instrument", comp.candidate, kinds)))
            if comp.flights is not None:
                problems.append(((*at, "flights"), "a series comparison takes no flights"))
        else:
            if comp.candidate is not None:
                problems.append(
                    (
                        (*at, "candidate"),
                        f"a {comp.kind} comparison compares the UAS estimates; give no candidate",
                    )
                )
            for j, name in enumerate(comp.flights or []):
                if name not in flights:
                    problems.append(((*at, "flights", j), _unknown("flight", name, flights)))
                elif flights[name].kind != comp.kind:
                    problems.append(
                        (
                            (*at, "flights", j),
                            f"{name!r} is a {flights[name].kind}, not a {comp.kind}",
                        )
                    )
        if comp.kind != "series" and comp.window is not None:
            problems.append(((*at, "window"), "only a series comparison takes a window"))
        if comp.window is not None:
            a, b = comp.window.seconds()
            if b <= a:
                problems.append(((*at, "window", "end"), "ends before it starts"))
        try:
            parse_period(comp.period)
        except ConfigError as exc:
            problems.append(((*at, "period"), exc.message))
    return problems


def resolve_descriptor(campaign: Campaign, name_or_path: str) -> str | Path:
    """A descriptor name as given, or a relative path resolved against the campaign file."""
    p = Path(name_or_path)
    if p.suffix.lower() in (".yaml", ".yml") and not p.is_absolute():
        return campaign.folder / p
    return name_or_path


def load_campaign(path: str | os.PathLike[str]) -> Campaign:
    """Read and validate a campaign file.

    Parameters
    ----------
    path : path-like
        The YAML file, or the name of a campaign shipped with windval (``kentland-2018``).

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        With the file, line and field of the first problem.

    Examples
    --------
    >>> c = load_campaign("kentland-2018")
    >>> c.site.time_zone, len(c.flights) > 0
    ('America/New_York', True)
    """
    p = Path(path)
    if not p.is_file() and p.suffix == "" and p.name == os.fspath(path):
        # a bare name that is no file here (a folder ./kentland-2018/ is the campaign's own
        # default output folder): the shipped campaign of that name, if there is one
        shipped = [d / f"{p.name}.yaml" for d in _campaign_dirs()]
        p = next((s for s in shipped if s.is_file()), p)
    data, node = load_yaml(p)
    if not isinstance(data, dict):
        raise ConfigError("a campaign file must be a YAML mapping", path=p, line=1)
    try:
        campaign = Campaign(**data)
    except ValidationError as exc:
        raise validation_error(exc, p, node) from None
    campaign._path = p.resolve()
    if campaign.identification is not None:
        campaign.identification._lines = [
            line_of(node, ("identification", "segments", i))
            for i in range(len(campaign.identification.segments))
        ]
    problems = _cross_checks(campaign)
    if problems:
        loc, msg = problems[0]
        where = ".".join(str(k) for k in loc)
        more = f" (and {len(problems) - 1} more problem(s))" if len(problems) > 1 else ""
        raise ConfigError(f"{where}: {msg}{more}", path=p, line=line_of(node, loc))
    return campaign


def _campaign_dirs() -> list[Path]:
    dirs = []
    checkout = Path(__file__).resolve().parents[2] / "campaigns"
    if checkout.is_dir():
        dirs.append(checkout)
    try:
        shipped = Path(str(resources.files("windval") / "campaigns"))
        if shipped.is_dir() and shipped not in dirs:
            dirs.append(shipped)
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - unusual installs
        pass
    return dirs


def available_campaigns() -> list[str]:
    """Names of the campaign files shipped with windval."""
    return sorted({p.stem for d in _campaign_dirs() for p in d.glob("*.yaml")})
