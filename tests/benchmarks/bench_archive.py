"""Benchmark: a month of SR and LR SoDAR files, lazily (dask) against in memory.

Run on demand (not part of the test suite)::

    python tests/benchmarks/bench_archive.py [--days 7 14 28] [--folder DIR]

The archive is written once (kept in ``--folder``, default a folder in the temporary
directory) through windval's writers (``tests/archives/synthetic.py``): daily Remtech ``.DAT``
files of the SR-SoDAR (300-s blocks, 20 gates) and daily ASC ``.sdr`` files of the LR-SoDAR
(30-s records, 77 gates, every row a real file has: 40 MB a day). For each number of days,
two fresh processes run the same job:

* **eager**: ``windval.open_datasets`` (every file read into memory), then
* **lazy**: ``windval.open_mfdataset`` (files parsed to learn their structure, data read
  again a file at a time when computed),

followed, in both, by the 300-s block averages of both SoDARs at every gate (``block_average``)
written with ``windval.to_netcdf`` and the comparison SR vs LR at 30, 70 and 110 m
(``compare_blocks`` of the written blocks at those gates). Each process reports its
peak resident memory (``ru_maxrss``) and wall time; the table gives lazy/eager ratios and
each path's growth from the smallest to the largest archive, with the peak of the archive pass
alone (opening, block averages written; before the written blocks are read back for the
comparison) and the size of those blocks (the result, which grows with the archive). The lazy
path also reports how many times it parsed a file (the backend's cache statistics).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

HEIGHTS = (30.0, 70.0, 110.0)


def _archive(folder: Path, days: int) -> None:
    """Write the archive unless it is there (a marker file says it is complete)."""
    from tests.archives.synthetic import write_lr_days, write_sr_days

    marker = folder / f"complete-{days}-days"
    if marker.exists():
        return
    t0 = time.perf_counter()
    write_sr_days(folder / "sr", "2018-06-01", days)
    write_lr_days(folder / "lr", "2018-06-01", days, step_s=30)
    marker.write_text(f"written in {time.perf_counter() - t0:.0f} s\n")


def _job(path: str, days: int, folder: Path) -> dict[str, object]:
    """One measured run (in its own process)."""
    import windval
    from windval import backend
    from windval.validation import block_average, compare_blocks

    sr = sorted((folder / "sr").glob("*.dat"))[:days]
    lr = sorted((folder / "lr").glob("*.sdr"))[:days]
    t0 = time.perf_counter()
    if path == "lazy":
        sr_ds = windval.open_mfdataset(sr, utc_offset=-4)
        lr_ds = windval.open_mfdataset(lr)
    else:
        sr_ds = windval.open_datasets(sr, utc_offset=-4)
        lr_ds = windval.open_datasets(lr)
    t_open = time.perf_counter() - t0
    out = folder / f"out-{path}-{days}"
    out.mkdir(exist_ok=True)
    # the block averages at every gate, computed once and written (lazy: a file at a time)
    files = {}
    for name, ds in (("sr", sr_ds), ("lr", lr_ds)):
        files[name] = windval.to_netcdf(block_average(ds, "300s"), out / f"{name}-300s.nc")
    del sr_ds, lr_ds
    peak_pass = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    blocks = {name: windval.open_dataset(f) for name, f in files.items()}
    blocks_mb = sum(b.nbytes for b in blocks.values()) / 2**20
    site = ["station", "latitude", "longitude", "beam_zenith", "height"]
    results = {
        f"{h:g}": compare_blocks(
            *(blocks[n].sel(height=h).drop_vars(site, errors="ignore") for n in ("sr", "lr"))
        ).to_dict()
        for h in HEIGHTS
    }
    seconds = time.perf_counter() - t0
    info = backend.cache_info()
    return {
        "path": path,
        "days": days,
        "files": len(sr) + len(lr),
        "seconds": seconds,
        "open_seconds": t_open,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "peak_pass_mb": peak_pass,
        "blocks_mb": blocks_mb,
        "parses": info.misses,
        "n_70m": results["70"]["n"],
        "speed_mbe_70m": results["70"]["speed_mbe"],
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--days", type=int, nargs="+", default=[7, 14, 28])
    parser.add_argument(
        "--folder", type=Path, default=Path(tempfile.gettempdir()) / "windval-archive-bench"
    )
    parser.add_argument("--child", nargs=2, metavar=("PATH", "DAYS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(_job(args.child[0], int(args.child[1]), args.folder)))
        return
    args.folder.mkdir(parents=True, exist_ok=True)
    _archive(args.folder, max(args.days))
    rows = []
    for days in sorted(args.days):
        for path in ("eager", "lazy"):
            done = subprocess.run(
                [
                    sys.executable,
                    __file__,
                    "--folder",
                    str(args.folder),
                    "--child",
                    path,
                    str(days),
                ],
                check=True,
                capture_output=True,
                text=True,
            )
            row = json.loads(done.stdout.strip().splitlines()[-1])
            rows.append(row)
            print(
                f"{days:3d} days {path:5s}: {row['seconds']:7.1f} s "
                f"(open {row['open_seconds']:6.1f} s)"
                f"  peak {row['peak_rss_mb']:6.0f} MB (archive pass {row['peak_pass_mb']:6.0f} MB,"
                f" blocks {row['blocks_mb']:4.0f} MB)  files {row['files']}"
                f"  parses {row['parses']}"
                f"  n(70 m) {row['n_70m']}",
                flush=True,
            )
    by = {(r["path"], r["days"]): r for r in rows}
    print("\nratios lazy/eager (time, peak memory):")
    for days in sorted(args.days):
        e, z = by["eager", days], by["lazy", days]
        assert e["n_70m"] == z["n_70m"] and e["speed_mbe_70m"] == z["speed_mbe_70m"]
        print(
            f"  {days:3d} days: time {z['seconds'] / e['seconds']:.2f}  "
            f"memory {z['peak_rss_mb'] / e['peak_rss_mb']:.2f}"
        )
    lo, hi = min(args.days), max(args.days)
    for path in ("eager", "lazy"):
        growth = by[path, hi]["peak_rss_mb"] / by[path, lo]["peak_rss_mb"]
        extra = by[path, hi]["peak_pass_mb"] - by[path, lo]["peak_pass_mb"]
        print(
            f"peak memory growth {lo} -> {hi} days, {path}: x{growth:.2f} "
            f"(archive pass: {extra:+.0f} MB)"
        )


if __name__ == "__main__":
    main()
