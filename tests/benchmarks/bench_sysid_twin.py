"""Benchmark: identification alone on the twin, identified against the twin's true derivatives.

Run on demand (not part of the test suite)::

    python tests/benchmarks/bench_sysid_twin.py --seeds 100,101 [--rates 0,0.5,1,1.5,2]
                                                [--out DIR] [--json FILE]

Per seed the campaign's identification flights (``windval.campaign.twin.identification_flights``:
three per ascent rate, flown on the identification day's air) are simulated once (kept in
``DIR/s<seed>``, reused when present) and each rate's roll and pitch are identified from its
three flights (``windval.uas.sysid.identify``, leave-one-out validation), as the campaign
does before its checks across rates.  The truth is the twin's own small-perturbation
linearisation at a steady climb in still air (``windval.simulate.twin.dynamics.linearisation``:
central differences of the nonlinear rigid body, checked against the derivatives worked by
hand and against RotorPy in ``tests/simulate/twin/test_dynamics.py``).  A whole campaign
day takes 20 minutes and more; this takes 2-3 minutes of flying and about a minute of
identification per seed.

Printed per seed and rate: ``X_theta``, ``X_u``, ``Y_phi``, ``Y_v`` with their SE, their
per-flight values, the error against the truth in per cent and in SE, and the tilt per m/s of
wind (``X_u/X_theta``) against the truth's; last, per rate over the seeds, the mean and the
RMS of the per-cent errors and of the errors in SE (RMS near 1: honest standard errors).
The rotor terms (``M_u``, ``L_v``) are printed when the identification admitted them.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import windval
from windval.campaign.schema import load_campaign
from windval.campaign.twin import identification_flights, scenario_from_campaign
from windval.simulate.twin.dynamics import linearisation
from windval.uas.sysid import identify
from windval.uas.sysid.identification import SysidSettings

TERMS = ("X_theta", "X_u", "Y_phi", "Y_v", "M_u", "L_v")


def flights(seed: int, out: Path) -> dict[float, list[Path]]:
    folder = out / f"s{seed}"
    logs = sorted((folder / "identification").glob("ident-*.bin"))
    if len(logs) < 15:
        logs = identification_flights(out=folder, seed=seed)
    by_rate: dict[float, list[Path]] = {}
    for log in logs:
        by_rate.setdefault(float(log.stem.split("-")[1]), []).append(log)
    return by_rate


def one_rate(logs: list[Path], rate: float, trend: int | None) -> dict[str, dict[str, object]]:
    states = [windval.open_dataset(p) for p in logs]
    settings = SysidSettings() if trend is None else SysidSettings(bias_trend=trend)
    res = identify(states, ascent_rate=rate, axes=["roll", "pitch"], settings=settings)
    out: dict[str, dict[str, object]] = {}
    for axis in res.axes.values():
        for name, p in axis.parameters.items():
            if name in TERMS:
                out[name] = {
                    "value": p.value,
                    "se": p.standard_error,
                    "per_flight": list(p.per_flight),
                }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="100,101", help="comma-separated twin seeds")
    parser.add_argument("--rates", default="0,0.5,1,1.5,2", help="comma-separated ascent rates")
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench-sysid-twin"))
    parser.add_argument("--json", type=Path, default=None, help="write the rows as JSON")
    parser.add_argument(
        "--trend", type=int, default=None, help="degree of the bias trend (default: sysid's)"
    )
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rates = [float(r) for r in args.rates.split(",")]
    airframe = scenario_from_campaign(load_campaign("kentland-2018")).airframe
    truth = {r: linearisation(airframe, r) for r in rates}
    rows = []
    for seed in seeds:
        t0 = time.process_time()
        by_rate = flights(seed, args.out)
        t_fly = time.process_time() - t0
        for rate in rates:
            t1 = time.process_time()
            found = one_rate(by_rate[rate], rate, args.trend)
            t_id = time.process_time() - t1
            for name, p in found.items():
                true = truth[rate][name]
                err = p["value"] - true
                rows.append(
                    {
                        "seed": seed,
                        "rate": rate,
                        "parameter": name,
                        **p,
                        "truth": true,
                        "error_pct": 100 * err / true if true else math.nan,
                        "error_se": err / p["se"] if p["se"] else math.nan,
                    }
                )
            print(f"seed {seed} rate {rate:g}: {t_id:.0f} s CPU to identify ({t_fly:.0f} s to fly)")
            for r in rows[-len(found) :]:
                flights_txt = ", ".join(f"{v:.4g}" for v in r["per_flight"])
                print(
                    f"  {r['parameter']:8s} {r['value']:9.4f} ± {r['se']:.4f}"
                    f"  truth {r['truth']:9.4f}  {r['error_pct']:+6.1f} %"
                    f"  {r['error_se']:+5.1f} SE  flights {flights_txt}"
                )
            for a, (drag, grav) in {"x": ("X_u", "X_theta"), "y": ("Y_v", "Y_phi")}.items():
                if drag in found and grav in found:
                    tilt = math.degrees(abs(found[drag]["value"] / found[grav]["value"]))
                    ttrue = math.degrees(abs(truth[rate][drag] / truth[rate][grav]))
                    off = 100 * (tilt / ttrue - 1)
                    print(f"  tilt {a}: {tilt:.3f} deg per m/s (truth {ttrue:.3f}, {off:+.1f} %)")
    print("\nover seeds", seeds, "(error of the identified value against the twin's truth)")
    head = ("rate", "param", "n", "mean %", "rms %", "max |%|", "mean SE", "rms SE")
    print("{:>5} {:8s} {:>2} {:>7} {:>6} {:>7} {:>7} {:>6}".format(*head))
    for rate in rates:
        for name in TERMS:
            sel = [r for r in rows if r["rate"] == rate and r["parameter"] == name]
            if not sel:
                continue
            pct = np.array([r["error_pct"] for r in sel])
            se = np.array([r["error_se"] for r in sel])
            rms_pct, rms_se = np.sqrt(np.mean(pct**2)), np.sqrt(np.mean(se**2))
            print(
                f"{rate:5g} {name:8s} {len(sel):2d} {pct.mean():+7.1f} {rms_pct:6.1f}"
                f" {np.abs(pct).max():7.1f} {se.mean():+7.2f} {rms_se:6.2f}"
            )
    if args.json:
        args.json.write_text(json.dumps({"truth": truth, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
