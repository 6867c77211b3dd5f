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
import pandas as pd
import pytest

import windval
from windval.cli import main
from windval.config.aircraft import load_aircraft, save_aircraft
from windval.errors import ConfigError, DataError
from windval.simulate import write_dataflash_log
from windval.simulate.linear import (
    FlightPlan,
    SensorNoise,
    identification_plan,
    simulate_flight,
)
from windval.uas.sysid import (
    AXES,
    SysidSettings,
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


def _opened(paths):
    """The UAS states of flight logs (``identify`` takes datasets)."""
    return [windval.open_dataset(p) for p in paths]


@pytest.fixture(scope="module")
def flights(truth, tmp_path_factory):
    folder = tmp_path_factory.mktemp("sysid")
    plan = identification_plan(duration=60.0, gap=8.0)
    return [_log(truth, plan, 300 + k, folder / f"flight{k}.bin") for k in range(3)]


@pytest.fixture(scope="module")
def result(flights):
    return identify(_opened(flights[:2]), 0.0, validation=_opened(flights[2:]))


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
        identify(_opened([quiet]), 0.0, axes=["pitch"])
    short = _log(truth, identification_plan(("pitch",), duration=12.0), 8, tmp_path / "short.bin")
    with pytest.raises(DataError, match=r"pitch excitation lasts .* at least 20 s"):
        identify(_opened([short]), 0.0, axes=["pitch"])
    two = _log(
        truth, identification_plan(("roll", "pitch"), duration=30.0), 9, tmp_path / "two.bin"
    )
    with pytest.raises(DataError, match="no yaw excitation"):
        identify(_opened([two]), 0.0, axes=["yaw"])
    assert main(["sysid", str(quiet), "--ascent-rate", "0", "-o", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("windval: error:") and "excitation" in err and err[-1] == "\n"
    assert err.count("\n") == 1


def test_a_climb_rate_merges_into_a_multi_rate_descriptor(result, truth, tmp_path):
    plan = identification_plan(("roll", "pitch"), duration=60.0, gap=8.0, climb_rate=1.0)
    climb = _log(truth, plan, 21, tmp_path / "climb.bin")
    at1 = identify(_opened([climb]), 1.0)
    assert at1.axes["pitch"].validation_kind == "in-sample"
    # the climb's bias trend: the drag mode's periods in the manoeuvres, by hand
    for axis, eq in (("pitch", "u"), ("roll", "v")):
        drag = at1.axes[axis].stepwise[eq].coefficients[eq]
        seconds = np.median(
            [float(lab.split("+")[-1].split()[0]) for lab in at1.axes[axis].segments]
        )
        periods = seconds * abs(drag) / (2 * np.pi)
        assert at1.axes[axis].bias_trend == max(1, min(5, int(np.floor(periods + 0.5))))
    assert {r.bias_trend for r in result.axes.values()} == {1}  # hover: a straight line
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


def test_output_error_pruning_is_written_into_the_descriptor_history(flights):
    # without the R^2-gain rule the stepwise regression admits the spurious couplings L_v and
    # M_u (partial F 7.6 and 11.8); output error finds them within 2 SE of zero and drops them
    res = identify(
        _opened(flights[:2]), 0.0, axes=["roll", "pitch"], settings=SysidSettings(min_r2_gain=0)
    )
    assert "v" in res.axes["roll"].found["p"] and "u" in res.axes["pitch"].found["q"]
    assert [p.split(" =")[0] for p in res.axes["roll"].pruned] == ["L_v"]
    assert [p.split(" =")[0] for p in res.axes["pitch"].pruned] == ["M_u"]
    history = res.aircraft.history
    for note in res.notes:
        assert f"note: {note}" in history
    dropped = [h for h in history if "output error dropped" in h]
    assert len(dropped) == 2 and "L_v = " in dropped[0] and "M_u = " in dropped[1]


def _excitation_seconds(path, axis):
    """The detected manoeuvres of one axis, in seconds from the log's start."""
    ds = windval.open_dataset(path)
    t0 = ds["time"].values[0]
    rows = zip(
        ds["segment_kind"].values.astype(str),
        ds["segment_start"].values,
        ds["segment_end"].values,
        strict=True,
    )
    return [
        (float((a - t0) / np.timedelta64(1, "s")), float((b - t0) / np.timedelta64(1, "s")))
        for kind, a, b in rows
        if kind == f"excitation_{axis}"
    ]


def test_a_manoeuvre_file_replaces_the_detected_manoeuvres(flights, tmp_path, capsys):
    ((start, _),) = _excitation_seconds(flights[0], "roll")
    end = start + 40.0  # the first 40 s of flight 0's 60-s roll sweep
    csv = tmp_path / "segments.csv"
    csv.write_text(f"# marked by hand\nflight,axis,start,end\n\nflight0,roll,{start!r},{end!r}\n")
    from_file = identify(_opened(flights[:2]), 0.0, axes=["roll"], segments=csv)
    t0 = windval.open_dataset(flights[0])["time"].values[0]
    at = [t0 + np.timedelta64(round(x * 1e9), "ns") for x in (start, end)]
    table = pd.DataFrame({"kind": ["excitation_roll"], "start": [at[0]], "end": [at[1]]})
    from_table = identify(_opened(flights[:2]), 0.0, axes=["roll"], segments={"flight0.bin": table})
    detected = identify(_opened(flights[:2]), 0.0, axes=["roll"])
    r, same, auto = (x.axes["roll"] for x in (from_file, from_table, detected))
    assert r.segments == same.segments
    assert {n: p.value for n, p in r.parameters.items()} == {
        n: p.value for n, p in same.parameters.items()
    }
    # flight 0: the 40 s given; flight 1 (not in the file): its detected sweep
    assert r.segments[0].startswith("flight0.bin") and r.segments[0].endswith("+40 s")
    assert r.segments[1] == auto.segments[1] and r.segments[0] != auto.segments[0]
    assert r.parameters["L_delta"].value != auto.parameters["L_delta"].value
    note = f"{csv} names no manoeuvre of flight1.bin: the detected manoeuvres"
    assert any(n.startswith(note) for n in from_file.notes)
    assert any(h.startswith(f"note: {note}") for h in from_file.aircraft.history)
    out = tmp_path / "mine.yaml"
    args = ["sysid", str(flights[0]), str(flights[1]), "--ascent-rate", "0", "--axes", "roll"]
    assert main([*args, "--segments", str(csv), "-o", str(out)]) == 0
    assert r.segments[0] in capsys.readouterr().out
    written = load_aircraft(out).rate_entry(0.0).parameters["L_delta"].value
    assert written == pytest.approx(r.parameters["L_delta"].value, rel=1e-9)


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("flight,axis,begin,end\nflight0,roll,10,50\n", 1, "the first line .* is the header"),
        ("flight,axis,start,end\nflight0,roll,10\n", 2, "3 fields; a manoeuvre is"),
        ("# c\nflight,axis,start,end\nflight0,rol,10,50\n", 3, "axis: 'rol' is not a sub"),
        ("flight,axis,start,end\nflight0,roll,ten,50\n", 2, "start: 'ten' is not a number"),
        ("flight,axis,start,end\n\nflight0,roll,50,10\n", 3, "end: 10 s is not after"),
        ("flight,axis,start,end\nflight0,roll,-5,10\n", 2, "start: '-5' is not a finite"),
        ("flight,axis,start,end\n,roll,5,10\n", 2, "flight: empty"),
        ("flight,axis,start,end\n", 1, "no manoeuvre in the file"),
        ("flight,axis,start,end\nflight9,roll,10,50\n", 2, "flight: 'flight9' names none"),
        ("flight,axis,start,end\nflight0.bin,roll,10,5000\n", 2, "end: 5000 s is after the end"),
        ("flight,axis,start,end\nflight0,roll,10,12\n", 2, "end: 10-12 s holds 2. samples of"),
    ],
)
def test_a_bad_manoeuvre_file_is_one_line_naming_its_line(
    flights, tmp_path, capsys, text, line, message
):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    out = tmp_path / "x.yaml"
    args = ["sysid", str(flights[0]), "--ascent-rate", "0", "--segments", str(csv), "-o", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"windval: error: {csv}:{line}: ")
    assert __import__("re").search(message, err), err
    assert not out.exists()
    with pytest.raises(ConfigError, match=message) as exc:
        identify(_opened([flights[0]]), 0.0, segments=csv)
    assert (exc.value.path, exc.value.line) == (str(csv), line)


def test_a_barely_excited_yaw_stops_with_an_error_naming_its_command_term(truth, tmp_path, capsys):
    # a normal roll sweep, then a yaw sweep of +-0.003 stick (1.5 us of RC pulse: too timid for
    # the manoeuvre detector, so both are marked by hand): the yaw rate it causes is below the
    # gyro noise and the data cannot determine N_delta (here 0.44 +- 1.1, truth 2.41; four seed
    # pairs in five stop so, the fifth finds 2.0 +- 0.7 in a model without N_psi and N_r)
    plan = identification_plan(("roll", "yaw"), duration=40.0, gap=8.0, stick=0.003)
    logs = [_log(truth, plan, 1000 + k, tmp_path / f"timid{k}.bin") for k in range(2)]
    rows = [
        f"timid{k},{e.axis},{e.start},{e.start + e.duration}"
        for k in range(2)
        for e in plan.excitations
    ]
    csv = tmp_path / "timid.csv"
    csv.write_text("flight,axis,start,end\n" + "\n".join(rows) + "\n")
    with pytest.raises(DataError) as exc:
        identify(_opened(logs), 0.0, axes=["roll", "yaw"], segments=csv)
    msg = exc.value.message
    assert msg.startswith("yaw: the command term N_delta is not determined by these flights (")
    assert msg.endswith("or leave yaw out with --axes roll")
    value, se = (float(x) for x in msg.split("N_delta = ")[1].split(" in output")[0].split(" ± "))
    assert abs(value) < 2 * se
    out = tmp_path / "timid.yaml"
    args = ["sysid", *map(str, logs), "--ascent-rate", "0", "--segments", str(csv), "-o", str(out)]
    assert main([*args, "--axes", "roll,yaw"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "yaw: the command term N_delta is not determined" in err
    assert not out.exists()
    # as the message says: without yaw the identification goes through
    assert main([*args, "--axes", "roll", "-q"]) == 0
    assert out.exists() and capsys.readouterr().out == ""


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


def test_a_campaign_file_passes_its_manoeuvres_on(flights, tmp_path):
    import shutil
    from pathlib import Path
    from types import SimpleNamespace

    import yaml

    from windval.campaign.identification import _identify
    from windval.campaign.schema import load_campaign
    from windval.campaign.tasks import Job, Layout
    from windval.uas.sysid import Manoeuvre

    folder = tmp_path / "data" / "identification"
    folder.mkdir(parents=True)
    logs = [str(shutil.copy(flights[k], folder / f"ident-0.0-{k + 1}.bin")) for k in range(2)]
    ((start, _),) = _excitation_seconds(flights[0], "roll")
    shipped = Path(__file__).resolve().parents[3] / "campaigns" / "kentland-2018.yaml"

    def campaign(end):
        data = yaml.safe_load(shipped.read_text())
        seg = {"flight": "ident-0.0-1", "axis": "roll", "start": start, "end": end}
        data["identification"].update(hover_axes=["roll"], segments=[seg])
        path = tmp_path / "campaign.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return load_campaign(path), path

    def job(camp):
        layout = Layout(tmp_path / "out")
        layout.make()
        plan = SimpleNamespace(campaign=camp)
        params = {"rate": 0.0, "logs": logs}
        return Job("identification/0.0", _identify, plan, layout, (), "", params)  # type: ignore[arg-type]

    camp, _ = campaign(start + 40.0)
    _, info = _identify(job(camp))
    given = identify(
        _opened(logs),
        0.0,
        axes=["roll"],
        segments=[Manoeuvre("ident-0.0-1", "roll", start, start + 40.0)],
    )
    assert info["axes"] == ["roll"]
    # the same as identify with that manoeuvre (which differs from the detected ones' result,
    # test_a_manoeuvre_file_replaces_the_detected_manoeuvres)
    assert info["parameters"]["L_delta"]["value"] == given.axes["roll"].parameters["L_delta"].value
    assert any("names no manoeuvre of ident-0.0-2.bin" in n for n in info["notes"])
    # a manoeuvre past the end of its log: the campaign file, the manoeuvre's line, the field
    camp, path = campaign(5000.0)
    with pytest.raises(
        ConfigError, match=r"identification\.segments\.0\.end: 5000 s is after"
    ) as exc:
        _identify(job(camp))
    assert exc.value.path == str(path.resolve())
    assert exc.value.line == next(
        i
        for i, line in enumerate(path.read_text().splitlines(), 1)
        if "- flight: ident-0.0-1" in line
    )


def test_the_level_scatter_of_hover_flights_becomes_the_trims_standard_error(truth, tmp_path):
    # each flight's attitude reads a constant offset off level (an EKF's level error): in
    # the velocity equation it is a bias -g_att * offset, and its scatter over the flights is
    # the standard error of the level the estimator assumes
    import dataclasses

    plan = identification_plan(duration=60.0, gap=8.0)
    offsets = [(0.3, -0.25), (-0.2, 0.15), (0.1, 0.05)]  # roll, pitch (deg) per flight
    logs = []
    for k, (d_roll, d_pitch) in enumerate(offsets):
        sim = simulate_flight(
            truth, plan, wind=None, seed=300 + k, dt=SIM_DT, noise=SensorNoise(gps_interval=0.1)
        )
        sim = dataclasses.replace(
            sim, roll=sim.roll + np.radians(d_roll), pitch=sim.pitch + np.radians(d_pitch)
        )
        logs.append(write_dataflash_log(sim, tmp_path / f"level{k}.bin"))
    res = identify(_opened(logs), 0.0, axes=["roll", "pitch"])
    trim = res.aircraft.conventions.attitude_trim
    # RMS by hand: roll sqrt((0.09 + 0.04 + 0.01) / 3) = 0.2160, pitch
    # sqrt((0.0625 + 0.0225 + 0.0025) / 3) = 0.1708 degrees
    assert np.degrees(trim["phi"].se) == pytest.approx(0.216, abs=0.04)
    assert np.degrees(trim["theta"].se) == pytest.approx(0.171, abs=0.04)
    assert trim["phi"].value == 0.0 and trim["theta"].value == 0.0  # the level is not moved
    assert "scatter (RMS) of the level" in trim["phi"].note
    # the estimator carries it as a systematic source of its own
    w = estimate_wind(windval.open_dataset(logs[0]), aircraft=res.aircraft)
    assert {"phi_trim", "theta_trim"} <= set(w["wind_error_source"].values.tolist())
    merged = merge_descriptors([res.aircraft.model_copy(update={"name": "x"})])
    assert merged.conventions.attitude_trim["phi"].se == trim["phi"].se


def test_a_drag_derivative_the_flights_do_not_determine_stops_with_what_to_fly(
    truth, tmp_path, capsys
):
    # the known model without drag (X_u = Y_v = 0: the wind does not enter at all): the drag
    # derivatives are forced into the structure, found indistinguishable from zero (or of the
    # wrong sign), and no wind model is written unless asked, marked
    nodrag = truth.with_parameter(0.0, "X_u", 0.0).with_parameter(0.0, "Y_v", 0.0)
    plan = identification_plan(("roll", "pitch"), duration=40.0, gap=8.0)
    logs = [_log(nodrag, plan, 500 + k, tmp_path / f"nodrag{k}.bin") for k in range(2)]
    states = [windval.open_dataset(p) for p in logs]
    with pytest.raises(DataError) as exc:
        identify(states, 0.0, axes=["roll", "pitch"])
    msg = exc.value.message
    assert "is not determined by these flights" in msg and "steady translation" in msg
    assert msg.startswith(("roll: Y_v = ", "pitch: X_u = "))
    out = tmp_path / "nodrag.yaml"
    args = ["sysid", *map(str, logs), "--ascent-rate", "0", "--axes", "roll,pitch", "-o", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no wind model is written" in err and not out.exists()
    marked = identify(states, 0.0, axes=["roll", "pitch"],
                      settings=SysidSettings(undetermined_drag="mark"))  # fmt: skip
    for axis, eq, reg in (("roll", "v", "v"), ("pitch", "u", "u")):
        assert reg in marked.axes[axis].structure[eq]  # forced in, never pruned
    assert marked.aircraft.warning.startswith("Drag derivative(s) NOT DETERMINED")
    entry = marked.aircraft.rate_entry(0.0).parameters
    flagged = [n for n in ("X_u", "Y_v") if entry[n].note.startswith("NOT DETERMINED")]
    assert flagged and all(any(u.startswith(n) for a in marked.axes.values()
                               for u in a.undetermined) for n in flagged)  # fmt: skip


def test_a_model_blind_to_the_wind_is_refused_in_plain_words(truth):
    from windval.uas.sysid.identification import _require_detectable

    _require_detectable(truth, 0.0)  # the known model senses the wind
    blind = truth.with_parameter(0.0, "Y_v", 0.0)
    msg = r"cannot sense the y wind \(its drag derivative Y_v is 0\)"
    with pytest.raises(DataError, match=msg):
        _require_detectable(blind, 0.0)
