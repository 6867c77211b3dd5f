"""What arrives on a MAVLink link, checked and kept in the telemetry-log reader's form.

:class:`MessageLog` takes decoded pymavlink messages one by one and keeps the ones the
telemetry-log reader uses (:data:`windval.io.logs.mavlink.MESSAGE_FIELDS`), with the same
fields, as rows of that reader; :meth:`MessageLog.window` gives a recent stretch of them as that
reader's message arrays, which :func:`windval.live.state.window_state` assembles with
the reader's own functions (vehicle selection, boot epochs, the boot-clock fit to UTC,
the commanded-attitude and RC mapping).
There is one mapping from MAVLink to the UAS state: the tlog reader's, in
:mod:`windval.io.logs.mavlink`.

What links do, and what happens here:

* a **duplicated** frame (byte for byte the same as one of the last 256 of its sender) is
  dropped and counted;
* a **late** (out-of-order) message — a vehicle time earlier than the last of its type, by
  less than the reboot threshold — is dropped and counted (the state is built in order);
* a **lost** frame shows as a jump of the vehicle's MAVLink sequence number: counted (a
  ground station's own frames, which a telemetry log records too, are not the vehicle's
  link: their jumps are not counted); the samples
  without data become NaN in the state and the filter predicts across them (the
  ``velocity_gap`` flag where the velocity is missing for more than 1 s);
* a **reboot** (the vehicle's boot time going back by more than 3 s, the reader's rule)
  starts a new boot epoch: the messages of the old epoch are let go, the estimate carries
  on along UTC;
* a **stream that stops and restarts** leaves a gap in the grid: prediction only, flagged.
"""

from __future__ import annotations

import collections
import dataclasses
import operator
from typing import Any

import numpy as np

from windval.io.logs import mavlink
from windval.live.streams import is_vehicle_heartbeat

__all__ = ["LinkStats", "MessageLog"]

#: Message types with a vehicle time field, and the field.
_TIME_FIELD = {k: "time_boot_ms" for k, f in mavlink.MESSAGE_FIELDS.items() if "time_boot_ms" in f}
_TIME_FIELD["GPS_RAW_INT"] = "time_usec"
_GETTERS = {t: operator.attrgetter(*names) for t, names in mavlink.MESSAGE_FIELDS.items()}
#: Frames of a sender remembered to recognise a duplicate. A constant message (a heartbeat)
#: exactly 256 frames on repeats its sequence number and is taken for one too; a window of
#: 128 avoided that but made the live state of the real 2018-09-25 tlog disagree with the
#: batch state's ``not_airborne`` on 375 samples instead of 47 (not understood; docs/live.md).
_RECENT = 256


@dataclasses.dataclass
class LinkStats:
    """Counts of what the link delivered."""

    received: int = 0
    kept: int = 0
    ignored_types: int = 0
    duplicates: int = 0
    late: int = 0
    lost: int = 0
    reboots: int = 0
    bad: int = 0

    def line(self) -> str:
        """One line of the counts."""
        return (
            f"{self.kept} kept of {self.received} received; {self.duplicates} duplicated, "
            f"{self.late} late (out of order), {self.lost} lost, {self.reboots} reboot(s)"
        )


def _vehicle_time_us(kind: str, msg: Any) -> float | None:
    name = _TIME_FIELD.get(kind)
    if name is None:
        return None
    value = float(getattr(msg, name, 0) or 0)
    if kind == "GPS_RAW_INT":
        return value if 0 < value < 1e14 else None  # a UNIX time is not a boot time
    return value * 1000.0


