"""Benchmark: a held-out airframe, calibrated on half its flights and checked on the other.

Run on demand (not part of the test suite)::

    python tests/benchmarks/bench_airframe.py [--flights 40] [--cache DIR] [--seed 2026]

The flights come from an independent simulator (RotorPy's multirotor, its SE3 controller
and physical rotor drag: ``tests/benchmarks/airframe_flights.py``), a 1.4-kg DJI-class
quadrotor that is not a Solo, 40 flights of 1-2 minutes climbing and descending at about
3 m/s with little hover, in winds of 2-6 m/s with turbulence, logged as ROS-style CSVs
(quaternion ENU/FLU, body-frame velocity, rates in rad/s, seconds from the start, an
airframe ultrasonic anemometer with noise and a little downwash bias).  They are made once
into the cache folder (default ``tests/benchmarks/.cache/airframe``) and read back through
windval's CSV mapping, like a user's logs.

The even flights are calibrated with ``windval calibrate`` (the anemometer in the logs as
the reference; base descriptor ``3dr-solo-2018``); the odd flights are checked.  Per method
(tilt, steady inversion, DRBWindPro with the calibrated file), on the 10-s means of the
airborne samples against the anemometer's: RMSE, bias, r, the fraction of the errors
within +-1 SE, the median SE over the median |error|, and the fraction of blocks with a
QC flag.  Targets (issue 17): RMSE <= 0.70 m/s, |bias| <= 0.15 m/s, r >= 0.9, +-1 SE
covering 68 +- 10 %, median SE <= 1.5 x median error.
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.stats import median_abs_deviation

sys.path.insert(0, str(Path(__file__).parent))
from airframe_flights import generate

import windval
from windval import contract
from windval.config.aircraft import load_aircraft
from windval.state.segments import airborne_mask
from windval.uas.result import QC_FLAGS
from windval.uas.uncertainty import average_uncertainty
from windval.validation.averages import block_average

START = np.datetime64("2026-05-01T04:00:00", "s")  # 40 flights 20 min apart: one UTC day
BLOCK_S = 10.0
METHODS = ("tilt", "steady", "drbwindpro")
TARGETS = "RMSE <= 0.70, |bias| <= 0.15, r >= 0.9, +-1 SE covers 58-78 %, SE/err <= 1.5"


def start_of(k: int) -> str:
    """Each flight's UTC start (its own clock; 20 min apart, on a 10-s boundary)."""
    return str(START + np.timedelta64(1200 * k, "s")) + "Z"


def reader_options(mapping: Path, k: int) -> dict[str, str]:
    return {"format": "uas_csv", "mapping": str(mapping), "start_time": start_of(k)}


def calibrate(paths: list[Path], mapping: Path, out: Path, checks: list[Path]) -> dict:
    """``windval calibrate`` on the calibration flights, one per call of the CLI, each
    with its own start time (the CLI's options apply to every log: so the flights are
    given the same start time, each on its own clock)."""
    cmd = [
        str(Path(sys.executable).parent / "windval"), "calibrate", *map(str, paths), "-o", str(out),
        "--curve", "linear", "--format", "uas_csv", "--option", f"mapping={mapping}",
        "--option", f"start_time={start_of(0)}", "--json", str(out.with_suffix(".json")),
    ]  # fmt: skip
    for c in checks:
        cmd += ["--check", str(c)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"windval calibrate failed:\n{res.stderr}")
    print(res.stdout.strip())
    return json.loads(out.with_suffix(".json").read_text())


