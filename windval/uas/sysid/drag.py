"""The drag curve from steady translations in calm air (a drag flight).

The linear models' drag derivatives come from sweeps at about 1 m/s of airspeed; how the
drag grows beyond (:mod:`windval.uas.drag`) needs flight at the airspeeds of the wind to be
measured, 3-6 m/s.  In calm air a steady translation at a fixed lean is such flight: the
ground velocity is the airspeed, less a small unknown wind.

The translational equation of each horizontal axis, heading frame, is fitted by equation
error (Klein & Morelli 2006, ch. 5) over every airborne, level sample of the flights::

    du/dt = X_theta theta + X_u u + X_uu u |V| + b_k
    dv/dt = Y_phi   phi   + Y_v v + Y_vv v |V| + b_k

with ``|V| = sqrt(u^2 + v^2 + w^2)`` of the ground velocity and one bias ``b_k`` per airborne
run (the run's attitude level error and ``X_u`` times its wind).  ``k_2 = -X_uu`` (and
``-Y_vv``) is the drag curve's quadratic coefficient: the twin's parasitic drag ``c_D / m``
(0.010 m-1 for its Solo); ``k_1 = -X_u`` the low-speed derivative.  The derivative and the
regressors are Savitzky-Golay smoothed alike (:func:`~windval.uas.sysid.data.equation_error_data`)
and the standard errors corrected for coloured residuals
(:func:`~windval.uas.sysid.stepwise.least_squares`).  The two axes are combined by their
inverse variances; half their difference, when larger, is the standard error.

A small wind during the flight (0.5 m/s) changes ``u |V|`` by an even function of ``u``
that out-and-back translations cancel; the procedure (docs/sysid.md, "The drag curve"):
hold a lean of 3 and then 5 degrees for 20 s forward and 20 s back on each axis, in ALT_HOLD
at 10 m, in the calmest hour.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from windval.config.aircraft import Aircraft, DragCurve, Quantity
from windval.errors import DataError, ModelError
from windval.uas.sysid.data import contiguous_runs, equation_error_data, flight_signals
from windval.uas.sysid.estimation import Segment
from windval.uas.sysid.stepwise import least_squares

__all__ = ["DragFit", "fit_drag_curve", "with_drag_curve", "MIN_AIRSPEED", "MIN_T_VALUE"]

#: The flights must reach this airspeed (99th percentile, m/s) for a drag curve.
MIN_AIRSPEED = 2.5
#: A drag curve is written only when ``k_2`` is this many standard errors from zero.
MIN_T_VALUE = 3.0
#: Shortest airborne run used (s).
_MIN_RUN_S = 10.0
#: Fits about the runs' wind estimates (each a Gauss-Newton step on the winds).
_WIND_ITERATIONS = 4
#: Largest wind a run's estimate may take (m/s; a drag flight is flown in calm air).
_MAX_WIND = 3.0


@dataclass
class DragFit:
    """Outcome of :func:`fit_drag_curve`.

    Attributes
    ----------
    k2, k2_se : float
        Quadratic coefficient and its standard error (m-1).
    k1, k1_se : float
        Low-speed linear drag derivative ``-X_u`` and its SE (s-1).
    per_axis : dict
        ``{"x": {...}, "y": {...}}``: ``k2``, ``k2_se``, ``k1``, ``k1_se``, ``k1_k2_cov``,
        ``gravity`` (the attitude term, about -g and +g), ``n`` of each axis.
    max_airspeed : float
        99th percentile of the speed over the samples used (m/s).
    n : int
        Samples used (per axis).
    seconds : float
        Airborne time used (s).
    flights : list of str
        The flights.
    significant : bool
        ``k2`` is at least :data:`MIN_T_VALUE` SEs from zero and positive.
    notes : list of str
    winds : ndarray, shape (runs, 2)
        The wind fitted for each airborne run, heading frame (x forward, y right; m/s).
    """

    k2: float
    k2_se: float
    k1: float
    k1_se: float
    per_axis: dict[str, dict[str, float]]
    max_airspeed: float
    n: int
    seconds: float
    flights: list[str]
    significant: bool
    notes: list[str] = field(default_factory=list)
    winds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def hover_derivatives(self, reference_airspeed: float) -> dict[str, tuple]:
        """The hover's ``X_u`` and ``Y_v`` this fit implies, as one more point for
        :func:`~windval.uas.sysid.ascent.pool_rates`.

        A rate's identified derivative is the curve's slope over its manoeuvres' airspeeds,
        ``-(k_1 + k_2 A_0)`` at hover (``A_0`` its ``drag_reference_airspeed``); the drag
        flight measures ``k_1`` per axis from steady flight, where the sweeps' few minutes
        leave it 5-10 % uncertain.  Each axis's point is its own ``k_1`` and ``k_2``, whose
        standard error includes their covariance (the two are fitted together).

        Parameters
        ----------
        reference_airspeed : float
            The hover rate's ``drag_reference_airspeed`` (m/s).

        Returns
        -------
        dict
            ``{"X_u": (0.0, value, se, source), "Y_v": ...}`` (s-1).
        """
        out = {}
        for name, axis in (("X_u", "x"), ("Y_v", "y")):
            v = self.per_axis[axis]
            # the axis's own k1 and k2 (fitted together, so correlated) and their covariance
            value = -(v["k1"] + v["k2"] * reference_airspeed)
            var = (
                v["k1_se"] ** 2
                + (reference_airspeed * v["k2_se"]) ** 2
                + 2.0 * reference_airspeed * v["k1_k2_cov"]
            )
            se = float(np.sqrt(max(var, 0.0)))
            out[name] = (0.0, float(value), se, "the drag flight's -(k1 + k2 A_0)")
        return out

    def curve(self) -> DragCurve:
        """The descriptor's ``drag`` section of this fit."""
        return DragCurve(
            quadratic=Quantity(
                value=round(self.k2, 6),
                se=round(self.k2_se, 6),
                units="m-1",
                note=(
                    f"roll axis {self.per_axis['y']['k2']:.4g}, pitch axis "
                    f"{self.per_axis['x']['k2']:.4g} m-1"
                ),
            ),
            linear=Quantity(value=round(self.k1, 5), se=round(self.k1_se, 5), units="s-1"),
            max_airspeed=Quantity(value=round(self.max_airspeed, 2), units="m s-1"),
            source=(
                f"windval.uas.sysid.drag.fit_drag_curve on {', '.join(self.flights)} "
                f"({self.seconds:.0f} s of level flight)"
            ),
        )


