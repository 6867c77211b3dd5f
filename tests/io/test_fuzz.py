"""Fuzz the readers and the file commands with damaged real samples (issue 15).

A seeded mutator damages the real sample files (bit flips, truncation, numbers scaled x1000
or negated, years 9999, NaN/inf, duplicated lines) and every damaged file goes through its
reader and through ``windval convert``, ``info`` (and ``estimate`` for flight logs), in
process. The exit-status contract: 0 only with sane values (wind speeds within the
instrument descriptor's bounds, times within its era), 2 with one line of message, never 1
(internal error), never a hang (each command is stopped after ``HANG_S`` seconds).
The cases are fixed (seeded) and few: about 30 s in all on an idle core.
"""

from __future__ import annotations

import contextlib
import json
import random
import re
import signal
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from tests.conftest import SAMPLES
from windval.cli import main
from windval.config.instruments import Bounds, load_descriptor
from windval.errors import WindvalError
from windval.io.bounds import LOG_BOUNDS, era
from windval.io.registry import read

#: Seconds after which a command counts as hung.
HANG_S = 30

SEED = 20261223

#: Longer samples are cut to their first lines (whole lines, about this many bytes).
HEAD_BYTES = 40_000

#: Sample (under ../shared/samples), its descriptor (None: a flight log), reader options.
FILES: dict[str, tuple[str, str | None, list[str]]] = {
    "gill": ("gill_windsonic/ncas_cvao_sonic_2017-08-30.txt", "gill-windsonic", []),
    "mini": (
        "asc_sodar/asc_minisodar_realtime_WHPS_20140302_0015-0030.txt",
        "asc-minisodar",
        ["--utc-offset", "-5"],
    ),
    "sdr": ("asc_sodar/valcex_primet_test_reduced.sdr", "asc-4000i-lr-sodar", []),
    "remtech": ("remtech_sodar/niwe_20231207.dat", "remtech-pa0-sr-sodar", ["--utc-offset", "8"]),
    "csv": ("uas/crowe2020_solo_sonic/data_032620-concat-solo.csv", None, []),
}

_NUMBER = re.compile(rb"(?<![\w.])[+-]?\d+\.\d+")
_YEAR = re.compile(rb"(?<!\d)(19[89]\d|20[0-3]\d)(?=[-/])|(?<=/)(19[89]\d|20[0-3]\d)(?!\d)")


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True)


def _some(rng: random.Random, items: list, share: float) -> set[int]:
    return {i for i in range(len(items)) if rng.random() < share}


