"""The drag's growth with airspeed: from a linear model's airspeed to the true one.

The models of :mod:`windval.uas.models` are linear: the horizontal drag acceleration is
``X_u u_a`` (``Y_v v_a``), a derivative identified from small perturbations at one ascent
rate.  A multirotor's drag is not linear: beside the rotors' H-force and induced drag
(proportional to the airspeed) the airframe has parasitic drag ``c_D |V_a| V_a``, so that
the tilt per m/s of wind grows with the wind (the twin's Solo: 0.84 deg per m/s near calm,
about 1.0 at 2-3 m/s).  A model identified from sweeps at about 1 m/s therefore reads a
hover in 3 m/s of wind 10-25 % high, growing with the wind.

The drag curve of a descriptor (``drag.quadratic``, ``k_2`` [m-1], fitted by
:func:`windval.uas.sysid.drag.fit_drag_curve` from steady translations) writes the drag
acceleration along each horizontal body axis as::

    D_x = -(k_1x + k_2 |V_a|) u_a,    |V_a| = sqrt(u_a^2 + v_a^2 + V_z^2)

and a rate's identified ``X_u`` as the same curve's least-squares slope over the airspeeds
of its own identification manoeuvres, ``|X_u| = k_1x + k_2 A_r`` with ``A_r`` the rate's
``drag_reference_airspeed`` (``E[|V_a| u^2] / E[u^2]`` over the manoeuvres; without it, the
small-perturbation value ``|V_z|``).  The linear filter explains the drag force it sees with
the airspeed ``u_lin``: ``X_u u_lin = D_x``.  At steady state (and for the slow part of the
wind that a block mean keeps) the true airspeed solves::

    (k_1x + k_2 |V_a|) u_a = |X_u| u_lin  (and the same for v)

which :func:`airspeed_from_linear` solves by fixed-point iteration on ``|V_a|`` (a
contraction: ``k_2 |V_a|`` is a fraction of the drag).  The wind is then the ground velocity
less that airspeed.

A descriptor calibrated against an anemometer (``windval calibrate``) has no drag curve but
a tilt curve the models must reproduce (``tilt_calibration.models_follow``): one truth per
aircraft.  The linear model's airspeed ``u_lin = -(k_x θ, k_y φ)`` (its steady gains, so
``τ = |(u_x/k_x, u_y/k_y)|`` is the lean it explains) keeps its direction and takes the
curve's speed, ``|a| = S(τ)`` (:func:`curve_airspeed`), so that at steady state the steady
inversion and DRBWindPro read the tilt method's wind.  Without either nothing changes (the
linear drag is assumed, and the estimate's ``windval_notes`` say so).
"""

from __future__ import annotations

import numpy as np

from windval.config.aircraft import Aircraft, TiltCalibration
from windval.errors import ModelError
from windval.uas.models import linear_model, static_inversion, steady_tilt_gains
from windval.uas.result import rotate_to_ned

__all__ = [
    "reference_airspeed",
    "airspeed_from_linear",
    "curve_speed",
    "curve_airspeed",
    "drag_correction",
    "steady_wind",
    "wind_from_states",
    "LINEAR_DRAG_NOTE",
]

#: What an estimate says when its descriptor has no drag curve.
LINEAR_DRAG_NOTE = (
    "drag assumed linear in airspeed (no drag curve in the descriptor: fly a drag flight, "
    "docs/sysid.md 'The drag curve'); in winds well above the identification flights' "
    "airspeeds the wind reads high"
)

#: Fixed-point steps at most, and the change (m/s) below which the solve has converged.  The
#: step contracts by ``k_2 |a|^2 / |V_a| / (k_1 + k_2 |V_a|) < 1``: about 0.15 at 3 m/s for the
#: twin's Solo, closer to 1 only at airspeeds far beyond any hover's.
_ITERATIONS = 500
_TOLERANCE = 1e-12


