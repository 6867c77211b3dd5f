"""Benchmark: a campaign over many days of the twin (``windval campaign --days N``).

Run on demand (not part of the test suite)::

    python tests/benchmarks/bench_season.py [--days 1 10 30] [--window 18:00-18:20]
        [--workers 2] [--out DIR] [--seed 0]

Each run is the reduced Kentland campaign of ``tests/campaign/conftest.py`` (published model
only, so no identification flights) over N days of the twin, on the same reduced day every
day (``--window``: by default 18:00-18:20, one hover a day, 20 minutes of the sonic and the two
SoDARs), from an empty folder, in a fresh process of its own, so that its peak memory
(``ru_maxrss``) is its own.  Printed per N: wall time, CPU time (user + system, the process
and its children), peak memory, and the task time of the twin and of the rest; then the
ratios against the one-day run, the peer measured in the same session:

* peak memory within 1.2x of the one-day run (memory does not grow with days);
* time linear in days: the cost of each added day (CPU and wall) between consecutive N,
  the last interval's within 20 % of the first's (a run's fixed cost, imports, numba and
  the report, is not per day);
* the largest N again on a local dask cluster of ``--workers`` workers and of one worker,
  the twin reused: the speed-up (target at least 1.6x with 2 workers on two cores).

On a shared machine wall times (and so the speed-up) are unreliable; CPU time and memory
are not: say which you quote.
"""

from __future__ import annotations

import argparse
import itertools
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MEMORY_RATIO = 1.2
LINEAR_TOLERANCE = 0.2
SPEEDUP_TARGET = 1.6


def _usage() -> tuple[float, float, float]:
    """CPU seconds of this process and its children; peak RSS [GB] of this process and of
    the largest child."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
    return cpu, me.ru_maxrss / 1024**2, kids.ru_maxrss / 1024**2


def one(args: argparse.Namespace) -> None:
    """One run in this process; prints its measurements as one JSON line."""
    sys.path.insert(0, str(ROOT))
    import windval.campaign
    from tests.campaign.conftest import reduced_kentland

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = reduced_kentland(out.parent if args.reuse else out, models=["published"])
    start, end = args.window.split("-")
    t0 = time.perf_counter()
    run = windval.campaign.run(
        path,
        out / "run",
        window=(start, end),
        days=args.one,
        seed=args.seed,
        workers=args.workers,
    )
    wall = time.perf_counter() - t0
    cpu, peak, child = _usage()
    twin = run.records["twin"].seconds if run.records["twin"].status == "made" else 0.0
    made = sum(r.seconds for k, r in run.records.items() if k != "twin" and r.status == "made")
    print(
        json.dumps(
            {
                "days": args.one,
                "workers": args.workers,
                "flights": len(run.plan.flights),
                "wall_s": wall,
                "cpu_s": cpu,
                "peak_gb": peak,
                "largest_child_gb": child,
                "twin_s": twin,
                "tasks_s": made,
            }
        )
    )


def _spawn(days: int, out: Path, args: argparse.Namespace, workers: int | None = None) -> dict:
    cmd = [sys.executable, __file__, "--one", str(days), "--out", str(out)]
    cmd += ["--window", args.window, "--seed", str(args.seed)]
    if workers is not None:
        cmd += ["--workers", str(workers), "--reuse"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        sys.exit(f"run of {days} day(s) failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _reuse_twin(source: Path, target: Path) -> None:
    """A fresh output folder holding only ``source``'s twin (and its manifest record)."""
    if target.exists():
        shutil.rmtree(target)
    (target / "run").mkdir(parents=True)
    shutil.copytree(source / "run" / "twin", target / "run" / "twin")
    manifest = json.loads((source / "run" / "manifest.json").read_text())
    manifest["products"] = [p for p in manifest["products"] if p["key"] == "twin"]
    (target / "run" / "manifest.json").write_text(json.dumps(manifest))
    shutil.copy(source / "kentland-reduced.yaml", target.parent / "kentland-reduced.yaml")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--days", type=int, nargs="+", default=[1, 10, 30])
    parser.add_argument("--window", default="18:00-18:20")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--reuse", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        args.workers = args.workers if args.reuse else None
        one(args)
        return
    base = args.out or Path(tempfile.mkdtemp(prefix="bench-season-"))
    days = sorted(set([1, *args.days]))
    results = {}
    for n in days:
        results[n] = _spawn(n, base / f"days-{n}", args)
        r = results[n]
        print(
            f"{n:>3} day(s), {r['flights']:>3} flights, serial: wall {r['wall_s']:7.1f} s, "
            f"CPU {r['cpu_s']:7.1f} s, peak {r['peak_gb']:.3f} GB "
            f"(twin {r['twin_s']:.1f} s, other tasks {r['tasks_s']:.1f} s)",
            flush=True,
        )
    ref = results[1]
    print("\nagainst the one-day run (the peer of this session):")
    for n in days[1:]:
        mem = results[n]["peak_gb"] / ref["peak_gb"]
        print(
            f"  {n:>3} days: peak memory x{mem:.2f} (target <= {MEMORY_RATIO}: "
            f"{'met' if mem <= MEMORY_RATIO else 'MISSED'})"
        )
    # linear in days: T(N) = fixed + N * per_day; each interval's cost per added day
    print("cost of each added day (a run has a fixed cost: imports, numba, the report):")
    marginal = {}
    for a, b in itertools.pairwise(days):
        cpu = (results[b]["cpu_s"] - results[a]["cpu_s"]) / (b - a)
        wall = (results[b]["wall_s"] - results[a]["wall_s"]) / (b - a)
        marginal[b] = cpu
        print(f"  {a:>3} -> {b:>3} days: CPU {cpu:6.1f} s/day, wall {wall:6.1f} s/day")
    if len(marginal) >= 2:
        costs = list(marginal.values())
        ratio = costs[-1] / costs[0]
        print(
            f"  last interval / first: x{ratio:.2f} in CPU time (linear within "
            f"{LINEAR_TOLERANCE:.0%}: {'met' if abs(ratio - 1) <= LINEAR_TOLERANCE else 'MISSED'})"
        )
    else:
        print("  (give three or more --days to test linearity)")
    if args.workers and args.workers > 1:
        n = days[-1]
        timed = {}
        for w in (1, args.workers):
            folder = base / f"days-{n}-workers-{w}" / "x"
            _reuse_twin(base / f"days-{n}", folder)
            timed[w] = _spawn(n, folder, args, workers=w)
            t = timed[w]
            print(
                f"\n{n} days, twin reused, {w} worker(s): wall {t['wall_s']:.1f} s, CPU "
                f"{t['cpu_s']:.1f} s, main process {t['peak_gb']:.3f} GB, largest worker "
                f"{t['largest_child_gb']:.2f} GB"
            )
        speedup = timed[1]["wall_s"] / timed[args.workers]["wall_s"]
        print(
            f"speed-up with {args.workers} workers: x{speedup:.2f} (target {SPEEDUP_TARGET}: "
            f"{'met' if speedup >= SPEEDUP_TARGET else 'MISSED'}; wall time, unreliable on a "
            "shared machine)"
        )
    print(f"\noutputs in {base}")


if __name__ == "__main__":
    main()
