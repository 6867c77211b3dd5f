"""Benchmark: system identification from simulated 8-minute excitation flights.

Run on demand (not part of the test suite)::

    python tests/benchmarks/bench_sysid.py [--rates 0 1.0] [--flights 3] [--minutes 8]
                                           [--calibration 8]

Truth: a known linear model (the published 3DR Solo attitude, plunge and yaw dynamics at
every rate, a physically plausible translational part X_theta = -9 m/s^2,
X_u = -0.3 1/s, Y_phi = 9, Y_v = -0.3), simulated in calm air with Pixhawk-like sensor
noise, written as DataFlash logs with windval's writer and read back (the whole path from
file).  Per ascent rate: three 8-minute flights of frequency sweeps (hover: all four axes
twice; climbs: roll and pitch three times), identified with ``windval.uas.sysid.identification``
(leave-one-out validation).  Targets: the roll and pitch parameters within 10 % of truth;
the table shows the error of every parameter in per cent and in standard errors and the
seconds spent per sub-model.

``--calibration N`` repeats the hover identification on N independent pairs of shorter
flights and prints, per parameter, the mean and RMS of ``(estimate - truth) / SE``: an
RMS near 1 means honest standard errors.

Last, the simulation kernel of output error (numba) against ``scipy.signal.dlsim`` and
against the same loop in plain Python, on the same system and inputs.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.signal

import windval
from windval.config.aircraft import load_aircraft
from windval.simulate import write_dataflash_log
from windval.simulate.linear import SensorNoise, identification_plan, simulate_flight
from windval.uas.kalman import zoh
from windval.uas.sysid import identify
from windval.uas.sysid.estimation import _lti_run

TRANSLATION = {"X_theta": -9.0, "X_u": -0.3, "Y_phi": 9.0, "Y_v": -0.3}
SIM_DT = 0.02
ROLL_PITCH = (
    "Y_phi",
    "Y_v",
    "L_phi",
    "L_p",
    "L_delta",
    "X_theta",
    "X_u",
    "M_theta",
    "M_q",
    "M_delta",
)


def truth_aircraft():
    ac = load_aircraft("3dr-solo-2018")
    for rate in ac.ascent_rates:
        for name, value in TRANSLATION.items():
            ac = ac.with_parameter(rate, name, value)
    return ac


def truth_value(ac, name, rate):
    if name.startswith("tau_"):
        return SIM_DT / 2  # the simulator holds each command for one step
    return ac.parameters(rate)[name].value


def flights(ac, rate, n, minutes, folder, seed0):
    if rate == 0:
        axes, per = ("roll", "pitch", "throttle", "yaw"), 2
    else:
        axes, per = ("roll", "pitch"), 3
    duration = (minutes * 60.0 - 8.0) / (len(axes) * per) - 8.0
    plan = identification_plan(axes, duration=duration, gap=8.0, repeats=per, climb_rate=rate)
    paths = []
    for k in range(n):
        sim = simulate_flight(
            ac, plan, wind=None, seed=seed0 + k, dt=SIM_DT, noise=SensorNoise(gps_interval=0.1)
        )
        paths.append(write_dataflash_log(sim, folder / f"rate{rate:g}_{k}.bin"))
    return paths


def accuracy(ac, rates, n, minutes, folder):
    print(f"\n{n} flights of {minutes:g} min per rate; truth X_u = -0.3, X_theta = -9")
    print(
        f"{'rate':>5} {'axis':<7} {'parameter':<10} {'truth':>8} {'estimate':>10} "
        f"{'SE':>8} {'error %':>8} {'z':>6}  ok(10%)"
    )
    worst = 0.0
    for rate in rates:
        paths = flights(ac, rate, n, minutes, folder, 1000 + int(100 * rate))
        t0 = time.perf_counter()
        res = identify([windval.open_dataset(p) for p in paths], rate)
        total = time.perf_counter() - t0
        for axis, r in res.axes.items():
            for name, p in r.parameters.items():
                true = truth_value(ac, name, rate)
                err = 100 * (p.value - true) / abs(true)
                ok = abs(err) <= 10
                if name in ROLL_PITCH:
                    worst = max(worst, abs(err))
                print(
                    f"{rate:>5g} {axis:<7} {name:<10} {true:>8.3f} {p.value:>10.4f} "
                    f"{p.standard_error:>8.4f} {err:>+8.2f} "
                    f"{(p.value - true) / p.standard_error:>+6.2f}"
                    f"  {'yes' if ok else 'NO'}"
                )
            print(
                f"{rate:>5g} {axis:<7} structure {'= paper' if r.matches_paper else r.structure}, "
                f"{r.seconds:.2f} s, validation RMSE ({r.validation_kind}) "
                + ", ".join(f"{o} {v:.3g}" for o, v in r.validation_rmse.items())
            )
        print(f"{rate:>5g} identify() total {total:.1f} s")
    print(f"largest roll/pitch parameter error: {worst:.2f} % (target 10 %)")


def calibration(ac, runs, folder):
    zs: dict[str, list[float]] = {}
    plan = identification_plan(duration=60.0, gap=8.0)
    for run in range(runs):
        paths = []
        for k in range(2):
            sim = simulate_flight(
                ac,
                plan,
                wind=None,
                seed=5000 + 10 * run + k,
                dt=SIM_DT,
                noise=SensorNoise(gps_interval=0.1),
            )
            paths.append(write_dataflash_log(sim, folder / f"cal{k}.bin"))
        res = identify([windval.open_dataset(p) for p in paths], 0.0)
        for r in res.axes.values():
            for name, p in r.parameters.items():
                zs.setdefault(name, []).append(
                    (p.value - truth_value(ac, name, 0.0)) / p.standard_error
                )
    print(f"\nstandard-error calibration over {runs} runs of two 5-minute flights:")
    print(f"{'parameter':<11} {'mean z':>7} {'RMS z':>6} {'|z|<2':>6}")
    for name, v in zs.items():
        v = np.array(v)
        print(
            f"{name:<11} {v.mean():>+7.2f} {np.sqrt(np.mean(v**2)):>6.2f} "
            f"{np.mean(np.abs(v) < 2):>6.2f}"
        )


def kernel():
    a = np.array([[0.0, 1.0], [-6.2, -1.5]])
    b = np.array([[0.0, 0.0], [6.6, 1.0]])
    phi, gam = zoh(a, b, 0.025)
    n = 20000
    w = np.column_stack([np.sin(np.arange(n) * 0.01), np.ones(n)])
    x0 = np.zeros(2)
    _lti_run(phi, gam, x0, w, 1, n)  # compile / load the cache
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        ours = _lti_run(phi, gam, x0, w, 1, n)
    t_ours = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    _, _, ref = scipy.signal.dlsim((phi, gam, np.eye(2), np.zeros((2, 2)), 0.025), w, x0=x0)
    t_dlsim = time.perf_counter() - t0
    t0 = time.perf_counter()
    plain = _lti_run.py_func(phi, gam, x0, w, 1, n)
    t_plain = time.perf_counter() - t0
    assert np.allclose(ours, ref) and np.allclose(ours, plain)
    print(
        f"\nsimulation kernel, {n} steps of a 2-state model: numba {1e3 * t_ours:.2f} ms, "
        f"scipy.signal.dlsim {1e3 * t_dlsim:.1f} ms ({t_dlsim / t_ours:.0f}x), "
        f"plain Python loop {1e3 * t_plain:.0f} ms ({t_plain / t_ours:.0f}x)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[0.0, 1.0])
    parser.add_argument("--flights", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=8.0)
    parser.add_argument("--calibration", type=int, default=8)
    args = parser.parse_args()
    ac = truth_aircraft()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        accuracy(ac, args.rates, args.flights, args.minutes, folder)
        if args.calibration:
            calibration(ac, args.calibration, folder)
    kernel()


if __name__ == "__main__":
    main()
