"""Several ascent rates: parameter trends (the paper's parameter figure) and merged descriptors.

:func:`ascent_rate_dependence` fits each roll and pitch parameter against the ascent rate
with a zeroth-order (weighted mean) and a first-order (weighted straight line) polynomial,
with error bars from the standard errors and the flight-to-flight range;
:func:`plot_ascent_rate_dependence` draws the paper's figure; :func:`merge_descriptors`
puts the descriptors of single-rate identification runs into one multi-rate descriptor.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from windval.config.aircraft import Aircraft, Envelope, Quantity
from windval.errors import ConfigError, DataError

__all__ = [
    "RateTrend",
    "RateFlag",
    "check_rates",
    "neighbour_fit",
    "replace_flagged",
    "pool_rates",
    "POOLED_PARAMETERS",
    "ascent_rate_dependence",
    "plot_ascent_rate_dependence",
    "merge_descriptors",
    "TREND_PARAMETERS",
]

#: The translational derivatives :func:`pool_rates` takes from the fit over the rates: the
#: gravity and drag terms through which the wind enters (physics makes them smooth in the
#: ascent rate: ``X_u = -(4 k_d w + c_D V_z) / m`` on the twin, linear in ``V_z``).
POOLED_PARAMETERS = ("X_u", "Y_v", "X_theta", "Y_phi")

#: The paper's roll and pitch parameters (its parameter figure).
TREND_PARAMETERS = (
    "Y_phi", "Y_v", "L_phi", "L_p", "L_delta", "X_theta", "X_u", "M_theta", "M_q", "M_delta",
)  # fmt: skip


@dataclass(frozen=True)
class RateTrend:
    """One parameter against the ascent rate.

    Attributes
    ----------
    parameter : str
    rates, values, standard_errors : ndarray
        Per ascent rate (m/s, SI value, SE).
    low, high : ndarray
        Flight-to-flight range per rate (the value itself when unknown).
    mean, mean_se, mean_chi2 : float
        Zeroth-order fit: weighted mean, its SE, reduced chi-square about it (NaN for
        one rate).
    slope, slope_se, intercept, intercept_se, line_chi2 : float
        First-order fit (NaN with fewer than three rates).
    """

    parameter: str
    rates: np.ndarray
    values: np.ndarray
    standard_errors: np.ndarray
    low: np.ndarray
    high: np.ndarray
    mean: float
    mean_se: float
    mean_chi2: float
    slope: float
    slope_se: float
    intercept: float
    intercept_se: float
    line_chi2: float

    @property
    def trend_significant(self) -> bool:
        """The slope differs from zero by more than two standard errors."""
        return bool(np.isfinite(self.slope) and abs(self.slope) > 2 * self.slope_se)


def _points(source: Aircraft | Sequence[object], name: str):
    rows = []
    if isinstance(source, Aircraft):
        for rate in source.ascent_rates:
            q = source.rate_entry(rate).parameters.get(name)
            if q is not None and q.se:
                rows.append((rate, q.value, q.se, q.value, q.value))
    else:
        for res in source:
            for axis in res.axes.values():  # type: ignore[attr-defined]
                p = axis.parameters.get(name)
                if p is not None and p.standard_error > 0:
                    lo, hi = p.spread
                    rows.append((res.ascent_rate, p.value, p.standard_error, lo, hi))  # type: ignore[attr-defined]
    rows.sort()
    return [np.array(c, float) for c in zip(*rows, strict=True)] if rows else None


def ascent_rate_dependence(
    source: Aircraft | Sequence[object], parameters: Sequence[str] = TREND_PARAMETERS
) -> list[RateTrend]:
    """Zeroth- and first-order fits of parameters against the ascent rate.

    Parameters
    ----------
    source : Aircraft or sequence of SysidResult
        A multi-rate descriptor (error bars = standard errors) or identification
        results (error bars also show the per-flight range).
    parameters : sequence of str

    Returns
    -------
    list of RateTrend
        Parameters found at one rate at least, in the order asked.

    Raises
    ------
    DataError
        When none of the parameters has a standard error at any rate.
    """
    out = []
    for name in parameters:
        pts = _points(source, name)
        if pts is None:
            continue
        rates, values, ses, lo, hi = pts
        w = 1.0 / ses**2
        mean = float(np.sum(w * values) / np.sum(w))
        mean_se = float(1.0 / np.sqrt(np.sum(w)))
        dof0 = rates.size - 1
        chi0 = float(np.sum(w * (values - mean) ** 2) / dof0) if dof0 > 0 else float("nan")
        slope = slope_se = icpt = icpt_se = chi1 = float("nan")
        if rates.size >= 3 and np.ptp(rates) > 0:
            coef, cov = np.polyfit(rates, values, 1, w=1.0 / ses, cov="unscaled")
            slope, icpt = float(coef[0]), float(coef[1])
            slope_se, icpt_se = float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))
            resid = values - np.polyval(coef, rates)
            chi1 = float(np.sum(w * resid**2) / (rates.size - 2))
        out.append(
            RateTrend(
                name,
                rates,
                values,
                ses,
                lo,
                hi,
                mean,
                mean_se,
                chi0,
                slope,
                slope_se,
                icpt,
                icpt_se,
                chi1,
            )
        )
    if not out:
        raise DataError("no parameter with a standard error to fit against the ascent rate")
    return out


@dataclass(frozen=True)
class RateFlag:
    """A rate whose identified parameter or validation does not fit the other rates.

    Attributes
    ----------
    rate : float
        Ascent rate (m/s).
    parameter : str
        Parameter flagged, or the validation output (``rmse_u``, ``rmse_v``) when the
        flight validation is poor.
    value, standard_error : float
        The rate's estimate (or RMSE) and its SE (NaN for an RMSE).
    expected, expected_se : float
        What the other rates' fit predicts at this rate (for an RMSE: the median of the
        other rates' RMSE), and its SE.
    sigma : float
        ``|value - expected| / sqrt(SE^2 + expected_SE^2)`` (for an RMSE: the ratio to the
        median).
    reason : str
        One line.
    """

    rate: float
    parameter: str
    value: float
    standard_error: float
    expected: float
    expected_se: float
    sigma: float
    reason: str

    @property
    def axis(self) -> str:
        """The sub-model the flag belongs to (``pitch`` or ``roll``)."""
        pitch = self.parameter.startswith(("X_", "M_")) or self.parameter == "rmse_u"
        return "pitch" if pitch else "roll"


#: The parameters whose axis a poor velocity validation flags.
AXIS_PARAMETERS = {
    "pitch": ("X_theta", "X_u", "M_theta", "M_q", "M_delta"),
    "roll": ("Y_phi", "Y_v", "L_phi", "L_p", "L_delta"),
}


def _rmse_points(source: Aircraft | Sequence[object], output: str) -> dict[float, float]:
    out: dict[float, float] = {}
    if isinstance(source, Aircraft):
        for rate in source.ascent_rates:
            q = source.rate_entry(rate).validation_rmse.get(output)
            if q is not None:
                out[float(rate)] = float(q.value)
    else:
        for res in source:
            for axis in res.axes.values():  # type: ignore[attr-defined]
                v = axis.validation_rmse.get(output)
                if v is not None:
                    out[float(res.ascent_rate)] = float(v)  # type: ignore[attr-defined]
    return out


def neighbour_fit(
    rates: np.ndarray, values: np.ndarray, ses: np.ndarray, at: float
) -> tuple[float, float]:
    """Value and SE at ``at`` of a weighted straight line (a weighted mean with fewer than
    three points) through the points, its SE inflated by the scatter about it (reduced
    chi-square, when above 1)."""
    w = 1.0 / ses**2
    if rates.size >= 3 and np.ptp(rates) > 0:
        coef, cov = np.polyfit(rates, values, 1, w=1.0 / ses, cov="unscaled")
        pred = float(np.polyval(coef, at))
        var = float(at**2 * cov[0, 0] + 2 * at * cov[0, 1] + cov[1, 1])
        chi2 = float(np.sum(w * (values - np.polyval(coef, rates)) ** 2) / (rates.size - 2))
    else:
        pred = float(np.sum(w * values) / np.sum(w))
        var = float(1.0 / np.sum(w))
        chi2 = float(np.sum(w * (values - pred) ** 2) / (rates.size - 1)) if rates.size > 1 else 1
    return pred, float(np.sqrt(var * max(1.0, chi2)))


def check_rates(
    source: Aircraft | Sequence[object],
    parameters: Sequence[str] = TREND_PARAMETERS,
    *,
    threshold: float = 3.0,
    rmse_ratio: float = 2.0,
) -> list[RateFlag]:
    """Flag rates whose parameters disagree with the other rates' fit, or whose validation
    is poor.

    For each rate and parameter the *other* rates are fitted against the ascent rate
    (:func:`neighbour_fit`: a weighted line, its SE inflated by the scatter about it) and
    the rate is flagged when its estimate differs from the prediction by more than
    ``threshold`` combined standard errors.  A rate whose velocity validation RMSE (``u``
    for pitch, ``v`` for roll) exceeds ``rmse_ratio`` times the median of the other rates'
    is flagged too.  Needs three rates at least (two others to compare with).

    Parameters
    ----------
    source : Aircraft or sequence of SysidResult
        A multi-rate descriptor or single-rate identification results.
    parameters : sequence of str
    threshold : float, default 3
        Combined standard errors (3: with the ten parameters at five rates a 2-SE rule
        would flag two or three honest estimates by chance).
    rmse_ratio : float, default 2

    Returns
    -------
    list of RateFlag
        In the order of rates, then parameters.

    Examples
    --------
    >>> from types import SimpleNamespace as Ns
    >>> def run(rate, xu):
    ...     p = Ns(value=xu, standard_error=0.005, spread=(xu, xu))
    ...     ax = Ns(parameters={"X_u": p}, validation_rmse={"u": 0.05})
    ...     return Ns(ascent_rate=rate, axes={"pitch": ax})
    >>> runs = [run(r, v) for r, v in [(0, -.16), (.5, -.17), (1, -.17), (1.5, -.13), (2, -.18)]]
    >>> [(f.rate, f.parameter) for f in check_rates(runs, ["X_u"])]
    [(1.5, 'X_u')]
    """
    flags: list[RateFlag] = []
    for name in parameters:
        pts = _points(source, name)
        if pts is None or pts[0].size < 3:
            continue
        rates, values, ses = pts[0], pts[1], pts[2]
        for i, rate in enumerate(rates):
            others = np.arange(rates.size) != i
            pred, pred_se = neighbour_fit(rates[others], values[others], ses[others], rate)
            sigma = abs(values[i] - pred) / float(np.hypot(ses[i], pred_se))
            if sigma > threshold:
                flags.append(
                    RateFlag(
                        float(rate),
                        name,
                        float(values[i]),
                        float(ses[i]),
                        pred,
                        pred_se,
                        float(sigma),
                        f"{rate:g} m/s: {name} = {values[i]:.4g} ± {ses[i]:.2g} disagrees with "
                        f"the other rates' fit {pred:.4g} ± {pred_se:.2g} ({sigma:.1f} SE)",
                    )
                )
    for output in ("u", "v"):
        pts = _rmse_points(source, output)
        if len(pts) < 3:
            continue
        for rate, v in pts.items():
            med = float(np.median([x for r, x in pts.items() if r != rate]))
            if med > 0 and v > rmse_ratio * med:
                flags.append(
                    RateFlag(
                        rate,
                        f"rmse_{output}",
                        v,
                        float("nan"),
                        med,
                        float("nan"),
                        v / med,
                        f"{rate:g} m/s: validation RMSE of {output} {v:.3g} m/s is "
                        f"{v / med:.1f} times the other rates' median {med:.3g} m/s",
                    )
                )
    flags.sort(key=lambda f: f.rate)
    return flags


def replace_flagged(aircraft: Aircraft, flags: Sequence[RateFlag]) -> tuple[Aircraft, list[str]]:
    """A multi-rate descriptor with every flagged parameter replaced by the other rates' fit.

    A flagged parameter takes the value and SE of :func:`neighbour_fit` over the rates where
    it is not flagged; a poor velocity validation replaces all the parameters of that
    axis (:data:`AXIS_PARAMETERS`).  Each replacement is noted in the parameter's note and
    in the returned notes (which the caller adds to the history).

    Parameters
    ----------
    aircraft : Aircraft
        Multi-rate descriptor.
    flags : sequence of RateFlag
        From :func:`check_rates` on ``aircraft``.

    Returns
    -------
    Aircraft, list of str
    """
    bad: dict[float, set[str]] = {}
    for f in flags:
        names = AXIS_PARAMETERS[f.axis] if f.parameter.startswith("rmse_") else (f.parameter,)
        bad.setdefault(round(f.rate, 6), set()).update(names)
    notes: list[str] = []
    entries = list(aircraft.rates)
    for i, rate in enumerate(aircraft.ascent_rates):
        names = bad.get(round(rate, 6), set())
        if not names:
            continue
        params = dict(entries[i].parameters)
        for name in sorted(names):
            q = params.get(name)
            if q is None:
                continue
            good = [
                (r, aircraft.rate_entry(r).parameters[name])
                for r in aircraft.ascent_rates
                if round(r, 6) != round(rate, 6)
                and name not in bad.get(round(r, 6), set())
                and name in aircraft.rate_entry(r).parameters
                and aircraft.rate_entry(r).parameters[name].se
            ]
            if len(good) < 2:
                notes.append(
                    f"{rate:g} m/s: {name} flagged but kept (fewer than two unflagged rates)"
                )
                continue
            pred, pred_se = neighbour_fit(
                np.array([r for r, _ in good]),
                np.array([p.value for _, p in good]),
                np.array([p.se for _, p in good]),
                rate,
            )
            params[name] = q.model_copy(
                update={
                    "value": pred,
                    "se": pred_se,
                    "note": f"FLAGGED: identified {q.value:.4g} ± {q.se:.2g}; replaced by the "
                    f"fit over the rates {', '.join(f'{r:g}' for r, _ in good)} m/s",
                }
            )
            notes.append(
                f"{rate:g} m/s: {name} {q.value:.4g} ± {q.se:.2g} replaced by the fit over "
                f"the rates {', '.join(f'{r:g}' for r, _ in good)} m/s: {pred:.4g} ± {pred_se:.2g}"
            )
        entries[i] = entries[i].model_copy(update={"parameters": params})
    history = [*aircraft.history, *(f"check: {f.reason}" for f in flags)]
    history += [f"fallback: {n}" for n in notes]
    return aircraft.model_copy(update={"rates": entries, "history": history}), notes


def pool_rates(
    aircraft: Aircraft,
    parameters: Sequence[str] = POOLED_PARAMETERS,
    *,
    extra: Mapping[str, tuple[float, float, float, str]] | None = None,
) -> tuple[Aircraft, list[str]]:
    """Every rate's translational derivatives from the first-order fit over all the rates.

    A rate's ``X_u`` comes from its own few minutes of sweeps and scatters from day to day by
    5-10 % about the smooth dependence on the ascent rate that physics gives it (on the twin,
    seed 7: up to 2.2 of its SEs), and a 10 % error is 0.4 m/s in 4 m/s of wind.  The
    weighted straight line through all the rates (:func:`neighbour_fit`, its SE inflated by
    the scatter about it) uses every rate's flights for each: each parameter named takes the
    line's value and SE at its rate; the identified value stays in the note.  Needs three
    rates with standard errors; a parameter with fewer is left as identified.

    Parameters
    ----------
    aircraft : Aircraft
        Multi-rate descriptor (after :func:`replace_flagged`: a flagged value is already the
        other rates' fit).
    parameters : sequence of str
        Default :data:`POOLED_PARAMETERS`.
    extra : mapping, optional
        Parameter -> ``(rate, value, se, source)``: one more point of the fit measured
        otherwise (the drag flight's hover drag derivative, :meth:`DragFit.hover_derivatives
        <windval.uas.sysid.drag.DragFit.hover_derivatives>`).

    Returns
    -------
    Aircraft, list of str
        The descriptor and one note per parameter pooled (also added to its history).
    """
    rates = aircraft.ascent_rates
    entries = list(aircraft.rates)
    notes: list[str] = []
    for name in parameters:
        # a flagged rate's value is already the other rates' fit (replace_flagged): it is
        # not one more measurement of the line
        pts = [
            (r, q)
            for r in rates
            if (q := aircraft.rate_entry(r).parameters.get(name)) is not None
            and q.se
            and not (q.note or "").startswith("FLAGGED")
        ]
        if len(pts) < 3:
            continue
        x = np.array([r for r, _ in pts])
        v = np.array([q.value for _, q in pts])
        se = np.array([q.se for _, q in pts], float)
        more = (extra or {}).get(name)
        if more is not None:
            x, v, se = np.append(x, more[0]), np.append(v, more[1]), np.append(se, more[2])
        changed = []
        for i, rate in enumerate(rates):
            q = entries[i].parameters.get(name)
            if q is None:
                continue
            pred, pred_se = neighbour_fit(x, v, se, rate)
            params = dict(entries[i].parameters)
            params[name] = q.model_copy(
                update={
                    "value": pred,
                    "se": pred_se,
                    "note": f"pooled: the first-order fit over the rates "
                    f"{', '.join(f'{r:g}' for r in x)} m/s; identified at this rate "
                    f"{q.value:.4g} ± {q.se or float('nan'):.2g}"
                    + (f" ({q.note})" if q.note else ""),
                }
            )
            entries[i] = entries[i].model_copy(update={"parameters": params})
            changed.append(f"{rate:g}: {q.value:.4g} -> {pred:.4g} ± {pred_se:.2g}")
        with_extra = f", with {more[3]} at {more[0]:g} m/s" if more is not None else ""
        notes.append(f"pooled {name} over the rates{with_extra} ({'; '.join(changed)})")
    history = [*aircraft.history, *notes]
    return aircraft.model_copy(update={"rates": entries, "history": history}), notes


def plot_ascent_rate_dependence(trends: Sequence[RateTrend]) -> Figure:
    """The paper's parameter figure: estimates against ascent rate with both fits.

    Black error bars: +-1 standard error; grey bars: the flight-to-flight range; dashed:
    zeroth-order fit; solid: first-order fit.
    """
    n = len(trends)
    cols = min(5, n)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(3.2 * cols, 2.6 * rows), layout="constrained")
    for i, t in enumerate(trends):
        ax = fig.add_subplot(rows, cols, i + 1)
        ax.vlines(t.rates, t.low, t.high, color="0.6", lw=6, alpha=0.6, label="range")
        ax.errorbar(t.rates, t.values, yerr=t.standard_errors, fmt="o", color="k", capsize=3,
                    label="estimate ± SE")  # fmt: skip
        x = np.linspace(t.rates.min() - 0.1, t.rates.max() + 0.1, 20)
        ax.plot(x, np.full_like(x, t.mean), "--", color="tab:orange", label="0th order")
        if np.isfinite(t.slope):
            ax.plot(x, t.intercept + t.slope * x, "-", color="tab:blue", label="1st order")
        ax.set_title(t.parameter)
        ax.set_xlabel("ascent rate (m/s)")
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7)
    return fig


def merge_descriptors(descriptors: Sequence[Aircraft], *, name: str | None = None) -> Aircraft:
    """One multi-rate descriptor from descriptors identified at single rates.

    Parameters
    ----------
    descriptors : sequence of Aircraft
        Same aircraft, disjoint ascent rates (a later descriptor's rate replaces an
        earlier one at the same rate, and the history says so).
    name : str, optional
        Name of the result (default: the first descriptor's).

    Returns
    -------
    Aircraft
        Rates sorted; ``shared`` and the conventions (with the attitude level's
        standard error) from the descriptor identified at hover (else the first with
        one); envelope spanning all rates; histories concatenated.

    Raises
    ------
    ConfigError
        Without descriptors, or when their conventions differ.
    """
    if not descriptors:
        raise ConfigError("no descriptor to merge")
    first = descriptors[0]
    for d in descriptors[1:]:
        if d.conventions.frame != first.conventions.frame:
            raise ConfigError(
                f"cannot merge {d.name!r} ({d.conventions.frame} frame) into {first.name!r} "
                f"({first.conventions.frame} frame)"
            )
    rates: dict[float, object] = {}
    history: list[str] = []
    for d in descriptors:
        history.extend(h for h in d.history if h not in history)
        for r, entry in zip(d.ascent_rates, d.rates, strict=True):
            key = round(r, 6)
            if key in rates:
                history.append(f"rate {r:g} m/s of {d.name!r} replaces an earlier entry")
            rates[key] = entry
    hover = [d for d in descriptors if any(abs(r) < 1e-9 for r in d.ascent_rates)]
    with_shared = [d for d in (*hover, *descriptors) if d.shared is not None]
    shared = with_shared[0].shared if with_shared else None
    keys = sorted(rates)
    speeds = [d.envelope.max_ground_speed_si() for d in descriptors]
    env = Envelope(
        climb_rate_min=Quantity(value=min(keys) - 0.25, units="m s-1"),
        climb_rate_max=Quantity(value=max(keys) + 0.25, units="m s-1"),
        max_tilt=first.envelope.max_tilt,
        max_ground_speed=Quantity(value=max(speeds), units="m s-1"),
    )
    warnings = [d.warning for d in descriptors if d.warning]
    return first.model_copy(
        update={
            "name": name or first.name,
            # the attitude level's scatter comes from the hover flights (sysid)
            "conventions": (hover[0] if hover else first).conventions,
            "rates": [rates[k] for k in keys],
            "shared": shared,
            "envelope": env,
            "warning": " ".join(dict.fromkeys(warnings)) or None,
            "history": [*history, f"merged from {', '.join(d.name for d in descriptors)}"],
        }
    )
