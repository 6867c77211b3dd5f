"""System identification of the user's own aircraft: one call per flight set.

:func:`identify` takes the flights of one condition (hover or one steady ascent rate) and
runs the paper's procedure per sub-model (plunge, yaw, roll-lateral, pitch-longitudinal):

1. the excitation manoeuvres of the axis (:func:`~windval.uas.sysid.data.axis_segments`);
2. stepwise regression of each equation on smoothed derivatives (structure and starting
   values; :func:`~windval.uas.sysid.stepwise.stepwise_regression`);
3. output error per flight (:func:`~windval.uas.sysid.estimation.output_error`).  For
   roll and pitch the default is the two-step method of the research notes (section 6):
   first the attitude sub-model (angle and rate from the command, with a fitted command
   dead time), then the velocity equation driven by the *simulated* attitude - a noisy
   measured attitude driving the integrating velocity equation inflates the drag
   derivative (errors in variables).  ``two_step=False`` fits the coupled sub-model as
   the paper did;
4. the flights are combined as in the paper (mean of the per-flight estimates), with
   their spread; the quoted standard error is the larger of the combined colour-corrected
   Cramer-Rao bound and the flight-to-flight scatter of the mean;
5. validation RMSE of each output on flights not used for the fit (held-out flights, or
   leave-one-out when none are given);
6. the result as an aircraft descriptor of the schema of ``instruments/3dr-solo-2018.yaml``,
   with the tilt-per-wind ratio ``X_theta/X_u`` (``Y_phi/Y_v``) and its uncertainty
   checked against a physical bound.

The digital twin's identification flights are identified with the same single call::

    result = identify([ds1, ds2, ds3], ascent_rate=0.0, validation=[ds4])
    save_aircraft(result.aircraft, "my-quad.yaml")
"""

from __future__ import annotations

import math
import os
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
import xarray as xr

from windval.config.aircraft import (
    PARAMETER_DIMENSIONS,
    Aircraft,
    Envelope,
    ParameterCorrelation,
    ParameterSet,
    Quantity,
    RateModel,
    Source,
    load_aircraft,
)
from windval.contract.attrs import now_utc
from windval.errors import ConfigError, DataError, ModelError
from windval.uas.drag import reference_airspeed
from windval.uas.kalman import one_blas_thread
from windval.uas.models import augmented_model, linear_model, observability
from windval.uas.sysid.data import (
    INPUT_SOURCES,
    FlightSignals,
    Manoeuvre,
    axis_segments,
    equation_error_data,
    flight_signals,
    frequency_domain_data,
    manoeuvre_tables,
    read_manoeuvres,
)
from windval.uas.sysid.estimation import (
    LinearSubmodel,
    OutputErrorResult,
    Segment,
    output_error,
)
from windval.uas.sysid.stepwise import StepwiseResult, stepwise_regression
from windval.uas.sysid.submodels import AXES, AXIS_NAMES, AxisSpec, parameter_name

__all__ = [
    "SysidSettings",
    "ParameterEstimate",
    "AxisResult",
    "TiltCheck",
    "SysidResult",
    "identify",
    "UNITS",
    "ROTOR_TERMS",
    "CLIMB_TREND",
    "CLIMB_TREND_MAX",
    "climb_trend_degree",
]

G = 9.80665

#: Degree of the bias trend at a climb of the axes without a drag derivative through which
#: the wind enters (plunge, yaw): the wind grows with height about logarithmically, not
#: linearly in time (docs/sysid.md).
CLIMB_TREND = 3

#: Largest degree of a climb's bias trend on roll and pitch (:func:`climb_trend_degree`).
CLIMB_TREND_MAX = 5

#: The rotor (blade-flapping) terms of the model family, written only on request.
ROTOR_TERMS: tuple[str, ...] = ("M_u", "L_v")

#: UDUNITS string of every parameter the identification writes.
UNITS: dict[str, str] = {
    name: " ".join(f"{k}{'' if v == 1 else v}" for k, v in dims.items()) or "1"
    for name, dims in PARAMETER_DIMENSIONS.items()
}


#: Default frequency bands of the frequency-domain equation error (Hz).
BANDS: dict[str, tuple[float, float]] = {
    "roll": (0.05, 1.0),
    "pitch": (0.05, 1.0),
    "yaw": (0.05, 1.0),
    "plunge": (0.02, 0.5),
}


@dataclass(frozen=True)
class SysidSettings:
    """Options of :func:`identify`.

    Attributes
    ----------
    f_in, f_out : float
        Partial F ratios to enter / stay in the stepwise regression (the paper's F0 = 4).
    rotor_terms : bool
        Write the rotor terms the regression admits (``M_u``, ``L_v``: blade flapping,
        :data:`ROTOR_TERMS`) into the descriptor, where the estimator's model carries them
        (:mod:`windval.uas.models`).  Off by default: they are always identified and
        reported (their partial F in the stepwise table, value and SE in the notes), but on
        the twin, whose rotors do not flap (``k_flap = 0``), the regression admits
        ``M_u`` = 0.14-0.17 and ``L_v`` = -0.14 at 3-13 SE: a closed-loop artefact of the
        logged attitude target, not a moment (docs/sysid.md).
    min_r2_gain : float
        Smallest R^2 gain for a regressor to enter (0.005 = 0.5 percentage points).
    colour_correction : bool
        Residual-colour correction of the output-error standard errors (and of the
        time-domain stepwise F ratios).
    equation_error : {"frequency", "time"}
        Data of the stepwise regression: finite Fourier transforms in ``band`` (default;
        exact derivatives, no trim, nearly white residuals) or Savitzky-Golay smoothed
        time-domain derivatives.
    bands : mapping of str to tuple of float
        Frequency band of the frequency-domain equation error per sub-model (Hz): where
        the pilot excites the mode and the signals stand above the noise (the plunge mode
        is a slow first-order lag).
    structure : {"stepwise", "paper"}
        Output error on the structure the stepwise regression found, or on the paper's.
    prune : bool
        After output error, drop terms whose combined estimate lies within
        ``sqrt(f_out)`` standard errors of zero and fit again (the F-to-remove test with
        the output-error standard errors).
    two_step : bool
        Roll and pitch in two steps (attitude, then velocity on the simulated attitude).
    command_lag : bool
        Fit a dead time of the command in each sub-model (``tau_roll`` ...): the autopilot
        samples and holds, filters and delays the command; without it the fit bends the
        other parameters.
    bias_trend : bool, int or None
        Degree of a polynomial by which each manoeuvre's output-error equation biases may
        change over the manoeuvre (``False``/0 constant, ``True``/1 linear, ``k``; default
        ``None``: linear at hover; at a climb, on roll and pitch
        :func:`climb_trend_degree` of the axis's manoeuvres (as many degrees as the drag
        mode's periods they last, 1 to :data:`CLIMB_TREND_MAX`: a trend that follows the
        drag mode takes the slow response ``X_u`` is identified from, 5-6 % of it at 2 m/s
        with a cubic), on plunge and yaw :data:`CLIMB_TREND`; the degree used is
        ``AxisResult.bias_trend``).  A climbing
        aircraft drifting in ALT_HOLD through a wind that grows with height feels a slowly
        growing steady force, which a constant bias cannot hold and the drag derivatives
        would otherwise absorb (on the twin's identification day the 0.5 and 1.0 m/s climbs
        gave 1.2-1.6 deg per m/s without it and 0.91-1.08 with it; the same flights in
        still air 0.90-1.02 either way).  The wind grows about logarithmically with height,
        which a straight line in time holds only in part: at 0.5 m/s (220 s of climb) a
        linear trend left ``X_u`` and ``Y_v`` 13-14 % above the twin's truth, a cubic
        8-12 % (seed 100; docs/sysid.md).
    interpolation : {"cubic", "linear", "previous"}
        Input interpolation between samples in the simulation.
    upsample : int
        Simulation steps per sample.
    derivative_window : float
        Savitzky-Golay window of the equation-error derivatives (s).
    min_duration : float
        Least excitation per axis over all estimation flights (s).
    ascent_rate_tolerance : float
        Excitation segments whose mean climb rate is further from the requested rate
        than this are not used (m/s).
    tilt_per_wind_bounds : tuple of float
        Physically plausible steady tilt per m/s of wind (degrees): about 1 for a small
        multirotor (rotor drag; research notes section 6).
    combine : {"weighted", "mean"}
        How the per-flight estimates are combined: inverse-variance weighted by each
        flight's colour-corrected Cramer-Rao bound (default), or the paper's plain mean.
        A short manoeuvre that determines a drag derivative poorly then counts less (on the
        twin a 45-s pitch sweep gave X_u = -0.113 ± 0.027 beside -0.163 ± 0.009 and
        -0.159 ± 0.015; docs/sysid.md section 3).
    undetermined_drag : {"error", "mark"}
        What to do when the manoeuvres do not determine a drag derivative (``X_u``,
        ``Y_v``: within ``sqrt(f_out)`` standard errors of zero, or positive): stop with
        the reason and the manoeuvre to fly (default), or write the descriptor with the
        derivative marked as not determined (its note, the descriptor's ``warning`` and
        history).  A model whose wind-augmented system is not detectable is never written.
    """

    f_in: float = 4.0
    f_out: float = 4.0
    rotor_terms: bool = False
    min_r2_gain: float = 0.005
    colour_correction: bool = True
    equation_error: str = "frequency"
    bands: Mapping[str, tuple[float, float]] = field(default_factory=lambda: dict(BANDS))
    structure: str = "stepwise"
    prune: bool = True
    two_step: bool = True
    command_lag: bool = True
    bias_trend: bool | int | None = None
    interpolation: str = "cubic"
    upsample: int = 4
    derivative_window: float = 0.7
    min_duration: float = 20.0
    ascent_rate_tolerance: float = 0.3
    tilt_per_wind_bounds: tuple[float, float] = (0.3, 4.0)
    undetermined_drag: str = "error"
    combine: str = "weighted"


