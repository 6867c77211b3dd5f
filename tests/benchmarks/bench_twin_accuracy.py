"""Benchmark: the twin campaign's wind accuracy over several seeds, with confidence intervals.

Run on demand (not part of the test suite; a whole day is 3-6 minutes per seed here)::

    python tests/benchmarks/bench_twin_accuracy.py --seeds 3 --first 200 [--out DIR]
    python tests/benchmarks/bench_twin_accuracy.py --list 0,7,23 [--out DIR]

Each seed's day is run by :func:`windval.campaign.run` (the twin, identification at the five
ascent rates, the estimates with the identified and the published model, every comparison)
into ``DIR/seed-<N>``; a seed whose ``summary.json`` is already there is not run again, so
the benchmark can be extended seed by seed.  ``--window HH:MM-HH:MM`` runs a reduced day (the
ground instruments only in that window; 15:25-20:30 keeps every flight).

Printed, per flight kind (hover / profile), ascent rate and model (identified / published),
pooled over the flights and seeds:

* ``RMSE`` and ``bias`` of the wind speed against the twin's truth (the campaign's own truth
  comparisons, ``summary.json`` rows ``truth``: 300-s blocks for hovers, 10-m bins for
  profiles; pooled as RMSE^2 and bias weighted by each flight's count);
* the pooled direction RMSE and the worst flight (speed and direction RMSE, with its seed);
* their 95 % confidence interval over seeds: the t-interval of the per-seed values (with
  fewer than two seeds: none) and a percentile bootstrap over seeds (2000 resamples);
* the standard-error coverage: the fraction of the same blocks (hovers) or bins (profiles)
  whose east and north errors lie within 1 and 2 of the estimate's own standard error
  (random and systematic, :func:`windval.uas.uncertainty.average_uncertainty`), read from
  the estimates (``netcdf/estimates/``) and the truth files (``twin/truth/``).  Honest
  standard errors cover 68 % and 95 %.  Split into calm and gusty blocks/bins by the
  truth's turbulence intensity (``CALM_TI``; the count of components in brackets).

Which seeds were tuned on matters: the sysid work of issue 18 was tuned on seeds 100-104;
report held-out seeds (0, 7, 23, 200-202) separately.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import xarray as xr
from scipy import stats

import windval.campaign
from windval.api import open_dataset
from windval.campaign.plan import make_plan
from windval.campaign.schema import load_campaign
from windval.uas.uncertainty import average_uncertainty

CAMPAIGN = Path(__file__).resolve().parents[2] / "campaigns" / "kentland-2018.yaml"
BOOTSTRAP = 2000


def _run(seed: int, out: Path, window: tuple[str, str] | None) -> tuple[Path, float]:
    folder = out / f"seed-{seed}"
    if (folder / "summary.json").is_file():
        return folder, 0.0
    t0 = time.perf_counter()
    windval.campaign.run(CAMPAIGN, folder, seed=seed, window=window)
    return folder, time.perf_counter() - t0


def _truth_means(truth: xr.Dataset, bounds: np.ndarray) -> np.ndarray:
    """Vector-mean east/north truth over each window ``[start, end)`` (NaN where empty)."""
    t = truth["time"].values
    e, n = truth["eastward_wind"].values, truth["northward_wind"].values
    out = np.full((len(bounds), 2), np.nan)
    for i, (a, b) in enumerate(bounds):
        m = (t >= a) & (t < b) & np.isfinite(e) & np.isfinite(n)
        if m.any():
            out[i] = e[m].mean(), n[m].mean()
    return out


#: Calm or gusty: the truth's turbulence intensity over a block or bin (the RMS deviation
#: of its components from the undisturbed mean profile, ``*_wind_mean``, over the mean
#: speed) below or above this.
CALM_TI = 0.15


def _turbulence_intensity(truth: xr.Dataset, bounds: np.ndarray) -> np.ndarray:
    """Per window: RMS of the truth's deviation from its mean profile / mean speed."""
    t = truth["time"].values
    out = np.full(len(bounds), np.nan)
    for i, (a, b) in enumerate(bounds):
        m = (t >= a) & (t < b)
        if m.any():
            me, mn = truth["eastward_wind_mean"].values[m], truth["northward_wind_mean"].values[m]
            de = truth["eastward_wind"].values[m] - me
            dn = truth["northward_wind"].values[m] - mn
            out[i] = np.sqrt(np.mean((de**2 + dn**2) / 2)) / np.hypot(me.mean(), mn.mean())
    return out


