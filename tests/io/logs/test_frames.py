"""The one rotation path (windval.io.logs.frames) against hand-worked cases and round trips."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from windval.io.logs.frames import from_ned_frd, to_ned_frd

C15, S15 = np.cos(np.radians(15)), np.sin(np.radians(15))
C5, S5 = np.cos(np.radians(5)), np.sin(np.radians(5))


def _angles(out):
    return float(out.roll[0]), float(out.pitch[0]), float(out.yaw[0])


def _same_angle(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0) < 1e-9


# Identity quaternion in each frame pair, worked by hand:
# NED/FRD: level, nose north. ENU/FLU: body x east, left = north, up = up -> level, heading 90.
# NED/FLU: body x north, left = east (right wing west), up = down -> upside down, heading 0.
# ENU/FRD: body x east, right = north, down = up -> upside down, heading 90.
@pytest.mark.parametrize(
    ("world", "body", "expected"),
    [
        ("ned", "frd", (0.0, 0.0, 0.0)),
        ("enu", "flu", (0.0, 0.0, 90.0)),
        ("ned", "flu", (180.0, 0.0, 0.0)),
        ("enu", "frd", (180.0, 0.0, 90.0)),
    ],
)
def test_identity_quaternion_in_each_frame_pair(world, body, expected):
    out = to_ned_frd(world, body, quaternion=[[1.0, 0.0, 0.0, 0.0]])
    for got, want in zip(_angles(out), expected, strict=True):
        assert _same_angle(got, want)


@pytest.mark.parametrize(
    ("world", "body", "heading"),
    [
        # 30 deg about the world's vertical axis: ENU z is up (counter-clockwise from east,
        # nose 30 deg north of east = heading 60); NED z is down (clockwise from north).
        ("enu", "flu", 60.0),
        ("ned", "frd", 30.0),
        ("enu", "frd", 60.0),
        ("ned", "flu", 30.0),
    ],
)
def test_30_degree_yaw(world, body, heading):
    out = to_ned_frd(world, body, quaternion=[[C15, 0.0, 0.0, S15]])
    assert _same_angle(float(out.yaw[0]), heading)


def test_body_forward_velocity_at_a_known_attitude():
    # ENU/FLU: +10 deg about the body's left axis is nose *down* (REP 103), nose east.
    # NED/FRD: heading 90, pitch -10; 5 m/s forward = (0, 5 cos 10, +5 sin 10) NED.
    out = to_ned_frd(
        "enu", "flu", quaternion=[[C5, 0.0, S5, 0.0]], body_to_world={"v": [[5.0, 0.0, 0.0]]}
    )
    roll, pitch, yaw = _angles(out)
    assert _same_angle(roll, 0.0) and pitch == pytest.approx(-10.0) and yaw == pytest.approx(90.0)
    c, s = np.cos(np.radians(10)), np.sin(np.radians(10))
    np.testing.assert_allclose(out.vectors["v"][0], [0.0, 5 * c, 5 * s], atol=1e-12)


def test_body_velocity_with_yaw_enu_flu():
    out = to_ned_frd(
        "enu", "flu", quaternion=[[C15, 0.0, 0.0, S15]], body_to_world={"v": [[5.0, 1.0, 0.0]]}
    )
    # heading 60; forward 5 -> (2.5, 4.330); left 1 = toward heading -30 -> (cos -30, sin -30)
    want = [
        5 * np.cos(np.radians(60)) + np.cos(np.radians(-30)),
        5 * np.sin(np.radians(60)) + np.sin(np.radians(-30)),
        0.0,
    ]
    np.testing.assert_allclose(out.vectors["v"][0], want, atol=1e-12)


def test_world_and_body_vectors():
    out = to_ned_frd(
        "enu",
        "flu",
        world_vectors={"v": [[1.0, 2.0, 3.0]]},
        body_vectors={"w": [[1.0, 2.0, 3.0]]},
    )
    np.testing.assert_allclose(out.vectors["v"], [[2.0, 1.0, -3.0]])
    np.testing.assert_allclose(out.vectors["w"], [[1.0, -2.0, -3.0]])
    same = to_ned_frd("ned", "frd", world_vectors={"v": [[1.0, 2.0, 3.0]]})
    np.testing.assert_allclose(same.vectors["v"], [[1.0, 2.0, 3.0]])


def test_euler_input_in_enu_flu():
    # REP 103 roll 10 (about forward), pitch 20 (about left: nose down), yaw 30 (from east)
    out = to_ned_frd("enu", "flu", euler_deg=[[10.0, 20.0, 30.0]])
    roll, pitch, yaw = _angles(out)
    assert roll == pytest.approx(10.0) and pitch == pytest.approx(-20.0)
    assert yaw == pytest.approx(60.0)


def test_non_unit_and_invalid_quaternions():
    q = np.array(
        [
            [2 * C15, 0.0, 0.0, 2 * S15],  # norm 2: normalised
            [0.0, 0.0, 0.0, 0.0],  # cannot be normalised
            [np.nan, 0.0, 0.0, 1.0],  # not finite
            [C15, 0.0, 0.0, S15],
        ]
    )
    out = to_ned_frd("ned", "frd", quaternion=q, body_to_world={"v": np.ones((4, 3))})
    np.testing.assert_array_equal(out.valid, [True, False, False, True])
    assert out.renormalised == 1 and out.norm_range == pytest.approx((1.0, 2.0))
    assert out.yaw[0] == pytest.approx(30.0) and out.yaw[3] == pytest.approx(30.0)
    assert np.isnan(out.yaw[1]) and np.isnan(out.roll[2])
    assert np.isnan(out.vectors["v"][1]).all() and np.isfinite(out.vectors["v"][0]).all()


def test_errors():
    with pytest.raises(ValueError, match="unknown world frame"):
        to_ned_frd("nwu", "frd")
    with pytest.raises(ValueError, match="attitude is needed"):
        to_ned_frd("enu", "flu", body_to_world={"v": [[1.0, 0.0, 0.0]]})
    with pytest.raises(ValueError, match="shape"):
        to_ned_frd("enu", "flu", quaternion=[[1.0, 0.0, 0.0]])


angle = st.floats(-179.0, 179.0)


@settings(max_examples=60, deadline=None)
@given(
    world=st.sampled_from(["ned", "enu"]),
    body=st.sampled_from(["frd", "flu"]),
    roll=angle,
    pitch=st.floats(-85.0, 85.0),
    yaw=st.floats(0.0, 359.0),
    vec=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
)
def test_round_trip(world, body, roll, pitch, yaw, vec):
    q, vectors = from_ned_frd(
        world, body, [roll], [pitch], [yaw], world_vectors={"v": [vec]}, body_vectors={"b": [vec]}
    )
    assert np.linalg.norm(q[0]) == pytest.approx(1.0)
    back = to_ned_frd(
        world,
        body,
        quaternion=q,
        world_vectors={"v": vectors["v"]},
        body_vectors={"b": vectors["b"]},
        body_to_world={"bw": vectors["b"]},
    )
    assert _same_angle(float(back.roll[0]), roll)
    assert back.pitch[0] == pytest.approx(pitch, abs=1e-7)
    assert _same_angle(float(back.yaw[0]), yaw)
    np.testing.assert_allclose(back.vectors["v"][0], vec, atol=1e-9)
    np.testing.assert_allclose(back.vectors["b"][0], vec, atol=1e-9)
    # a body vector rotated by the attitude: the same as rotating the FRD vector by Z-Y-X
    cr, sr = np.cos(np.radians(roll)), np.sin(np.radians(roll))
    cp, sp = np.cos(np.radians(pitch)), np.sin(np.radians(pitch))
    cy, sy = np.cos(np.radians(yaw)), np.sin(np.radians(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    np.testing.assert_allclose(back.vectors["bw"][0], rz @ ry @ rx @ np.asarray(vec), atol=1e-9)
