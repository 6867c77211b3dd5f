"""Linear models of a control-augmented multirotor and the wind-augmented system.

Model (seed paper, model-structure table), 12 states in the paper's order
``[x y z phi theta psi u v w p q r]`` and 4 inputs ``[d_roll d_pitch d_plunge d_yaw]``,
all perturbations from the calm-air equilibrium of one steady ascent rate ``V_zeq``::

    xdot = u (+ Wx)        phidot = p        udot = X_theta*theta + X_u*u
    ydot = v (+ Wy)        thetadot = q      vdot = Y_phi*phi + Y_v*v
    zdot = w (+ Wz)        psidot = r        wdot = Z_w*w + Z_delta*d_plunge
    pdot = L_phi*phi + L_p*p + L_delta*d_roll     (+ L_v*v)
    qdot = M_theta*theta + M_q*q + M_delta*d_pitch (+ M_u*u)
    rdot = N_psi*psi + N_r*r + N_delta*d_yaw

The rotor terms in brackets are windval's additions to the paper's structure (zero unless a
descriptor gives them): blade flapping tilts each rotor's disc away from the air flowing
through it, a pitching moment ``M_u`` (> 0, nose up, for air from ahead: ``u > 0``) and a
rolling moment ``L_v`` (< 0) proportional to the air-relative velocity (RotorPy's
``-k_flap w (v_hub x e_z)``, Folk et al. 2023: ``M_u = 4 k_flap w / I_yy`` by hand).  They act
on the air-relative velocity, so the wind enters the attitude equations through them too.
The ascent-rate dependence of the drag derivatives is carried by the descriptor's rates
(one model per ascent rate, scheduled by :mod:`windval.uas.schedule`).

i.e. ``dx/dt = A x + B u + Gamma W`` with ``Gamma = [I3; 0; 0; 0]``: the wind enters only
the position kinematics, velocities are air-relative, and the measured (inertial, GPS)
velocity is ``V = u_r + W``.

Frames and signs
----------------
Axes are NED / FRD: ``phi > 0`` right wing down, ``theta > 0`` nose up, ``psi > 0``
clockwise seen from above, ``z`` and ``w`` positive down (a climb at ``V_zeq`` has
``w_eq = -V_zeq``).  Velocities and wind are expressed in the *heading frame* (NED rotated
about down by the heading; x forward-level, y right).  The wind ``W = [Wx Wy Wz]`` is the
velocity of the air over ground (the direction it moves towards).

In a steady state ``udot = 0`` gives ``u = -(X_theta/X_u) theta`` and so the static
inversion ``Wx = Vx + k_x theta``, ``Wy = Vy + k_y phi`` with ``k_x = X_theta/X_u > 0``
and ``k_y = Y_phi/Y_v < 0``.  The vehicle tilts *into* the wind: a wind from the north
with the nose pointing north (``Wx < 0``) gives ``theta < 0`` (nose down, thrust tilted
forward, towards the wind); a wind from the east (``Wy < 0``) gives ``phi > 0`` (right
wing down, thrust tilted towards the east).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from windval.config.aircraft import INPUT_ORDER, PARAMETER_DIMENSIONS, STATE_ORDER, Aircraft
from windval.errors import ModelError

__all__ = [
    "LinearModel",
    "AugmentedModel",
    "ObservabilityReport",
    "TiltGains",
    "linear_model",
    "model_from_parameters",
    "augmented_model",
    "observability",
    "steady_tilt_gains",
    "static_inversion",
    "REDUCED_OUTPUTS",
    "PAPER_OUTPUTS",
]

#: Outputs of the recommended 12-state model (no position states).
REDUCED_OUTPUTS: tuple[str, ...] = ("phi", "theta", "psi", "Vx", "Vy", "Vz", "p", "q", "r")
#: Outputs of the paper's 15-state model.
PAPER_OUTPUTS: tuple[str, ...] = ("x", "y", "z", *REDUCED_OUTPUTS)
_WIND_NAMES = ("Wx", "Wy", "Wz")
_AXES = ("x", "y", "z")
#: Drag parameter that makes each wind axis observable.
_DRAG = {"x": "X_u", "y": "Y_v", "z": "Z_w"}

_S = {name: i for i, name in enumerate(STATE_ORDER)}


@dataclass(frozen=True)
class LinearModel:
    """Continuous-time linear model ``dx/dt = A x + B u + Gamma W`` at one ascent rate.

    Attributes
    ----------
    ascent_rate : float
        Equilibrium climb rate ``V_zeq`` (m/s, positive up).
    A : ndarray, shape (12, 12)
        State matrix (1/s and 1/s^2 entries; SI, radians).
    B : ndarray, shape (12, 4)
        Input matrix.
    Gamma : ndarray, shape (12, 3)
        Wind (disturbance) matrix, ``[I3; 0; 0; 0]``.
    frame : {"heading", "body"}
        Frame of the velocity states (see :mod:`windval.uas.aircraft`).
    parameters : Mapping of str to float
        Every parameter of ``PARAMETER_DIMENSIONS`` in SI (structurally absent ones are 0).
    standard_errors : Mapping of str to float or None
        Standard errors in SI (None where unknown or absent).
    name : str
        Aircraft name the model came from.
    """

    ascent_rate: float
    A: np.ndarray
    B: np.ndarray
    Gamma: np.ndarray
    frame: Literal["heading", "body"]
    parameters: Mapping[str, float]
    standard_errors: Mapping[str, float | None] = field(default_factory=dict)
    name: str = ""
    state_names: tuple[str, ...] = STATE_ORDER
    input_names: tuple[str, ...] = INPUT_ORDER

    def with_parameters(self, **changes: float) -> LinearModel:
        """Return the model rebuilt with some parameters replaced (SI values)."""
        params = dict(self.parameters)
        for k, v in changes.items():
            if k not in PARAMETER_DIMENSIONS:
                raise ModelError(f"unknown parameter {k!r}")
            params[k] = float(v)
        return model_from_parameters(
            params,
            ascent_rate=self.ascent_rate,
            frame=self.frame,
            standard_errors=self.standard_errors,
            name=self.name,
        )


def model_from_parameters(
    parameters: Mapping[str, float],
    *,
    ascent_rate: float = 0.0,
    frame: Literal["heading", "body"] = "heading",
    standard_errors: Mapping[str, float | None] | None = None,
    name: str = "",
) -> LinearModel:
    """Assemble ``A``, ``B`` and ``Gamma`` from named parameters.

    Parameters
    ----------
    parameters : Mapping of str to float
        Parameter values in SI (radians); missing parameters are structurally zero.
    ascent_rate : float, default 0
        ``V_zeq`` (m/s, positive up); enters only in the body frame.
    frame : {"heading", "body"}
        With ``"body"`` the position kinematics get the ``G_w`` terms
        ``xdot = u - V_zeq*theta`` and ``ydot = v + V_zeq*phi``.
    standard_errors : Mapping, optional
        Standard errors (SI) kept with the model.
    name : str, optional
        Aircraft name.

    Returns
    -------
    LinearModel
    """
    unknown = set(parameters) - set(PARAMETER_DIMENSIONS)
    if unknown:
        raise ModelError(f"unknown parameters {sorted(unknown)}")
    if frame not in ("heading", "body"):
        raise ModelError(f"frame must be 'heading' or 'body', not {frame!r}")
    p = {k: float(parameters.get(k, 0.0)) for k in PARAMETER_DIMENSIONS}
    a = np.zeros((12, 12))
    b = np.zeros((12, 4))
    x, y, z, phi, th, psi, u, v, w, pp, qq, rr = range(12)
    a[x, u] = a[y, v] = a[z, w] = 1.0
    a[phi, pp] = a[th, qq] = a[psi, rr] = 1.0
    a[u, th], a[u, u] = p["X_theta"], p["X_u"]
    a[v, phi], a[v, v] = p["Y_phi"], p["Y_v"]
    a[w, w] = p["Z_w"]
    a[pp, phi], a[pp, pp], a[pp, v] = p["L_phi"], p["L_p"], p["L_v"]
    a[qq, th], a[qq, qq], a[qq, u] = p["M_theta"], p["M_q"], p["M_u"]
    a[rr, psi], a[rr, rr] = p["N_psi"], p["N_r"]
    b[pp, 0], b[qq, 1], b[w, 2], b[rr, 3] = p["L_delta"], p["M_delta"], p["Z_delta"], p["N_delta"]
    if frame == "body":
        a[x, th] = -ascent_rate
        a[y, phi] = ascent_rate
    gamma = np.zeros((12, 3))
    gamma[0:3, 0:3] = np.eye(3)
    se = {k: (None if standard_errors is None else standard_errors.get(k)) for k in p}
    return LinearModel(
        ascent_rate=float(ascent_rate),
        A=a,
        B=b,
        Gamma=gamma,
        frame=frame,
        parameters=p,
        standard_errors=se,
        name=name,
    )


def linear_model(
    aircraft: Aircraft, ascent_rate: float, *, frame: Literal["heading", "body"] | None = None
) -> LinearModel:
    """Build the linear model of ``aircraft`` identified at ``ascent_rate``.

    Parameters
    ----------
    aircraft : Aircraft
        Descriptor (see :func:`windval.uas.aircraft.load_aircraft`).
    ascent_rate : float
        One of the descriptor's ascent rates (m/s, positive up).
    frame : {"heading", "body"}, optional
        Velocity frame; defaults to the descriptor's ``conventions.frame``.

    Returns
    -------
    LinearModel

    Raises
    ------
    windval.errors.ConfigError
        If the descriptor has no model at that rate.
    """
    params = aircraft.parameters(ascent_rate)
    values = {k: q.si(PARAMETER_DIMENSIONS[k]) for k, q in params.items()}
    ses = {k: q.se_si(PARAMETER_DIMENSIONS[k]) for k, q in params.items()}
    return model_from_parameters(
        values,
        ascent_rate=aircraft.rate_entry(ascent_rate).ascent_rate.si(),
        frame=frame or aircraft.conventions.frame,
        standard_errors=ses,
        name=aircraft.name,
    )


@dataclass(frozen=True)
class AugmentedModel:
    """Wind-augmented continuous-time system ``dx_A/dt = A x_A + B u + G n``, ``y = C x_A``.

    ``form="paper"``: the seed's 15 states ``[x y z phi theta psi u v w p q r Wx Wy Wz]``,
    ``A_A = [[A, Gamma], [0, 0]]``, ``B_A = [B; 0]``, ``C_A = [I12 | [0; 0; I3; 0]]``,
    outputs ``[x y z phi theta psi Vx Vy Vz p q r]``.

    ``form="reduced"`` (recommended): the position states are dropped (they carry no wind
    information and GPS position errors are coloured): 12 states
    ``[phi theta psi u v w p q r Wx Wy Wz]``, outputs ``[phi theta psi Vx Vy Vz p q r]``.

    ``G`` maps the process noises (one per non-wind state plus three wind random-walk
    noises) into the states.  With ``wind_noise="correlated"`` a wind increment also
    enters the air-relative velocity with the opposite sign (the inertial velocity
    cannot jump when the wind changes).

    Attributes
    ----------
    A, B, C, G : ndarray
        System, input, output and noise-input matrices.
    state_names, output_names, input_names, noise_names : tuple of str
    noise_groups : tuple of str
        Group of each noise column: position, attitude, velocity, rates, wind_h, wind_v.
    wind_states : tuple of int
        Indices of ``Wx, Wy, Wz`` in the state vector.
    form : {"paper", "reduced"}
    base : LinearModel
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    G: np.ndarray
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    noise_names: tuple[str, ...]
    noise_groups: tuple[str, ...]
    wind_states: tuple[int, int, int]
    form: Literal["paper", "reduced"]
    base: LinearModel

    @property
    def A_A(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Wind-augmented state matrix (alias of ``A``)."""
        return self.A

    @property
    def B_A(self) -> np.ndarray:  # noqa: N802
        """Wind-augmented input matrix (alias of ``B``)."""
        return self.B

    @property
    def C_A(self) -> np.ndarray:  # noqa: N802
        """Wind-augmented output matrix (alias of ``C``)."""
        return self.C

    def select_outputs(self, outputs: Sequence[str]) -> AugmentedModel:
        """Return the system with only the named outputs (in the given order)."""
        missing = [o for o in outputs if o not in self.output_names]
        if missing:
            raise ModelError(f"unknown outputs {missing}; available {list(self.output_names)}")
        rows = [self.output_names.index(o) for o in outputs]
        return replace(self, C=self.C[rows], output_names=tuple(outputs))


def augmented_model(
    model: LinearModel,
    form: Literal["paper", "reduced"] = "reduced",
    *,
    wind_noise: Literal["correlated", "independent"] = "correlated",
) -> AugmentedModel:
    """Append the wind as three random-walk states to a linear model.

    Parameters
    ----------
    model : LinearModel
    form : {"reduced", "paper"}
        ``"paper"`` keeps the position states (15 states, the seed's ``A_A, B_A, C_A``);
        ``"reduced"`` drops them (12 states, the recommended form).
    wind_noise : {"correlated", "independent"}
        Input direction of the wind random-walk noise (see :class:`AugmentedModel`).

    Returns
    -------
    AugmentedModel
    """
    a12, b12, g12 = model.A, model.B, model.Gamma
    a_full = np.zeros((15, 15))
    a_full[:12, :12] = a12
    a_full[:12, 12:] = g12
    b_full = np.zeros((15, 4))
    b_full[:12] = b12
    c_full = np.zeros((12, 15))
    c_full[:, :12] = np.eye(12)
    c_full[6:9, 12:15] = np.eye(3)
    if model.frame == "body":  # heading-frame velocity seen from body-axis states
        c_full[6, _S["theta"]] = -model.ascent_rate
        c_full[7, _S["phi"]] = model.ascent_rate
    groups12 = ("position",) * 3 + ("attitude",) * 3 + ("velocity",) * 3 + ("rates",) * 3
    g_full = np.zeros((15, 15))
    g_full[:12, :12] = np.eye(12)
    g_full[12:15, 12:15] = np.eye(3)
    if wind_noise == "correlated":
        g_full[6:9, 12:15] = -np.eye(3)
    elif wind_noise != "independent":
        raise ModelError(f"wind_noise must be 'correlated' or 'independent', not {wind_noise!r}")
    state_names = (*STATE_ORDER, *_WIND_NAMES)
    noise_names = tuple(f"n_{s}" for s in state_names)
    noise_groups = (*groups12, "wind_h", "wind_h", "wind_v")
    if form == "paper":
        keep, outs = list(range(15)), PAPER_OUTPUTS
        out_rows = list(range(12))
    elif form == "reduced":
        keep, outs = list(range(3, 15)), REDUCED_OUTPUTS
        out_rows = list(range(3, 12))
    else:
        raise ModelError(f"form must be 'paper' or 'reduced', not {form!r}")
    a = a_full[np.ix_(keep, keep)]
    if form == "reduced" and np.any(a_full[np.ix_(keep, [0, 1, 2])]):  # pragma: no cover
        raise ModelError("the model feeds position back into the dynamics; use form='paper'")
    return AugmentedModel(
        A=a,
        B=b_full[keep],
        C=c_full[np.ix_(out_rows, keep)],
        G=g_full[np.ix_(keep, keep)],
        state_names=tuple(state_names[i] for i in keep),
        output_names=outs,
        input_names=INPUT_ORDER,
        noise_names=tuple(noise_names[i] for i in keep),
        noise_groups=tuple(noise_groups[i] for i in keep),
        wind_states=tuple(len(keep) - 3 + i for i in range(3)),  # type: ignore[arg-type]
        form=form,
        base=model,
    )


# ---------------------------------------------------------------------------------------
# observability


@dataclass(frozen=True)
class ObservabilityReport:
    """Result of :func:`observability`.

    Attributes
    ----------
    rank : int
        Rank of the observability matrix ``[C; C A; ...; C A^(n-1)]``.
    n_states : int
    observable : bool
        ``rank == n_states``.
    detectable : bool
        Every unobservable mode is asymptotically stable (a steady-state Kalman filter
        exists).
    wind_observable : dict
        Per wind axis ``"x"``, ``"y"``, ``"z"``: is the wind component observable.
    drag_t_ratio : dict
        Per axis: ``|X_u|/SE(X_u)`` (``Y_v``, ``Z_w``) or None if the SE is unknown.
    weak : dict
        Per axis: True if the drag parameter that carries that wind component is not
        significantly different from zero (t-ratio below the threshold), None if unknown.
    unobservable_states : tuple of str
        States with a component in the unobservable subspace.
    outputs : tuple of str
    """

    rank: int
    n_states: int
    observable: bool
    detectable: bool
    wind_observable: dict[str, bool]
    drag_t_ratio: dict[str, float | None]
    weak: dict[str, bool | None]
    unobservable_states: tuple[str, ...]
    outputs: tuple[str, ...]

    def require(self, axes: Sequence[str] = ("x", "y")) -> None:
        """Raise :class:`~windval.errors.ModelError` unless the set-up can estimate wind.

        Parameters
        ----------
        axes : sequence of str, default ("x", "y")
            Wind axes that must be observable.
        """
        bad = [ax for ax in axes if not self.wind_observable[ax]]
        if bad:
            raise ModelError(
                f"wind component(s) {bad} unobservable with outputs {list(self.outputs)} "
                f"(rank {self.rank} of {self.n_states}); the drag parameter(s) "
                f"{[_DRAG[a] for a in bad]} must be non-zero and a velocity measurement present"
            )
        if not self.detectable:
            raise ModelError(
                f"states {list(self.unobservable_states)} are unobservable and not stable with "
                f"outputs {list(self.outputs)}: no steady-state observer exists "
                "(drop the position states or measure position)"
            )


def _observable_basis(a: np.ndarray, c: np.ndarray, tol: float) -> np.ndarray:
    """Orthonormal basis of the row space of the observability matrix (Krylov)."""
    n = a.shape[0]

    def orth(m: np.ndarray) -> np.ndarray:
        if m.size == 0:
            return np.zeros((n, 0))
        u, s, _ = np.linalg.svd(m, full_matrices=False)
        return u[:, s > tol]

    basis = orth(c.T)
    new = basis
    for _ in range(n):
        w = a.T @ new
        for _ in range(2):  # re-orthogonalise twice for stability
            w = w - basis @ (basis.T @ w)
        new = orth(w)
        if new.shape[1] == 0:
            break
        basis = np.hstack([basis, new])
    return basis


def observability(
    model: LinearModel | AugmentedModel,
    outputs: Sequence[str] | None = None,
    *,
    form: Literal["paper", "reduced"] = "paper",
    threshold: float = 2.0,
    require: bool = False,
) -> ObservabilityReport:
    """Observability of the wind-augmented system.

    Parameters
    ----------
    model : LinearModel or AugmentedModel
        A linear model is augmented with ``form`` first.
    outputs : sequence of str, optional
        Subset of outputs to use (default: all outputs of the system).
    form : {"paper", "reduced"}, default "paper"
        Augmentation used for a :class:`LinearModel`.
    threshold : float, default 2
        A wind axis is *weakly* observable if ``|drag|/SE(drag) < threshold``
        (``X_u`` for x, ``Y_v`` for y, ``Z_w`` for z).
    require : bool, default False
        If True, raise :class:`~windval.errors.ModelError` unless both horizontal wind
        components are observable and the system is detectable.

    Returns
    -------
    ObservabilityReport
    """
    aug = augmented_model(model, form) if isinstance(model, LinearModel) else model
    if outputs is not None:
        aug = aug.select_outputs(outputs)
    a, c = aug.A, aug.C
    n = a.shape[0]
    scale = max(1.0, float(np.abs(a).max()), float(np.abs(c).max()))
    tol = 1e-9 * scale
    basis = _observable_basis(a, c, tol)
    rank = basis.shape[1]
    proj = np.eye(n) - basis @ basis.T
    unobs = tuple(aug.state_names[i] for i in range(n) if np.linalg.norm(proj[:, i]) > 1e-6)
    wind_obs = {
        ax: bool(np.linalg.norm(proj[:, idx]) <= 1e-6)
        for ax, idx in zip(_AXES, aug.wind_states, strict=True)
    }
    # detectability: PBH test on the marginally stable / unstable eigenvalues
    detectable = True
    for lam in np.linalg.eigvals(a):
        if lam.real >= -1e-9:
            pbh = np.vstack([a - lam * np.eye(n), c])
            if np.linalg.matrix_rank(pbh, tol=tol) < n:
                detectable = False
                break
    t_ratio: dict[str, float | None] = {}
    weak: dict[str, bool | None] = {}
    for ax, par in _DRAG.items():
        value = aug.base.parameters.get(par, 0.0)
        se = aug.base.standard_errors.get(par)
        if se is None or se == 0:
            t_ratio[ax] = None if value != 0 else 0.0
            weak[ax] = None if value != 0 else True
        else:
            t_ratio[ax] = abs(value) / se
            weak[ax] = t_ratio[ax] < threshold
    report = ObservabilityReport(
        rank=rank,
        n_states=n,
        observable=rank == n,
        detectable=detectable,
        wind_observable=wind_obs,
        drag_t_ratio=t_ratio,
        weak=weak,
        unobservable_states=unobs,
        outputs=aug.output_names,
    )
    if require:
        report.require()
    return report


# ---------------------------------------------------------------------------------------
# steady state


@dataclass(frozen=True)
class TiltGains:
    """Steady-state relations between wind and attitude of one model.

    Attributes
    ----------
    k_x, k_y : float
        Static-inversion gains (m/s per rad): ``Wx = Vx + k_x*theta``,
        ``Wy = Vy + k_y*phi``; ``k_x = X_theta/X_u``, ``k_y = Y_phi/Y_v`` in the heading
        frame (body frame: ``k_x + V_zeq`` and ``k_y - V_zeq``).
    k_x_se, k_y_se : float or None
        First-order standard errors of the gains from the parameter SEs.
    tilt_deg_per_mps_x, tilt_deg_per_mps_y : float
        Steady tilt per m/s of wind (degrees), ``degrees(1/|k|)``.
    theta_per_d_pitch, phi_per_d_roll : float
        Static attitude response to the lean command, ``-M_delta/M_theta``,
        ``-L_delta/L_phi``.
    drag_time_x, drag_time_y : float
        ``1/|X_u|``, ``1/|Y_v|`` (s).
    k_z : float
        Vertical inversion gain ``Z_delta/Z_w`` (m/s per unit throttle):
        ``Wz = Vz + k_z*d_plunge``; the static vertical-velocity response to a unit
        throttle is ``-k_z`` (down positive), i.e. a climb of ``k_z`` m/s.
    """

    k_x: float
    k_y: float
    k_x_se: float | None
    k_y_se: float | None
    tilt_deg_per_mps_x: float
    tilt_deg_per_mps_y: float
    theta_per_d_pitch: float
    phi_per_d_roll: float
    drag_time_x: float
    drag_time_y: float
    k_z: float


def _ratio(num: float, den: float) -> float:
    return num / den if den != 0 else float("inf") if num != 0 else float("nan")


def _ratio_se(num: float, den: float, se_num: float | None, se_den: float | None) -> float | None:
    if se_num is None or se_den is None or num == 0 or den == 0:
        return None
    return abs(num / den) * float(np.hypot(se_num / num, se_den / den))


def steady_tilt_gains(model: LinearModel) -> TiltGains:
    """Steady-state tilt gains of a model (research notes 1.6).

    Parameters
    ----------
    model : LinearModel

    Returns
    -------
    TiltGains
    """
    p, se = model.parameters, model.standard_errors
    k_x = _ratio(p["X_theta"], p["X_u"])
    k_y = _ratio(p["Y_phi"], p["Y_v"])
    if model.frame == "body":
        k_x += model.ascent_rate
        k_y -= model.ascent_rate
    return TiltGains(
        k_x=k_x,
        k_y=k_y,
        k_x_se=_ratio_se(p["X_theta"], p["X_u"], se.get("X_theta"), se.get("X_u")),
        k_y_se=_ratio_se(p["Y_phi"], p["Y_v"], se.get("Y_phi"), se.get("Y_v")),
        tilt_deg_per_mps_x=float(np.degrees(1.0 / abs(k_x))) if k_x else float("inf"),
        tilt_deg_per_mps_y=float(np.degrees(1.0 / abs(k_y))) if k_y else float("inf"),
        theta_per_d_pitch=_ratio(-p["M_delta"], p["M_theta"]),
        phi_per_d_roll=_ratio(-p["L_delta"], p["L_phi"]),
        drag_time_x=_ratio(1.0, abs(p["X_u"])),
        drag_time_y=_ratio(1.0, abs(p["Y_v"])),
        k_z=_ratio(p["Z_delta"], p["Z_w"]),
    )


def static_inversion(
    model: LinearModel,
    theta: np.ndarray,
    phi: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    vz: np.ndarray | None = None,
    d_plunge: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Steady-state inversion of the model: wind from attitude and measured velocity.

    Parameters
    ----------
    model : LinearModel
    theta, phi : array_like
        Pitch and roll (rad), perturbations from the calm-air trim (zero).
    vx, vy : array_like
        Measured inertial velocity in the heading frame (m/s).
    vz, d_plunge : array_like, optional
        Vertical velocity perturbation ``VD + V_zeq`` (m/s, down) and throttle
        deviation; both needed for the vertical component.

    Returns
    -------
    wx, wy : ndarray
        Heading-frame wind (m/s, moving towards +x forward and +y right).
    wz : ndarray or None
        Vertical wind (m/s, positive down) if ``vz`` was given.

    Raises
    ------
    windval.errors.ModelError
        If ``X_u`` or ``Y_v`` is zero (the inversion does not exist).
    """
    g = steady_tilt_gains(model)
    if not (np.isfinite(g.k_x) and np.isfinite(g.k_y)):
        raise ModelError("static inversion needs X_u != 0 and Y_v != 0")
    wx = np.asarray(vx, float) + g.k_x * np.asarray(theta, float)
    wy = np.asarray(vy, float) + g.k_y * np.asarray(phi, float)
    wz = None
    if vz is not None:
        wz = np.asarray(vz, float).copy()
        if d_plunge is not None and model.parameters["Z_w"] != 0:
            wz = wz + g.k_z * np.asarray(d_plunge, float)
    return wx, wy, wz
