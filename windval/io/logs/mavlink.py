"""MAVLink messages as UAS streams: the vehicle, its boot clock tied to UTC, the streams.

The steps shared by the telemetry-log reader (:mod:`windval.io.logs.tlog`, which owns the
file: its records, framing damage and pymavlink's decoding) and the live link
(:mod:`windval.live`, which receives the same messages from a connection): the fields read
from each message type (:data:`MESSAGE_FIELDS`), the choice of the vehicle among the link's
systems, boot epochs and the clock fits to UTC (the rules are in the tlog module's
documentation), and the canonical streams, events and parameters.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from windval.clock import ClockFit, fit_boot_clock
from windval.errors import DataError
from windval.io.logs.streams import (
    COPTER_MODES,
    UasStreams,
    change_mask,
    empty_events,
    events_frame,
    parse_start_time,
    stream_frame,
)
from windval.io.report import ReadReport

__all__ = [
    "MESSAGE_FIELDS",
    "RESET_US",
    "UNIX_MAX_US",
    "UNIX_MIN_US",
    "Messages",
    "apply_clock_fits",
    "assemble_streams",
    "boot_timeline",
    "boot_times",
    "fit_clocks",
    "heartbeat_events",
    "keep_vehicle",
    "mavlink_streams",
    "message_arrays",
    "param_values",
    "utc_by_kind",
    "vehicle_heartbeats",
    "vehicle_id",
]


#: A ``time_boot_ms`` jump back by more than this is an autopilot reboot [µs].
RESET_US = 3_000_000

# Plausible UTC range of reception prefixes and SYSTEM_TIME [µs since 1970].
UNIX_MIN_US = 946_684_800_000_000  # 2000-01-01
UNIX_MAX_US = 4_102_444_800_000_000  # 2100-01-01

_RC_RAW = tuple(f"chan{i}_raw" for i in range(1, 19))

#: Numeric fields read from each message type.
MESSAGE_FIELDS: dict[str, tuple[str, ...]] = {
    "ATTITUDE": ("time_boot_ms", "roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed"),
    # commanded attitude: the attitude controller's target (q, rad) where the link carries
    # it, else the navigation controller's desired roll and pitch (deg)
    "ATTITUDE_TARGET": ("time_boot_ms", "q", "type_mask"),
    "NAV_CONTROLLER_OUTPUT": ("nav_roll", "nav_pitch"),
    "LOCAL_POSITION_NED": ("time_boot_ms", "x", "y", "z", "vx", "vy", "vz"),
    "GLOBAL_POSITION_INT": (
        "time_boot_ms",
        "lat",
        "lon",
        "alt",
        "relative_alt",
        "vx",
        "vy",
        "vz",
        "hdg",
    ),
    "GPS_RAW_INT": (
        "time_usec",
        "fix_type",
        "lat",
        "lon",
        "alt",
        "eph",
        "epv",
        "vel",
        "cog",
        "satellites_visible",
    ),
    "RC_CHANNELS": ("time_boot_ms", "chancount", *_RC_RAW, "rssi"),
    "RC_CHANNELS_RAW": ("time_boot_ms", "port", *_RC_RAW[:8], "rssi"),
    "WIND": ("direction", "speed", "speed_z"),
    "HEARTBEAT": ("type", "autopilot", "base_mode", "custom_mode", "system_status"),
    "SYSTEM_TIME": ("time_unix_usec", "time_boot_ms"),
    "VFR_HUD": ("airspeed", "groundspeed", "heading", "throttle", "alt", "climb"),
    "AUTOPILOT_VERSION": ("flight_sw_version", "board_version", "vendor_id", "product_id"),
    "PARAM_VALUE": ("param_id", "param_value"),
    "STATUSTEXT": ("severity", "text"),
}
_TEXT_FIELDS = {"param_id", "text"}
#: Array fields and their length; they become columns ``<name>_0`` ... ``<name>_<n-1>``.
_ARRAY_FIELDS = {"q": 4}
#: ATTITUDE_TARGET type_mask bit: the attitude (q) is to be ignored.
_IGNORE_ATTITUDE = 128
#: Largest gap between commanded-attitude samples bridged by interpolation [s].
_COMMAND_GAP_S = 2.5

# MAV_TYPE values that are not the vehicle (GCS, gimbal, ADS-B, onboard computer).
_NOT_VEHICLE_TYPES = (6, 26, 27, 18)
_MAV_AUTOPILOT_INVALID = 8
_MAV_AUTOPILOT_ARDUPILOT = 3
_MAV_AUTOPILOT_PX4 = 12
_MAV_COMP_ID_GIMBAL = 154
# MAV_TYPE values of ArduCopter (heli, tri, quad, hexa, octo, deca, dodeca, coax).
_COPTER_TYPES = (4, 15, 2, 13, 14, 35, 29, 3)
_ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED
_CUSTOM_MODE_FLAG = 1  # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


# --------------------------------------------------------------------------------------
# Reading the messages
# --------------------------------------------------------------------------------------


@dataclass
class Messages:
    """All messages of one type: file order, reception time, source and fields."""

    order: np.ndarray  # int64, position among the decoded messages
    gcs_s: np.ndarray  # float64, reception prefix [s since 1970]
    sys: np.ndarray  # int64
    comp: np.ndarray  # int64
    fields: dict[str, np.ndarray]

    def __len__(self) -> int:
        return int(self.order.size)

    def subset(self, mask: np.ndarray) -> Messages:
        return Messages(
            self.order[mask],
            self.gcs_s[mask],
            self.sys[mask],
            self.comp[mask],
            {k: v[mask] for k, v in self.fields.items()},
        )


def message_arrays(rows: list[tuple], names: tuple[str, ...]) -> Messages:
    n_meta = 4
    if not rows:
        empty = np.zeros(0, dtype=np.int64)
        blank = {}
        for k in names:
            if k in _ARRAY_FIELDS:
                blank.update({f"{k}_{j}": np.zeros(0) for j in range(_ARRAY_FIELDS[k])})
            else:
                blank[k] = np.zeros(0, dtype=object if k in _TEXT_FIELDS else np.float64)
        return Messages(empty, np.zeros(0), empty, empty, blank)
    cols = list(zip(*rows, strict=True))
    fields = {}
    for i, name in enumerate(names):
        values = cols[n_meta + i]
        if name in _TEXT_FIELDS:
            fields[name] = np.array(
                [v.decode("latin-1") if isinstance(v, bytes) else str(v) for v in values],
                dtype=object,
            )
        elif name in _ARRAY_FIELDS:
            size = _ARRAY_FIELDS[name]
            arr = np.full((len(values), size), np.nan)
            for r, v in enumerate(values):
                vals = list(v)[:size]
                arr[r, : len(vals)] = vals
            fields.update({f"{name}_{j}": arr[:, j] for j in range(size)})
        else:
            fields[name] = np.asarray(values, dtype=np.float64)
    return Messages(
        np.asarray(cols[0], dtype=np.int64),
        np.asarray(cols[1], dtype=np.float64),
        np.asarray(cols[2], dtype=np.int64),
        np.asarray(cols[3], dtype=np.int64),
        fields,
    )


# --------------------------------------------------------------------------------------
# Vehicle, boot time and clock
# --------------------------------------------------------------------------------------


def vehicle_heartbeats(mav_type: Any, autopilot: Any, component: Any) -> Any:
    """Which heartbeats are a vehicle's: not a ground station's, a gimbal's, an ADS-B
    receiver's or an onboard computer's, nor of an invalid autopilot.

    Parameters
    ----------
    mav_type, autopilot, component : int or numpy.ndarray
        The heartbeats' ``type`` and ``autopilot`` fields and their sender's component.

    Returns
    -------
    bool or numpy.ndarray of bool

    Examples
    --------
    >>> bool(vehicle_heartbeats(2, 3, 1)), bool(vehicle_heartbeats(6, 8, 190))  # quad, GCS
    (True, False)
    """
    return (
        ~np.isin(mav_type, _NOT_VEHICLE_TYPES)
        & (np.asarray(autopilot) != _MAV_AUTOPILOT_INVALID)
        & (np.asarray(component) != _MAV_COMP_ID_GIMBAL)
    )


def vehicle_id(msgs: dict[str, Messages]) -> tuple[int, int]:
    """(system, component) of the vehicle: most vehicle-like heartbeats, else most ATTITUDE."""
    hb = msgs["HEARTBEAT"]
    if len(hb):
        f = hb.fields
        vehicle = vehicle_heartbeats(f["type"], f["autopilot"], hb.comp)
        if vehicle.any():
            pairs, counts = np.unique(
                np.stack([hb.sys[vehicle], hb.comp[vehicle]], axis=1), axis=0, return_counts=True
            )
            best = pairs[int(np.argmax(counts))]
            return int(best[0]), int(best[1])
    for kind in ("ATTITUDE", "GLOBAL_POSITION_INT", "SYSTEM_TIME"):
        m = msgs[kind]
        if len(m):
            pairs, counts = np.unique(np.stack([m.sys, m.comp], axis=1), axis=0, return_counts=True)
            best = pairs[int(np.argmax(counts))]
            return int(best[0]), int(best[1])
    raise DataError("the telemetry log holds no message from a vehicle (only ground-station data)")


def keep_vehicle(
    msgs: dict[str, Messages], vehicle: tuple[int, int], report: ReadReport
) -> dict[str, Messages]:
    out = {}
    others: dict[tuple[int, int], int] = {}
    for kind, m in msgs.items():
        mine = (m.sys == vehicle[0]) & (m.comp == vehicle[1])
        if (~mine).any():
            pairs, counts = np.unique(
                np.stack([m.sys[~mine], m.comp[~mine]], axis=1), axis=0, return_counts=True
            )
            for (s, c), k in zip(pairs, counts, strict=True):
                others[(int(s), int(c))] = others.get((int(s), int(c)), 0) + int(k)
        out[kind] = m.subset(mine)
    if others:
        text = ", ".join(f"{s}/{c}: {k}" for (s, c), k in sorted(others.items()))
        report.notes.append(
            f"vehicle is MAVLink system/component {vehicle[0]}/{vehicle[1]}; "
            f"messages of other sources ignored (system/component: count) {text}"
        )
    return out


def boot_times(msgs: dict[str, Messages]) -> dict[str, np.ndarray]:
    """Vehicle boot time [µs] of each message carrying one (NaN where it has none)."""
    out = {}
    for kind, m in msgs.items():
        if "time_boot_ms" in m.fields:
            out[kind] = m.fields["time_boot_ms"] * 1000.0
        elif kind == "GPS_RAW_INT":
            t = m.fields["time_usec"].copy()
            t[(t <= 0) | (t >= 1e14)] = np.nan  # 0 = unknown, or a UNIX time: not a boot time
            out[kind] = t
        else:
            out[kind] = np.full(len(m), np.nan)
    return out


@dataclass
class _Timeline:
    """Every vehicle message in file order with its boot time [µs] and boot epoch."""

    kinds: list[str]
    kind_index: np.ndarray  # which entry of kinds
    row: np.ndarray  # row within its message type
    boot_us: np.ndarray
    timed: np.ndarray  # bool: boot time from the message itself
    epoch: np.ndarray
    gcs_s: np.ndarray


def boot_timeline(msgs: dict[str, Messages], boot: dict[str, np.ndarray]) -> _Timeline:
    kinds = [k for k in msgs if len(msgs[k])]
    order = np.concatenate([msgs[k].order for k in kinds])
    kind_index = np.concatenate(
        [np.full(len(msgs[k]), i, dtype=np.int64) for i, k in enumerate(kinds)]
    )
    row = np.concatenate([np.arange(len(msgs[k])) for k in kinds])
    b = np.concatenate([boot[k] for k in kinds])
    gcs = np.concatenate([msgs[k].gcs_s for k in kinds])
    srt = np.argsort(order, kind="stable")
    kind_index, row, b, gcs = kind_index[srt], row[srt], b[srt], gcs[srt]
    timed = np.isfinite(b)
    tpos = np.flatnonzero(timed)
    epoch = np.zeros(b.size, dtype=np.int64)
    if tpos.size == 0:  # no vehicle clock at all: the reception clock is the only one
        g = np.where(np.isfinite(gcs), gcs, 0.0)
        return _Timeline(kinds, kind_index, row, (g - g[0]) * 1e6, timed, epoch, gcs)
    tb = b[tpos]
    resets = np.zeros(tb.size, dtype=np.int64)
    resets[1:] = np.diff(tb) < -RESET_US
    t_epoch = np.cumsum(resets)
    # Untimed messages: boot time of the last preceding timed message (the next one for
    # messages before the first) plus the reception-time difference, kept between the boot
    # times of the timed neighbours of the same epoch (reception prefixes carry no CRC).
    idx = np.arange(b.size)
    jp = np.searchsorted(tpos, idx, side="right") - 1
    jn = np.searchsorted(tpos, idx, side="left")
    has_p, has_n = jp >= 0, jn < tpos.size
    jp_c, jn_c = np.clip(jp, 0, None), np.clip(jn, None, tpos.size - 1)
    prev, nxt = tpos[jp_c], tpos[jn_c]
    anchor = np.where(has_p, prev, nxt)
    dt = gcs - gcs[anchor]
    dt = np.where(np.isfinite(dt) & (np.abs(dt) < 86400.0), dt, 0.0)
    est = b[anchor] + dt * 1e6
    both = has_p & has_n & (t_epoch[jp_c] == t_epoch[jn_c])
    lo, hi = np.minimum(b[prev], b[nxt]), np.maximum(b[prev], b[nxt])
    est = np.where(both, np.clip(est, lo, hi), est)
    est = np.where(has_p, est, np.minimum(est, b[nxt]))
    b = np.where(timed, b, est)
    epoch = np.where(has_p, t_epoch[jp_c], t_epoch[jn_c])
    return _Timeline(kinds, kind_index, row, b, timed, epoch, gcs)


def _gcs_plausible(gcs_s: np.ndarray) -> bool:
    good = _gcs_valid(gcs_s)
    return bool(good.size) and float(good.mean()) > 0.9


def _gcs_valid(gcs_s: np.ndarray) -> np.ndarray:
    us = gcs_s * 1e6
    return np.isfinite(us) & (us > UNIX_MIN_US) & (us < UNIX_MAX_US)


def _gcs_fit(
    tl: _Timeline, mask: np.ndarray, source: str, offset_s: float = 0.0
) -> ClockFit | None:
    """Fit of the boot clock against the reception prefixes (None without a valid prefix)."""
    valid = _gcs_valid(tl.gcs_s)
    sel = mask & tl.timed & valid
    if not sel.any():
        sel = mask & valid
    if not sel.any():
        return None
    us = np.round((tl.gcs_s[sel] - offset_s) * 1e6).astype(np.int64)
    return fit_boot_clock(tl.boot_us[sel], us.astype("datetime64[us]"), source=source)


def _gcs_fits(tl: _Timeline, epochs: np.ndarray, source: str) -> dict[int, ClockFit]:
    fits = {int(e): _gcs_fit(tl, tl.epoch == e, source) for e in epochs}
    return {e: f for e, f in fits.items() if f is not None}


def _system_time_pairs(
    msgs: dict[str, Messages], tl: _Timeline, report: ReadReport
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boot time [µs], UTC and boot epoch of the SYSTEM_TIME messages that carry UTC."""
    st = msgs["SYSTEM_TIME"]
    if not len(st):
        return np.zeros(0), np.zeros(0, dtype="datetime64[us]"), np.zeros(0, dtype=np.int64)
    rows = tl.kind_index == tl.kinds.index("SYSTEM_TIME")
    epoch = np.zeros(len(st), dtype=np.int64)
    epoch[tl.row[rows]] = tl.epoch[rows]
    unix = st.fields["time_unix_usec"]
    good = (unix > UNIX_MIN_US) & (unix < UNIX_MAX_US)
    if (~good).any():
        report.notes.append(
            f"{int((~good).sum())} SYSTEM_TIME messages without UTC (time_unix_usec 0) skipped"
        )
    utc = np.round(unix[good]).astype(np.int64).astype("datetime64[us]")
    return st.fields["time_boot_ms"][good] * 1000.0, utc, epoch[good]


