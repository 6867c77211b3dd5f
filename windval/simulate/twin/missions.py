"""The seed's missions as pilot legs: hovers, vertical profiles, identification flights.

Each mission becomes a :class:`Mission`: when the log starts (the vehicle armed on the
ground), its legs (:class:`~.flight.Leg`), its duration, and the pilot's excitation sticks
at 50 Hz.  Times are seconds after local midnight.

Hover (the seed's hover table)
    Take off 20 s after arming, climb at 1 m/s to the hover height and hold in LOITER from
    ``start`` to ``end``, then land.
Trim sweep (an addition to the 2018 procedure, :class:`TrimSweep`)
    Before a hover's ``start`` or a profile's climb, a slow constant-rate yaw through full
    circles at the hover height, then a short hold; the flight takes off that much earlier.
    A hover may fly it (and the heading check) after its ``end`` instead, before landing.
Heading check (an addition to the 2018 procedure, :class:`HeadingCheck`)
    After the trim sweep, still before the measurement: in LOITER, the pilot pushes the
    stick one way for a few seconds, lets go (the aircraft brakes and holds), then back the
    other way, and the same in a second direction (forward/back and right/left unless the
    instruments are there).  The accelerations go where the aircraft
    truly leans, whatever its compass says, so the GPS velocity against the attitude gives
    the flight's heading error (:mod:`windval.uas.heading`).
Profile (10 -> 120 m)
    Take off, hold at the bottom height, climb at the profile's ascent rate from ``start``
    to the top height, hold 10 s, descend at the pilot's full-stick descent rate and land
    (LOITER).
Identification (calm air, ALT_HOLD, the pilot's sticks are the inputs)
    At hover: one frequency sweep per axis at 10 m (roll, pitch, yaw, plunge).  At an
    ascent rate: two climbs 10 -> 120 m, a roll sweep during the first and a pitch sweep
    during the second.  The sweeps are pilot-like: a logarithmic chirp 0.1 -> 1.2 Hz with
    ramps at both ends and a slowly wandering amplitude and phase (a human's inputs, not a
    signal generator's).
Drag flight (calm air, ALT_HOLD: :func:`drag_mission`)
    Steady translations at 10 m: the pilot lets go of the position hold, holds the pitch
    stick at a fixed lean forward, then backward, at two leans, then the same on roll, and
    flies back to the take-off point between them.  The airspeed reaches 3-5 m/s, where the
    drag's growth with airspeed shows (a linear drag derivative from the sweeps' 1 m/s does
    not hold in 3-6 m/s of wind); :func:`windval.uas.sysid.drag.fit_drag_curve` fits it.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from windval.simulate.twin.controller import DEFAULT_GAINS
from windval.simulate.twin.flight import MODE_ALT_HOLD, MODE_LOITER, Leg

__all__ = [
    "Mission",
    "TrimSweep",
    "HeadingCheck",
    "hover_mission",
    "profile_mission",
    "identification_mission",
    "drag_mission",
    "sweep",
]

_REC_HZ = 50
_TAKEOFF_S = 20.0
_CLIMB_TO_START = 1.0
_DESCENT = 1.5  # PILOT_SPEED_DN: the pilot's full-stick descent [m/s]


@dataclass
class Mission:
    """One flight as the pilot flies it.

    Attributes
    ----------
    kind : str
        ``hover``, ``profile`` or ``identification``.
    start : float
        Time of arming, the first log sample [s after local midnight].
    legs : list of Leg
        Times relative to ``start``.
    duration : float
        Length of the log [s].
    excitation : numpy.ndarray
        ``(n50, 5)`` stick excitation (roll, pitch, throttle, yaw) and the pilot's horizontal
        hold (1 on, 0 off) at 50 Hz.
    windows : dict
        Name -> (begin, end) [s after local midnight] of the mission's parts (``hover``,
        ``climb``, ``excite_roll`` ...), for the truth file and the tests.
    ascent_rate : float
        The mission's ascent rate [m s-1] (0 for hovers).
    airborne : tuple of float or None
        Planned take-off and touch-down [s after local midnight] (hovers and profiles).
    """

    kind: str
    start: float
    legs: list[Leg]
    duration: float
    excitation: np.ndarray
    windows: dict[str, tuple[float, float]]
    ascent_rate: float = 0.0
    airborne: tuple[float, float] | None = None


def _blank(duration: float) -> np.ndarray:
    """Sticks at rest and the pilot's horizontal hold on (the fifth column) at 50 Hz."""
    out = np.zeros((int(round(duration * _REC_HZ)) + 2, 5))
    out[:, 4] = 1.0
    return out


