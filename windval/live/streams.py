"""The telemetry rates live wind needs: asked of the autopilot, and watched.

A ground link often carries the attitude at 1–4 Hz (ArduPilot's ``SRn_EXTRA1`` default is
4 Hz, some radios are set lower). The state's gap rule (:func:`windval.state.build.long_gaps`)
blanks an interval longer than 0.5 s and than three typical intervals, so at 1.5 Hz two lost
frames leave seconds without attitude, while at 10 Hz it takes five in a row
(``docs/live.md``, measured). Two pieces:

* :class:`StreamRequest` asks the vehicle for the messages of :data:`STREAMS` at a rate, with
  ``MAV_CMD_SET_MESSAGE_INTERVAL`` (ArduPilot 4, PX4) and ``REQUEST_DATA_STREAM`` (older
  ArduPilot), when the vehicle's first heartbeat arrives and again after each reboot (an
  autopilot forgets requested rates when it restarts). Off unless asked
  (``windval live --request-rate HZ``): another ground station on the same vehicle may
  have set its own rates.
* :class:`RateWatch` measures the attitude's rate over the last 10 s of vehicle time and says
  once when it is below :data:`SLOW_HZ`.
"""

from __future__ import annotations

import collections
from typing import Any

__all__ = ["SLOW_HZ", "STREAMS", "RateWatch", "StreamRequest"]

#: Messages live wind reads (``windval.io.logs.mavlink.MESSAGE_FIELDS``) and their rate:
#: None for the requested rate, a number for a fixed one [Hz].
STREAMS: dict[str, float | None] = {
    "ATTITUDE": None,
    "ATTITUDE_TARGET": None,
    "GLOBAL_POSITION_INT": None,
    "LOCAL_POSITION_NED": None,
    "RC_CHANNELS": None,
    "NAV_CONTROLLER_OUTPUT": 2.0,
    "SYSTEM_TIME": 1.0,
}

#: ArduPilot's data-stream groups holding those messages (``REQUEST_DATA_STREAM``) and their
#: rate: EXTRA1 (ATTITUDE), POSITION (GLOBAL_POSITION_INT, LOCAL_POSITION_NED), RC_CHANNELS,
#: EXTENDED_STATUS (NAV_CONTROLLER_OUTPUT), EXTRA3 (SYSTEM_TIME).
_DATA_STREAMS: dict[str, float | None] = {
    "MAV_DATA_STREAM_EXTRA1": None,
    "MAV_DATA_STREAM_POSITION": None,
    "MAV_DATA_STREAM_RC_CHANNELS": None,
    "MAV_DATA_STREAM_EXTENDED_STATUS": 2.0,
    "MAV_DATA_STREAM_EXTRA3": 1.0,
}

#: Attitude rate below which :class:`RateWatch` speaks [Hz].
SLOW_HZ = 4.0
_WATCH_S = 10.0
_MAV_TYPE_GCS = 6
_MAV_AUTOPILOT_INVALID = 8


def is_vehicle_heartbeat(msg: Any) -> bool:
    """A HEARTBEAT of an autopilot (not of a ground station or a companion program)."""
    return (
        msg.get_type() == "HEARTBEAT"
        and int(msg.type) != _MAV_TYPE_GCS
        and int(msg.autopilot) != _MAV_AUTOPILOT_INVALID
    )


