"""Output-error parameter estimation of linear sub-models (Klein & Morelli 2006, ch. 6).

A sub-model ``dx/dt = A(theta) x + B(theta) u(t - tau) + E(theta) e(t) + b`` with outputs
``y = C x`` is simulated from the measured inputs ``u`` (commands, delayed by an optional
fitted dead time ``tau``) and external signals ``e`` (e.g. the attitude simulated by an
attitude sub-model), and its parameters minimise the paper's weighted cost

    J = 1/2 sum_k (z_k - y_k)' R^-1 (z_k - y_k),

with ``R`` (diagonal) re-estimated from the residuals until it settles (the relaxation
form of the Gauss-Newton method).  The minimisation is a Levenberg-Marquardt / trust
region least-squares fit (:func:`scipy.optimize.least_squares`) with finite-difference
output sensitivities; each flight segment gets its own initial state and equation bias
(nuisance parameters), so several manoeuvres of one flight share the model.  With
``trend=True`` each equation bias may also change linearly over its segment (one more
nuisance per dynamic state; ``trend=k`` a polynomial of degree ``k``): the steady forcing
of a wind that the aircraft climbs through during the manoeuvre (a wind that grows with
height, seen by a drifting aircraft in ALT_HOLD) is then not fitted into the drag
derivatives (docs/sysid.md).

Inputs between samples: the measured signals are interpolated (cubic spline by default,
``"linear"`` = first-order hold, ``"previous"`` = zero-order hold) onto a grid
``upsample`` times finer, on which the model is discretised exactly (matrix exponential)
and stepped with the input at mid-step.  On a parameter as small as a drag derivative the
hold matters at the 50 % level (research notes, section 6).

Standard errors: the Cramer-Rao bounds ``M^-1`` (``M`` the information matrix of the
weighted sensitivities) and the residual-colour correction of Morelli & Klein (1997),
``M^-1 [sum_i sum_j S_i' R^-1 R_vv(i - j) R^-1 S_j] M^-1`` with the residual
(cross-)autocovariance ``R_vv`` estimated per segment; the corrected value is the one to
quote (the plain bounds are optimistic by a factor of 2-10 on flight data).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.interpolate
import scipy.optimize

from windval._numba import numba
from windval.errors import DataError, ModelError
from windval.uas.kalman import one_blas_thread, zoh
from windval.uas.sysid.stepwise import coloured_information, residual_autocovariance

__all__ = [
    "LinearSubmodel",
    "Segment",
    "OutputErrorResult",
    "output_error",
    "simulate",
    "trend_degree",
]

_INTERPOLATION = ("cubic", "linear", "previous")


@dataclass(frozen=True)
class LinearSubmodel:
    """Structure of a linear sub-model.

    Attributes
    ----------
    name : str
    states : tuple of str
        State names (e.g. ``("theta", "q")``).
    inputs : tuple of str
        Measured commands, delayed by the dead time ``lag`` (if any).
    external : tuple of str
        Other signals entering the equations undelayed (measured states of another
        sub-model, or its simulated outputs).
    outputs : tuple of str
        Measured states compared with the simulation (a subset of ``states``).
    kinematics : tuple of (str, str)
        ``(state, source)`` pairs with ``d state/dt = source`` (fixed unit entries).
    terms : tuple of (str, str, str)
        ``(equation state, regressor, parameter)``: ``d eq/dt += parameter * regressor``;
        the regressor is a state, an input or an external signal.
    lag : str or None
        Name of the dead-time parameter (s) applied to ``inputs``.
    """

    name: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    external: tuple[str, ...]
    outputs: tuple[str, ...]
    kinematics: tuple[tuple[str, str], ...]
    terms: tuple[tuple[str, str, str], ...]
    lag: str | None = None

    def __post_init__(self) -> None:
        known = set(self.states) | set(self.inputs) | set(self.external)
        for eq, reg, par in self.terms:
            if eq not in self.states or reg not in known:
                raise ModelError(f"{self.name}: term {par} = d{eq}/d{reg} is not in the model")
        if not set(self.outputs) <= set(self.states):
            raise ModelError(f"{self.name}: outputs must be states")

    @property
    def parameters(self) -> tuple[str, ...]:
        """Model parameters in estimation order (terms, then the dead time)."""
        names = tuple(dict.fromkeys(p for _, _, p in self.terms))
        return (*names, self.lag) if self.lag else names

    @property
    def dynamic(self) -> tuple[str, ...]:
        """States with a dynamic (not kinematic) equation; each gets a segment bias."""
        kin = {s for s, _ in self.kinematics}
        return tuple(s for s in self.states if s not in kin)

    def matrices(self, values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """``A`` (n, n) and the input matrix of ``[inputs, external, biases]``."""
        n = len(self.states)
        cols = (*self.inputs, *self.external)
        a = np.zeros((n, n))
        b = np.zeros((n, len(cols) + len(self.dynamic)))
        si = {s: i for i, s in enumerate(self.states)}
        ci = {c: i for i, c in enumerate(cols)}
        for s, src in self.kinematics:
            a[si[s], si[src]] = 1.0
        for eq, reg, par in self.terms:
            if reg in si:
                a[si[eq], si[reg]] += values[par]
            else:
                b[si[eq], ci[reg]] += values[par]
        for k, s in enumerate(self.dynamic):
            b[si[s], len(cols) + k] = 1.0
        return a, b


@dataclass
class Segment:
    """One manoeuvre: signals on a uniform time grid (SI units, radians).

    Attributes
    ----------
    time : ndarray
        Seconds (uniform).
    signals : dict of str to ndarray
        Every state, input and external signal the sub-model uses (outputs may hold NaN
        where not measured; inputs and external signals must be finite).
    label : str
        Where the segment comes from (file and time span), for reports.
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    label: str = ""

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.time)))


