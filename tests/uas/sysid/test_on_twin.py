"""Parameters identified from the twin's identification flights reproduce the twin's hover response.

The oracle is the twin's own physics (``windval.simulate.twin``: a nonlinear rigid body with
RotorPy's rotor aerodynamics under an ArduCopter-like controller, which imports nothing of
``windval.uas``): the steady tilt the twin takes in a steady wind, measured by flying it, is
compared with the tilt the identified linear model predicts (``X_u / X_theta`` in pitch,
``Y_v / Y_phi`` in roll); the identified model's output on a held-out identification flight is
compared with that flight's measurements.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import windval
from tests.simulate.twin.hover import hover as _hover
from windval.campaign.twin import identification_flights
from windval.cli import main
from windval.uas.sysid import identify

#: Steady wind of the hover checks [m/s]: small enough for the linear model's range.
WIND = 2.0


@pytest.fixture(scope="module")
def hover_logs(tmp_path_factory):
    logs = identification_flights(out=tmp_path_factory.mktemp("twin-id"), ascent_rates=[0.0])
    assert len(logs) == 3
    return logs


@pytest.fixture(scope="module")
def hover_identification(hover_logs):
    states = [windval.open_dataset(p) for p in hover_logs]
    return identify(states[:2], 0.0, validation=states[2:], axes=["roll", "pitch"])


def test_identified_tilt_per_wind_is_the_twins_steady_tilt(hover_identification):
    res = hover_identification
    pitch, roll = res.axes["pitch"].parameters, res.axes["roll"].parameters
    # the wind from straight ahead (heading 0, from north) tilts the nose down only ...
    ahead = _hover(WIND, 0.0, 0.0)
    twin_pitch = float(np.mean(ahead["pitch"]))
    # steady state (seed notes 1.6): W_x = (X_theta / X_u) theta, here W_x = -WIND
    model_pitch = -WIND * pitch["X_u"].value / pitch["X_theta"].value
    assert twin_pitch < 0 and model_pitch < 0
    assert model_pitch == pytest.approx(twin_pitch, rel=0.12)
    # ... the wind from the right (from east, heading north) rolls the right wing down
    right = _hover(WIND, 90.0, 0.0)
    twin_roll = float(np.mean(right["roll"]))
    # W_y = (Y_phi / Y_v) phi, here W_y = -WIND (blowing towards the left)
    model_roll = -WIND * roll["Y_v"].value / roll["Y_phi"].value
    assert twin_roll > 0 and model_roll > 0
    assert model_roll == pytest.approx(twin_roll, rel=0.12)
    # and the identification's own tilt check agrees with the flown tilt within its range
    flown = math.degrees(abs(twin_pitch)) / WIND
    lo, hi = res.tilt["x"].deg_per_mps_range
    assert lo * 0.9 <= flown <= hi * 1.1


def test_identified_model_follows_a_held_out_flight(hover_identification):
    res = hover_identification
    for axis, (angle, velocity) in {"pitch": ("theta", "u"), "roll": ("phi", "v")}.items():
        result = res.axes[axis]
        assert result.validation_kind != "in-sample"
        traces = result.validation_traces
        measured = np.concatenate([t[velocity] for t in traces])
        # the model explains most of the velocity the excitation produced
        assert result.validation_rmse[velocity] < 0.35 * np.nanstd(measured)
        assert result.validation_rmse[angle] < 0.35 * np.nanstd(
            np.concatenate([t[angle] for t in traces])
        )


def test_a_yaw_the_flights_do_not_determine_stops_before_anything_is_written(
    hover_logs, tmp_path, capsys
):
    # the twin's yaw is a rate command whose rate loop is faster than the data resolve: on one
    # of the two flights output error runs off towards a static gain (N_r and N_delta 1e6 and
    # more, their ratio about -4), so the command term is undetermined. sysid used to prune
    # its way to a yaw model that wrote here: dr/dt ~ psi alone, or ~ d_yaw with a dead time
    # of -1.7 s (which term went first depended on the machine); yaw-rate RMSE 0.94 rad/s
    out = tmp_path / "x.yaml"
    first, second, held = map(str, hover_logs)
    args = ["sysid", first, second, "--validate", held, "--ascent-rate", "0", "-o", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("windval: error: yaw: the command term N_delta is not determined")
    assert err.rstrip().endswith("or leave yaw out with --axes plunge,roll,pitch")
    assert not out.exists()


def test_sysid_fits_the_drag_curve_of_a_drag_flight(hover_logs, tmp_path, capsys):
    # the twin's drag flight (steady translations at 3-6 m/s); the oracle is the airframe's
    # parasitic drag c_D / m (RotorPy's model, which imports nothing of windval.uas)
    from windval.config.aircraft import load_aircraft
    from windval.simulate.twin.airframe import SOLO

    (drag,) = identification_flights(out=tmp_path / "twin", ascent_rates=[], drag=True)
    out = tmp_path / "with-drag.yaml"
    first, second, _ = map(str, hover_logs)
    args = ["sysid", first, second, "--ascent-rate", "0", "--axes", "roll,pitch",
            "--drag", str(drag), "-o", str(out)]  # fmt: skip
    assert main(args) == 0
    assert "drag curve: k2 = " in capsys.readouterr().out
    ac = load_aircraft(out)
    assert ac.drag is not None
    q = ac.drag.quadratic
    # one flight's two axes trade k1 against k2 (seed 0: roll 0.0066, pitch 0.0099 m-1); the
    # SE takes their difference, and must hold the truth
    assert abs(q.value - SOLO.drag[0] / SOLO.mass) < 3 * q.se
    assert q.value == pytest.approx(SOLO.drag[0] / SOLO.mass, rel=0.3)
    assert ac.rate_entry(0.0).drag_reference_airspeed is not None
