"""ROS bags recorded by others (tests/io/logs/data/SOURCE.md), checked against rosbags itself.

The oracle decodes the same messages with rosbags' ``AnyReader`` and converts them with
scipy's ``Rotation``, independently of windval's frame code.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import windval
from windval.errors import ConfigError, DataError
from windval.io.logs.rosbag import rosbag_streams
from windval.io.registry import sniff_format

rosbags = pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader  # noqa: E402
from scipy.spatial.transform import Rotation, Slerp  # noqa: E402

DATA = Path(__file__).parent / "data"
JACKAL = DATA / "robot_localization_test2.bag"  # simulated Jackal: Imu + Odometry, sim time
GPS = DATA / "rviz_satellite_sample.bag"  # real GPS receiver: NavSatFix only
START = "2014-10-02T12:00:00Z"  # the Jackal bag is in simulation time: any UTC start will do
T0 = np.datetime64("2014-10-02T12:00:00", "ns")
IMU, ODOM = "/imu/data", "/jackal_velocity_controller/odom"

# ENU world -> NED world and FLU body -> FRD body, as fixed rotations
ENU_TO_NED = Rotation.from_matrix([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FRD_TO_FLU = Rotation.from_matrix(np.diag([1.0, -1.0, -1.0]))


def _wrap(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def _read_oracle(path: Path) -> dict:
    """Header stamps [ns] and the fields windval reads, per topic, straight from rosbags."""
    out: dict = {}
    with AnyReader([path]) as reader:
        out["types"] = {c.topic: c.msgtype for c in reader.connections}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            rec = out.setdefault(conn.topic, {"stamp": [], "a": [], "b": []})
            rec["stamp"].append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            if conn.msgtype == "sensor_msgs/msg/Imu":
                q, w = msg.orientation, msg.angular_velocity
                rec["a"].append((q.x, q.y, q.z, q.w))
                rec["b"].append((w.x, w.y, w.z))
            elif conn.msgtype == "nav_msgs/msg/Odometry":
                p, v = msg.pose.pose.position, msg.twist.twist.linear
                rec["a"].append((p.x, p.y, p.z))
                rec["b"].append((v.x, v.y, v.z))
            else:
                rec["a"].append((msg.latitude, msg.longitude, msg.altitude))
    for key, rec in out.items():
        if key != "types":
            out[key] = {k: np.asarray(v) for k, v in rec.items()}
    return out


@pytest.fixture(scope="module")
def oracle():
    return _read_oracle(JACKAL)


@pytest.fixture(scope="module")
def streams():
    return rosbag_streams(JACKAL, start_time=START)


def _utc(oracle, stamps):
    """windval's shift: the earliest header stamp of the mapped topics goes to START."""
    first = min(oracle[IMU]["stamp"].min(), oracle[ODOM]["stamp"].min())
    return T0 + (np.asarray(stamps) - first).astype("timedelta64[ns]")


def _ned_frd_euler(xyzw):
    """(roll, pitch, yaw) [deg] of FLU->ENU quaternions, seen as FRD->NED."""
    r = ENU_TO_NED * Rotation.from_quat(xyzw) * FRD_TO_FLU
    yaw, pitch, roll = r.as_euler("ZYX", degrees=True).T
    return roll, pitch, yaw


def test_recognised_and_simulation_time_refused_without_start_time():
    assert sniff_format(JACKAL) == "rosbag"
    with pytest.raises(DataError, match="simulation time"):
        rosbag_streams(JACKAL)


def test_mapping_guessed_counts_and_times(streams, oracle):
    assert oracle["types"] == {IMU: "sensor_msgs/msg/Imu", ODOM: "nav_msgs/msg/Odometry"}
    notes = " ".join(streams.report.notes)
    assert f"attitude<-{IMU}" in notes and f"velocity<-{ODOM}" in notes
    assert "simulation time" in notes
    assert streams.report.records_dropped == 0
    assert streams.report.records_read == len(oracle[IMU]["stamp"]) + len(oracle[ODOM]["stamp"])
    imu_t, odom_t = _utc(oracle, oracle[IMU]["stamp"]), _utc(oracle, oracle[ODOM]["stamp"])
    for role, want in [("attitude", imu_t), ("rates", imu_t)]:
        np.testing.assert_array_equal(streams.streams[role].index.values, want)
    for role in ("velocity", "local_position"):
        np.testing.assert_array_equal(streams.streams[role].index.values, odom_t)
    assert streams.streams["attitude"].index[0] == T0  # 47.580 s of simulation time
    assert streams.streams["attitude"].index[-1] == T0 + np.timedelta64(61_200, "ms")