@dataclass
class OutputErrorResult:
    """Outcome of :func:`output_error`.

    Attributes
    ----------
    model : LinearSubmodel
    values : dict
        Estimated model parameters (SI).
    standard_errors : dict
        Colour-corrected standard errors (the ones to quote).
    cramer_rao : dict
        Plain Cramer-Rao bounds (white residuals assumed).
    covariance : ndarray
        Colour-corrected covariance of the model parameters (order of
        ``model.parameters``).
    correlation : ndarray
        Its correlation matrix.
    nuisance : list of dict
        Per segment: initial states ``x0_<state>``, equation biases ``b_<state>`` and,
        with ``trend``, their change from the segment's middle to its end ``d_<state>``.
    r : dict
        Re-estimated measurement-noise variance per output (the final ``R``).
    rmse : dict
        Fit RMSE per output over all segments.
    cost : float
        Final ``J`` with the final ``R``.
    converged : bool
        The least-squares fit stopped on a tolerance and ``R`` settled.
    iterations : int
        Relaxation iterations (fits with a fixed ``R``).
    evaluations : int
        Model simulations (sum over the fits).
    history : list of float
        ``J`` after each relaxation iteration (with the ``R`` it used).
    message : str
        Stop reason of the last fit.
    residual_lag : int
        Largest lag used in the colour correction (samples).
    colour_factor : dict
        Ratio corrected/plain standard error per parameter.
    simulated : list of dict
        Simulated states per segment at the estimate.
    """

    model: LinearSubmodel
    values: dict[str, float]
    standard_errors: dict[str, float]
    cramer_rao: dict[str, float]
    covariance: np.ndarray
    correlation: np.ndarray
    nuisance: list[dict[str, float]]
    r: dict[str, float]
    rmse: dict[str, float]
    cost: float
    converged: bool
    iterations: int
    evaluations: int
    history: list[float] = field(default_factory=list)
    message: str = ""
    residual_lag: int = 0
    colour_factor: dict[str, float] = field(default_factory=dict)
    simulated: list[dict[str, np.ndarray]] = field(default_factory=list)


