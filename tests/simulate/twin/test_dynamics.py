"""The twin's rigid body and aerodynamics against RotorPy's ``Multirotor`` (the oracle).

RotorPy (Folk et al.) integrates its model with ``scipy.integrate.solve_ivp``; the twin writes
the same model in NED/FRD axes and integrates with fixed-step RK4.  On the same parameters
and inputs the two must agree step for step.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from windval.simulate.twin.airframe import GRAVITY, SOLO
from windval.simulate.twin.dynamics import (
    RigidBody,
    climb_trim,
    hover_state,
    linearisation,
    quaternion_from_euler,
)

rotorpy = pytest.importorskip("rotorpy.vehicles.multirotor")

#: FRD/NED <-> FLU/z-up: a rotation by 180 degrees about x.
T = np.diag([1.0, -1.0, -1.0])


def _to_rotorpy(s: np.ndarray, wind_ned: np.ndarray) -> dict:
    r_ned = Rotation.from_quat([s[7], s[8], s[9], s[6]]).as_matrix()
    q = Rotation.from_matrix(T @ r_ned @ T).as_quat()
    return {
        "x": T @ s[0:3],
        "v": T @ s[3:6],
        "q": q,
        "w": T @ s[10:13],
        "wind": T @ wind_ned,
        "rotor_speeds": s[13:17].copy(),
    }


def _from_rotorpy(state: dict) -> np.ndarray:
    r = Rotation.from_quat(state["q"]).as_matrix()
    q = Rotation.from_matrix(T @ r @ T).as_quat()
    return np.concatenate(
        [
            T @ state["x"],
            T @ state["v"],
            [q[3], q[0], q[1], q[2]],
            T @ state["w"],
            state["rotor_speeds"],
        ]
    )


def _rotorpy_run(airframe, s0, cmds, wind, dt, **integrator):
    mr = rotorpy.Multirotor(
        airframe.rotorpy_params(),
        control_abstraction="cmd_motor_speeds",
        aero=True,
        integrator_kwargs={"method": "RK45", **integrator},
    )
    mr.g = GRAVITY  # RotorPy uses 9.81; the twin standard gravity
    mr.weight = np.array([0.0, 0.0, -mr.mass * mr.g])
    state = _to_rotorpy(s0, wind)
    out = []
    for cmd in cmds:
        state["wind"] = T @ wind
        state = mr.step(state, {"cmd_motor_speeds": cmd}, dt)
        out.append(_from_rotorpy(state))
    states = np.array(out)
    return states


def _scenario(seed: int = 0, n: int = 100):
    rng = np.random.default_rng(seed)
    af = SOLO.with_values(k_flap=0.002)  # exercise every aerodynamic term
    s0 = hover_state(af, height=10.0)
    s0[6:10] = quaternion_from_euler(0.05, -0.03, 0.3)
    s0[3:6] = [0.5, -0.2, 0.1]
    s0[10:13] = [0.1, -0.2, 0.05]
    cmds = af.hover_rotor_speed + 15.0 * rng.standard_normal((n, 4))
    wind = np.array([2.0, -3.0, 0.5])
    return af, s0, cmds, wind


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b with each quaternion's sign matched to a's (q and -q are the same attitude)."""
    b = b.copy()
    sign = np.sign(np.sum(a[:, 6:10] * b[:, 6:10], axis=1))
    b[:, 6:10] *= sign[:, None]
    return b


def test_states_agree_with_rotorpy_step_for_step():
    af, s0, cmds, wind = _scenario()
    dt = 0.01
    ref = _rotorpy_run(af, s0, cmds, wind, dt, rtol=1e-10, atol=1e-12)
    twin = _align(ref, RigidBody(af).run(s0, cmds, wind, dt, substeps=40)[1:])
    scale = np.maximum(np.abs(ref).max(axis=0), 1.0)
    err = np.abs(twin - ref) / scale
    assert err.max() < 1e-7, err.max(axis=0)


