"""Aircraft descriptors: identified multirotor models with their conventions.

An aircraft descriptor is a YAML file in ``instruments/`` (one per aircraft and model
identification) that holds everything the wind estimator needs to know about a vehicle:
make and model, the conventions the model was identified in (state and input order,
frame, input definitions, trim), the sub-model parameters with standard errors per
ascent rate, observer defaults and the envelope in which the models are valid.

The same schema is written by calibration and system identification
(:func:`save_aircraft`), so it is deliberately general: a list of ascent rates, each with
any subset of the known parameters (a parameter that is absent is structurally zero), and
an optional ``shared`` block for parameters that do not depend on the ascent rate
(a rate entry overrides a shared parameter of the same name).

Every number carries its units (``{value: ..., se: ..., units: ...}``); units are
checked against the dimension each parameter must have and converted to SI (angles in
radians) by :meth:`Quantity.si`.
"""

from __future__ import annotations

import datetime
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from windval.config.units import parse_units
from windval.config.yamlfile import descriptor_dirs, find_descriptor, load_yaml, validation_error
from windval.errors import ConfigError

__all__ = [
    "PARAMETER_DIMENSIONS",
    "STATE_ORDER",
    "INPUT_ORDER",
    "Quantity",
    "ParameterCorrelation",
    "ParameterSet",
    "RateModel",
    "InputDefinition",
    "Conventions",
    "ObserverDefaults",
    "Envelope",
    "TiltCalibration",
    "DragCurve",
    "Source",
    "Aircraft",
    "load_aircraft",
    "save_aircraft",
    "available_aircraft",
    "parse_units",
]

#: State order of the 12-state model (the seed paper's order).
STATE_ORDER: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
#: Input order (ArduPilot RC channels 1..4).
INPUT_ORDER: tuple[str, ...] = ("d_roll", "d_pitch", "d_plunge", "d_yaw")

# Dimensions as exponents of the SI base units m, s, kg (angles are dimensionless; a
# "deg" is converted to radians).  Control derivatives are "per unit input": per radian
# of commanded lean angle (roll, pitch) or per unit of normalised stick (plunge, yaw).
_M_S2 = {"m": 1, "s": -2}
_S1 = {"s": -1}
_S2 = {"s": -2}
#: Dimension every known model parameter must have.
PARAMETER_DIMENSIONS: dict[str, dict[str, int]] = {
    "X_theta": _M_S2,
    "X_u": _S1,
    "M_theta": _S2,
    "M_q": _S1,
    "M_delta": _S2,
    "Y_phi": _M_S2,
    "Y_v": _S1,
    "L_phi": _S2,
    "L_p": _S1,
    "L_delta": _S2,
    "Z_w": _S1,
    "Z_delta": _M_S2,
    "N_psi": _S2,
    "N_r": _S1,
    "N_delta": _S2,
    # rotor terms (windval sysid; not in the paper): blade flapping turns a velocity through
    # the rotors into a pitching (M_u, nose up for forward air speed) or rolling (L_v) moment
    "M_u": {"m": -1, "s": -1},
    "L_v": {"m": -1, "s": -1},
    # dead time of each command (windval sysid; not in the paper)
    "tau_roll": {"s": 1},
    "tau_pitch": {"s": 1},
    "tau_plunge": {"s": 1},
    "tau_yaw": {"s": 1},
}
_SIGMA_DIMENSIONS: dict[str, dict[str, int]] = {
    "x": {"m": 1},
    "y": {"m": 1},
    "z": {"m": 1},
    "phi": {},
    "theta": {},
    "psi": {},
    "Vx": {"m": 1, "s": -1},
    "Vy": {"m": 1, "s": -1},
    "Vz": {"m": 1, "s": -1},
    "p": _S1,
    "q": _S1,
    "r": _S1,
}
_PSD_DIMENSIONS: dict[str, dict[str, int]] = {
    "position": {"m": 2, "s": -1},
    "attitude": _S1,
    "velocity": {"m": 2, "s": -3},
    "rates": {"s": -3},
}
_RMSE_DIMENSIONS: dict[str, dict[str, int]] = {
    "u": {"m": 1, "s": -1},
    "v": {"m": 1, "s": -1},
    "w": {"m": 1, "s": -1},
    "p": _S1,
    "q": _S1,
    "r": _S1,
    "phi": {},
    "theta": {},
    "psi": {},
}
_SPEED = {"m": 1, "s": -1}
_TIME = {"s": 1}

# ---------------------------------------------------------------------------------------
# units

# Unit strings are parsed by pint (windval.config.units.parse_units).


def _dims_text(dims: dict[str, int]) -> str:
    return " ".join(f"{k}{v if v != 1 else ''}" for k, v in sorted(dims.items())) or "1"