@numba.njit(cache=True)
def _lti_run(phi, gam, x0, w, m, n_out):  # pragma: no cover - compiled
    """States at every m-th step of x_{j+1} = phi x_j + gam w_j (x at step 0 = x0)."""
    n = phi.shape[0]
    nw = gam.shape[1]
    out = np.empty((n_out, n))
    x = x0.copy()
    xn = np.empty(n)
    for k in range(n_out):
        for i in range(n):
            out[k, i] = x[i]
        if k == n_out - 1:
            break
        for j in range(k * m, (k + 1) * m):
            for i in range(n):
                acc = 0.0
                for c in range(n):
                    acc += phi[i, c] * x[c]
                for c in range(nw):
                    acc += gam[i, c] * w[j, c]
                xn[i] = acc
            for i in range(n):
                x[i] = xn[i]
    return out


#: Nuisance-name prefixes of a segment's equation bias and of its trend's degrees.
_TREND_KEYS = ("b_", "d_", *(f"d{k}_" for k in range(2, 10)))


def trend_degree(trend: bool | int) -> int:
    """The polynomial degree of a bias trend: ``False`` 0, ``True`` 1, an integer 0-8 itself."""
    degree = int(trend)
    if not 0 <= degree <= 8:
        raise ModelError(f"the bias trend's degree must be 0-8, not {trend!r}")
    return degree


class _Prepared:
    """A segment's fine grid and input interpolants (built once per fit)."""

    def __init__(
        self, model: LinearSubmodel, seg: Segment, upsample: int, interp: str, trend: bool = False
    ):
        t = np.asarray(seg.time, float)
        if t.size < 4:
            raise DataError(f"segment {seg.label or '?'} has fewer than 4 samples")
        self.t = t
        self.dt = float(np.median(np.diff(t)))
        self.m = int(upsample)
        self.n = t.size
        self.fine = t[0] + (np.arange((self.n - 1) * self.m) + 0.5) * self.dt / self.m
        self.z = np.column_stack([np.asarray(seg.signals[o], float) for o in model.outputs])
        self.ok = np.isfinite(self.z)
        self.splines = {}
        for name in (*model.inputs, *model.external):
            v = np.asarray(seg.signals[name], float)
            if not np.all(np.isfinite(v)):
                raise DataError(f"segment {seg.label or '?'}: input {name} has gaps")
            self.splines[name] = _interpolant(t, v, interp)
        self.ext = (
            np.column_stack([self.splines[e](self.fine) for e in model.external])
            if model.external
            else np.zeros((self.fine.size, 0))
        )
        self._inputs_cache: tuple[float, np.ndarray] | None = None
        self.model = model
        self.trend = trend_degree(trend)

    def inputs(self, lag: float) -> np.ndarray:
        if self._inputs_cache is not None and self._inputs_cache[0] == lag:
            return self._inputs_cache[1]
        tt = np.clip(self.fine - lag, self.t[0], self.t[-1])
        u = (
            np.column_stack([self.splines[i](tt) for i in self.model.inputs])
            if self.model.inputs
            else np.zeros((self.fine.size, 0))
        )
        nd = len(self.model.dynamic)
        cols = [u, self.ext, np.ones((self.fine.size, nd))]
        if self.trend:  # Legendre polynomials of -1 at the segment's start, +1 at its end
            half = 0.5 * (self.t[-1] - self.t[0])
            ramp = (self.fine - 0.5 * (self.t[0] + self.t[-1])) / half
            for k in range(1, self.trend + 1):
                poly = np.polynomial.legendre.Legendre.basis(k)(ramp)
                cols.append(np.repeat(poly[:, None], nd, axis=1))
        w = np.hstack(cols)
        self._inputs_cache = (lag, w)
        return w