class MessageLog:
    """The messages of a link, kept as the tlog reader's rows.

    Parameters
    ----------
    name : str
        Name of the link (for error messages and the state's ``raw_files``).
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.stats = LinkStats()
        self.rows: dict[str, list[tuple]] = {t: [] for t in mavlink.MESSAGE_FIELDS}
        self.boot: dict[str, list[float]] = {t: [] for t in mavlink.MESSAGE_FIELDS}
        self._recent: dict[tuple[int, int], collections.deque] = {}
        self._recent_set: dict[tuple[int, int], set] = {}
        self._seq: dict[tuple[int, int], int] = {}
        self._lost: dict[tuple[int, int], int] = {}  # sequence jumps of each sender
        self._vehicles: set[tuple[int, int]] = set()  # senders of an autopilot heartbeat
        self._last: dict[tuple[int, int, str], float] = {}
        self._boot_now: dict[tuple[int, int], float] = {}
        self._order = 0
        self.newest_boot_us: float | None = None
        self.epoch = 0

    # -- accepting messages ---------------------------------------------------------------

    def add(self, msg: Any, received_s: float | None = None) -> bool:
        """Check one decoded message and keep it if it is new, in order and used.

        Parameters
        ----------
        msg : pymavlink message
        received_s : float, optional
            Reception time [s since 1970] (default: the message's ``_timestamp``).

        Returns
        -------
        bool
            True when kept.
        """
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self.stats.bad += 1
            return False
        self.stats.received += 1
        src = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        try:
            frame = bytes(msg.get_msgbuf())
        except Exception:  # a message built without a buffer
            frame = b""
        if frame:
            recent = self._recent.setdefault(src, collections.deque())
            seen = self._recent_set.setdefault(src, set())
            if frame in seen:
                self.stats.duplicates += 1
                return False
            recent.append(frame)
            seen.add(frame)
            if len(recent) > _RECENT:
                seen.discard(recent.popleft())
        if src not in self._vehicles and is_vehicle_heartbeat(msg):
            self._vehicles.add(src)
            self._count_lost()
        seq = int(msg.get_seq())
        if src in self._seq:
            jump = (seq - self._seq[src] - 1) % 256
            if jump < 128:  # a jump back is a late frame, counted below
                self._lost[src] = self._lost.get(src, 0) + jump
                self._seq[src] = seq
                if jump:
                    self._count_lost()
        else:
            self._seq[src] = seq
        if kind not in mavlink.MESSAGE_FIELDS:
            self.stats.ignored_types += 1
            return False
        t_us = _vehicle_time_us(kind, msg)
        if t_us is not None:
            key = (*src, kind)
            last = self._last.get(key)
            if last is not None and t_us <= last:
                if last - t_us <= mavlink.RESET_US:
                    self.stats.late += 1
                    # a late frame's sequence number was counted as a loss when skipped
                    self._lost[src] = max(0, self._lost.get(src, 0) - 1)
                    self._count_lost()
                    return False
                self._reboot()
            self._last[key] = t_us
            self._boot_now[src] = t_us
        else:
            t_us = self._boot_now.get(src, np.nan)
        values = _GETTERS[kind](msg)
        if not isinstance(values, tuple):
            values = (values,)
        stamp = float(received_s if received_s is not None else getattr(msg, "_timestamp", 0.0))
        self.rows[kind].append((self._order, stamp, src[0], src[1], *values))
        self.boot[kind].append(t_us)
        self._order += 1
        if np.isfinite(t_us) and kind == "ATTITUDE":
            self.newest_boot_us = t_us
        self.stats.kept += 1
        return True

    def _count_lost(self) -> None:
        """Frames lost on the vehicle's link: the sequence jumps of the senders of an
        autopilot heartbeat (of every sender until one has been seen)."""
        senders = self._vehicles or self._lost.keys()
        self.stats.lost = sum(self._lost.get(s, 0) for s in senders)

    def _reboot(self) -> None:
        """A new boot epoch: the old epoch's messages are let go, the counters restart."""
        self.stats.reboots += 1
        self.epoch += 1
        keep = ("PARAM_VALUE", "STATUSTEXT", "AUTOPILOT_VERSION")
        for kind in self.rows:
            if kind not in keep:
                self.rows[kind].clear()
                self.boot[kind].clear()
        self._last.clear()
        self._boot_now.clear()
        self.newest_boot_us = None

    # -- to streams -----------------------------------------------------------------------

    def forget_before(self, boot_us: float) -> None:
        """Let go of timed-stream rows older than ``boot_us`` (bounded memory)."""
        for kind, rows in self.rows.items():
            if kind in ("PARAM_VALUE", "STATUSTEXT", "AUTOPILOT_VERSION", "HEARTBEAT"):
                continue
            b = self.boot[kind]
            cut = int(np.searchsorted(np.nan_to_num(np.asarray(b), nan=-np.inf), boot_us))
            if cut:
                del rows[:cut]
                del b[:cut]
        hb, hbb = self.rows["HEARTBEAT"], self.boot["HEARTBEAT"]
        if len(hb) > 2:  # keep the last heartbeats before the window (mode, armed state)
            arr = np.nan_to_num(np.asarray(hbb), nan=-np.inf)
            cut = max(0, int(np.searchsorted(arr, boot_us)) - 2)
            del hb[:cut]
            del hbb[:cut]

    def window(self, since_boot_us: float | None = None) -> dict:
        """The kept messages of the current epoch from ``since_boot_us`` on (with the last
        heartbeat before it: the mode and armed state), as the tlog reader's arrays."""
        raw = {}
        for kind, rows in self.rows.items():
            sel = rows
            if since_boot_us is not None and kind not in ("PARAM_VALUE", "STATUSTEXT") and rows:
                b = np.asarray(self.boot[kind], dtype=float)
                cut = int(np.searchsorted(np.nan_to_num(b, nan=-np.inf), since_boot_us))
                if kind == "HEARTBEAT":
                    cut = max(0, cut - 1)
                sel = rows[cut:]
            raw[kind] = mavlink.message_arrays(sel, mavlink.MESSAGE_FIELDS[kind])
        return raw
