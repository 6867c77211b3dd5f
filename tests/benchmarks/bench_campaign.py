"""Benchmark: the whole Kentland day on the twin, identification included, and its accuracy.

Run on demand (not part of the test suite)::

    python tests/benchmarks/bench_campaign.py [--out DIR] [--workers 2] [--seed 0]
        [--window 18:00-18:30] [--no-peer]

1. ``windval.campaign.run("kentland-2018", DIR)`` in one process from an empty folder: the
   twin's day (15 flights, 15 identification flights, sonic, two SoDARs), identification at
   five ascent rates, 30 estimates (identified and published model), every comparison,
   figures and the report. Wall time per stage, the process's CPU seconds (user + system,
   ``getrusage``: on a shared machine the wall time says little, the CPU time is what to
   compare between runs) and peak memory (``ru_maxrss``). Targets: under 5 minutes on
   2 cores, under 2 GB (issue 19: the day under 90 s on two cores, under 1 GB).
   ``--window HH:MM-HH:MM`` runs a reduced day (as ``windval campaign --window``).
2. The peer in the same run: everything after the twin made again on a local dask cluster
   (``--workers`` processes, the twin reused), and the ratio of the two times.
3. Accuracy on the twin: each hover's 300-s blocks against the twin's truth with the
   identified and the published model (targets with the identified model: speed error below
   0.3 m/s, direction below 5 degrees), the paper's hover table against the sonic, and the
   profiles against the truth.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

import windval.campaign

TIME_TARGET_S = 300.0
MEMORY_TARGET_GB = 2.0
SPEED_TARGET = 0.3
DIRECTION_TARGET = 5.0


def _stage(key: str) -> str:
    """The runner's stage of a product key."""
    head = key.split("/")[0]
    return {
        "twin": "twin",
        "instrument": "read",
        "identification": "identify",
        "calibration": "calibrate",
        "estimate": "estimate",
        "report": "write",
    }.get(head, "validate")


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process so far."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _timed_run(out: Path, **kwargs):
    t0, c0 = time.perf_counter(), _cpu_seconds()
    run = windval.campaign.run("kentland-2018", out, **kwargs)
    total = time.perf_counter() - t0
    print(f"CPU time of the run in this process: {_cpu_seconds() - c0:.0f} s")
    per_stage: dict[str, float] = defaultdict(float)
    for key, record in run.records.items():
        if record.status == "made":
            per_stage[_stage(key)] += record.seconds
    return run, total, dict(per_stage)


