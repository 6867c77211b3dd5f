"""The tabular reader's quaternions, frames, units, derived height and airframe anemometer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import windval
from windval.errors import ConfigError
from windval.io.logs.frames import from_ned_frd
from windval.io.logs.tabular import csv_streams

C15, S15 = np.cos(np.radians(15)), np.sin(np.radians(15))
C5, S5 = np.cos(np.radians(5)), np.sin(np.radians(5))

# A ROS export: ENU/FLU quaternion, body-frame velocity, rates in rad/s, seconds from the
# start of the flight, AMSL altitude, a 2-D ultrasonic anemometer on the airframe.
HEADER = "t,qw,qx,qy,qz,vx,vy,vz,angular_x,angular_y,angular_z,alt_amsl,ane_u,ane_v"
ROWS = [
    # yaw 30 about ENU up = heading 60; 5 m/s forward; apparent air -5 forward, 2 left
    f"0.0,{C15},0,0,{S15},5,0,0,0.1,0.2,0.3,300.0,-5,2",
    "0.1,0,0,0,0,5,0,0,0.1,0.2,0.3,300.5,-5,2",  # zero quaternion: attitude dropped
    # norm-2 quaternion, +10 deg about FLU left (nose down), nose east
    f"0.2,{2 * C5},0,{2 * S5},0,5,0,0,0,0,0,310.0,0,0",
]
MAPPING = {
    "columns": {
        "attitude.qw": "qw",
        "attitude.qx": "qx",
        "attitude.qy": "qy",
        "attitude.qz": "qz",
        "velocity.x": "vx",
        "velocity.y": "vy",
        "velocity.z": "vz",
        "rates.p": {"column": "angular_x", "units": "rad/s"},
        "rates.q": {"column": "angular_y", "units": "rad/s"},
        "rates.r": {"column": "angular_z", "units": "rad s-1"},
        "position.alt": "alt_amsl",
        "anemometer.x": "ane_u",
        "anemometer.y": "ane_v",
    },
    "frames": {"world": "enu", "body": "flu"},
    "velocity_frame": "body",
    "time_column": "t",
    "time_format": "elapsed_s",
}
START = "2026-05-01T12:00:00Z"


@pytest.fixture
def ros_csv(tmp_path):
    path = tmp_path / "ros_export.csv"
    path.write_text("\n".join([HEADER, *ROWS]) + "\n")
    return path


def test_quaternion_frames_units_height(ros_csv):
    s = csv_streams(ros_csv, mapping=MAPPING, start_time=START)
    att = s.streams["attitude"]
    assert len(att) == 2  # the zero quaternion's attitude is dropped, and counted
    assert s.report.records_dropped == 1
    assert "not normalisable" in s.report.reasons_text() and "line 3" in s.report.reasons_text()
    assert att["yaw"].iloc[0] == pytest.approx(60.0)
    assert att["roll"].iloc[0] == pytest.approx(0.0, abs=1e-9)
    assert att["pitch"].iloc[1] == pytest.approx(-10.0) and att["yaw"].iloc[1] == pytest.approx(90)
    assert any("1 of norm further than 1e-3 from 1 normalised" in n for n in s.report.notes)
    vel = s.streams["velocity"]
    assert len(vel) == 3  # every row's velocity kept; the dropped attitude's is NaN
    assert vel["vn"].iloc[0] == pytest.approx(2.5) and vel["ve"].iloc[0] == pytest.approx(
        5 * np.sin(np.radians(60))
    )
    assert np.isnan(vel["vn"].iloc[1])
    c, sn = np.cos(np.radians(10)), np.sin(np.radians(10))
    np.testing.assert_allclose(vel.iloc[2].to_numpy(), [0.0, 5 * c, 5 * sn], atol=1e-12)
    rates = s.streams["rates"]  # FLU rad/s -> FRD deg/s
    np.testing.assert_allclose(rates.iloc[0].to_numpy(), np.degrees([0.1, -0.2, -0.3]), rtol=1e-12)
    pos = s.streams["position"]
    np.testing.assert_allclose(pos["rel_alt"].to_numpy(), [0.0, 0.5, 10.0])
    assert pos.index[2] == np.datetime64("2026-05-01T12:00:00.200")


def test_anemometer_wind_adds_ground_velocity(ros_csv):
    s = csv_streams(ros_csv, mapping=MAPPING, start_time=START)
    ref = s.native["reference"]
    # forward -5 cancels the 5 m/s ground speed; 2 m/s toward the left of heading 60 is
    # toward 330: north 2 cos 30, east -1; from 150 deg at 2 m/s.
    assert ref["northward_wind"].iloc[0] == pytest.approx(np.sqrt(3))
    assert ref["eastward_wind"].iloc[0] == pytest.approx(-1.0)
    assert ref["wind_speed"].iloc[0] == pytest.approx(2.0)
    assert ref["wind_from_direction"].iloc[0] == pytest.approx(150.0)
    assert np.isnan(ref["wind_speed"].iloc[1])  # no attitude: no wind
    # row 2: still air apparent 0 at 5 m/s ground speed: the wind is the ground velocity
    assert ref["wind_speed"].iloc[2] == pytest.approx(5 * np.cos(np.radians(10)))
    assert any("vertical air velocity taken as 0" in n for n in s.report.notes)
    out = windval.open_reference(
        ros_csv, format="uas_csv", source="log", mapping=MAPPING, start_time=START
    )
    assert float(out["wind_speed"][0]) == pytest.approx(2.0)
    assert float(out["wind_from_direction"][0]) == pytest.approx(150.0)
    assert float(out["eastward_wind"][0]) == pytest.approx(-1.0)


def test_state_dataset_from_a_ros_export(ros_csv):
    ds = windval.open_dataset(ros_csv, format="uas_csv", mapping=MAPPING, start_time=START)
    assert float(ds["platform_yaw"][0]) == pytest.approx(60.0)
    assert float(ds["velocity_north"][0]) == pytest.approx(2.5)
    assert float(ds["platform_pitch_rate"][0]) == pytest.approx(-np.degrees(0.2))


def test_world_velocity_and_euler_enu(tmp_path):
    path = tmp_path / "enu.csv"
    path.write_text("t,roll,pitch,yaw,vx,vy,vz\n0,10,20,30,1,2,3\n1,10,20,30,1,2,3\n")
    s = csv_streams(
        path,
        columns={
            "attitude.roll": "roll",
            "attitude.pitch": "pitch",
            "attitude.yaw": "yaw",
            "velocity.x": {"column": "vx", "units": "km/h"},
            "velocity.y": "vy",
            "velocity.z": "vz",
        },
        mapping={"frames": {"world": "enu", "body": "flu"}, "velocity_frame": "world"},
        time_column="t",
        time_format="unix",
    )
    att = s.streams["attitude"].iloc[0]
    assert att["roll"] == pytest.approx(10) and att["pitch"] == pytest.approx(-20)
    assert att["yaw"] == pytest.approx(60)
    v = s.streams["velocity"].iloc[0]  # ENU (1 km/h, 2, 3) -> NED (2, 1/3.6, -3)
    assert (v["vn"], v["ve"], v["vd"]) == pytest.approx((2.0, 1 / 3.6, -3.0))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"frames": None}, "needs frames"),
        ({"velocity_frame": None}, "velocity_frame: world or body"),
        ({"columns": {"attitude.roll": "qw"}}, "not both"),
        ({"columns": {"rates.p": {"column": "angular_x", "units": "Hz"}}}, "not an angle"),
        ({"columns": {"velocity.x": {"column": "vx", "units": "m"}}}, "cannot be converted"),
        ({"columns": {"velocity.x": {"column": "vx", "units": "furlongs/fortnite"}}}, "units"),
        ({"columns": {"reference.foo": {"column": "vx", "units": "m/s"}}}, "no known units"),
        ({"columns": {"reference.wind_speed": "vx"}}, "one or the other"),
        ({"frames": {"world": "nwu", "body": "flu"}}, "frames"),
    ],
)
def test_mapping_errors(ros_csv, change, match):
    mapping = {**MAPPING, **change, "columns": {**MAPPING["columns"], **change.get("columns", {})}}
    mapping = {k: v for k, v in mapping.items() if v is not None}
    with pytest.raises(ConfigError, match=match):
        csv_streams(ros_csv, mapping=mapping, start_time=START)


def test_partial_quaternion_is_refused(ros_csv):
    columns = {k: v for k, v in MAPPING["columns"].items() if k != "attitude.qz"}
    with pytest.raises(ConfigError, match="qw, qx, qy and qz"):
        csv_streams(ros_csv, mapping={**MAPPING, "columns": columns}, start_time=START)


def test_mapping_file_with_frames(tmp_path, ros_csv):
    yml = tmp_path / "map.yaml"
    yml.write_text(
        "columns:\n"
        + "".join(f"  attitude.{c}: {c}\n" for c in ("qw", "qx", "qy", "qz"))
        + "frames: {world: enu, body: flu}\ntime_column: t\ntime_format: elapsed_s\n"
    )
    s = csv_streams(ros_csv, mapping=yml, start_time=START)
    assert s.streams["attitude"]["yaw"].iloc[0] == pytest.approx(60.0)
    yml.write_text("columns: {attitude.qw: qw}\nframes: {world: up}\n")
    with pytest.raises(ConfigError, match=r"map\.yaml:2"):
        csv_streams(ros_csv, mapping=yml, start_time=START)


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    world=st.sampled_from(["ned", "enu"]),
    body=st.sampled_from(["frd", "flu"]),
    att=st.lists(
        st.tuples(st.floats(-170, 170), st.floats(-80, 80), st.floats(0, 359.9)),
        min_size=1,
        max_size=5,
    ),
)
def test_csv_round_trip(tmp_path, world, body, att):
    roll, pitch, yaw = (np.array(a) for a in zip(*att, strict=True))
    q, _ = from_ned_frd(world, body, roll, pitch, yaw)
    path = tmp_path / "rt.csv"
    lines = ["t,qw,qx,qy,qz"] + [
        f"{i},{','.join(repr(float(x)) for x in r)}" for i, r in enumerate(q)
    ]
    path.write_text("\n".join(lines) + "\n")
    s = csv_streams(
        path,
        columns={f"attitude.{c}": c for c in ("qw", "qx", "qy", "qz")},
        mapping={"frames": {"world": world, "body": body}},
        time_column="t",
        time_format="unix",
    )
    got = s.streams["attitude"]
    wrap = lambda a, b: (np.asarray(a) - np.asarray(b) + 180) % 360 - 180  # noqa: E731
    np.testing.assert_allclose(wrap(got["roll"], roll), 0, atol=1e-7)
    np.testing.assert_allclose(got["pitch"], pitch, atol=1e-7)
    np.testing.assert_allclose(wrap(got["yaw"], yaw), 0, atol=1e-7)