def test_attitude_matches_scipy(streams, oracle):
    roll, pitch, yaw = _ned_frd_euler(oracle[IMU]["a"])
    att = streams.streams["attitude"]
    np.testing.assert_allclose(att["roll"], roll, atol=1e-9)
    np.testing.assert_allclose(att["pitch"], pitch, atol=1e-9)
    np.testing.assert_allclose(_wrap(att["yaw"] - yaw), 0.0, atol=1e-9)
    # first message by hand: ENU yaw 2 atan2(0.1796, 0.9832) = 20.74 deg -> heading 69.26
    assert att["yaw"].iloc[0] == pytest.approx(69.262, abs=1e-3)


def test_rates_flu_to_frd_deg_per_s(streams, oracle):
    want = np.degrees(oracle[IMU]["b"] * [1.0, -1.0, -1.0])
    np.testing.assert_allclose(streams.streams["rates"][["p", "q", "r"]], want, atol=1e-9)


def test_local_position_enu_to_ned(streams, oracle):
    x, y, z = oracle[ODOM]["a"].T
    got = streams.streams["local_position"][["pn", "pe", "pd"]].to_numpy()
    np.testing.assert_allclose(got, np.column_stack([y, x, -z]), atol=1e-12)
    # the drive: from (0.157, -0.000) to (-9.13, 21.71) m ENU in the odom frame
    assert got[-1] == pytest.approx([21.713, -9.127, 0.0], abs=1e-3)


def test_odometry_twist_rotated_by_imu_attitude(streams, oracle):
    """REP 105: the twist is in base_link; windval turns it with the IMU attitude."""
    imu_ns, odom_ns = oracle[IMU]["stamp"], oracle[ODOM]["stamp"]
    assert imu_ns[0] <= odom_ns.min() and odom_ns.max() <= imu_ns[-1]  # no extrapolation
    slerp = Slerp(imu_ns.astype(float), Rotation.from_quat(oracle[IMU]["a"]))
    v_enu = slerp(odom_ns.astype(float)).apply(oracle[ODOM]["b"])
    want = ENU_TO_NED.apply(v_enu)
    got = streams.streams["velocity"][["vn", "ve", "vd"]].to_numpy()
    # windval interpolates Euler angles linearly, the oracle slerps: 4e-6 m/s apart at most
    np.testing.assert_allclose(got, want, atol=1e-4)
    np.testing.assert_allclose(  # a rotation keeps the speed
        np.linalg.norm(got, axis=1), np.linalg.norm(oracle[ODOM]["b"], axis=1), rtol=1e-12
    )
    assert np.abs(got).max() == pytest.approx(1.99, abs=0.02)  # the Jackal's 2 m/s


def test_open_dataset_grid(oracle):
    ds = windval.open_dataset(JACKAL, start_time=START)
    grid = ds["time"].values
    assert grid[0] == T0 and ds.sizes["time"] == 613  # 61.2 s at 10 Hz
    assert ds.attrs["windval_format"] == "rosbag"
    assert "simulation time" in ds.attrs["time_reference"]
    # linear interpolation of the oracle's attitude on the grid (the grid hits IMU stamps)
    x = _utc(oracle, oracle[IMU]["stamp"]).astype(np.int64).astype(float)
    g = grid.astype(np.int64).astype(float)
    roll, pitch, yaw = _ned_frd_euler(oracle[IMU]["a"])
    np.testing.assert_allclose(ds["platform_roll"], np.interp(g, x, roll), atol=1e-6)
    np.testing.assert_allclose(ds["platform_pitch"], np.interp(g, x, pitch), atol=1e-6)
    yaw_u = np.degrees(np.unwrap(np.radians(yaw)))
    np.testing.assert_allclose(_wrap(ds["platform_yaw"] - np.interp(g, x, yaw_u)), 0, atol=1e-6)
    # the odometry starts 4 ms after the IMU and ends 16 ms before it: no value there
    h = ds["height"].values
    assert np.isnan(h[0]) and np.isnan(h[-1]) and np.all(h[1:-1] == 0.0)  # odom z = 0


def test_real_gps_only_bag_is_refused_for_want_of_an_attitude():
    gps = _read_oracle(GPS)
    assert gps["types"] == {"/gps/fix": "sensor_msgs/msg/NavSatFix"}
    assert len(gps["/gps/fix"]["stamp"]) == 151
    first = gps["/gps/fix"]["stamp"][0].astype("datetime64[ns]")
    assert str(first)[:19] == "2015-06-29T19:51:29"  # UTC stamps: a real receiver
    assert sniff_format(GPS) == "rosbag"
    with pytest.raises(
        ConfigError, match=r"no topic mapping.*/gps/fix \(sensor_msgs/msg/NavSatFix\)"
    ):
        rosbag_streams(GPS)
    with pytest.raises(DataError, match="no attitude topic is mapped"):
        rosbag_streams(GPS, topics={"position": "/gps/fix"})
