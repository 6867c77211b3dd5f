"""Where a run's tasks execute: in this process, or on a dask.distributed cluster.

Flights, days, instruments and comparisons are independent tasks (:class:`~.tasks.Job`);
each stage of a run hands its jobs to an executor and waits for all of them. The serial
executor runs them one after the other here; :class:`DaskExecutor` submits them to a
``distributed`` scheduler (an existing one by address, or a ``LocalCluster`` of ``workers``
processes it starts and stops) and gathers their records as they finish. Jobs read and write
files, so every worker must see the run's data and output folders (one machine, or a shared
file system).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import dask
from distributed import Client, LocalCluster, as_completed

from windval.campaign.products import Manifest, Record
from windval.campaign.render import BackgroundFigures, cores
from windval.campaign.tasks import Job, execute
from windval.errors import ConfigError
from windval.simulate.twin.run import serial_tasks

__all__ = ["Executor", "SerialExecutor", "DaskExecutor", "make_executor", "release_memory"]

#: ``progress(description, done, total)``.
Progress = Callable[[str, int, int], None]


def _malloc_trim() -> Callable[[int], int] | None:
    """glibc's ``malloc_trim`` (None elsewhere: musl, macOS, Windows)."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


_TRIM = _malloc_trim()


def release_memory() -> None:
    """Give what the last task freed back to the system: glibc's ``malloc_trim(0)`` (free
    pages inside the heap too), where there is one.

    A serial run does it after each task, so that a season's tasks, one after the other in
    one process, start from the memory the task before left, not from its peak. No full
    garbage collection: ``gc.collect()`` on a campaign's heap cost 0.18 s a call (4.2 of an
    up-to-date reduced day's 7.3 s of CPU, 23 calls), and the collector runs on its own.
    """
    if _TRIM is not None:
        _TRIM(0)


class Executor:
    """Runs a stage's jobs and records their products in the manifest."""

    def __init__(self) -> None:
        self.done = 0
        self.total = 0

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the executor's resources."""

    def map(
        self, fn: Callable[..., Any], common: Sequence[Any], each: Sequence[Sequence[Any]]
    ) -> Iterator[Any]:
        """``fn(*common, *args)`` for each ``args`` of ``each``, the results in order.

        Tasks inside a job (the twin's flights: ``map_tasks`` of
        :func:`~windval.simulate.twin.run.run_twin`); here, one after the other.
        """
        return serial_tasks(fn, common, each)

    def run(
        self,
        jobs: Sequence[Job],
        manifest: Manifest,
        *,
        force: bool = False,
        progress: Progress | None = None,
    ) -> dict[str, Record]:
        """Run every job (skipping up-to-date products); return their records by key.

        Each record is stored in the manifest as soon as its job finishes.
        """
        out = {}
        with self._stage():
            for job, record in self._records(jobs, manifest, force):
                out[job.key] = record
                manifest.put(record)
                self.done += 1
                if progress is not None:
                    what = job.label or job.key
                    if record.status != "made":
                        what += " (up to date)"
                    else:
                        what += f" (made in {record.seconds:.1f} s)"
                    progress(what, self.done, self.total)
        return out

    def _stage(self) -> contextlib.AbstractContextManager[Any]:
        """What a stage runs inside (nothing here)."""
        return contextlib.nullcontext()

    def _records(
        self, jobs: Sequence[Job], manifest: Manifest, force: bool
    ) -> Iterator[tuple[Job, Record]]:
        """Yield each job with its record, as the jobs finish."""
        raise NotImplementedError