@dataclass(frozen=True)
class ParameterEstimate:
    """A parameter combined over flights.

    Attributes
    ----------
    name : str
    value : float
        Mean of the per-flight estimates (SI).
    standard_error : float
        max(combined Cramer-Rao with colour correction, scatter of the mean).
    cramer_rao : float
        ``sqrt(sum se_i^2) / n`` of the per-flight colour-corrected bounds.
    scatter : float or None
        ``std / sqrt(n)`` of the per-flight values (None for one flight).
    per_flight : tuple of float
    per_flight_se : tuple of float
    units : str
    """

    name: str
    value: float
    standard_error: float
    cramer_rao: float
    scatter: float | None
    per_flight: tuple[float, ...]
    per_flight_se: tuple[float, ...]
    units: str

    @property
    def spread(self) -> tuple[float, float]:
        """Smallest and largest per-flight estimate."""
        return min(self.per_flight), max(self.per_flight)


@dataclass
class AxisResult:
    """Identification of one sub-model.

    Attributes
    ----------
    axis : str
    structure : dict
        Equation -> regressors used by output error.
    found : dict
        Equation -> regressors the stepwise regression selected.
    pruned : list of str
        Terms output error dropped as not significant (``|value| < sqrt(F_out) SE``).
    matches_paper : bool
        Whether the final structure is the paper's.
    stepwise : dict of str to StepwiseResult
    fits : list of list of OutputErrorResult
        Per estimation flight: the attitude and velocity fits (two-step) or one fit.
    parameters : dict of str to ParameterEstimate
    correlation : tuple of (tuple of str, ndarray)
        Parameter names and their correlation matrix (per-flight covariances combined).
    validation_rmse : dict of str to float
        Per output (SI).
    validation_kind : str
        ``held-out``, ``leave-one-out`` or ``in-sample``.
    validation_traces : list of dict
        Per validation segment: ``time`` and ``<output>`` / ``<output>_model``.
    segments : list of str
        Labels of the manoeuvres used for the estimation.
    seconds : float
        Wall time of this sub-model's identification (s).
    ground_speed : float
        99th percentile of the horizontal ground speed in the manoeuvres (m/s; NaN if the
        sub-model has no horizontal velocity).
    undetermined : list of str
        Drag derivatives the manoeuvres do not determine (with
        ``SysidSettings.undetermined_drag = "mark"``; otherwise that is an error), each with
        its estimate and the reason.
    drag_airspeed : float
        The airspeed the axis's drag derivative belongs to (m/s, NaN for plunge and yaw):
        :func:`windval.uas.drag.reference_airspeed` of its manoeuvres.
    bias_trend : int
        Degree of the manoeuvres' bias trend used (``SysidSettings.bias_trend``; at a
        climb by default :func:`climb_trend_degree`); -1 where not recorded.
    """

    axis: str
    structure: dict[str, tuple[str, ...]]
    found: dict[str, tuple[str, ...]]
    pruned: list[str]
    matches_paper: bool
    stepwise: dict[str, StepwiseResult]
    fits: list[list[OutputErrorResult]]
    parameters: dict[str, ParameterEstimate]
    correlation: tuple[tuple[str, ...], np.ndarray]
    validation_rmse: dict[str, float] = field(default_factory=dict)
    validation_kind: str = ""
    validation_traces: list[dict[str, np.ndarray]] = field(default_factory=list)
    segments: list[str] = field(default_factory=list)
    seconds: float = 0.0
    ground_speed: float = float("nan")
    undetermined: list[str] = field(default_factory=list)
    drag_airspeed: float = float("nan")
    bias_trend: int = -1


def climb_trend_degree(seconds: float, drag_derivative: float) -> int:
    """Degree of a climb's bias trend: the drag mode's periods in the manoeuvre, 1 to 5.

    A polynomial of degree ``k`` over ``T`` seconds follows changes as fast as about
    ``k / (2 T)`` Hz. The wind's growth with height during a climb needs a trend, the more
    degrees the longer the climb; but a trend as fast as the drag mode
    (``|X_u| / 2 pi`` Hz) takes the slow response from which ``X_u`` is identified. The
    degree is ``T |X_u| / 2 pi`` rounded half up, between 1 and :data:`CLIMB_TREND_MAX`:
    it keeps the trend at about half the drag mode's frequency, a margin chosen on the
    twin's development seeds (docs/sysid.md, "What the -3.8 % at 2 m/s is"). Near a
    half-integer the degree follows the stepwise estimate's noise.

    Parameters
    ----------
    seconds : float
        Median length of the axis's manoeuvres [s].
    drag_derivative : float
        Its drag derivative (``X_u`` or ``Y_v``) from the stepwise regression [1/s].

    Returns
    -------
    int
        The degree (1 without a finite drag mode).

    Examples
    --------
    >>> climb_trend_degree(55.0, -0.17), climb_trend_degree(110.0, -0.16)
    (1, 3)
    >>> climb_trend_degree(220.0, -0.155), climb_trend_degree(30.0, 0.0)
    (5, 1)
    """
    periods = float(seconds) * abs(float(drag_derivative)) / (2.0 * np.pi)
    if not np.isfinite(periods):
        return 1
    return int(min(max(math.floor(periods + 0.5), 1), CLIMB_TREND_MAX))