def block_se(est: xr.Dataset) -> dict[str, np.ndarray] | None:
    """10-s standard error of the mean speed (``total``) and its ``random`` and
    ``systematic`` parts: DRBWindPro's from :func:`windval.uas.uncertainty.average_uncertainty`,
    the baselines' over their airborne samples as ``block_average`` combines per-sample
    errors without a correlation time, the random part the root mean square and the
    systematic the mean (the total in quadrature; NaN where the airborne samples cover less
    than half the block, ``average_uncertainty``'s rule; None without any)."""
    if "eastward_wind_systematic_component" in est:
        avg = average_uncertainty(est, BLOCK_S, exclude=("not_airborne",))
        return {
            "total": avg["wind_speed_standard_error"].values,
            "random": avg["wind_speed_random_error"].values,
            "systematic": avg["wind_speed_systematic_error"].values,
        }
    if "wind_speed_standard_error" not in est:
        return None
    t = (est["time"].values - est["time"].values[0]) / np.timedelta64(1, "s")
    idx = np.floor(t / BLOCK_S).astype(int)
    finite = np.isfinite(est["wind_speed"].values)
    finite &= ~contract.qc_mask(est, "wind_speed", ["not_airborne"]).values.astype(bool)
    dt = float(np.median(np.diff(t))) if t.size > 1 else BLOCK_S
    parts = {
        "random": est["wind_speed_standard_error"].fillna(0.0).values,
        "systematic": est["wind_speed_systematic_error"].fillna(0.0).values
        if "wind_speed_systematic_error" in est
        else np.zeros(t.size),
    }
    blocks = [(idx == i) & finite for i in range(idx.max() + 1)]
    enough = [b.sum() * dt >= 0.5 * BLOCK_S for b in blocks]
    out = {
        "random": np.array([np.sqrt(np.mean(parts["random"][b] ** 2)) if ok else np.nan
                            for b, ok in zip(blocks, enough, strict=True)]),
        "systematic": np.array([np.mean(parts["systematic"][b]) if ok else np.nan
                                for b, ok in zip(blocks, enough, strict=True)]),
    }  # fmt: skip
    out["total"] = np.hypot(out["random"], out["systematic"])
    return out


def check_flight(path: Path, mapping: Path, k: int, aircraft) -> dict[str, dict]:
    """Per method: the 10-s means of the estimate, its SE and flags, and the reference's."""
    opts = reader_options(mapping, k)
    state = windval.open_state(path, **opts)
    ref = windval.open_reference(path, source="log", **opts)
    airborne = xr.DataArray(airborne_mask(state, unknown_height=True), dims="time")
    ref = ref.interp(time=state["time"]).where(airborne)
    ref_b = block_average(ref, BLOCK_S, exclude_flagged=False)
    out = {}
    for method in METHODS:
        est = windval.estimate_wind(state, aircraft, method)
        flags = est["qc_wind_speed"].values.astype(int) if "qc_wind_speed" in est else None
        ok = est.where(airborne)
        b = block_average(ok.drop_vars([v for v in ok if v.startswith("qc_")]), BLOCK_S,
                          exclude_flagged=False)  # fmt: skip
        se = block_se(est)
        n = min(b.sizes["time"], ref_b.sizes["time"])
        if flags is not None:
            bits = QC_FLAGS["not_airborne"]
            t = (est["time"].values - est["time"].values[0]) / np.timedelta64(1, "s")
            idx = np.floor(t / BLOCK_S).astype(int)
            flagged = np.array([bool(((flags[idx == i] & ~bits) != 0).any()) for i in range(n)])
        else:
            flagged = np.zeros(n, bool)
        out[method] = {
            "est": b["wind_speed"].values[:n],
            "ref": ref_b["wind_speed"].values[:n],
            **{
                f"se_{part}": (se[part][:n] if se is not None else np.full(n, np.nan))
                for part in ("total", "random", "systematic")
            },
            "flagged": flagged,
        }
    return out