def _fits_system_time(
    pairs: tuple[np.ndarray, np.ndarray, np.ndarray], tl: _Timeline, epochs: np.ndarray
) -> tuple[dict[int, ClockFit], dict[str, object]]:
    """SYSTEM_TIME fit per epoch; other epochs through the offset-corrected reception clock."""
    boot, utc, st_epoch = pairs
    fits = {
        int(e): fit_boot_clock(
            boot[st_epoch == e],
            utc[st_epoch == e],
            source="MAVLink SYSTEM_TIME (time_unix_usec vs time_boot_ms) of the vehicle",
        )
        for e in epochs
        if (st_epoch == e).any()
    }
    attrs: dict[str, object] = {}
    if _gcs_plausible(tl.gcs_s):
        sel = np.isin(tl.epoch, list(fits)) & tl.timed & _gcs_valid(tl.gcs_s)
        utc_fit = apply_clock_fits(fits, tl.epoch[sel], tl.boot_us[sel])
        offset = float(np.median(tl.gcs_s[sel] - utc_fit.astype(np.int64) * 1e-9))
        attrs["time_gcs_minus_vehicle_utc_median_s"] = round(offset, 3)
        source = (
            f"ground-station reception time, corrected by the PC clock offset ({offset:+.3f} s) "
            "measured against SYSTEM_TIME in another boot epoch"
        )
        for e in epochs:
            if int(e) not in fits and (fit := _gcs_fit(tl, tl.epoch == e, source, offset)):
                fits[int(e)] = fit
    return fits, attrs