# ---------------------------------------------------------------------------------------
# schema


class _Base(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Quantity(_Base):
    """A number with units and, optionally, a standard error.

    Attributes
    ----------
    value : float
        The value, in ``units``.
    se : float or None
        One-sigma standard error, in ``units`` (None when not known).
    units : str
        Unit string understood by :func:`windval.config.units.parse_units` (pint).
    note : str or None
        Free text (e.g. where the value comes from).
    """

    value: float
    se: float | None = Field(default=None, ge=0)
    units: str
    note: str | None = None

    def si(self, dims: dict[str, int] | None = None) -> float:
        """Return the value in SI units (radians for angles).

        Parameters
        ----------
        dims : dict, optional
            Expected dimension (exponents of m, s, kg); checked when given.

        Raises
        ------
        ValueError
            If the units cannot be parsed or have the wrong dimension.
        """
        factor, got = parse_units(self.units)
        if dims is not None and got != dims:
            raise ValueError(
                f"units {self.units!r} have dimension {_dims_text(got)}, "
                f"expected {_dims_text(dims)}"
            )
        return self.value * factor

    def se_si(self, dims: dict[str, int] | None = None) -> float | None:
        """Return the standard error in SI units, or None when unknown."""
        if self.se is None:
            return None
        factor, _ = parse_units(self.units)
        if dims is not None:
            self.si(dims)
        return self.se * factor


class ParameterCorrelation(_Base):
    """Correlation matrix of some parameters of one block (from system identification).

    With the parameters' standard errors it gives their covariance, which the estimator
    propagates into the systematic error of the wind (``X_theta`` and ``X_u`` are
    strongly correlated, so their ratio is better known than either SE suggests).

    Attributes
    ----------
    parameters : list of str
        Names, in the order of the matrix.
    matrix : list of list of float
        Symmetric, unit diagonal, entries in [-1, 1].
    """

    parameters: list[str]
    matrix: list[list[float]]

    def value(self, a: str, b: str) -> float:
        """Correlation of two parameters (0 if either is not listed)."""
        if a == b:
            return 1.0
        if a not in self.parameters or b not in self.parameters:
            return 0.0
        return float(self.matrix[self.parameters.index(a)][self.parameters.index(b)])


class ParameterSet(_Base):
    """Model parameters and validation errors of one flight condition (or shared).

    Attributes
    ----------
    parameters : dict of str to Quantity
        Parameter name (see :data:`PARAMETER_DIMENSIONS`) to value with SE and units.
    validation_rmse : dict of str to Quantity
        Model-validation RMSE per output (u, v, w, p, q, r, ...), as published.
    correlation : ParameterCorrelation or None
        Correlation of the parameters' estimation errors (system identification).
    """

    parameters: dict[str, Quantity] = Field(default_factory=dict)
    validation_rmse: dict[str, Quantity] = Field(default_factory=dict)
    correlation: ParameterCorrelation | None = None


class RateModel(ParameterSet):
    """Parameters identified at one steady ascent rate.

    Attributes
    ----------
    ascent_rate : Quantity
        Equilibrium climb rate, positive up (m/s).
    notes : str or None
        Free text (identification runs, data used).
    drag_reference_airspeed : Quantity or None
        The airspeed the rate's drag derivatives were identified at (m/s): ``E[|V_a| u^2] /
        E[u^2]`` over the identification manoeuvres (``windval sysid``); with a drag curve,
        ``|X_u| = k_1 + k_2`` times it (:mod:`windval.uas.drag`).  None: ``|V_z|`` (the
        small-perturbation derivative).
    """

    ascent_rate: Quantity
    notes: str | None = None
    drag_reference_airspeed: Quantity | None = None


class InputDefinition(_Base):
    """Definition of one model input (what ``delta`` is and where it comes from)."""

    definition: str
    units: str
    source: str | None = None
    range: list[float] | None = None


class Conventions(_Base):
    """Conventions the model was identified in.

    Attributes
    ----------
    state_order : list of str
        Must be ``[x y z phi theta psi u v w p q r]``.
    input_order : list of str
        Must be ``[d_roll d_pitch d_plunge d_yaw]``.
    frame : {"heading", "body"}
        Frame of the velocity states: ``heading`` = NED rotated by the heading only (the
        published sub-model structure, ``xdot = u``), ``body`` = body axes (adds the
        ``-V_z theta`` and ``+V_z phi`` kinematic terms when climbing).
    velocity : {"air_relative"}
        Velocity states are air-relative; measured (inertial) velocity = u + wind.
    axes : str
        Axis convention (NED world, FRD body; phi > 0 right wing down, theta > 0 nose
        up, psi > 0 clockwise seen from above, w > 0 down).
    inputs : dict of str to InputDefinition
        Definition and units of each input.
    attitude_trim : dict of str to Quantity
        Attitude equilibrium (calm-air level: zero); never the segment mean.
    """

    state_order: list[str]
    input_order: list[str]
    frame: Literal["heading", "body"] = "heading"
    velocity: Literal["air_relative"] = "air_relative"
    axes: str = "NED world, FRD body"
    inputs: dict[str, InputDefinition] = Field(default_factory=dict)
    attitude_trim: dict[str, Quantity] = Field(default_factory=dict)


class ObserverDefaults(_Base):
    """Default observer tuning for this aircraft.

    Attributes
    ----------
    measurement_sigma : dict of str to Quantity
        One-sigma measurement noise per output (x y z phi theta psi Vx Vy Vz p q r).
    process_psd : dict of str to Quantity
        Continuous process-noise PSD per state group (position, attitude, velocity,
        rates).
    wind_time_constant : Quantity
        The tuning knob: 63 % time (s) of the horizontal wind estimate's step response
        on the longitudinal axis of the lowest-ascent-rate model, on the data grid.
        The wind random-walk PSD ``q_W`` is computed from it.
    wind_psd : Quantity or None
        Explicit ``q_W`` ((m/s)^2/s, "m2 s-3"); overrides ``wind_time_constant``.
    wind_vertical_ratio : float
        Vertical wind PSD as a fraction of ``q_W``.
    initial_wind_sigma : Quantity or None
        If given, the initial wind standard deviation (m/s) (inflates the steady-state
        covariance when the static-inversion start is not trusted).
    climb_rate_smoothing : Quantity
        Length of the centred moving average applied to the climb rate before model
        scheduling (s).
    schedule_hysteresis : Quantity
        Hysteresis of the model scheduling (m/s): a switch happens only once the
        smoothed climb rate is this far past the midpoint between two model rates.
    switch_transient : float
        Samples within this many wind time constants (t63 of the new model) after a model
        switch are flagged.
    """

    measurement_sigma: dict[str, Quantity]
    process_psd: dict[str, Quantity]
    wind_time_constant: Quantity
    wind_psd: Quantity | None = None
    wind_vertical_ratio: float = Field(default=0.1, gt=0)
    initial_wind_sigma: Quantity | None = None
    climb_rate_smoothing: Quantity
    schedule_hysteresis: Quantity
    switch_transient: float = Field(default=3.0, ge=0)

    def measurement_sigma_si(self) -> dict[str, float]:
        """Measurement sigmas in SI (rad, rad/s, m, m/s) by output name."""
        return {k: q.si(_SIGMA_DIMENSIONS[k]) for k, q in self.measurement_sigma.items()}

    def process_psd_si(self) -> dict[str, float]:
        """Process-noise PSDs in SI by state group."""
        return {k: q.si(_PSD_DIMENSIONS[k]) for k, q in self.process_psd.items()}


class Envelope(_Base):
    """Limits within which the identified models are used without a flag.

    Attributes
    ----------
    climb_rate_min, climb_rate_max : Quantity
        Smoothed climb rates outside this range have no model (m/s, positive up).
    max_tilt : Quantity
        Linear range of the attitude.
    max_ground_speed : Quantity or None
        Largest horizontal ground speed of the identification flights (m/s): the models
        are closed-loop position-hold models; beyond it the vehicle translates under
        its navigation controller and the wind estimate is not valid (flagged
        ``translation``).  Default :data:`DEFAULT_MAX_GROUND_SPEED` when absent.
    """

    climb_rate_min: Quantity
    climb_rate_max: Quantity
    max_tilt: Quantity
    max_ground_speed: Quantity | None = None

    def max_ground_speed_si(self) -> float:
        """The ground-speed limit in m/s (the default when the descriptor has none)."""
        if self.max_ground_speed is None:
            return DEFAULT_MAX_GROUND_SPEED
        return self.max_ground_speed.si(_SPEED)


#: Ground-speed limit of descriptors without ``envelope.max_ground_speed`` (m/s): the
#: speed above which the state segmentation calls a level segment a translation.
DEFAULT_MAX_GROUND_SPEED = 1.5


class TiltCalibration(_Base):
    """Calibration of the tilt method: speed = a*sqrt(tan(tilt)) + b or a*tilt + b.

    Attributes
    ----------
    curve : {"sqrt_tan", "linear"}
        Calibration curve; tilt in radians.
    a, b : Quantity
        Curve coefficients (``a`` in m/s for ``sqrt_tan``, m/s per rad for ``linear``;
        ``b`` in m/s).
    source : str or None
        Where the calibration comes from.
    average_s : float or None
        Averaging window of the fit [s]: ``residual_sigma`` is the scatter of window means
        of this length.
    residual_sigma : Quantity or None
        Scatter of the window errors at ``average_s`` [m/s] (turbulence sampling and
        aircraft noise): the half-width about zero that holds 68.27 % of them
        (:func:`windval.uas.calibration.stats.interval_sigma`; of the tilt method's own
        window errors on the calibration flights, or of a one-log fit's residuals), so that
        ±1 SE covers what it claims: the random part of a tilt estimate's error.
    residual_floor : Quantity or None
        With ``residual_relative``, the scatter's growth with the wind [m/s]:
        ``sigma(U) = sqrt(floor² + (relative U)²)`` at the estimate's speed ``U``, its shape
        from the slower and the faster half of the windows (turbulence grows with the
        wind), its size such that ±1 ``sigma(U)`` holds 68.27 % of the window errors.
        None: ``residual_sigma`` at every speed.
    residual_relative : float or None
        The part of the scatter proportional to the wind speed (dimensionless).
    filter_error_scale : float or None
        DRBWindPro's random error over its filter's own, measured on the calibration
        flights (the half-width holding 68.27 % of its window errors in units of the
        filter's window random error): the filter's random covariance is scaled by its
        square.  None: not
        measured (the filter's own random error).
    ab_correlation : float or None
        Correlation of the ``a`` and ``b`` estimates (with their SEs, the parameters'
        covariance: the systematic part).
    level_sigma : Quantity or None
        Standard error of the attitude's level from one day (flight, battery, IMU
        calibration) to another [angle]: a systematic error ``a·dx/dtilt·σ`` of a tilt
        estimate on a day the calibration did not fly, which no single day's fit can see
        (the Crowe Solo's two days differ by 0.42° in a common-slope fit).  Assumed, unless
        the calibration's flights span several days (then measured, as
        ``flight_level_sigma``).
    flight_level_sigma : Quantity or None
        The level error from one flight to another on the calibration's own days [angle]:
        the scatter of the calibration flights' mean errors beyond their random part,
        measured (:func:`windval.uas.calibration.calibrate_flights`).  It replaces
        ``level_sigma`` for a flight on one of ``dates`` (:meth:`for_days`).  None: not
        measured (``level_sigma`` on every day).
    dates : list of datetime.date
        The UTC days of the calibration's data (empty: not recorded, e.g. a hand-written
        curve; every flight then gets ``level_sigma``).
    climb_rate_min, climb_rate_max : Quantity or None
        Range of smoothed climb rates of the calibration data [m/s]; tilt estimates
        outside it are flagged ``outside_envelope``.
    max_tilt : Quantity or None
        Largest window-mean tilt of the calibration data; beyond it the curve is
        extrapolated (flagged ``tilt_beyond_linear_range``).
    models_follow : bool
        True when the models' steady airspeed is this curve's (``windval calibrate`` with
        calibrated model gains: one truth per aircraft, :func:`windval.uas.drag.curve_airspeed`):
        the steady inversion and DRBWindPro then read the tilt method's speed at steady
        state.  False (a published or hand-written curve): the models keep their own drag.
    calibrated, assumed : list of str
        What this calibration measured, and what the descriptor still takes from its base
        (published or assumed values) without a system identification.
    """

    curve: Literal["sqrt_tan", "linear"]
    a: Quantity
    b: Quantity
    source: str | None = None
    average_s: float | None = Field(default=None, gt=0)
    residual_sigma: Quantity | None = None
    residual_floor: Quantity | None = None
    residual_relative: float | None = Field(default=None, ge=0)
    filter_error_scale: float | None = Field(default=None, gt=0)
    ab_correlation: float | None = Field(default=None, ge=-1, le=1)
    level_sigma: Quantity | None = None
    flight_level_sigma: Quantity | None = None
    # ISO strings in YAML: the one field parsed leniently
    dates: list[Annotated[datetime.date, Field(strict=False)]] = Field(default_factory=list)
    climb_rate_min: Quantity | None = None
    climb_rate_max: Quantity | None = None
    max_tilt: Quantity | None = None
    models_follow: bool = False
    calibrated: list[str] = Field(default_factory=list)
    assumed: list[str] = Field(default_factory=list)

    def parameter_variance(self, x: np.ndarray) -> np.ndarray:
        """The variance of the curve's speed from its parameters' errors at the regressor
        ``x`` (``tilt`` or ``sqrt(tan(tilt))``): ``x² σ_a² + σ_b² + 2 x ρ σ_a σ_b`` [m²/s²],
        at least 0 (unknown SEs and correlation count as 0)."""
        sa, sb = self.a.se_si() or 0.0, self.b.se_si() or 0.0
        rho = self.ab_correlation or 0.0
        x = np.asarray(x, dtype=float)
        return np.maximum(x**2 * sa**2 + sb**2 + 2 * x * rho * sa * sb, 0.0)

    def for_days(self, days: Iterable[datetime.date]) -> tuple[TiltCalibration, str | None]:
        """This calibration for a flight on ``days`` (its UTC dates), and a note.

        On the calibration's own days (every one of ``days`` among :attr:`dates`) a flight's
        level error is the flight-to-flight one the calibration measured
        (:attr:`flight_level_sigma`, which then becomes :attr:`level_sigma`); on any other
        day, or without recorded dates or a measured flight-to-flight level, it is the
        day-to-day :attr:`level_sigma`.

        Parameters
        ----------
        days : iterable of datetime.date
            The flight's UTC dates (empty: unknown, the day-to-day level).

        Returns
        -------
        (TiltCalibration, str or None)
            The calibration to estimate with (this one, or a copy), and a note saying which
            level error applies (None without a level error).

        Examples
        --------
        >>> import datetime
        >>> tc = TiltCalibration(curve="linear", a=Quantity(value=44.0, units="m/s/rad"),
        ...     b=Quantity(value=0.3, units="m/s"), dates=[datetime.date(2026, 5, 1)],
        ...     level_sigma=Quantity(value=0.5, units="degree"),
        ...     flight_level_sigma=Quantity(value=0.02, units="degree"))
        >>> tc.for_days([datetime.date(2026, 5, 1)])[0].level_sigma.value
        0.02
        >>> tc.for_days([datetime.date(2026, 5, 2)])[0].level_sigma.value
        0.5
        """
        days = sorted(set(days))
        if self.level_sigma is None and self.flight_level_sigma is None:
            return self, None
        own = bool(days) and bool(self.dates) and set(days) <= set(self.dates)
        if own and self.flight_level_sigma is not None:
            q = self.flight_level_sigma
            note = (
                f"level error {q.value:.3g} {q.units} (the flight-to-flight level the "
                "calibration measured: the flight is on one of its days)"
            )
            return self.model_copy(update={"level_sigma": q}), note
        q = self.level_sigma
        if q is None:
            return self, None
        why = (
            "no calibration days recorded"
            if not self.dates
            else "the flight's day is unknown"
            if not days
            else "the flight is on a day the calibration did not fly"
            if not own
            else "no flight-to-flight level measured"
        )
        return self, f"level error {q.value:.3g} {q.units} (day to day: {why})"

    def window_sigma(self, speed: np.ndarray) -> np.ndarray:
        """The random error of a window mean at each speed.

        Parameters
        ----------
        speed : ndarray
            The estimate's wind speed ``U`` [m/s].

        Returns
        -------
        ndarray
            ``sqrt(floor² + (relative U)²)`` [m/s], or ``residual_sigma`` without the
            growth; NaN where ``speed`` is not finite (and everywhere without
            ``residual_sigma``).
        """
        u = np.asarray(speed, dtype=float)
        if self.residual_sigma is None:
            return np.full(u.shape, np.nan)
        if self.residual_floor is None or self.residual_relative is None:
            return np.where(np.isfinite(u), self.residual_sigma.si(), np.nan)
        return np.hypot(self.residual_floor.si(), self.residual_relative * u)


class DragCurve(_Base):
    """The drag's growth with airspeed (:mod:`windval.uas.drag`).

    Attributes
    ----------
    quadratic : Quantity
        ``k_2`` [m-1]: the horizontal drag acceleration is ``-(k_1 + k_2 |V_a|) u_a`` along
        each body axis (parasitic drag ``c_D |V_a| V_a / m``).
    linear : Quantity or None
        ``k_1`` of the same fit [s-1] (a check on the models' ``X_u``, not used).
    max_airspeed : Quantity or None
        Largest airspeed of the fit's data (99th percentile) [m/s]: beyond it the curve is
        extrapolated.
    source : str or None
        Where the curve comes from (the flights, or an assumption).
    """

    quadratic: Quantity
    linear: Quantity | None = None
    max_airspeed: Quantity | None = None
    source: str | None = None


class Source(_Base):
    """Bibliographic source of the model."""

    reference: str
    doi: str | None = None
    url: str | None = None
    notes: str | None = None


class Aircraft(_Base):
    """An aircraft descriptor (see the module docstring).

    Use :meth:`parameters` to get the merged parameter set of one ascent rate and
    :attr:`ascent_rates` for the rates available.
    """

    schema_version: Literal[1] = 1
    kind: Literal["aircraft"] = "aircraft"
    name: str
    make: str
    model: str
    autopilot: str | None = None
    firmware: str | None = None
    mass: Quantity
    description: str | None = None
    conventions: Conventions
    shared: ParameterSet | None = None
    rates: list[RateModel] = Field(min_length=1)
    observer: ObserverDefaults
    envelope: Envelope
    tilt_calibration: TiltCalibration | None = None
    drag: DragCurve | None = None
    source: Source
    warning: str | None = None
    history: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _semantic(self, info: ValidationInfo) -> Aircraft:
        if info.context and info.context.get("defer_checks"):
            return self
        problems = list(self.problems())
        if problems:
            loc, msg = problems[0]
            raise ValueError(f"{'.'.join(str(p) for p in loc)}: {msg}")
        return self

    # -- semantic checks (units, names, duplicates) -------------------------------------
    def problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        """Yield ``(location, message)`` for every semantic problem of the descriptor.

        Locations are key paths into the YAML document (as in pydantic errors).
        """
        c = self.conventions
        if tuple(c.state_order) != STATE_ORDER:
            yield (
                ("conventions", "state_order"),
                (f"only the state order {list(STATE_ORDER)} is supported"),
            )
        if tuple(c.input_order) != INPUT_ORDER:
            yield (
                ("conventions", "input_order"),
                (f"only the input order {list(INPUT_ORDER)} is supported"),
            )
        yield from _check_quantity(("mass",), self.mass, {"kg": 1})
        blocks: list[tuple[tuple[str | int, ...], ParameterSet]] = []
        if self.shared is not None:
            blocks.append((("shared",), self.shared))
        seen: dict[float, int] = {}
        for i, rate in enumerate(self.rates):
            blocks.append((("rates", i), rate))
            problems = list(_check_quantity(("rates", i, "ascent_rate"), rate.ascent_rate, _SPEED))
            yield from problems
            if not problems:
                v = round(rate.ascent_rate.si(), 9)
                if v in seen:
                    yield (
                        ("rates", i, "ascent_rate"),
                        (f"ascent rate {v} m/s appears twice (entries {seen[v]} and {i})"),
                    )
                seen[v] = i
        for loc, block in blocks:
            for name, q in block.parameters.items():
                if name not in PARAMETER_DIMENSIONS:
                    yield (
                        (*loc, "parameters", name),
                        (f"unknown parameter {name!r}; known: {sorted(PARAMETER_DIMENSIONS)}"),
                    )
                    continue
                yield from _check_quantity(
                    (*loc, "parameters", name), q, PARAMETER_DIMENSIONS[name]
                )
            if block.correlation is not None:
                yield from _check_correlation((*loc, "correlation"), block)
            for name, q in block.validation_rmse.items():
                if name not in _RMSE_DIMENSIONS:
                    yield (*loc, "validation_rmse", name), f"unknown validation output {name!r}"
                    continue
                yield from _check_quantity(
                    (*loc, "validation_rmse", name), q, _RMSE_DIMENSIONS[name]
                )
        o = self.observer
        for name, q in o.measurement_sigma.items():
            if name not in _SIGMA_DIMENSIONS:
                yield (
                    ("observer", "measurement_sigma", name),
                    (f"unknown output {name!r}; known: {list(_SIGMA_DIMENSIONS)}"),
                )
                continue
            yield from _check_quantity(
                ("observer", "measurement_sigma", name), q, _SIGMA_DIMENSIONS[name], positive=True
            )
        for name in ("phi", "theta", "psi", "Vx", "Vy", "Vz", "p", "q", "r"):
            if name not in o.measurement_sigma:
                yield ("observer", "measurement_sigma"), f"missing measurement sigma {name!r}"
        for name, q in o.process_psd.items():
            if name not in _PSD_DIMENSIONS:
                yield (
                    ("observer", "process_psd", name),
                    (f"unknown state group {name!r}; known: {list(_PSD_DIMENSIONS)}"),
                )
                continue
            yield from _check_quantity(
                ("observer", "process_psd", name), q, _PSD_DIMENSIONS[name], positive=True
            )
        for name in ("attitude", "velocity", "rates"):
            if name not in o.process_psd:
                yield ("observer", "process_psd"), f"missing process PSD {name!r}"
        yield from _check_quantity(
            ("observer", "wind_time_constant"), o.wind_time_constant, _TIME, positive=True
        )
        if o.wind_psd is not None:
            yield from _check_quantity(
                ("observer", "wind_psd"), o.wind_psd, {"m": 2, "s": -3}, positive=True
            )
        if o.initial_wind_sigma is not None:
            yield from _check_quantity(
                ("observer", "initial_wind_sigma"), o.initial_wind_sigma, _SPEED, positive=True
            )
        yield from _check_quantity(
            ("observer", "climb_rate_smoothing"), o.climb_rate_smoothing, _TIME
        )
        yield from _check_quantity(
            ("observer", "schedule_hysteresis"), o.schedule_hysteresis, _SPEED
        )
        e = self.envelope
        yield from _check_quantity(("envelope", "climb_rate_min"), e.climb_rate_min, _SPEED)
        yield from _check_quantity(("envelope", "climb_rate_max"), e.climb_rate_max, _SPEED)
        yield from _check_quantity(("envelope", "max_tilt"), e.max_tilt, {}, positive=True)
        if e.max_ground_speed is not None:
            yield from _check_quantity(
                ("envelope", "max_ground_speed"), e.max_ground_speed, _SPEED, positive=True
            )
        try:
            if e.climb_rate_min.si() >= e.climb_rate_max.si():
                yield ("envelope",), "climb_rate_min must be below climb_rate_max"
        except ValueError:
            pass
        if self.tilt_calibration is not None:
            t = self.tilt_calibration
            a_dims = _SPEED
            yield from _check_quantity(("tilt_calibration", "a"), t.a, a_dims)
            yield from _check_quantity(("tilt_calibration", "b"), t.b, _SPEED)
            for key, dims in (
                ("residual_sigma", _SPEED),
                ("residual_floor", _SPEED),
                ("climb_rate_min", _SPEED),
                ("climb_rate_max", _SPEED),
                ("max_tilt", {}),
                ("level_sigma", {}),
                ("flight_level_sigma", {}),
            ):
                q = getattr(t, key)
                if q is not None:
                    yield from _check_quantity(("tilt_calibration", key), q, dims)
        if self.drag is not None:
            d = self.drag
            yield from _check_quantity(("drag", "quadratic"), d.quadratic, {"m": -1}, positive=True)
            for key, dims in (("linear", {"s": -1}), ("max_airspeed", _SPEED)):
                q = getattr(d, key)
                if q is not None:
                    yield from _check_quantity(("drag", key), q, dims)
        for i, rate in enumerate(self.rates):
            if rate.drag_reference_airspeed is not None:
                yield from _check_quantity(
                    ("rates", i, "drag_reference_airspeed"), rate.drag_reference_airspeed, _SPEED
                )

    # -- access -------------------------------------------------------------------------
    @property
    def ascent_rates(self) -> list[float]:
        """Ascent rates (m/s, positive up) of the rate entries, in file order."""
        return [r.ascent_rate.si(_SPEED) for r in self.rates]

    def rate_entry(self, ascent_rate: float, *, atol: float = 1e-6) -> RateModel:
        """Return the rate entry identified at ``ascent_rate`` (m/s).

        Raises
        ------
        ConfigError
            If no entry matches within ``atol``.
        """
        for rate, entry in zip(self.ascent_rates, self.rates, strict=True):
            if abs(rate - ascent_rate) <= atol:
                return entry
        raise ConfigError(
            f"aircraft {self.name!r} has no model for ascent rate {ascent_rate} m/s "
            f"(available: {self.ascent_rates})"
        )

    def parameters(self, ascent_rate: float) -> dict[str, Quantity]:
        """Merged parameters (shared, then overridden by the rate entry) of one rate."""
        merged: dict[str, Quantity] = {}
        if self.shared is not None:
            merged.update(self.shared.parameters)
        merged.update(self.rate_entry(ascent_rate).parameters)
        return merged

    def with_parameter(
        self, ascent_rate: float | None, name: str, value: float, *, se: float | None = None
    ) -> Aircraft:
        """Return a copy with one parameter replaced (value in the parameter's units).

        Parameters
        ----------
        ascent_rate : float or None
            Rate entry to change; None changes the ``shared`` block.
        name : str
            Parameter name.
        value : float
            New value, in the units already used for this parameter (SI if new).
        se : float, optional
            New standard error (kept if not given).
        """
        new = self.model_copy(deep=True)
        block: ParameterSet
        if ascent_rate is None:
            if new.shared is None:
                new.shared = ParameterSet()
            block = new.shared
        else:
            block = next(
                e
                for r, e in zip(new.ascent_rates, new.rates, strict=True)
                if abs(r - ascent_rate) <= 1e-6
            )
        old = block.parameters.get(name)
        if old is None and ascent_rate is not None and new.shared is not None:
            old = new.shared.parameters.get(name)
        units = old.units if old is not None else _dims_text(PARAMETER_DIMENSIONS[name])
        old_se = old.se if old is not None else None
        block.parameters[name] = Quantity(
            value=value, se=se if se is not None else old_se, units=units
        )
        return new


def _check_correlation(
    loc: tuple[str | int, ...], block: ParameterSet
) -> Iterator[tuple[tuple[str | int, ...], str]]:
    c = block.correlation
    assert c is not None
    n = len(c.parameters)
    unknown = [p for p in c.parameters if p not in block.parameters]
    if unknown:
        yield (*loc, "parameters"), f"correlation of parameters not in this block: {unknown}"
        return
    if len(set(c.parameters)) != n:
        yield (*loc, "parameters"), "a parameter is listed twice"
        return
    if len(c.matrix) != n or any(len(row) != n for row in c.matrix):
        yield (*loc, "matrix"), f"must be {n} x {n}"
        return
    m = [[float(v) for v in row] for row in c.matrix]
    for i in range(n):
        if abs(m[i][i] - 1.0) > 1e-6:
            yield (*loc, "matrix"), "the diagonal must be 1"
            return
        for j in range(n):
            if abs(m[i][j] - m[j][i]) > 1e-6 or abs(m[i][j]) > 1.0 + 1e-9:
                yield (*loc, "matrix"), "must be symmetric with entries in [-1, 1]"
                return


def _check_quantity(
    loc: tuple[str | int, ...], q: Quantity, dims: dict[str, int], *, positive: bool = False
) -> Iterator[tuple[tuple[str | int, ...], str]]:
    try:
        value = q.si(dims)
    except ValueError as exc:
        yield (*loc, "units"), str(exc)
        return
    if positive and not value > 0:
        yield (*loc, "value"), "must be positive"


# ---------------------------------------------------------------------------------------
# loading and saving (YAML with line numbers: the shared helpers of windval.descriptors)


def available_aircraft() -> list[str]:
    """Names of the aircraft descriptors (``kind: aircraft``) in the instrument folders."""
    names: set[str] = set()
    for folder in descriptor_dirs():
        for path in sorted(folder.glob("*.y*ml")):
            try:
                data = yaml.safe_load(path.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, yaml.YAMLError):
                continue
            if isinstance(data, dict) and data.get("kind") == "aircraft":
                names.add(path.stem)
    return sorted(names)


def _duplicate_keys(node: yaml.Node | None) -> Iterator[tuple[str, yaml.Node]]:
    if isinstance(node, yaml.MappingNode):
        seen: set[str] = set()
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode):
                if k.value in seen:
                    yield k.value, k
                seen.add(k.value)
            yield from _duplicate_keys(v)
    elif isinstance(node, yaml.SequenceNode):
        for v in node.value:
            yield from _duplicate_keys(v)


