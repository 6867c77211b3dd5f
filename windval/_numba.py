"""numba, with its on-disk cache in the user's cache folder.

windval never writes into its own installed package. numba's ``cache=True`` writes compiled
functions beside their source (``__pycache__``) unless ``NUMBA_CACHE_DIR`` names another
folder; left there, the files outlive ``pip uninstall`` and turn the leftover folder into a
namespace package that hides a later editable install. Every windval module that compiles
with numba imports it from here, so the cache goes to

- ``$NUMBA_CACHE_DIR`` when the user set it (respected as given), else
- ``$WINDVAL_CACHE_DIR/numba`` when set, else
- the platform's user cache folder (``platformdirs.user_cache_dir("windval")``, e.g.
  ``~/.cache/windval/numba`` on Linux) under ``numba/``.

numba keeps one sub-folder per source folder, so a regular and an editable install of the
same version never share compiled files.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["cache_dir", "njit", "numba", "prange"]


def cache_dir() -> Path:
    """The folder windval's caches live in (created on first use by whoever writes there).

    Returns
    -------
    pathlib.Path
        ``$WINDVAL_CACHE_DIR`` when set, else the platform's user cache folder for windval.

    Examples
    --------
    >>> cache_dir().name in ("windval", "Cache") or "WINDVAL_CACHE_DIR" in os.environ
    True
    """
    given = os.environ.get("WINDVAL_CACHE_DIR")
    if given:
        return Path(given).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("windval", appauthor=False))


def _configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    folder = str(cache_dir() / "numba")
    os.environ["NUMBA_CACHE_DIR"] = folder
    loaded = sys.modules.get("numba.core.config")
    if loaded is not None:  # numba imported before windval: its config was read already
        loaded.CACHE_DIR = folder


_configure()

import numba  # noqa: E402  (after the cache folder is set)
from numba import njit, prange  # noqa: E402
