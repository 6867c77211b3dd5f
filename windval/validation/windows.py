"""SoDAR data before and after a flight, and the stationarity test of a profile comparison.

The drone corrupts SoDAR data while it flies (see :mod:`windval.validation.interference`), so
the paper compares UAS profiles with SoDAR data from 15 minutes before and 15 minutes after
each flight, and calls a comparison inconclusive when the wind was not steady.

**Windows.** For a flight ``[start, end]``: *before* = ``[start - before, start]`` and *after*
= ``[end, end + after]`` (default 15 min each). A record is used only when its whole averaging
interval lies inside a window and overlaps no flight. The interval is ``time_bounds``; without
bounds the stamp may mark the start or the end of the average, so ``[t - T, t + T]`` must fit
(``T`` the averaging period): no reading of the stamp may put flight data in a window.

**Stationarity test** (per height with at least ``min_records`` valid records in both
windows): the vector-mean wind of the *after* window is compared with the *before* window:

* speed change ``|S_after - S_before| <= max_speed_change`` (default 1.0 m/s: the SA-SR-SoDAR
  RMSE of the paper's 10-m table; a smaller change is within the instruments' own
  disagreement);
* direction change, wrapped to [-180, 180), ``|D_after - D_before| <= max_direction_change``
  (default 20 degrees, just above the 19.0 degree SA-SR-SoDAR RMSE), tested only where both
  speeds are at least ``min_speed`` (default 2 m/s, the speed above which the paper's SoDAR
  direction accuracies hold).

The comparison is ``valid`` when at least one height was tested and every tested height
passes; otherwise ``inconclusive``, with every reason listed (no data before or after the
flight, and each height and quantity that changed too much).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.errors import DataError
from windval.validation.averages import COVERAGE_FLAG, parse_timespan, vector_mean
from windval.validation.interference import flight_periods, record_intervals
from windval.validation.metrics import wrap_direction

__all__ = [
    "Stationarity",
    "comparison_windows",
    "profile_comparison",
    "stationarity_test",
    "window_means",
]

#: Defaults of the stationarity test (see the module docstring).
MAX_SPEED_CHANGE = 1.0
MAX_DIRECTION_CHANGE = 20.0
MIN_SPEED = 2.0
MIN_RECORDS = 2


def comparison_windows(
    sodar: xr.Dataset,
    flight: xr.Dataset | tuple[Any, Any],
    *,
    before: str | float = "15min",
    after: str | float = "15min",
    flights: Iterable[xr.Dataset | tuple[Any, Any]] | None = None,
) -> xr.Dataset:
    """The SoDAR records in the windows before and after one flight.

    Parameters
    ----------
    sodar : xarray.Dataset
        A SoDAR (or any profiler) dataset.
    flight : Dataset or (start, end)
        The flight: a UAS dataset (its time span) or UTC times.
    before, after : str or float
        Window lengths (``"15min"`` or seconds).
    flights : iterable, optional
        Every flight of the day, whose records are excluded too (default: this flight).

    Returns
    -------
    xarray.Dataset
        The selected records, with a ``window`` coordinate on ``time`` (``"before"`` or
        ``"after"``) and attributes ``flight_start``, ``flight_end``.
    """
    ((start, end),) = flight_periods([flight])
    others = flight_periods(flights) if flights is not None else [(start, end)]
    lo_b = start - parse_timespan(before)
    hi_a = end + parse_timespan(after)
    a, b = record_intervals(sodar)
    clear = np.ones(a.size, dtype=bool)
    for f0, f1 in others:
        clear &= ~((a < f1) & (b > f0))
    in_before = clear & (a >= lo_b) & (b <= start)
    in_after = clear & (a >= end) & (b <= hi_a)
    idx = np.flatnonzero(in_before | in_after)
    out = sodar.isel(time=idx)
    labels = np.where(in_before[idx], "before", "after").astype(object)
    out = out.assign_coords(window=("time", labels))
    out.attrs = dict(sodar.attrs)
    out.attrs["flight_start"] = str(np.datetime_as_string(start, unit="s")) + "Z"
    out.attrs["flight_end"] = str(np.datetime_as_string(end, unit="s")) + "Z"
    return out


def window_means(windows: xr.Dataset, *, min_records: int = MIN_RECORDS) -> xr.Dataset:
    """Vector-mean wind of the *before*, *after* and both windows together.

    Parameters
    ----------
    windows : xarray.Dataset
        From :func:`comparison_windows`.
    min_records : int
        Fewer valid records: the QC bit ``insufficient_coverage``.

    Returns
    -------
    xarray.Dataset
        On ``window_name`` = ``before``, ``after``, ``both`` (and ``height``).
    """
    labels = windows["window"].values
    parts = []
    for _name, keep in (
        ("before", labels == "before"),
        ("after", labels == "after"),
        ("both", np.ones(labels.size, dtype=bool)),
    ):
        sel = windows.isel(time=np.flatnonzero(keep)).drop_vars("window")
        parts.append(vector_mean(sel, "time", min_samples=min_records))
    means = xr.concat(parts, dim="window_name", coords="minimal", compat="override")
    for name in means.data_vars:
        if str(name).startswith("qc_"):
            means[name].attrs = dict(parts[0][name].attrs)
    return means.assign_coords(window_name=("window_name", ["before", "after", "both"]))


@dataclass
class Stationarity:
    """Outcome of the stationarity test.

    Attributes
    ----------
    label : str
        ``"valid"`` or ``"inconclusive"``.
    reasons : list of str
        Why not valid (empty when valid).
    changes : xarray.Dataset
        ``wind_speed_change`` and ``wind_from_direction_change`` (after minus before) and
        ``tested`` per height.
    """

    label: str
    reasons: list[str] = field(default_factory=list)
    changes: xr.Dataset = field(default_factory=xr.Dataset)

    @property
    def valid(self) -> bool:
        """True when the comparison is valid."""
        return self.label == "valid"


def stationarity_test(
    windows: xr.Dataset,
    *,
    heights: Sequence[float] | None = None,
    max_speed_change: float = MAX_SPEED_CHANGE,
    max_direction_change: float = MAX_DIRECTION_CHANGE,
    min_speed: float = MIN_SPEED,
    min_records: int = MIN_RECORDS,
    means: xr.Dataset | None = None,
) -> Stationarity:
    """Whether the wind was steady across a flight (see the module docstring).

    Parameters
    ----------
    windows : xarray.Dataset
        From :func:`comparison_windows`.
    heights : sequence of float, optional
        Heights to test (nearest gates); default every height.
    max_speed_change, max_direction_change, min_speed, min_records
        Thresholds [m/s, degree, m/s, records].
    means : xarray.Dataset, optional
        ``window_means(windows, min_records=min_records)`` when it is already made (used
        only without ``heights``).

    Returns
    -------
    Stationarity
    """
    if heights is not None and "height" in windows.dims:
        windows = windows.sel(height=list(heights), method="nearest")
        means = None
    if means is None:
        means = window_means(windows, min_records=min_records)
    before = means.sel(window_name="before")
    after = means.sel(window_name="after")
    enough = ~contract.qc_mask(before, "wind_speed", [COVERAGE_FLAG]) & ~contract.qc_mask(
        after, "wind_speed", [COVERAGE_FLAG]
    )
    enough = enough & np.isfinite(before["wind_speed"]) & np.isfinite(after["wind_speed"])
    d_speed = (after["wind_speed"] - before["wind_speed"]).where(enough)
    d_dir = wrap_direction(after["wind_from_direction"] - before["wind_from_direction"])
    dir_ok = enough & (before["wind_speed"] >= min_speed) & (after["wind_speed"] >= min_speed)
    d_dir = d_dir.where(dir_ok)
    reasons: list[str] = []
    labels = windows["window"].values
    for name in ("before", "after"):
        if not (labels == name).any():
            reasons.append(f"no SoDAR record in the window {name} the flight")
    if not reasons and not bool(enough.any()):
        reasons.append(f"no height has {min_records} valid records in both windows")
    heights_of = d_speed["height"].values if "height" in d_speed.dims else [None]
    for i, h in enumerate(heights_of):
        at = f" at {h:g} m" if h is not None else ""
        s = float(np.atleast_1d(d_speed.values)[i])
        d = float(np.atleast_1d(d_dir.values)[i])
        if np.isfinite(s) and abs(s) > max_speed_change:
            reasons.append(f"speed changed by {s:+.1f} m/s{at} (limit {max_speed_change:g})")
        if np.isfinite(d) and abs(d) > max_direction_change:
            reasons.append(
                f"direction changed by {d:+.0f} deg{at} (limit {max_direction_change:g})"
            )
    changes = xr.Dataset(
        {
            "wind_speed_change": d_speed.assign_attrs(contract.cf_attrs("wind_speed_change")),
            "wind_from_direction_change": d_dir.assign_attrs(
                contract.cf_attrs("wind_from_direction_change")
            ),
            "tested": enough,
        }
    )
    changes = changes.drop_vars([c for c in changes.coords if c not in changes.dims])
    return Stationarity("inconclusive" if reasons else "valid", reasons, changes)


def profile_comparison(
    profile: xr.Dataset,
    sodar: xr.Dataset,
    flight: xr.Dataset | tuple[Any, Any],
    *,
    before: str | float = "15min",
    after: str | float = "15min",
    flights: Iterable[xr.Dataset | tuple[Any, Any]] | None = None,
    windows: xr.Dataset | None = None,
    means: xr.Dataset | None = None,
    **thresholds: Any,
) -> tuple[xr.Dataset, Stationarity]:
    """A UAS profile against the SoDAR's before-and-after mean profile, with its label.

    Parameters
    ----------
    profile : xarray.Dataset
        UAS profile in height bins (:func:`~windval.validation.averages.profile_average`).
    sodar : xarray.Dataset
        The SoDAR.
    flight, before, after, flights
        As in :func:`comparison_windows`.
    windows : xarray.Dataset, optional
        :func:`comparison_windows` of these arguments, when it is already made.
    means : xarray.Dataset, optional
        :func:`window_means` of the windows (default ``min_records``), when already made
        (a figure draws them too): the windows are averaged once.
    **thresholds
        Passed to :func:`stationarity_test`.

    Returns
    -------
    differences : xarray.Dataset
        On the profile's heights that have a SoDAR gate (nearest, closer than half the bin):
        ``wind_speed_difference`` (UAS minus SoDAR), ``wind_from_direction_difference``, and
        the SoDAR's window-mean ``wind_speed_sodar``, ``wind_from_direction_sodar``.
    stationarity : Stationarity
    """
    if windows is None:
        windows = comparison_windows(sodar, flight, before=before, after=after, flights=flights)
    if means is None:
        means = window_means(windows)
    # the stationarity test's means are these when it counts records as window_means does
    same = thresholds.get("min_records", MIN_RECORDS) == MIN_RECORDS
    verdict = stationarity_test(windows, means=means if same else None, **thresholds)
    if windows.sizes["time"] == 0:
        raise DataError("no SoDAR record before or after the flight")
    both = means.sel(window_name="both")
    gates = np.asarray(both["height"].values, np.float64)
    centres = np.asarray(profile["height"].values, np.float64)
    bounds = profile["height_bounds"].values
    nearest = np.argmin(np.abs(gates[None, :] - centres[:, None]), axis=1)
    ok = (gates[nearest] >= bounds[:, 0]) & (gates[nearest] < bounds[:, 1])
    s_sodar = np.where(ok, both["wind_speed"].values[nearest], np.nan)
    d_sodar = np.where(ok, both["wind_from_direction"].values[nearest], np.nan)
    out = xr.Dataset(
        {
            "wind_speed_sodar": ("height", s_sodar, contract.cf_attrs("wind_speed")),
            "wind_from_direction_sodar": (
                "height",
                d_sodar,
                contract.cf_attrs("wind_from_direction"),
            ),
            "wind_speed_difference": (
                "height",
                profile["wind_speed"].values - s_sodar,
                contract.cf_attrs("wind_speed_difference"),
            ),
            "wind_from_direction_difference": (
                "height",
                wrap_direction(profile["wind_from_direction"].values - d_sodar),
                contract.cf_attrs("wind_from_direction_difference"),
            ),
        },
        coords={"height": profile["height"]},
    )
    out.attrs["stationarity"] = verdict.label
    out.attrs["stationarity_reasons"] = "; ".join(verdict.reasons) or "none"
    return out, verdict
