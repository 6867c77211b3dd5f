"""MAVLink telemetry logs (``.tlog``) as UAS streams, through pymavlink.

A tlog is what a ground station (Mission Planner, QGroundControl, MAVProxy)
records of the telemetry link: repeated records of an 8-byte big-endian
reception time (µs since 1970, the *ground-station PC* clock) followed by one
raw MAVLink frame (v1 ``0xFE`` or v2 ``0xFD``, CRC included). Stream rates are
whatever the ground station requested (typically 1–10 Hz), so a tlog is a
fallback for dynamics; DataFlash logs are the primary input.

Time
----
Messages are placed on UTC from the **vehicle's** clock, not from the
reception prefix (which includes radio and ground-station latency and the PC
clock's error; on the 2018-09-25 sample the PC clock is 8 s ahead of GPS):

* every message carrying ``time_boot_ms`` (ATTITUDE, LOCAL_POSITION_NED,
  GLOBAL_POSITION_INT, RC_CHANNELS, SYSTEM_TIME ...) uses it; GPS_RAW_INT uses
  ``time_usec`` when it is a boot time (ArduPilot); messages without a vehicle
  time (HEARTBEAT, WIND, VFR_HUD ...) get the boot time of the last preceding
  timed message plus the reception-time difference;
* the boot clock is tied to UTC by :func:`~windval.io.gpstime.fit_boot_clock`
  over the SYSTEM_TIME pairs (``time_unix_usec`` UTC, ``time_boot_ms``;
  pairs with ``time_unix_usec == 0`` are skipped);
* an autopilot reboot (``time_boot_ms`` jumping back by more than 3 s) starts a
  new *boot epoch* with its own fit; an epoch without SYSTEM_TIME is tied
  through the ground-station clock, corrected by the PC clock offset measured
  in the epochs that have SYSTEM_TIME;
* without any SYSTEM_TIME: ``start_time`` (UTC of the first message) when
  given, with the reception clock for relative timing; else the reception
  prefix itself, and ``time_attrs`` says so.
"""

from __future__ import annotations

import contextlib
import dataclasses
import operator
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from windval.clock import ClockFit, fit_boot_clock
from windval.errors import DataError, FormatError
from windval.io.common import check_options, read_bytes
from windval.io.logs.streams import (
    COPTER_MODES,
    UasStreams,
    change_mask,
    check_readable,
    empty_events,
    events_frame,
    parse_start_time,
    stream_frame,
    time_outliers,
)
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = [
    "tlog_streams",
    # the steps of the reader, shared with windval.live (a link's messages, read the same way)
    "MESSAGE_FIELDS",
    "apply_clock_fits",
    "boot_timeline",
    "boot_times",
    "fit_clocks",
    "heartbeat_events",
    "keep_vehicle",
    "mavlink_streams",
    "utc_by_kind",
    "message_arrays",
    "param_values",
    "vehicle_id",
    "sniff_tlog",
    "parse_start_time",
    "stream_frame",
    "events_frame",
    "check_readable",
    "time_outliers",
    "change_mask",
]

FORMAT = "tlog"

#: A ``time_boot_ms`` jump back by more than this is an autopilot reboot [µs].
RESET_US = 3_000_000

# Plausible UTC range of reception prefixes and SYSTEM_TIME [µs since 1970].
_UNIX_MIN_US = 946_684_800_000_000  # 2000-01-01
_UNIX_MAX_US = 4_102_444_800_000_000  # 2100-01-01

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
_WANTED = tuple(MESSAGE_FIELDS)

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
class _Messages:
    """All messages of one type: file order, reception time, source and fields."""

    order: np.ndarray  # int64, position among the decoded messages
    gcs_s: np.ndarray  # float64, reception prefix [s since 1970]
    sys: np.ndarray  # int64
    comp: np.ndarray  # int64
    fields: dict[str, np.ndarray]

    def __len__(self) -> int:
        return int(self.order.size)

    def subset(self, mask: np.ndarray) -> _Messages:
        return _Messages(
            self.order[mask],
            self.gcs_s[mask],
            self.sys[mask],
            self.comp[mask],
            {k: v[mask] for k, v in self.fields.items()},
        )