@dataclass(frozen=True)
class TrimSweep:
    """A constant-rate yaw turn before the measurement (see the module docstring).

    Attributes
    ----------
    duration_s : float
        Length of the turn [s].
    turns : float
        Full circles.
    settle_s : float
        Hold between the turn's end and the measurement [s].
    """

    duration_s: float = 90.0
    turns: float = 6.0
    settle_s: float = 10.0

    @property
    def length(self) -> float:
        """Time the sweep adds to the flight: the turn and the hold after it [s]."""
        return self.duration_s + self.settle_s

    def fly(self, excitation: np.ndarray, t0: float, begin: float) -> tuple[float, float]:
        """Write the yaw stick into ``excitation`` (50 Hz from ``t0``); the turn's window.

        The turn starts at ``begin`` [s]. The stick is the yaw rate over ArduCopter's
        full-stick rate (:data:`~windval.simulate.twin.controller.DEFAULT_GAINS`'
        ``yaw_stick_rate``).
        """
        end = begin + self.duration_s
        rate = 2.0 * math.pi * self.turns / self.duration_s
        stick = rate / DEFAULT_GAINS.yaw_stick_rate
        if not 0.0 < stick <= 1.0:
            raise ValueError(f"a trim sweep of {math.degrees(rate):.1f} deg/s is beyond the stick")
        a = int(round((begin - t0) * _REC_HZ))
        b = int(round((end - t0) * _REC_HZ))
        excitation[a:b, 3] = stick
        return begin, end


@dataclass(frozen=True)
class HeadingCheck:
    """Stick pulses in LOITER before the measurement (see the module docstring).

    For each direction (from the nose, clockwise), out and back: a ramp of the stick to
    ``stick`` over ``ramp_s``, held ``hold_s``, ramped back, then ``rest_s`` with the sticks
    centred (LOITER brakes and holds where it stopped); the return pulse brings the
    aircraft back. The pulses end ``settle_s`` before the measurement.

    Attributes
    ----------
    directions_deg : tuple of float
        Directions of the out pulses from the nose [deg clockwise]: ``(0, 90)`` is forward,
        back, right, left. Chosen away from the instruments (the aircraft flies about
        ``LOIT_SPEED x stick x (hold_s + ramp_s)`` out, 30 m at the defaults).
    stick : float
        Stick deflection of a pulse (fraction of full stick: LOIT_SPEED x ``stick`` m/s).
    ramp_s, hold_s, rest_s, settle_s : float
        Durations [s].
    """

    directions_deg: tuple[float, ...] = (0.0, 90.0)
    stick: float = 0.45
    ramp_s: float = 1.0
    hold_s: float = 5.0
    rest_s: float = 6.0
    settle_s: float = 10.0

    @property
    def pulses(self) -> list[tuple[float, float]]:
        """(roll, pitch) stick of each pulse, out and back per direction."""
        out = []
        for d in self.directions_deg:
            a = math.radians(d)
            roll, pitch = self.stick * math.sin(a), -self.stick * math.cos(a)
            out += [(roll, pitch), (-roll, -pitch)]
        return out

    @property
    def length(self) -> float:
        """Time the check adds to the flight: the pulses and the hold after them [s]."""
        return 2 * len(self.directions_deg) * self._one + self.settle_s

    @property
    def _one(self) -> float:
        return 2 * self.ramp_s + self.hold_s + self.rest_s

    def fly(self, excitation: np.ndarray, t0: float, begin: float) -> tuple[float, float]:
        """Write the roll and pitch sticks into ``excitation`` (50 Hz from ``t0``); the window.

        The first pulse starts at ``begin`` [s].

        Raises
        ------
        ValueError
            For a deflection outside (0, 1].
        """
        if not 0.0 < self.stick <= 1.0:
            raise ValueError(f"a heading-check stick of {self.stick:g} is outside (0, 1]")
        t = np.arange(excitation.shape[0]) / _REC_HZ + t0
        pulses = self.pulses
        for i, (roll, pitch) in enumerate(pulses):
            b = begin + i * self._one
            e = b + 2 * self.ramp_s + self.hold_s
            edge = np.where(
                (t >= b) & (t <= e), np.clip(np.minimum(t - b, e - t) / self.ramp_s, 0, 1), 0
            )
            excitation[:, 0] += roll * edge
            excitation[:, 1] += pitch * edge
        return begin, begin + len(pulses) * self._one