@dataclass(frozen=True)
class TiltCheck:
    """Steady tilt per m/s of wind of one axis, against a physical bound.

    Attributes
    ----------
    axis : {"x", "y"}
    gain, gain_se : float
        ``k = X_theta/X_u`` (``Y_phi/Y_v``) in m/s per rad and its standard error (first
        order, with the parameters' correlation).
    deg_per_mps : float
        ``degrees(1/|k|)``.
    deg_per_mps_range : tuple of float
        The same at ``k -/+ 1 SE``.
    plausible : bool
        Within the settings' bounds.
    drag_over_g : float
        ``-X_theta/g`` (``Y_phi/g``): the attitude-to-acceleration gain in units of g
        (1 for thrust-vector tilting under altitude hold).
    """

    axis: str
    gain: float
    gain_se: float
    deg_per_mps: float
    deg_per_mps_range: tuple[float, float]
    plausible: bool
    drag_over_g: float


@dataclass
class SysidResult:
    """Outcome of :func:`identify`.

    Attributes
    ----------
    ascent_rate : float
    axes : dict of str to AxisResult
    aircraft : Aircraft
        The descriptor (usable by ``estimate_wind`` at once).
    tilt : dict of str to TiltCheck
    flights, validation_flights : list of str
    notes : list of str
    settings : SysidSettings
        As used (``bias_trend`` None at a climb: chosen per axis, ``AxisResult.bias_trend``).
    """

    ascent_rate: float
    axes: dict[str, AxisResult]
    aircraft: Aircraft
    tilt: dict[str, TiltCheck]
    flights: list[str]
    validation_flights: list[str]
    notes: list[str]
    settings: SysidSettings


# ---------------------------------------------------------------------------------------


def _as_dataset(flight: xr.Dataset) -> xr.Dataset:
    if not isinstance(flight, xr.Dataset):
        raise TypeError(f"identify takes UAS state datasets (windval.open_dataset), not {flight!r}")
    return flight


def _needed_signals(spec: AxisSpec, regressors: Mapping[str, Sequence[str]]) -> list[str]:
    names = set(spec.states) | {spec.input}
    for regs in regressors.values():
        names.update(regs)
    return sorted(names)


def _submodels(
    spec: AxisSpec, structure: Mapping[str, Sequence[str]], settings: SysidSettings
) -> list[LinearSubmodel]:
    """Output-error models of one axis: [attitude, velocity] (two-step) or [coupled]."""
    inputs = set(INPUT_SOURCES)

    def model(name, states, eqs, outputs, lag):
        terms, ins, ext = [], [], []
        for eq in eqs:
            for reg in structure[eq]:
                terms.append((eq, reg, parameter_name(spec, eq, reg)))
                if reg in states:
                    continue
                if reg in inputs and lag is not None:
                    ins.append(reg)
                else:
                    ext.append(reg)
        kin = (
            ((spec.attitude[0], spec.attitude[1]),)
            if spec.attitude and spec.attitude[0] in states
            else ()
        )
        return LinearSubmodel(
            name=name,
            states=tuple(states),
            inputs=tuple(dict.fromkeys(ins)),
            external=tuple(dict.fromkeys(ext)),
            outputs=tuple(outputs),
            kinematics=kin,
            terms=tuple(terms),
            lag=lag if ins else None,
        )

    lag = spec.lag if settings.command_lag else None
    if spec.attitude and spec.velocity and settings.two_step:
        att_eq, vel_eq = spec.equations
        return [
            model(f"{spec.name}-attitude", spec.attitude, [att_eq], spec.attitude, lag),
            model(f"{spec.name}-velocity", (spec.velocity,), [vel_eq], (spec.velocity,), None),
        ]
    states = spec.states
    if spec.attitude and spec.velocity:
        states = (spec.attitude[0], spec.velocity, spec.attitude[1])
    return [model(spec.name, states, spec.equations, states, lag)]


def _fit_flight(
    spec: AxisSpec,
    models: Sequence[LinearSubmodel],
    segments: Sequence[Segment],
    initial: Mapping[str, float],
    settings: SysidSettings,
    fixed: Mapping[str, float] | None = None,
) -> list[OutputErrorResult]:
    fits = []
    segs = list(segments)
    for k, m in enumerate(models):
        if k == 1:  # two-step: drive the velocity equation with the simulated attitude
            att = spec.attitude[0]
            segs = [
                Segment(s.time, {**s.signals, att: sim[att]}, s.label)
                for s, sim in zip(segments, fits[0].simulated, strict=True)
            ]
        fits.append(
            output_error(
                m,
                segs,
                initial,
                upsample=settings.upsample,
                interpolation=settings.interpolation,
                colour_correction=settings.colour_correction,
                fixed=fixed,
                trend=settings.bias_trend,
            )
        )
    return fits


def _combine(
    fits: Sequence[Sequence[OutputErrorResult]],
    weighted: bool = True,
) -> tuple[dict[str, ParameterEstimate], tuple[tuple[str, ...], np.ndarray]]:
    names: list[str] = []
    for f in fits[0]:
        names.extend(f.values)
    n = len(fits)
    out = {}
    per_cov = []
    for flight in fits:
        blocks = [f.covariance for f in flight]
        size = sum(b.shape[0] for b in blocks)
        cov = np.zeros((size, size))
        i = 0
        for b in blocks:
            cov[i : i + b.shape[0], i : i + b.shape[0]] = b
            i += b.shape[0]
        per_cov.append(cov)
    for name in names:
        vals = [next(f.values[name] for f in fl if name in f.values) for fl in fits]
        ses = [next(f.standard_errors[name] for f in fl if name in f.values) for fl in fits]
        v, e = np.asarray(vals, float), np.asarray(ses, float)
        if weighted and n > 1 and np.all(np.isfinite(e)) and np.all(e > 0):
            # inverse-variance weights: a flight whose manoeuvres determine the parameter
            # poorly (its own colour-corrected Cramer-Rao bound) counts less
            w = 1.0 / e**2
            value = float(np.sum(w * v) / np.sum(w))
            cr = float(1.0 / np.sqrt(np.sum(w)))
            scatter = float(np.sqrt(np.sum(w * (v - value) ** 2) / ((n - 1) * np.sum(w))))
        else:
            value = float(np.mean(v))
            cr = float(np.sqrt(np.sum(np.square(e))) / n)
            scatter = float(np.std(v, ddof=1) / np.sqrt(n)) if n > 1 else None
        out[name] = ParameterEstimate(
            name=name,
            value=value,
            standard_error=max(cr, scatter or 0.0),
            cramer_rao=cr,
            scatter=scatter,
            per_flight=tuple(float(v) for v in vals),
            per_flight_se=tuple(float(s) for s in ses),
            units=UNITS.get(name, "1"),
        )
    cov = sum(per_cov) / n**2
    d = np.sqrt(np.diag(cov))
    return out, (tuple(names), cov / np.outer(d, d))


