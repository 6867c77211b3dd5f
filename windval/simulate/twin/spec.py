"""What a twin day is made of: the validated settings of the atmosphere and the airframe.

These pydantic models are the ``twin:`` section of a campaign file
(:mod:`windval.campaign.schema` embeds them), so a change of the simulated day is an edit of
the campaign file, checked with the line and field of any mistake.  Times of the schedule are
local clock times (``"HH:MM"``) on the day they belong to; the campaign converts them to UTC.
"""

from __future__ import annotations

import itertools
import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = [
    "ScheduleEntry",
    "TurbulenceSpec",
    "AtmosphereSpec",
    "AirframeSpec",
    "TrimSweepSpec",
    "TwinSpec",
    "CALM_AIR",
    "parse_clock",
]

_CLOCK = re.compile(r"^([01]?\d|2[0-3]):([0-5]\d)(?::([0-5]\d))?$")


def parse_clock(text: str) -> float:
    """``"HH:MM"`` or ``"HH:MM:SS"`` -> seconds after midnight.

    Examples
    --------
    >>> parse_clock("18:05")
    65100.0
    """
    m = _CLOCK.match(str(text).strip())
    if m is None:
        raise ValueError(f"{text!r} is not a clock time HH:MM[:SS]")
    return int(m.group(1)) * 3600.0 + int(m.group(2)) * 60.0 + float(m.group(3) or 0)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ScheduleEntry(_Model):
    """The state of the day at one local time; values in between are interpolated linearly.

    Attributes
    ----------
    time : str
        Local clock time ``HH:MM``.
    speed_10m : float
        Mean wind speed at 10 m above ground [m s-1] (before the mesoscale variation).
    direction_10m : float
        Mean direction the wind comes from at 10 m [degree, clockwise from true north].
    obukhov_length : float
        Monin-Obukhov length [m]: negative unstable (daytime convection), positive stable
        (evening), large magnitude neutral.  Interpolated as 1/L.
    variability : float
        Amplitude of the mesoscale variation, 0 (stationary) to 1 (strongly non-stationary).
    """

    time: str
    speed_10m: float = Field(ge=0.0, le=30.0)
    direction_10m: float = Field(ge=0.0, le=360.0)
    obukhov_length: float
    variability: float = Field(ge=0.0, le=2.0)

    @field_validator("time")
    @classmethod
    def _clock(cls, value: str) -> str:
        parse_clock(value)
        return value

    @field_validator("obukhov_length")
    @classmethod
    def _not_zero(cls, value: float) -> float:
        if abs(value) < 1.0:
            raise ValueError("|obukhov_length| must be at least 1 m (use 1e6 for neutral)")
        return value

    @property
    def seconds(self) -> float:
        """Seconds after local midnight."""
        return parse_clock(self.time)


class TurbulenceSpec(_Model):
    """Random-Fourier-mode turbulence (von Karman spectrum) settings.

    Attributes
    ----------
    modes : int
        Fourier modes per block (more: smoother spectrum, slower).
    block_s : float
        Life time of one set of modes [s]; consecutive sets are cross-faded, which bounds the
        shear distortion of the frozen field and decorrelates the turbulence over time.
    wavenumber_range : tuple of float
        Smallest and largest wavenumber times the local length scale (k L).
    intensity_factor : float
        Multiplies every standard deviation (1 = surface-layer similarity).
    """

    modes: int = Field(default=160, ge=8, le=2048)
    block_s: float = Field(default=600.0, ge=30.0)
    wavenumber_range: tuple[float, float] = (0.01, 300.0)
    intensity_factor: float = Field(default=1.0, ge=0.0, le=5.0)

    @model_validator(mode="after")
    def _range(self) -> TurbulenceSpec:
        lo, hi = self.wavenumber_range
        if not 0 < lo < hi:
            raise ValueError("wavenumber_range must be 0 < low < high")
        return self


