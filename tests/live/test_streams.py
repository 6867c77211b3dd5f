"""Stream requests and the rate watch, on messages pymavlink encodes and decodes."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav2

from windval.errors import ConfigError
from windval.live.streams import RateWatch, StreamRequest


class _Sink:
    def __init__(self, fail: int = 0) -> None:
        self.frames: list[bytes] = []
        self.fail = fail

    def write(self, b: bytes) -> None:
        if self.fail:
            self.fail -= 1
            raise OSError("network unreachable")
        self.frames.append(bytes(b))


def _heartbeat(system: int, component: int, mav_type: int, autopilot: int):
    sender = mav2.MAVLink(None, srcSystem=system, srcComponent=component)
    frame = sender.heartbeat_encode(mav_type, autopilot, 0, 0, 4).pack(sender)
    return mav2.MAVLink(None).parse_char(frame)


def _decoded(frames: list[bytes]) -> list:
    rx = mav2.MAVLink(None)
    return [rx.parse_char(f) for f in frames]


def test_only_an_autopilot_heartbeat_is_the_target() -> None:
    sink = _Sink()
    req = StreamRequest(mav2.MAVLink(sink, srcSystem=255), 10.0)
    assert req.observe(_heartbeat(255, 190, 6, 8), reboots=0) is None  # a ground station
    assert req.observe(_heartbeat(1, 154, 26, 0), reboots=0) is None  # the gimbal
    assert req.observe(_heartbeat(1, 191, 18, 8), reboots=0) is None  # a companion program
    assert sink.frames == []
    assert req.observe(_heartbeat(1, 1, 2, 3), reboots=0) is not None  # ArduCopter
    msgs = _decoded(sink.frames)
    assert {(m.target_system, m.target_component) for m in msgs} == {(1, 1)}


def test_a_request_the_link_could_not_send_is_sent_at_the_next_message() -> None:
    sink = _Sink(fail=1)
    req = StreamRequest(mav2.MAVLink(sink, srcSystem=255), 10.0)
    hb = _heartbeat(1, 1, 2, 3)
    with pytest.raises(OSError):
        req.observe(hb, reboots=0)
    assert req.observe(hb, reboots=0) is not None
    assert len(_decoded(sink.frames)) == 10


@pytest.mark.parametrize("rate", [0.5, 0.0, -5.0, float("nan"), float("inf")])
def test_a_rate_below_one_hertz_is_refused(rate) -> None:
    with pytest.raises(ConfigError, match="at least 1 Hz"):
        StreamRequest(mav2.MAVLink(_Sink()), rate)


def test_the_watch_is_per_vehicle_and_warns_again_after_a_reboot() -> None:
    w = RateWatch()
    said = []
    for i in range(30):  # two vehicles, interleaved: system 1 at 2 Hz, system 2 at 10 Hz
        for j in range(5):
            said.append(w.observe("ATTITUDE", i * 0.5e6 + j * 0.1e6, 2))
        said.append(w.observe("ATTITUDE", i * 0.5e6, 1))
    lines = [s for s in said if s]
    assert len(lines) == 1 and "2.0 Hz" in lines[0]
    # system 1 reboots (its boot clock starts again), still at 2 Hz: said again
    again = [w.observe("ATTITUDE", i * 0.5e6, 1) for i in range(25)]
    assert sum(1 for s in again if s) == 1


@pytest.mark.parametrize(
    "requested, hz, said",
    [
        (None, 4.0, "below the estimator's 10 Hz"),
        (5.0, 5.0, "below the estimator's 10 Hz"),  # given what was asked: no "not honoured"
        (10.0, 4.0, "although 10 Hz was asked for"),
        (10.0, 10.0, None),
    ],
)
def test_the_note_says_whether_the_vehicle_sends_what_was_asked(requested, hz, said) -> None:
    w = RateWatch(requested_hz=requested)
    lines = [w.observe("ATTITUDE", k * 1e6 / hz) for k in range(int(13 * hz))]
    lines = [s for s in lines if s]
    if said is None:
        assert lines == []
    else:
        assert len(lines) == 1 and said in lines[0] and f"{hz:.1f} Hz" in lines[0]
