"""ArduPilot DataFlash logs as UAS streams: message mapping and UTC.

Maps the messages of a decoded DataFlash log (binary through our own reader
:mod:`windval.io.dataflash`, text ``.log`` through pymavlink) onto the
canonical streams of :mod:`windval.io.uas_streams`, and ties the boot clock
(``TimeUS``) to UTC by a robust linear fit over every good GPS fix with a
leap-second table (:mod:`windval.io.gpstime`).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from windval.clock import ClockFit, fit_boot_clock, gps_to_utc
from windval.errors import DataError, FormatError
from windval.io.dataflash.reader import (
    DataFlashError,
    DataFlashLog,
    read_dataflash,
    sniff_dataflash,
)
from windval.io.logs.streams import COPTER_MODES, UasStreams, empty_events, parse_start_time
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = ["dataflash_streams", "log_streams", "streams_from_messages"]

Messages = Mapping[str, Mapping[str, np.ndarray]]

# stream -> candidate messages (first present wins) -> {canonical column: message column}
_MAP: dict[str, list[tuple[str, dict[str, str]]]] = {
    "attitude": [
        (
            "ATT",
            {
                "roll": "Roll",
                "pitch": "Pitch",
                "yaw": "Yaw",
                "des_roll": "DesRoll",
                "des_pitch": "DesPitch",
                "des_yaw": "DesYaw",
            },
        )
    ],
    "rates": [("RATE", {"p": "R", "q": "P", "r": "Y"})],
    "velocity": [
        ("XKF1", {"vn": "VN", "ve": "VE", "vd": "VD"}),
        ("NKF1", {"vn": "VN", "ve": "VE", "vd": "VD"}),
    ],
    "local_position": [
        ("XKF1", {"pn": "PN", "pe": "PE", "pd": "PD"}),
        ("NKF1", {"pn": "PN", "pe": "PE", "pd": "PD"}),
    ],
    "position": [("POS", {"lat": "Lat", "lon": "Lng", "alt": "Alt", "rel_alt": "RelHomeAlt"})],
    "gps": [
        (
            "GPS",
            {
                "status": "Status",
                "nsats": "NSats",
                "hdop": "HDop",
                "lat": "Lat",
                "lon": "Lng",
                "alt": "Alt",
                "speed": "Spd",
                "course": "GCrs",
                "vd": "VZ",
            },
        )
    ],
    "rc": [("RCIN", {f"c{i}": f"C{i}" for i in range(1, 17)})],
    "throttle": [("CTUN", {"out": "ThO", "hover": "ThH"})],
    "ekf_wind": [("XKF2", {"vwn": "VWN", "vwe": "VWE"}), ("NKF2", {"vwn": "VWN", "vwe": "VWE"})],
    "baro": [("BARO", {"alt": "Alt", "climb": "CRt"})],
}

_ARMED_EVENTS = {10: "armed", 15: "armed", 11: "disarmed"}
#: ArduCopter's landed flag (EV LAND_COMPLETE 18, NOT_LANDED 28; "maybe" 17 is not used).
_LANDED_EVENTS = {18: "landed", 28: "flying"}

#: Message types decoded for the state dataset (``raw=True`` decodes every type).
_STATE_TYPES = sorted(
    {name for candidates in _MAP.values() for name, _ in candidates} | {"GPA", "MODE", "EV", "ARM"}
)


def _primary_core(msg: Mapping[str, np.ndarray]) -> np.ndarray:
    """Rows of the primary EKF core (``C == 0``) when the message has a core column."""
    n = len(next(iter(msg.values())))
    for col in ("C", "I"):
        if col in msg:
            return np.asarray(msg[col]) == 0
    return np.ones(n, dtype=bool)


def _clock(messages: Messages, start_time: str | None, path: str) -> ClockFit:
    gps = messages.get("GPS")
    if gps is not None and {"GWk", "GMS", "TimeUS"} <= set(gps):
        ok = np.asarray(gps["GWk"]) > 0
        if "Status" in gps:
            ok &= np.asarray(gps["Status"]) >= 3
        boot = np.asarray(gps["TimeUS"], dtype=np.float64)
        source = "GPS week/ms (GPS.GWk, GPS.GMS) at GPS.TimeUS, leap seconds from table"
        gpa = messages.get("GPA")
        if gpa is not None and "SMS" in gpa and len(gpa["SMS"]) == boot.size:
            sms_us = np.asarray(gpa["SMS"], dtype=np.float64) * 1000.0  # receive time, ms
            if np.nanmedian(np.abs(sms_us - boot)) < 1e6:
                boot = sms_us
                source = "GPS week/ms (GPS.GWk, GPS.GMS) at GPA.SMS, leap seconds from table"
        if ok.any():
            utc = gps_to_utc(np.asarray(gps["GWk"])[ok], np.asarray(gps["GMS"])[ok])
            return fit_boot_clock(boot[ok], utc, source=source)
    if start_time is not None:
        first = _first_time_us(messages)
        t0 = parse_start_time(start_time)
        return ClockFit.fixed(
            first,
            t0,
            f"user-given start_time {start_time} at the first logged sample (no GPS time)",
        )
    raise DataError(
        "the log has no GPS fix with a valid week/time, so its boot clock cannot be tied to "
        "UTC; give the UTC time of the first sample with start_time=... (--option start_time=...)",
        path=path,
    )


def _first_time_us(messages: Messages) -> int:
    firsts = [
        int(np.min(m["TimeUS"]))
        for m in messages.values()
        if "TimeUS" in m and len(m["TimeUS"]) and m["TimeUS"].dtype.kind in "iuf"
    ]
    if not firsts:
        raise DataError("the log has no time-stamped message")
    return min(firsts)


def _frame(msg: Mapping[str, np.ndarray], cols: Mapping[str, str], clock: ClockFit) -> pd.DataFrame:
    rows = _primary_core(msg)
    t = clock.to_utc(np.asarray(msg["TimeUS"])[rows])
    data = {
        canon: np.asarray(msg[src], dtype=np.float64)[rows]
        for canon, src in cols.items()
        if src in msg
    }
    df = pd.DataFrame(data, index=pd.DatetimeIndex(t, name="time"))
    df = df[~df.index.duplicated(keep="first")]
    return df.sort_index()


def _native(messages: Messages, clock: ClockFit) -> dict[str, pd.DataFrame]:
    """Every time-stamped message with its numeric columns, at its native rate."""
    native = {}
    for name, msg in messages.items():
        if "TimeUS" not in msg or name in ("FMT", "FMTU", "UNIT", "MULT", "PARM", "MSG"):
            continue
        cols = {
            c: c
            for c, v in msg.items()
            if c != "TimeUS" and np.asarray(v).ndim == 1 and np.asarray(v).dtype.kind in "biuf"
        }
        if cols:
            native[name] = _frame(msg, cols, clock)
    return native


def _vehicle(text: list[str]) -> str:
    for line in text:
        if re.search(r"(ArduCopter|APM:Copter|ArduPlane|APM:Plane|ArduRover|ArduSub)", line):
            return line.strip()
    return "ArduPilot (firmware not stated in the log)"


def _board(text: list[str]) -> str | None:
    for line in text:
        m = re.match(r"^(PX4v\d|fmuv\d|CubeBlack|CubeOrange|Pixhawk\w*|ChibiOS\S*)\b", line.strip())
        if m:
            return line.strip()
    return None


def _events(messages: Messages, clock: ClockFit, copter: bool) -> pd.DataFrame:
    rows = []
    mode = messages.get("MODE")
    if mode is not None and "TimeUS" in mode:
        numbers = np.asarray(mode.get("ModeNum", mode.get("Mode")), dtype=np.int64)
        times = clock.to_utc(np.asarray(mode["TimeUS"]))
        for t, n in zip(times, numbers, strict=True):
            name = COPTER_MODES.get(int(n), f"MODE{int(n)}") if copter else f"MODE{int(n)}"
            rows.append((t, "mode", name, int(n)))
    ev = messages.get("EV")
    if ev is not None and "TimeUS" in ev and "Id" in ev:
        times = clock.to_utc(np.asarray(ev["TimeUS"]))
        for t, i in zip(times, np.asarray(ev["Id"]), strict=True):
            if int(i) in _ARMED_EVENTS:
                rows.append((t, "armed", _ARMED_EVENTS[int(i)], -1))
            elif copter and int(i) in _LANDED_EVENTS:
                rows.append((t, "landed", _LANDED_EVENTS[int(i)], -1))
    arm = messages.get("ARM")
    if arm is not None and "ArmState" in arm:
        times = clock.to_utc(np.asarray(arm["TimeUS"]))
        for t, state in zip(times, np.asarray(arm["ArmState"]), strict=True):
            rows.append((t, "armed", "armed" if int(state) else "disarmed", -1))
    if not rows:
        return empty_events()
    df = pd.DataFrame(rows, columns=["time", "kind", "value", "number"])
    df["time"] = df["time"].astype("datetime64[ns]")
    return df.sort_values("time", kind="stable").reset_index(drop=True)


def streams_from_messages(
    messages: Messages,
    *,
    params: Mapping[str, float],
    text: list[str],
    fmt: str,
    path: str,
    report: ReadReport,
    start_time: str | None = None,
    native_messages: Callable[[], Messages] | None = None,
) -> UasStreams:
    """Map decoded DataFlash messages to canonical UAS streams on UTC.

    Parameters
    ----------
    messages : mapping
        ``messages[name][column]`` arrays (physical units; ``TimeUS`` in µs).
    params : mapping
        PARM values.
    text : list of str
        MSG texts (firmware and board lines).
    fmt : str
        Reader format name.
    path : str
        The log file.
    report : ReadReport
        Receives notes.
    start_time : str, optional
        UTC of the first sample, for logs without GPS time.
    native_messages : callable, optional
        Returns every message of the log, for ``raw=True`` (default: ``messages``).

    Returns
    -------
    UasStreams
    """
    clock = _clock(messages, start_time, path)
    streams: dict[str, pd.DataFrame] = {}
    used: list[str] = []
    for stream, candidates in _MAP.items():
        for name, cols in candidates:
            msg = messages.get(name)
            if msg is None or "TimeUS" not in msg or not len(msg["TimeUS"]):
                continue
            present = {c: s for c, s in cols.items() if s in msg}
            if stream == "position" and "rel_alt" not in present and "RelAlt" in msg:
                present["rel_alt"] = "RelAlt"  # Copter <= 3.5 name
            if not present:
                continue
            streams[stream] = _frame(msg, present, clock)
            used.append(f"{stream}<-{name}")
            break
    if "rates" not in streams and "IMU" in messages:
        imu = messages["IMU"]
        tmp = {
            k: np.degrees(np.asarray(imu[v], dtype=float))
            for k, v in (("p", "GyrX"), ("q", "GyrY"), ("r", "GyrZ"))
            if v in imu
        }
        if tmp:
            tmp["TimeUS"] = imu["TimeUS"]
            streams["rates"] = _frame(tmp, {k: k for k in ("p", "q", "r") if k in tmp}, clock)
            used.append("rates<-IMU")
    vehicle = _vehicle(text)
    board = _board(text)
    copter = "Copter" in vehicle or "copter" in vehicle.lower()
    events = _events(messages, clock, copter)
    report.notes.append("streams: " + ", ".join(used))
    return UasStreams(
        format=fmt,
        raw_files=[Path(path).name],
        source=vehicle + (f", {board}" if board else ""),
        streams=streams,
        params=dict(params),
        events=events,
        time_attrs=clock.to_attrs(),
        report=report,
        native_fn=lambda: _native(native_messages() if native_messages else messages, clock),
    )


def dataflash_streams(path: str | os.PathLike[str], *, start_time: str | None = None) -> UasStreams:
    """Read a binary DataFlash log (our vectorised reader) into UAS streams.

    Parameters
    ----------
    path : path-like
    start_time : str, optional
        UTC time of the first sample, only for logs without GPS time.

    Returns
    -------
    UasStreams
    """
    path = os.fspath(path)
    try:
        log: DataFlashLog = read_dataflash(path, types=_STATE_TYPES)
        if not log.report.messages_per_type.get("RATE") and log.report.messages_per_type.get(
            "IMU"
        ):  # no RATE: the body rates come from the IMU gyros
            log.messages.update(read_dataflash(path, types=["IMU"]).messages)
    except OSError as exc:
        raise FormatError(f"cannot read file: {exc.strerror or exc}", path=path) from None
    except DataFlashError as exc:
        raise FormatError(exc.message, path=path) from None
    report = ReadReport(path=path, format="dataflash")
    rep = log.report
    if rep.bytes_skipped:
        report.drop(
            "corrupt or unknown bytes skipped (resynchronised)", count=int(rep.resyncs or 1)
        )
        report.notes.append(
            f"{rep.bytes_skipped} bytes skipped in {len(rep.skipped_regions)} region(s)"
        )
    if rep.truncated_tail_bytes:
        report.drop("truncated last message", count=1)
        report.notes.append(f"{rep.truncated_tail_bytes} bytes of a truncated last message dropped")
    report.notes.extend(rep.warnings)
    text = [t for _, t in log.text]
    return streams_from_messages(
        log.messages,
        params=log.params,
        text=text,
        fmt="dataflash",
        path=path,
        report=report,
        start_time=start_time,
        native_messages=lambda: read_dataflash(path).messages,
    )


def _pymavlink_messages(path: str) -> tuple[dict[str, dict[str, np.ndarray]], dict, list[str]]:
    from pymavlink import DFReader

    try:
        reader = DFReader.DFReader_text(path)
    except Exception as exc:  # pymavlink raises bare exceptions on bad input
        raise FormatError(f"cannot read text DataFlash log: {exc}", path=path) from None
    rows: dict[str, dict[str, list]] = {}
    params: dict[str, float] = {}
    text: list[str] = []
    while True:
        try:
            m = reader.recv_msg()
        except Exception:  # a damaged line ends the readable part
            break
        if m is None:
            break
        name = m.get_type()
        if name == "PARM":
            params[str(m.Name)] = float(m.Value)
            continue
        if name == "MSG":
            text.append(str(m.Message))
        cols = rows.setdefault(name, {})
        for field in m.get_fieldnames():
            cols.setdefault(field, []).append(getattr(m, field, np.nan))
    messages = {}
    for name, cols in rows.items():
        arrays = {}
        n = max(len(v) for v in cols.values())
        for field, values in cols.items():
            if len(values) != n:
                continue
            try:
                arrays[field] = np.asarray(values, dtype=np.float64)
            except (TypeError, ValueError):
                arrays[field] = np.asarray(values, dtype=object).astype(str)
        if "TimeUS" in arrays:
            arrays["TimeUS"] = arrays["TimeUS"].astype(np.int64)
        messages[name] = arrays
    return messages, params, text


def log_streams(path: str | os.PathLike[str], *, start_time: str | None = None) -> UasStreams:
    """Read a text DataFlash log (``.log``) through pymavlink into UAS streams.

    Parameters
    ----------
    path : path-like
    start_time : str, optional
        UTC time of the first sample, only for logs without GPS time.

    Returns
    -------
    UasStreams
    """
    path = os.fspath(path)
    messages, params, text = _pymavlink_messages(path)
    if not messages:
        raise FormatError("no DataFlash messages found in the text log", path=path)
    report = ReadReport(path=path, format="dataflash_text")
    return streams_from_messages(
        messages,
        params=params,
        text=text,
        fmt="dataflash_text",
        path=path,
        report=report,
        start_time=start_time,
    )


def _sniff_bin(head: bytes, path: str) -> int:
    return 90 if sniff_dataflash(head) else 0


def _sniff_text(head: bytes, path: str) -> int:
    return 80 if re.match(rb"\s*FMT,\s*128,\s*89,", head[:200]) else 0


READER = Reader(
    name="dataflash",
    kind="log",
    description="ArduPilot DataFlash binary log (.bin), windval's vectorised reader",
    sniff=_sniff_bin,
    read=dataflash_streams,
    extensions=(".bin",),
)
TEXT_READER = Reader(
    name="dataflash_text",
    kind="log",
    description="ArduPilot DataFlash text log (.log), through pymavlink",
    sniff=_sniff_text,
    read=log_streams,
    extensions=(".log",),
)
