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
import operator
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass

from windval.errors import FormatError
from windval.io.common import check_options, read_bytes
from windval.io.logs.mavlink import (
    MESSAGE_FIELDS,
    UNIX_MAX_US,
    UNIX_MIN_US,
    Messages,
    assemble_streams,
    keep_vehicle,
    message_arrays,
    vehicle_id,
)
from windval.io.logs.streams import (
    UasStreams,
    check_readable,
)
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = [
    "FORMAT",
    "READER",
    "TIMESTAMP_SCAN_LIMIT",
    "FrameDamage",
    "TimestampScan",
    "frame_damage",
    "report_damage",
    "sniff_tlog",
    "tlog_streams",
]


FORMAT = "tlog"

_WANTED = tuple(MESSAGE_FIELDS)


def _read_messages(path: str, report: ReadReport) -> dict[str, Messages]:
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
    damage = report_damage(path, report)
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
    return assemble_streams(msgs, path, start_time, report, FORMAT)


def _record_length(data: bytes, ofs: int) -> int:
    """Length of the tlog record (reception time + MAVLink frame) at ``ofs``; 0 if none.

    A record starts where a plausible reception time (2000-2100) is followed by a MAVLink
    v1 (``0xFE``) or v2 (``0xFD``) start byte; its length follows from the frame header.
    """
    if ofs + 11 > len(data):
        return 0
    t = int.from_bytes(data[ofs : ofs + 8], "big")
    if not UNIX_MIN_US <= t <= UNIX_MAX_US:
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


def report_damage(path: str, report: ReadReport) -> FrameDamage:
    """Count a tlog's damage (:func:`frame_damage`, the dialect's checksums) in ``report``.

    Bad checksums and framing breaks (a record cut short by the end of the file is one) are
    dropped records with their reasons, with a note of the bytes skipped; the telemetry-log
    reader and :func:`windval.live.replay.tlog_frames` say the same.

    Parameters
    ----------
    path : str
    report : ReadReport

    Returns
    -------
    FrameDamage
    """
    from pymavlink import mavutil

    mavutil.set_dialect("ardupilotmega")
    extra = {msgid: cls.crc_extra for msgid, cls in mavutil.mavlink.mavlink_map.items()}
    damage = frame_damage(read_bytes(path), extra)
    if damage.bad_crc:
        report.drop("MAVLink frame with a bad checksum (skipped)", count=damage.bad_crc)
    if damage.places:
        report.drop("damaged tlog framing (frames lost up to the next record)", count=damage.places)
        report.notes.append(
            f"tlog framing broken in {damage.places} place(s), {damage.skipped} bytes skipped"
        )
    return damage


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
