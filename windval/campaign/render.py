"""A campaign's figures written to files: here, or in a second process while a serial run
goes on.

Rendering is the largest single cost of a campaign's validation (the Kentland day's 52
figures took about 0.3-0.45 s each, a sixth of the serial run; docs/performance.md). A
serial run uses one core, so :class:`BackgroundFigures` renders them on another: every figure
a job makes goes, pickled, to one worker process, which renders and writes it atomically
while the run computes the next one. A stage waits for its figures before it ends
(:meth:`BackgroundFigures.active`), so a later stage, the report and the manifest's
up-to-date check find every figure file a job recorded. A figure unpickled in the worker
renders the same bytes (checked on the Kentland window's figures; a test checks it).

:func:`write_figure` is the one way a campaign job writes a figure: to the active
background renderer when there is one, else rendered here. A dask run's jobs render where
they run (the workers already use every core).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import pickle
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from windval.campaign.figures import figure_bytes
from windval.io.atomic import write_bytes

__all__ = ["BackgroundFigures", "write_figure"]

_ACTIVE: BackgroundFigures | None = None


def _render_file(blob: bytes, path: str, fmt: str, dpi: int) -> str:
    """In the worker: unpickle, render, write atomically."""
    write_bytes(path, figure_bytes(pickle.loads(blob), fmt, dpi))
    return path


def write_figure(path: str | os.PathLike[str], fig: Any, fmt: str, dpi: int) -> Path:
    """Render ``fig`` to ``path`` (PNG or SVG, written atomically).

    In the background when a :class:`BackgroundFigures` is active (the file then exists
    when its stage ends), else here.

    Parameters
    ----------
    path : path-like
    fig : matplotlib.figure.Figure
    fmt : {"png", "svg"}
    dpi : int

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile
    >>> from matplotlib.figure import Figure
    >>> fig = Figure(figsize=(2, 1))
    >>> _ = fig.add_subplot().plot([0, 1], [1, 0])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_figure(Path(tmp) / "line.png", fig, "png", 50)
    ...     out.read_bytes()[:4]
    b'\\x89PNG'
    """
    path = Path(path)
    if _ACTIVE is not None:
        _ACTIVE.submit(fig, path, fmt, dpi)
        return path
    return write_bytes(path, figure_bytes(fig, fmt, dpi))


def _context() -> multiprocessing.context.BaseContext:
    """A fork server where there is one (its children fork from a clean process that has
    imported matplotlib once: no threads copied, no import per run), else spawn."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["windval.campaign.figures"])
        return ctx
    return multiprocessing.get_context("spawn")


class BackgroundFigures:
    """One worker process that renders and writes figures while the caller goes on.

    The process starts at the first figure (a stage without figures starts nothing) and
    stops at :meth:`close`.
    """

    def __init__(self) -> None:
        self._pool: ProcessPoolExecutor | None = None
        self._pending: list[tuple[Path, Future]] = []

    def submit(self, fig: Any, path: Path, fmt: str, dpi: int) -> None:
        """Queue one figure (pickled now: the caller may change or drop it after)."""
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=_context())
        blob = pickle.dumps(fig, protocol=pickle.HIGHEST_PROTOCOL)
        self._pending.append((path, self._pool.submit(_render_file, blob, str(path), fmt, dpi)))

    def drain(self) -> None:
        """Wait for every queued figure; the first failure is raised with its file."""
        pending, self._pending = self._pending, []
        error: BaseException | None = None
        for path, fut in pending:
            try:
                fut.result()
            except Exception as exc:  # a rendering bug: say which figure
                if error is None:
                    error = RuntimeError(f"rendering {path}: {exc!r}")
        if error is not None:
            raise error

    @contextlib.contextmanager
    def active(self) -> Iterator[BackgroundFigures]:
        """Send :func:`write_figure`'s figures here inside the block; wait for them at its
        end (not after an error: :meth:`close` then stops the process)."""
        global _ACTIVE
        previous, _ACTIVE = _ACTIVE, self
        try:
            yield self
            self.drain()
        finally:
            _ACTIVE = previous

    def close(self) -> None:
        """Stop the worker. A stage has waited for its figures already; what is still
        queued here comes from a stage that failed, and is let go."""
        pool, self._pool = self._pool, None
        self._pending = []
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


def cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1