def _interpolant(t: np.ndarray, v: np.ndarray, kind: str):
    if kind == "cubic":
        return scipy.interpolate.CubicSpline(t, v, bc_type="natural", extrapolate=True)
    if kind == "linear":
        return lambda x: np.interp(x, t, v)
    if kind == "previous":
        return lambda x: v[np.clip(np.searchsorted(t, x, side="right") - 1, 0, v.size - 1)]
    raise ModelError(f"input interpolation must be one of {_INTERPOLATION}, not {kind!r}")


def _run(
    model: LinearSubmodel,
    values: Mapping[str, float],
    prep: _Prepared,
    x0: np.ndarray,
    bias: np.ndarray,
) -> np.ndarray:
    a, b = model.matrices(values)
    n_cmd, nd = len(model.inputs) + len(model.external), len(model.dynamic)
    unit = b[:, n_cmd:]
    cols = [b[:, :n_cmd], unit * bias[None, :nd]]
    for k in range(1, prep.trend + 1):
        cols.append(unit * bias[None, k * nd : (k + 1) * nd])
    b = np.hstack(cols)
    phi, gam = zoh(a, b, prep.dt / prep.m)
    lag = float(values[model.lag]) if model.lag else 0.0
    return _lti_run(phi, gam, np.asarray(x0, float), prep.inputs(lag), prep.m, prep.n)


def simulate(
    model: LinearSubmodel,
    values: Mapping[str, float],
    segment: Segment,
    nuisance: Mapping[str, float] | None = None,
    *,
    upsample: int = 4,
    interpolation: str = "cubic",
) -> dict[str, np.ndarray]:
    """Simulate a sub-model on one segment.

    Parameters
    ----------
    model : LinearSubmodel
    values : mapping
        Model parameters (SI).
    segment : Segment
    nuisance : mapping, optional
        ``x0_<state>``, ``b_<state>`` and (a bias trend) ``d_<state>``; default: the first
        measured sample (0 where not measured), no bias and no trend.
    upsample, interpolation
        As for :func:`output_error`.

    Returns
    -------
    dict of str to ndarray
        Every state on ``segment.time``.
    """
    trend = max(
        (k for k in range(1, 10) for key in (nuisance or {}) if key.startswith(_TREND_KEYS[k])),
        default=0,
    )
    prep = _Prepared(model, segment, upsample, interpolation, trend)
    x0, bias = _nuisance_vectors(model, segment, nuisance, trend)
    xs = _run(model, values, prep, x0, bias)
    return {s: xs[:, i] for i, s in enumerate(model.states)}


def _nuisance_vectors(
    model: LinearSubmodel,
    segment: Segment,
    nuisance: Mapping[str, float] | None,
    trend: bool | int = False,
) -> tuple[np.ndarray, np.ndarray]:
    nuisance = nuisance or {}
    x0 = np.array([nuisance.get(f"x0_{s}", _first(segment.signals.get(s))) for s in model.states])
    keys = _TREND_KEYS[: trend_degree(trend) + 1]
    bias = np.array([nuisance.get(f"{k}{s}", 0.0) for k in keys for s in model.dynamic])
    return x0, bias