def reference_airspeed(x: np.ndarray, airspeed: np.ndarray) -> float:
    """The airspeed a linear drag derivative fitted on these samples belongs to.

    The least-squares slope of ``k_2 |V_a| x`` on ``x`` is ``k_2 E[|V_a| x^2] / E[x^2]``:
    a linear fit over manoeuvres with these airspeeds sees the quadratic drag as
    ``k_2`` times this airspeed.

    Parameters
    ----------
    x : ndarray
        The velocity perturbation of the equation (``u`` or ``v``, m/s).
    airspeed : ndarray
        The magnitude of the air-relative velocity at the same samples (m/s).

    Returns
    -------
    float
        ``E[|V_a| x^2] / E[x^2]`` over the finite samples (m/s; NaN without any).

    Examples
    --------
    >>> x = np.array([1.0, -1.0, 2.0, -2.0])
    >>> float(reference_airspeed(x, np.abs(x)))  # (1 + 1 + 8 + 8) / (1 + 1 + 4 + 4)
    1.8
    """
    x = np.asarray(x, float)
    a = np.asarray(airspeed, float)
    ok = np.isfinite(x) & np.isfinite(a)
    den = float(np.sum(x[ok] ** 2))
    if den <= 0:
        return float("nan")
    return float(np.sum(a[ok] * x[ok] ** 2) / den)