def _validate(
    spec: AxisSpec,
    models: Sequence[LinearSubmodel],
    segments: Sequence[Segment],
    values: Mapping[str, float],
    settings: SysidSettings,
) -> tuple[dict[str, float], list[dict[str, np.ndarray]]]:
    """RMSE per output of the model with fixed parameters (initial state and bias fitted)."""
    fits = _fit_flight(spec, models, segments, values, settings, fixed=values)
    sq: dict[str, list[np.ndarray]] = {}
    traces = []
    for k, seg in enumerate(segments):
        tr: dict[str, np.ndarray] = {"time": seg.time}
        for f in fits:
            for o in f.model.outputs:
                meas = np.asarray(seg.signals[o], float)
                mod = f.simulated[k][o]
                sq.setdefault(o, []).append((meas - mod)[np.isfinite(meas)])
                tr[o], tr[f"{o}_model"] = meas, mod
        traces.append(tr)
    rmse = {o: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for o, v in sq.items()}
    return rmse, traces


#: Sign of each physically required term of a velocity equation, in the model's convention
#: (heading frame, ``X_theta`` about -g, ``Y_phi`` about +g; drag opposes the motion).
_REQUIRED_SIGN = {"X_theta": -1.0, "Y_phi": 1.0, "X_u": -1.0, "Y_v": -1.0}
#: The drag derivatives through which the wind enters the estimator's model.
DRAG_TERMS = ("X_u", "Y_v")


def required_terms(spec: AxisSpec) -> dict[str, tuple[str, ...]]:
    """The regressors physics requires in each equation of a sub-model.

    The command of the attitude-rate equation (of the plunge's only equation), and in the
    horizontal velocity equation the attitude (thrust-vector tilting, ``X_theta`` about
    -g, ``Y_phi`` about +g) and the velocity itself (the drag derivative ``X_u`` / ``Y_v``
    through which the wind enters).  These are forced into the stepwise regression and
    never pruned by output error.

    Parameters
    ----------
    spec : AxisSpec

    Returns
    -------
    dict of str to tuple of str
        Equation state -> forced regressors.

    Examples
    --------
    >>> from windval.uas.sysid.submodels import AXES
    >>> required_terms(AXES["pitch"])
    {'q': ('d_pitch',), 'u': ('theta', 'u')}
    >>> required_terms(AXES["plunge"])
    {'w': ('d_plunge',)}
    """
    out = {spec.equations[0]: (spec.input,)}
    if spec.velocity in ("u", "v") and spec.attitude:
        out[spec.velocity] = (spec.attitude[0], spec.velocity)
    return out


def _check_required(
    spec: AxisSpec,
    params: Mapping[str, ParameterEstimate],
    settings: SysidSettings,
    leave_out: str,
) -> list[str]:
    """Stop (or, for a drag derivative with ``undetermined_drag="mark"``, list) the
    physically required velocity-equation terms the manoeuvres do not determine."""
    limit = float(np.sqrt(settings.f_out))
    marked = []
    for name, sign in _REQUIRED_SIGN.items():
        p = params.get(name)
        if p is None:
            continue
        t = abs(p.value) / p.standard_error if p.standard_error > 0 else np.inf
        why = []
        if np.sign(p.value) != sign:
            why.append(f"its sign is wrong (physics needs {'+' if sign > 0 else '-'})")
        if t < limit:
            why.append(f"it lies within {limit:.3g} standard errors of zero")
        if not why:
            continue
        what = (
            f"{spec.name}: {name} = {p.value:.3g} ± {p.standard_error:.2g} "
            f"(per flight {', '.join(f'{v:.3g}' for v in p.per_flight)}) is not determined by "
            f"these flights: {' and '.join(why)}"
        )
        if name not in DRAG_TERMS:
            raise DataError(
                f"{what}; the attitude-to-acceleration term must be about "
                f"{'+' if sign > 0 else '-'}g: check the attitude and velocity signals and "
                f"excite the {spec.name} axis more ({_stick(spec)} sweeps), or {leave_out}"
            )
        if settings.undetermined_drag != "mark":
            vel = spec.velocity
            raise DataError(
                f"{what}; the wind enters the estimator's model through {name}, so no wind "
                f"model is written: fly a few seconds of steady translation along {vel} "
                f"(hold {spec.name} lean of 3-5 deg for 5-10 s, several times) or the "
                f"{spec.name} sweeps in some steady wind, then identify again (or write it "
                "marked as not determined with --allow-undetermined-drag)"
            )
        marked.append(f"{name} = {p.value:.3g} ± {p.standard_error:.2g} ({' and '.join(why)})")
    return marked