def _problem(loc: tuple[str | int, ...], msg: str) -> ValidationError:
    """A semantic problem as a pydantic error, so that it gets its YAML line."""
    return ValidationError.from_exception_data(
        "Aircraft",
        [InitErrorDetails(type=PydanticCustomError("aircraft", msg), loc=loc, input=None)],
    )


def load_aircraft(name_or_path: str | os.PathLike[str]) -> Aircraft:
    """Load an aircraft descriptor by name or path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A name such as ``"3dr-solo-2018"`` resolves to ``instruments/<name>.yaml`` (the
        source checkout's ``instruments/`` next to the package first, then the copy
        shipped inside the installed package; see
        :func:`windval.descriptors.descriptor_dirs`).  A path is read directly.

    Returns
    -------
    Aircraft
        The validated descriptor.

    Raises
    ------
    ConfigError
        If the file is missing, not valid YAML, or does not follow the schema; the error
        carries the file path and, where known, the line number.
    """
    path = find_descriptor(name_or_path)
    data, root = load_yaml(path)
    for key, node in _duplicate_keys(root):
        raise ConfigError(f"duplicate key {key!r}", path=path, line=node.start_mark.line + 1)
    if not isinstance(data, dict):
        raise ConfigError("an aircraft descriptor must be a YAML mapping", path=path, line=1)
    if data.get("kind", "aircraft") != "aircraft":
        raise validation_error(
            _problem(("kind",), f"describes a {data['kind']!r}, not an aircraft"), path, root
        )
    try:
        aircraft = Aircraft.model_validate(data, context={"defer_checks": True})
    except ValidationError as exc:
        raise validation_error(exc, path, root) from None
    for loc, msg in aircraft.problems():
        raise validation_error(_problem(loc, msg), path, root)
    return aircraft


def save_aircraft(model: Aircraft, path: str | os.PathLike[str]) -> Path:
    """Write a descriptor to ``path`` atomically (see :mod:`windval.io.atomic`).

    Parameters
    ----------
    model : Aircraft
        Descriptor to write (validated again before writing).
    path : str or os.PathLike
        Destination ``.yaml`` file; its directory must exist. A new file gets the mode
        ``open()`` would give it (umask respected); a replaced file keeps its mode.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ConfigError
        If the descriptor is invalid.
    OutputError
        If the file cannot be written (folder missing, read-only target, disk full ...).
    """
    path = Path(path)
    for loc, msg in model.problems():
        raise ConfigError(f"{'.'.join(str(p) for p in loc)}: {msg}", path=path)
    data = model.model_dump(mode="json", exclude_none=True)
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100)
    # imported here: loading a descriptor (import windval.uas.models) loads no part of io
    from windval.io.atomic import write_text

    write_text(path, text)
    return path