class AtmosphereSpec(_Model):
    """The boundary layer of one day.

    Attributes
    ----------
    schedule : list of ScheduleEntry
        The day, at least one entry, in time order.
    roughness_length : float
        Aerodynamic roughness length z0 [m] of the site (grass and crops: 0.03-0.2).
    veer_deg_per_100m : float
        Clockwise turning of the wind direction with height [degree per 100 m], up to
        ``veer_top_m``.
    veer_top_m : float
        Height above which the direction no longer turns [m].
    mesoscale_speed_fraction : float
        Standard deviation of the mesoscale speed factor at ``variability`` 1.
    mesoscale_direction_deg : float
        Standard deviation of the mesoscale direction change at ``variability`` 1 [degree].
    mesoscale_periods_min : tuple of float
        Shortest and longest period of the mesoscale variation [min].
    turbulence : TurbulenceSpec
    """

    schedule: list[ScheduleEntry] = Field(min_length=1)
    roughness_length: float = Field(default=0.1, gt=0.0, le=2.0)
    veer_deg_per_100m: float = Field(default=15.0, ge=-90.0, le=90.0)
    veer_top_m: float = Field(default=200.0, gt=0.0)
    mesoscale_speed_fraction: float = Field(default=0.25, ge=0.0, le=1.0)
    mesoscale_direction_deg: float = Field(default=20.0, ge=0.0, le=90.0)
    mesoscale_periods_min: tuple[float, float] = (8.0, 120.0)
    turbulence: TurbulenceSpec = TurbulenceSpec()

    @model_validator(mode="after")
    def _ordered(self) -> AtmosphereSpec:
        times = [e.seconds for e in self.schedule]
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ValueError("schedule times must increase")
        lo, hi = self.mesoscale_periods_min
        if not 0 < lo < hi:
            raise ValueError("mesoscale_periods_min must be 0 < shortest < longest")
        return self


class AirframeSpec(_Model):
    """Changes to the twin's default airframe (:data:`~.airframe.SOLO`), SI units.

    Every field is optional; give only what differs from the 3DR Solo-like default.
    """

    mass: float | None = Field(default=None, gt=0.0)
    k_eta: float | None = Field(default=None, gt=0.0)
    k_d: float | None = Field(default=None, ge=0.0)
    k_z: float | None = Field(default=None, ge=0.0)
    k_h: float | None = Field(default=None, ge=0.0)
    drag: tuple[float, float, float] | None = None
    tau_m: float | None = Field(default=None, gt=0.0)
    rotor_speed_max: float | None = Field(default=None, gt=0.0)

    def changes(self) -> dict[str, object]:
        """The fields that are set."""
        return {k: v for k, v in self.model_dump().items() if v is not None}


#: Yaw rates of a trim sweep the campaign runner finds [deg/s]: ``windval.uas.trim``'s
#: ``TrimSettings`` (``min_rate_dps``, ``max_rate_dps``; the twin imports nothing of the
#: estimator, a test checks the two agree).
TRIM_SWEEP_RATES_DPS = (2.0, 45.0)


class _ManoeuvreSpec(_Model):
    """A manoeuvre flown before the measurement: whether, on which flights, and when.

    Attributes
    ----------
    enabled : bool
        Fly it (``false``: the day exactly as flown in 2018).
    kinds : list of {"hover", "profile"}
        Which flights fly it.
    after : list of str
        Hovers (by name) that fly it after their measurement, before landing, instead of
        before it: for a schedule with no room before (on the Kentland day hover-1819 starts
        4 minutes after hover-1805 ends). The estimator finds the manoeuvre anywhere in the
        log. Profiles fly it before their climb only.
    """

    enabled: bool = True
    kinds: list[Literal["hover", "profile"]] = Field(default_factory=lambda: ["hover", "profile"])
    after: list[str] = Field(default_factory=list)


class TrimSweepSpec(_ManoeuvreSpec):
    """A trim sweep: a slow turn through full circles while hovering, before the measurement.

    An addition to the 2018 procedure (the seed's flights held one heading). A body-fixed
    attitude offset (the autopilot's level error) turns with the aircraft while the wind's
    tilt stays fixed to the earth, so one turn separates them
    (:func:`windval.uas.calibration.fit_attitude_trim`). The pilot yaws at a constant rate,
    ``turns`` full circles in ``duration_s``, and the turn ends ``settle_s`` before the
    flight's measurement (a hover's ``start``; a profile's climb), which stays as planned:
    the flight takes off earlier by the sweep's length.

    Attributes
    ----------
    enabled, kinds
        As :class:`_ManoeuvreSpec`.
    duration_s : float
        Length of the turn [s].
    turns : float
        Full circles in it.
    settle_s : float
        Hold after the turn, before the measurement [s].
    """

    duration_s: float = Field(default=90.0, ge=20.0, le=600.0)
    turns: float = Field(default=6.0, gt=0.0, le=20.0)
    settle_s: float = Field(default=10.0, ge=0.0, le=120.0)

    @model_validator(mode="after")
    def _findable(self) -> TrimSweepSpec:
        lo, hi = TRIM_SWEEP_RATES_DPS
        rate = 360.0 * self.turns / self.duration_s
        if self.enabled and not lo <= rate <= hi:
            raise ValueError(
                f"{self.turns:g} turns in {self.duration_s:g} s is {rate:.1f} deg/s; the trim is "
                f"fitted on steady turns of {lo:g}-{hi:g} deg/s"
            )
        return self