def bit_flips(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(max(1, len(out) // 2000)):
        i = rng.randrange(len(out))
        out[i] ^= 1 << rng.randrange(8)
    return bytes(out)


def truncate(data: bytes, rng: random.Random) -> bytes:
    return data[: rng.randrange(1, len(data))]


def _numbers(data: bytes, rng: random.Random, change: Callable[[bytes], bytes]) -> bytes:
    lines = _lines(data)
    picked = _some(rng, lines, 0.3)
    return b"".join(
        _NUMBER.sub(lambda m: change(m.group()), line) if i in picked else line
        for i, line in enumerate(lines)
    )


def scaled(data: bytes, rng: random.Random) -> bytes:
    return _numbers(data, rng, lambda x: b"%.1f" % (float(x) * 1000))


def negated(data: bytes, rng: random.Random) -> bytes:
    return _numbers(data, rng, lambda x: x[1:] if x[:1] == b"-" else b"-" + x.lstrip(b"+"))


def not_finite(data: bytes, rng: random.Random) -> bytes:
    tokens = [b"NaN", b"inf", b"-inf", b"1e308", b"nan"]
    return _numbers(data, rng, lambda x: rng.choice(tokens))


def year_9999(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    picked = _some(rng, lines, 0.5)
    return b"".join(
        _YEAR.sub(b"9999", line) if i in picked else line for i, line in enumerate(lines)
    )


def duplicated(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    out = []
    for line in lines:
        out.append(line)
        if rng.random() < 0.2:
            out.append(line)
    return b"".join(out)


MUTATORS = [bit_flips, truncate, scaled, negated, not_finite, year_9999, duplicated]

#: Three mutators per file: bit flips, and two others in turn (each used at least once).
CASES = [
    (f, m)
    for i, f in enumerate(FILES)
    for m in (bit_flips, MUTATORS[1 + (2 * i) % 6], MUTATORS[1 + (2 * i + 1) % 6])
]


class _Hang(BaseException):
    """Raised in the main thread when a command runs longer than ``HANG_S``."""


@contextlib.contextmanager
def _deadline(what: str) -> Iterator[None]:
    def alarm(signum, frame):
        raise _Hang(f"{what} still running after {HANG_S} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, HANG_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _check_times(times: np.ndarray, bounds: Bounds, what: str) -> None:
    lo, hi = era(bounds)
    t = np.asarray(times, dtype="datetime64[ns]")
    t = t[~np.isnat(t)]
    assert ((t >= lo) & (t < hi)).all(), f"{what}: time outside the era: {t.min()} .. {t.max()}"


def _check_speeds(ds: xr.Dataset, bounds: Bounds, what: str) -> None:
    lo, hi = bounds.wind_speed_m_s
    for name, var in ds.data_vars.items():
        if var.attrs.get("standard_name") == "wind_speed" and var.dtype.kind == "f":
            x = var.values[np.isfinite(var.values)]
            assert ((x >= lo) & (x <= hi)).all(), f"{what}: {name} {x.min()} .. {x.max()}"
        if var.attrs.get("standard_name") == "wind_from_direction" and var.dtype.kind == "f":
            x = var.values[np.isfinite(var.values)]
            assert ((x >= 0) & (x <= 360)).all(), f"{what}: {name} {x.min()} .. {x.max()}"


def _run(args: list[str], capsys) -> tuple[int, str, str]:
    capsys.readouterr()
    with _deadline(" ".join(args[:1])):
        status = main(args)
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize(("name", "mutate"), CASES, ids=[f"{f}-{m.__name__}" for f, m in CASES])
def test_damaged_sample_keeps_the_exit_status_contract(name, mutate, tmp_path, capsys):
    if not SAMPLES.is_dir():
        pytest.skip(f"real sample files not found at {SAMPLES} (../shared/samples)")
    sample, instrument, options = FILES[name]
    rng = random.Random(f"{SEED}-{name}-{mutate.__name__}")
    data = (SAMPLES / sample).read_bytes()
    if len(data) > HEAD_BYTES:  # the first lines of a long record: as real, and fast
        data = data[: data.index(b"\n", HEAD_BYTES) + 1]
    damaged = tmp_path / f"damaged{Path(sample).suffix}"
    damaged.write_bytes(mutate(data, rng))
    bounds = load_descriptor(instrument).bounds if instrument else LOG_BOUNDS
    # the reader itself: a dataset or streams, or a windval error, nothing else
    reader_options = {"utc_offset": float(options[1])} if options else {}
    with _deadline("read"), contextlib.suppress(WindvalError):
        read(damaged, **reader_options)
    commands = [
        ["info", "--json"],
        ["convert", "-o", str(tmp_path / "converted.nc")],
    ]
    if instrument is None:
        commands.append(["estimate", "-o", str(tmp_path / "estimate.nc")])
    for command in commands:
        what = f"{name}/{mutate.__name__}: windval {command[0]}"
        status, out, err = _run([*command, *options, str(damaged)], capsys)
        assert status in (0, 2), f"{what}: exit {status}: {err.strip()}"
        if status == 2:
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("windval: error:"), f"{what}: {err}"
            continue
        if command[0] == "info":
            t = json.loads(out)["time"]
            if t:
                _check_times(np.array([t["start"][:26], t["end"][:26]]), bounds, what)
            continue
        with xr.open_dataset(command[2]) as ds:
            ds.load()
        if "time" in ds.coords:
            _check_times(ds["time"].values, bounds, what)
        _check_speeds(ds, bounds if instrument else Bounds(wind_speed_m_s=(0, 100)), what)