def _segments(
    states: Sequence[xr.Dataset], min_height: float, max_climb: float
) -> tuple[list[Segment], list[str]]:
    segs: list[Segment] = []
    labels: list[str] = []
    for ds in states:
        f = flight_signals(ds, 0.0)
        labels.append(f.label)
        if "height" not in ds:
            raise DataError(f"{f.label}: a drag fit needs the height above take-off")
        h = ds["height"].values.astype(float)
        s = f.signals
        need = ("u", "v", "w", "theta", "phi")
        ok = np.isfinite(h) & (h > min_height) & (np.abs(s["w"]) < max_climb)
        for k in need:
            ok &= np.isfinite(s[k])
        dt = float(np.median(np.diff(f.seconds)))
        for a, b in contiguous_runs(ok, 0, ok.size, int(round(_MIN_RUN_S / dt))):
            sig = {k: s[k][a:b] for k in need}
            segs.append(Segment(time=f.seconds[a:b], signals=sig, label=f.label))
    return segs, labels


def _regressors(segs: Sequence[Segment], winds: np.ndarray) -> None:
    """Air-relative regressors of each segment for its current wind estimate."""
    for seg, (wx, wy) in zip(segs, winds, strict=True):
        sig = seg.signals
        ax, ay = sig["u"] - wx, sig["v"] - wy
        speed = np.sqrt(ax**2 + ay**2 + sig["w"] ** 2)
        inv = np.where(speed > 1e-6, 1.0 / np.maximum(speed, 1e-6), 0.0)
        sig.update(
            ax=ax, ay=ay, ax_drag=ax * speed, ay_drag=ay * speed, speed=speed,
            r_xx=speed + ax**2 * inv, r_yy=speed + ay**2 * inv, r_xy=ax * ay * inv,
        )  # fmt: skip