def _fits_start_time(tl: _Timeline, epochs: np.ndarray, start_time: object) -> dict[int, ClockFit]:
    """First message at ``start_time``; reception clock (or boot clock) for the rest."""
    t0 = parse_start_time(start_time)
    if _gcs_plausible(tl.gcs_s):
        fits = _gcs_fits(tl, epochs, "")
        shift = t0 - apply_clock_fits(fits, tl.epoch, tl.boot_us).min()
        source = (
            f"user-given start_time {start_time} at the first message; relative timing from "
            "the ground-station reception clock (no SYSTEM_TIME in the log)"
        )
        return {
            e: dataclasses.replace(f, utc_ref=f.utc_ref + shift, source=source)
            for e, f in fits.items()
        }
    e0 = int(epochs[0])
    fit = ClockFit.fixed(
        int(np.min(tl.boot_us[tl.epoch == e0])),
        t0,
        f"user-given start_time {start_time} at the first message "
        "(no SYSTEM_TIME, no usable reception times)",
    )
    return {e0: fit}


def fit_clocks(
    msgs: dict[str, Messages],
    tl: _Timeline,
    start_time: object,
    path: str,
    report: ReadReport,
) -> tuple[dict[int, ClockFit], dict[str, object]]:
    """One clock fit per boot epoch, and the time attributes."""
    pairs = _system_time_pairs(msgs, tl, report)
    epochs = np.unique(tl.epoch)
    attrs: dict[str, object] = {}
    if pairs[0].size:
        fits, attrs = _fits_system_time(pairs, tl, epochs)
        if start_time is not None:
            report.notes.append("start_time ignored: the log has SYSTEM_TIME with UTC")
    elif start_time is not None:
        fits = _fits_start_time(tl, epochs, start_time)
    elif _gcs_plausible(tl.gcs_s):
        source = (
            "ground-station reception time (tlog prefix; includes radio latency and the PC "
            "clock error): the log has no SYSTEM_TIME with UTC"
        )
        fits = _gcs_fits(tl, epochs, source)
        report.notes.append(
            "no SYSTEM_TIME with UTC: times from the ground-station PC clock (latency included)"
        )
    else:
        raise DataError(
            "the telemetry log has no SYSTEM_TIME with UTC and no usable reception times, so "
            "its clock cannot be tied to UTC; give the UTC time of the first message with "
            "--option start_time=YYYY-MM-DDThh:mm:ssZ (for example 2018-06-05T13:00:00Z: an "
            "example, not a time read from this log)",
            path=path,
        )
    counts = {int(e): int((tl.epoch == e).sum()) for e in epochs}
    main = max(fits, key=lambda e: counts[e])
    attrs = {**fits[main].to_attrs(), **attrs, "time_boot_epochs": len(epochs)}
    if len(epochs) > 1:
        report.notes.append(
            f"{len(epochs) - 1} autopilot reboot(s) (time_boot_ms reset); each boot epoch has "
            "its own clock fit"
        )
        attrs["time_reference"] = "; ".join(
            f"boot epoch {e}: {fits[e].source}" if e in fits else f"boot epoch {e}: none"
            for e in counts
        )
    return fits, attrs


