"""Tool: the resident memory of a serial campaign run after each of its tasks.

Run on demand (not part of the test suite)::

    python tests/benchmarks/memory_by_task.py OUT [--days 30] [--window 18:00-18:20]
        [--seed 0] [--twin DIR] [--cache-mb MB] [--trim]

Runs the reduced Kentland campaign of ``tests/campaign/conftest.py`` (published model only,
as ``bench_season.py`` does) over ``--days`` days of the twin into ``OUT``, serially, in this
process, and prints after each task (the runner's progress callback, the twin's own steps
included) the resident set (``VmRSS``) and the peak resident set since the previous task
(``VmHWM``, reset after each task through ``/proc/self/clear_refs``, Linux), in GB, then the
task that reached the run's peak. ``--twin DIR`` reuses the twin of an earlier run's output
folder (copied, with its manifest record), so the run is the rest alone. Experiments:
``--cache-mb`` sets the read cache's budget (``windval.campaign.reads.CACHE_BYTES``; the
largest dataset kept stays ``LARGEST_KEPT`` unless the budget is smaller; 0 keeps
nothing), ``--trim`` runs ``gc.collect()`` and glibc's
``malloc_trim(0)`` after every task.
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import json
import re
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _status() -> tuple[float, float]:
    """(VmRSS, VmHWM) of this process [GB]."""
    text = Path("/proc/self/status").read_text()
    rss, hwm = (int(re.search(rf"{k}:\s+(\d+)", text).group(1)) for k in ("VmRSS", "VmHWM"))
    return rss / 1024**2, hwm / 1024**2


def _reset_peak() -> None:
    Path("/proc/self/clear_refs").write_text("5")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out", type=Path)
    parser.add_argument("--days", type=int, default=30)
    parser.add_argument("--window", default="18:00-18:20")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--twin", type=Path, default=None)
    parser.add_argument("--cache-mb", type=float, default=None)
    parser.add_argument("--trim", action="store_true")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    import windval.campaign
    import windval.campaign.reads

    if args.cache_mb is not None:
        windval.campaign.reads.CACHE_BYTES = int(args.cache_mb * 2**20)
        reads = windval.campaign.reads
        reads.LARGEST_KEPT = min(reads.LARGEST_KEPT, reads.CACHE_BYTES) or -1
    libc = ctypes.CDLL("libc.so.6") if args.trim else None
    from tests.campaign.conftest import reduced_kentland

    args.out.mkdir(parents=True, exist_ok=True)
    path = reduced_kentland(args.out, models=["published"])
    run_dir = args.out / "run"
    if args.twin is not None:
        if run_dir.exists():
            shutil.rmtree(run_dir)
        run_dir.mkdir()
        shutil.copytree(args.twin / "twin", run_dir / "twin")
        manifest = json.loads((args.twin / "manifest.json").read_text())
        manifest["products"] = [p for p in manifest["products"] if p["key"] == "twin"]
        (run_dir / "manifest.json").write_text(json.dumps(manifest))
    rows: list[tuple[str, float, float]] = []

    def progress(what: str, done: int, total: int) -> None:
        if libc is not None:
            gc.collect()
            libc.malloc_trim(0)
        rss, hwm = _status()
        rows.append((what, rss, hwm))
        print(f"{rss:6.3f} GB  peak {hwm:6.3f} GB  {what}", flush=True)
        _reset_peak()

    rss, _ = _status()
    print(f"{rss:6.3f} GB  (imports done)", flush=True)
    _reset_peak()
    start, end = args.window.split("-")
    windval.campaign.run(
        path, run_dir, window=(start, end), days=args.days, seed=args.seed, progress=progress
    )
    what, _, hwm = max(rows, key=lambda r: r[2])
    print(f"\nthe run's peak: {hwm:.3f} GB, in: {what}")


if __name__ == "__main__":
    main()