def test_twin_step_matches_rotorpy_default_integrator_at_the_twin_step():
    # the twin's own step (2.5 ms RK4) against RotorPy with its default solve_ivp tolerances
    af, s0, cmds, wind = _scenario(seed=1, n=100)
    ref = _rotorpy_run(af, s0, cmds, wind, 0.01)
    twin = _align(ref, RigidBody(af).run(s0, cmds, wind, 0.01, substeps=4)[1:])
    # RotorPy's default (rtol 1e-3) is the coarser of the two: agree to 0.5 % of each range
    span = np.ptp(ref, axis=0) + 1e-6
    err = np.abs(twin - ref).max(axis=0) / span
    assert err.max() < 5e-3, err


def test_hover_thrust_balances_the_weight():
    # 4 k_eta w^2 = m g by construction of the hover speed: no acceleration, level, calm air
    ds = RigidBody(SOLO).derivative(
        hover_state(SOLO, height=5.0), np.full(4, SOLO.hover_rotor_speed), np.zeros(3)
    )
    assert np.allclose(ds[3:6], 0.0, atol=1e-12)
    assert 4 * SOLO.k_eta * SOLO.hover_rotor_speed**2 == pytest.approx(SOLO.mass * GRAVITY)


def test_rotor_drag_opposes_the_air_relative_velocity():
    # wind from the north (air moving south) pushes a level hovering vehicle south
    ds = RigidBody(SOLO).derivative(
        hover_state(SOLO, height=5.0),
        np.full(4, SOLO.hover_rotor_speed),
        np.array([-3.0, 0.0, 0.0]),
    )
    assert ds[3] < 0 and abs(ds[4]) < 1e-9
    # linear rotor drag at hover plus the parasitic drag, by hand
    w = SOLO.hover_rotor_speed
    expected = -(4 * SOLO.k_d * w * 3.0 + SOLO.drag[0] * 9.0) / SOLO.mass
    assert ds[3] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("rate", [0.0, 1.0, 2.0])
def test_linearisation_is_the_derivatives_worked_by_hand(rate):
    af = SOLO.with_values(k_flap=0.002)
    w = climb_trim(af, rate)
    # the four rotors carry the weight and the climb's drag, less the induced inflow's loss
    lift = 4 * (af.k_eta * w**2 - af.k_z * w * rate)
    assert lift == pytest.approx(af.mass * GRAVITY + af.drag[2] * rate**2, rel=1e-12)
    lin = linearisation(af, rate)
    x_u = -(4 * af.k_d * w + af.drag[0] * rate) / af.mass
    assert lin["X_u"] == pytest.approx(x_u, rel=1e-6)
    assert lin["Y_v"] == pytest.approx(x_u, rel=1e-6)
    assert lin["X_theta"] == pytest.approx(-GRAVITY + x_u * rate, rel=1e-6)
    assert lin["Y_phi"] == pytest.approx(GRAVITY - x_u * rate, rel=1e-6)
    assert lin["M_u"] == pytest.approx(4 * af.k_flap * w / af.inertia[1], rel=1e-6)
    assert lin["L_v"] == pytest.approx(-4 * af.k_flap * w / af.inertia[0], rel=1e-6)


def test_flapping_derivatives_agree_with_rotorpy_wrench():
    # RotorPy's own body wrench (FLU axes), differenced by hand: d(M_y)/d(u) at hover
    af = SOLO.with_values(k_flap=0.002)
    w = np.full(4, climb_trim(af, 0.0))
    mr = rotorpy.Multirotor(af.rotorpy_params(), control_abstraction="cmd_motor_speeds", aero=True)
    h = 1e-4

    def moment(air_flu):
        return mr.compute_body_wrench(np.zeros(3), w, np.asarray(air_flu, float))[1]

    # FLU: x forward, y left, z up; pitch moment about FLU y is minus the FRD one
    m_u = -(moment([h, 0, 0])[1] - moment([-h, 0, 0])[1]) / (2 * h) / af.inertia[1]
    l_v = (moment([0, -h, 0])[0] - moment([0, h, 0])[0]) / (2 * h) / af.inertia[0]
    lin = linearisation(af, 0.0)
    assert m_u > 0 and l_v < 0
    assert lin["M_u"] == pytest.approx(m_u, rel=1e-5)
    assert lin["L_v"] == pytest.approx(l_v, rel=1e-5)
