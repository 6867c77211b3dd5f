"""The UAS state dataset: one flight's motion on a uniform UTC time grid.

:func:`build_state` turns a :class:`~windval.io.logs.streams.UasStreams` (any
log format) into the dataset the estimator and the system identification use:
attitude, body rates, inertial velocity, position and height, commanded lean
angles, RC sticks normalised by the log's own RC parameters, throttle, flight
mode and armed state, the autopilot's EKF wind where it is active, and the
flight's segment table. :func:`native_dataset` gives the native streams instead.

The streams are the readers' output and are only read here: the state's read report is a
copy of the streams' one, so that building a state never writes back into what a reader
returned (and building twice from one read gives the same dataset).
"""

from __future__ import annotations

import copy
import dataclasses
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from windval import contract
from windval.errors import ConfigError, DataError
from windval.io.logs.streams import UasStreams
from windval.state.segments import SegmentSettings, segment_flight, segments_to_dataset

__all__ = [
    "build_state",
    "grid_height",
    "grid_modes",
    "grid_sticks",
    "grid_velocity",
    "long_gaps",
    "interpolate_on_grid",
    "native_dataset",
    "normalise_stick",
    "uniform_grid",
    "vehicle_kind",
    "STATE_OPTIONS",
]

#: Options of the state dataset, accepted by :func:`windval.open_dataset` for every flight log.
STATE_OPTIONS = {
    "raw": "return the native per-message streams instead of the gridded state",
    "rate_hz": "grid rate of the state dataset [Hz] (default 10)",
    "site_ground_offset": "height of the take-off point above the site's ground [m]",
}

# Largest gap bridged by interpolation, as a multiple of the stream's median interval over
# the intervals that start in the GAP_WINDOW_S seconds up to the gap (causal: a sample's
# state depends on nothing later than the next sample, so a live window holding at least
# GAP_WINDOW_S s before a sample builds it as the whole log does).
_GAP_FACTOR = 3.0
_MIN_GAP_S = 0.5
#: Span of the causal window of the gap rule [s] (:func:`long_gaps`).
GAP_WINDOW_S = 10.0
# Largest grid built (about 28 h at 10 Hz): a longer span means broken time stamps.
_MAX_GRID = 1_000_000