def message_arrays(rows: list[tuple], names: tuple[str, ...]) -> _Messages:
    n_meta = 4
    if not rows:
        empty = np.zeros(0, dtype=np.int64)
        blank = {}
        for k in names:
            if k in _ARRAY_FIELDS:
                blank.update({f"{k}_{j}": np.zeros(0) for j in range(_ARRAY_FIELDS[k])})
            else:
                blank[k] = np.zeros(0, dtype=object if k in _TEXT_FIELDS else np.float64)
        return _Messages(empty, np.zeros(0), empty, empty, blank)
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
    return _Messages(
        np.asarray(cols[0], dtype=np.int64),
        np.asarray(cols[1], dtype=np.float64),
        np.asarray(cols[2], dtype=np.int64),
        np.asarray(cols[3], dtype=np.int64),
        fields,
    )


def _read_messages(path: str, report: ReadReport) -> dict[str, _Messages]:
    """Decode the message types windval uses, with pymavlink's indexed tlog reader."""
    from pymavlink import mavutil  # slow import: only when a tlog is read

    mavutil.set_dialect("ardupilotmega")
    # mavmmaplog is what mavlink_connection() returns for a tlog; calling it directly
    # avoids mavlink_connection's dispatch on the path (".bin" opens DataFlash, a path
    # containing "/bin/" is *executed*, "host:port" opens a UDP socket).
    try:
        log = mavutil.mavmmaplog(path)
    except Exception as exc:  # pymavlink raises assorted exceptions on bad input
        raise FormatError(f"not a readable MAVLink telemetry log ({exc})", path=path) from None
    scan = _bound_timestamp_scan(log)
    # pymavlink decodes the first frame of each type while indexing; count only our pass.
    errors_at_open = int(getattr(log.mav, "total_receive_errors", 0) or 0)
    getters = {t: operator.attrgetter(*names) for t, names in MESSAGE_FIELDS.items()}
    rows: dict[str, list[tuple]] = {t: [] for t in _WANTED}
    n = 0
    try:
        while True:
            msg = log.recv_match(type=list(_WANTED))
            if msg is None:
                break
            kind = msg.get_type()
            values = getters[kind](msg)
            if not isinstance(values, tuple):
                values = (values,)
            rows[kind].append(
                (n, msg._timestamp, msg.get_srcSystem(), msg.get_srcComponent(), *values)
            )
            n += 1
    except Exception as exc:  # damaged tail: keep what was decoded
        if n == 0:
            raise FormatError(f"not a readable MAVLink telemetry log ({exc})", path=path) from None
        report.drop("undecodable data after a damaged frame (rest of file)", count=1)
        report.notes.append(f"pymavlink stopped after {n} messages: {exc}")
    finally:
        bad = int(getattr(log.mav, "total_receive_errors", 0) or 0) - errors_at_open
        frames = int(getattr(log, "_count", 0) or 0)
        with contextlib.suppress(Exception):  # closing a half-open log
            log.close()
    extra = {msgid: cls.crc_extra for msgid, cls in mavutil.mavlink.mavlink_map.items()}
    damage = frame_damage(read_bytes(path), extra)
    if damage.bad_crc:
        report.drop("MAVLink frame with a bad checksum (skipped)", count=damage.bad_crc)
    if damage.places:
        report.drop("damaged tlog framing (frames lost up to the next record)", count=damage.places)
        report.notes.append(
            f"tlog framing broken in {damage.places} place(s), {damage.skipped} bytes skipped"
        )
    if scan.attempts:
        report.notes.append(
            f"time stamp resynchronised after {scan.attempts} damaged frame(s): "
            f"{scan.found} found, {scan.scanned} bytes scanned "
            f"(at most {TIMESTAMP_SCAN_LIMIT} each)"
        )
    if bad > damage.bad_crc + damage.places:
        report.notes.append(f"pymavlink reported {bad} receive errors")
    report.notes.append(f"{frames} MAVLink frames indexed, {n} decoded (types windval uses)")
    if n == 0:
        raise FormatError("no MAVLink message found (not a telemetry log?)", path=path)
    return {t: message_arrays(r, MESSAGE_FIELDS[t]) for t, r in rows.items()}