class SerialExecutor(Executor):
    """Every job in this process, in order, the memory each freed released after it
    (:func:`release_memory`).

    Parameters
    ----------
    background_figures : bool, optional
        Render the jobs' figures in a second process while the next job runs
        (:class:`~windval.campaign.render.BackgroundFigures`); default: where this process
        may use two cores or more.
    """

    name = "serial"

    def __init__(self, background_figures: bool | None = None) -> None:
        super().__init__()
        if background_figures is None:
            background_figures = cores() >= 2
        self._figures = BackgroundFigures() if background_figures else None

    def close(self) -> None:
        """Stop the figure process, if one was started."""
        if self._figures is not None:
            self._figures.close()

    def _stage(self) -> contextlib.AbstractContextManager[Any]:
        """The stage's figures go to the figure process and are all written at its end."""
        return contextlib.nullcontext() if self._figures is None else self._figures.active()

    def map(
        self, fn: Callable[..., Any], common: Sequence[Any], each: Sequence[Sequence[Any]]
    ) -> Iterator[Any]:
        """As :meth:`Executor.map`, the memory released after each task."""
        for result in serial_tasks(fn, common, each):
            release_memory()
            yield result

    def _records(
        self, jobs: Sequence[Job], manifest: Manifest, force: bool
    ) -> Iterator[tuple[Job, Record]]:
        for job in jobs:
            record = execute(job, manifest.get(job.key), force)
            release_memory()
            yield job, record


class DaskExecutor(Executor):
    """Jobs on a dask.distributed cluster.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``).
    workers : int, optional
        Start a ``LocalCluster`` with this many workers (one thread each).
    processes : bool
        Workers as processes (default) or threads of this process.
    client : distributed.Client, optional
        Use this client (and leave it open).
    """

    name = "dask"

    def __init__(
        self,
        scheduler: str | None = None,
        workers: int | None = None,
        *,
        processes: bool = True,
        client: Client | None = None,
    ) -> None:
        super().__init__()
        self._cluster: LocalCluster | None = None
        self._own = client is None
        if client is not None:
            self.client = client
        elif scheduler is not None:
            self.client = Client(scheduler)
        else:
            # one thread per worker, numba's too (the twin's atmosphere kernel is parallel):
            # N workers then use N cores, not N times numba's pool. Dask sets the BLAS and
            # OpenMP pools of a worker process to one thread before it starts (before any
            # import: the nanny's ``env`` comes too late for numba's import)
            with dask.config.set({"distributed.nanny.pre-spawn-environ.NUMBA_NUM_THREADS": 1}):
                self._cluster = LocalCluster(
                    n_workers=int(workers or 1),
                    threads_per_worker=1,
                    processes=processes,
                    dashboard_address=None,
                )
            self.client = Client(self._cluster)

    @property
    def address(self) -> str:
        """The scheduler's address."""
        return str(self.client.scheduler.address)

    def map(
        self, fn: Callable[..., Any], common: Sequence[Any], each: Sequence[Sequence[Any]]
    ) -> Iterator[Any]:
        """As :meth:`Executor.map`, on the cluster: ``common`` is sent to every worker once
        (the twin's scenario and atmosphere are tens of megabytes), each task is submitted
        at once and the results come back in the order of ``each``."""
        shared = self.client.scatter(list(common), broadcast=True, hash=False) if each else []
        futures = [self.client.submit(fn, *shared, *args, pure=False) for args in each]
        for fut in futures:
            yield fut.result()

    def close(self) -> None:
        if self._own:
            self.client.close()
            if self._cluster is not None:
                self._cluster.close()

    def _records(
        self, jobs: Sequence[Job], manifest: Manifest, force: bool
    ) -> Iterator[tuple[Job, Record]]:
        futures = {
            self.client.submit(
                execute, job, manifest.get(job.key), force, key=f"{job.key}-{id(job)}", pure=False
            ): job
            for job in jobs
        }
        errors: list[BaseException] = []
        for fut in as_completed(futures):
            try:
                record = fut.result()
            except Exception as exc:  # raised once the others have finished and been kept
                errors.append(exc)
                continue
            yield futures[fut], record
        if errors:
            raise errors[0]


def make_executor(
    scheduler: str | None = None,
    workers: int | None = None,
    *,
    client: Any = None,
    processes: bool = True,
) -> Executor:
    """The executor for the runner's options: dask when an address, workers or a client is
    given, else serial."""
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be at least 1, not {workers}")
    if scheduler is None and workers is None and client is None:
        return SerialExecutor()
    return DaskExecutor(scheduler, workers, processes=processes, client=client)