def _coverage(folder: Path, seed: int, window) -> list[tuple[str, float, str, float, float, float]]:
    """Per block or bin: (kind, rate, model, error/SE east, error/SE north, truth's TI)."""
    plan = make_plan(load_campaign(CAMPAIGN), folder / "twin", twin=True, window=window)
    rows = []
    for f in plan.flights:
        truth_path = folder / "twin" / "truth" / f"{Path(f.log).stem}.nc"
        if not truth_path.is_file():
            continue
        truth = open_dataset(truth_path).load()
        for model in ("identified", "published"):
            path = folder / "netcdf" / "estimates" / f"{f.name}.{model}.nc"
            if not path.is_file():
                continue
            est = open_dataset(path).load()
            if f.kind == "hover":
                a, b = f.start, f.end
                period = 300.0
            else:
                a = np.datetime64(str(est.attrs["climb_start"]).rstrip("Z"), "ns")
                b = np.datetime64(str(est.attrs["climb_end"]).rstrip("Z"), "ns")
                period = 10.0 / f.ascent_rate  # a 10-m bin
            est = est.sel(time=slice(a, b))
            if est.sizes.get("time", 0) < 10:
                continue
            means = average_uncertainty(est, period)
            bounds = means["time_bnds"].values
            # the truth over the same span as the estimate: a last, partial block must not
            # average the truth of the descent that follows the hover (or the climb)
            tr = _truth_means(truth.sel(time=slice(a, b)), bounds)
            err = np.stack(
                [
                    means["eastward_wind"].values - tr[:, 0],
                    means["northward_wind"].values - tr[:, 1],
                ],
                1,
            )
            se = np.stack(
                [
                    means["eastward_wind_standard_error"].values,
                    means["northward_wind_standard_error"].values,
                ],
                1,
            )
            z = err / se
            ti = _turbulence_intensity(truth, bounds)
            ok = np.isfinite(z).all(1)
            for (ze, zn), tk in zip(z[ok], ti[ok], strict=True):
                rate = float(f.ascent_rate or 0.0)
                rows.append((f.kind, rate, model, float(ze), float(zn), float(tk)))
    return rows


def _pooled(rows: list[dict]) -> tuple[float, float, int]:
    n = np.array([r["n"] for r in rows], float)
    if n.sum() == 0:
        return np.nan, np.nan, 0
    rmse = np.array([r["speed_rmse"] for r in rows], float)
    mbe = np.array([r["speed_mbe"] for r in rows], float)
    return (
        float(np.sqrt(np.sum(n * rmse**2) / n.sum())),
        float(np.sum(n * mbe) / n.sum()),
        int(n.sum()),
    )


def _direction_and_worst(rows: list[dict]) -> tuple[float, str, str]:
    """Pooled direction RMSE (deg), and the worst flight's speed and direction RMSE."""
    nd = np.array([r.get("n_direction") or 0 for r in rows], float)
    dr = np.array([r.get("direction_rmse") or np.nan for r in rows], float)
    ok = (nd > 0) & np.isfinite(dr)
    pooled = float(np.sqrt(np.sum(nd[ok] * dr[ok] ** 2) / nd[ok].sum())) if ok.any() else np.nan
    if not rows:
        return pooled, "-", "-"
    ws = max(rows, key=lambda r: r["speed_rmse"])
    wd = max(rows, key=lambda r: r.get("direction_rmse") or -1.0)
    return (
        pooled,
        f"{ws['speed_rmse']:.2f} ({ws['flight']}, seed {ws['seed']})",
        f"{(wd.get('direction_rmse') or np.nan):.1f} ({wd['flight']}, seed {wd['seed']})",
    )