def airspeed_from_linear(
    ux: np.ndarray,
    uy: np.ndarray,
    x_u: np.ndarray,
    y_v: np.ndarray,
    k2: float,
    reference: np.ndarray,
    v_z: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The horizontal airspeed whose nonlinear drag equals a linear model's drag.

    Parameters
    ----------
    ux, uy : ndarray
        Horizontal airspeed of the linear model along the body (heading) axes (m/s).
    x_u, y_v : ndarray
        The linear model's drag derivatives (s-1, negative).
    k2 : float
        The drag curve's quadratic coefficient (m-1, >= 0).
    reference : ndarray
        The airspeed the derivatives were identified at (m/s): ``|X_u| = k_1 + k2 ref``.
    v_z : ndarray
        Vertical airspeed (m/s; the climb rate of the model).

    Returns
    -------
    ax, ay : ndarray
        The airspeed (m/s).
    jacobian : ndarray, shape (N, 2, 2)
        ``d(ax, ay) / d(ux, uy)``: how a small error of the linear airspeed maps into the
        true one (random and systematic errors).  ``M^-1 diag(|X_u|, |Y_v|)`` with
        ``M = diag(k_1x, k_1y) + k_2 |V_a| I + k_2 a a' / |V_a|``: along the airspeed the
        map is flatter than across it, where ``|V_a|`` does not change to first order.

    Raises
    ------
    windval.errors.ModelError
        If ``k2 * reference`` is not smaller than ``|X_u|`` (no positive linear part).

    Examples
    --------
    Hover (``V_z = 0``), one axis: ``(k_1 + k_2 a) a = |X_u| u_lin`` is a quadratic,
    ``a = (-k_1 + sqrt(k_1^2 + 4 k_2 |X_u| u_lin)) / (2 k_2)``; with ``|X_u| = 0.15``,
    ``k_2 = 0.01``, reference 0: ``u_lin = 3`` gives ``a = (-0.15 + sqrt(0.0225 + 0.018))
    / 0.02 = 2.5623``.

    >>> ax, ay, g = airspeed_from_linear(
    ...     np.array([3.0]), np.array([0.0]), np.array([-0.15]), np.array([-0.15]),
    ...     0.01, np.array([0.0]), np.array([0.0]))
    >>> round(float(ax[0]), 4), float(ay[0])
    (2.5623, 0.0)
    """
    ux, uy = np.asarray(ux, float), np.asarray(uy, float)
    gx, gy = np.abs(np.asarray(x_u, float)), np.abs(np.asarray(y_v, float))
    ref = np.asarray(reference, float)
    k1x, k1y = gx - k2 * ref, gy - k2 * ref
    if np.any(k1x <= 0) or np.any(k1y <= 0):
        raise ModelError(
            f"drag curve k_2 = {k2:g} m-1 at the reference airspeed leaves no linear drag "
            f"(|X_u| = {float(np.min(gx)):.3g} s-1): the curve and the model disagree"
        )
    vz2 = np.square(np.asarray(v_z, float))
    fx, fy = gx * ux, gy * uy  # the drag the linear model explains
    ax, ay = ux.copy(), uy.copy()
    for _ in range(_ITERATIONS):
        va = np.sqrt(ax**2 + ay**2 + vz2)
        bx, by = fx / (k1x + k2 * va), fy / (k1y + k2 * va)
        step = np.nanmax(np.abs(np.concatenate([bx - ax, by - ay])), initial=0.0)
        ax, ay = bx, by
        if step < _TOLERANCE:
            break
    va = np.sqrt(ax**2 + ay**2 + vz2)
    inv = np.where(va > 0, 1.0 / np.where(va > 0, va, 1.0), 0.0)
    m = np.empty((ax.size, 2, 2))
    m[:, 0, 0] = k1x + k2 * va + k2 * ax * ax * inv
    m[:, 1, 1] = k1y + k2 * va + k2 * ay * ay * inv
    m[:, 0, 1] = m[:, 1, 0] = k2 * ax * ay * inv
    d = np.zeros((ax.size, 2, 2))
    d[:, 0, 0], d[:, 1, 1] = np.broadcast_to(gx, ax.shape), np.broadcast_to(gy, ax.shape)
    return ax, ay, np.linalg.solve(m, d)


def curve_speed(calibration: TiltCalibration, tilt: np.ndarray) -> tuple[np.ndarray, ...]:
    """The speed the models take from a tilt calibration, its slope and its parameter error.

    ``S(τ) = max(a x(τ) + b, 0)`` with ``x = τ`` (``linear``) or ``sqrt(tan τ)``
    (``sqrt_tan``), the tilt method's curve, down to the tilt ``τ_c`` at which the offset is
    half the speed (``x(τ_c) = b/a``, for ``b > 0``; at least 1 mrad): below it the speed
    goes linearly to zero, ``S(τ_c) τ/τ_c``, so that a linear model's calm stays calm where
    the curve would read ``b`` in every direction (and its Jacobian stays finite).

    Parameters
    ----------
    calibration : TiltCalibration
    tilt : ndarray
        The lean the linear model explains (rad, >= 0).

    Returns
    -------
    speed, slope, error : ndarray
        ``S``, ``dS/dτ`` (m/s per rad) and the speed's change for one standard error of the
        curve's parameters, ``sqrt(x² σ_a² + σ_b² + 2 x ρ σ_a σ_b)`` (scaled like ``S``
        below ``τ_c``; m/s).

    Examples
    --------
    ``a = 44`` m/s per rad, ``b = 0.3`` m/s: 0.1 rad reads 4.7 m/s, as the tilt method;
    ``τ_c = 0.3/44``, where the curve reads 0.6 m/s, so half of it reads 0.3 m/s.

    >>> from windval.config.aircraft import Quantity
    >>> tc = TiltCalibration(curve="linear", a=Quantity(value=44.0, units="m/s/rad"),
    ...                      b=Quantity(value=0.3, units="m/s"))
    >>> s, ds, _ = curve_speed(tc, np.array([0.1, 0.15 / 44]))
    >>> [round(float(v), 6) for v in s], [round(float(v), 6) for v in ds]
    ([4.7, 0.3], [44.0, 88.0])
    """
    tau = np.asarray(tilt, float)
    a, b = calibration.a.si(), calibration.b.si()
    sqrt_tan = calibration.curve == "sqrt_tan"
    x_c = b / a if b > 0 and a > 0 else 0.0
    tau_c = max(float(np.arctan(x_c**2)) if sqrt_tan else x_c, 1e-3)
    t = np.maximum(tau, tau_c)
    with np.errstate(invalid="ignore"):
        x = np.sqrt(np.tan(t)) if sqrt_tan else t
        dx = 1.0 / (2.0 * np.cos(t) ** 2 * x) if sqrt_tan else np.ones_like(t)
    raw = a * x + b
    speed = np.maximum(raw, 0.0)
    slope = np.where(raw > 0, a * dx, 0.0)
    error = np.where(raw > 0, np.sqrt(calibration.parameter_variance(x)), 0.0)
    below = tau < tau_c
    scale = np.where(below, tau / tau_c, 1.0)
    slope = np.where(below, speed / tau_c, slope)
    return speed * scale, slope, error * scale


def curve_airspeed(
    ux: np.ndarray,
    uy: np.ndarray,
    k_x: np.ndarray,
    k_y: np.ndarray,
    calibration: TiltCalibration,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The airspeed of a linear model's airspeed on a calibrated tilt curve.

    The linear model explains its airspeed ``u`` with the lean ``τ = |(u_x/k_x, u_y/k_y)|``
    (its steady gains); the calibration says that lean means the speed ``S(τ)``
    (:func:`curve_speed`).  The airspeed keeps the linear model's direction:
    ``a = u S(τ)/|u|``.

    Parameters
    ----------
    ux, uy : ndarray
        The linear model's horizontal airspeed along the heading axes (m/s).
    k_x, k_y : ndarray
        Its steady tilt-to-wind gains (m/s per rad, :func:`windval.uas.models.steady_tilt_gains`).
    calibration : TiltCalibration

    Returns
    -------
    ax, ay : ndarray
        The airspeed (m/s).
    jacobian : ndarray, shape (N, 2, 2)
        ``d(ax, ay) / d(ux, uy)``: ``S/|u| I + u (S' ∇τ/|u| − S u/|u|³)'``, ``∇τ =
        (u_x/k_x², u_y/k_y²)/τ``; at ``u = 0`` its limit along each axis,
        ``diag(S'/|k_x|, S'/|k_y|)``.
    error : ndarray
        The speed's change for one standard error of the curve's parameters (m/s).

    Examples
    --------
    Isotropic gains of 47.5 m/s per rad on the curve ``44 τ + 0.3``: a linear airspeed of
    4.75 m/s is a lean of 0.1 rad, so 4.7 m/s.

    >>> from windval.config.aircraft import Quantity
    >>> tc = TiltCalibration(curve="linear", a=Quantity(value=44.0, units="m/s/rad"),
    ...                      b=Quantity(value=0.3, units="m/s"))
    >>> ax, ay, jac, _ = curve_airspeed(np.array([-4.75]), np.array([0.0]),
    ...                                 np.array([47.5]), np.array([-47.5]), tc)
    >>> round(float(ax[0]), 6), float(ay[0]), round(float(jac[0, 0, 0]), 4)
    (-4.7, 0.0, 0.9263)
    """
    ux, uy = np.asarray(ux, float), np.asarray(uy, float)
    k_x, k_y = np.broadcast_to(k_x, ux.shape), np.broadcast_to(k_y, ux.shape)
    tau = np.hypot(ux / k_x, uy / k_y)
    speed, slope, error = curve_speed(calibration, tau)
    norm = np.hypot(ux, uy)
    pos = norm > 0
    inv = np.where(pos, 1.0 / np.where(pos, norm, 1.0), 0.0)
    tinv = np.where(tau > 0, 1.0 / np.where(tau > 0, tau, 1.0), 0.0)
    h = speed * inv
    ax, ay = ux * h, uy * h
    grad = np.stack([ux / k_x**2, uy / k_y**2], axis=-1) * tinv[:, None]
    u = np.stack([ux, uy], axis=-1)
    row = (slope * inv)[:, None] * grad - (speed * inv**3)[:, None] * u
    jac = h[:, None, None] * np.eye(2) + u[:, :, None] * row[:, None, :]
    # at u = 0 the limit along each axis: S(tau_c)/(tau_c |k|) (the slope below tau_c)
    zero = ~pos
    jac[zero, 0, 0] = slope[zero] / np.abs(k_x[zero])
    jac[zero, 1, 1] = slope[zero] / np.abs(k_y[zero])
    return ax, ay, jac, error


