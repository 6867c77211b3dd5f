"""Figures of a campaign run that :mod:`windval.validation.figures` does not draw.

The hover comparison (the paper's hover figures: the UAS estimate, the references' own
short-period series and their five-minute means around each hover) and the estimate against
the twin's truth. Like the validation figures, each function returns a
:class:`matplotlib.figure.Figure` (object API, no pyplot state); :func:`figure_bytes` renders
one with the Agg backend.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

from windval import contract
from windval.validation.averages import block_average, sample_period, wind_only, wind_vector

__all__ = ["figure_bytes", "hover_figure", "truth_figure"]

_FLIGHT_COLOUR = "#f4c2c2"  # the validation figures' (and the paper's) rose flight bands


def figure_bytes(fig: Figure, fmt: str = "png", dpi: int = 100) -> bytes:
    """Render a figure to PNG or SVG bytes (no pyplot, no global state)."""
    buf = io.BytesIO()
    canvas = FigureCanvasSVG(fig) if fmt == "svg" else FigureCanvasAgg(fig)
    canvas.print_figure(buf, format=fmt, dpi=dpi)
    return buf.getvalue()


def _means(ds: xr.Dataset, seconds: float) -> tuple[np.ndarray, ...]:
    """Block means over ``seconds`` for drawing: block centres, speed, direction, height."""
    if ds.sizes.get("time", 0) == 0:
        empty = np.array([])
        return np.array([], "datetime64[ns]"), empty, empty, empty
    b = block_average(wind_only(ds), f"{seconds:g}s", min_coverage=0.0, scalar_speed=False)
    centre = b["time"].values + np.timedelta64(int(seconds * 5e8), "ns")
    height = b["height"].values if "height" in b.coords else np.full(centre.size, np.nan)
    return centre, b["wind_speed"].values, b["wind_from_direction"].values, height


def _record_centres(ds: xr.Dataset) -> np.ndarray:
    """The middle of each record's averaging interval (the time's bounds), else its stamp."""
    bounds = ds["time"].attrs.get("bounds")
    if bounds and bounds in ds.variables:
        b = ds[bounds].values.astype("datetime64[ns]")
        return b[:, 0] + (b[:, 1] - b[:, 0]) // 2
    return ds["time"].values


def _short_series(ds: xr.Dataset, seconds: float) -> tuple[np.ndarray, ...]:
    """A reference's own series for drawing: ``seconds`` means of a faster sensor, the
    records as they are (at their intervals' middles) of one as slow or slower.

    Returns times, speed, direction and the period drawn [s].
    """
    native = sample_period(ds)
    native_s = np.nan if native is None else native / np.timedelta64(1, "s")
    if ds.sizes.get("time", 0) == 0 or not native_s >= seconds:
        t, s, d, _ = _means(ds, seconds)
        return t, s, d, seconds
    east, north = wind_vector(ds)
    speed, direction = contract.wind_speed_direction(north.values, east.values)
    return _record_centres(ds), speed, direction, float(native_s)


def hover_figure(
    estimates: Mapping[str, xr.Dataset],
    blocks: Mapping[str, xr.Dataset],
    span: tuple[Any, Any],
    *,
    series: Mapping[str, xr.Dataset] | None = None,
    title: str = "",
    smoothing_s: float = 10.0,
) -> Figure:
    """A hover: UAS estimates and every source's block means (the paper's hover figures).

    Parameters
    ----------
    estimates : mapping
        Model name -> UAS wind estimate (cut to the hover), drawn as ``smoothing_s`` means.
    blocks : mapping
        Source name -> block averages (:func:`~windval.validation.averages.block_average`),
        drawn as markers at the block centres.
    span : tuple
        The hover's UTC start and end (shaded, and named in the legend).
    series : mapping, optional
        Reference name -> its own series at the hover height (a point sensor, or a profiler
        cut to one gate: :func:`~windval.validation.compare.at_height`), drawn as thin
        lines: ``smoothing_s`` means of a faster sensor (a sonic), the records as they are,
        at the middle of their averaging intervals, of one as slow or slower (a SoDAR).
    title : str
    smoothing_s : float
        Averaging of the drawn estimate lines (and of fast references) [s].

    Returns
    -------
    matplotlib.figure.Figure
        Speed (top) and direction (bottom) against time; every line and the shading named
        in the legend.
    """
    fig = Figure(figsize=(9, 5.5), layout="constrained")
    ax_s, ax_d = fig.subplots(2, 1, sharex=True)
    for ax in (ax_s, ax_d):
        ax.axvspan(
            np.datetime64(span[0]),
            np.datetime64(span[1]),
            color=_FLIGHT_COLOUR,
            lw=0,
            label="the hover's planned measurement period" if ax is ax_s else None,
        )
    colours = {f"UAS {m}": f"C{i}" for i, m in enumerate(estimates)}
    for name in dict.fromkeys([*(series or {}), *blocks]):  # one colour per source
        colours.setdefault(name, f"C{len(colours) + 3 - len(estimates)}")
    for model, est in estimates.items():
        t, s, d, _ = _means(est, smoothing_s)
        colour = colours[f"UAS {model}"]
        ax_s.plot(t, s, lw=0.7, color=colour, alpha=0.7, label=f"UAS {model} ({smoothing_s:g} s)")
        ax_d.plot(t, d, ".", ms=1.5, color=colour, alpha=0.6)
    for name, ds in (series or {}).items():
        t, s, d, period = _short_series(ds, smoothing_s)
        colour = colours[name]
        ax_s.plot(t, s, "-", lw=0.8, color=colour, alpha=0.55, label=f"{name} ({period:g} s)")
        ax_d.plot(t, d, ".", ms=2, color=colour, alpha=0.55)
    markers = "osD^v<>"
    for j, (name, b) in enumerate(blocks.items()):
        if b.sizes.get("time", 0) == 0:
            continue
        period = float(b.attrs.get("averaging_period_s", 300.0))
        centre = b["time"].values + np.timedelta64(int(period * 5e8), "ns")
        style = {"marker": markers[j % len(markers)], "ls": "none", "ms": 7, "mfc": "none"}
        label = f"{name} ({period:g}-s means)"
        ax_s.plot(centre, b["wind_speed"].values, **style, color=colours[name], label=label)
        ax_d.plot(centre, b["wind_from_direction"].values, **style, color=colours[name])
    ax_s.set_ylabel("wind speed [m/s]")
    ax_d.set_ylabel("wind direction [deg]")
    ax_d.set_ylim(0, 360)
    ax_d.set_xlabel("time (UTC)")
    ax_s.legend(fontsize=7, ncol=2)
    fig.suptitle(title, fontsize=9)
    return fig


def truth_figure(
    truth: xr.Dataset,
    estimates: Mapping[str, xr.Dataset],
    *,
    title: str = "",
    smoothing_s: float = 10.0,
    profile: bool = False,
) -> Figure:
    """UAS estimates against the twin's true wind at the aircraft.

    Parameters
    ----------
    truth : xarray.Dataset
        The twin's flight truth (wind at the aircraft on the log's sample times).
    estimates : mapping
        Model name -> UAS wind estimate (same span).
    title : str
    smoothing_s : float
        Averaging of the drawn lines [s].
    profile : bool
        Draw against height (a profile) instead of time.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(9, 5), layout="constrained")
    ax_s, ax_d = fig.subplots(1, 2) if profile else fig.subplots(2, 1, sharex=True)
    series = {"truth": truth, **{f"UAS {m}": e for m, e in estimates.items()}}
    for i, (name, ds) in enumerate(series.items()):
        colour = "k" if name == "truth" else f"C{i - 1}"
        t, s, d, h = _means(ds, smoothing_s)
        if profile:
            ax_s.plot(s, h, "-", lw=1.0, color=colour, label=name)
            ax_d.plot(d, h, ".", ms=3, color=colour)
        else:
            ax_s.plot(t, s, lw=0.9, color=colour, label=name)
            ax_d.plot(t, d, ".", ms=2, color=colour)
    if profile:
        ax_s.set_xlabel("wind speed [m/s]")
        ax_d.set_xlabel("wind direction [deg]")
        ax_d.set_xlim(0, 360)
        ax_s.set_ylabel("height above ground [m]")
    else:
        ax_s.set_ylabel("wind speed [m/s]")
        ax_d.set_ylabel("wind direction [deg]")
        ax_d.set_ylim(0, 360)
        ax_d.set_xlabel("time (UTC)")
    ax_s.legend(fontsize=7)
    fig.suptitle(f"{title} ({smoothing_s:g}-s means)".strip(), fontsize=9)
    return fig