def _length(trim_sweep: TrimSweep | None, check: HeadingCheck | None) -> float:
    """Time the sweep and the check add to a flight [s]."""
    return sum(m.length for m in (trim_sweep, check) if m is not None)


def _lead(height: float, trim_sweep: TrimSweep | None, check: HeadingCheck | None) -> float:
    """Time from arming to the measurement: take-off, climb, the sweep and the check."""
    return _TAKEOFF_S + height / _CLIMB_TO_START + 25.0 + _length(trim_sweep, check)


def _fly_manoeuvres(
    excitation: np.ndarray,
    windows: dict[str, tuple[float, float]],
    t0: float,
    begin: float,
    trim_sweep: TrimSweep | None,
    check: HeadingCheck | None,
) -> None:
    """Fly the trim sweep, then the heading check, from ``begin``."""
    if trim_sweep is not None:
        windows["trim_sweep"] = trim_sweep.fly(excitation, t0, begin)
        begin += trim_sweep.length
    if check is not None:
        windows["heading_check"] = check.fly(excitation, t0, begin)


def hover_mission(
    start: float,
    end: float,
    height: float = 10.0,
    trim_sweep: TrimSweep | None = None,
    heading_check: HeadingCheck | None = None,
    *,
    after: Collection[str] = (),
) -> Mission:
    """A LOITER hover at ``height`` [m] from ``start`` to ``end`` [s after local midnight].

    With ``trim_sweep``, the turn is flown at ``height`` before ``start``; with
    ``heading_check``, its pulses after the turn. A manoeuvre named in ``after``
    (``"trim_sweep"``, ``"heading_check"``) is flown after the measurement instead, from
    ``end``, and the descent waits for it.
    """
    if end <= start:
        raise ValueError("a hover needs end > start")
    if unknown := set(after) - {"trim_sweep", "heading_check"}:
        raise ValueError(f"no manoeuvre {sorted(unknown)} to fly after a hover")
    sweep_after, check_after = "trim_sweep" in after, "heading_check" in after
    first = (None if sweep_after else trim_sweep, None if check_after else heading_check)
    last = (trim_sweep if sweep_after else None, heading_check if check_after else None)
    t0 = start - _lead(height, *first)
    land = end + _length(*last)
    legs = [
        Leg(0.0, 0.0, _TAKEOFF_S, MODE_LOITER),
        Leg(height, _CLIMB_TO_START, land - t0, MODE_LOITER),
        Leg(0.0, _DESCENT, 0.0, MODE_LOITER),
    ]
    duration = land - t0 + height / _DESCENT + 20.0
    excitation = _blank(duration)
    windows = {"hover": (start, end)}
    _fly_manoeuvres(excitation, windows, t0, start - _length(*first), *first)
    _fly_manoeuvres(excitation, windows, t0, end, *last)
    airborne = (t0 + _TAKEOFF_S, land + height / _DESCENT)
    return Mission("hover", t0, legs, duration, excitation, windows, airborne=airborne)


def profile_mission(
    start: float,
    ascent_rate: float,
    bottom: float = 10.0,
    top: float = 120.0,
    trim_sweep: TrimSweep | None = None,
    heading_check: HeadingCheck | None = None,
) -> Mission:
    """A profile ``bottom`` -> ``top`` [m] at ``ascent_rate`` [m s-1], climbing at ``start``.

    With ``trim_sweep``, the turn is flown at ``bottom`` before ``start``; with
    ``heading_check``, its pulses after the turn.
    """
    if ascent_rate <= 0 or top <= bottom:
        raise ValueError("a profile needs ascent_rate > 0 and top > bottom")
    lead = _lead(bottom, trim_sweep, heading_check)
    t0 = start - lead
    climb = (top - bottom) / ascent_rate
    t_top = lead + climb + 2.0
    legs = [
        Leg(0.0, 0.0, _TAKEOFF_S, MODE_LOITER),
        Leg(bottom, _CLIMB_TO_START, lead, MODE_LOITER),
        Leg(top, ascent_rate, t_top + 10.0, MODE_LOITER),
        Leg(0.0, _DESCENT, 0.0, MODE_LOITER),
    ]
    duration = t_top + 10.0 + top / _DESCENT + 25.0
    windows = {"climb": (start, start + climb), "top": (t0 + t_top, t0 + t_top + 10.0)}
    excitation = _blank(duration)
    begin = start - _length(trim_sweep, heading_check)
    _fly_manoeuvres(excitation, windows, t0, begin, trim_sweep, heading_check)
    airborne = (t0 + _TAKEOFF_S, t0 + t_top + 10.0 + top / _DESCENT)
    return Mission(
        "profile", t0, legs, duration, excitation, windows, ascent_rate, airborne=airborne
    )


