"""The UAS state of a window of link messages, on the absolute UTC grid.

The same path as reading a telemetry log and building its state — the tlog reader's
vehicle selection, boot epochs, clock fit and message-to-stream mapping
(:mod:`windval.io.logs.mavlink`), then :mod:`windval.state.build`'s grid and interpolation —
without what a live update does not need on every window: the per-message native frames,
the firmware text, the segment table and the xarray dataset. The values are those
:func:`windval.state.build_state` gives on the same grid (the grid is absolute: multiples
of the interval in UTC, so successive windows line up), converted as
:func:`windval.uas.wind.state_arrays` converts them (degrees to radians).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from windval.io.logs import mavlink, tlog
from windval.io.logs.streams import UasStreams
from windval.io.report import ReadReport
from windval.state import build

__all__ = ["WindowState", "window_state"]


@dataclasses.dataclass
class WindowState:
    """A window's state: ``grid`` (UTC µs, int64) and per-sample arrays.

    ``arrays`` holds the estimator's inputs (:data:`windval.live.estimator.SAMPLE_FIELDS`,
    rad, rad/s, m/s, -1..1; absent where the window has no such data); ``extra`` the
    ``height`` [m], ``latitude``, ``longitude`` [deg] and ``armed`` (1, 0, -1 unknown).
    """

    grid: np.ndarray
    arrays: dict[str, np.ndarray]
    extra: dict[str, np.ndarray]
    time_attrs: dict[str, object]


def _streams(raw: dict, name: str) -> UasStreams:
    report = ReadReport(path=name, format=tlog.FORMAT)
    msgs = mavlink.keep_vehicle(raw, mavlink.vehicle_id(raw), report)
    tl = mavlink.boot_timeline(msgs, mavlink.boot_times(msgs))
    fits, time_attrs = mavlink.fit_clocks(msgs, tl, None, name, report)
    all_utc = mavlink.apply_clock_fits(fits, tl.epoch, tl.boot_us)
    utc = mavlink.utc_by_kind(msgs, tl, all_utc)
    streams, _ = mavlink.mavlink_streams(msgs, utc, report)
    return UasStreams(
        format=tlog.FORMAT,
        raw_files=[name],
        source="",
        streams=streams,
        params=mavlink.param_values(msgs["PARAM_VALUE"]),
        events=mavlink.heartbeat_events(msgs["HEARTBEAT"], utc["HEARTBEAT"]),
        time_attrs=time_attrs,
        report=report,
        native={},
    )


def window_state(raw: dict, name: str, rate_hz: float) -> WindowState:
    """The state of one window of messages.

    Parameters
    ----------
    raw : dict
        Message type -> the tlog reader's message arrays (``mavlink.message_arrays``).
    name : str
        Name of the link (errors).
    rate_hz : float
        Grid rate [Hz].

    Raises
    ------
    windval.errors.DataError
        When the window has no attitude, less than two grid intervals, or no UTC tie.
    """
    streams = _streams(raw, name)
    grid = build.uniform_grid(streams, rate_hz)
    att = streams.stream("attitude")
    assert att is not None
    a: dict[str, np.ndarray] = {}
    for col in ("roll", "pitch"):
        a[col] = np.radians(build.interpolate_on_grid(grid, att, col))
    if "yaw" in att:
        a["yaw"] = np.radians(build.interpolate_on_grid(grid, att, "yaw", angle=True))
    for col, key in (("des_roll", "d_roll"), ("des_pitch", "d_pitch")):
        if col in att:
            a[key] = np.radians(build.interpolate_on_grid(grid, att, col))
    rates = streams.stream("rates")
    for col in ("p", "q", "r"):
        a[col] = (
            np.radians(build.interpolate_on_grid(grid, rates, col))
            if rates is not None and col in rates
            else np.zeros(grid.size)
        )
    vel = build.grid_velocity(grid, streams)
    if vel is not None:
        a.update(vel[0])
    sticks = build.grid_sticks(grid, streams)
    if "throttle" in sticks:
        a["throttle"] = sticks["throttle"][0]
    if "yaw" in sticks:
        a["d_yaw"] = sticks["yaw"][0]
    extra: dict[str, np.ndarray] = {}
    height = build.grid_height(grid, streams, 0.0)
    if height is not None:
        extra["height"] = height[0]
    pos = streams.stream("position")
    gps = streams.stream("gps")
    for name_, col in (("latitude", "lat"), ("longitude", "lon")):
        src = pos if pos is not None and col in pos else gps
        if src is not None and col in src:
            extra[name_] = build.interpolate_on_grid(grid, src, col)
    modes = build.grid_modes(grid, streams)
    if "armed" in modes:
        extra["armed"] = modes["armed"].values.astype(float)
    g_us = grid.astype("datetime64[us]").astype(np.int64)
    return WindowState(g_us, a, extra, dict(streams.time_attrs))
