"""Flight segmentation: take-off, landing, hover, steady climbs, excitations, modes.

A pure function of the UAS state dataset (no file formats): the estimator
schedules its models by the segments' mean ascent rate, and system
identification looks for excitation manoeuvres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr

from windval import contract

__all__ = ["SegmentSettings", "airborne_mask", "segment_flight", "segments_to_dataset"]

_COLUMNS = {
    "kind": object,
    "start": "datetime64[ns]",
    "end": "datetime64[ns]",
    "mean_ascent_rate": "float64",
    "ascent_rate_std": "float64",
    "mean_height": "float64",
    "flight_mode": object,
}


@dataclass(frozen=True)
class SegmentSettings:
    """Thresholds of the segmentation (defaults suit a small quadrotor).

    Attributes
    ----------
    smooth_s : float
        Centred moving-average window for the climb rate [s].
    hover_band : float
        |climb rate| below this is hover [m/s].
    ground_height : float
        Height below which the aircraft counts as on the ground [m].
    takeoff_height : float
        Height that ends a take-off (and starts a landing) [m].
    min_hover_s, min_climb_s : float
        Shortest hover and climb/descent segments kept [s].
    max_hover_speed : float
        Horizontal speed above which a level segment is a translation [m/s].
    excitation_window_s : float
        Window of the excitation detector [s].
    excitation_long_window_s : float
        Second, longer window of the detector that extends a detected manoeuvre to the
        slow start of a frequency sweep (a 0.1 Hz sine needs 15 s for three zero
        crossings) [s]; 0 disables it.
    min_excitation_s : float
        Shortest excitation segment kept [s]; shorter gaps between two are closed.
    excitation_deg : float
        Std of a commanded angle above which a window is an excitation [deg].
    excitation_stick : float
        Std of a normalised stick above which a window is an excitation.
    """

    smooth_s: float = 3.0
    hover_band: float = 0.2
    ground_height: float = 0.5
    takeoff_height: float = 3.0
    min_hover_s: float = 5.0
    min_climb_s: float = 3.0
    max_hover_speed: float = 1.5
    excitation_window_s: float = 4.0
    excitation_long_window_s: float = 20.0
    min_excitation_s: float = 4.0
    excitation_deg: float = 2.0
    excitation_stick: float = 0.1


def _runs(labels: np.ndarray) -> list[tuple[int, int, object]]:
    """Run-length encoding: (start, stop_exclusive, label)."""
    if labels.size == 0:
        return []
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [labels.size]])
    return [(int(a), int(b), labels[a]) for a, b in zip(starts, stops, strict=True)]


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1:
        return x
    s = pd.Series(x).rolling(n, center=True, min_periods=max(1, n // 2)).mean()
    return s.to_numpy()


def _climb_rate(ds: xr.Dataset, dt: float) -> np.ndarray | None:
    """Climb rate [m/s, up]: derivative of the height where there is one, else −velocity_down.

    The height derivative is preferred because segments are about height; on real logs the
    navigation filter's vertical velocity can disagree with its own height (seen on the
    Copter 3.4.4 sample, 0.4 m/s against 0.2 m/s).
    """
    if "height" in ds and np.isfinite(ds["height"].values).sum() > 2:
        h = pd.Series(ds["height"].values).interpolate(limit_area="inside").to_numpy()
        return np.gradient(h, dt)
    if "velocity_down" in ds and np.isfinite(ds["velocity_down"].values).any():
        return -ds["velocity_down"].values.astype(float)
    return None


def _mode_names(ds: xr.Dataset) -> np.ndarray | None:
    if "flight_mode" not in ds:
        return None
    var = ds["flight_mode"]
    values = np.atleast_1d(var.attrs.get("flag_values", []))
    names = str(var.attrs.get("flag_meanings", "")).split()
    lookup = {int(v): n for v, n in zip(values, names, strict=False)}
    return np.array([lookup.get(int(c), "UNKNOWN") for c in var.values], dtype=object)


def _merge_short(labels: np.ndarray, min_len: dict[object, int]) -> np.ndarray:
    """Absorb runs shorter than their minimum length into the preceding run."""
    labels = labels.copy()
    for _ in range(3):
        runs = _runs(labels)
        changed = False
        for i, (a, b, lab) in enumerate(runs):
            if b - a < min_len.get(lab, 0) and len(runs) > 1:
                fill = runs[i - 1][2] if i > 0 else runs[i + 1][2]
                labels[a:b] = fill
                changed = True
        if not changed:
            break
    return labels


def _row(ds, a, b, kind, climb, height, modes) -> dict[str, object]:
    t = ds["time"].values
    c = climb[a:b] if climb is not None else np.array([np.nan])
    h = height[a:b] if height is not None else np.array([np.nan])
    mode = "UNKNOWN"
    if modes is not None:
        vals, counts = np.unique(modes[a:b].astype(str), return_counts=True)
        mode = str(vals[np.argmax(counts)])
    return {
        "kind": kind,
        "start": t[a],
        "end": t[b - 1],
        "mean_ascent_rate": float(np.nanmean(c)) if np.isfinite(c).any() else np.nan,
        "ascent_rate_std": float(np.nanstd(c)) if np.isfinite(c).any() else np.nan,
        "mean_height": float(np.nanmean(h)) if np.isfinite(h).any() else np.nan,
        "flight_mode": mode,
    }


def _excited(x: pd.Series, n_win: int, threshold: float) -> np.ndarray:
    """Windows (centred, n_win samples) with std above threshold and >= 3 zero crossings."""
    std = x.rolling(n_win, center=True, min_periods=n_win // 2).std().to_numpy()
    centred = x - x.rolling(n_win, center=True, min_periods=n_win // 2).mean()
    sign = np.sign(centred.to_numpy())
    crossings = pd.Series(np.abs(np.diff(sign, prepend=sign[:1])) > 0).astype(float)
    n_cross = crossings.rolling(n_win, center=True, min_periods=1).sum().to_numpy()
    return (std > threshold) & (n_cross >= 3)


def _close_gaps(mask: np.ndarray, n_gap: int) -> np.ndarray:
    """Fill False runs shorter than n_gap that lie between two True runs."""
    out = mask.copy()
    runs = _runs(mask)
    for i, (a, b, on) in enumerate(runs):
        if not on and 0 < i < len(runs) - 1 and b - a < n_gap:
            out[a:b] = True
    return out


def _excitations(
    ds, airborne, n_win, settings, climb, height, modes, dt
) -> list[dict[str, object]]:
    rows = []
    candidates = (
        ("roll", "commanded_roll", settings.excitation_deg),
        ("pitch", "commanded_pitch", settings.excitation_deg),
        ("roll", "stick_roll", settings.excitation_stick),
        ("pitch", "stick_pitch", settings.excitation_stick),
        ("yaw", "stick_yaw", settings.excitation_stick),
        ("throttle", "stick_throttle", settings.excitation_stick),
    )
    n_long = int(round(settings.excitation_long_window_s / dt))
    n_min = max(n_win, int(round(settings.min_excitation_s / dt)))
    done: set[str] = set()
    for axis, name, threshold in candidates:
        if axis in done or name not in ds:
            continue
        x = pd.Series(ds[name].values.astype(float))
        active = _excited(x, n_win, threshold)
        if n_long > n_win:
            # the long window only extends a manoeuvre the short one found (the slow start
            # of a sweep); on its own it would take gust responses for manoeuvres
            slow = _excited(x, n_long, threshold)
            for a, b, on in _runs(slow):
                if on and active[a:b].any():
                    active[a:b] = True
        active = _close_gaps(active & airborne, n_win) & airborne
        # The centred windows reach half a window beyond the manoeuvre: cut each run to
        # its first and last deviation from the local median larger than the threshold.
        n_med = max(n_long, n_win)
        dev = np.abs(x - x.rolling(n_med, center=True, min_periods=1).median()).to_numpy()
        for a, b, on in _runs(active):
            if not on:
                continue
            big = np.flatnonzero(np.nan_to_num(dev[a:b]) > threshold)
            if big.size:
                a, b = a + int(big[0]), a + int(big[-1]) + 1
            if b - a >= n_min:
                rows.append(_row(ds, a, b, f"excitation_{axis}", climb, height, modes))
        done.add(axis)
    return rows


def airborne_mask(
    ds: xr.Dataset,
    settings: SegmentSettings | None = None,
    *,
    climb: np.ndarray | None = None,
    unknown_height: bool = False,
) -> np.ndarray:
    """Which samples of a UAS state are in the air (True) and which on the ground.

    In the air: height above ``settings.ground_height`` where the log has a height (else
    armed, else a known climb rate), and never while the autopilot says it is disarmed. A
    height without a home reference is measured from where the log was on the ground (its
    start, or its end when it starts in the air: decided by the state builder from the
    armed state, the landed flag and the throttle, and recorded in the dataset's
    ``windval_airborne_evidence``), so a log that begins in flight is in the air here.

    Parameters
    ----------
    ds : xarray.Dataset
        UAS state (``height``, ``armed``: 1 armed, 0 disarmed, -1 unknown).
    settings : SegmentSettings, optional
    climb : numpy.ndarray, optional
        Climb rate on ``time`` (the fallback without height and armed state; without it,
        every sample counts as in the air).
    unknown_height : bool
        What a sample without a height (a gap in a log that has one) is: False, on the
        ground (the segmentation: a gap ends a flight segment); True, in the air unless
        disarmed (QC: a gap is not a landing).

    Returns
    -------
    numpy.ndarray of bool
        On ``time``.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> ds = xr.Dataset(
    ...     {"armed": ("time", [0, 1, 1, 1, 0])},
    ...     coords={"time": np.arange(5), "height": ("time", [0.0, 0.1, 5.0, 4.0, 5.0])},
    ... )
    >>> airborne_mask(ds)
    array([False, False,  True,  True, False])
    """
    settings = settings or SegmentSettings()
    n = ds.sizes["time"]
    height = ds["height"].values.astype(float) if "height" in ds else None
    if height is not None and np.isfinite(height).any():
        airborne = np.nan_to_num(height, nan=np.inf if unknown_height else -np.inf) > (
            settings.ground_height
        )
    elif "armed" in ds:
        airborne = ds["armed"].values == 1
    elif climb is not None:
        airborne = np.isfinite(climb)
    else:
        airborne = np.ones(n, dtype=bool)
    if "armed" in ds and (ds["armed"].values >= 0).any():
        airborne &= ds["armed"].values != 0
    return airborne


def segment_flight(ds: xr.Dataset, settings: SegmentSettings | None = None) -> pd.DataFrame:
    """Find the segments of a flight in a UAS state dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        UAS state on a uniform grid (``height``, ``velocity_down``, optionally
        ``armed``, ``flight_mode``, ``commanded_*``, ``stick_*``,
        ``velocity_north``/``velocity_east``).
    settings : SegmentSettings, optional

    Returns
    -------
    pandas.DataFrame
        One row per segment: ``kind`` (``takeoff``, ``landing``, ``hover``,
        ``climb``, ``descent``, ``translation``, ``excitation_<axis>``,
        ``mode``), ``start``, ``end`` (UTC), ``mean_ascent_rate`` and
        ``ascent_rate_std`` [m/s, positive up], ``mean_height`` [m],
        ``flight_mode``; sorted by start time.
    """
    settings = settings or SegmentSettings()
    empty = pd.DataFrame({k: pd.Series([], dtype=v) for k, v in _COLUMNS.items()})
    t = ds["time"].values
    if t.size < 3:
        return empty
    dt = float(np.median(np.diff(t)).astype("timedelta64[ns]").astype(np.int64)) * 1e-9
    raw_climb = _climb_rate(ds, dt)
    height = ds["height"].values.astype(float) if "height" in ds else None
    modes = _mode_names(ds)
    rows: list[dict[str, object]] = []
    if modes is not None:
        for a, b, name in _runs(modes):
            rows.append(_row(ds, a, b, "mode", raw_climb, height, modes) | {"flight_mode": name})
    if raw_climb is None:
        return pd.DataFrame(rows, columns=list(_COLUMNS)) if rows else empty
    climb = _smooth(raw_climb, int(round(settings.smooth_s / dt)))
    airborne = airborne_mask(ds, settings, climb=climb)
    hspeed = None
    if "velocity_north" in ds and "velocity_east" in ds:
        hspeed = _smooth(
            np.hypot(ds["velocity_north"].values, ds["velocity_east"].values),
            int(round(settings.smooth_s / dt)),
        )
    for a, b, on in _runs(airborne):
        if not on:
            continue
        rows.extend(_flight_rows(ds, a, b, climb, raw_climb, height, hspeed, modes, settings, dt))
    n_win = max(3, int(round(settings.excitation_window_s / dt)))
    rows.extend(_excitations(ds, airborne, n_win, settings, raw_climb, height, modes, dt))
    if not rows:
        return empty
    df = pd.DataFrame(rows, columns=list(_COLUMNS))
    return df.sort_values(["start", "kind"], kind="stable").reset_index(drop=True)


def _flight_rows(ds, a, b, climb, raw_climb, height, hspeed, modes, settings, dt):
    rows = []
    h = height[a:b] if height is not None else None
    start, stop = a, b
    if h is not None and np.isfinite(h).any():
        above = np.flatnonzero(np.nan_to_num(h, nan=-np.inf) >= settings.takeoff_height)
        if above.size:
            # A run that starts (ends) already above take-off height is a log that starts
            # (ends) in the air, or a gap in the height: no take-off (landing) in it.
            if above[0] > 0:
                t_end = a + int(above[0])
                rows.append(_row(ds, a, t_end + 1, "takeoff", raw_climb, height, modes))
                start = t_end + 1
            l_start = a + int(above[-1])
            if l_start < b - 1:
                rows.append(_row(ds, l_start, b, "landing", raw_climb, height, modes))
                stop = l_start
    if stop - start < 2:
        return rows
    c = climb[start:stop]
    labels = np.where(
        c >= settings.hover_band, "climb", np.where(c <= -settings.hover_band, "descent", "hover")
    ).astype(object)
    labels[~np.isfinite(c)] = "unknown"
    if hspeed is not None:
        fast = (labels == "hover") & (np.nan_to_num(hspeed[start:stop]) > settings.max_hover_speed)
        labels[fast] = "translation"
    min_len = {
        "hover": int(round(settings.min_hover_s / dt)),
        "translation": int(round(settings.min_hover_s / dt)),
        "climb": int(round(settings.min_climb_s / dt)),
        "descent": int(round(settings.min_climb_s / dt)),
        "unknown": int(round(settings.min_climb_s / dt)),
    }
    labels = _merge_short(labels, min_len)
    labels = _trim_climb_edges(labels, c)
    for ra, rb, lab in _runs(labels):
        if lab != "unknown":
            rows.append(_row(ds, start + ra, start + rb, str(lab), raw_climb, height, modes))
    return rows


_LEVEL = ("hover", "translation")


def _trim_climb_edges(labels: np.ndarray, climb: np.ndarray) -> np.ndarray:
    """Give the ramps at the ends of each climb/descent to the neighbouring segments.

    The centred smoothing spreads each change of climb rate over the window, and the
    hover band is much narrower than a climb rate, so a climb run starts and ends with
    the ramps to and from hover. A climb's edge is put where the smoothed rate passes half
    the run's median rate; the samples outside go to the neighbouring level run (a climb
    next to a descent keeps its edge).
    """
    labels = labels.copy()
    runs = _runs(labels)
    for i, (a, b, lab) in enumerate(runs):
        if lab not in ("climb", "descent"):
            continue
        seg = climb[a:b]
        ok = np.isfinite(seg)
        if not ok.any():
            continue
        half = 0.5 * abs(float(np.median(seg[ok])))
        core = np.flatnonzero(np.nan_to_num(np.abs(seg)) >= half)
        if core.size == 0:
            continue
        lo, hi = a + int(core[0]), a + int(core[-1]) + 1
        if i > 0 and runs[i - 1][2] in _LEVEL:
            labels[a:lo] = runs[i - 1][2]
        if i + 1 < len(runs) and runs[i + 1][2] in _LEVEL:
            labels[hi:b] = runs[i + 1][2]
    return labels


def segments_to_dataset(df: pd.DataFrame) -> xr.Dataset:
    """The segment table as dataset variables on the ``segment`` dimension.

    Parameters
    ----------
    df : pandas.DataFrame
        From :func:`segment_flight`.

    Returns
    -------
    xarray.Dataset
        ``segment_kind``, ``segment_start``, ``segment_end``,
        ``segment_mean_ascent_rate``, ``segment_ascent_rate_std``,
        ``segment_mean_height``, ``segment_flight_mode``.
    """
    data = {}
    for col in _COLUMNS:
        values = df[col].to_numpy()
        if _COLUMNS[col] is object:
            values = values.astype(str)
        elif _COLUMNS[col] == "datetime64[ns]":
            values = values.astype("datetime64[ns]")
        else:
            values = values.astype("float64")
        name = f"segment_{col}"
        data[name] = xr.Variable("segment", values, attrs=contract.cf_attrs(name))
    return xr.Dataset(data)


def segments_on_time(ds: xr.Dataset) -> xr.Dataset:
    """The segment table of a UAS state dataset as variables on ``time``.

    Each ``segment_*`` variable gets, at every sample, the value of the segment that holds
    the sample (NaN, NaT or an empty string outside every segment), and ``segment_number``
    says which row of the table that is (-1: none). Nothing is lost (every segment holds at
    least one grid sample), and datasets of several flights then concatenate along ``time``
    alone (``xr.open_mfdataset``), which a ``segment`` dimension of a different size in
    every file prevents.

    Parameters
    ----------
    ds : xarray.Dataset
        UAS state with the ``segment`` table (:func:`segments_to_dataset`).

    Returns
    -------
    xarray.Dataset
        A new dataset without the ``segment`` dimension (``ds`` itself when it has none).
    """
    if "segment" not in ds.dims:
        return ds
    t = ds["time"].values
    number = np.full(t.size, -1, dtype=np.int32)
    starts = ds["segment_start"].values
    ends = ds["segment_end"].values
    for i, (start, end) in enumerate(zip(starts, ends, strict=True)):
        number[(t >= start) & (t <= end)] = i
    inside = number >= 0
    out = ds.drop_dims("segment")
    for name, var in ds.data_vars.items():
        if var.dims != ("segment",):
            continue
        values = var.values
        if values.dtype.kind in "US":
            held = np.full(t.size, "", dtype=values.dtype)
        elif values.dtype.kind == "M":
            held = np.full(t.size, np.datetime64("NaT"), dtype=values.dtype)
        else:
            held = np.full(t.size, np.nan)
        held[inside] = values[number[inside]]
        out[name] = xr.Variable("time", held, attrs=dict(var.attrs))
    out["segment_number"] = xr.Variable("time", number, attrs=contract.cf_attrs("segment_number"))
    return out