def apply_clock_fits(
    fits: Mapping[int, ClockFit], epoch: np.ndarray, boot_us: np.ndarray
) -> np.ndarray:
    """UTC of boot times, per boot epoch (NaT for epochs without a fit)."""
    out = np.full(boot_us.size, np.datetime64("NaT"), dtype="datetime64[ns]")
    for e, fit in fits.items():
        sel = epoch == e
        if sel.any():
            out[sel] = fit.to_utc(boot_us[sel])
    return out


# --------------------------------------------------------------------------------------
# Streams
# --------------------------------------------------------------------------------------


def _nan_where(values: np.ndarray, bad: np.ndarray) -> np.ndarray:
    out = np.asarray(values, dtype=np.float64).copy()
    out[bad] = np.nan
    return out


def utc_by_kind(
    msgs: dict[str, Messages], tl: _Timeline, all_utc: np.ndarray
) -> dict[str, np.ndarray]:
    """UTC of every message, per message kind, from the timeline's UTC (NaT where untied)."""
    utc: dict[str, np.ndarray] = {}
    for i, kind in enumerate(tl.kinds):
        sel = tl.kind_index == i
        t = np.full(len(msgs[kind]), np.datetime64("NaT"), dtype="datetime64[ns]")
        t[tl.row[sel]] = all_utc[sel]
        utc[kind] = t
    for kind in msgs:
        utc.setdefault(kind, np.zeros(0, dtype="datetime64[ns]"))
    return utc


