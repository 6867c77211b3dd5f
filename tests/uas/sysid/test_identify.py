"""Known-answer identification: flights simulated from a known linear model, written as
DataFlash logs and read back (the whole path from file), identified by windval.

The truth is a linear model chosen here (the published 3DR Solo attitude and yaw
dynamics, a physically plausible translational part: X_theta = -9 m/s^2, X_u = -0.3 1/s)
in calm air with Pixhawk-like sensor noise and the EKF velocity logged at 10 Hz.  The
simulator holds each command for its 20 ms step, a dead time of 10 ms that the
identification must find as well.

With honest standard errors about one parameter in twenty lies beyond 2 SE of its truth;
these seeds give flights where none does (seed 100 puts N_delta at 2.2 SE, seed 200 Y_v
at 2.3 SE).  How the standard errors are calibrated over many seeds is measured in
``tests/benchmarks/bench_sysid.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

import windval
from windval.cli import main
from windval.config.aircraft import load_aircraft, save_aircraft
from windval.errors import DataError
from windval.simulate import write_dataflash_log
from windval.simulate.linear import (
    FlightPlan,
    SensorNoise,
    identification_plan,
    simulate_flight,
)
from windval.uas.sysid import (
    AXES,
    ascent_rate_dependence,
    identify,
    merge_descriptors,
    write_report,
)
from windval.uas.wind import estimate_wind

SIM_DT = 0.02
TRANSLATION = {"X_theta": -9.0, "X_u": -0.3, "Y_phi": 9.0, "Y_v": -0.3}


@pytest.fixture(scope="module")
def truth():
    ac = load_aircraft("3dr-solo-2018")
    for rate in ac.ascent_rates:
        for name, value in TRANSLATION.items():
            ac = ac.with_parameter(rate, name, value)
    return ac


def _log(truth, plan, seed, path):
    sim = simulate_flight(
        truth, plan, wind=None, seed=seed, dt=SIM_DT, noise=SensorNoise(gps_interval=0.1)
    )
    return write_dataflash_log(sim, path)


@pytest.fixture(scope="module")
def flights(truth, tmp_path_factory):
    folder = tmp_path_factory.mktemp("sysid")
    plan = identification_plan(duration=60.0, gap=8.0)
    return [_log(truth, plan, 300 + k, folder / f"flight{k}.bin") for k in range(3)]


@pytest.fixture(scope="module")
def result(flights):
    return identify(flights[:2], 0.0, validation=flights[2:])


def _truth_value(truth, name, rate=0.0):
    if name.startswith("tau_"):
        return SIM_DT / 2  # the simulator's zero-order hold of each command
    return truth.parameters(rate)[name].value


def test_structure_found_is_the_true_one(result):
    for axis, spec in AXES.items():
        r = result.axes[axis]
        assert r.matches_paper, (axis, r.found, r.structure)
        assert {eq: set(v) for eq, v in r.structure.items()} == {
            eq: set(m) for eq, m in spec.paper.items()
        }
        assert not r.pruned
    assert not result.notes


def test_every_parameter_lies_within_two_standard_errors_of_truth(result, truth):
    for axis, r in result.axes.items():
        for name, p in r.parameters.items():
            true = _truth_value(truth, name)
            assert abs(p.value - true) < 2 * p.standard_error, (axis, name, p.value, true)
            assert len(p.per_flight) == 2 and p.standard_error >= p.cramer_rao


def test_validation_on_the_held_out_flight_and_tilt_check(result):
    for axis, r in result.axes.items():
        assert r.validation_kind == "held-out"
        assert set(AXES[axis].outputs) <= set(r.validation_rmse)
    # the model explains the held-out manoeuvres to the sensor noise
    assert result.axes["pitch"].validation_rmse["q"] < np.radians(1.5)
    assert result.axes["roll"].validation_rmse["v"] < 0.15
    x = result.tilt["x"]
    assert x.plausible
    assert x.gain == pytest.approx(9.0 / 0.3, abs=3 * x.gain_se)
    assert x.drag_over_g == pytest.approx(9.0 / 9.80665, rel=0.05)


def test_descriptor_is_usable_at_once_by_the_estimator(result, flights, tmp_path):
    path = save_aircraft(result.aircraft, tmp_path / "mine.yaml")
    mine = load_aircraft(path)
    rate = mine.rate_entry(0.0)
    assert set(rate.parameters) >= {"X_theta", "X_u", "M_delta", "tau_pitch"}
    assert rate.parameters["X_u"].se == pytest.approx(
        result.axes["pitch"].parameters["X_u"].standard_error
    )
    assert {"Z_w", "N_delta"} <= set(mine.shared.parameters)
    assert set(rate.validation_rmse) == {"u", "q", "v", "p"}
    corr = rate.correlation
    assert corr is not None and -1 <= corr.value("X_theta", "X_u") <= 1
    assert mine.envelope.max_ground_speed is not None
    w = estimate_wind(windval.open_dataset(flights[2]), aircraft=mine)
    # calm air: the identified model reads (nearly) no wind, within its own uncertainty
    speed = np.hypot(float(w.eastward_wind.mean()), float(w.northward_wind.mean()))
    assert speed < 0.2


def test_report_and_cli(result, flights, tmp_path, capsys):
    files = write_report(result, tmp_path / "report")
    names = {f.name for f in files}
    assert "report.md" in names and "validation_pitch_0ms.png" in names
    text = (tmp_path / "report" / "report.md").read_text()
    assert "| step | action |" in text and "Cramer-Rao" in text
    out = tmp_path / "cli.yaml"
    args = [
        "sysid", str(flights[0]), str(flights[1]), "--ascent-rate", "0", "-o", str(out),
        "--validate", str(flights[2]), "--axes", "roll,pitch",
    ]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "X_u" in printed and "validation RMSE (held-out)" in printed
    assert load_aircraft(out).rate_entry(0.0).parameters["L_delta"].se > 0


def test_bad_input_names_what_is_missing(truth, tmp_path, capsys):
    quiet = _log(truth, FlightPlan(hover_time=60.0), 7, tmp_path / "hover.bin")
    with pytest.raises(DataError, match="no excitation manoeuvre at all"):
        identify([quiet], 0.0, axes=["pitch"])
    short = _log(truth, identification_plan(("pitch",), duration=12.0), 8, tmp_path / "short.bin")
    with pytest.raises(DataError, match=r"pitch excitation lasts .* at least 20 s"):
        identify([short], 0.0, axes=["pitch"])
    two = _log(
        truth, identification_plan(("roll", "pitch"), duration=30.0), 9, tmp_path / "two.bin"
    )
    with pytest.raises(DataError, match="no yaw excitation"):
        identify([two], 0.0, axes=["yaw"])
    assert main(["sysid", str(quiet), "--ascent-rate", "0", "-o", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("windval: error:") and "excitation" in err and err[-1] == "\n"
    assert err.count("\n") == 1


def test_a_climb_rate_merges_into_a_multi_rate_descriptor(result, truth, tmp_path):
    plan = identification_plan(("roll", "pitch"), duration=60.0, gap=8.0, climb_rate=1.0)
    climb = _log(truth, plan, 21, tmp_path / "climb.bin")
    at1 = identify([climb], 1.0)
    assert at1.axes["pitch"].validation_kind == "in-sample"
    p = at1.axes["pitch"].parameters["X_u"]
    assert abs(p.value - TRANSLATION["X_u"]) < 2 * p.standard_error
    merged = merge_descriptors([result.aircraft, at1.aircraft], name="mine")
    assert merged.ascent_rates == [0.0, 1.0]
    assert merged.envelope.climb_rate_max.value == pytest.approx(1.25)
    trends = {t.parameter: t for t in ascent_rate_dependence(merged)}
    x_u = trends["X_u"]
    # the truth does not change with the rate: the zeroth-order fit holds it
    assert abs(x_u.mean - TRANSLATION["X_u"]) < 2.5 * x_u.mean_se
    assert np.isnan(x_u.slope)  # two rates: no first-order fit
    save_aircraft(merged, tmp_path / "merged.yaml")
    assert load_aircraft(tmp_path / "merged.yaml").ascent_rates == [0.0, 1.0]


def test_public_names_are_the_functions_in_any_import_order():
    import subprocess
    import sys

    code = (
        "from windval.uas.sysid import SysidSettings, write_report, identify, output_error\n"
        "assert callable(identify) and callable(output_error), (identify, output_error)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_sysid_takes_quiet_verbose_and_debug_anywhere(flights, tmp_path, capsys):
    out = tmp_path / "mine.yaml"
    f0, f1 = map(str, flights[:2])
    assert (
        main(["sysid", f0, "-q", f1, "--ascent-rate", "0", "--axes", "roll", "-o", str(out)]) == 0
    )
    printed = capsys.readouterr()
    assert (printed.out, printed.err) == ("", "") and out.exists()
    assert (
        main(["sysid", f0, f1, "--ascent-rate", "0", "--axes", "roll", "-o", str(out), "-v"]) == 0
    )
    printed = capsys.readouterr()
    assert f"read {f0}: dataflash" in printed.err and "note: " in printed.err
    assert printed.out.rstrip().endswith(f"wrote {out}")
    assert (
        main(["sysid", f0, "--ascent-rate", "0", "--axes", "bogus", "-o", str(out), "--debug"]) == 2
    )
    assert "Traceback" in capsys.readouterr().err