def uniform_grid(streams: UasStreams, rate_hz: float) -> np.ndarray:
    att = streams.stream("attitude")
    if att is None:
        raise DataError("the log has no attitude data; a UAS state needs roll, pitch and yaw")
    if not 0.1 <= rate_hz <= 1000.0:
        raise ConfigError(f"rate_hz {rate_hz} is outside 0.1..1000 Hz")
    if not {"roll", "pitch"} <= set(att.columns):
        raise DataError("the log's attitude has no roll and pitch; a UAS state needs both")
    step_us = int(round(1e6 / rate_hz))
    t = att.index.values.astype("datetime64[us]").astype(np.int64)
    start = -(-int(t[0]) // step_us) * step_us  # first grid point at or after the first sample
    n = int((int(t[-1]) - start) // step_us) + 1
    if n < 2:
        raise DataError("the log holds less than two grid intervals of attitude data")
    if n > _MAX_GRID:
        hours = (int(t[-1]) - int(t[0])) / 3.6e9
        raise DataError(
            f"the log's attitude spans {hours:.1f} h, too long for a {rate_hz:g} Hz grid "
            f"(more than {_MAX_GRID} samples); check its time stamps or lower rate_hz"
        )
    return (
        (start + step_us * np.arange(n, dtype=np.int64))
        .astype("datetime64[us]")
        .astype("datetime64[ns]")
    )


def long_gaps(x: np.ndarray) -> np.ndarray:
    """The intervals not bridged by interpolation: the causal gap rule.

    Parameters
    ----------
    x : numpy.ndarray
        Sample times [ns from any origin], float64, non-decreasing, at least two.

    Returns
    -------
    numpy.ndarray
        For each interval ``x[i] .. x[i + 1]`` (``x.size - 1`` booleans): True when it is
        longer than 0.5 s and than three times the median of the intervals that start in
        ``[x[i] - GAP_WINDOW_S, x[i]]`` (this one included).
    """
    dt = np.diff(x)
    out = np.zeros(dt.size, dtype=bool)
    # an interval up to the floor is always bridged: the median is needed only beyond it
    candidates = np.flatnonzero(dt > _MIN_GAP_S * 1e9)
    if candidates.size == 0:
        return out
    starts = x[:-1]
    first = np.searchsorted(starts, starts[candidates] - GAP_WINDOW_S * 1e9, side="left")
    for i, lo in zip(candidates, first, strict=True):
        out[i] = dt[i] > _GAP_FACTOR * float(np.median(dt[lo : i + 1]))
    return out


def interpolate_on_grid(
    grid: np.ndarray, df: pd.DataFrame, column: str, *, angle: bool = False
) -> np.ndarray:
    """Linear interpolation of one column onto the grid; NaN across gaps and outside."""
    s = df[column].astype("float64")
    s = s[np.isfinite(s.values)]
    out = np.full(grid.size, np.nan)
    if s.size == 0:
        return out
    # Nanoseconds from the first grid point: float64 of ns since 1970 has 256-ns steps.
    t0 = grid.astype(np.int64)[0]
    x = (s.index.values.astype("datetime64[ns]").astype(np.int64) - t0).astype(np.float64)
    y = s.values
    if angle:
        y = np.degrees(np.unwrap(np.radians(y)))
    g = (grid.astype(np.int64) - t0).astype(np.float64)
    if x.size == 1:
        near = np.abs(g - x[0]) <= _MIN_GAP_S * 1e9
        out[near] = y[0]
        return np.mod(out, 360.0) if angle else out
    long = long_gaps(x)
    out = np.interp(g, x, y, left=np.nan, right=np.nan)
    # Blank grid points inside gaps longer than their limit.
    idx = np.searchsorted(x, g, side="right")
    inside = (idx > 0) & (idx < x.size)
    gap = np.zeros(g.size, dtype=bool)
    left = x[idx[inside] - 1]
    # Points inside a long gap are blanked; a point exactly on a sample keeps its value.
    gap[inside] = long[idx[inside] - 1] & (g[inside] > left)
    out[gap] = np.nan
    return np.mod(out, 360.0) if angle else out


def _hold(grid: np.ndarray, times: np.ndarray, values: np.ndarray, fill: Any) -> np.ndarray:
    """Previous-value (zero-order hold) of event values on the grid."""
    out = np.full(grid.size, fill, dtype=values.dtype if values.size else type(fill))
    if values.size == 0:
        return out
    order = np.argsort(times, kind="stable")
    times, values = times[order], values[order]
    idx = np.searchsorted(times, grid, side="right") - 1
    has = idx >= 0
    out[has] = values[idx[has]]
    return out


def normalise_stick(
    pwm: np.ndarray,
    *,
    pwm_min: float,
    pwm_max: float,
    trim: float,
    dead_zone: float = 0.0,
    reversed_: bool = False,
) -> np.ndarray:
    """Normalise RC PWM to −1..1 about the trim, as ArduCopter does.

    Parameters
    ----------
    pwm : array_like
        Stick PWM [µs].
    pwm_min, pwm_max, trim : float
        The channel's RCn_MIN, RCn_MAX and RCn_TRIM [µs].
    dead_zone : float
        RCn_DZ [µs] around the trim that maps to 0.
    reversed_ : bool
        RCn_REVERSED (or RCn_REV = −1).

    Returns
    -------
    numpy.ndarray
        −1 .. 1; above trim ``(pwm − trim − dz)/(max − trim − dz)``, below
        ``(pwm − trim + dz)/(trim − min − dz)``.
    """
    pwm = np.asarray(pwm, dtype=np.float64)
    out = np.zeros_like(pwm)
    hi = pwm > trim + dead_zone
    lo = pwm < trim - dead_zone
    span_hi = max(pwm_max - trim - dead_zone, 1.0)
    span_lo = max(trim - pwm_min - dead_zone, 1.0)
    out[hi] = (pwm[hi] - trim - dead_zone) / span_hi
    out[lo] = (pwm[lo] - trim + dead_zone) / span_lo
    out[np.isnan(pwm)] = np.nan
    out = np.clip(out, -1.0, 1.0)
    return -out if reversed_ else out


def grid_sticks(grid: np.ndarray, streams: UasStreams) -> dict[str, tuple[np.ndarray, str]]:
    rc = streams.stream("rc")
    if rc is None:
        return {}
    p = streams.params
    sticks = {}
    for axis, default in (("roll", 1), ("pitch", 2), ("throttle", 3), ("yaw", 4)):
        # ArduPilot RCMAP_ROLL, PX4 RC_MAP_ROLL (0 = unassigned in PX4).
        ch = int(
            p.get(f"RCMAP_{axis.upper()}", p.get(f"RC_MAP_{axis.upper()}", default)) or default
        )
        col = f"c{ch}"
        if col not in rc:
            continue
        pwm = interpolate_on_grid(grid, rc, col)
        pwm[pwm <= 0] = np.nan  # 0 = no signal
        lo = float(p.get(f"RC{ch}_MIN", 1100.0))
        hi = float(p.get(f"RC{ch}_MAX", 1900.0))
        if axis == "throttle":
            trim = 0.5 * (lo + hi)  # throttle mid-stick = hover in AltHold/Loiter
            dz = 0.0
        else:
            trim = float(p.get(f"RC{ch}_TRIM", 1500.0))
            dz = float(p.get(f"RC{ch}_DZ", 0.0))
        rev = bool(p.get(f"RC{ch}_REVERSED", 0)) or float(p.get(f"RC{ch}_REV", 1.0)) < 0
        values = normalise_stick(
            pwm, pwm_min=lo, pwm_max=hi, trim=trim, dead_zone=dz, reversed_=rev
        )
        sticks[axis] = (
            values,
            f"RC channel {ch} (RCMAP_{axis.upper()}), min {lo:g}, max {hi:g}, trim {trim:g} us",
        )
    return sticks


def grid_velocity(
    grid: np.ndarray, streams: UasStreams
) -> tuple[dict[str, np.ndarray], str] | None:
    vel = streams.stream("velocity")
    if vel is not None and {"vn", "ve", "vd"} <= set(vel.columns):
        return {
            c: interpolate_on_grid(grid, vel, c) for c in ("vn", "ve", "vd")
        }, "autopilot navigation filter"
    gps = streams.stream("gps")
    if gps is None:
        return None
    gps = gps[gps["status"] >= 3] if "status" in gps else gps
    if {"vn", "ve"} <= set(gps.columns):
        out = {c: interpolate_on_grid(grid, gps, c) for c in ("vn", "ve")}
    elif {"speed", "course"} <= set(gps.columns):
        course = np.radians(gps["course"].astype(float))
        tmp = pd.DataFrame(
            {"vn": gps["speed"] * np.cos(course), "ve": gps["speed"] * np.sin(course)},
            index=gps.index,
        )
        out = {c: interpolate_on_grid(grid, tmp, c) for c in ("vn", "ve")}
    else:
        return None
    out["vd"] = interpolate_on_grid(grid, gps, "vd") if "vd" in gps else np.full(grid.size, np.nan)
    return out, "GPS receiver (no navigation-filter velocity in the log)"


#: Throttle output [0-1] above which the motors lift (hover is 0.3-0.6); below IDLE, idle.
THROTTLE_FLYING, THROTTLE_IDLE = 0.15, 0.05


def _events_of(streams: UasStreams, kind: str) -> pd.DataFrame:
    ev = streams.events
    return ev[ev["kind"] == kind] if len(ev) else ev


def _throttle_at(streams: UasStreams, which: int) -> float | None:
    thr = streams.stream("throttle")
    if thr is None or "out" not in thr:
        return None
    out = thr["out"].to_numpy(dtype=np.float64)
    out = out[np.isfinite(out)]
    return float(out[which]) if out.size else None


def _on_ground_at(streams: UasStreams, end: bool) -> tuple[bool | None, str]:
    """Whether the log starts (``end=False``) or ends on the ground, and the evidence.

    From, in this order: the autopilot's landed flag (land-complete / not-landed events),
    the armed state (disarmed at the start: armed later in the log; at the end: disarmed
    last), the throttle output at the first (last) sample.
    """
    where = "end" if end else "start"
    pick = -1 if end else 0
    order = "last" if end else "first"
    armed = _events_of(streams, "armed")
    if len(armed):
        value = str(armed["value"].iloc[pick])
        if value == ("disarmed" if end else "armed"):
            return True, "disarmed last" if end else "disarmed at its start (armed later)"
    landed = _events_of(streams, "landed")
    if len(landed):
        value = str(landed["value"].iloc[pick])
        # at the start, the state before the first event is its opposite
        flying = (value == "flying") if end else (value == "landed")
        return not flying, f"the autopilot's landed flag ({order} event: {value})"
    throttle = _throttle_at(streams, pick)
    armed_text = f"armed at its {where}, " if len(armed) else "no armed state; "
    if throttle is not None:
        if throttle >= THROTTLE_FLYING:
            return False, f"{armed_text}throttle output {throttle:.2f} at its {where}"
        if throttle <= THROTTLE_IDLE or len(armed):
            return True, f"{armed_text}throttle output {throttle:.2f} at its {where}"
    return None, f"nothing in the log says whether its {where} is on the ground"


def _relative_height(h: np.ndarray, streams: UasStreams, what: str) -> tuple[np.ndarray, str]:
    """A height that has no home reference, relative to where the log was on the ground.

    The log's start when it starts on the ground (or nothing says otherwise); when it starts
    in the air (the ground station connected after take-off, a DataFlash log started late),
    where it ended on the ground; when it neither starts nor ends on the ground, the value
    as logged (ArduPilot's and PX4's navigation filters and barometers are referenced to
    the ground at boot).
    """
    finite = np.flatnonzero(np.isfinite(h))
    start, start_why = _on_ground_at(streams, end=False)
    if start is not False:
        how = "starts on the ground" if start else "is taken to start on the ground"
        return h - h[finite[0]], f"{what} relative to the log's start: the log {how} ({start_why})"
    end, end_why = _on_ground_at(streams, end=True)
    if end:
        return h - h[finite[-1]], (
            f"{what} relative to the log's end: the log starts in the air ({start_why}) and "
            f"ends on the ground ({end_why})"
        )
    return h, (
        f"{what} as logged (the autopilot's ground reference at boot): the log starts in the "
        f"air ({start_why}) and does not end on the ground ({end_why})"
    )


def grid_height(
    grid: np.ndarray, streams: UasStreams, ground_offset: float
) -> tuple[np.ndarray, str, str] | None:
    """The height above the site's ground, its source, and how its ground was found."""
    pos = streams.stream("position")
    if pos is not None and "rel_alt" in pos and np.isfinite(pos["rel_alt"]).any():
        return (
            interpolate_on_grid(grid, pos, "rel_alt") + ground_offset,
            "height above home (autopilot)",
            "height above home (the autopilot's home, set on the ground at arming)",
        )
    for stream, column, what in (
        ("local_position", "pd", "-PD of the navigation filter"),
        ("baro", "alt", "barometric altitude"),
    ):
        df = streams.stream(stream)
        if df is None or column not in df:
            continue
        h = interpolate_on_grid(grid, df, column)
        if stream == "local_position":
            h = -h
        if np.isfinite(h).any():
            values, evidence = _relative_height(h, streams, what)
            source = evidence.split(":", 1)[0]
            return values + ground_offset, source, evidence
    return None


def _var(values: np.ndarray, attrs: Mapping[str, str]) -> xr.Variable:
    return xr.Variable("time", values, attrs=dict(attrs))


def grid_modes(grid: np.ndarray, streams: UasStreams) -> dict[str, xr.Variable]:
    ev = streams.events
    out: dict[str, xr.Variable] = {}
    modes = ev[ev["kind"] == "mode"] if len(ev) else ev
    if len(modes):
        numbers = modes["number"].to_numpy(dtype=np.int64)
        names = modes["value"].astype(str).to_numpy()
        unknown = sorted({v for n, v in zip(numbers, names, strict=True) if n < 0})
        codes = np.array(
            [n if n >= 0 else -1 - unknown.index(v) for n, v in zip(numbers, names, strict=True)],
            dtype=np.int64,
        )
        known = {int(c): str(v) for c, v in zip(codes, names, strict=True)}
        held = _hold(grid, modes["time"].to_numpy(dtype="datetime64[ns]"), codes, -999)
        values = sorted(known)
        out["flight_mode"] = _var(
            held.astype(np.int32),
            contract.cf_attrs(
                "flight_mode",
                flag_values=np.array(values, dtype=np.int32),
                flag_meanings=" ".join(known[v].replace(" ", "_") for v in values),
            ),
        )
    armed = ev[ev["kind"] == "armed"] if len(ev) else ev
    if len(armed):
        flags = (armed["value"].astype(str) == "armed").to_numpy(dtype=np.int8)
        held = _hold(grid, armed["time"].to_numpy(dtype="datetime64[ns]"), flags, np.int8(-1))
        out["armed"] = _var(
            held.astype(np.int8),
            contract.cf_attrs(
                "armed",
                flag_values=np.array([-1, 0, 1], dtype=np.int8),
                flag_meanings="unknown disarmed armed",
            ),
        )
    return out


def build_state(
    streams: UasStreams,
    *,
    rate_hz: float = 10.0,
    site_ground_offset: float = 0.0,
) -> xr.Dataset:
    """Put a log's streams on a uniform UTC grid as the UAS state dataset.

    Parameters
    ----------
    streams : UasStreams
        From any UAS log reader.
    rate_hz : float
        Grid rate [Hz] (default 10 Hz).
    site_ground_offset : float
        Height of the take-off point above the site's ground [m]; added to
        the height above take-off to give ``height`` above ground.

    Returns
    -------
    xarray.Dataset
        On ``time``: ``platform_roll``, ``platform_pitch``, ``platform_yaw``
        [degree], ``platform_roll_rate`` ... [degree s-1], ``velocity_north``,
        ``velocity_east``, ``velocity_down`` [m s-1], ``latitude``,
        ``longitude``, ``height`` [m above ground], ``commanded_roll``,
        ``commanded_pitch`` [degree], ``stick_roll`` ... [−1..1],
        ``throttle_output``, ``flight_mode``, ``armed``, EKF wind
        (``eastward_wind_ekf`` ...), and the segment table on ``segment``.
        Values are interpolated linearly; gaps longer than three times the median
        sampling interval of the preceding 10 s (and at least 0.5 s; :func:`long_gaps`)
        stay NaN.
    """
    streams = dataclasses.replace(streams, report=copy.deepcopy(streams.report))
    grid = uniform_grid(streams, rate_hz)
    data: dict[str, xr.Variable] = {}
    att = streams.stream("attitude")
    assert att is not None
    for col, name in (("roll", "platform_roll"), ("pitch", "platform_pitch")):
        data[name] = _var(interpolate_on_grid(grid, att, col), contract.cf_attrs(name))
    if "yaw" in att:
        data["platform_yaw"] = _var(
            interpolate_on_grid(grid, att, "yaw", angle=True), contract.cf_attrs("platform_yaw")
        )
    for col, name in (("des_roll", "commanded_roll"), ("des_pitch", "commanded_pitch")):
        if col in att:
            data[name] = _var(interpolate_on_grid(grid, att, col), contract.cf_attrs(name))
    rates = streams.stream("rates")
    if rates is not None:
        for col, std in (
            ("p", "platform_roll_rate"),
            ("q", "platform_pitch_rate"),
            ("r", "platform_yaw_rate"),
        ):
            if col in rates:
                data[std] = _var(interpolate_on_grid(grid, rates, col), contract.cf_attrs(std))
    vel = grid_velocity(grid, streams)
    if vel is not None:
        values, source = vel
        for col, name in (
            ("vn", "velocity_north"),
            ("ve", "velocity_east"),
            ("vd", "velocity_down"),
        ):
            data[name] = _var(values[col], contract.cf_attrs(name, source=source))
    pos = streams.stream("position")
    gps = streams.stream("gps")
    for name in ("latitude", "longitude"):
        col = name[:3]
        src = pos if pos is not None and col in pos else gps
        if src is not None and col in src:
            data[name] = _var(interpolate_on_grid(grid, src, col), contract.cf_attrs(name))
    height = grid_height(grid, streams, site_ground_offset)
    airborne_evidence = "no height in the log: the armed state, else the climb rate"
    if height is not None:
        values, source, airborne_evidence = height
        data["height"] = _var(
            values,
            contract.cf_attrs(
                "height",
                source=source,
                comment=f"height above take-off + site ground offset {site_ground_offset:g} m",
            ),
        )
    for axis, (values, comment) in grid_sticks(grid, streams).items():
        data[f"stick_{axis}"] = _var(
            values,
            contract.cf_attrs(f"stick_{axis}", comment=comment),
        )
    thr = streams.stream("throttle")
    if thr is not None and "out" in thr:
        data["throttle_output"] = _var(
            interpolate_on_grid(grid, thr, "out"),
            contract.cf_attrs("throttle_output"),
        )
    data.update(_ekf_wind(grid, streams))
    data.update(grid_modes(grid, streams))
    ds = xr.Dataset(data, coords={"time": contract.time_coord(grid)})
    ds.attrs.update(_state_attrs(streams, rate_hz))
    airborne_evidence = (
        f"in the air above {SegmentSettings().ground_height:g} m over the ground and not "
        f"disarmed; ground: {airborne_evidence}"
    )
    ds.attrs["windval_airborne_evidence"] = airborne_evidence
    streams.report.notes.append(f"airborne: {airborne_evidence}")
    segments = segment_flight(ds)
    ds = xr.merge([ds, segments_to_dataset(segments)], combine_attrs="override")
    ds = contract.trajectory_layout(ds, trajectory_id=_trajectory_id(streams))
    streams.report.records_read = int(grid.size)
    streams.report.apply(ds)
    return ds


def _ekf_wind(grid: np.ndarray, streams: UasStreams) -> dict[str, xr.Variable]:
    wind, what = streams.stream("ekf_wind"), "EKF wind states"
    if wind is None or not {"vwn", "vwe"} <= set(wind.columns):
        # A telemetry log has the autopilot's wind as MAVLink WIND (speed, from-direction).
        reported = streams.stream("reported_wind")
        if reported is None or not {"speed", "from_direction"} <= set(reported.columns):
            return {}
        north, east = contract.wind_components(
            reported["speed"].to_numpy(), reported["from_direction"].to_numpy()
        )
        wind = pd.DataFrame({"vwn": north, "vwe": east}, index=reported.index)
        what = "MAVLink WIND messages"
    active = (wind["vwn"].abs() + wind["vwe"].abs()) > 0
    if not active.any():
        streams.report.notes.append(f"{what} inactive (all zero); not reported")
        return {}
    wind = wind[active]
    vn, ve = interpolate_on_grid(grid, wind, "vwn"), interpolate_on_grid(grid, wind, "vwe")
    speed, direction = contract.wind_speed_direction(vn, ve)
    values = {
        "eastward_wind_ekf": ve,
        "northward_wind_ekf": vn,
        "wind_speed_ekf": speed,
        "wind_from_direction_ekf": direction,
    }
    return {name: _var(v, contract.cf_attrs(name)) for name, v in values.items()}


def _trajectory_id(streams: UasStreams) -> str:
    """The flight's identifier: the log's file name without its extension."""
    first = streams.raw_files[0] if streams.raw_files else "flight"
    return Path(first).stem or "flight"


def _state_attrs(streams: UasStreams, rate_hz: float) -> dict[str, object]:
    attrs = contract.global_attrs(
        title="UAS state on a uniform time grid",
        source=streams.source,
        raw_files=streams.raw_files,
        history=f"read {streams.format} log, resampled to {rate_hz:g} Hz",
        featureType="trajectory",
    )
    attrs.update(streams.time_attrs)
    attrs["grid_rate_hz"] = float(rate_hz)
    if "ANGLE_MAX" in streams.params:
        attrs["angle_max_deg"] = float(streams.params["ANGLE_MAX"]) / 100.0
    kind, evidence = vehicle_kind(streams.source, streams.params)
    attrs["windval_vehicle_kind"] = kind
    attrs["windval_vehicle_evidence"] = evidence
    return attrs


#: MAVLink MAV_TYPE numbers by kind of vehicle (common.xml).
_MAV_TYPES = {
    "fixed_wing": {1},
    "multirotor": {2, 3, 4, 13, 14, 15, 29, 35},  # coaxial, heli, quad, hexa, octo, tri ...
    "vtol": set(range(19, 26)),
}
_MAV_TYPE_NAMES = {
    "fixed_wing": ("FIXED_WING",),
    "multirotor": (
        "QUADROTOR",
        "HEXAROTOR",
        "OCTOROTOR",
        "TRICOPTER",
        "COAXIAL",
        "HELICOPTER",
        "DECAROTOR",
        "DODECAROTOR",
    ),
    "vtol": ("VTOL",),
}


def vehicle_kind(source: str, params: Mapping[str, float]) -> tuple[str, str]:
    """What kind of aircraft a log is from, and the evidence.

    Parameters
    ----------
    source : str
        The log's vehicle and firmware text (:attr:`UasStreams.source`), e.g.
        ``"ArduPlane V3.10.0-dev (f2b4e06a)"``.
    params : mapping
        The autopilot parameters of the log.

    Returns
    -------
    kind : str
        ``multirotor``, ``vtol``, ``fixed_wing``, ``ground_or_water`` (ArduRover, ArduSub)
        or ``unknown``.
    evidence : str
        What decided it (firmware name, ``Q_ENABLE``, ``MAV_TYPE``, ``VT_TYPE``, frame).

    Examples
    --------
    >>> vehicle_kind("ArduPlane V3.10.0-dev (f2b4e06a)", {"Q_ENABLE": 1.0})
    ('vtol', 'ArduPlane firmware with Q_ENABLE 1 (QuadPlane)')
    >>> vehicle_kind("ArduCopter V3.6.4 (6c4da9e3), ChibiOS: ff603d11", {})[0]
    'multirotor'
    """
    text = source or ""
    if re.search(r"ArduPlane|APM:Plane|\bPlane V\d", text):
        if params.get("Q_ENABLE", 0) >= 1:
            return "vtol", f"ArduPlane firmware with Q_ENABLE {params['Q_ENABLE']:g} (QuadPlane)"
        return "fixed_wing", "ArduPlane firmware" + (
            f" with Q_ENABLE {params['Q_ENABLE']:g}" if "Q_ENABLE" in params else ""
        )
    if re.search(r"ArduCopter|APM:Copter|\bCopter V\d", text):
        frame = next((f"{k} {params[k]:g}" for k in ("FRAME_CLASS", "FRAME") if k in params), "")
        return "multirotor", "ArduCopter firmware" + (f" ({frame})" if frame else "")
    if re.search(r"\b3DR Solo\b", text):
        return "multirotor", "3DR Solo (quadrotor)"
    if re.search(r"\bmultirotor\b", text, re.IGNORECASE):
        return "multirotor", f"the log's source: {text}"
    if re.search(r"ArduRover|APM:Rover|ArduSub|\bRover V\d", text):
        return "ground_or_water", "ArduRover/ArduSub firmware"
    if re.search(r"\bVTOL\b", text):
        return "vtol", "PX4 vehicle_status.is_vtol"
    number = re.search(r"MAV_TYPE[ _](\d+)", text)
    mav_type = int(number.group(1)) if number else params.get("MAV_TYPE")
    if mav_type is not None:
        for kind, types in _MAV_TYPES.items():
            if int(mav_type) in types:
                return kind, f"MAV_TYPE {int(mav_type)}"
    for kind, names in _MAV_TYPE_NAMES.items():
        for name in names:
            if f"MAV_TYPE_{name}" in text:
                return kind, f"MAV_TYPE_{name}"
    return "unknown", "the log does not say (no firmware name, MAV_TYPE or frame)"


def native_dataset(streams: UasStreams) -> xr.Dataset:
    """The native (per-message) streams of a log as one dataset, each on its own time axis.

    Parameters
    ----------
    streams : UasStreams

    Returns
    -------
    xarray.Dataset
        Variables ``<stream>_<column>`` on dimensions ``time_<stream>``.
    """
    data: dict[str, xr.Variable] = {}
    coords: dict[str, xr.Variable] = {}
    sources = {
        **{k: v for k, v in streams.streams.items() if v is not None},
        **streams.native_streams(),
    }
    for name, df in sources.items():
        if df is None or not len(df):
            continue
        dim = f"time_{name}"
        coords[dim] = xr.Variable(
            dim, contract.to_utc_datetime64(df.index.values), attrs=contract.cf_attrs(dim)
        )
        for col in df.columns:
            values = df[col].to_numpy()
            if values.dtype == object:
                values = values.astype(str)
            attrs = contract.cf_attrs("native_stream_value", stream=name, column=col)
            data[f"{name}_{col}"] = xr.Variable(dim, values, attrs=attrs)
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        contract.global_attrs(
            title="UAS log streams at native rates",
            source=streams.source,
            raw_files=streams.raw_files,
            history=f"read {streams.format} log (raw streams)",
        )
    )
    ds.attrs.update(streams.time_attrs)
    streams.report.apply(ds)
    return ds