def metrics(rows: list[dict], unflagged: bool = False) -> dict[str, float]:
    """The table's metrics over all blocks, or (``unflagged``) over the blocks without a QC
    flag only, as a user who drops flagged data sees them."""
    est = np.concatenate([r["est"] for r in rows])
    ref = np.concatenate([r["ref"] for r in rows])
    se = np.concatenate([r["se_total"] for r in rows])
    parts = {k: np.concatenate([r[f"se_{k}"] for r in rows]) for k in ("random", "systematic")}
    flagged = np.concatenate([r["flagged"] for r in rows])
    ok = np.isfinite(est) & np.isfinite(ref)
    if unflagged:
        ok &= ~flagged
    if ok.sum() < 3:
        return {"n": int(ok.sum())}
    err = est[ok] - ref[ok]
    se_ok = se[ok]
    # coverage and ratio over the blocks that have an SE (a block whose airborne samples are
    # too few for one, such as a landing's last, has a mean but no SE: counted apart)
    with_se = np.isfinite(se_ok)
    has_se = with_se.any()
    e_se, se_se = err[with_se], se_ok[with_se]
    return {
        "n": int(ok.sum()),
        "rmse": float(np.sqrt(np.mean(err**2))),
        "bias": float(np.mean(err)),
        "r": float(np.corrcoef(est[ok], ref[ok])[0, 1]),
        "cover1": float(np.mean(np.abs(e_se) <= se_se)) if has_se else float("nan"),
        "se_ratio": float(np.median(se_se) / np.median(np.abs(e_se))) if has_se else np.nan,
        "no_se": float(np.mean(~with_se)),
        "flagged": float(np.mean(flagged[ok])),
        # 1.4826 x the median absolute deviation: the errors' sigma without their tails
        "robust_sigma": float(median_abs_deviation(err, scale="normal")),
        **{f"median_{k}": float(np.nanmedian(v[ok])) if has_se else np.nan
           for k, v in parts.items()},
    }  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--flights", type=int, default=40)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--cache", type=Path, default=Path(__file__).parent / ".cache" / "airframe")
    args = ap.parse_args(argv)
    paths = generate(args.cache, args.flights, args.seed)
    mapping = args.cache / "mapping.yaml"
    cal, chk = paths[0::2], paths[1::2]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "airframe.yaml"
        summary = calibrate(cal, mapping, out, chk)
        aircraft = load_aircraft(out)
    print(f"\ncalibrated on {len(cal)} flights, checked on {len(chk)} (10-s means; {TARGETS})")
    for method in ("tilt", "steady"):
        m = summary.get("check", {}).get(method, {}).get("all")
        if m:
            print(f"  calibrate --check {method:7s}: RMSE {m['speed_rmse']:.3f}, "
                  f"bias {m['speed_mbe']:+.3f}, r {m['r']:.3f} ({m['n']} windows)")  # fmt: skip
    per = {m: [] for m in METHODS}
    for path in chk:
        k = paths.index(path)
        for method, row in check_flight(path, mapping, k, aircraft).items():
            per[method].append(row)
    print(f"\n{'method':11s} {'n':>5s} {'RMSE':>6s} {'bias':>7s} {'r':>6s} "
          f"{'+-1SE':>6s} {'SE/err':>6s} {'flagged':>7s} {'robust':>6s} {'SE rand':>7s} "
          f"{'SE sys':>6s} {'no SE':>6s}")  # fmt: skip
    for (method, rows), unflagged in itertools.product(per.items(), (False, True)):
        m = metrics(rows, unflagged)
        if m["n"] < 3:
            continue
        label = f"{method} unfl." if unflagged else method
        print(
            f"{label:11s} {m['n']:5d} {m['rmse']:6.3f} {m['bias']:+7.3f} {m['r']:6.3f} "
            f"{100 * m['cover1']:5.1f}% {m['se_ratio']:6.2f} {100 * m['flagged']:6.1f}% "
            f"{m['robust_sigma']:6.3f} {m['median_random']:7.3f} {m['median_systematic']:6.3f} "
            f"{100 * m['no_se']:5.1f}%"
        )
    print(
        "(robust: 1.4826 x the median absolute deviation of the errors; SE rand / sys: the "
        "median random and systematic parts of the 10-s SE; 'unfl.': the blocks without a "
        "QC flag only; '+-1SE' and 'SE/err' over the blocks with an SE, 'no SE' the share of "
        "blocks without one)"
    )


if __name__ == "__main__":
    main()