def drag_correction(
    aircraft: Aircraft,
    rates: np.ndarray,
    model_index: np.ndarray,
    ux: np.ndarray,
    uy: np.ndarray,
    wx: np.ndarray,
    wy: np.ndarray,
) -> dict[str, np.ndarray] | None:
    """The wind of a linear-model estimate with the descriptor's drag curve applied.

    Parameters
    ----------
    aircraft : Aircraft
    rates : ndarray
        Ascent rates of the model indices (m/s, positive up).
    model_index : ndarray of int
        Model of each sample.
    ux, uy : ndarray
        The linear model's horizontal airspeed along the heading frame's axes (m/s): the
        filter's air-relative velocity states, or the ground velocity less the wind.
    wx, wy : ndarray
        The linear model's wind in the same axes (m/s).

    Returns
    -------
    dict or None
        None without a drag curve or a tilt curve the models follow
        (``tilt_calibration.models_follow``); else ``wx``, ``wy`` (the corrected wind),
        ``jacobian`` (N, 2, 2; see :func:`airspeed_from_linear`, :func:`curve_airspeed`),
        ``dx``, ``dy``: the wind's change for a one-standard-error larger ``k_2`` (zero when
        its SE is unknown), or for the tilt curve's parameters, and ``source``
        (``drag_curve`` or ``tilt_curve``).
    """
    follows = _follows_tilt_curve(aircraft)
    if aircraft.drag is None and not follows:
        return None
    n = model_index.size
    # the ground velocity is wind + airspeed for either model: W = W_lin + u_lin - a
    ok = np.isfinite(ux) & np.isfinite(uy) & np.isfinite(wx) & np.isfinite(wy)
    airspeed = _tilt_curve_airspeed if follows else _drag_curve_airspeed
    ax, ay, j, da_x, da_y = airspeed(aircraft, rates, model_index[ok], ux[ok], uy[ok])
    out_x, out_y = np.full(n, np.nan), np.full(n, np.nan)
    jac = np.tile(np.eye(2), (n, 1, 1))
    dx, dy = np.zeros(n), np.zeros(n)
    out_x[ok], out_y[ok], jac[ok] = wx[ok] + ux[ok] - ax, wy[ok] + uy[ok] - ay, j
    dx[ok], dy[ok] = -da_x, -da_y  # a larger airspeed is a smaller wind
    source = "tilt_curve" if follows else "drag_curve"
    return {"wx": out_x, "wy": out_y, "jacobian": jac, "dx": dx, "dy": dy, "source": source}