def mavlink_streams(
    msgs: dict[str, Messages], utc: dict[str, np.ndarray], report: ReadReport
) -> tuple[dict[str, pd.DataFrame], list[str]]:
    s: dict[str, pd.DataFrame] = {}
    used: list[str] = []

    def add(stream: str, kind: str, cols: dict[str, np.ndarray]) -> None:
        s[stream] = stream_frame(utc[kind], cols, report, kind)
        used.append(f"{stream}<-{kind}")

    att = msgs["ATTITUDE"].fields
    if len(msgs["ATTITUDE"]):
        cols = {
            "roll": np.degrees(att["roll"]),
            "pitch": np.degrees(att["pitch"]),
            "yaw": np.mod(np.degrees(att["yaw"]), 360.0),
        }
        command = _commanded_attitude(msgs, utc, utc["ATTITUDE"])
        if command is not None:
            cols["des_roll"], cols["des_pitch"], source = command
            used.append(f"attitude.des_roll/des_pitch<-{source}")
        add("attitude", "ATTITUDE", cols)
        add(
            "rates",
            "ATTITUDE",
            {
                "p": np.degrees(att["rollspeed"]),
                "q": np.degrees(att["pitchspeed"]),
                "r": np.degrees(att["yawspeed"]),
            },
        )
    gpi = msgs["GLOBAL_POSITION_INT"].fields
    lpn = msgs["LOCAL_POSITION_NED"].fields
    if len(msgs["LOCAL_POSITION_NED"]):
        add("velocity", "LOCAL_POSITION_NED", {"vn": lpn["vx"], "ve": lpn["vy"], "vd": lpn["vz"]})
        add(
            "local_position",
            "LOCAL_POSITION_NED",
            {"pn": lpn["x"], "pe": lpn["y"], "pd": lpn["z"]},
        )
    elif len(msgs["GLOBAL_POSITION_INT"]):
        add(
            "velocity",
            "GLOBAL_POSITION_INT",
            {"vn": gpi["vx"] / 100.0, "ve": gpi["vy"] / 100.0, "vd": gpi["vz"] / 100.0},
        )
    if len(msgs["GLOBAL_POSITION_INT"]):
        nopos = (gpi["lat"] == 0) & (gpi["lon"] == 0)
        add(
            "position",
            "GLOBAL_POSITION_INT",
            {
                "lat": _nan_where(gpi["lat"] * 1e-7, nopos),
                "lon": _nan_where(gpi["lon"] * 1e-7, nopos),
                "alt": _nan_where(gpi["alt"] / 1000.0, nopos),
                "rel_alt": gpi["relative_alt"] / 1000.0,
            },
        )
    if len(msgs["GPS_RAW_INT"]):
        g = msgs["GPS_RAW_INT"].fields
        nofix = g["fix_type"] < 2
        add(
            "gps",
            "GPS_RAW_INT",
            {
                "lat": _nan_where(g["lat"] * 1e-7, nofix),
                "lon": _nan_where(g["lon"] * 1e-7, nofix),
                "alt": _nan_where(g["alt"] / 1000.0, nofix),
                "speed": _nan_where(g["vel"] / 100.0, g["vel"] == 65535),
                "course": _nan_where(g["cog"] / 100.0, g["cog"] == 65535),
                "status": g["fix_type"],
                "nsats": _nan_where(g["satellites_visible"], g["satellites_visible"] == 255),
                "hdop": _nan_where(g["eph"] / 100.0, (g["eph"] == 65535) | (g["eph"] == 9999)),
            },
        )
    rc = _rc(msgs, report)
    if rc is not None:
        add("rc", rc[0], rc[1])
    if len(msgs["WIND"]):
        w = msgs["WIND"].fields
        add(
            "reported_wind",
            "WIND",
            {"speed": w["speed"], "from_direction": np.mod(w["direction"], 360.0)},
        )
    if len(msgs["VFR_HUD"]):
        add("throttle", "VFR_HUD", {"out": msgs["VFR_HUD"].fields["throttle"] / 100.0})
    return s, used