def _identify_axis(
    spec: AxisSpec,
    est: Sequence[FlightSignals],
    val: Sequence[FlightSignals],
    ascent_rate: float,
    settings: SysidSettings,
    tables: Mapping[str, pd.DataFrame] | None,
    requested: Sequence[str] = AXIS_NAMES,
) -> AxisResult:
    t0 = _time.perf_counter()
    # the command term of the attitude-rate equation (the plunge's only equation): never
    # left out by the stepwise regression nor pruned by output error
    cmd_eq = spec.equations[0]
    cmd_name = parameter_name(spec, cmd_eq, spec.input)
    # the terms physics requires (command, gravity, drag): forced into the stepwise
    # regression and never pruned
    required = required_terms(spec)
    kept = {parameter_name(spec, e, r) for e, regs in required.items() for r in regs}
    others = [a for a in AXIS_NAMES if a in requested and a != spec.name]
    leave_out = (
        f"leave {spec.name} out with --axes {','.join(others)}"
        if others
        else f"do not identify {spec.name}"
    )
    cands = spec.candidates
    signals = _needed_signals(spec, cands)
    per_flight: list[list[Segment]] = []
    labels = []
    for f in est:
        present = [s for s in signals if s in f.signals]
        segs = axis_segments(
            f,
            spec.name,
            present,
            ascent_rate=ascent_rate,
            tolerance=settings.ascent_rate_tolerance,
            table=None if tables is None else tables.get(f.label),
        )
        if segs:
            per_flight.append(segs)
            labels.extend(s.label for s in segs)
    total = sum(s.time[-1] - s.time[0] for segs in per_flight for s in segs)
    if not per_flight:
        raise DataError(_missing_axis_message(spec, est, ascent_rate, settings))
    if total < settings.min_duration:
        raise DataError(
            f"the {spec.name} excitation lasts {total:.1f} s in total in "
            f"{', '.join(f.label for f in est)}; at least {settings.min_duration:g} s of "
            f"{_stick(spec)} sweeps or sinusoids are needed"
        )
    all_segs = [s for segs in per_flight for s in segs]
    # -- structure: stepwise regression per equation on the pooled manoeuvres ----------
    stepwise: dict[str, StepwiseResult] = {}
    found: dict[str, tuple[str, ...]] = {}
    for eq in spec.equations:
        regs = [r for r in cands[eq] if all(r in s.signals for s in all_segs)]
        force = required.get(eq, ())
        absent = [r for r in force if r != spec.input and r not in regs]
        if absent:
            raise DataError(
                f"{spec.name}: the signal(s) {', '.join(absent)} of the physically required "
                f"term(s) {', '.join(parameter_name(spec, eq, r) for r in absent)} are missing "
                "in the manoeuvres"
            )
        if eq == cmd_eq and spec.input not in regs:
            lacking = [f.label for f in est if spec.input not in f.signals]
            raise DataError(
                f"{spec.name}: the command {spec.input} "
                f"({' or '.join(INPUT_SOURCES[spec.input])}) is missing in "
                f"{', '.join(lacking)}; the command term {cmd_name} cannot be estimated"
            )
        if settings.equation_error == "frequency":
            band = settings.bands.get(spec.name, BANDS[spec.name])
            z, x, _ = frequency_domain_data(all_segs, eq, regs, band=band)
            groups, intercept, colour = None, False, False
        else:
            z, x, groups = equation_error_data(
                all_segs, eq, regs, window_s=settings.derivative_window
            )
            intercept, colour = True, settings.colour_correction
        try:
            res = stepwise_regression(
                x,
                z,
                response=f"d{eq}/dt",
                f_in=settings.f_in,
                f_out=settings.f_out,
                min_r2_gain=settings.min_r2_gain,
                colour_correction=colour,
                groups=groups,
                intercept=intercept,
                force=force,
            )
        except DataError as exc:
            raise DataError(
                f"{spec.name}: {exc.message}; excite the axis more or {leave_out}"
            ) from None
        stepwise[eq] = res
        found[eq] = res.selected
    paper = {eq: tuple(r for r in cands[eq] if r in spec.paper[eq]) for eq in spec.equations}
    structure = dict(found if settings.structure == "stepwise" else paper)
    for eq in spec.equations:
        if not structure[eq]:
            raise DataError(
                f"the stepwise regression of d{eq}/dt found no regressor in the {spec.name} "
                f"manoeuvres ({', '.join(labels)}): the axis is not excited enough"
            )
    initial = {}
    for eq in spec.equations:
        for reg in structure[eq]:
            coef = stepwise[eq].coefficients.get(reg)
            if coef is None:  # the paper's structure with a regressor stepwise dropped
                coef = 0.0
            initial[parameter_name(spec, eq, reg)] = float(coef)
    structure = {k: tuple(v) for k, v in structure.items()}
    if settings.bias_trend is None and spec.name in ("roll", "pitch"):
        # a climb: as many degrees as the drag mode's periods in the manoeuvres
        v = spec.velocity
        drag = initial.get(parameter_name(spec, v, v), 0.0) if v else 0.0
        seconds = float(np.median([s.time[-1] - s.time[0] for s in all_segs]))
        settings = replace(settings, bias_trend=climb_trend_degree(seconds, drag))
    elif settings.bias_trend is None:
        settings = replace(settings, bias_trend=CLIMB_TREND)
    pruned: list[str] = []
    while True:
        models = _submodels(spec, structure, settings)
        fits = [_fit_flight(spec, models, segs, initial, settings) for segs in per_flight]
        params, corr = _combine(fits, settings.combine == "weighted")
        if not settings.prune:
            break
        # output-error backward elimination: a term whose combined estimate is within
        # sqrt(F_out) standard errors of zero is dropped (dead times are kept)
        weak = [
            (abs(p.value) / p.standard_error, n)
            for n, p in params.items()
            if not n.startswith("tau_")
            and (n == cmd_name or n not in kept)
            and abs(p.value) < np.sqrt(settings.f_out) * p.standard_error
        ]
        if not weak:
            break
        if cmd_name in {n for _, n in weak}:
            p = params[cmd_name]
            after = (
                f" after dropping {', '.join(q.split(' =')[0] for q in pruned)}" if pruned else ""
            )
            raise DataError(
                f"{spec.name}: the command term {cmd_name} is not determined by these flights "
                f"({cmd_name} = {p.value:.3g} ± {p.standard_error:.2g} in output error{after}, "
                f"within {np.sqrt(settings.f_out):.3g} standard errors of zero; per flight "
                f"{', '.join(f'{v:.3g}' for v in p.per_flight)}): excite the {spec.name} axis "
                f"more ({_stick(spec)} sweeps or sinusoids), or {leave_out}"
            )
        _, drop = min(weak)
        eq, reg = next(
            (e, r)
            for e in spec.equations
            for r in structure[e]
            if parameter_name(spec, e, r) == drop
        )
        if len(structure[eq]) == 1:
            raise DataError(
                f"the {spec.name} manoeuvres do not determine d{eq}/dt: "
                + (
                    f"after dropping {', '.join(p.split(' =')[0] for p in pruned)}, "
                    if pruned
                    else ""
                )
                + f"its only term {drop} is {params[drop].value:.3g} ± "
                f"{params[drop].standard_error:.2g} (stepwise R^2 {100 * stepwise[eq].r2:.0f} %): "
                f"the paper's {spec.name} structure does not fit these manoeuvres or they are too "
                f"weak; excite the axis more or {leave_out}"
            )
        structure[eq] = tuple(r for r in structure[eq] if r != reg)
        pruned.append(f"{drop} = {params[drop].value:.3g} ± {params[drop].standard_error:.2g}")
    undetermined = _check_required(spec, params, settings, leave_out)
    # -- validation -------------------------------------------------------------------
    values = {k: p.value for k, p in params.items()}
    rmse: dict[str, list] = {}
    traces: list[dict[str, np.ndarray]] = []
    kind = "held-out"
    val_segs: list[list[Segment]] = []
    for f in val:
        segs = axis_segments(
            f,
            spec.name,
            [s for s in signals if s in f.signals],
            ascent_rate=ascent_rate,
            tolerance=settings.ascent_rate_tolerance,
            table=None if tables is None else tables.get(f.label),
        )
        if segs:
            val_segs.append(segs)
    runs: list[tuple[dict[str, float], list[Segment]]] = []
    if val_segs:
        runs = [(values, segs) for segs in val_segs]
    elif len(per_flight) > 1:
        kind = "leave-one-out"
        for k, segs in enumerate(per_flight):
            others = [fl for i, fl in enumerate(fits) if i != k]
            runs.append(
                ({n: float(np.mean([_value(fl, n) for fl in others])) for n in values}, segs)
            )
    else:
        kind = "in-sample"
        runs = [(values, per_flight[0])]
    for vals, segs in runs:
        r, tr = _validate(spec, models, segs, vals, settings)
        for o, v in r.items():
            rmse.setdefault(o, []).append(v)
        traces.extend(tr)
    matches = all(set(structure[eq]) == set(paper[eq]) for eq in spec.equations)
    return AxisResult(
        axis=spec.name,
        structure={k: tuple(v) for k, v in structure.items()},
        found=found,
        pruned=pruned,
        matches_paper=matches,
        stepwise=stepwise,
        fits=fits,
        parameters=params,
        correlation=corr,
        validation_rmse={o: float(np.sqrt(np.mean(np.square(v)))) for o, v in rmse.items()},
        validation_kind=kind,
        validation_traces=traces,
        segments=labels,
        seconds=_time.perf_counter() - t0,
        ground_speed=_ground_speed(all_segs),
        undetermined=undetermined,
        drag_airspeed=_drag_airspeed(spec, all_segs, ascent_rate),
        bias_trend=int(settings.bias_trend),
    )


def _drag_airspeed(spec: AxisSpec, segments: Sequence[Segment], ascent_rate: float) -> float:
    """The airspeed this axis's drag derivative belongs to (:func:`reference_airspeed`)."""
    x_name = spec.velocity
    if x_name is None or spec.name not in ("roll", "pitch"):
        return float("nan")
    xs, speeds = [], []
    for s in segments:
        if not {"u", "v", x_name} <= set(s.signals):
            continue
        x = s.signals[x_name]
        xs.append(x - np.nanmean(x))
        speeds.append(np.sqrt(s.signals["u"] ** 2 + s.signals["v"] ** 2 + ascent_rate**2))
    if not xs:
        return float("nan")
    return reference_airspeed(np.concatenate(xs), np.concatenate(speeds))


