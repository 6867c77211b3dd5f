"""The telemetry rates live wind needs: asked of the autopilot, and watched.

A ground link often carries the attitude at 1-4 Hz (ArduPilot's ``SRn_EXTRA1`` default is
4 Hz, some radios are set lower). The state's gap rule (:func:`windval.state.build.long_gaps`)
blanks an interval longer than 0.5 s and than three typical intervals, so at 1.5 Hz two lost
frames leave seconds without attitude, while at 10 Hz it takes five in a row
(``docs/live.md``, measured). Two pieces:

* :class:`StreamRequest` asks the vehicle for the messages of :data:`STREAMS` when its
  autopilot's first heartbeat arrives and again after each reboot: first
  ``REQUEST_DATA_STREAM`` for ArduPilot's groups holding the attitude, position and RC
  messages (what older ArduPilot understands; ArduPilot applies it to every message of the
  group, in whole hertz, and may save it in its ``SRn_*`` parameters), then one
  ``MAV_CMD_SET_MESSAGE_INTERVAL`` per message (ArduPilot 4, PX4; not saved), which sets the
  exact rate last. Off unless asked (``windval live --request-rate HZ``): another ground
  station on the same vehicle may have set rates of its own.
* :class:`RateWatch` measures the attitude's rate (the median interval over the last 10 s of
  vehicle time, so that one dropout does not read as a slow stream) and says once per vehicle
  and boot when it is below :data:`SLOW_HZ`.
"""

from __future__ import annotations

import collections
import math
from typing import Any

import numpy as np

from windval.errors import ConfigError
from windval.io.logs.mavlink import vehicle_heartbeats

__all__ = ["SLOW_HZ", "STREAMS", "RateWatch", "StreamRequest", "is_vehicle_heartbeat"]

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

#: ArduPilot's data-stream groups of the messages at the requested rate
#: (``REQUEST_DATA_STREAM``): EXTRA1 (ATTITUDE), POSITION (GLOBAL_POSITION_INT,
#: LOCAL_POSITION_NED), RC_CHANNELS. The groups of NAV_CONTROLLER_OUTPUT and SYSTEM_TIME
#: (EXTENDED_STATUS, EXTRA3) are left alone: a group rate would change every other message
#: in them (SYS_STATUS, GPS_RAW_INT, the battery ...).
_DATA_STREAMS = (
    "MAV_DATA_STREAM_EXTRA1",
    "MAV_DATA_STREAM_POSITION",
    "MAV_DATA_STREAM_RC_CHANNELS",
)

#: Attitude rate below which :class:`RateWatch` speaks [Hz]: below the estimator's 10-Hz
#: grid, with room for a 10-Hz stream's jitter. Measured (docs/live.md, 10 % of the frames
#: lost, two twin hovers, 10 seeds each): 60-s means within 0.02 m/s of the lossless run at
#: 10 Hz, up to 0.16 m/s at 4-5 Hz and 0.2 m/s at 2 Hz (ArduPilot's default is 4 Hz).
SLOW_HZ = 8.0
_WATCH_S = 10.0
_MAV_COMP_ID_AUTOPILOT1 = 1


def is_vehicle_heartbeat(msg: Any) -> bool:
    """Whether a message is the HEARTBEAT of an autopilot.

    Parameters
    ----------
    msg : pymavlink message

    Returns
    -------
    bool
        True for a HEARTBEAT from component 1 (``MAV_COMP_ID_AUTOPILOT1``, where ArduPilot
        and PX4 run; a gimbal, camera or companion program sends from its own component)
        that the telemetry-log reader takes for a vehicle's
        (:func:`windval.io.logs.mavlink.vehicle_heartbeats`).
    """
    return (
        msg.get_type() == "HEARTBEAT"
        and int(msg.get_srcComponent()) == _MAV_COMP_ID_AUTOPILOT1
        and bool(vehicle_heartbeats(int(msg.type), int(msg.autopilot), _MAV_COMP_ID_AUTOPILOT1))
    )