def _commanded_attitude(
    msgs: dict[str, Messages], utc: dict[str, np.ndarray], at: np.ndarray
) -> tuple[np.ndarray, np.ndarray, str] | None:
    """Commanded roll and pitch [deg] on the ATTITUDE times, NaN where truly unknown.

    ATTITUDE_TARGET (the attitude controller's target quaternion; samples whose type_mask
    says "ignore attitude" are skipped) where the link carries it, else
    NAV_CONTROLLER_OUTPUT nav_roll/nav_pitch (ArduCopter sends the attitude target there).
    Interpolated linearly between samples less than ``_COMMAND_GAP_S`` apart.
    """
    tgt = msgs.get("ATTITUDE_TARGET")
    if tgt is not None and len(tgt):
        f = tgt.fields
        w, x, y, z = (f[f"q_{j}"] for j in range(4))
        ok = ((f["type_mask"].astype(np.int64) & _IGNORE_ATTITUDE) == 0) & np.isfinite(w)
        ok &= np.abs(w * w + x * x + y * y + z * z - 1.0) < 0.1
        if ok.any():
            roll = np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
            pitch = np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)))
            t = utc["ATTITUDE_TARGET"]
            return (*_on_times(t[ok], roll[ok], pitch[ok], at), "ATTITUDE_TARGET")
    nav = msgs.get("NAV_CONTROLLER_OUTPUT")
    if nav is not None and len(nav):
        f = nav.fields
        t = utc["NAV_CONTROLLER_OUTPUT"]
        return (*_on_times(t, f["nav_roll"], f["nav_pitch"], at), "NAV_CONTROLLER_OUTPUT")
    return None