def sweep(
    t: np.ndarray,
    begin: float,
    end: float,
    amplitude: float,
    rng: np.random.Generator,
    f0: float = 0.1,
    f1: float = 1.2,
    ramp: float = 2.0,
) -> np.ndarray:
    """A pilot-like logarithmic frequency sweep between ``begin`` and ``end`` [s] (0 outside).

    The amplitude wanders by about 20 % and the phase by about 0.3 rad over a few seconds,
    as a pilot's inputs do.
    """
    span = end - begin
    tau = np.clip((t - begin) / span, 0.0, 1.0)
    k = math.log(f1 / f0)
    phase = 2 * math.pi * f0 * span / k * (np.exp(k * tau) - 1.0)
    jitter = _wander(t, rng, 4.0)
    wobble = 1.0 + 0.2 * _wander(t, rng, 6.0)
    edge = np.clip(np.minimum(t - begin, end - t) / ramp, 0.0, 1.0)
    taper = np.sin(0.5 * math.pi * edge) ** 2
    out = amplitude * wobble * taper * np.sin(phase + 0.3 * jitter)
    return np.where((t >= begin) & (t <= end), out, 0.0)


def _wander(t: np.ndarray, rng: np.random.Generator, period: float) -> np.ndarray:
    """A smooth unit-variance random signal with a time scale ``period`` [s]."""
    f = rng.uniform(0.5, 1.5, 6) / period
    ph = rng.uniform(0, 2 * math.pi, 6)
    return np.sum(np.cos(2 * math.pi * f[:, None] * t[None, :] + ph[:, None]), 0) / math.sqrt(3)


def _held_at(height: float, t_end: float) -> tuple[list[Leg], float]:
    """ALT_HOLD legs of a flight held at ``height`` until ``t_end``, and its log length."""
    legs = [
        Leg(0.0, 0.0, _TAKEOFF_S, MODE_ALT_HOLD),
        Leg(height, _CLIMB_TO_START, t_end, MODE_ALT_HOLD),
        Leg(0.0, _DESCENT, 0.0, MODE_ALT_HOLD),
    ]
    return legs, t_end + height / _DESCENT + 25.0