def _follows_tilt_curve(aircraft: Aircraft) -> bool:
    """Whether the models' steady airspeed is the tilt curve's (no drag curve, and
    ``tilt_calibration.models_follow``)."""
    tc = aircraft.tilt_calibration
    return aircraft.drag is None and tc is not None and tc.models_follow


def _drag_curve_airspeed(
    aircraft: Aircraft, rates: np.ndarray, model_index: np.ndarray, ux: np.ndarray, uy: np.ndarray
) -> tuple[np.ndarray, ...]:
    """The airspeed on the descriptor's drag curve (:func:`airspeed_from_linear`), its
    Jacobian, and its change for a one-standard-error larger ``k_2`` (zero when its SE is
    unknown)."""
    curve = aircraft.drag
    k2 = curve.quadratic.si({"m": -1})
    k2_se = curve.quadratic.se_si({"m": -1}) or 0.0
    n = model_index.size
    x_u, y_v, ref, vz = (np.zeros(n) for _ in range(4))
    for j, rate in enumerate(rates):
        sel = model_index == j
        if not sel.any():
            continue
        model = linear_model(aircraft, float(rate))
        x_u[sel] = model.parameters["X_u"]
        y_v[sel] = model.parameters["Y_v"]
        entry = aircraft.rate_entry(float(rate))
        a_ref = entry.drag_reference_airspeed
        ref[sel] = abs(float(rate)) if a_ref is None else a_ref.si({"m": 1, "s": -1})
        vz[sel] = float(rate)
    ax, ay, jac = airspeed_from_linear(ux, uy, x_u, y_v, k2, ref, vz)
    da_x, da_y = np.zeros(n), np.zeros(n)
    if k2_se > 0:
        bx, by, _ = airspeed_from_linear(ux, uy, x_u, y_v, k2 + k2_se, ref, vz)
        da_x, da_y = bx - ax, by - ay
    return ax, ay, jac, da_x, da_y


def _tilt_curve_airspeed(
    aircraft: Aircraft, rates: np.ndarray, model_index: np.ndarray, ux: np.ndarray, uy: np.ndarray
) -> tuple[np.ndarray, ...]:
    """The airspeed on the calibrated tilt curve (:func:`curve_airspeed`, each model's steady
    gains), its Jacobian, and its change along itself for one standard error of the curve's
    parameters."""
    n = model_index.size
    k_x, k_y = np.full(n, np.nan), np.full(n, np.nan)
    for j, rate in enumerate(rates):
        sel = model_index == j
        if sel.any():
            g = steady_tilt_gains(linear_model(aircraft, float(rate)))
            k_x[sel], k_y[sel] = g.k_x, g.k_y
    ax, ay, jac, err = curve_airspeed(ux, uy, k_x, k_y, aircraft.tilt_calibration)
    speed = np.hypot(ax, ay)
    with np.errstate(invalid="ignore", divide="ignore"):
        da_x = np.where(speed > 0, ax / speed * err, 0.0)
        da_y = np.where(speed > 0, ay / speed * err, 0.0)
    return ax, ay, jac, da_x, da_y