def _fit_axes(
    segs: Sequence[Segment], winds: np.ndarray, window_s: float
) -> tuple[dict[str, dict[str, float]], np.ndarray]:
    """One equation-error fit per axis about the current winds; the winds' corrections.

    About a wind estimate ``W~`` the drag ``-(k_1 + k_2 |A|) A_x`` of the airspeed
    ``A = V - W`` is, to first order in ``d = W - W~``, the same drag of ``A~ = V - W~``
    plus ``k_2 (d_x (|A~| + A~_x^2/|A~|) + d_y A~_x A~_y/|A~|)`` (and ``k_1 d_x``, which the
    run's bias takes): per run, the coefficients of those two regressors over ``k_2`` are
    the wind's correction.  The two equations' corrections of each component are combined
    by their inverse variances.
    """
    _regressors(segs, winds)
    per_axis: dict[str, dict[str, float]] = {}
    deltas = np.zeros((2, len(segs), 2))
    weights = np.zeros((2, len(segs), 2))  # inverse variances of the two equations' steps
    for i, (axis, eq, att, lin, drag, own) in enumerate(
        (("x", "u", "theta", "ax", "ax_drag", "r_xx"), ("y", "v", "phi", "ay", "ay_drag", "r_yy"))
    ):
        names = [att, lin, drag, own, "r_xy"]
        z, x, groups = equation_error_data(segs, eq, names, window_s=window_s)
        runs = np.unique(groups)
        dummies = (groups[:, None] == runs[None, :]).astype(float)
        design = np.column_stack(
            [x[att], x[lin], x[drag], x[own][:, None] * dummies, x["r_xy"][:, None] * dummies,
             dummies]
        )  # fmt: skip
        coef, cov, _, _ = least_squares(design, z, True)
        se = np.sqrt(np.diag(cov))
        k2 = float(-coef[2])
        m = runs.size
        c_own, c_xy = coef[3 : 3 + m], coef[3 + m : 3 + 2 * m]
        if abs(k2) > 1e-9:
            deltas[i, runs, i] = c_own / k2
            deltas[i, runs, 1 - i] = c_xy / k2
            with np.errstate(divide="ignore"):
                weights[i, runs, i] = (k2 / se[3 : 3 + m]) ** 2
                weights[i, runs, 1 - i] = (k2 / se[3 + m : 3 + 2 * m]) ** 2
        per_axis[axis] = {
            "k2": k2,
            "k2_se": float(se[2]),
            "k1": float(-coef[1]),
            "k1_se": float(se[1]),
            "k1_k2_cov": float(cov[1, 2]),
            "gravity": float(coef[0]),
            "n": int(z.size),
        }
    # each run's wind step: the two equations' estimates of each component by their
    # inverse variances (an equation's own component is much better determined than the
    # cross term); an equal mean where neither has a finite weight
    weights = np.where(np.isfinite(weights), weights, 0.0)
    total = weights.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        step = (weights * deltas).sum(axis=0) / total
    return per_axis, np.where(total > 0, step, deltas.mean(axis=0))


def _combine(per_axis: dict[str, dict[str, float]], key: str) -> tuple[float, float]:
    """Inverse-variance mean of the two axes' ``key``; its SE, or half their difference
    when that is larger."""
    w = {a: 1.0 / v[f"{key}_se"] ** 2 for a, v in per_axis.items()}
    value = sum(w[a] * per_axis[a][key] for a in w) / sum(w.values())
    spread = abs(per_axis["x"][key] - per_axis["y"][key]) / 2
    return float(value), max(float(np.sqrt(1.0 / sum(w.values()))), spread)