def identification_mission(
    start: float,
    ascent_rate: float,
    rng: np.random.Generator,
    *,
    height: float = 10.0,
    top: float = 120.0,
    lean_deg: float = 6.0,
    angle_max_deg: float = 30.0,
) -> Mission:
    """A system-identification flight in ALT_HOLD with sinusoidal stick sweeps.

    Parameters
    ----------
    start : float
        Time of the first sweep [s after local midnight].
    ascent_rate : float
        0 for the hover flight (sweeps on roll, pitch, yaw and plunge at ``height``), else
        the rate of the two climbs (roll sweep in the first, pitch in the second).
    rng : numpy.random.Generator
        Draws the pilot's irregularity.
    lean_deg : float
        Sweep amplitude on roll and pitch [deg of lean].
    """
    lead = _TAKEOFF_S + height / _CLIMB_TO_START + 25.0
    t0 = start - lead
    stick = lean_deg / angle_max_deg
    if ascent_rate <= 0:
        parts = [("excite_roll", 0), ("excite_pitch", 1), ("excite_yaw", 3), ("excite_plunge", 2)]
        amp = {0: stick, 1: stick, 3: 0.25, 2: 0.35}
        t_end = lead + 4 * 70.0
        legs, duration = _held_at(height, t_end)
        exc = _blank(duration)
        t = np.arange(exc.shape[0]) / _REC_HZ
        windows = {}
        for i, (name, axis) in enumerate(parts):
            b = lead + i * 70.0 + 5.0
            e = b + 60.0
            exc[:, axis] += sweep(t, b, e, amp[axis], rng)
            windows[name] = (t0 + b, t0 + e)
        return Mission("identification", t0, legs, duration, exc, windows, 0.0)
    climb = (top - height) / ascent_rate
    down = (top - height) / _DESCENT + 15.0
    c1 = lead
    c2 = c1 + climb + 5.0 + down
    legs = [
        Leg(0.0, 0.0, _TAKEOFF_S, MODE_ALT_HOLD),
        Leg(height, _CLIMB_TO_START, c1, MODE_ALT_HOLD),
        Leg(top, ascent_rate, c1 + climb + 5.0, MODE_ALT_HOLD),
        Leg(height, _DESCENT, c2, MODE_ALT_HOLD),
        Leg(top, ascent_rate, c2 + climb + 5.0, MODE_ALT_HOLD),
        Leg(0.0, _DESCENT, 0.0, MODE_ALT_HOLD),
    ]
    duration = c2 + climb + 5.0 + top / _DESCENT + 25.0
    exc = _blank(duration)
    t = np.arange(exc.shape[0]) / _REC_HZ
    margin = min(5.0, 0.1 * climb)
    windows = {}
    for name, axis, c in (("excite_roll", 0, c1), ("excite_pitch", 1, c2)):
        b, e = c + margin, c + climb - margin
        exc[:, axis] += sweep(t, b, e, stick, rng, ramp=min(2.0, 0.2 * (e - b)))
        windows[name] = (t0 + b, t0 + e)
    windows["climb_1"] = (t0 + c1, t0 + c1 + climb)
    windows["climb_2"] = (t0 + c2, t0 + c2 + climb)
    return Mission("identification", t0, legs, duration, exc, windows, ascent_rate)


def drag_mission(
    start: float,
    rng: np.random.Generator,
    *,
    height: float = 10.0,
    leans_deg: tuple[float, ...] = (3.0, 5.0),
    hold_s: float = 20.0,
    ramp_s: float = 4.0,
    return_s: float = 25.0,
    angle_max_deg: float = 30.0,
) -> Mission:
    """A drag flight: steady translations in calm air at fixed leans (ALT_HOLD).

    Per axis (pitch, then roll) and lean: the pilot lets go of the position hold, ramps the
    stick to the lean over ``ramp_s``, holds it ``hold_s`` (the aircraft accelerates until
    its drag balances the lean: 3-5 m/s), ramps back, then flies back to the take-off point
    for ``return_s``; the same the other way.  The held lean wanders by about 5 % (a pilot).

    Parameters
    ----------
    start : float
        Time of the first translation [s after local midnight].
    rng : numpy.random.Generator
        Draws the pilot's irregularity.
    leans_deg : tuple of float
        The leans held [deg].
    angle_max_deg : float
        ANGLE_MAX, the lean of a full stick [deg].

    Examples
    --------
    >>> m = drag_mission(7 * 3600.0, np.random.default_rng(0))
    >>> m.kind, sorted(m.windows)[:2]
    ('identification', ['translate_pitch_-3', 'translate_pitch_-5'])
    """
    lead = _TAKEOFF_S + height / _CLIMB_TO_START + 25.0
    t0 = start - lead
    one = 2 * ramp_s + hold_s + return_s
    parts = [(axis, sign * lean) for axis in (1, 0) for lean in leans_deg for sign in (1, -1)]
    t_end = lead + len(parts) * one
    legs, duration = _held_at(height, t_end)
    exc = _blank(duration)
    t = np.arange(exc.shape[0]) / _REC_HZ
    windows = {}
    for i, (axis, lean) in enumerate(parts):
        b = lead + i * one
        e = b + 2 * ramp_s + hold_s
        edge = np.clip(np.minimum(t - b, e - t) / ramp_s, 0.0, 1.0)
        level = lean / angle_max_deg * (1.0 + 0.05 * _wander(t, rng, 8.0))
        inside = (t >= b) & (t <= e)
        exc[:, axis] += np.where(inside, level * edge, 0.0)
        exc[inside, 4] = 0.0
        name = f"translate_{'pitch' if axis == 1 else 'roll'}_{lean:+g}".replace("+", "")
        windows[name] = (t0 + b, t0 + e)
    return Mission("identification", t0, legs, duration, exc, windows, 0.0)
