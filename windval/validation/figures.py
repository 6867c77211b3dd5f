"""Figures of the validation (matplotlib, object-oriented: no pyplot, no global state).

Each function returns a :class:`matplotlib.figure.Figure`; save it with ``fig.savefig(path)``.
The computations live in the other modules; this one only draws their results.
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import matplotlib.dates as mdates
import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from windval.errors import DataError
from windval.validation.agreement import agreement
from windval.validation.averages import wind_vector
from windval.validation.interference import DEFAULT_INDICATORS, flight_periods
from windval.validation.metrics import Comparison
from windval.validation.windows import Stationarity

__all__ = [
    "comparison_figure",
    "profile_figure",
    "scatter_figure",
    "snr_noise_figure",
    "speed_bin_figure",
    "time_height_figure",
]

_FLIGHT_COLOUR = "#f4c2c2"  # the paper's rose-coloured flight bands


def _shade(
    ax: Any, periods: Sequence[tuple[np.datetime64, np.datetime64]], label: str = "flight"
) -> None:
    for i, (a, b) in enumerate(periods):
        ax.axvspan(a, b, color=_FLIGHT_COLOUR, alpha=0.6, lw=0, label=label if i == 0 else None)


def _bias_bars(
    ax: Any, bins: Sequence[Mapping[str, Any]], label: str, colour: str, shift: float = 0.0
) -> None:
    """Speed bias ± RMSE per speed bin at the bin centres (``shift`` apart), counts beside."""
    if not bins:
        return
    mid = np.array([(r["low"] + r["high"]) / 2 for r in bins]) + shift
    mbe = [np.nan if r["speed_mbe"] is None else r["speed_mbe"] for r in bins]
    rmse = [np.nan if r["speed_rmse"] is None else r["speed_rmse"] for r in bins]
    ax.errorbar(mid, mbe, yerr=rmse, fmt="o", color=colour, capsize=3, label=label)
    for m, r, y in zip(mid, bins, mbe, strict=True):
        ax.annotate(f"{r['n']}", (m, y), textcoords="offset points", xytext=(4, 4), fontsize=7)


def snr_noise_figure(
    ds: xr.Dataset,
    flights: Iterable[xr.Dataset | tuple[Any, Any]] = (),
    variables: Sequence[str] | None = None,
    heights: Sequence[float] | None = None,
) -> Figure:
    """SNR and noise of a SoDAR during and outside flights (the reliability study's figures).

    Parameters
    ----------
    ds : xarray.Dataset
        A SoDAR dataset.
    flights : iterable
        UAS datasets or ``(start, end)`` pairs; drawn as shaded bands.
    variables : sequence of str, optional
        Default: the interference indicators the dataset has
        (:data:`~windval.validation.interference.DEFAULT_INDICATORS`).
    heights : sequence of float, optional
        Gates to draw for per-gate variables (nearest); default: three spread over the gates.

    Returns
    -------
    matplotlib.figure.Figure
        One row of axes per variable and height, one line per beam.
    """
    names = list(variables) if variables is not None else [v for v in DEFAULT_INDICATORS if v in ds]
    if not names:
        raise DataError("the dataset has no SNR or noise variable to draw")
    periods = flight_periods(flights)
    panels: list[tuple[str, xr.DataArray, str]] = []
    for name in names:
        da = ds[name]
        if "height" in da.dims:
            gates = da["height"].values
            chosen = (
                list(heights)
                if heights is not None
                else [gates[len(gates) // 6], gates[len(gates) // 2], gates[(5 * len(gates)) // 6]]
            )
            for h in chosen:
                sel = da.sel(height=h, method="nearest")
                panels.append((name, sel, f"{float(sel['height']):g} m"))
        else:
            panels.append((name, da, ""))
    fig = Figure(figsize=(10, 2.2 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    t = ds["time"].values
    for ax, (name, da, where) in zip(axes, panels, strict=True):
        _shade(ax, periods)
        if "beam" in da.dims:
            for b in da["beam"].values:
                ax.plot(t, da.sel(beam=b).values, lw=0.8, label=f"beam {b}")
        else:
            ax.plot(t, da.values, lw=0.8, label=name)
        label = da.attrs.get("long_name", name)
        ax.set_title(f"{label} {where}".strip(), fontsize=9)
        ax.set_ylabel(name, fontsize=8)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (UTC)")
    return fig


def comparison_figure(comparison: Comparison) -> Figure:
    """Block speeds and directions of two series and their differences (the paper's layout).

    Parameters
    ----------
    comparison : Comparison
        From :func:`~windval.validation.compare.compare`.

    Returns
    -------
    matplotlib.figure.Figure
        Four rows: speeds, speed difference, directions, direction difference.
    """
    b = comparison.blocks
    t = b["time"].values
    fig = Figure(figsize=(10, 8), layout="constrained")
    ax = fig.subplots(4, 1, sharex=True)
    for which, name in (("reference", comparison.reference), ("candidate", comparison.candidate)):
        ax[0].plot(t, b[f"wind_speed_{which}"].values, ".-", ms=3, lw=0.8, label=name)
        ax[2].plot(t, b[f"wind_from_direction_{which}"].values, ".", ms=3, label=name)
    ax[1].plot(t, b["wind_speed_difference"].values, ".", ms=3, color="k")
    ax[3].plot(t, b["wind_from_direction_difference"].values, ".", ms=3, color="k")
    for a in (ax[1], ax[3]):
        a.axhline(0.0, color="0.5", lw=0.6)
    ax[0].set_ylabel("speed [m/s]")
    ax[1].set_ylabel("speed diff. [m/s]")
    ax[2].set_ylabel("direction [deg]")
    ax[2].set_ylim(0, 360)
    ax[3].set_ylabel("direction diff. [deg]")
    ax[3].set_ylim(-180, 180)
    ax[0].legend(fontsize=8)
    at = f" at {comparison.height_m:g} m" if comparison.height_m is not None else ""
    ax[0].set_title(
        f"{comparison.candidate} vs {comparison.reference}{at}, {comparison.period_s:g}-s blocks: "
        f"speed MBE {comparison.speed_mbe:+.2f} m/s, RMSE {comparison.speed_rmse:.2f} m/s; "
        f"direction MBE {comparison.direction_mbe:+.1f}°, RMSE {comparison.direction_rmse:.1f}° "
        f"(n = {comparison.n})",
        fontsize=9,
    )
    ax[3].set_xlabel("time (UTC)")
    return fig


def scatter_figure(comparison: Comparison) -> Figure:
    """Candidate against reference block speeds with the 1:1 and regression lines, and the bias
    per 1 m/s bin of the reference (IEC 61400-12-1 Annex L style).

    Parameters
    ----------
    comparison : Comparison
        From :func:`~windval.validation.compare.compare`.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the scatter, the 1:1 line (dashed) and the least-squares line with its slope,
        offset and R² (:mod:`~windval.validation.agreement`); right: the speed bias per bin
        with ±RMSE bars and each bin's count.
    """
    b = comparison.blocks
    x = b["wind_speed_reference"].values.astype(float)
    y = b["wind_speed_candidate"].values.astype(float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    a = agreement(x, y)
    fig = Figure(figsize=(10, 4.6), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    top = float(max(np.max(x, initial=1.0), np.max(y, initial=1.0))) * 1.08
    ax.plot([0, top], [0, top], "--", color="0.5", lw=0.8, label="1:1")
    ax.plot(x, y, "o", ms=4, color="C0", alpha=0.8, label=f"{comparison.period_s:g}-s blocks")
    if np.isfinite(a["slope"]):
        ax.plot(
            [0, top],
            [a["offset"], a["offset"] + a["slope"] * top],
            "-",
            color="C3",
            lw=1.0,
            label=f"y = {a['slope']:.3f} x {a['offset']:+.2f}, R² {a['r2']:.3f}",
        )
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{comparison.reference} speed [m/s]")
    ax.set_ylabel(f"{comparison.candidate} speed [m/s]")
    ax.legend(fontsize=8, loc="upper left")
    at = f" at {comparison.height_m:g} m" if comparison.height_m is not None else ""
    ax.set_title(f"{comparison.candidate} vs {comparison.reference}{at} (n = {a['n']})", fontsize=9)
    _bias_bars(bx, a["speed_bins"], "bias ± RMSE", "C0")
    bx.axhline(0.0, color="0.5", lw=0.6)
    bx.set_xlabel(f"{comparison.reference} speed bin [m/s] (count beside each)")
    bx.set_ylabel("speed bias [m/s]")
    bx.legend(fontsize=8)
    return fig


def speed_bin_figure(
    bins: Mapping[str, Sequence[Mapping[str, Any]]],
    *,
    reference: str = "reference",
    title: str = "",
) -> Figure:
    """The speed bias per 1 m/s bin of the reference, one series per pair or model.

    Parameters
    ----------
    bins : mapping
        Series label -> the ``speed_bins`` of a comparison (``low``, ``high``, ``n``,
        ``speed_mbe``, ``speed_rmse``: :func:`~windval.validation.agreement.binned_errors`).
    reference : str
        What the bins are of (the x-axis label).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Top: the bias ± RMSE per bin (the series side by side within each bin, the count
        beside each point); bottom: the count per bin.
    """
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax, cx = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    k = max(len(bins), 1)
    widths = [r["high"] - r["low"] for rows in bins.values() for r in rows]
    width = 0.8 * (float(np.median(widths)) if widths else 1.0) / k
    for i, (label, rows) in enumerate(bins.items()):
        shift = (i - (k - 1) / 2) * width
        _bias_bars(ax, rows, label, f"C{i}", shift)
        if rows:
            mid = np.array([(r["low"] + r["high"]) / 2 for r in rows]) + shift
            cx.bar(mid, [r["n"] for r in rows], width=width, color=f"C{i}", label=label)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("speed bias [m/s] (± RMSE)")
    cx.set_ylabel("blocks")
    cx.set_xlabel(f"{reference} speed bin [m/s]")
    if widths:
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return fig


def time_height_figure(
    ds: xr.Dataset,
    flights: Iterable[xr.Dataset | tuple[Any, Any]] = (),
    *,
    title: str = "",
    arrows: tuple[int, int] = (48, 14),
) -> Figure:
    """A profiler's day as a time–height view: speed in colour, direction as arrows.

    Parameters
    ----------
    ds : xarray.Dataset
        A SoDAR (or any profiler) dataset on ``time`` and ``height``, drawn as recorded (its
        QC flags are not applied: the view shows what the instrument reported).
    flights : iterable
        UAS datasets or ``(start, end)`` pairs; drawn as shaded bands with a labelled edge.
    title : str
    arrows : (int, int)
        At most this many arrows along time and height (every n-th record and gate).

    Returns
    -------
    matplotlib.figure.Figure
        A thin strip with the flights shaded above the view: ``pcolormesh`` of the speed on
        the records' times and gates (a colour bar in m/s up to the 99th percentile), unit
        arrows pointing downwind (where the wind blows to, north up).
    """
    if "height" not in ds.dims:
        raise DataError("a time-height view needs a profiler (a height dimension)")
    if ds.sizes.get("time", 0) == 0 or ds.sizes["height"] == 0:
        raise DataError("the profiler has no records to draw")
    east, north = (v.transpose("time", "height").values for v in wind_vector(ds))
    speed = np.hypot(east, north)
    t = ds["time"].values
    h = np.asarray(ds["height"].values, dtype=float)
    fig = Figure(figsize=(11, 5.2), layout="constrained")
    strip, ax = fig.subplots(2, 1, sharex=True, height_ratios=(1, 12))
    x = mdates.date2num(t)  # numbers on a date axis: quiver takes no datetime64
    ax.xaxis_date()
    finite = speed[np.isfinite(speed)]
    top = float(np.percentile(finite, 99)) if finite.size else 1.0
    mesh = ax.pcolormesh(x, h, speed.T, shading="nearest", cmap="viridis", vmin=0.0, vmax=top)
    fig.colorbar(mesh, ax=[strip, ax], label="wind speed [m/s]", pad=0.01, extend="max")
    st = max(1, int(np.ceil(t.size / arrows[0])))
    sh = max(1, int(np.ceil(h.size / arrows[1])))
    u, v, s = east[::st, ::sh], north[::st, ::sh], speed[::st, ::sh]
    with np.errstate(invalid="ignore", divide="ignore"):
        uu, vv = u / s, v / s
    tt, hh = np.meshgrid(x[::st], h[::sh], indexing="ij")
    # flat arrays: a date axis converts 2-D positions wrongly (matplotlib 3.11)
    ax.quiver(tt.ravel(), hh.ravel(), uu.ravel(), vv.ravel(), color="w", pivot="middle",
              scale=60, width=0.002, headwidth=4,
              label="direction (arrows point downwind)")  # fmt: skip
    periods = [(mdates.date2num(a), mdates.date2num(b)) for a, b in flight_periods(flights)]
    _shade(strip, periods, "UAS flight (take-off to landing)")  # above: the data stay visible
    strip.set_yticks([])
    strip.set_xlim(x[0], x[-1])
    ax.set_ylabel("height above ground [m]")
    ax.set_xlabel("time (UTC)")
    (h_ax, l_ax), (h_strip, l_strip) = (x.get_legend_handles_labels() for x in (ax, strip))
    ax.legend(h_ax + h_strip, l_ax + l_strip, fontsize=7, loc="upper left", facecolor="0.85")
    strip.set_title(title, fontsize=9)
    return fig


def _bin_label(profile: xr.Dataset) -> str:
    if "height_bounds" in profile:
        b = profile["height_bounds"].values
        if b.size:
            return f"{float(np.median(b[:, 1] - b[:, 0])):g}-m bins"
    return "height bins"


def profile_figure(
    profile: xr.Dataset | Mapping[str, xr.Dataset],
    window_means: xr.Dataset | None = None,
    *,
    one_second: xr.Dataset | None = None,
    verdict: Stationarity | None = None,
    title: str = "",
    reference: str = "SoDAR",
) -> Figure:
    """UAS wind profiles beside the SoDAR's before/after means (the paper's profile figures).

    Parameters
    ----------
    profile : xarray.Dataset or mapping
        UAS profile in height bins (:func:`~windval.validation.averages.profile_average`), or
        model name -> such a profile (each drawn; the first also with the 1-s points). Where
        a profile has ``wind_speed_standard_error`` and ``wind_from_direction_standard_error``
        they are drawn as ±1 SE bars.
    window_means : xarray.Dataset, optional
        SoDAR means per window (:func:`~windval.validation.windows.window_means`), drawn for
        ``before`` and ``after`` (the two profiles bracketing the flight).
    one_second : xarray.Dataset, optional
        1-s UAS averages (:func:`~windval.validation.averages.block_average` with ``"1s"``,
        with their ``height``), drawn as points.
    verdict : Stationarity, optional
        Printed in the title (valid or inconclusive, with the reasons).
    title : str
    reference : str
        The profiler's name in the legend.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels sharing the height axis: speed and direction.
    """
    profiles = {"": profile} if isinstance(profile, xr.Dataset) else dict(profile)
    fig = Figure(figsize=(8, 6), layout="constrained")
    ax_s, ax_d = fig.subplots(1, 2, sharey=True)
    if one_second is not None:
        h1 = one_second["height"].values
        ax_s.plot(one_second["wind_speed"].values, h1, ".", ms=2, color="0.6", label="UAS 1 s")
        ax_d.plot(one_second["wind_from_direction"].values, h1, ".", ms=2, color="0.6")
    styles = (("o", "-", "C3"), ("x", ":", "C5"), ("d", "-.", "C6"), ("v", "--", "C7"))
    for i, (model, p) in enumerate(profiles.items()):
        marker, ls, colour = styles[i % len(styles)]
        h = p["height"].values
        se_s = p.get("wind_speed_standard_error")
        se_d = p.get("wind_from_direction_standard_error")
        with_se = se_s is not None
        name = f"UAS {model} " if model else "UAS "
        label = name + _bin_label(p) + (" ± 1 SE" if with_se else "")
        style = {"marker": marker, "ls": ls, "color": colour, "capsize": 2, "elinewidth": 0.8}
        ax_s.errorbar(p["wind_speed"].values, h, xerr=None if se_s is None else se_s.values,
                      label=label, **style)  # fmt: skip
        ax_d.errorbar(p["wind_from_direction"].values, h,
                      xerr=None if se_d is None else se_d.values, **style)  # fmt: skip
    if window_means is not None:
        for name, style in (("before", "s--"), ("after", "^--")):
            m = window_means.sel(window_name=name)
            label = f"{reference} {name} the flight"
            ax_s.plot(m["wind_speed"].values, m["height"].values, style, label=label)
            ax_d.plot(m["wind_from_direction"].values, m["height"].values, style)
    ax_s.set_xlabel("wind speed [m/s]")
    ax_d.set_xlabel("wind direction [deg]")
    ax_d.set_xlim(0, 360)
    ax_s.set_ylabel("height above ground [m]")
    ax_s.legend(fontsize=7)
    text = title
    if verdict is not None:
        text += f" ({verdict.label}" + (
            f": {'; '.join(verdict.reasons)}" if verdict.reasons else ""
        )
        text += ")"
    fig.suptitle(textwrap.fill(text.strip(), 120), fontsize=8)
    return fig