def _table(rows, title):
    print(f"\n{title}")
    print(f"  {'flight':<14} {'model':<11} {'n':>3} {'speed MBE':>10} {'RMSE':>6} "
          f"{'dir MBE':>8} {'RMSE':>6}")  # fmt: skip
    for r in rows:

        def f(x, fmt):
            return "-" if x is None else format(x, fmt)

        print(
            f"  {r.get('flight') or r['name']:<14} {r['model']:<11} {r['n']:>3} "
            f"{f(r['speed_mbe'], '+10.2f')} {f(r['speed_rmse'], '6.2f')} "
            f"{f(r['direction_mbe'], '+8.1f')} {f(r['direction_rmse'], '6.1f')}"
        )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--window", default=None, help="a reduced day, HH:MM-HH:MM local")
    parser.add_argument("--no-peer", action="store_true", help="skip the dask peer run")
    args = parser.parse_args()
    window = tuple(args.window.split("-")) if args.window else None
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-campaign-")) / "kentland-2018"
    if out.exists():
        shutil.rmtree(out)

    run, total, stages = _timed_run(out, seed=args.seed, window=window)
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    met = "met" if total < TIME_TARGET_S else "MISSED"
    what = f"window {args.window}" if args.window else "whole day"
    print(f"{what}, serial, from an empty folder: {total:.0f} s "
          f"(target {TIME_TARGET_S:.0f} s: {met})")  # fmt: skip
    print("  task time per stage (sum over its tasks):")
    for k, v in sorted(stages.items(), key=lambda kv: -kv[1]):
        print(f"  {k:<10} {v:6.1f} s")
    slow = sorted(run.records.values(), key=lambda r: -r.seconds)[:8]
    print("  slowest tasks: " + ", ".join(f"{r.key} {r.seconds:.1f} s" for r in slow))
    print(f"peak memory {peak_gb:.2f} GB (target {MEMORY_TARGET_GB:g} GB: "
          f"{'met' if peak_gb < MEMORY_TARGET_GB else 'MISSED'})")  # fmt: skip
    after_twin = total - run.records["twin"].seconds
    if args.no_peer:
        print(f"\noutputs in {out}")
        return

    # the peer: the same products again on a local dask cluster, the twin reused
    peer = out.parent / "kentland-2018-dask"
    if peer.exists():
        shutil.rmtree(peer)
    peer.mkdir()
    shutil.copytree(out / "twin", peer / "twin")
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["products"] = [p for p in manifest["products"] if p["key"] == "twin"]
    (peer / "manifest.json").write_text(json.dumps(manifest))
    _, dask_total, dask_stages = _timed_run(
        peer, seed=args.seed, workers=args.workers, window=window
    )
    children_gb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024**2
    print(f"\neverything after the twin: serial {after_twin:.0f} s, dask with {args.workers} "
          f"workers {dask_total:.0f} s (ratio dask/serial {dask_total / after_twin:.2f}); "
          f"largest worker {children_gb:.2f} GB")  # fmt: skip
    print("  task time per stage on the workers: " + ", ".join(
        f"{k} {v:.0f} s" for k, v in sorted(dask_stages.items(), key=lambda kv: -kv[1])
    ))  # fmt: skip

    summary = json.loads(run.summary.read_text())
    truth = [r for r in summary["truth"] if r["kind"] == "hover"]
    _table(truth, "hovers, 300-s blocks against the twin's truth")
    for model in ("identified", "published"):
        mine = [r for r in truth if r["model"] == model and r["n"]]
        n = np.array([r["n"] for r in mine], float)
        mbe_s = np.array([r["speed_mbe"] for r in mine])
        mbe_d = np.array([r["direction_mbe"] for r in mine])
        # pooled over every block of every hover: RMSE^2 weighted by each flight's blocks
        rmse_s = float(
            np.sqrt(np.sum(n * np.array([r["speed_rmse"] for r in mine]) ** 2) / n.sum())
        )
        rmse_d = float(
            np.sqrt(np.sum(n * np.array([r["direction_rmse"] for r in mine]) ** 2) / n.sum())
        )
        verdict = ""
        if model == "identified":
            ok_s, ok_d = rmse_s < SPEED_TARGET, rmse_d < DIRECTION_TARGET
            verdict = (
                f" -> speed target {SPEED_TARGET} m/s {'met' if ok_s else 'MISSED'}, "
                f"direction target {DIRECTION_TARGET} deg {'met' if ok_d else 'MISSED'}"
            )
        print(
            f"  {model}: {int(n.sum())} blocks of {len(mine)} hovers; mean |MBE| per hover "
            f"{np.mean(np.abs(mbe_s)):.2f} m/s, {np.mean(np.abs(mbe_d)):.1f} deg; pooled RMSE "
            f"{rmse_s:.2f} m/s, {rmse_d:.1f} deg{verdict}"
        )
    empty = [r["name"] for r in truth if not r["n"] and r["model"] == "identified"]
    if empty:
        print(f"  no 300-s block with 75 % coverage at the hover height: {', '.join(empty)}")
    comps = summary["comparisons"]
    _table(
        [
            r
            for r in comps
            if r.get("kind") == "hover" and r.get("flight") and r["reference"] == "sonic"
        ],
        "hovers against the twin's sonic (the paper: 0.3 m/s, 9.9 deg absolute value average)",
    )
    for r in comps:
        if r.get("kind") == "hover" and r.get("flight") is None:
            print(f"  all hovers vs {r['reference']} ({r['model']}): absolute value average "
                  f"{r['speed_absolute_value_average']:.2f} m/s, "
                  f"{r['direction_absolute_value_average']:.1f} deg (n = {r['n']})")  # fmt: skip
    _table(
        [r for r in summary["truth"] if r["kind"] == "profile"],
        "profiles, 10-m bins against the twin's truth",
    )
    print("\nground instruments")
    for r in comps:
        if r.get("kind") == "series":
            print(f"  {r['name']:<28} n {r['n']:>3}  speed MBE {r['speed_mbe']:+.2f} RMSE "
                  f"{r['speed_rmse']:.2f} m/s  direction MBE {r['direction_mbe']:+.1f} RMSE "
                  f"{r['direction_rmse']:.1f} deg")  # fmt: skip
    valid = [r for r in comps if r.get("kind") == "profile" and r.get("stationarity") == "valid"]
    print(f"\nprofile comparisons labelled valid: {len(valid)} of "
          f"{sum(1 for r in comps if r.get('kind') == 'profile')}")  # fmt: skip
    print(f"\noutputs in {out}")


if __name__ == "__main__":
    main()
