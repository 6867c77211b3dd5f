"""Several ascent rates: parameter trends (the paper's parameter figure) and merged descriptors.

:func:`ascent_rate_dependence` fits each roll and pitch parameter against the ascent rate
with a zeroth-order (weighted mean) and a first-order (weighted straight line) polynomial,
with error bars from the standard errors and the flight-to-flight range;
:func:`plot_ascent_rate_dependence` draws the paper's figure; :func:`merge_descriptors`
puts the descriptors of single-rate identification runs into one multi-rate descriptor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from windval.config.aircraft import Aircraft, Envelope, Quantity
from windval.errors import ConfigError, DataError

__all__ = [
    "RateTrend",
    "ascent_rate_dependence",
    "plot_ascent_rate_dependence",
    "merge_descriptors",
    "TREND_PARAMETERS",
]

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