def _reference_quantity(results: Mapping[str, AxisResult]) -> Quantity | None:
    """The rate's drag reference airspeed: the mean over its roll and pitch axes."""
    vals = [r.drag_airspeed for r in results.values() if np.isfinite(r.drag_airspeed)]
    if not vals:
        return None
    return Quantity(
        value=round(float(np.mean(vals)), 4),
        units="m s-1",
        note="E[|V| u^2]/E[u^2] of the roll and pitch manoeuvres (windval.uas.drag)",
    )


def _ground_speed(segments: Sequence[Segment]) -> float:
    speeds = [
        np.hypot(s.signals["u"], s.signals["v"])
        for s in segments
        if "u" in s.signals and "v" in s.signals
    ]
    speeds = [v[np.isfinite(v)] for v in speeds]
    if not speeds or not sum(v.size for v in speeds):
        return float("nan")
    return float(np.percentile(np.concatenate(speeds), 99))


def _value(flight: Sequence[OutputErrorResult], name: str) -> float:
    return next(f.values[name] for f in flight if name in f.values)


def _stick(spec: AxisSpec) -> str:
    return {"pitch": "pitch", "roll": "roll", "plunge": "throttle", "yaw": "yaw"}[
        spec.name
    ] + "-stick"


def _missing_axis_message(
    spec: AxisSpec, est: Sequence[FlightSignals], rate: float, settings: SysidSettings
) -> str:
    files = ", ".join(f.label for f in est)
    if not any(spec.input in f.signals for f in est):
        src = " or ".join(INPUT_SOURCES[spec.input])
        return (
            f"{files}: no {spec.name} input ({src}); the {spec.name} sub-model cannot be identified"
        )
    found = []
    for f in est:
        tab = f.segments
        if "kind" not in tab:
            continue
        for _, row in tab.iterrows():
            kind = str(row["kind"])
            if kind.startswith("excitation"):
                climb = row.get("mean_ascent_rate", np.nan)
                at = f" at {float(climb):.2f} m/s" if np.isfinite(climb) else ""
                found.append(f"{kind}{at}")
    other = (
        f" (found: {', '.join(dict.fromkeys(found))})"
        if found
        else " (no excitation manoeuvre at all)"
    )
    return (
        f"{files}: no {spec.name} excitation at {rate:g} ± {settings.ascent_rate_tolerance:g} "
        f"m/s{other}; fly {_stick(spec)} sweeps or sinusoids (commanded angle std > 2 deg, or "
        f"stick std > 0.1) at that climb rate, or leave the {spec.name} axis out"
    )


def _tilt_check(
    params: Mapping[str, ParameterEstimate], corr, axis: str, bounds: tuple[float, float]
) -> TiltCheck | None:
    num, den = ("X_theta", "X_u") if axis == "x" else ("Y_phi", "Y_v")
    if num not in params or den not in params:
        return None
    a, b = params[num], params[den]
    names, c = corr
    r = float(c[names.index(num), names.index(den)]) if num in names and den in names else 0.0
    k = a.value / b.value
    rel2 = (a.standard_error / a.value) ** 2 + (b.standard_error / b.value) ** 2
    rel2 -= 2 * r * a.standard_error * b.standard_error / (a.value * b.value)
    k_se = abs(k) * float(np.sqrt(max(rel2, 0.0)))
    deg = float(np.degrees(1.0 / abs(k)))
    lo_k, hi_k = abs(k) + k_se, max(abs(k) - k_se, 1e-9)
    rng = (float(np.degrees(1.0 / lo_k)), float(np.degrees(1.0 / hi_k)))
    return TiltCheck(
        axis=axis,
        gain=float(k),
        gain_se=k_se,
        deg_per_mps=deg,
        deg_per_mps_range=rng,
        plausible=bool(bounds[0] <= deg <= bounds[1]),
        drag_over_g=float(abs(a.value) / G),
    )


@one_blas_thread()
def identify(
    flights: Sequence[xr.Dataset],
    ascent_rate: float = 0.0,
    *,
    validation: Sequence[xr.Dataset] | None = None,
    axes: Sequence[str] | None = None,
    base: Aircraft | str = "3dr-solo-2018",
    name: str | None = None,
    settings: SysidSettings | None = None,
    segments: Mapping[str, pd.DataFrame]
    | Sequence[Manoeuvre]
    | str
    | os.PathLike[str]
    | None = None,
) -> SysidResult:
    """Identify the closed-loop linear models of an aircraft from excitation flights.

    Parameters
    ----------
    flights : sequence of Dataset
        Estimation flights of one condition: UAS state datasets
        (:func:`windval.open_dataset` of each flight log).
    ascent_rate : float, default 0
        Equilibrium climb rate of the manoeuvres (m/s, positive up; 0 = hover).
    validation : sequence of Dataset, optional
        Flights held out for the validation RMSE.  Without them the RMSE is
        leave-one-out over the estimation flights (in-sample with one flight).
    axes : sequence of str, optional
        Sub-models to identify; default all four at hover, roll and pitch at a climb
        (the paper takes plunge and yaw from hover).  A requested axis without
        excitation is an error that names it.
    base : Aircraft or str
        Descriptor whose conventions, observer defaults and envelope the new descriptor
        starts from (and whose plunge/yaw parameters it keeps when those are not
        identified; the history says so).
    name : str, optional
        Name of the new descriptor (default ``<base>-identified``).
    settings : SysidSettings, optional
    segments : path, sequence of Manoeuvre, or mapping of str to DataFrame, optional
        The manoeuvres to use instead of the detected ones: a manoeuvre file (CSV,
        :func:`~windval.uas.sysid.data.read_manoeuvres`: flight, axis, start and end in
        seconds from the log's start), its rows, or per flight label (its ``raw_files``) a
        table (columns ``kind`` = ``excitation_<axis>``, ``start``, ``end`` in UTC).  A
        flight that is named uses only the manoeuvres given for it (of every sub-model); the
        others keep their detected ones (a note says which).

    Returns
    -------
    SysidResult

    Raises
    ------
    DataError
        Missing variables, no or too little excitation of a requested axis, a command
        term the data do not determine.
    ConfigError
        A manoeuvre file or manoeuvre that is invalid or names no flight (with its line).
    ModelError
        Parameters the data do not determine.
    """
    settings = settings or SysidSettings()
    if settings.bias_trend is None and abs(float(ascent_rate)) <= settings.ascent_rate_tolerance:
        settings = replace(settings, bias_trend=1)  # a climb's is chosen per axis
    if settings.structure not in ("stepwise", "paper"):
        raise ModelError(f"structure must be 'stepwise' or 'paper', not {settings.structure!r}")
    if settings.equation_error not in ("frequency", "time"):
        raise ModelError(
            f"equation_error must be 'frequency' or 'time', not {settings.equation_error!r}"
        )
    if settings.combine not in ("weighted", "mean"):
        raise ModelError(f"combine must be 'weighted' or 'mean', not {settings.combine!r}")
    if settings.undetermined_drag not in ("error", "mark"):
        raise ModelError(
            f"undetermined_drag must be 'error' or 'mark', not {settings.undetermined_drag!r}"
        )
    if not flights:
        raise DataError("no flight to identify from")
    source = "the manoeuvres given"
    if isinstance(segments, str | os.PathLike):  # read first: a bad file fails at once
        source = os.fspath(segments)
        segments = read_manoeuvres(segments)
    base_ac = base if isinstance(base, Aircraft) else load_aircraft(base)
    est = [flight_signals(_as_dataset(f), ascent_rate) for f in flights]
    val = [flight_signals(_as_dataset(f), ascent_rate) for f in (validation or [])]
    notes: list[str] = []
    if segments is not None and not isinstance(segments, Mapping):
        segments = manoeuvre_tables(segments, [*est, *val])
        kept = [f.label for f in (*est, *val) if f.label not in segments]
        if kept:
            notes.append(
                f"{source} names no manoeuvre of {', '.join(kept)}: "
                "the detected manoeuvres of those flights are used"
            )
    if axes is None:
        axes = AXIS_NAMES if abs(ascent_rate) < 1e-9 else ("roll", "pitch")
    unknown = [a for a in axes if a not in AXES]
    if unknown:
        raise ModelError(f"unknown axes {unknown}; choose from {list(AXIS_NAMES)}")
    results = {}
    for axis in [a for a in AXIS_NAMES if a in axes]:
        results[axis] = _identify_axis(
            AXES[axis], est, val, ascent_rate, settings, segments, requested=axes
        )
    params: dict[str, ParameterEstimate] = {}
    for r in results.values():
        params.update(r.parameters)
    tilt = {}
    for ax_name, axis in (("x", "pitch"), ("y", "roll")):
        if axis in results:
            chk = _tilt_check(
                results[axis].parameters,
                results[axis].correlation,
                ax_name,
                settings.tilt_per_wind_bounds,
            )
            if chk is not None:
                tilt[ax_name] = chk
                if not chk.plausible:
                    notes.append(
                        f"{ax_name} axis: {chk.deg_per_mps:.2f} deg of steady tilt per m/s of "
                        f"wind is outside the plausible {settings.tilt_per_wind_bounds[0]:g}-"
                        f"{settings.tilt_per_wind_bounds[1]:g} deg; suspect the drag derivative "
                        "(unmodelled forcing, residual wind, a noisy input; docs/sysid.md)"
                    )
    for r in results.values():
        if r.pruned:
            notes.append(f"{r.axis}: output error dropped {'; '.join(r.pruned)} (not significant)")
        if not r.matches_paper:
            notes.append(
                f"{r.axis}: identified structure "
                + "; ".join(
                    f"d{eq}/dt ~ {', '.join(v) or 'nothing'}" for eq, v in r.structure.items()
                )
                + " (the paper's structure differs)"
            )
    aircraft, notes = _descriptor(base_ac, results, tilt, est, ascent_rate, name, settings, notes)
    _require_detectable(
        aircraft,
        ascent_rate,
        [ax for ax, axis in (("x", "pitch"), ("y", "roll")) if axis in results],
    )
    return SysidResult(
        ascent_rate=float(ascent_rate),
        axes=results,
        aircraft=aircraft,
        tilt=tilt,
        flights=[f.label for f in est],
        validation_flights=[f.label for f in val],
        notes=notes,
        settings=settings,
    )


