"""Play a flight log onto a MAVLink connection, at real or faster speed.

A telemetry log (``.tlog``) holds the frames as they came over the link: they are sent
unchanged (same bytes, sequence numbers and CRCs), paced by their reception times divided
by ``speed``. A DataFlash log (``.bin``) has no MAVLink frames; it is converted to the
messages the telemetry-log reader reads (ATTITUDE, GLOBAL_POSITION_INT, ATTITUDE_TARGET,
RC_CHANNELS, SYSTEM_TIME, HEARTBEAT), encoded by pymavlink.

:class:`Perturb` makes a link's faults deterministically (seeded): drop, duplicate, swap
neighbours (late arrival), and a pause; the tests replay through it onto loopback.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from windval.errors import ConfigError, FormatError
from windval.io.logs.dataflash import dataflash_streams
from windval.io.logs.tlog import report_damage
from windval.io.report import ReadReport
from windval.live.session import open_connection

__all__ = [
    "TIME_JUMP_S",
    "TLOG_COVERAGE",
    "Perturb",
    "tlog_frames",
    "dataflash_frames",
    "log_frames",
    "replay",
]


@dataclasses.dataclass(frozen=True)
class Perturb:
    """Deterministic link faults applied to a frame sequence.

    Attributes
    ----------
    drop : float
        Fraction of frames dropped at random (seeded).
    duplicate : float
        Fraction of frames sent twice.
    swap : float
        Fraction of frames delivered late: moved behind the next :attr:`delay` frames.
    pause : tuple of (float, float), optional
        (start, length) in seconds of log time: nothing is sent in that stretch (a stream
        that stops and restarts).
    seed : int
    """

    drop: float = 0.0
    duplicate: float = 0.0
    swap: float = 0.0
    pause: tuple[float, float] | None = None
    seed: int = 0
    delay: int = 8

    def apply(self, frames: list[tuple[float, bytes]]) -> list[tuple[float, bytes]]:
        """The perturbed list of ``(time_s, frame)``."""
        rng = np.random.default_rng(self.seed)
        n = len(frames)
        out = list(frames)
        if self.pause is not None and n:
            t0 = out[0][0]
            a, b = t0 + self.pause[0], t0 + self.pause[0] + self.pause[1]
            out = [f for f in out if not a <= f[0] < b]
        if self.drop:
            keep = rng.random(len(out)) >= self.drop
            out = [f for f, k in zip(out, keep, strict=True) if k]
        if self.swap:
            marks = rng.random(len(out)) < self.swap
            late: list[tuple[int, tuple[float, bytes]]] = []
            moved = []
            for i, f in enumerate(out):
                if marks[i]:
                    late.append((i + self.delay, f))
                else:
                    moved.append(f)
                while late and late[0][0] <= i:
                    moved.append((f[0], late.pop(0)[1][1]))  # sent at the later frame's time
            moved.extend(f for _, f in late)
            out = moved
        if self.duplicate:
            marks = rng.random(len(out)) < self.duplicate
            dup = []
            for f, m in zip(out, marks, strict=True):
                dup.append(f)
                if m:
                    dup.append(f)
            out = dup
        return out


#: Share of a ``.tlog``'s bytes its decoded frames (with their 8-byte times) must fill.
TLOG_COVERAGE = 0.5

#: A frame's reception time this far from both neighbours' is damaged [s] (a day: a
#: telemetry log's own pauses, a link down or a ground station left waiting, are shorter).
TIME_JUMP_S = 86_400.0


def tlog_frames(path: str | Path, report: ReadReport | None = None) -> list[tuple[float, bytes]]:
    """``(reception time [s], raw frame)`` of every decodable frame of a ``.tlog``, in order.

    Parameters
    ----------
    path : path-like
    report : ReadReport, optional
        Filled with the damage found, as the telemetry-log reader counts it
        (:func:`windval.io.logs.tlog.report_damage`: bad checksums, framing breaks, a last
        frame cut short; the frames in them are not returned), the undecodable rest of a
        file after a damaged frame, and the frames whose reception time was damaged.

    Notes
    -----
    A frame whose reception time is more than :data:`TIME_JUMP_S` from both neighbours' (a
    damaged 8-byte time stamp: pymavlink decodes the frame) is given its predecessor's time
    (the first frame its successor's), so that a replay paced by the times does not wait
    for centuries.

    Raises
    ------
    FormatError
        When the file holds no MAVLink frame, or its frames fill less than
        :data:`TLOG_COVERAGE` of it (another binary format).
    """
    from pymavlink import mavutil

    mavutil.set_dialect("ardupilotmega")
    try:
        log = mavutil.mavmmaplog(str(path))
    except Exception as exc:
        raise FormatError(f"not a readable MAVLink telemetry log ({exc})", path=str(path)) from None
    out = []
    try:
        while True:
            try:
                msg = log.recv_msg()
            except Exception as exc:  # a damaged tail: keep what was read
                if report is not None:
                    report.drop("undecodable data after a damaged frame (rest of file)")
                    report.notes.append(f"pymavlink stopped after {len(out)} frames: {exc}")
                break
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue  # counted by report_damage (below) when asked
            buf = msg.get_msgbuf()
            if buf:
                out.append((float(msg._timestamp), bytes(buf)))
    finally:
        log.close()
    if not out:
        raise FormatError("no MAVLink frame found (not a telemetry log?)", path=str(path))
    # a tlog is frames, each after its 8-byte time: a file whose frames fill less than half
    # of it is another format in which a few bytes happened to pass a CRC
    size = Path(path).stat().st_size
    covered = sum(8 + len(frame) for _, frame in out)
    if covered < TLOG_COVERAGE * size:
        raise FormatError(
            f"not a telemetry log: {len(out)} MAVLink frame(s) fill {covered} of its {size} bytes",
            path=str(path),
        )
    t = np.array([time for time, _ in out])
    jump = np.abs(np.diff(t)) > TIME_JUMP_S
    # a time far from both neighbours' (an end's from its one neighbour's)
    bad = np.concatenate([[True], jump]) & np.concatenate([jump, [True]])
    if t.size > 1 and bad.any() and not bad.all():
        good = np.flatnonzero(~bad)
        # each damaged time becomes the last good one before it (the first good one at the start)
        take = good[np.clip(np.searchsorted(good, np.arange(t.size), "right") - 1, 0, None)]
        out = [(float(t[j]), frame) for j, (_, frame) in zip(take, out, strict=True)]
        if report is not None:
            report.notes.append(
                f"{int(bad.sum())} frame(s) with a damaged reception time (more than "
                f"{TIME_JUMP_S:g} s from both neighbours) given their predecessor's time"
            )
    if report is not None:
        report.records_read = len(out)  # frames decoded
        report_damage(str(path), report)
    return out


def dataflash_frames(path: str | Path) -> list[tuple[float, bytes]]:
    """MAVLink frames made from a DataFlash log: ATT -> ATTITUDE (+ ATTITUDE_TARGET from
    DesRoll/DesPitch), the velocity and position -> GLOBAL_POSITION_INT, GPS time ->
    SYSTEM_TIME, RCIN -> RC_CHANNELS, a 1-Hz HEARTBEAT; times from the log's boot clock.
    """
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import ardupilotmega as mav2

    streams = dataflash_streams(str(path))
    mav = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.robust_parsing = True
    del mavutil  # the dialect module is enough
    events: list[tuple[float, Any]] = []
    att = streams.stream("attitude")
    rates = streams.stream("rates")
    vel = streams.stream("velocity")
    pos = streams.stream("position")
    if pos is None:
        pos = streams.stream("gps")
    if att is None or vel is None:
        raise FormatError("the DataFlash log has no attitude or velocity", path=str(path))
    t_first = att.index.values[0]

    def boot_ms(t: np.datetime64) -> int:
        return int((t - t_first) / np.timedelta64(1, "ms")) + 1000

    def utc_us(t: np.datetime64) -> int:
        return int(t.astype("datetime64[us]").astype(np.int64))

    r = rates.reindex(att.index, method="nearest") if rates is not None else None
    for i, (t, row) in enumerate(att.iterrows()):
        tt = np.datetime64(t)
        p = (math.radians(r["p"].iloc[i]), math.radians(r["q"].iloc[i]),
             math.radians(r["r"].iloc[i])) if r is not None else (0.0, 0.0, 0.0)  # fmt: skip
        events.append((tt, mav.attitude_encode(
            boot_ms(tt), math.radians(row["roll"]), math.radians(row["pitch"]),
            math.radians(((row["yaw"] + 180.0) % 360.0) - 180.0), *p)))  # fmt: skip
        if "des_roll" in row and np.isfinite(row["des_roll"]):
            cr, cp = math.radians(row["des_roll"]) / 2, math.radians(row["des_pitch"]) / 2
            q = [math.cos(cr) * math.cos(cp), math.sin(cr) * math.cos(cp),
                 math.cos(cr) * math.sin(cp), -math.sin(cr) * math.sin(cp)]  # fmt: skip
            events.append((tt, mav.attitude_target_encode(boot_ms(tt), 7, q, 0, 0, 0, 0)))
    pos_i = pos.reindex(vel.index, method="nearest") if pos is not None else None
    for i, (t, row) in enumerate(vel.iterrows()):
        tt = np.datetime64(t)
        lat = lon = alt = 0.0
        if pos_i is not None:
            lat, lon = float(pos_i["lat"].iloc[i]), float(pos_i["lon"].iloc[i])
            alt = float(pos_i["alt"].iloc[i]) if "alt" in pos_i else 0.0
        rel = float(pos_i["rel_alt"].iloc[i]) if pos_i is not None and "rel_alt" in pos_i else 0.0
        events.append((tt, mav.global_position_int_encode(
            boot_ms(tt), int(np.nan_to_num(lat) * 1e7), int(np.nan_to_num(lon) * 1e7),
            int(np.nan_to_num(alt) * 1000), int(np.nan_to_num(rel) * 1000),
            int(round(row["vn"] * 100)), int(round(row["ve"] * 100)), int(round(row["vd"] * 100)),
            65535)))  # fmt: skip
    rc = streams.stream("rc")
    if rc is not None:
        for t, row in rc.iterrows():
            tt = np.datetime64(t)
            ch = [int(np.nan_to_num(row.get(f"c{k}", 0))) for k in range(1, 19)]
            events.append((tt, mav.rc_channels_encode(boot_ms(tt), 18, *ch, 255)))
    t_end = att.index.values[-1]
    tt = t_first
    while tt <= t_end:
        events.append((tt, mav.system_time_encode(utc_us(tt), boot_ms(tt))))
        events.append((tt, mav.heartbeat_encode(2, 3, 128 | 1, 5, 4)))
        tt = tt + np.timedelta64(1, "s")
    events.sort(key=lambda e: e[0])
    out = []
    for t, msg in events:
        out.append((utc_us(t) * 1e-6, bytes(msg.pack(mav))))
        # pack() leaves the sequence number alone (MAVLink.send advances it): without this
        # every frame would carry sequence 0 and the 1-Hz heartbeats, then byte-identical,
        # would be dropped as duplicates
        mav.seq = (mav.seq + 1) % 256
    return out


def log_frames(path: str | Path, report: ReadReport | None = None) -> list[tuple[float, bytes]]:
    """Frames of a ``.tlog`` (as recorded, what was left out in ``report``: see
    :func:`tlog_frames`) or a DataFlash ``.bin`` (converted)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{path}: no such file")
    with p.open("rb") as fh:
        head = fh.read(4)
    if p.suffix.lower() == ".bin" or head[:2] == b"\xa3\x95":
        return dataflash_frames(p)
    return tlog_frames(p, report)


def _paced(frames: list[tuple[float, bytes]], speed: float) -> Iterator[bytes]:
    if not frames:
        return
    t0_log = frames[0][0]
    t0 = _time.monotonic()
    for t, frame in frames:
        if speed > 0 and math.isfinite(speed):
            wait = t0 + (t - t0_log) / speed - _time.monotonic()
            if wait > 0:
                _time.sleep(wait)
        yield frame


def replay(
    log: str | Path | Sequence[tuple[float, bytes]],
    to: str,
    *,
    speed: float = 1.0,
    perturb: Perturb | None = None,
    start: float = 0.0,
    length: float | None = None,
) -> int:
    """Send a log's frames to a pymavlink connection.

    Parameters
    ----------
    log : path-like or sequence
        ``.tlog`` or DataFlash ``.bin``, or its frames (:func:`log_frames`, which also says
        what a damaged ``.tlog`` left out).
    to : str
        pymavlink connection string (``udpout:127.0.0.1:14550``, ``tcp:127.0.0.1:5760`` ...).
    speed : float
        Real time divided by this (``inf``: as fast as possible).
    perturb : Perturb, optional
        Link faults to make.
    start, length : float
        Stretch of the log [s from its first frame] to send (default: all of it).
    Returns
    -------
    int
        Frames sent.
    """
    if not speed > 0:
        raise ConfigError(f"--speed must be positive, not {speed}")
    frames = log_frames(log) if isinstance(log, str | Path) else list(log)
    if not frames:
        raise ConfigError("no frames to replay")
    t0 = frames[0][0]
    frames = [
        f for f in frames if f[0] - t0 >= start and (length is None or f[0] - t0 < start + length)
    ]
    if perturb is not None:
        frames = perturb.apply(frames)
    conn = open_connection(to)
    sent = 0
    try:
        for frame in _paced(frames, speed):
            conn.write(frame)
            sent += 1
    finally:
        conn.close()
    return sent
