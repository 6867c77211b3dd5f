"""Aircraft descriptor, model assembly, observability and steady-state gains."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from windval.config.aircraft import Aircraft, load_aircraft, parse_units, save_aircraft
from windval.errors import ConfigError, ModelError
from windval.simulate.linear import FlightPlan, SensorNoise, simulate_flight
from windval.uas.models import (
    augmented_model,
    linear_model,
    model_from_parameters,
    observability,
    static_inversion,
    steady_tilt_gains,
)

RATES = (0.0, 0.5, 1.0, 1.5, 2.0)


@pytest.fixture(scope="module")
def solo() -> Aircraft:
    return load_aircraft("3dr-solo-2018")


# -- descriptor ----------------------------------------------------------------------------


def test_descriptor_identity(solo: Aircraft) -> None:
    assert (solo.make, solo.model) == ("3DR", "Solo")
    assert "Green Cube" in solo.autopilot and solo.firmware == "ArduCopter"
    assert solo.mass.si({"kg": 1}) == 1.5
    assert solo.ascent_rates == list(RATES)
    assert solo.conventions.frame == "heading"
    assert solo.conventions.state_order == [
        "x",
        "y",
        "z",
        "phi",
        "theta",
        "psi",
        "u",
        "v",
        "w",
        "p",
        "q",
        "r",
    ]
    assert solo.conventions.inputs["d_pitch"].units == "rad"
    assert "10.3390/s20051341" in solo.source.doi
    assert "7-10 degrees" in solo.warning
    assert solo.envelope.climb_rate_min.si() == -0.25
    assert solo.envelope.climb_rate_max.si() == 2.25
    assert solo.envelope.max_tilt.si({}) == pytest.approx(np.radians(30.0))


@pytest.mark.parametrize(
    ("rate", "name", "value", "se"),
    [
        # plunge / yaw table (shared)
        (0.0, "Z_w", -0.55, 0.28),
        (1.5, "Z_delta", -1.71, 0.79),
        (2.0, "N_psi", -1.71, 0.41),
        (0.5, "N_r", -0.84, 0.53),
        (1.0, "N_delta", 2.41, 1.18),
        # roll table (headed "Pitch Model" in the paper)
        (0.0, "Y_v", -0.49, 0.68),
        (1.0, "Y_v", -0.70, 2.33),
        (0.0, "L_phi", -4.54, 4.17),
        (1.5, "Y_phi", 4.68, 0.21),
        (2.0, "L_delta", 9.68, 0.65),
        (0.5, "L_p", -1.15, 0.22),
        # pitch table
        (0.0, "X_theta", -4.03, 0.10),
        (2.0, "X_theta", -8.02, 0.68),
        (0.5, "X_u", -0.61, 0.08),
        (1.0, "M_delta", 10.80, 1.98),
        (1.5, "M_theta", -4.44, 0.23),
        (2.0, "M_q", -2.09, 0.84),
    ],
)
def test_descriptor_matches_paper_tables(
    solo: Aircraft, rate: float, name: str, value: float, se: float
) -> None:
    q = solo.parameters(rate)[name]
    assert q.value == value
    assert q.se == se


def test_descriptor_validation_rmse(solo: Aircraft) -> None:
    assert solo.shared.validation_rmse["w"].value == 0.44
    assert solo.shared.validation_rmse["r"].value == 2.59
    assert solo.rate_entry(0.5).validation_rmse["u"].value == 0.59
    assert solo.rate_entry(1.0).validation_rmse["p"].value == 0.90
    assert solo.rate_entry(2.0).validation_rmse["q"].value == 0.28


def test_observer_defaults_in_si(solo: Aircraft) -> None:
    obs = solo.observer
    assert obs.measurement_sigma["theta"].si({}) == pytest.approx(np.radians(0.5))
    assert obs.measurement_sigma["p"].si({"s": -1}) == pytest.approx(np.radians(1.0))
    assert obs.measurement_sigma["Vz"].si({"m": 1, "s": -1}) == 0.15
    assert obs.process_psd["velocity"].si({"m": 2, "s": -3}) == 0.05
    assert obs.wind_time_constant.si({"s": 1}) == 1.2


def test_units_parser() -> None:
    assert parse_units("m s-2") == (1.0, {"m": 1, "s": -2})
    assert parse_units("1/(kg m^2)") == (1.0, {"kg": -1, "m": -2})
    f, d = parse_units("deg s-1")
    assert f == pytest.approx(np.pi / 180) and d == {"s": -1}
    assert parse_units("rad2 s-3") == (1.0, {"s": -3})
    assert parse_units("km h-1") == (pytest.approx(1 / 3.6), {"m": 1, "s": -1})
    with pytest.raises(ValueError, match="unknown unit"):
        parse_units("wibble")
    with pytest.raises(ValueError, match="dimension"):
        parse_units("degC")  # a temperature: no aircraft parameter has one


def test_save_load_round_trip(solo: Aircraft, tmp_path: Path) -> None:
    path = save_aircraft(solo, tmp_path / "copy.yaml")
    assert load_aircraft(path) == solo
    assert load_aircraft(str(path)) == solo
    assert [p.name for p in tmp_path.iterdir()] == ["copy.yaml"]  # no temporary left
    changed = solo.with_parameter(1.0, "X_u", -0.9)
    save_aircraft(changed, path)
    assert load_aircraft(path).parameters(1.0)["X_u"].value == -0.9
    assert load_aircraft(path).parameters(1.0)["X_u"].se == 0.19


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


def _lines(solo: Aircraft, tmp_path: Path) -> list[str]:
    return (save_aircraft(solo, tmp_path / "good.yaml")).read_text().splitlines()


def test_loader_errors_have_lines(solo: Aircraft, tmp_path: Path) -> None:
    lines = _lines(solo, tmp_path)
    # wrong units on one parameter: the error points at that parameter's line
    i = next(k for k, s in enumerate(lines) if s.strip().startswith("X_u:"))
    j = next(k for k in range(i, len(lines)) if "units:" in lines[k])
    bad = [*lines]
    bad[j] = bad[j].replace("s-1", "m s-1")
    with pytest.raises(ConfigError) as err:
        load_aircraft(_write(tmp_path, "\n".join(bad)))
    assert err.value.line in (i + 1, j + 1)
    assert "X_u" in err.value.message and "dimension" in err.value.message
    # an unknown field
    bad = [*lines]
    bad.insert(1, "colour: red")
    with pytest.raises(ConfigError) as err:
        load_aircraft(_write(tmp_path, "\n".join(bad)))
    assert err.value.line == 2 and "colour" in err.value.message
    # an unknown parameter name
    bad = [*lines]
    bad.insert(i, bad[i].replace("X_u:", "X_uu:"))
    with pytest.raises(ConfigError) as err:
        load_aircraft(_write(tmp_path, "\n".join(bad)))
    assert err.value.line == i + 1 and "X_uu" in err.value.message
    # YAML syntax
    with pytest.raises(ConfigError) as err:
        load_aircraft(_write(tmp_path, "name: [unclosed\nmake: x\n"))
    assert err.value.line is not None and str(err.value.path).endswith("bad.yaml")
    # duplicate key
    bad = [*lines]
    bad.insert(1, lines[0])
    with pytest.raises(ConfigError) as err:
        load_aircraft(_write(tmp_path, "\n".join(bad)))
    assert "duplicate" in err.value.message and err.value.line == 2


def test_loader_unknown_name() -> None:
    with pytest.raises(ConfigError, match="unknown"):
        load_aircraft("no-such-aircraft")
    with pytest.raises(ConfigError, match="not found"):
        load_aircraft("/nonexistent/dir/aircraft.yaml")


# -- assembly ------------------------------------------------------------------------------


def test_state_input_and_wind_matrices(solo: Aircraft) -> None:
    m = linear_model(solo, 1.0)
    x, y, z, phi, th, psi, u, v, w, p, q, r = range(12)
    assert m.A.shape == (12, 12) and m.B.shape == (12, 4) and m.Gamma.shape == (12, 3)
    assert m.A[x, u] == m.A[y, v] == m.A[z, w] == 1
    assert m.A[phi, p] == m.A[th, q] == m.A[psi, r] == 1
    assert (m.A[u, th], m.A[u, u]) == (-6.27, -0.80)
    assert (m.A[v, phi], m.A[v, v]) == (4.73, -0.70)
    assert (m.A[p, phi], m.A[p, p], m.B[p, 0]) == (-5.87, -1.62, 8.52)
    assert (m.A[q, th], m.A[q, q], m.B[q, 1]) == (-8.63, -2.63, 10.80)
    assert (m.A[w, w], m.B[w, 2]) == (-0.55, -1.71)
    assert (m.A[r, psi], m.A[r, r], m.B[r, 3]) == (-1.71, -0.84, 2.41)
    assert np.count_nonzero(m.A) == 6 + 11 and np.count_nonzero(m.B) == 4
    assert np.array_equal(m.Gamma, np.vstack([np.eye(3), np.zeros((9, 3))]))
    body = linear_model(solo, 1.0, frame="body")
    assert (body.A[x, th], body.A[y, phi]) == (-1.0, 1.0)


def test_augmented_systems(solo: Aircraft) -> None:
    m = linear_model(solo, 0.5)
    paper = augmented_model(m, "paper")
    assert paper.A_A.shape == (15, 15) and paper.B_A.shape == (15, 4)
    assert paper.C_A.shape == (12, 15)
    assert np.array_equal(paper.A_A[:12, :12], m.A) and np.array_equal(paper.A_A[:12, 12:], m.Gamma)
    assert not paper.A_A[12:].any() and not paper.B_A[12:].any()
    expected_c = np.hstack([np.eye(12), np.vstack([np.zeros((6, 3)), np.eye(3), np.zeros((3, 3))])])
    assert np.array_equal(paper.C_A, expected_c)
    red = augmented_model(m, "reduced")
    assert red.A.shape == (12, 12) and red.C.shape == (9, 12)
    assert red.output_names == ("phi", "theta", "psi", "Vx", "Vy", "Vz", "p", "q", "r")
    assert red.wind_states == (9, 10, 11)
    # correlated wind random walk: +1 on the wind, -1 on the air-relative velocity
    col = red.noise_names.index("n_Wx")
    assert red.G[red.state_names.index("Wx"), col] == 1
    assert red.G[red.state_names.index("u"), col] == -1


# -- observability -------------------------------------------------------------------------


@pytest.mark.parametrize("rate", RATES)
def test_rank_15_for_all_rates(solo: Aircraft, rate: float) -> None:
    rep = observability(linear_model(solo, rate))
    assert rep.rank == 15 and rep.observable and rep.detectable
    assert rep.wind_observable == {"x": True, "y": True, "z": True}


@pytest.mark.parametrize(("par", "axis"), [("X_u", "x"), ("Y_v", "y"), ("Z_w", "z")])
def test_zero_drag_loses_one_wind_component(solo: Aircraft, par: str, axis: str) -> None:
    m = linear_model(solo, 0.0).with_parameters(**{par: 0.0})
    rep = observability(m)
    assert rep.rank == 14
    assert not rep.wind_observable[axis]
    assert sum(rep.wind_observable.values()) == 2
    if axis != "z":
        with pytest.raises(ModelError, match="unobservable"):
            rep.require()


def test_output_subsets(solo: Aircraft) -> None:
    red = augmented_model(linear_model(solo, 0.0), "reduced")
    assert observability(red).rank == 12
    assert observability(red, ["phi", "theta", "psi", "Vx", "Vy", "Vz"]).rank == 12
    assert observability(red, ["Vx", "Vy", "Vz"]).rank == 10  # yaw unobservable, still ok
    no_vel = observability(red, ["phi", "theta", "psi", "p", "q", "r"])
    assert no_vel.rank == 6 and not any(no_vel.wind_observable.values())
    with pytest.raises(ModelError):
        observability(red, ["phi", "theta", "psi", "p", "q", "r"], require=True)
    # paper form without position measurements: positions undetectable -> refused
    paper = augmented_model(linear_model(solo, 0.0), "paper")
    rep = observability(paper, list(red.output_names))
    assert rep.rank == 12 and set(rep.unobservable_states) == {"x", "y", "z"}
    assert rep.wind_observable["x"] and not rep.detectable
    with pytest.raises(ModelError, match="no steady-state observer"):
        rep.require()


def test_weakly_observable_verdict(solo: Aircraft) -> None:
    hover = observability(linear_model(solo, 0.0))
    assert hover.weak["y"] and hover.drag_t_ratio["y"] == pytest.approx(0.49 / 0.68)
    assert hover.weak["x"]  # X_u = -0.71 +- 0.56
    half = observability(linear_model(solo, 0.5))
    assert not half.weak["x"] and not half.weak["y"]
    one = observability(linear_model(solo, 1.0))
    assert one.weak["y"] and not one.weak["x"]
    nose = model_from_parameters(
        {"X_theta": -4.0, "X_u": -0.5, "Y_phi": 3.0, "Y_v": -0.5, "Z_w": -0.5}
    )
    assert observability(nose).weak == {"x": None, "y": None, "z": None}  # SE unknown


# -- steady state ----------------------------------------------------------------------------

# research notes 1.6: k_x, k_y (m/s/rad), tilt deg per m/s (x, y), DC gains
TILT_TABLE = {
    0.0: (5.68, -6.69, 10.1, 8.6, 1.06, 1.02),
    0.5: (6.46, -9.39, 8.9, 6.1, 1.22, 1.46),
    1.0: (7.84, -6.76, 7.3, 8.5, 1.25, 1.45),
    1.5: (8.18, -7.55, 7.0, 7.6, 1.53, 1.54),
    2.0: (6.47, -6.25, 8.9, 9.2, 1.38, 1.64),
}


@pytest.mark.parametrize("rate", RATES)
def test_tilt_gain_table(solo: Aircraft, rate: float) -> None:
    g = steady_tilt_gains(linear_model(solo, rate))
    kx, ky, tx, ty, th_dc, ph_dc = TILT_TABLE[rate]
    assert g.k_x == pytest.approx(kx, abs=0.01)
    assert g.k_y == pytest.approx(ky, abs=0.01)
    assert g.tilt_deg_per_mps_x == pytest.approx(tx, abs=0.05)
    assert g.tilt_deg_per_mps_y == pytest.approx(ty, abs=0.05)
    assert g.theta_per_d_pitch == pytest.approx(th_dc, abs=0.01)
    assert g.phi_per_d_roll == pytest.approx(ph_dc, abs=0.01)
    assert g.k_z == pytest.approx(1.71 / 0.55)
    assert g.k_x_se is not None and g.k_x_se > 0


def test_body_frame_gains(solo: Aircraft) -> None:
    heading = steady_tilt_gains(linear_model(solo, 2.0))
    body = steady_tilt_gains(linear_model(solo, 2.0, frame="body"))
    assert body.k_x == pytest.approx(heading.k_x + 2.0)
    assert body.k_y == pytest.approx(heading.k_y - 2.0)


def test_static_inversion_signs(solo: Aircraft) -> None:
    m = linear_model(solo, 0.0)
    g = steady_tilt_gains(m)
    # wind from the north, nose north: Wx = -3 m/s -> theta = Wx/k_x < 0 (nose down)
    wx, wy, _ = static_inversion(m, np.array([-3 / g.k_x]), np.array([0.0]), 0.0, 0.0)
    assert wx[0] == pytest.approx(-3.0) and wy[0] == 0


def _steady_attitude(
    solo: Aircraft, heading_deg: float, wind_from_deg: float
) -> tuple[float, float]:
    frm = np.radians(wind_from_deg)

    def wind(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return -2.0 * np.cos(frm) * np.ones_like(h), -2.0 * np.sin(frm) * np.ones_like(h)

    s = simulate_flight(
        solo,
        FlightPlan(hover_time=60.0),
        heading_deg=heading_deg,
        wind=wind,
        turbulence=False,
        noise=SensorNoise(0, 0, 0, 0, 0),
        jitter_deg=0.0,
    )
    return float(np.mean(s.pitch[-100:])), float(np.mean(s.roll[-100:]))


def test_vehicle_tilts_into_the_wind(solo: Aircraft) -> None:
    """Closed-loop sign test: position hold in a steady 2 m/s wind."""
    theta, phi = _steady_attitude(solo, 0.0, 0.0)  # wind from the north, nose north
    assert theta < -np.radians(5) and abs(phi) < 1e-9  # nose down, into the wind
    theta, phi = _steady_attitude(solo, 0.0, 90.0)  # wind from the east
    assert phi > np.radians(5) and abs(theta) < 1e-9  # right wing down, towards the east
    theta, phi = _steady_attitude(solo, 90.0, 0.0)  # nose east, wind from the north
    assert phi < -np.radians(5)  # left wing (north side) down


def test_rotor_terms_enter_the_attitude_equations_on_the_air_relative_velocity():
    # by hand: qdot = ... + M_u u, pdot = ... + L_v v (state order x y z phi theta psi u v w p q r)
    m = model_from_parameters({"X_u": -0.15, "M_u": 0.4, "L_v": -0.3, "Y_v": -0.15})
    assert m.A[10, 6] == 0.4 and m.A[9, 7] == -0.3
    assert m.A[10, 7] == 0.0 and m.A[9, 6] == 0.0
    # in the reduced wind-augmented system the measured velocity is u + Wx: a steady wind
    # with the aircraft held still (V = 0) is u = -Wx, a pitching moment -M_u Wx
    aug = augmented_model(m, form="reduced")
    i_q = aug.state_names.index("q")
    x = np.zeros(len(aug.state_names))
    x[aug.state_names.index("u")] = -2.0
    x[aug.state_names.index("Wx")] = 2.0
    assert (aug.A @ x)[i_q] == pytest.approx(-0.8)