#: Outputs of the paper's validation table per sub-model.
_PAPER_RMSE = {"pitch": ("u", "q"), "roll": ("v", "p"), "plunge": ("w",), "yaw": ("r",)}
_SHARED_AXES = ("plunge", "yaw")


def _require_detectable(
    aircraft: Aircraft, ascent_rate: float, axes: Sequence[str] = ("x", "y")
) -> None:
    """Stop, in plain words, unless the estimator can observe the horizontal wind with the
    descriptor's model at ``ascent_rate`` (reduced wind-augmented model, its outputs).

    Only the wind ``axes`` whose sub-model was identified are checked (a roll-only
    descriptor has no pitch model yet; it is checked for the y wind), and detectability
    only when both are."""
    if not axes:
        return
    try:
        model = linear_model(aircraft, ascent_rate)
    except (ConfigError, ModelError) as exc:
        raise ModelError(f"the identified model cannot be assembled: {exc.message}") from None
    report = observability(augmented_model(model, "reduced"))
    blind = [ax for ax in axes if not report.wind_observable[ax]]
    if blind:
        drag = {"x": "X_u", "y": "Y_v"}
        raise DataError(
            "the identified model cannot sense the "
            + " and ".join(
                f"{ax} wind (its drag derivative {drag[ax]} is {model.parameters[drag[ax]]:.3g})"
                for ax in blind
            )
            + ": no wind model is written; fly steady translations or the sweeps in some "
            "steady wind so that the drag derivatives are determined"
        )
    if not report.detectable and len(axes) == 2:
        raise DataError(
            "the identified model is not usable for wind estimation: the states "
            f"{', '.join(report.unobservable_states)} can neither be observed from the "
            "measured attitude, rates and velocity nor do they settle by themselves, so no "
            "Kalman filter can track them; no wind model is written (check the identified "
            "structure in the report)"
        )


def _quantity(p: ParameterEstimate) -> Quantity:
    lo, hi = p.spread
    note = f"mean of {len(p.per_flight)} flight(s)"
    if len(p.per_flight) > 1:
        note += f", range {lo:.4g} .. {hi:.4g}"
    note += f"; Cramer-Rao (colour-corrected) {p.cramer_rao:.3g}"
    if p.scatter is not None:
        note += f", scatter {p.scatter:.3g}"
    return Quantity(value=p.value, se=p.standard_error, units=p.units, note=note)


def _level_scatter(
    base: Aircraft, results: Mapping[str, AxisResult]
) -> tuple[dict[str, Quantity], list[str]]:
    """Per-flight level error of the attitude from the hover manoeuvres' equation biases.

    In a hover the velocity equation's bias of each manoeuvre is ``-g_att * delta`` for an
    attitude that reads ``delta`` off level (``g_att`` = ``Y_phi`` or ``X_theta``); its root
    mean square over the manoeuvres of two or more flights is the standard error of the
    level the estimator assumes (the trim's value is kept: a residual wind of the
    identification flights is in the biases too, so their mean is not the level, and the
    scatter errs on the large side).
    """
    out: dict[str, Quantity] = {}
    notes: list[str] = []
    for axis in ("roll", "pitch"):
        r = results.get(axis)
        spec = AXES[axis]
        if r is None or spec.velocity is None:
            continue
        angle = spec.attitude[0]
        gain_name = spec.paper[spec.velocity][angle]
        gain = r.parameters.get(gain_name)
        key = f"b_{spec.velocity}"
        per_flight = (
            [
                [-n[key] / gain.value for f in flight for n in f.nuisance if key in n]
                for flight in r.fits
            ]
            if gain is not None and gain.value
            else []
        )
        per_flight = [v for v in per_flight if v]
        if len(per_flight) < 2:
            notes.append(
                f"attitude level scatter of {angle} not estimated (needs the hover manoeuvres "
                "of two or more flights)"
            )
            continue
        deltas = np.concatenate(per_flight)
        rms = float(np.sqrt(np.mean(np.square(deltas))))
        old = base.conventions.attitude_trim.get(angle)
        value = old.si() if old is not None else 0.0
        out[angle] = Quantity(
            value=value,
            se=rms,
            units="rad",
            note=(
                f"se: scatter (RMS) of the level between the {len(per_flight)} hover "
                f"identification flights' {deltas.size} manoeuvres, from their {spec.velocity} "
                "equation biases (windval sysid); includes their residual wind"
            ),
        )
    return out, notes


