"""A one-minute excerpt of the real 2018-09-25 tlog, written as a tlog (never copied in)."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from windval.live.replay import tlog_frames

TLOG = "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-25.tlog"


def write_tlog(path: Path, frames: list[tuple[float, bytes]]) -> Path:
    """Frames as a telemetry log: 8-byte big-endian µs reception time, then the frame."""
    with path.open("wb") as fh:
        for t, frame in frames:
            fh.write(struct.pack(">Q", int(round(t * 1e6))) + frame)
    return path


@pytest.fixture(scope="session")
def excerpt_frames(samples) -> list[tuple[float, bytes]]:
    frames = tlog_frames(samples / TLOG)
    t0 = frames[0][0]
    return [f for f in frames if 420.0 <= f[0] - t0 < 480.0]  # in the air, one minute


@pytest.fixture(scope="session")
def excerpt(excerpt_frames, tmp_path_factory) -> Path:
    return write_tlog(tmp_path_factory.mktemp("live") / "excerpt.tlog", excerpt_frames)
