"""Benchmark: DRBWindPro on logs without commands, against the same logs with them.

Run on demand, on a campaign output folder of ``bench_twin_accuracy.py`` (its twin logs,
identified descriptor and truth)::

    python tests/benchmarks/bench_no_commands.py DIR/seed-7

For every hover and every 1.0 and 2.0 m/s profile the flight is re-estimated with the
identified model and the flight's trim (as the campaign does) three ways: with the logged
commands (``ATT.DesRoll/DesPitch``), with the commands removed from the state (what a log
without an attitude target gives the estimator), and with the measured attitude written in as
the command.  Printed: RMSE and bias of the wind speed of the 300-s blocks (hovers) and 10-m
bins (profiles) against the twin's truth (vector means).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_twin_accuracy import CAMPAIGN, _truth_means

from windval.api import open_dataset
from windval.campaign.plan import make_plan
from windval.campaign.schema import load_campaign
from windval.config.aircraft import load_aircraft
from windval.uas.trim import flight_trim
from windval.uas.uncertainty import average_uncertainty
from windval.uas.wind import estimate_wind


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("folder", type=Path, help="a campaign output folder (seed-N)")
    parser.add_argument("--window", default="15:25-20:30")
    args = parser.parse_args()
    folder = args.folder
    base = load_aircraft(folder / "aircraft" / "identified.yaml")
    window = tuple(args.window.split("-"))
    plan = make_plan(load_campaign(CAMPAIGN), folder / "twin", twin=True, window=window)
    res: dict[tuple, list[np.ndarray]] = {}
    for f in plan.flights:
        if f.kind != "hover" and f.ascent_rate not in (1.0, 2.0):
            continue
        truth = open_dataset(folder / "twin" / "truth" / f"{Path(f.log).stem}.nc").load()
        st = open_dataset(folder / "twin" / f.log).load()
        ac, _ = flight_trim(st, base, ascent_rate=float(f.ascent_rate or 0.0))
        variants = {
            "logged commands": st,
            "no commands": st.drop_vars(["commanded_roll", "commanded_pitch"]),
            "attitude as command": st.assign(
                commanded_roll=st.platform_roll, commanded_pitch=st.platform_pitch
            ),
        }
        for tag, s in variants.items():
            e = estimate_wind(s, aircraft=ac, method="drbwindpro")
            if f.kind == "hover":
                e, period = e.sel(time=slice(f.start, f.end)), 300.0
            else:
                ref = open_dataset(folder / "netcdf" / "estimates" / f"{f.name}.identified.nc")
                a = np.datetime64(str(ref.attrs["climb_start"]).rstrip("Z"), "ns")
                b = np.datetime64(str(ref.attrs["climb_end"]).rstrip("Z"), "ns")
                e, period = e.sel(time=slice(a, b)), 10.0 / f.ascent_rate
            m = average_uncertainty(e, period)
            tr = _truth_means(truth, m["time_bnds"].values)
            d = np.hypot(m.eastward_wind.values, m.northward_wind.values) - np.hypot(
                tr[:, 0], tr[:, 1]
            )
            res.setdefault((f.kind, float(f.ascent_rate or 0.0), tag), []).append(d[np.isfinite(d)])
    print("| kind | rate (m/s) | inputs | n | RMSE | bias |")
    print("|---|---|---|---|---|---|")
    for key in sorted(res):
        d = np.concatenate(res[key])
        rmse, bias = np.sqrt(np.mean(d**2)), d.mean()
        print(f"| {key[0]} | {key[1]:g} | {key[2]} | {d.size} | {rmse:.2f} | {bias:+.2f} |")


if __name__ == "__main__":
    main()