class HeadingCheckSpec(_ManoeuvreSpec):
    """A heading check: stick pulses in LOITER after the trim sweep, before the measurement.

    An addition to the 2018 procedure. A compass error turns the wind's direction by as
    much (the twin's is 2 deg one-sigma per flight, ``SensorSpec.yaw_bias_deg``), and no
    hover tells it apart from the wind; the accelerations of a short translation do: the
    aircraft accelerates where it truly leans, which the GPS sees
    (:mod:`windval.uas.heading`). The pilot pushes the stick one way, lets go, then back,
    in each of ``directions_deg`` (:class:`~.missions.HeadingCheck`); the measurement
    stays as planned and the flight takes off that much earlier.

    Attributes
    ----------
    enabled, kinds
        As :class:`_ManoeuvreSpec`.
    directions_deg : list of float
        Directions of the out-and-back pulses from the nose [deg clockwise]: ``[0, 90]``
        is forward, back, right, left. Fly them away from the instruments: the aircraft
        goes about 30 m out at the defaults.
    stick : float
        Stick deflection of each pulse (fraction of full stick; LOITER flies LOIT_SPEED,
        12.5 m/s, at full stick: 0.45 is about 5.6 m/s).
    hold_s : float
        Length of each pulse's held stick [s].
    rest_s : float
        Sticks centred after each pulse [s].
    settle_s : float
        Hold after the last pulse, before the measurement [s].
    """

    directions_deg: list[float] = Field(default_factory=lambda: [0.0, 90.0], min_length=1)
    stick: float = Field(default=0.45, gt=0.0, le=1.0)
    hold_s: float = Field(default=5.0, ge=1.0, le=30.0)
    rest_s: float = Field(default=6.0, ge=2.0, le=60.0)
    settle_s: float = Field(default=10.0, ge=0.0, le=120.0)


class TwinSpec(_Model):
    """The ``twin:`` section of a campaign file.

    Attributes
    ----------
    atmosphere : AtmosphereSpec
        The campaign day.
    identification_atmosphere : AtmosphereSpec
        The (calm) day of the identification flights.
    airframe : AirframeSpec
        Changes to the default airframe.
    angle_max_deg : float
        ArduCopter ANGLE_MAX [degree].
    heading_deg : float
        Heading the pilot keeps [degree from true north].
    trim_sweep : TrimSweepSpec
        The turn flown before each measurement (on by default; an addition to the 2018
        procedure).
    heading_check : HeadingCheckSpec
        The stick pulses flown after the turn (on by default; an addition too).
    """

    atmosphere: AtmosphereSpec
    identification_atmosphere: AtmosphereSpec | None = None
    airframe: AirframeSpec = AirframeSpec()
    angle_max_deg: float = Field(default=30.0, gt=5.0, le=80.0)
    heading_deg: float = Field(default=300.0, ge=0.0, lt=360.0)
    trim_sweep: TrimSweepSpec = TrimSweepSpec()
    heading_check: HeadingCheckSpec = HeadingCheckSpec()


#: A calm morning: what the identification flights need (w ~ 0 in the seed's words).
CALM_AIR = AtmosphereSpec(
    schedule=[
        ScheduleEntry(
            time="06:00", speed_10m=0.3, direction_10m=200, obukhov_length=80, variability=0.1
        ),
        ScheduleEntry(
            time="12:00", speed_10m=0.5, direction_10m=220, obukhov_length=-500, variability=0.1
        ),
    ],
    turbulence=TurbulenceSpec(intensity_factor=0.5),
)