class StreamRequest:
    """Ask a vehicle for :data:`STREAMS` at ``rate_hz``.

    Parameters
    ----------
    mav : pymavlink MAVLink object
        The connection's encoder (``connection.mav``): its ``*_send`` methods are used.
    rate_hz : float
        Rate of the attitude, position, command and RC messages [Hz].

    Examples
    --------
    >>> from pymavlink.dialects.v20 import ardupilotmega as mav2
    >>> class Sink:
    ...     def __init__(self):
    ...         self.frames = []
    ...     def write(self, b):
    ...         self.frames.append(bytes(b))
    >>> sink = Sink()
    >>> req = StreamRequest(mav2.MAVLink(sink, srcSystem=255), 10.0)
    >>> vehicle = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
    >>> frame = vehicle.heartbeat_encode(2, 3, 0, 0, 4).pack(vehicle)  # a quadrotor, ArduPilot
    >>> hb = mav2.MAVLink(None).parse_char(frame)
    >>> print(req.observe(hb, reboots=0))  # doctest: +NORMALIZE_WHITESPACE
    asked system 1 for ATTITUDE, ATTITUDE_TARGET, GLOBAL_POSITION_INT,
    LOCAL_POSITION_NED, RC_CHANNELS at 10 Hz
    >>> len(sink.frames)  # 7 SET_MESSAGE_INTERVAL, 5 REQUEST_DATA_STREAM
    12
    >>> req.observe(hb, reboots=0) is None  # asked once per boot
    True
    """

    def __init__(self, mav: Any, rate_hz: float) -> None:
        if not rate_hz > 0:
            raise ValueError(f"request rate must be positive, got {rate_hz!r}")
        self.mav = mav
        self.rate_hz = float(rate_hz)
        self.target: tuple[int, int] | None = None
        self._asked_at_reboots: int | None = None
        self.sent = 0

    def observe(self, msg: Any, *, reboots: int) -> str | None:
        """Look at one received message; send the requests when they are due.

        Parameters
        ----------
        msg : pymavlink message
        reboots : int
            Reboots counted so far (:attr:`windval.live.LinkStats.reboots`): a new one asks
            again.

        Returns
        -------
        str or None
            A status line when requests were sent.
        """
        if self.target is None:
            if not is_vehicle_heartbeat(msg):
                return None
            self.target = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        if self._asked_at_reboots == reboots:
            return None
        self._asked_at_reboots = reboots
        self._send()
        names = [k for k, v in STREAMS.items() if v is None]
        again = " again (reboot)" if reboots else ""
        return f"asked system {self.target[0]}{again} for {', '.join(names)} at {self.rate_hz:g} Hz"

    def _send(self) -> None:
        from pymavlink.dialects.v20 import ardupilotmega as mav2

        system, component = self.target  # type: ignore[misc]
        for name, fixed in STREAMS.items():
            msg_id = getattr(mav2, f"MAVLINK_MSG_ID_{name}")
            interval_us = 1e6 / (fixed or self.rate_hz)
            self.mav.command_long_send(
                system, component, mav2.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                float(msg_id), float(interval_us), 0, 0, 0, 0, 0,
            )  # fmt: skip
            self.sent += 1
        for name, fixed in _DATA_STREAMS.items():
            rate = int(round(fixed or self.rate_hz))
            self.mav.request_data_stream_send(system, component, getattr(mav2, name), rate, 1)
            self.sent += 1


class RateWatch:
    """The attitude's rate over the last 10 s of vehicle time; one warning when it is slow.

    Examples
    --------
    >>> w = RateWatch()
    >>> lines = [w.observe("ATTITUDE", t * 0.5e6) for t in range(25)]  # 2 Hz for 12 s
    >>> [line.split(":")[0] for line in lines if line]
    ['ATTITUDE arrives at 2.0 Hz (the last 10 s)']
    >>> w.observe("ATTITUDE", 12.5e6) is None  # said once
    True
    """

    def __init__(self, slow_hz: float = SLOW_HZ) -> None:
        self.slow_hz = slow_hz
        self._times: collections.deque[float] = collections.deque()
        self.warned = False
        self.rate_hz: float | None = None
        self._start = 0.0

    def observe(self, kind: str, boot_us: float | None) -> str | None:
        """Count one kept message (its type and vehicle time [µs]); a warning or None."""
        if kind != "ATTITUDE" or boot_us is None:
            return None
        times = self._times
        if not times or boot_us < times[-1]:  # the first, or a reboot: start again
            times.clear()
            self._start = boot_us
        times.append(boot_us)
        while times[0] < boot_us - _WATCH_S * 1e6:
            times.popleft()
        span = boot_us - times[0]
        if boot_us - self._start < 0.95 * _WATCH_S * 1e6 or span <= 0:
            return None
        self.rate_hz = (len(times) - 1) / (span * 1e-6)
        if self.warned or self.rate_hz >= self.slow_hz:
            return None
        self.warned = True
        return (
            f"ATTITUDE arrives at {self.rate_hz:.1f} Hz (the last 10 s): a few lost frames "
            "leave seconds without attitude; ask for 10 Hz (windval live --request-rate 10, "
            "or the autopilot stream rate, ArduPilot SRn_EXTRA1)"
        )