# --------------------------------------------------------------------------------------
# Vehicle, boot time and clock
# --------------------------------------------------------------------------------------


def vehicle_id(msgs: dict[str, _Messages]) -> tuple[int, int]:
    """(system, component) of the vehicle: most vehicle-like heartbeats, else most ATTITUDE."""
    hb = msgs["HEARTBEAT"]
    if len(hb):
        f = hb.fields
        vehicle = (
            ~np.isin(f["type"], _NOT_VEHICLE_TYPES)
            & (f["autopilot"] != _MAV_AUTOPILOT_INVALID)
            & (hb.comp != _MAV_COMP_ID_GIMBAL)
        )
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
    msgs: dict[str, _Messages], vehicle: tuple[int, int], report: ReadReport
) -> dict[str, _Messages]:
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


def boot_times(msgs: dict[str, _Messages]) -> dict[str, np.ndarray]:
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


def boot_timeline(msgs: dict[str, _Messages], boot: dict[str, np.ndarray]) -> _Timeline:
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
    return np.isfinite(us) & (us > _UNIX_MIN_US) & (us < _UNIX_MAX_US)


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
    msgs: dict[str, _Messages], tl: _Timeline, report: ReadReport
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boot time [µs], UTC and boot epoch of the SYSTEM_TIME messages that carry UTC."""
    st = msgs["SYSTEM_TIME"]
    if not len(st):
        return np.zeros(0), np.zeros(0, dtype="datetime64[us]"), np.zeros(0, dtype=np.int64)
    rows = tl.kind_index == tl.kinds.index("SYSTEM_TIME")
    epoch = np.zeros(len(st), dtype=np.int64)
    epoch[tl.row[rows]] = tl.epoch[rows]
    unix = st.fields["time_unix_usec"]
    good = (unix > _UNIX_MIN_US) & (unix < _UNIX_MAX_US)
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
    msgs: dict[str, _Messages],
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
    msgs: dict[str, _Messages], tl: _Timeline, all_utc: np.ndarray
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
    msgs: dict[str, _Messages], utc: dict[str, np.ndarray], report: ReadReport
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
    msgs: dict[str, _Messages], utc: dict[str, np.ndarray], at: np.ndarray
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


def _rc(msgs: dict[str, _Messages], report: ReadReport) -> tuple[str, dict] | None:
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


def heartbeat_events(hb: _Messages, utc: np.ndarray) -> pd.DataFrame:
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


def param_values(pv: _Messages) -> dict[str, float]:
    names = [str(n).rstrip("\x00") for n in pv.fields["param_id"]]
    return dict(zip(names, pv.fields["param_value"].astype(float).tolist(), strict=True))


def _source(msgs: dict[str, _Messages]) -> str:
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


def _native(msgs: dict[str, _Messages], utc: dict[str, np.ndarray]) -> dict[str, pd.DataFrame]:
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


def tlog_streams(
    path: str | os.PathLike[str], *, start_time: object = None, **options: object
) -> UasStreams:
    """Read a MAVLink telemetry log (``.tlog``) into UAS streams on UTC.

    Parameters
    ----------
    path : path-like
        The ``.tlog`` file (MAVLink 1 or 2 frames, each after an 8-byte
        big-endian reception time in µs).
    start_time : str or datetime, optional
        UTC time of the first message (with an explicit zone, e.g.
        ``2018-06-05T13:00:00Z``); used only when the log has no SYSTEM_TIME
        with UTC.
    **options
        None are accepted (unknown options raise :class:`ConfigError`).

    Returns
    -------
    UasStreams
        Streams: ``attitude`` (ATTITUDE, deg, yaw in [0, 360)), ``rates``
        (ATTITUDE rollspeed..., deg/s), ``velocity`` (LOCAL_POSITION_NED, else
        GLOBAL_POSITION_INT, m/s NED), ``local_position`` (LOCAL_POSITION_NED, m),
        ``position`` (GLOBAL_POSITION_INT: deg, m AMSL, m above home), ``gps``
        (GPS_RAW_INT), ``rc`` (RC_CHANNELS, else RC_CHANNELS_RAW, µs),
        ``reported_wind`` (WIND: m/s, from-direction deg), ``throttle``
        (VFR_HUD.throttle / 100). Events from the vehicle's HEARTBEAT; params
        from PARAM_VALUE; native per-message frames (with ``gcs_time``, the
        reception prefix) in ``native``.

    Raises
    ------
    FormatError
        When the file holds no decodable MAVLink message.
    DataError
        When the times cannot be tied to UTC (give ``start_time``).
    """
    check_options(options, set(), FORMAT)
    path = check_readable(path)
    report = ReadReport(path=path, format=FORMAT)
    raw = _read_messages(path, report)
    msgs = keep_vehicle(raw, vehicle_id(raw), report)
    return _assemble(msgs, path, start_time, report)


def _assemble(
    msgs: dict[str, _Messages], path: str, start_time: object, report: ReadReport
) -> UasStreams:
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
        format=FORMAT,
        raw_files=[Path(path).name],
        source=_source(msgs),
        streams=streams,
        params=param_values(msgs["PARAM_VALUE"]),
        events=heartbeat_events(msgs["HEARTBEAT"], utc["HEARTBEAT"]),
        time_attrs=time_attrs,
        report=report,
        native=_native(msgs, utc),
    )


def _record_length(data: bytes, ofs: int) -> int:
    """Length of the tlog record (reception time + MAVLink frame) at ``ofs``; 0 if none.

    A record starts where a plausible reception time (2000-2100) is followed by a MAVLink
    v1 (``0xFE``) or v2 (``0xFD``) start byte; its length follows from the frame header.
    """
    if ofs + 11 > len(data):
        return 0
    t = int.from_bytes(data[ofs : ofs + 8], "big")
    if not _UNIX_MIN_US <= t <= _UNIX_MAX_US:
        return 0
    marker, length = data[ofs + 8], data[ofs + 9]
    if marker == 0xFE:
        return 8 + length + 8
    if marker == 0xFD:
        return 8 + length + 12 + (13 if data[ofs + 10] & 1 else 0)
    return 0


_MARKER = re.compile(b"[\xfe\xfd]")


#: Most bytes scanned for a plausible time stamp after one damaged frame. pymavlink's own
#: scan (``mavlogfile.scan_timestamp``) reads byte by byte up to the end of the file, and its
#: indexed reader seeks back after each damaged frame, so a log with many bit flips took
#: time quadratic in its size; a MAVLink record is at most 8 + 280 bytes.
TIMESTAMP_SCAN_LIMIT = 512

_THREE_DAYS_S = 3 * 24 * 60 * 60


@dataclass
class TimestampScan:
    """What the bounded time-stamp resynchronisation did (see :func:`_bound_timestamp_scan`)."""

    attempts: int = 0  # damaged frames after which a time stamp was looked for
    found: int = 0  # of which a plausible stamp was found within the limit
    scanned: int = 0  # bytes read while looking


def _bound_timestamp_scan(log: object) -> TimestampScan:
    """Replace pymavlink's unbounded time-stamp scan of ``log`` by one of bounded length.

    Like pymavlink's, it looks forward (byte by byte) for a time stamp within three days of
    the last good message's; unlike it, it gives up after :data:`TIMESTAMP_SCAN_LIMIT`
    bytes, returns to where it started and keeps the stamp read there (the message's time
    is then checked like any other). The work is linear in the file's size.
    """
    state = TimestampScan()
    fh = log.f  # type: ignore[attr-defined]

    def scan_timestamp(tbuf: bytes) -> float:
        state.attempts += 1
        start = fh.tell()
        last = log._last_timestamp  # type: ignore[attr-defined]
        first = buf = bytes(tbuf)
        for _ in range(TIMESTAMP_SCAN_LIMIT + 1):
            t = int.from_bytes(buf, "big") * 1.0e-6
            if abs(t - last) <= _THREE_DAYS_S:
                state.found += 1
                return t
            c = fh.read(1)
            if len(c) != 1:
                break
            state.scanned += 1
            buf = buf[1:] + c
        fh.seek(start)
        return int.from_bytes(first, "big") * 1.0e-6

    log.scan_timestamp = scan_timestamp  # type: ignore[attr-defined]
    return state


@dataclass
class FrameDamage:
    """Damage found by :func:`frame_damage` in a tlog."""

    bad_crc: int = 0  # framed records whose MAVLink checksum fails (any message type)
    places: int = 0  # breaks in the record framing (each loses at least one frame)
    skipped: int = 0  # bytes skipped there to resynchronise


def frame_damage(data: bytes, crc_extra: Mapping[int, int]) -> FrameDamage:
    """Walk the records of a tlog, check each frame's checksum and find framing breaks.

    pymavlink decodes (and checks) only the message types asked for, and its index pass
    steps over bytes it cannot frame without saying so; this walk counts both kinds of
    damage for every frame. After a break it resynchronises at the next offset where two
    consecutive records start (or one that ends the file).

    Parameters
    ----------
    data : bytes
        The whole file.
    crc_extra : mapping
        MAVLink message id -> CRC_EXTRA byte of the dialect (frames of ids not in it are
        not checked).

    Returns
    -------
    FrameDamage
    """
    from pymavlink.generator.mavcrc import x25crc  # C-accelerated when fastcrc is installed

    out = FrameDamage()
    ofs, n = 0, len(data)
    while ofs < n:
        step = _record_length(data, ofs)
        if step and ofs + step <= n:
            length = data[ofs + 9]
            v2 = data[ofs + 8] == 0xFD
            end = ofs + 8 + (10 if v2 else 6) + length  # end of the payload
            msgid = int.from_bytes(data[ofs + 15 : ofs + 18], "little") if v2 else data[ofs + 13]
            extra = crc_extra.get(msgid)
            if extra is not None:
                crc = x25crc(data[ofs + 9 : end])
                crc.accumulate(bytes((extra,)))
                if crc.crc != int.from_bytes(data[end : end + 2], "little"):
                    if ofs + step < n and not _record_length(data, ofs + step):
                        step = 0  # a damaged length: counted below as a framing break
                    else:
                        out.bad_crc += 1
            if step:
                ofs += step
                continue
        out.places += 1
        if step:  # a record cut short by the end of the file
            out.skipped += n - ofs
            break
        start, found = ofs, n
        for m in _MARKER.finditer(data, ofs + 9):
            cand = m.start() - 8
            size = _record_length(data, cand)
            if size and (
                cand + size == n or (cand + size < n and _record_length(data, cand + size))
            ):
                found = cand
                break
        out.skipped += found - start
        ofs = found
    return out


def sniff_tlog(head: bytes, path: str) -> int:
    """Score the first bytes of a file as a tlog: reception times + MAVLink frames.

    Parameters
    ----------
    head : bytes
        The file's first bytes.
    path : str
        Unused (content decides).

    Returns
    -------
    int
        90 when three consecutive records parse, 40 for one or two, else 0.
    """
    ofs, ok = 0, 0
    while ok < 3 and (size := _record_length(head, ofs)):
        ok += 1
        ofs += size
    return 90 if ok >= 3 else 40 if ok else 0


READER = Reader(
    name=FORMAT,
    kind="log",
    description="MAVLink telemetry log (.tlog) of a ground station, through pymavlink",
    sniff=sniff_tlog,
    read=tlog_streams,
    extensions=(".tlog",),
)
