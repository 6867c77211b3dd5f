"""Calibrating an aircraft from many flights, each on its own clock and reference: the
segments (hover, climbs, descents), the pooled fit, the per-vertical-speed-bin fits,
leave-one-flight-out validation and the check flights' metrics.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr

from windval import contract
from windval.clock import utc_days
from windval.config.aircraft import Aircraft, Quantity, TiltCalibration
from windval.errors import ConfigError, WindvalError
from windval.state.segments import segment_flight
from windval.uas.calibration.align import (
    aligned_tilt_and_reference,
    median_step,
    reference_on_uas_time,
)
from windval.uas.calibration.gains import set_model_gains
from windval.uas.calibration.single import DEFAULT_LEVEL_SIGMA_DEG, calibrate, climb_rate_of
from windval.uas.calibration.stats import MIN_SCATTER_WINDOWS, interval_sigma, window_scatter
from windval.uas.calibration.tilt import Curve, TiltFit, tilt_fit_of, tilt_speed
from windval.uas.drag import steady_wind
from windval.uas.result import trimmed_attitude
from windval.uas.uncertainty import average_uncertainty
from windval.uas.wind import estimate_wind

__all__ = [
    "CLIMB_BINS",
    "MIN_BIN_WINDOWS",
    "MIN_LEVEL_FLIGHTS",
    "MIN_LEVEL_SIGMA_DEG",
    "Flight",
    "calibrate_flights",
]

#: Vertical-speed bins of the per-kind fits [m/s, up]: hover is |climb| < 0.5.
CLIMB_BINS = (-4.0, -3.0, -2.0, -1.0, -0.5, 0.5, 1.0, 2.0, 3.0, 4.0)
#: Fewest windows a vertical-speed bin needs for a fit of its own.
MIN_BIN_WINDOWS = 12
#: Fewest calibration flights with windows from which the level scatter is measured.
MIN_LEVEL_FLIGHTS = 5
#: Floor of a day-to-day level error measured over several days [deg] (a few days measure
#: it poorly); the flight-to-flight level of one day's flights has none.
MIN_LEVEL_SIGMA_DEG = 0.05
_USED_KINDS = ("hover", "climb", "descent")


@dataclass
class Flight:
    """One flight of a multi-flight calibration: its state, reference and name.

    ``estimate_state`` is the state as the aircraft's estimates will read it (e.g. at the
    log's own rate where ``state`` is on a 1-s grid), or a function of no arguments that
    reads it (so that a many-flight calibration holds one such state at a time):
    DRBWindPro's error scale is measured on it (default: ``state``).
    """

    name: str
    state: xr.Dataset
    reference: xr.Dataset
    estimate_state: xr.Dataset | Callable[[], xr.Dataset] | None = None


def _segment_kinds(state: xr.Dataset) -> tuple[np.ndarray, str | None]:
    """Per sample: ``hover``, ``climb``, ``descent`` or ``""`` (not used: take-off,
    landing, translation, excitation, on the ground), from
    :func:`windval.state.segments.segment_flight`; a log without a height or a vertical
    velocity is all ``hover`` (said in the note)."""
    t = state["time"].values
    has_vertical = any(
        v in state and np.isfinite(state[v].values).sum() > 2 for v in ("height", "velocity_down")
    )
    if not has_vertical:
        return np.full(t.size, "hover", dtype=object), (
            "no height or vertical velocity: every sample taken as hover (the segments "
            "could not be told apart)"
        )
    kinds = np.full(t.size, "", dtype=object)
    for row in segment_flight(state).itertuples():
        if row.kind in _USED_KINDS:
            kinds[(t >= row.start) & (t <= row.end)] = row.kind
    return kinds, None


def _window_table(flight: Flight, average_s: float) -> pd.DataFrame:
    """Window means of one flight, on its own clock: tilt, attitude, heading vector,
    climb rate, reference speed and wind components, ground velocity, segment kind."""
    ts, tr, ref_speed, tilt = aligned_tilt_and_reference(flight.state, flight.reference)
    st = flight.state
    kinds, note = _segment_kinds(st)
    roll = np.radians(st["platform_roll"].values.astype(float))
    pitch = np.radians(st["platform_pitch"].values.astype(float))
    nan = np.full(ts.size, np.nan)
    yaw = np.radians(st["platform_yaw"].values.astype(float)) if "platform_yaw" in st else nan
    climb = climb_rate_of(st, ts)
    climb = nan if climb is None else climb
    if "wind_from_direction" in flight.reference:
        d = np.radians(
            reference_on_uas_time(
                ts, tr, flight.reference["wind_from_direction"].values, degrees=True
            )
        )
    else:
        d = nan
    rn, re_ = -ref_speed * np.cos(d), -ref_speed * np.sin(d)
    vn = st["velocity_north"].values.astype(float) if "velocity_north" in st else nan
    ve = st["velocity_east"].values.astype(float) if "velocity_east" in st else nan
    vd = st["velocity_down"].values.astype(float) if "velocity_down" in st else nan
    idx = np.floor(ts / average_s).astype(np.int64)
    df = pd.DataFrame(
        {
            "w": idx,
            "tilt": tilt,
            "roll": roll,
            "pitch": pitch,
            "cos_yaw": np.cos(yaw),
            "sin_yaw": np.sin(yaw),
            "climb": climb,
            "speed_ref": ref_speed,
            "wn_ref": rn,
            "we_ref": re_,
            "vn": vn,
            "ve": ve,
            "vd": vd,
            "used": kinds != "",
            "kind": kinds,
            "time": st["time"].values,
            "ts": ts,
        }
    )
    df = df[df["used"] & np.isfinite(df["tilt"]) & np.isfinite(df["speed_ref"])]
    num = df.drop(columns=["kind", "time", "used"]).groupby("w")
    out = num.mean()
    out["count"] = num.size()
    out["kind"] = df.groupby("w")["kind"].agg(lambda k: k.value_counts().index[0])
    out["time"] = df.groupby("w")["time"].min()
    out = out[out["count"] >= max(2, 0.5 * average_s / max(median_step(ts), 1e-9))]
    out["flight"] = flight.name
    out.attrs["note"] = note
    return out.reset_index(drop=True)


def _tilt_windows(fit: TiltFit, w: pd.DataFrame) -> pd.DataFrame:
    """The tilt method on window means: speed, and the direction from the mean lean and
    heading (NaN without a heading)."""
    speed = np.maximum(tilt_speed(fit, w["tilt"].to_numpy()), 0.0)
    az = np.arctan2(np.sin(w["roll"]), -np.cos(w["roll"]) * np.sin(w["pitch"]))
    frm = np.arctan2(w["sin_yaw"], w["cos_yaw"]) + az
    return pd.DataFrame(
        {"speed": speed, "wn": -speed * np.cos(frm), "we": -speed * np.sin(frm)}, index=w.index
    )


def _model_windows(aircraft: Aircraft, w: pd.DataFrame) -> pd.DataFrame | None:
    """The steady inversion on window means (needs heading and ground velocity)."""
    need = w[["cos_yaw", "sin_yaw", "vn", "ve"]].to_numpy()
    if not np.isfinite(need).all(axis=1).any():
        return None
    roll, pitch = trimmed_attitude(aircraft, w["roll"].to_numpy(), w["pitch"].to_numpy())
    rates = np.array(sorted(aircraft.ascent_rates))
    climb = np.nan_to_num(w["climb"].to_numpy())
    idx = np.argmin(np.abs(climb[:, None] - rates[None, :]), axis=1)
    c, s = w["cos_yaw"].to_numpy(), w["sin_yaw"].to_numpy()
    vn, ve = w["vn"].to_numpy(), w["ve"].to_numpy()
    wx, wy, _ = steady_wind(aircraft, rates, idx, pitch, roll, c * vn + s * ve, -s * vn + c * ve)
    wn, we = c * wx - s * wy, s * wx + c * wy
    return pd.DataFrame({"speed": np.hypot(wn, we), "wn": wn, "we": we}, index=w.index)


def _metrics(est: pd.DataFrame, w: pd.DataFrame) -> dict[str, float | int]:
    """``n``, ``speed_rmse``, ``speed_mbe`` (estimate − reference), ``r`` and
    ``direction_rmse`` [deg] (wrapped differences; NaN where either has no direction)."""
    e = est["speed"].to_numpy()
    ref = w["speed_ref"].to_numpy()
    ok = np.isfinite(e) & np.isfinite(ref)
    err = e[ok] - ref[ok]
    d_est = np.degrees(np.arctan2(-est["we"], -est["wn"]))
    d_ref = np.degrees(np.arctan2(-w["we_ref"], -w["wn_ref"]))
    dd = ((d_est - d_ref + 180.0) % 360.0 - 180.0).to_numpy()
    dd = dd[np.isfinite(dd) & ok & (ref > 1.0)]  # a direction below 1 m/s is no direction
    r = float(np.corrcoef(e[ok], ref[ok])[0, 1]) if ok.sum() > 2 else float("nan")
    return {
        "n": int(ok.sum()),
        "speed_rmse": float(np.sqrt(np.mean(err**2))) if err.size else float("nan"),
        "speed_mbe": float(np.mean(err)) if err.size else float("nan"),
        "r": r,
        "direction_rmse": float(np.sqrt(np.mean(dd**2))) if dd.size else float("nan"),
    }


def _method_metrics(
    fit: TiltFit, aircraft: Aircraft | None, w: pd.DataFrame
) -> dict[str, dict[str, dict[str, float | int]]]:
    """Per method (``tilt``; ``steady`` where heading and velocity are logged) and per
    segment kind (and ``all``), the window metrics against the reference."""
    ests = {"tilt": _tilt_windows(fit, w)}
    if aircraft is not None:
        m = _model_windows(aircraft, w)
        if m is not None:
            ests["steady"] = m
    return _metrics_by_kind(ests, w)


def _metrics_by_kind(
    ests: dict[str, pd.DataFrame], w: pd.DataFrame
) -> dict[str, dict[str, dict[str, float | int]]]:
    """Per method, the window metrics over all windows and per segment kind."""
    out: dict[str, dict[str, dict[str, float | int]]] = {}
    for method, est in ests.items():
        out[method] = {"all": _metrics(est, w)}
        for kind in _USED_KINDS:
            sel = (w["kind"] == kind).to_numpy()
            if sel.any():
                out[method][kind] = _metrics(est[sel], w[sel])
    return out


def calibrate_flights(
    flights: Sequence[Flight],
    aircraft: Aircraft,
    *,
    checks: Sequence[Flight] = (),
    curve: Curve = "linear",
    average_s: float = 10.0,
    name: str | None = None,
    force: bool = False,
    level_sigma_deg: float | None = None,
) -> tuple[Aircraft, dict[str, object]]:
    """Calibrate an aircraft from many flights, each on its own clock and reference.

    Every flight is segmented (:func:`windval.state.segments.segment_flight`): its
    hover, climb and descent segments are used, take-off, landing, translations and
    excitations are not.  Window means of all flights are fitted together (one truth
    per aircraft, :func:`calibrate` on the pooled windows), each vertical-speed bin of
    :data:`CLIMB_BINS` with at least :data:`MIN_BIN_WINDOWS` windows also alone (reported,
    so that a climb that leans differently shows), and the calibration is validated
    leaving one flight out: fitted on the others, checked on it.

    Parameters
    ----------
    flights : sequence of Flight
        The calibration flights (state and reference of each).
    aircraft : Aircraft
        Base descriptor.
    checks : sequence of Flight
        Other flights: the same metrics with the calibration of all ``flights``.
    curve, average_s, name, force
        As for :func:`calibrate`.
    level_sigma_deg : float, optional
        The day-to-day level error [deg] of the tilt method's systematic standard error,
        given (nothing is then measured).  Default: when at least
        :data:`MIN_LEVEL_FLIGHTS` flights have windows, the scatter of their mean
        leave-one-flight-out tilt errors beyond their random part, as a level offset, is
        the flight-to-flight level error (``tilt_calibration.flight_level_sigma``: it
        applies to a flight on one of the calibration's days, ``dates``).  Flights of one
        day cannot see the day-to-day level error: it stays
        :data:`DEFAULT_LEVEL_SIGMA_DEG` (assumed) for a flight on another day.  Flights on
        several days hold it: it is then the measured scatter, at least
        :data:`MIN_LEVEL_SIGMA_DEG`.

    Returns
    -------
    aircraft : Aircraft
    report : dict
        As :func:`calibrate`'s, with ``flights`` (windows per flight and kind),
        ``bins`` (per vertical-speed bin: windows, ``a``, ``b`` and their SEs, or why
        not fitted), ``leave_one_flight_out`` and ``check`` (per method and segment
        kind: ``n``, ``speed_rmse``, ``speed_mbe``, ``r``, ``direction_rmse``), and
        ``notes``.
    """
    if not flights:
        raise ConfigError("calibration needs at least one flight")
    tables = []
    notes = []
    for f in flights:
        w = _window_table(f, average_s)
        if w.attrs.get("note"):
            notes.append(f"{f.name}: {w.attrs['note']}")
        if w.empty:
            notes.append(f"{f.name}: no hover, climb or descent window with a reference")
        tables.append(w)
    allw = pd.concat(tables, ignore_index=True)
    allw.attrs["average_s"] = average_s
    lofo: dict[str, object] = {}
    held: list = []
    if len(flights) > 1:
        for f, t in zip(flights, tables, strict=True):
            rest = allw[allw["flight"] != f.name]
            rest.attrs["average_s"] = average_s
            if t.empty or len(rest) < 5:
                continue
            fold = tilt_fit_of(rest, curve)
            ac_fold = _fold_aircraft(aircraft, fold, rest)
            est = _tilt_windows(fold, t)
            m = _model_windows(ac_fold, t)
            held.append((t, est, m))
        lofo = _pooled_metrics(held)
    days = sorted({d for f in flights for d in utc_days(f.state["time"].values)})
    measured = None if level_sigma_deg is not None else _level_scatter(held, allw)
    level, flight_level, level_note = _levels(measured, days, level_sigma_deg)
    # the pooled fit: the descriptor through calibrate() on the concatenated flights
    state, ref = _concatenated(flights, tables, average_s)
    new, report = calibrate(
        state, ref, aircraft, curve=curve, average_s=average_s, name=name, force=force,
        level_sigma_deg=level, dates=days,
    )  # fmt: skip
    if level_note:
        new, report = _measured_level(new, report, flight_level, len(days) > 1, level_note)
        notes.append(f"level error: {level_note}")
    new, report, skipped = _estimate_errors(new, report, flights, average_s)
    notes.extend(skipped)
    report["leave_one_flight_out"] = lofo
    report["notes"] = notes
    report["flights"] = {
        f.name: {k: int((t["kind"] == k).sum()) for k in _USED_KINDS}
        for f, t in zip(flights, tables, strict=True)
    }
    bins = []
    climb = allw["climb"].fillna(0.0).to_numpy()
    for lo, hi in itertools.pairwise(CLIMB_BINS):
        sel = (climb >= lo) & (climb < hi)
        row: dict[str, object] = {"climb_min": lo, "climb_max": hi, "n": int(sel.sum())}
        if sel.sum() >= MIN_BIN_WINDOWS:
            sub = allw[sel]
            sub.attrs["average_s"] = average_s
            b = tilt_fit_of(sub, curve)
            row.update(a=b.a, a_se=b.a_se, b=b.b, b_se=b.b_se, rmse=b.rmse, weakness=b.weakness())
        else:
            row["skipped"] = f"fewer than {MIN_BIN_WINDOWS} windows"
        bins.append(row)
    report["bins"] = bins
    report["leave_one_flight_out"] = lofo
    check: dict[str, object] = {}
    if checks:
        fit = report["linear"] if curve == "linear" else report["tilt"]
        cw = pd.concat([_window_table(c, average_s) for c in checks], ignore_index=True)
        check = _method_metrics(fit, new, cw)
    report["check"] = check
    return new, report


def _fold_aircraft(aircraft: Aircraft, fold: TiltFit, w: pd.DataFrame) -> Aircraft:
    """The descriptor a fold's tilt fit gives: isotropic models that follow its curve."""
    lin = fold
    if fold.curve != "linear":
        w2 = w.copy()
        w2.attrs["average_s"] = w.attrs.get("average_s")
        lin = tilt_fit_of(w2, "linear")
    new = set_model_gains(aircraft, lin.a, -lin.a, k_x_se=None, k_y_se=None, note="fold")
    units = "m/s" if fold.curve == "sqrt_tan" else "m/s/rad"
    tc = TiltCalibration(
        curve=fold.curve, a=Quantity(value=fold.a, units=units),
        b=Quantity(value=fold.b, units="m/s"), models_follow=True,
    )  # fmt: skip
    return new.model_copy(update={"tilt_calibration": tc})


def _pooled_metrics(held: list) -> dict[str, dict[str, dict[str, float | int]]]:
    """Metrics over all held-out flights together, per method and kind."""
    w = pd.concat([h[0] for h in held], ignore_index=True)
    ests = {"tilt": pd.concat([h[1] for h in held], ignore_index=True)}
    if all(h[2] is not None for h in held):
        ests["steady"] = pd.concat([h[2] for h in held], ignore_index=True)
    return _metrics_by_kind(ests, w)


def _concatenated(
    flights: Sequence[Flight], tables: Sequence[pd.DataFrame], average_s: float
) -> tuple[xr.Dataset, xr.Dataset]:
    """The flights' used samples one after another on a common pseudo-clock, each flight
    starting on a window boundary after a gap of two windows (no window spans two
    flights), with their references shifted alike: what :func:`calibrate` fits."""
    states, refs = [], []
    t0 = np.datetime64("2000-01-01T00:00:00", "ns")
    for f in flights:
        st = f.state
        kinds, _ = _segment_kinds(st)
        keep = {v: st[v] for v in st.data_vars if st[v].dims == ("time",)}
        part = xr.Dataset(keep, coords={"time": st["time"].values})
        for v in ("platform_roll", "platform_pitch"):
            part[v] = part[v].where(kinds != "")
        shift = t0 - st["time"].values[0]
        part = part.assign_coords(time=st["time"].values + shift)
        r = f.reference
        rt = r["time"].values
        inside = (rt >= st["time"].values[0] - np.timedelta64(60, "s")) & (
            rt <= st["time"].values[-1] + np.timedelta64(60, "s")
        )
        rkeep = {v: r[v] for v in ("wind_speed", "wind_from_direction") if v in r}
        rpart = xr.Dataset(rkeep, coords={"time": rt}).isel(time=np.flatnonzero(inside))
        rpart = rpart.assign_coords(time=rpart["time"].values + shift)
        states.append(part)
        refs.append(rpart)
        span = float((part["time"].values[-1] - t0) / np.timedelta64(1, "s"))
        nxt = (np.ceil(span / average_s) + 2) * average_s
        t0 = t0 + np.timedelta64(int(nxt * 1e9), "ns")
    kw = {"data_vars": "all", "coords": "minimal", "compat": "override", "join": "outer"}
    state = xr.concat(states, dim="time", **kw)
    ref = xr.concat(refs, dim="time", **kw)
    state.attrs["raw_files"] = ", ".join(f.name for f in flights)
    ref.attrs["raw_files"] = "the flights' references"
    return state, ref


def _level_scatter(held: list, windows: pd.DataFrame) -> tuple[float, str] | None:
    """The flight-to-flight level error [deg] the held-out flights measure, and its note:
    the between-flight variance of their mean tilt errors minus their random part (window
    variance over window count), as an angle through the pooled linear slope of
    ``windows``.  None with fewer than :data:`MIN_LEVEL_FLIGHTS` flights."""
    means, random_var = [], []
    for t, est, _ in held:
        err = (est["speed"] - t["speed_ref"]).to_numpy()
        err = err[np.isfinite(err)]
        if err.size < 2:
            continue
        means.append(err.mean())
        random_var.append(err.var(ddof=1) / err.size)
    if len(means) < MIN_LEVEL_FLIGHTS:
        return None
    between = float(np.var(means, ddof=1) - np.mean(random_var))
    a = tilt_fit_of(windows, "linear").a
    sigma = float(np.degrees(np.sqrt(max(between, 0.0)) / a)) if a > 0 else np.nan
    if not np.isfinite(sigma):
        return None
    return sigma, (
        f"{sigma:.3g} deg (one sigma), measured: the scatter of {len(means)} flights' mean "
        f"leave-one-flight-out tilt errors beyond their random part, through the slope "
        f"{a:.4g} m/s/rad"
    )


def _levels(
    measured: tuple[float, str] | None, days: Sequence, level_sigma_deg: float | None
) -> tuple[float, float | None, str | None]:
    """The day-to-day level error [deg], the flight-to-flight one (None: not measured) and
    a note on both.

    Given ``level_sigma_deg``, it is the day-to-day level and nothing is measured.  Flights
    of one day measure the flight-to-flight level (no floor: it is the scatter these very
    flights show); the day-to-day level is then assumed (:data:`DEFAULT_LEVEL_SIGMA_DEG`).
    Flights on several days measure both at once, the day-to-day one at least
    :data:`MIN_LEVEL_SIGMA_DEG` (a few days measure it poorly)."""
    if level_sigma_deg is not None:
        return float(level_sigma_deg), None, None
    if measured is None:
        return DEFAULT_LEVEL_SIGMA_DEG, None, None
    sigma, note = measured
    if len(days) > 1:
        level = max(sigma, MIN_LEVEL_SIGMA_DEG)
        return (
            level,
            sigma,
            (
                f"{note}, over {len(days)} days: it holds the day-to-day level error too "
                f"(as such at least {MIN_LEVEL_SIGMA_DEG:g} deg: {level:.3g} deg)"
            ),
        )
    return (
        DEFAULT_LEVEL_SIGMA_DEG,
        sigma,
        (
            f"{note}, on one day: a flight on that day gets it; one on another day gets the "
            f"assumed day-to-day level error ({DEFAULT_LEVEL_SIGMA_DEG:g} deg), which one day's "
            "flights cannot measure"
        ),
    )


def _estimate_errors(
    aircraft: Aircraft, report: dict[str, object], flights: Sequence[Flight], average_s: float
) -> tuple[Aircraft, dict[str, object], list[str]]:
    """The random errors of the estimates, measured on the calibration flights as a user
    estimates them (``windval estimate`` on every airborne ``average_s`` window of each
    flight, the state as it reads it: each read once): the tilt method's window scatter
    (:func:`_tilt_scatter`) and, when the models follow the curve, DRBWindPro's error
    scale (:func:`_filter_scale`).  A flight a method cannot run on is left out of it
    with a note (the third value returned)."""
    tc = aircraft.tilt_calibration
    bare = aircraft.model_copy(
        update={"tilt_calibration": tc.model_copy(update={"residual_sigma": None})}
    )
    tilt: tuple[list, list, list] = ([], [], [])
    drb: tuple[list, list] = ([], [])
    skipped = []
    for f in flights:
        try:
            state = f.estimate_state() if callable(f.estimate_state) else f.estimate_state
            state = f.state if state is None else state
            ts, _, ref_speed, _ = aligned_tilt_and_reference(state, f.reference)
        except WindvalError as exc:
            skipped.append(f"{f.name}: not in the estimates' random errors ({exc.message})")
            continue
        try:
            est = estimate_wind(state, aircraft, "tilt")
            n_win = int(np.floor(ts[-1] / average_s)) + 1 if ts.size else 0
            win, keep = _airborne_windows(est, ts, ref_speed, average_s, n_win)
            full = np.bincount(win[(win >= 0) & (win < n_win)], minlength=n_win)
            speed = est["wind_speed"].values
            est_mean = _window_means(win, keep, speed, n_win, full)
            tilt[0].append(est_mean - _window_means(win, keep, ref_speed, n_win, full))
            tilt[1].append(est_mean)
            tilt[2].append(_window_means(win, keep, speed**2, n_win, full))
        except WindvalError as exc:
            skipped.append(f"{f.name}: not in the tilt method's window scatter ({exc.message})")
        if not tc.models_follow:
            continue
        try:
            est = estimate_wind(state, bare, "drbwindpro")
            avg = average_uncertainty(est, average_s, exclude=("not_airborne",))
        except WindvalError as exc:
            skipped.append(f"{f.name}: not in DRBWindPro's error scale ({exc.message})")
            continue
        n_win = avg.sizes["time"]
        win, keep = _airborne_windows(est, ts, ref_speed, average_s, n_win)
        ref_mean = _window_means(win, keep, ref_speed, n_win, avg["n_samples"].values)
        drb[0].append(avg["wind_speed"].values - ref_mean)
        drb[1].append(avg["wind_speed_random_error"].values)
    aircraft, report = _tilt_scatter(aircraft, report, *map(_joined, tilt), average_s)
    if tc.models_follow:
        aircraft, report = _filter_scale(aircraft, report, *map(_joined, drb))
    return aircraft, report, skipped


def _joined(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def _airborne_windows(
    est: xr.Dataset, ts: np.ndarray, ref_speed: np.ndarray, average_s: float, n_win: int
) -> tuple[np.ndarray, np.ndarray]:
    """Each sample's window (from the first sample, ``average_s`` long) and whether it
    counts: airborne, with an estimate and a reference, in one of the ``n_win`` windows."""
    keep = np.isfinite(est["wind_speed"].values) & np.isfinite(ref_speed)
    keep &= ~contract.qc_mask(est, "wind_speed", ["not_airborne"]).values.astype(bool)
    win = np.floor(ts / average_s).astype(np.int64)
    keep &= (win >= 0) & (win < n_win)
    return win, keep


def _window_means(
    win: np.ndarray, keep: np.ndarray, values: np.ndarray, n_win: int, full: np.ndarray
) -> np.ndarray:
    """Means of ``values`` per window over the kept samples; NaN where fewer than half of
    ``full`` (each window's sample count) are kept."""
    count = np.bincount(win[keep], minlength=n_win)
    total = np.bincount(win[keep], weights=values[keep], minlength=n_win)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count >= 0.5 * full, total / count, np.nan)


def _filter_scale(
    aircraft: Aircraft, report: dict[str, object], e: np.ndarray, sig: np.ndarray
) -> tuple[Aircraft, dict[str, object]]:
    """DRBWindPro's window errors ``e`` on the calibration flights in units of its filter's
    own window random error ``sig``: ``tilt_calibration.filter_error_scale``, the
    half-width about zero holding 68.27 % of ``e / σ_filter``
    (:func:`~windval.uas.calibration.stats.interval_sigma`) over every airborne window of
    the flights (as a user estimates a whole flight; at least
    :data:`~windval.uas.calibration.stats.MIN_SCATTER_WINDOWS`).  The filter's random error
    comes from the base's observer tuning and noise, which no calibration measured; this
    measures how far it is off.  Without enough windows nothing is written."""
    tc = aircraft.tilt_calibration
    ok = np.isfinite(e) & np.isfinite(sig) & (sig > 0)
    if ok.sum() < MIN_SCATTER_WINDOWS:
        report["filter_error_scale"] = None
        return aircraft, report
    scale = interval_sigma(e[ok] / sig[ok])
    note = (
        f"DRBWindPro's random error scaled by {scale:.3g}: the half-width holding 68 % of "
        f"its {int(ok.sum())} airborne window errors on the calibration flights in units of "
        "its filter's own random error (the base's observer tuning and noise)"
    )
    assumed = [
        f"{a} (their random error's size is measured: filter_error_scale)"
        if a.startswith("the observer tuning")
        else a
        for a in tc.assumed
    ]
    tc = tc.model_copy(
        update={
            "filter_error_scale": scale,
            "calibrated": [*tc.calibrated, note],
            "assumed": assumed,
        }
    )
    report["filter_error_scale"] = scale
    report["calibrated"], report["assumed"] = tc.calibrated, tc.assumed
    return aircraft.model_copy(update={"tilt_calibration": tc}), report


def _tilt_scatter(
    aircraft: Aircraft,
    report: dict[str, object],
    e: np.ndarray,
    u: np.ndarray,
    u2: np.ndarray,
    average_s: float,
) -> tuple[Aircraft, dict[str, object]]:
    """The tilt method's random error as its estimates show it, from its window errors
    ``e`` over every airborne window of the calibration flights (``u``: each window's mean
    speed, ``u2``: its mean squared sample speed), written as ``residual_sigma``,
    ``residual_floor`` and ``residual_relative``.

    :func:`~windval.uas.calibration.stats.window_scatter`: ``residual_sigma`` the
    half-width holding 68.27 % of the errors, and its growth with the wind scaled so that
    ±1 SE holds 68.27 % of them, each at its own window's SE as a block mean gives it (the
    root mean square of its samples' SEs).  The fit's own windows are those of
    the hover, climb and descent segments, some cut short by a segment's end, whose
    scatter is not that of the windows a user averages (on the held-out airframe up to 1.5
    times theirs).  Without :data:`~windval.uas.calibration.stats.MIN_SCATTER_WINDOWS`
    windows the fit's stays."""
    ok = np.isfinite(e) & np.isfinite(u) & np.isfinite(u2)
    if ok.sum() < MIN_SCATTER_WINDOWS:
        return aircraft, report
    e, u, u2 = e[ok], u[ok], u2[ok]
    tc = aircraft.tilt_calibration
    sigma, floor, rel = window_scatter(e, u, u2)
    if not sigma > 0:  # errors all zero: no scatter measured, the fit's stays
        return aircraft, report
    floor, rel = (floor, rel) if np.isfinite(floor) else (None, None)
    note = (
        f"the tilt method's random error: the half-width holding 68 % of its {e.size} "
        f"airborne {average_s:g}-s window errors on the calibration flights, {sigma:.3g} m/s"
        + (f", growing with the wind as sqrt({floor:.3g}² + ({rel:.3g} U)²)" if floor else "")
        + f" (the fit's own segment windows: {tc.residual_sigma.value:.3g} m/s)"
    )
    tc = tc.model_copy(
        update={
            "residual_sigma": Quantity(value=sigma, units="m/s", note=note),
            "residual_floor": None if floor is None else Quantity(value=floor, units="m/s"),
            "residual_relative": rel,
            "calibrated": [*tc.calibrated, note],
        }
    )
    report["calibrated"] = tc.calibrated
    report["tilt_window_scatter"] = {"n": int(e.size), "sigma": sigma, "floor": floor,
                                     "relative": rel}  # fmt: skip
    return aircraft.model_copy(update={"tilt_calibration": tc}), report


def _measured_level(
    aircraft: Aircraft,
    report: dict[str, object],
    flight_level_deg: float,
    days_measured: bool,
    note: str,
) -> tuple[Aircraft, dict[str, object]]:
    """The descriptor and report with the measured flight-to-flight level error, and the
    day-to-day one listed as measured (``days_measured``: flights on several days) or
    still assumed."""
    tc = aircraft.tilt_calibration
    tc.flight_level_sigma = Quantity(
        value=flight_level_deg, units="deg", note="measured flight-to-flight level scatter"
    )
    calibrated = [*tc.calibrated, f"level error of the tilt method's systematic SE: {note}"]
    if days_measured:
        tc.assumed[:] = [a for a in tc.assumed if "level error" not in a]
        tc.level_sigma = tc.level_sigma.model_copy(
            update={"note": "measured flight-to-flight level scatter over several days"}
        )
    tc.calibrated[:] = calibrated
    report["calibrated"], report["assumed"] = calibrated, tc.assumed
    return aircraft, report
