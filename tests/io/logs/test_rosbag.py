"""ROS 1 bags, ROS 2 bags and MCAP through rosbags: bags written here with rosbags' writers."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import windval
from windval.cli import main
from windval.errors import ConfigError, DataError, FormatError
from windval.io.logs.frames import from_ned_frd
from windval.io.logs.rosbag import MAVROS_MSGS, rosbag_streams, sniff_rosbag
from windval.io.registry import sniff_format

rosbags = pytest.importorskip("rosbags")
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

T0 = 1_777_636_800  # 2026-05-01T12:00:00Z
C15, S15 = np.cos(np.radians(15)), np.sin(np.radians(15))
N = 30  # 3 s at 10 Hz


def _store(ros1: bool):
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    for name, text in MAVROS_MSGS.items():
        store.register(get_types_from_msg(text, name))
    return store


class _Msgs:
    """Message constructors of one typestore (ROS 1 headers carry a seq)."""

    def __init__(self, store, ros1):
        self.t, self.ros1 = store.types, ros1

    def header(self, ns, frame="map"):
        stamp = self.t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        h = self.t["std_msgs/msg/Header"]
        return (
            h(seq=0, stamp=stamp, frame_id=frame) if self.ros1 else h(stamp=stamp, frame_id=frame)
        )

    def vec(self, x, y, z):
        return self.t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def quat(self, w, x, y, z):
        return self.t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def pose(self, p, q):
        return self.t["geometry_msgs/msg/Pose"](
            position=self.t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]), orientation=q
        )

    def imu(self, ns, q, w):
        cov = np.zeros(9)
        return self.t["sensor_msgs/msg/Imu"](
            header=self.header(ns, "base_link"),
            orientation=q,
            orientation_covariance=cov,
            angular_velocity=self.vec(*w),
            angular_velocity_covariance=cov,
            linear_acceleration=self.vec(0.0, 0.0, 9.81),
            linear_acceleration_covariance=cov,
        )

    def twist_stamped(self, ns, lin):
        twist = self.t["geometry_msgs/msg/Twist"](linear=self.vec(*lin), angular=self.vec(0, 0, 0))
        return self.t["geometry_msgs/msg/TwistStamped"](header=self.header(ns), twist=twist)

    def pose_stamped(self, ns, p, q):
        return self.t["geometry_msgs/msg/PoseStamped"](header=self.header(ns), pose=self.pose(p, q))

    def navsat(self, ns, lat, lon, alt, status=0):
        st = self.t["sensor_msgs/msg/NavSatStatus"](status=status, service=1)
        return self.t["sensor_msgs/msg/NavSatFix"](
            header=self.header(ns),
            status=st,
            latitude=lat,
            longitude=lon,
            altitude=alt,
            position_covariance=np.zeros(9),
            position_covariance_type=0,
        )

    def float64(self, value, kind="Float64"):
        return self.t[f"std_msgs/msg/{kind}"](data=value)

    def quat_stamped(self, ns, q):
        return self.t["geometry_msgs/msg/QuaternionStamped"](header=self.header(ns), quaternion=q)

    def vec_stamped(self, ns, v):
        return self.t["geometry_msgs/msg/Vector3Stamped"](
            header=self.header(ns), vector=self.vec(*v)
        )

    def rc(self, ns, channels, out=False):
        arr = np.asarray(channels, dtype=np.uint16)
        if out:
            return self.t["mavros_msgs/msg/RCOut"](header=self.header(ns), channels=arr)
        return self.t["mavros_msgs/msg/RCIn"](header=self.header(ns), rssi=0, channels=arr)

    def state(self, ns, armed, mode):
        return self.t["mavros_msgs/msg/State"](
            header=self.header(ns),
            connected=True,
            armed=armed,
            guided=False,
            manual_input=True,
            mode=mode,
            system_status=4,
        )

    def odometry(self, ns, p, q, lin):
        cov = np.zeros(36)
        pwc = self.t["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(p, q), covariance=cov)
        twist = self.t["geometry_msgs/msg/Twist"](linear=self.vec(*lin), angular=self.vec(0, 0, 0))
        twc = self.t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov)
        return self.t["nav_msgs/msg/Odometry"](
            header=self.header(ns, "odom"), child_frame_id="base_link", pose=pwc, twist=twc
        )


def _mavros_messages(m: _Msgs):
    """(topic, msgtype, ns, message) of a 3 s MAVROS flight, values known by hand."""
    q30 = m.quat(C15, 0.0, 0.0, S15)  # yaw 30 about ENU up: heading 60
    out = []
    for i in range(N):
        ns = T0 * 10**9 + i * 100_000_000
        q = m.quat(0.0, 0.0, 0.0, 0.0) if i == 5 else q30  # one unusable quaternion
        out += [
            ("/mavros/imu/data", "sensor_msgs/msg/Imu", ns, m.imu(ns, q, (0.1, 0.2, 0.3))),
            (
                "/mavros/local_position/velocity_local",
                "geometry_msgs/msg/TwistStamped",
                ns,
                m.twist_stamped(ns, (1.0, 2.0, -0.5)),
            ),
            (
                "/mavros/local_position/pose",
                "geometry_msgs/msg/PoseStamped",
                ns,
                m.pose_stamped(ns, (3.0, 4.0, 0.2 * i), q30),
            ),
            (
                "/mavros/global_position/global",
                "sensor_msgs/msg/NavSatFix",
                ns,
                m.navsat(ns, 47.0, 8.0, 500.0 + 0.2 * i, status=-1 if i == 3 else 0),
            ),
            ("/mavros/global_position/rel_alt", "std_msgs/msg/Float64", ns, m.float64(0.2 * i)),
            ("/mavros/rc/in", "mavros_msgs/msg/RCIn", ns, m.rc(ns, [1500, 1600, 1000, 1500])),
            ("/mavros/rc/out", "mavros_msgs/msg/RCOut", ns, m.rc(ns, [1100] * 4, out=True)),
            (
                "/mavros/state",
                "mavros_msgs/msg/State",
                ns,
                m.state(ns, i >= 10, "STABILIZE" if i < 20 else "LOITER"),
            ),
        ]
    return out


def _write_ros1(path: Path, messages_of) -> Path:
    from rosbags.rosbag1 import Writer

    store = _store(True)
    with Writer(path) as writer:
        conns = {}
        for topic, msgtype, ns, msg in messages_of(_Msgs(store, True)):
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], ns, store.serialize_ros1(msg, msgtype))
    return path


def _write_ros2(folder: Path, messages_of, storage: str) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _store(False)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(folder, version=9, storage_plugin=plugin) as writer:
        conns = {}
        for topic, msgtype, ns, msg in messages_of(_Msgs(store, False)):
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], ns, store.serialize_cdr(msg, msgtype))
    (found,) = folder.glob(f"*.{storage}")
    return found


@pytest.fixture(scope="module")
def ros1_bag(tmp_path_factory):
    return _write_ros1(tmp_path_factory.mktemp("ros1") / "flight.bag", _mavros_messages)


@pytest.fixture(scope="module", params=["mcap", "db3"])
def ros2_bag(request, tmp_path_factory):
    return _write_ros2(tmp_path_factory.mktemp("ros2") / "flight", _mavros_messages, request.param)


def _check_mavros(s):
    att = s.streams["attitude"]
    assert len(att) == N - 1  # the zero quaternion is dropped and counted
    assert "quaternion not finite or not normalisable" in s.report.reasons_text()
    assert s.report.records_dropped == 1
    assert att.index[0] == np.datetime64("2026-05-01T12:00:00")
    np.testing.assert_allclose(att["yaw"], 60.0)
    np.testing.assert_allclose(att[["roll", "pitch"]].to_numpy(), 0.0, atol=1e-9)
    rates = s.streams["rates"]  # FLU rad/s -> FRD deg/s
    np.testing.assert_allclose(rates.iloc[0].to_numpy(), np.degrees([0.1, -0.2, -0.3]))
    vel = s.streams["velocity"]  # ENU (1, 2, -0.5) -> NED (2, 1, 0.5)
    np.testing.assert_allclose(vel.iloc[0].to_numpy(), [2.0, 1.0, 0.5])
    loc = s.streams["local_position"]  # ENU (3, 4, z) -> NED (4, 3, -z)
    np.testing.assert_allclose(loc.iloc[10].to_numpy(), [4.0, 3.0, -2.0])
    pos = s.streams["position"]
    assert pos["lat"].iloc[0] == 47.0 and np.isnan(pos["lat"].iloc[3])  # no fix -> NaN
    assert pos["rel_alt"].iloc[10] == pytest.approx(2.0)
    rc = s.streams["rc"]
    assert list(rc.iloc[0][["c1", "c2", "c3"]]) == [1500, 1600, 1000]
    assert "mavros_rc_out" in s.native and "rc_out" not in s.streams
    ev = s.events
    armed = ev[ev["kind"] == "armed"]
    assert list(armed["value"]) == ["disarmed", "armed"]
    assert armed["time"].iloc[1] == np.datetime64("2026-05-01T12:00:01")
    assert list(ev[ev["kind"] == "mode"]["value"]) == ["STABILIZE", "LOITER"]


def test_ros1_mavros_bag(ros1_bag):
    assert sniff_format(ros1_bag) == "rosbag"
    s = rosbag_streams(ros1_bag)
    _check_mavros(s)
    assert "topic mapping: preset mavros (recognised from the topics)" in s.report.notes


def test_ros2_mavros_bag(ros2_bag):
    assert sniff_format(ros2_bag) == "rosbag"
    _check_mavros(rosbag_streams(ros2_bag, preset="mavros"))


def test_state_dataset_info_and_convert(ros1_bag, tmp_path, capsys):
    ds = windval.open_dataset(ros1_bag)
    assert float(ds["platform_yaw"][0]) == pytest.approx(60.0)
    assert float(ds["velocity_north"][0]) == pytest.approx(2.0)
    assert float(ds["height"][10]) == pytest.approx(2.0)
    assert main(["info", str(ros1_bag)]) == 0
    assert "rosbag" in capsys.readouterr().out
    out = tmp_path / "flight.nc"
    assert main(["convert", str(ros1_bag), "-o", str(out)]) == 0
    with xr.open_dataset(out) as nc:
        assert float(nc["platform_yaw"][0]) == pytest.approx(60.0)


def _odometry_messages(m: _Msgs):
    q30 = m.quat(C15, 0.0, 0.0, S15)
    out = []
    for i in range(N):
        ns = T0 * 10**9 + i * 100_000_000
        out.append(
            ("/odom", "nav_msgs/msg/Odometry", ns, m.odometry(ns, (0, 0, 1), q30, (5, 0, 0)))
        )
        out.append(("/fix", "sensor_msgs/msg/NavSatFix", ns, m.navsat(ns, 47.0, 8.0, 400 + i)))
    return out


def test_odometry_twist_is_body_frame_and_guessed_mapping(tmp_path):
    bag = _write_ros2(tmp_path / "odom", _odometry_messages, "mcap")
    s = rosbag_streams(bag)
    assert "guessed from the message types" in " ".join(s.report.notes)
    # the Odometry twist is in the child (body) frame: 5 m/s forward at heading 60
    v = s.streams["velocity"].iloc[0].to_numpy()
    np.testing.assert_allclose(v, [2.5, 5 * np.sin(np.radians(60)), 0.0], atol=1e-9)
    assert s.streams["local_position"]["pd"].iloc[0] == pytest.approx(-1.0)


def test_height_from_navsat_altitude(tmp_path):
    bag = _write_ros2(tmp_path / "odom", _odometry_messages, "mcap")
    s = rosbag_streams(bag, topics={"attitude": "/odom", "position": "/fix"})
    np.testing.assert_allclose(s.streams["position"]["rel_alt"].to_numpy()[:3], [0.0, 1.0, 2.0])
    assert "height above take-off" in " ".join(s.report.notes)


def test_simulation_time_needs_start_time(tmp_path):
    def sim(m):
        return [
            (
                "/imu",
                "sensor_msgs/msg/Imu",
                10**9 + i * 10**8,
                m.imu(10**9 + i * 10**8, m.quat(1, 0, 0, 0), (0, 0, 0)),
            )
            for i in range(5)
        ]

    bag = _write_ros1(tmp_path / "sim.bag", sim)
    with pytest.raises(DataError, match="simulation time"):
        rosbag_streams(bag)
    s = rosbag_streams(bag, start_time="2026-05-01T12:00:00Z")
    assert s.streams["attitude"].index[0] == np.datetime64("2026-05-01T12:00:00")
    assert s.streams["attitude"].index[1] == np.datetime64("2026-05-01T12:00:00.100")
    assert s.streams["attitude"]["yaw"].iloc[0] == pytest.approx(90.0)  # ENU identity: east


def test_mapping_errors(ros1_bag, tmp_path):
    with pytest.raises(ConfigError, match="not in the bag"):
        rosbag_streams(ros1_bag, topics={"attitude": "/nope"})
    with pytest.raises(ConfigError, match="cannot take"):
        rosbag_streams(ros1_bag, topics={"attitude": "/mavros/rc/in"})
    with pytest.raises(ConfigError, match="unknown role"):
        rosbag_streams(ros1_bag, topics={"wind": "/mavros/imu/data"})
    with pytest.raises(ConfigError, match="unknown preset"):
        rosbag_streams(ros1_bag, preset="dji")
    yml = tmp_path / "topics.yaml"
    yml.write_text("topics:\n  attitude: /mavros/imu/data\nframes: {world: up}\n")
    with pytest.raises(ConfigError, match=r"topics\.yaml:3"):
        rosbag_streams(ros1_bag, mapping=yml)


def test_damaged_bag_is_a_format_error(ros1_bag, tmp_path):
    bad = tmp_path / "bad.bag"
    bad.write_bytes(ros1_bag.read_bytes()[:200])
    with pytest.raises(FormatError, match="not a readable ROS bag"):
        rosbag_streams(bad)
    assert main(["info", str(bad)]) == 2


def test_sniffer():
    assert sniff_rosbag(b"#ROSBAG V2.0\n", "x.bag") == 90
    assert sniff_rosbag(b"\x89MCAP0\r\n", "x.mcap") == 90
    assert sniff_rosbag(b"SQLite format 3\x00", "x.db3") == 60
    assert sniff_rosbag(b"SQLite format 3\x00", "x.sqlite") == 0
    assert sniff_rosbag(b"time,roll,pitch\n", "x.csv") == 0


def test_undecodable_message_and_imu_without_orientation(tmp_path):
    from rosbags.rosbag1 import Writer

    store = _store(True)
    m = _Msgs(store, True)
    path = tmp_path / "damaged.bag"
    with Writer(path) as writer:
        conn = writer.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
        for i in range(6):
            ns = T0 * 10**9 + i * 10**8
            msg = m.imu(ns, m.quat(C15, 0.0, 0.0, S15), (0.0, 0.0, 0.0))
            if i == 4:
                msg.orientation_covariance[0] = -1.0  # REP 145: no orientation
            data = store.serialize_ros1(msg, "sensor_msgs/msg/Imu")
            writer.write(conn, ns, data[:7] if i == 2 else data)  # message 2 cut short
    s = rosbag_streams(path, topics={"attitude": "/imu", "rates": "/imu"})
    assert s.report.records_dropped == 1
    assert "/imu: undecodable message" in s.report.reasons_text()
    assert len(s.streams["attitude"]) == 4 and len(s.streams["rates"]) == 5
    assert "1 Imu message(s) without an orientation" in " ".join(s.report.notes)


@settings(max_examples=6, deadline=None)
@given(
    att=st.lists(
        st.tuples(st.floats(-170, 170), st.floats(-80, 80), st.floats(0, 359.9)),
        min_size=2,
        max_size=6,
    ),
    ros1=st.booleans(),
)
def test_attitude_round_trip(att, ros1):
    roll, pitch, yaw = (np.array(a) for a in zip(*att, strict=True))
    q, _ = from_ned_frd("enu", "flu", roll, pitch, yaw)

    def messages(m):
        return [
            (
                "/imu",
                "sensor_msgs/msg/Imu",
                T0 * 10**9 + i * 10**8,
                m.imu(T0 * 10**9 + i * 10**8, m.quat(*map(float, qi)), (0.0, 0.0, 0.0)),
            )
            for i, qi in enumerate(q)
        ]

    with tempfile.TemporaryDirectory() as tmp:
        bag = (
            _write_ros1(Path(tmp) / "rt.bag", messages)
            if ros1
            else _write_ros2(Path(tmp) / "rt", messages, "mcap")
        )
        got = rosbag_streams(bag, topics={"attitude": "/imu"}).streams["attitude"]
    wrap = lambda a, b: (np.asarray(a) - np.asarray(b) + 180) % 360 - 180  # noqa: E731
    np.testing.assert_allclose(wrap(got["roll"], roll), 0, atol=1e-7)
    np.testing.assert_allclose(got["pitch"], pitch, atol=1e-7)
    np.testing.assert_allclose(wrap(got["yaw"], yaw), 0, atol=1e-7)


def _dji_messages(m: _Msgs):
    q30 = m.quat(C15, 0.0, 0.0, S15)
    out = []
    for i in range(N):
        ns = T0 * 10**9 + i * 100_000_000
        out += [
            (
                "/dji_sdk/attitude",
                "geometry_msgs/msg/QuaternionStamped",
                ns,
                m.quat_stamped(ns, q30),
            ),
            (
                "/dji_sdk/angular_velocity_fused",
                "geometry_msgs/msg/Vector3Stamped",
                ns,
                m.vec_stamped(ns, (0.1, 0.2, 0.3)),
            ),
            (
                "/dji_sdk/velocity",
                "geometry_msgs/msg/Vector3Stamped",
                ns,
                m.vec_stamped(ns, (1, 2, 3)),
            ),
            (
                "/dji_sdk/height_above_takeoff",
                "std_msgs/msg/Float32",
                ns,
                m.float64(0.5 * i, "Float32"),
            ),
        ]
    return out


def test_dji_osdk_preset(tmp_path):
    bag = _write_ros1(tmp_path / "dji.bag", _dji_messages)
    s = rosbag_streams(bag)
    assert "topic mapping: preset dji_osdk (recognised from the topics)" in s.report.notes
    np.testing.assert_allclose(s.streams["attitude"]["yaw"], 60.0)
    np.testing.assert_allclose(s.streams["rates"].iloc[0], np.degrees([0.1, -0.2, -0.3]))
    np.testing.assert_allclose(s.streams["velocity"].iloc[0], [2.0, 1.0, -3.0])  # ENU -> NED
    assert s.streams["position"]["rel_alt"].iloc[4] == pytest.approx(2.0)