def steady_wind(
    aircraft: Aircraft,
    rates: np.ndarray,
    model_index: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    *,
    frame: str | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray] | None]:
    """The steady inversion of each sample's model on the descriptor's drag or tilt curve.

    The one path of the steady inversion (:func:`windval.uas.baselines.steady_inversion`)
    and of the calibration's checks of it: :func:`windval.uas.models.static_inversion` with
    each sample's model, then :func:`drag_correction`.

    Parameters
    ----------
    aircraft : Aircraft
    rates : ndarray
        Ascent rates of the model indices (m/s).
    model_index : ndarray of int
        Model of each sample (into ``rates``).
    theta, phi : ndarray
        Pitch and roll less the trim (rad).
    vx, vy : ndarray
        Ground velocity in the heading frame (m/s).
    frame : {"heading", "body"}, optional
        The models' frame (default: the descriptor's).

    Returns
    -------
    wx, wy : ndarray
        Heading-frame wind (m/s; NaN where an input is).
    drag : dict or None
        :func:`drag_correction`'s result (None without a drag or followed tilt curve).
    """
    wx, wy = np.full(model_index.size, np.nan), np.full(model_index.size, np.nan)
    for i in np.unique(model_index):
        sel = model_index == i
        model = linear_model(aircraft, float(rates[i]), frame=frame)
        wx[sel], wy[sel], _ = static_inversion(model, theta[sel], phi[sel], vx[sel], vy[sel])
    drag = drag_correction(aircraft, rates, model_index, vx - wx, vy - wy, wx, wy)
    if drag is not None:
        wx, wy = drag["wx"], drag["wy"]
    return wx, wy, drag


def wind_from_states(
    aircraft: Aircraft,
    rates: np.ndarray,
    model_index: np.ndarray,
    states: np.ndarray,
    state_names: tuple[str, ...],
    psi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray] | None]:
    """North and east wind of a DRBWindPro filter's states, with the drag curve applied.

    The one path of the batch filter and smoother (:func:`windval.uas.drbwindpro`) and the
    live estimator: the wind states (``Wx``, ``Wy``, heading frame) corrected with the
    air-relative velocity states (``u``, ``v``) by :func:`drag_correction`, rotated to
    north/east with each sample's heading.

    Parameters
    ----------
    aircraft : Aircraft
    rates : ndarray
        Ascent rates of the model indices (m/s).
    model_index : ndarray of int
        Model of each sample (into ``rates``).
    states : ndarray, shape (N, n_states)
    state_names : tuple of str
        Names of the state columns (``u``, ``v``, ``Wx``, ``Wy`` among them).
    psi : ndarray
        Heading (rad).

    Returns
    -------
    wn, we : ndarray
    drag : dict or None
        :func:`drag_correction`'s result (None without a drag curve).
    """
    col = {name: i for i, name in enumerate(state_names)}
    wx, wy = states[:, col["Wx"]], states[:, col["Wy"]]
    ux, uy = states[:, col["u"]], states[:, col["v"]]
    if aircraft.conventions.frame == "body" and _follows_tilt_curve(aircraft):
        # the curve maps the heading-frame airspeed of the steady relation (-k lean, k with
        # the ascent rate, as the steady inversion's): body-axis states see it as
        # u - V_zeq theta, v + V_zeq phi (the model's xdot, ydot less the wind)
        v_zeq = np.asarray(rates, float)[model_index]
        ux = ux - v_zeq * states[:, col["theta"]]
        uy = uy + v_zeq * states[:, col["phi"]]
    drag = drag_correction(aircraft, rates, model_index, ux, uy, wx, wy)
    if drag is not None:
        wx, wy = drag["wx"], drag["wy"]
    wn, we = rotate_to_ned(wx, wy, psi)
    return wn, we, drag