class StreamRequest:
    """Ask a vehicle for :data:`STREAMS` at ``rate_hz``.

    The vehicle is the sender of the first autopilot heartbeat (:func:`is_vehicle_heartbeat`);
    it is asked then and again after each reboot the link counts. A request that could not be
    sent (an ``OSError`` of the link) is tried again at the next message.

    Parameters
    ----------
    mav : pymavlink MAVLink object
        The connection's encoder (``connection.mav``): its ``*_send`` methods are used.
    rate_hz : float
        Rate of the attitude, position, command and RC messages [Hz], at least 1 (the
        data-stream requests are in whole hertz, and 0 there means stop).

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
    LOCAL_POSITION_NED, RC_CHANNELS at 10 Hz (NAV_CONTROLLER_OUTPUT 2 Hz, SYSTEM_TIME 1 Hz)
    >>> len(sink.frames)  # 3 REQUEST_DATA_STREAM, then 7 SET_MESSAGE_INTERVAL
    10
    >>> req.observe(hb, reboots=0) is None  # asked once per boot
    True
    """

    def __init__(self, mav: Any, rate_hz: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz >= 1.0):
            raise ConfigError(f"request rate must be at least 1 Hz, got {rate_hz!r}")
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

        Raises
        ------
        OSError
            When the link cannot send (the next call tries again).
        """
        if self.target is None:
            if not is_vehicle_heartbeat(msg):
                return None
            self.target = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        if self._asked_at_reboots == reboots:
            return None
        self._send()
        self._asked_at_reboots = reboots
        names = [k for k, v in STREAMS.items() if v is None]
        fixed = ", ".join(f"{k} {v:g} Hz" for k, v in STREAMS.items() if v is not None)
        again = " again (reboot)" if reboots else ""
        return (
            f"asked system {self.target[0]}{again} for {', '.join(names)} at "
            f"{self.rate_hz:g} Hz ({fixed})"
        )

    def _send(self) -> None:
        from pymavlink.dialects.v20 import ardupilotmega as mav2

        system, component = self.target  # type: ignore[misc]
        # the groups first: ArduPilot sets every message of a group to its rate, and the
        # message intervals after them set the exact rates where the autopilot knows them
        group_rate = int(math.ceil(self.rate_hz))
        for name in _DATA_STREAMS:
            self.mav.request_data_stream_send(system, component, getattr(mav2, name), group_rate, 1)
            self.sent += 1
        for name, fixed in STREAMS.items():
            msg_id = getattr(mav2, f"MAVLINK_MSG_ID_{name}")
            interval_us = 1e6 / (fixed or self.rate_hz)
            self.mav.command_long_send(
                system, component, mav2.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                float(msg_id), float(interval_us), 0, 0, 0, 0, 0,
            )  # fmt: skip
            self.sent += 1


class RateWatch:
    """The attitude's rate over the last 10 s of vehicle time; a warning when it is slow.

    The rate is one over the median interval between a vehicle's ATTITUDE messages in the
    last 10 s (a dropout in an otherwise fast stream leaves it fast), taken once 10 s of the
    stream have been seen; each vehicle (MAVLink system) is watched on its own and warned of
    once per boot (an autopilot that restarts has its own rates again).

    Parameters
    ----------
    slow_hz : float
        The rate below which it warns [Hz].
    requested_hz : float, optional
        The rate asked of the vehicle (:class:`StreamRequest`): below 0.8 of it, the
        warning says the request was not honoured instead of advising it.

    Examples
    --------
    >>> w = RateWatch()
    >>> lines = [w.observe("ATTITUDE", t * 0.5e6) for t in range(25)]  # 2 Hz for 12 s
    >>> [line.split(",")[0] for line in lines if line]
    ['ATTITUDE arrives at 2.0 Hz (the last 10 s)']
    >>> w.observe("ATTITUDE", 12.5e6) is None  # said once
    True
    >>> fast = RateWatch()
    >>> times = [t * 0.1e6 for t in range(50)] + [t * 0.1e6 for t in range(140, 200)]
    >>> [fast.observe("ATTITUDE", t) for t in times].count(None) == len(times)  # a 9-s gap
    True
    >>> fast.rate_hz
    10.0
    """

    def __init__(self, slow_hz: float = SLOW_HZ, requested_hz: float | None = None) -> None:
        self.slow_hz = slow_hz
        self.requested_hz = requested_hz
        self._times: dict[int, collections.deque[float]] = {}
        self._start: dict[int, float] = {}
        self._warned: set[int] = set()
        self.rate_hz: float | None = None

    def observe(self, kind: str, boot_us: float | None, system: int = 1) -> str | None:
        """Count one kept message.

        Parameters
        ----------
        kind : str
            Message type (only ATTITUDE counts).
        boot_us : float or None
            Its vehicle time [µs since boot].
        system : int
            The MAVLink system that sent it.

        Returns
        -------
        str or None
            The warning, the first time a vehicle's attitude is slower than ``slow_hz``.
        """
        if kind != "ATTITUDE" or boot_us is None:
            return None
        times = self._times.setdefault(system, collections.deque())
        if not times or boot_us < times[-1]:  # the first, or a reboot: start again
            times.clear()
            self._start[system] = boot_us
            self._warned.discard(system)
        times.append(boot_us)
        while times[0] < boot_us - _WATCH_S * 1e6:
            times.popleft()
        if boot_us - self._start[system] < 0.95 * _WATCH_S * 1e6 or len(times) < 2:
            return None
        interval = float(np.median(np.diff(np.asarray(times))))
        if not interval > 0:
            return None
        self.rate_hz = 1e6 / interval
        if system in self._warned or self.rate_hz >= self.slow_hz:
            return None
        self._warned.add(system)
        if self.requested_hz is not None and self.rate_hz < 0.8 * self.requested_hz:
            return (
                f"ATTITUDE arrives at {self.rate_hz:.1f} Hz (the last 10 s) although "
                f"{self.requested_hz:g} Hz was asked for: the vehicle or the link did not "
                "honour it (a request that did not reach the vehicle, an autopilot that takes "
                "neither command, or a radio whose bandwidth caps the rate)"
            )
        return (
            f"ATTITUDE arrives at {self.rate_hz:.1f} Hz (the last 10 s), below the "
            "estimator's 10 Hz: lost frames move the wind (60-s means by up to 0.2 m/s with "
            "10 % lost, measured at 2-5 Hz; 0.02 at 10 Hz); ask for 10 Hz (windval live "
            "--request-rate 10, or the autopilot stream rate, ArduPilot SRn_EXTRA1)"
        )