def _first(v: np.ndarray | None) -> float:
    if v is None:
        return 0.0
    v = np.asarray(v, float)
    ok = np.flatnonzero(np.isfinite(v[: max(3, v.size // 20)]))
    return float(v[ok[0]]) if ok.size else 0.0


def _initial_bias(model: LinearSubmodel, values: Mapping[str, float], seg: Segment) -> np.ndarray:
    """Bias that makes the mean equation residual zero (the mean derivative is ~0)."""
    a, b = model.matrices(values)
    n_cmd = len(model.inputs) + len(model.external)
    x = np.column_stack(
        [
            np.nan_to_num(np.asarray(seg.signals.get(s, np.zeros(seg.time.size)), float))
            for s in model.states
        ]
    )
    w = (
        np.column_stack(
            [np.asarray(seg.signals[c], float) for c in (*model.inputs, *model.external)]
        )
        if n_cmd
        else np.zeros((seg.time.size, 0))
    )
    rhs = (x @ a.T + w @ b[:, :n_cmd].T).mean(axis=0)
    idx = [model.states.index(s) for s in model.dynamic]
    return -rhs[idx]


@one_blas_thread()
def output_error(
    model: LinearSubmodel,
    segments: Sequence[Segment],
    initial: Mapping[str, float],
    *,
    upsample: int = 4,
    interpolation: str = "cubic",
    max_relaxations: int = 10,
    r_tolerance: float = 0.01,
    colour_correction: bool = True,
    fixed: Mapping[str, float] | None = None,
    trend: bool | int = False,
) -> OutputErrorResult:
    """Estimate a sub-model's parameters by output error over several segments.

    Parameters
    ----------
    model : LinearSubmodel
    segments : sequence of Segment
        Manoeuvres (of one flight, typically); each gets its own initial state and
        equation biases.
    initial : mapping
        Starting values of every model parameter (e.g. the equation-error estimates of
        the stepwise regression); the dead time starts at its value here or 0.
    upsample : int, default 4
        Fine steps per sample for the simulation.
    interpolation : {"cubic", "linear", "previous"}
        How inputs are interpolated between samples.
    max_relaxations : int, default 10
        Fits with ``R`` re-estimated in between.
    r_tolerance : float, default 0.01
        Relative change of every ``R`` entry below which ``R`` has settled.
    colour_correction : bool, default True
        Correct the standard errors for coloured residuals.
    fixed : mapping, optional
        Model parameters held at these values (not estimated); with all of them fixed
        only the initial states and biases are fitted (model validation).
    trend : bool or int, default False
        Let each segment's equation biases change over the segment: ``True`` or 1
        linearly (``d_<state>``: the change from the middle to the end), an integer ``k``
        as a polynomial of degree ``k`` (Legendre polynomials over the segment; the
        coefficients of degree 2 and more are ``d2_<state>``, ``d3_<state>`` ...); for
        manoeuvres flown through a slowly changing steady forcing, such as a climb through
        a wind that grows with height (logarithmically: not a straight line in time).

    Returns
    -------
    OutputErrorResult

    Raises
    ------
    DataError
        Without segments, or with segments too short or with gaps in an input.
    ModelError
        When the information matrix is singular (a parameter the data do not determine).
    """
    if not segments:
        raise DataError(f"{model.name}: no segment to estimate from")
    if interpolation not in _INTERPOLATION:
        raise ModelError(f"interpolation must be one of {_INTERPOLATION}")
    if model.lag and interpolation == "previous" and model.lag not in (fixed or {}):
        raise ModelError(
            f"{model.name}: a dead time cannot be fitted with a zero-order hold of the input "
            "(use interpolation 'cubic' or 'linear')"
        )
    preps = [_Prepared(model, s, upsample, interpolation, trend) for s in segments]
    fixed = dict(fixed or {})
    names = tuple(p for p in model.parameters if p not in fixed)
    missing = [p for p in names if p not in initial and p != model.lag]
    if missing:
        raise ModelError(f"{model.name}: no starting value for {missing}")
    n_par = len(names)
    ns, nd = len(model.states), len(model.dynamic)
    trend = trend_degree(trend)
    n_nui = ns + nd * (1 + trend)
    theta0 = [float(initial.get(p, 0.0)) for p in names]
    start_values = {**fixed, **dict(zip(names, theta0, strict=True))}
    for seg in segments:
        x0, _ = _nuisance_vectors(model, seg, None)
        theta0.extend(x0)
        theta0.extend(_initial_bias(model, start_values, seg))
        theta0.extend([0.0] * nd * trend)
    theta = np.array(theta0, float)
    n_out = len(model.outputs)
    rows = [int(p.ok.sum()) for p in preps]
    offsets = np.concatenate([[0], np.cumsum(rows)])

    def unpack(th: np.ndarray) -> tuple[dict[str, float], list[tuple[np.ndarray, np.ndarray]]]:
        values = {**fixed, **dict(zip(names, th[:n_par], strict=True))}
        nui = []
        for k in range(len(preps)):
            blk = th[n_par + k * n_nui : n_par + (k + 1) * n_nui]
            nui.append((blk[:ns], blk[ns:]))
        return values, nui

    out_idx = [model.states.index(o) for o in model.outputs]

    def simulate_all(th: np.ndarray) -> list[np.ndarray]:
        values, nui = unpack(th)
        return [
            _run(model, values, p, x0, b)[:, out_idx] for p, (x0, b) in zip(preps, nui, strict=True)
        ]

    def seg_residual(k: int, th: np.ndarray, w: np.ndarray) -> np.ndarray:
        values, nui = unpack(th)
        p = preps[k]
        with np.errstate(over="ignore", invalid="ignore"):
            y = _run(model, values, p, nui[k][0], nui[k][1])[:, out_idx]
            r = ((p.z - y) * w[None, :])[p.ok]
        # an unstable trial step diverges: a large finite residual rejects it
        return np.clip(np.nan_to_num(r, nan=1e6, posinf=1e6, neginf=-1e6), -1e6, 1e6)

    def residuals(th: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.concatenate([seg_residual(k, th, w) for k in range(len(preps))])

    def jacobian(th: np.ndarray, w: np.ndarray, central: bool = False) -> np.ndarray:
        """Finite-difference output sensitivities: a model parameter changes every
        segment, a segment's initial state and bias only its own."""
        jac = np.zeros((int(offsets[-1]), th.size))
        base = [None if central else seg_residual(k, th, w) for k in range(len(preps))]
        for j in range(th.size):
            h = 1e-6 * max(abs(th[j]), scale[j])
            segs = range(len(preps)) if j < n_par else [(j - n_par) // n_nui]
            tp = th.copy()
            tp[j] += h
            tm = th.copy()
            if central:
                tm[j] -= h
            for k in segs:
                lo = seg_residual(k, tm, w) if central else base[k]
                jac[offsets[k] : offsets[k + 1], j] = (seg_residual(k, tp, w) - lo) / (
                    2 * h if central else h
                )
        return jac

    r_diag = _r_estimate(preps, simulate_all(theta))
    if not np.all(r_diag > 0):
        raise DataError(f"{model.name}: an output is constant; nothing to fit")
    scale = np.maximum(np.abs(theta), 1e-3)
    history: list[float] = []
    evaluations = 0
    converged = False
    message = ""
    fit = None
    iterations = 0
    for iterations in range(1, max_relaxations + 1):  # noqa: B007 - used after the loop
        w = 1.0 / np.sqrt(r_diag)
        fit = scipy.optimize.least_squares(
            residuals,
            theta,
            jac=jacobian,
            args=(w,),
            method="trf",
            tr_solver="exact",
            x_scale=scale,
            xtol=1e-9,
            ftol=1e-9,
            gtol=1e-9,
            max_nfev=200 * theta.size,
        )
        evaluations += int(fit.nfev)
        theta = fit.x
        history.append(float(fit.cost))
        message = str(fit.message)
        r_new = _r_estimate(preps, simulate_all(theta))
        settled = np.all(np.abs(r_new - r_diag) <= r_tolerance * r_diag)
        r_diag = r_new
        if settled and fit.status > 0:
            converged = True
            break
    assert fit is not None
    # information matrix and covariance at the estimate with the final R
    w = 1.0 / np.sqrt(r_diag)
    jac = jacobian(theta, w, central=True)
    info = jac.T @ jac
    try:
        info_inv = np.linalg.inv(info)
    except np.linalg.LinAlgError:
        info_inv = np.full_like(info, np.nan)
    if not np.all(np.isfinite(info_inv)) or np.any(np.diag(info_inv) <= 0):
        raise ModelError(
            f"{model.name}: the data do not determine the parameters {list(names)} "
            "(singular information matrix): excite the axis more or simplify the model"
        )
    ys = simulate_all(theta)
    cov = info_inv
    max_lag = 0
    if colour_correction:
        mid = np.zeros_like(info)
        for k, (p, y) in enumerate(zip(preps, ys, strict=True)):
            rk = (p.z - y) * w[None, :]
            jk = _segment_rows(jac, offsets[k], p.ok)
            for a in range(n_out):
                for b in range(n_out):
                    va, vb = np.nan_to_num(rk[:, a]), np.nan_to_num(rk[:, b])
                    c, lag = residual_autocovariance(va, vb)
                    max_lag = max(max_lag, lag)
                    mid += coloured_information(jk[a], c, jk[b])
        cov = info_inv @ mid @ info_inv
        cov = 0.5 * (cov + cov.T)
    values, nui = unpack(theta)
    cr = np.sqrt(np.diag(info_inv)[:n_par])
    se = np.sqrt(np.maximum(np.diag(cov)[:n_par], np.diag(info_inv)[:n_par]))
    cov_model = cov[:n_par, :n_par]
    d = np.sqrt(np.diag(cov_model))
    corr = cov_model / np.outer(d, d) if n_par else np.zeros((0, 0))
    nuisance = []
    for x0, b in nui:
        entry = {f"x0_{s}": float(v) for s, v in zip(model.states, x0, strict=True)}
        entry.update({f"b_{s}": float(v) for s, v in zip(model.dynamic, b[:nd], strict=True)})
        for k in range(1, trend + 1):
            coef = b[k * nd : (k + 1) * nd]
            entry.update(
                {f"{_TREND_KEYS[k]}{s}": float(v) for s, v in zip(model.dynamic, coef, strict=True)}
            )
        nuisance.append(entry)
    simulated = []
    for p, (x0, b) in zip(preps, nui, strict=True):
        xs = _run(model, values, p, x0, b)
        simulated.append({s: xs[:, i] for i, s in enumerate(model.states)})
    all_res = np.concatenate(
        [np.where(p.ok, p.z - y, np.nan) for p, y in zip(preps, ys, strict=True)]
    )
    rmse = {o: float(np.sqrt(np.nanmean(all_res[:, i] ** 2))) for i, o in enumerate(model.outputs)}
    return OutputErrorResult(
        model=model,
        values={k: float(values[k]) for k in names},
        standard_errors=dict(zip(names, se.tolist(), strict=True)),
        cramer_rao=dict(zip(names, cr.tolist(), strict=True)),
        covariance=cov_model,
        correlation=corr,
        nuisance=nuisance,
        r={o: float(v) for o, v in zip(model.outputs, r_diag, strict=True)},
        rmse=rmse,
        cost=float(0.5 * np.sum(residuals(theta, w) ** 2)),
        converged=converged,
        iterations=iterations,
        evaluations=evaluations,
        history=history,
        message=message,
        residual_lag=max_lag,
        colour_factor={n: float(s / c) for n, s, c in zip(names, se, cr, strict=True)},
        simulated=simulated,
    )


def _r_estimate(preps: Sequence[_Prepared], ys: Sequence[np.ndarray]) -> np.ndarray:
    num = sum(
        np.nansum(np.where(p.ok, (p.z - y) ** 2, 0.0), axis=0)
        for p, y in zip(preps, ys, strict=True)
    )
    den = sum(p.ok.sum(axis=0) for p in preps)
    return np.asarray(num, float) / np.maximum(np.asarray(den, float), 1.0)


def _segment_rows(jac: np.ndarray, start: int, ok: np.ndarray) -> list[np.ndarray]:
    """Per output, the segment's Jacobian rows on the full sample grid (zero where missing)."""
    n, n_out = ok.shape
    flat = np.flatnonzero(ok.ravel())  # row-major: sample, then output
    rows = np.zeros((n * n_out, jac.shape[1]))
    rows[flat] = jac[start : start + flat.size]
    rows = rows.reshape(n, n_out, -1)
    return [rows[:, a, :] for a in range(n_out)]