def fit_drag_curve(
    states: Sequence[xr.Dataset],
    *,
    min_height: float = 3.0,
    max_climb: float = 0.5,
    window_s: float = 0.7,
) -> DragFit:
    """Fit the drag curve ``k_2`` from flights with steady translations in calm air.

    Parameters
    ----------
    states : sequence of xarray.Dataset
        UAS states (:func:`windval.open_dataset` of the drag flights' logs).
    min_height : float
        Samples below this height above take-off are not used (m; ground effect).
    max_climb : float
        Samples with a larger vertical speed are not used (m/s).
    window_s : float
        Savitzky-Golay window of the derivative (s).

    Returns
    -------
    DragFit

    Raises
    ------
    windval.errors.DataError
        No airborne level flight of at least 10 s.
    windval.errors.ModelError
        The flights do not reach :data:`MIN_AIRSPEED`: the manoeuvre to fly is named.
    """
    segs, labels = _segments(states, min_height, max_climb)
    if not segs:
        raise DataError(
            f"{', '.join(labels)}: no level flight of {_MIN_RUN_S:g} s above {min_height:g} m "
            "for a drag fit"
        )
    speed = np.concatenate(
        [np.sqrt(s.signals["u"] ** 2 + s.signals["v"] ** 2 + s.signals["w"] ** 2) for s in segs]
    )
    vmax = float(np.percentile(speed, 99))
    if vmax < MIN_AIRSPEED:
        raise ModelError(
            f"{', '.join(labels)} reach {vmax:.1f} m/s (99th percentile): the drag curve needs "
            f"steady translations at {MIN_AIRSPEED:g}-5 m/s in calm air (hold a lean of 3 and "
            "5 degrees for 20 s forward and back on each axis, docs/sysid.md 'The drag curve')"
        )
    winds = np.zeros((len(segs), 2))
    per_axis: dict[str, dict[str, float]] = {}
    for _ in range(_WIND_ITERATIONS):
        per_axis, delta = _fit_axes(segs, winds, window_s)
        winds = np.clip(winds + delta, -_MAX_WIND, _MAX_WIND)
    n_used = per_axis["x"]["n"]
    k2, k2_se = _combine(per_axis, "k2")
    k1, k1_se = _combine(per_axis, "k1")
    notes = []
    significant = k2 > 0 and k2 >= MIN_T_VALUE * k2_se
    if not significant:
        notes.append(
            f"k_2 = {k2:.4g} ± {k2_se:.2g} m-1 is not {MIN_T_VALUE:g} standard errors above "
            "zero: the drag is taken as linear"
        )
    seconds = float(sum(s.time[-1] - s.time[0] for s in segs))
    return DragFit(
        k2=float(k2),
        k2_se=k2_se,
        k1=float(k1),
        k1_se=k1_se,
        per_axis=per_axis,
        max_airspeed=vmax,
        n=n_used,
        seconds=seconds,
        flights=labels,
        significant=significant,
        notes=notes,
        winds=winds,
    )


def with_drag_curve(aircraft: Aircraft, states: Sequence[xr.Dataset]) -> tuple[Aircraft, DragFit]:
    """The descriptor with the drag curve of these drag flights (when significant).

    Parameters
    ----------
    aircraft : Aircraft
        An identified (or any) descriptor.
    states : sequence of xarray.Dataset
        UAS states of the drag flights.

    Returns
    -------
    Aircraft, DragFit
        The descriptor with ``drag`` set and a history line (unchanged, but for the history
        line, when the curve is not significant), and the fit.

    Raises
    ------
    windval.errors.DataError, windval.errors.ModelError
        As :func:`fit_drag_curve`.
    """
    fit = fit_drag_curve(states)
    line = (
        f"drag curve k2 = {fit.k2:.4g} ± {fit.k2_se:.2g} m-1 from {', '.join(fit.flights)}"
        if fit.significant
        else f"drag curve not significant ({'; '.join(fit.notes)}): the drag is taken as linear"
    )
    update: dict[str, object] = {"history": [*aircraft.history, line]}
    if fit.significant:
        update["drag"] = fit.curve()
    return aircraft.model_copy(update=update), fit
