"""A tlog with many bit flips is read in work linear in its size (issue 15).

pymavlink's time-stamp scan after a damaged frame read byte by byte to the end of the file,
and its indexed reader seeks back after each damaged frame: a 1.2 MB tlog with 10,000 bit
flips read more than 5 minutes (3-5 s undamaged). The test counts the bytes pymavlink
reads from the file (no timing): at most a few times the file's size, and it stops the read
as soon as that is exceeded, so the quadratic behaviour fails fast instead of hanging.
"""

from __future__ import annotations

import random

import pytest

from windval.io.logs.tlog import TIMESTAMP_SCAN_LIMIT, tlog_streams

T0917 = "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-17.tlog"


class _Counted:
    """A file object that counts the bytes read through it and refuses more than ``cap``."""

    def __init__(self, fh, cap: int) -> None:
        self._fh, self.cap, self.read_bytes = fh, cap, 0

    def read(self, n: int = -1) -> bytes:
        data = self._fh.read(n)
        self.read_bytes += len(data)
        if self.read_bytes > self.cap:
            raise AssertionError(f"read {self.read_bytes} bytes: more than {self.cap}")
        return data

    def __getattr__(self, name: str):
        return getattr(self._fh, name)


def _flipped(data: bytes, flips: int, seed: int) -> bytes:
    out = bytearray(data)
    rng = random.Random(seed)
    for _ in range(flips):
        i = rng.randrange(len(out))
        out[i] ^= 1 << rng.randrange(8)
    return bytes(out)


@pytest.mark.parametrize("flips", [0, 10_000])
def test_damaged_tlog_is_read_in_linear_work(samples, tmp_path, monkeypatch, flips):
    from pymavlink import mavutil

    data = (samples / T0917).read_bytes()
    path = tmp_path / "damaged.tlog"
    path.write_bytes(_flipped(data, flips, seed=15))
    cap = 3 * len(data)
    opened: list[_Counted] = []
    init = mavutil.mavmmaplog.__init__

    def counted_init(self, *args, **kwargs):
        init(self, *args, **kwargs)
        self.f = _Counted(self.f, cap)
        opened.append(self.f)

    monkeypatch.setattr(mavutil.mavmmaplog, "__init__", counted_init)
    streams = tlog_streams(path)
    assert len(opened) == 1
    assert opened[0].read_bytes <= cap
    assert len(streams.streams["attitude"]) > 0
    resync = [n for n in streams.report.notes if n.startswith("time stamp resynchronised")]
    if flips:
        assert streams.report.dropped["MAVLink frame with a bad checksum (skipped)"] > 1000
        assert resync and f"at most {TIMESTAMP_SCAN_LIMIT} each" in resync[0]
    else:
        assert not resync