def _descriptor(
    base: Aircraft,
    results: Mapping[str, AxisResult],
    tilt: Mapping[str, TiltCheck],
    est: Sequence[FlightSignals],
    ascent_rate: float,
    name: str | None,
    settings: SysidSettings,
    earlier: Sequence[str] = (),
) -> tuple[Aircraft, list[str]]:
    """The descriptor of a result, and every note (``earlier`` ones first): all of them go
    into its history, so the file says what was pruned, differs from the paper or is
    implausible."""
    notes: list[str] = list(earlier)
    hover = abs(ascent_rate) < 1e-9
    rate_params: dict[str, Quantity] = {}
    shared_params: dict[str, Quantity] = {}
    rate_rmse: dict[str, Quantity] = {}
    shared_rmse: dict[str, Quantity] = {}
    unrepresentable = []
    held_out: list[str] = []
    corr_names: list[str] = []
    corr_blocks = []
    for axis, r in results.items():
        target = shared_params if (hover and axis in _SHARED_AXES) else rate_params
        tr = shared_rmse if (hover and axis in _SHARED_AXES) else rate_rmse
        for pname, p in r.parameters.items():
            if pname not in PARAMETER_DIMENSIONS:
                unrepresentable.append(f"{pname} = {p.value:.4g} ± {p.standard_error:.2g}")
                continue
            if pname in ROTOR_TERMS and not settings.rotor_terms:
                held_out.append(f"{pname} = {p.value:.4g} ± {p.standard_error:.2g}")
                continue
            target[pname] = _quantity(p)
            if any(u.startswith(f"{pname} =") for u in r.undetermined):
                q = target[pname]
                target[pname] = q.model_copy(
                    update={"note": f"NOT DETERMINED by the identification flights; {q.note}"}
                )
        for o, v in r.validation_rmse.items():
            if o in _PAPER_RMSE[axis]:
                units = "m s-1" if o in ("u", "v", "w") else "rad s-1"
                tr[o] = Quantity(value=v, units=units, note=f"{r.validation_kind} RMSE")
        if target is rate_params:
            names, c = r.correlation
            keep = [i for i, n in enumerate(names) if n in rate_params]
            corr_names.extend(names[i] for i in keep)
            corr_blocks.append(c[np.ix_(keep, keep)])
    if held_out:
        notes.append(
            "rotor terms identified but not written (SysidSettings(rotor_terms=True) "
            "writes them): " + "; ".join(held_out)
        )
    if unrepresentable:
        notes.append(
            "identified but not representable in the descriptor's model (left out): "
            + "; ".join(unrepresentable)
        )
    # plunge and yaw not identified: keep the base descriptor's, and say so
    shared = ParameterSet(parameters=shared_params, validation_rmse=shared_rmse)
    missing_shared = [a for a in _SHARED_AXES if a not in results]
    if missing_shared and base.shared is not None:
        names = {n for a in missing_shared for n in AXES[a].paper[AXES[a].equations[-1]].values()}
        outs = {o for a in missing_shared for o in AXES[a].outputs[:1]}
        kept = {k: v for k, v in base.shared.parameters.items() if k in names}
        if kept:
            shared = ParameterSet(
                parameters={**kept, **shared_params},
                validation_rmse={
                    **{k: v for k, v in base.shared.validation_rmse.items() if k in outs},
                    **shared_rmse,
                },
            )
            notes.append(
                f"{' and '.join(missing_shared)} parameters taken from {base.name} (not identified)"
            )
    size = sum(b.shape[0] for b in corr_blocks)
    corr = np.eye(size)
    i = 0
    for b in corr_blocks:
        corr[i : i + b.shape[0], i : i + b.shape[0]] = b
        i += b.shape[0]
    correlation = (
        ParameterCorrelation(parameters=corr_names, matrix=np.round(corr, 6).tolist())
        if corr_names
        else None
    )
    flights = ", ".join(f.label for f in est)
    checks = "; ".join(
        f"{c.axis}: k = {c.gain:.3g} ± {c.gain_se:.2g} m/s/rad, {c.deg_per_mps:.2f} deg per m/s "
        f"(1-SE range {c.deg_per_mps_range[0]:.2f}-{c.deg_per_mps_range[1]:.2f}), "
        f"|X_theta|/g = {c.drag_over_g:.2f}"
        for c in tilt.values()
    )
    entry = RateModel(
        ascent_rate=Quantity(value=float(ascent_rate), units="m s-1"),
        parameters=rate_params,
        validation_rmse=rate_rmse,
        correlation=correlation,
        notes=f"identified by windval sysid from {flights}" + (f"; {checks}" if checks else ""),
        drag_reference_airspeed=_reference_quantity(results),
    )
    speeds = np.array([r.ground_speed for r in results.values()])
    vmax = float(np.nanmax(speeds)) if np.isfinite(speeds).any() else 1.5
    envelope = Envelope(
        climb_rate_min=Quantity(value=float(ascent_rate) - 0.25, units="m s-1"),
        climb_rate_max=Quantity(value=float(ascent_rate) + 0.25, units="m s-1"),
        max_tilt=base.envelope.max_tilt,
        max_ground_speed=Quantity(
            value=float(np.ceil(max(vmax, 0.5) * 10) / 10),
            units="m s-1",
            note="99th percentile of the ground speed in the identification manoeuvres",
        ),
    )
    implausible = [c for c in tilt.values() if not c.plausible]
    undetermined = [u for r in results.values() for u in r.undetermined]
    warning = None
    if undetermined:
        notes.append(
            "drag derivative(s) not determined by the identification flights, written as "
            "asked (--allow-undetermined-drag): " + "; ".join(undetermined)
        )
    if implausible:
        warning = (
            "Physical plausibility: "
            + "; ".join(
                f"{c.axis} axis {c.deg_per_mps:.2f} deg of tilt per m/s" for c in implausible
            )
            + f" is outside {settings.tilt_per_wind_bounds[0]:g}-"
            f"{settings.tilt_per_wind_bounds[1]:g} deg per m/s. Calibrate against a reference "
            "anemometer before trusting absolute wind speeds."
        )
    if undetermined:
        warning = (
            "Drag derivative(s) NOT DETERMINED by the identification flights: "
            + "; ".join(undetermined)
            + ". The wind scale of this model is a guess; identify again with steady "
            "translations or sweeps in some wind." + (f" {warning}" if warning else "")
        )
    conventions = base.conventions
    if hover:
        trims, level_notes = _level_scatter(base, results)
        notes.extend(level_notes)
        if trims:
            conventions = base.conventions.model_copy(
                update={"attitude_trim": {**base.conventions.attitude_trim, **trims}}
            )
    stamp = now_utc().strftime("%Y-%m-%dT%H:%M:%S")  # SOURCE_DATE_EPOCH honoured
    new = Aircraft(
        name=name or f"{base.name}-identified",
        make=base.make,
        model=base.model,
        autopilot=base.autopilot,
        firmware=base.firmware,
        mass=base.mass,
        description=(
            f"Closed-loop linear models identified by windval sysid (stepwise regression and "
            f"output error) from {flights} at {ascent_rate:g} m/s."
        ),
        conventions=conventions,
        shared=shared if (shared.parameters or shared.validation_rmse) else None,
        rates=[entry],
        observer=base.observer,
        envelope=envelope,
        source=Source(
            reference="identified by windval sysid",
            notes=(
                f"estimation flights: {flights}; "
                f"F_in {settings.f_in:g}, F_out {settings.f_out:g}, "
                f"{'two-step' if settings.two_step else 'coupled'} output error, "
                f"{settings.interpolation} input interpolation; standard errors = max(combined "
                "colour-corrected Cramer-Rao bound, scatter of the per-flight estimates)"
            ),
        ),
        warning=warning,
        history=[f"{stamp}Z windval sysid at {ascent_rate:g} m/s from {flights}"]
        + [f"note: {n}" for n in notes],
    )
    return new, notes