def _on_times(
    t: np.ndarray, roll: np.ndarray, pitch: np.ndarray, at: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    ok = ~np.isnat(t) & np.isfinite(roll) & np.isfinite(pitch)
    out_r = np.full(at.size, np.nan)
    out_p = np.full(at.size, np.nan)
    if ok.sum() < 1:
        return out_r, out_p
    order = np.argsort(t[ok], kind="stable")
    ts = t[ok][order].astype("datetime64[ns]").astype(np.int64).astype(np.float64)
    r, p = roll[ok][order], pitch[ok][order]
    valid = ~np.isnat(at)
    g = at.astype("datetime64[ns]").astype(np.int64).astype(np.float64)
    idx = np.clip(np.searchsorted(ts, g, side="right"), 1, max(ts.size - 1, 1))
    near = np.abs(g - ts[np.clip(np.searchsorted(ts, g), 0, ts.size - 1)])
    if ts.size >= 2:
        span = ts[idx] - ts[idx - 1]
        inside = (g >= ts[0]) & (g <= ts[-1]) & (span <= _COMMAND_GAP_S * 1e9)
        keep = valid & inside
        out_r[keep] = np.interp(g[keep], ts, r)
        out_p[keep] = np.interp(g[keep], ts, p)
    else:
        keep = valid & (near <= 0.5e9)
        out_r[keep], out_p[keep] = r[0], p[0]
    return out_r, out_p


def _rc(msgs: dict[str, Messages], report: ReadReport) -> tuple[str, dict] | None:
    """RC channels 1..16 [µs]; 0 and 65535 (no signal / unused) become NaN."""
    if len(msgs["RC_CHANNELS"]):
        f = msgs["RC_CHANNELS"].fields
        count = f["chancount"]
        cols = {}
        for i in range(1, 17):
            v = f[f"chan{i}_raw"]
            cols[f"c{i}"] = _nan_where(v, (v == 0) | (v == 65535) | ((count > 0) & (i > count)))
        return "RC_CHANNELS", cols
    if len(msgs["RC_CHANNELS_RAW"]):
        m = msgs["RC_CHANNELS_RAW"]
        port0 = m.fields["port"] == 0
        if (~port0).any():
            report.notes.append(
                f"{int((~port0).sum())} RC_CHANNELS_RAW messages of ports > 0 not read"
            )
        cols = {}
        for i in range(1, 9):
            v = m.fields[f"chan{i}_raw"]
            cols[f"c{i}"] = _nan_where(v, (v == 0) | (v == 65535) | ~port0)
        return "RC_CHANNELS_RAW", cols
    return None


def _mode_names(
    numbers: np.ndarray, base_mode: np.ndarray, mav_type: np.ndarray, autopilot: np.ndarray
) -> np.ndarray:
    from pymavlink import mavutil

    names = np.empty(numbers.size, dtype=object)
    keys = np.stack([numbers, base_mode & _CUSTOM_MODE_FLAG, mav_type, autopilot], axis=1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    table = []
    for n, custom, vtype, ap in uniq.astype(np.int64):
        if ap == _MAV_AUTOPILOT_PX4:
            name = mavutil.interpret_px4_mode(0, int(n))
        elif ap == _MAV_AUTOPILOT_ARDUPILOT and vtype in _COPTER_TYPES:
            name = COPTER_MODES.get(int(n), f"MODE{int(n)}")
        elif ap == _MAV_AUTOPILOT_ARDUPILOT and custom:
            mapping = mavutil.mode_mapping_bynumber(int(vtype)) or {}
            name = mapping.get(int(n), f"MODE{int(n)}")
        else:
            name = f"MODE{int(n)}"
        table.append(name)
    names[:] = np.asarray(table, dtype=object)[inverse.ravel()]
    return names


def heartbeat_events(hb: Messages, utc: np.ndarray) -> pd.DataFrame:
    """Mode changes and arming changes from the vehicle's heartbeats (first state included)."""
    if not len(hb):
        return empty_events()
    f = hb.fields
    ok = ~np.isnat(utc)
    number = f["custom_mode"][ok].astype(np.int64)
    base = f["base_mode"][ok].astype(np.int64)
    vtype = f["type"][ok].astype(np.int64)
    ap = f["autopilot"][ok].astype(np.int64)
    t = utc[ok]
    armed = (base & _ARMED_FLAG) != 0
    m_chg = change_mask(number, vtype)
    a_chg = change_mask(armed)
    names = _mode_names(number[m_chg], base[m_chg], vtype[m_chg], ap[m_chg])
    n_arm = int(a_chg.sum())
    return events_frame(
        np.concatenate([t[m_chg], t[a_chg]]),
        np.array(["mode"] * int(m_chg.sum()) + ["armed"] * n_arm, dtype=object),
        np.concatenate([names, np.where(armed[a_chg], "armed", "disarmed").astype(object)]),
        np.concatenate([number[m_chg], np.full(n_arm, -1, dtype=np.int64)]),
    )


def param_values(pv: Messages) -> dict[str, float]:
    names = [str(n).rstrip("\x00") for n in pv.fields["param_id"]]
    return dict(zip(names, pv.fields["param_value"].astype(float).tolist(), strict=True))


def _source(msgs: dict[str, Messages]) -> str:
    """Firmware, board and frame from STATUSTEXT; AUTOPILOT_VERSION/HEARTBEAT as fallbacks."""
    texts = [str(t).strip() for t in msgs["STATUSTEXT"].fields["text"]]
    firmware = next(
        (t for t in texts if re.match(r"^(APM:\w+|Ardu\w+|PX4\w*|Copter|Plane|Rover)\s+V?\d", t)),
        None,
    )
    board = next(
        (
            m.group(1)
            for t in texts
            if (m := re.match(r"^(\S+)\s+[0-9A-Fa-f]{8}\s+[0-9A-Fa-f]{8}\s+[0-9A-Fa-f]{8}$", t))
        ),
        None,
    )
    frame = next((t for t in texts if t.startswith("Frame:")), None)
    from pymavlink import mavutil

    enums = mavutil.mavlink.enums
    hb = msgs["HEARTBEAT"]
    vehicle = None
    if len(hb):
        ap, vtype = int(hb.fields["autopilot"][0]), int(hb.fields["type"][0])
        ap_name = enums["MAV_AUTOPILOT"][ap].name if ap in enums["MAV_AUTOPILOT"] else f"{ap}"
        ty_name = enums["MAV_TYPE"][vtype].name if vtype in enums["MAV_TYPE"] else f"{vtype}"
        vehicle = f"{ap_name}, {ty_name}"
    if firmware is None and len(msgs["AUTOPILOT_VERSION"]):
        v = int(msgs["AUTOPILOT_VERSION"].fields["flight_sw_version"][-1])
        firmware = f"firmware V{v >> 24 & 255}.{v >> 16 & 255}.{v >> 8 & 255}"
        if vehicle:
            firmware = f"{vehicle}, {firmware}"
    elif firmware is None:
        firmware = vehicle or "MAVLink vehicle (type not stated in the log)"
    return ", ".join(p for p in (firmware, board, frame) if p)


def _native(msgs: dict[str, Messages], utc: dict[str, np.ndarray]) -> dict[str, pd.DataFrame]:
    out = {}
    for kind, m in msgs.items():
        if not len(m) or kind in ("PARAM_VALUE", "STATUSTEXT"):
            continue
        t = utc[kind]
        ok = ~np.isnat(t)
        order = np.argsort(t[ok], kind="stable")
        cols = {k: v[ok][order] for k, v in m.fields.items()}
        gcs_s = m.gcs_s[ok][order]
        valid = _gcs_valid(gcs_s)
        gcs = np.full(gcs_s.size, np.datetime64("NaT"), dtype="datetime64[ns]")
        gcs[valid] = np.round(gcs_s[valid] * 1e6).astype(np.int64).astype("datetime64[us]")
        cols["gcs_time"] = gcs
        out[kind] = pd.DataFrame(cols, index=pd.DatetimeIndex(t[ok][order], name="time"))
    return out


def assemble_streams(
    msgs: dict[str, Messages],
    path: str,
    start_time: object,
    report: ReadReport,
    format: str,  # noqa: A002 (the UasStreams field)
) -> UasStreams:
    """The UAS streams of one vehicle's messages: clocks fitted, streams, events, params.

    Parameters
    ----------
    msgs : dict of str to Messages
        The vehicle's messages by type (:func:`keep_vehicle`).
    path : str
        The file, for errors and ``raw_files``.
    start_time : str or datetime or None
        UTC of the first message, used only when no SYSTEM_TIME ties the clock.
    report : ReadReport
        The read report, added to.
    format : str
        The format name the streams carry.

    Returns
    -------
    UasStreams
    """
    if not any(len(m) for k, m in msgs.items() if k not in ("HEARTBEAT", "PARAM_VALUE")):
        raise DataError("the telemetry log holds no vehicle data message", path=path)
    tl = boot_timeline(msgs, boot_times(msgs))
    fits, time_attrs = fit_clocks(msgs, tl, start_time, path, report)
    all_utc = apply_clock_fits(fits, tl.epoch, tl.boot_us)
    if np.isnat(all_utc).any():
        report.drop(
            "message of a boot epoch with no UTC tie (after an autopilot reboot)",
            count=int(np.isnat(all_utc).sum()),
        )
    utc = utc_by_kind(msgs, tl, all_utc)
    streams, used = mavlink_streams(msgs, utc, report)
    if "attitude" not in streams:
        report.notes.append("the log has no ATTITUDE message")
    report.notes.append("streams: " + ", ".join(used))
    report.records_read = int((~np.isnat(all_utc)).sum())
    return UasStreams(
        format=format,
        raw_files=[Path(path).name],
        source=_source(msgs),
        streams=streams,
        params=param_values(msgs["PARAM_VALUE"]),
        events=heartbeat_events(msgs["HEARTBEAT"], utc["HEARTBEAT"]),
        time_attrs=time_attrs,
        report=report,
        native=_native(msgs, utc),
    )