def _intervals(per_seed: list[list[dict]]) -> dict[str, tuple[float, float]]:
    """t-interval of the per-seed values and a bootstrap over seeds, for RMSE and bias."""
    vals = [_pooled(rows) for rows in per_seed if rows]
    out: dict[str, tuple[float, float]] = {}
    if len(vals) < 2:
        return {k: (np.nan, np.nan) for k in ("rmse_t", "bias_t", "rmse_boot", "bias_boot")}
    arr = np.array([(r, b) for r, b, _ in vals])
    tq = stats.t.ppf(0.975, len(arr) - 1)
    for j, name in enumerate(("rmse", "bias")):
        m, s = arr[:, j].mean(), arr[:, j].std(ddof=1) / np.sqrt(len(arr))
        out[f"{name}_t"] = (float(m - tq * s), float(m + tq * s))
    rng = np.random.default_rng(0)
    boots = []
    for _ in range(BOOTSTRAP):
        pick = rng.integers(0, len(per_seed), len(per_seed))
        boots.append(_pooled([r for i in pick for r in per_seed[i]])[:2])
    boots = np.array(boots)
    for j, name in enumerate(("rmse", "bias")):
        lo, hi = np.nanpercentile(boots[:, j], [2.5, 97.5])
        out[f"{name}_boot"] = (float(lo), float(hi))
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=3, help="number of seeds")
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--list", default=None, help="explicit seeds, e.g. 0,7,23")
    parser.add_argument("--out", type=Path, default=Path("bench-twin-accuracy"))
    parser.add_argument("--window", default=None, help="HH:MM-HH:MM (a reduced day)")
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    args = parser.parse_args()
    seeds = (
        [int(s) for s in args.list.split(",")]
        if args.list
        else list(range(args.first, args.first + args.seeds))
    )
    window = tuple(args.window.split("-")) if args.window else None
    args.out.mkdir(parents=True, exist_ok=True)
    groups: dict[tuple, dict[int, list[dict]]] = defaultdict(lambda: defaultdict(list))
    cover: dict[tuple, list[tuple[float, float, float]]] = defaultdict(list)
    for seed in seeds:
        folder, seconds = _run(seed, args.out, window)
        if seconds:
            print(f"seed {seed}: campaign run in {seconds:.0f} s")
        summary = json.loads((folder / "summary.json").read_text())
        for r in summary["truth"]:
            key = (r["kind"], float(r.get("ascent_rate") or 0.0), r["model"])
            groups[key][seed].append({**r, "seed": seed})
        for kind, rate, model, ze, zn, ti in _coverage(folder, seed, window):
            cover[(kind, rate, model)].append((ze, zn, ti))
    print(f"\nseeds {', '.join(map(str, seeds))}: wind speed against the twin's truth, pooled")
    head = (
        "| kind | rate (m/s) | model | n | RMSE | 95 % CI (t) | bootstrap | bias | 95 % CI (t) "
        "| bootstrap | within 1 SE | within 2 SE | calm 1 / 2 SE | gusty 1 / 2 SE "
        "| direction RMSE (deg) | worst flight, speed RMSE | worst flight, direction RMSE |"
    )
    print(head)
    print("|---" * (head.count("|") - 1) + "|")
    for key in sorted(groups, key=lambda k: (k[0], k[1], k[2])):
        per_seed = [groups[key].get(s, []) for s in seeds]
        rmse, bias, n = _pooled([r for rows in per_seed for r in rows])
        direction, worst_speed, worst_dir = _direction_and_worst(
            [r for rows in per_seed for r in rows]
        )
        ci = _intervals(per_seed)
        zt = np.array(cover.get(key, []), float).reshape(-1, 3)
        z = np.abs(zt[:, :2]).ravel()
        c1 = f"{100 * np.mean(z <= 1):.0f} %" if z.size else "-"
        c2 = f"{100 * np.mean(z <= 2):.0f} %" if z.size else "-"

        def split(sel, zt=zt):
            zz = np.abs(zt[sel, :2]).ravel()
            if not zz.size:
                return "-"
            return f"{100 * np.mean(zz <= 1):.0f} / {100 * np.mean(zz <= 2):.0f} % ({zz.size})"

        calm, gusty = split(zt[:, 2] < CALM_TI), split(zt[:, 2] >= CALM_TI)

        def iv(pair):
            return "-" if not np.isfinite(pair[0]) else f"{pair[0]:.2f} .. {pair[1]:.2f}"

        print(
            f"| {key[0]} | {key[1]:g} | {key[2]} | {n} | {rmse:.2f} | {iv(ci['rmse_t'])} | "
            f"{iv(ci['rmse_boot'])} | {bias:+.2f} | {iv(ci['bias_t'])} | {iv(ci['bias_boot'])} "
            f"| {c1} | {c2} | {calm} | {gusty} | {direction:.1f} | {worst_speed} | {worst_dir} |"
        )
    print(f"\n(coverage over {sum(len(v) for v in cover.values())} blocks/bins, east and north)")


if __name__ == "__main__":
    main()
