"""Same seed, same numbers, whatever the state of numba's cache (review finding 14).

The cause measured: numba links a copy of ``wind_point`` into every compiled caller
(``_fly``, ``_wind_points``), and the JIT resolves calls to whichever copy is loaded first:
the standalone one after a cold compile, the caller's own when it comes from the cache.  With
``fastmath`` each copy was optimised in its caller's context and they differed in the last
bits, so a cold first run and later runs wrote different logs (one byte of hover-1805.bin).

The oracle is the twin itself run in another process: in a fresh, warm process the three
copies (direct call, ``Atmosphere.wind``, the flight loop) must give identical bits, and that
process must give the same record as this one (which compiled cold, if it came first).  The
slow test is the review's check: ``windval simulate`` with an empty, then a warm, cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.simulate.twin.reproducible import short_flight
from windval.simulate.twin.flight import COLUMNS

ROOT = Path(__file__).resolve().parents[3]
CAMPAIGN = ROOT / "campaigns" / "kentland-2018.yaml"
WIND = [COLUMNS.index(c) for c in ("wind_n", "wind_e", "wind_d")]


def _fresh_process(out: Path, env: dict[str, str] | None = None) -> dict[str, np.ndarray]:
    subprocess.run(
        [sys.executable, "-m", "tests.simulate.twin.reproducible", str(out)],
        cwd=ROOT,
        env=env,
        check=True,
    )
    with np.load(out) as f:
        return {k: f[k] for k in f.files}


def test_every_compiled_copy_of_the_wind_gives_the_same_bits(tmp_path):
    here = short_flight()  # compiles (cold) or loads the cache, and leaves it warm
    there = _fresh_process(tmp_path / "fresh.npz")
    for name in ("record", "field", "point"):
        np.testing.assert_array_equal(here[name], there[name], err_msg=name, strict=True)
    flown = there["record"][:, WIND]
    np.testing.assert_array_equal(flown, there["field"], err_msg="flown vs field", strict=True)
    np.testing.assert_array_equal(flown, there["point"], err_msg="flown vs point", strict=True)
    assert np.ptp(there["record"][:, COLUMNS.index("pd")]) > 1.0  # it took off


@pytest.mark.slow
def test_a_cold_and_a_warm_cache_write_the_same_files(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    runs = []
    for k in ("cold", "warm"):
        out = tmp_path / k
        subprocess.run(
            [
                str(Path(sys.executable).with_name("windval")),
                "simulate",
                str(CAMPAIGN),
                "--out",
                str(out),
                "--window",
                "18:00-18:20",
                "--only",
                "hover-1805,sonic",
                "-q",
            ],
            env=env,
            check=True,
        )
        runs.append(out)
    raw = sorted(p.relative_to(runs[0]) for p in runs[0].rglob("*") if p.is_file())
    raw = [p for p in raw if p.parts[0] != "truth"]
    assert [p.as_posix() for p in raw] == ["flights/hover-1805.bin", "sonic/sonic_20180605.txt"]
    for p in raw:
        assert (runs[0] / p).read_bytes() == (runs[1] / p).read_bytes(), p
