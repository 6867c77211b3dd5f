"""windval never writes into its own installed package: numba's cache goes to the user's.

Issue 15: a campaign run left 29 numba cache files in the installed package's ``__pycache__``;
``pip install -e`` later removed the regular install but not those, and the leftover folder
became a namespace package hiding the editable install. The oracle is the file system: after a
function is compiled with ``cache=True`` in a fresh process, its cache files (numba's ``.nbi``
index and ``.nbc`` data) are under the user cache folder and none is under ``windval/``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import windval

PACKAGE = Path(windval.__file__).resolve().parent


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "WINDVAL_CACHE_DIR")}
    env.update(extra)
    return env


def _cache_files(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if p.suffix in (".nbi", ".nbc")]


def _compile_small(env: dict[str, str]) -> str:
    code = (
        "import numpy as np\n"
        "from windval._numba import njit, numba\n"
        "import windval.simulate.twin.dynamics as d\n"
        "q = d.quaternion_from_euler(0.1, 0.2, 0.3)\n"
        "r = np.empty((3, 3))\n"
        "d._rotation(q, r)\n"  # compiles one cache=True function of the package
        "print(numba.config.CACHE_DIR)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return done.stdout.strip()


def test_numba_cache_goes_to_the_user_cache_folder(tmp_path):
    before = set(_cache_files(PACKAGE))
    folder = _compile_small(_env(XDG_CACHE_HOME=str(tmp_path / "xdg")))
    assert Path(folder) == tmp_path / "xdg" / "windval" / "numba"
    assert _cache_files(tmp_path / "xdg"), "the compiled function was not cached"
    assert set(_cache_files(PACKAGE)) == before  # nothing new inside the package


def test_windval_cache_dir_and_numba_cache_dir_are_respected(tmp_path):
    folder = _compile_small(_env(WINDVAL_CACHE_DIR=str(tmp_path / "w")))
    assert Path(folder) == tmp_path / "w" / "numba"
    folder = _compile_small(_env(NUMBA_CACHE_DIR=str(tmp_path / "n")))
    assert Path(folder) == tmp_path / "n"
    assert _cache_files(tmp_path / "n")
