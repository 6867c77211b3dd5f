"""ROS 1 bags, ROS 2 bags and MCAP files as UAS streams, through ``rosbags`` (no ROS install).

A bag has no fixed layout either, so the reader takes a *topic mapping* in the style of the
CSV reader's column mapping: each role (``attitude``, ``rates``, ``velocity``,
``local_position``, ``position``, ``rel_alt``, ``rc``, ``rc_out``, ``state``) names a topic (or
candidates, the first present wins), from a preset (:data:`PRESETS`, e.g. ``mavros``), a YAML
file or dict (``mapping=``) or the ``topics=`` option. Without any, MAVROS topics select the
``mavros`` preset, else a single ``nav_msgs/Odometry``, ``sensor_msgs/Imu`` or
``geometry_msgs/PoseStamped`` topic gives the attitude (noted)::

    topics:
      attitude: /mavros/imu/data                 # sensor_msgs/Imu orientation
      rates: /mavros/imu/data                    # Imu angular_velocity (body frame)
      velocity: {topic: /mavros/local_position/velocity_local, frame: world}
      position: {topic: /mavros/global_position/global, optional: true}
    frames: {world: enu, body: flu}              # ROS REP 103/105 (the default)

Messages read: ``nav_msgs/Odometry`` (pose in the world; twist in the child, i.e. body,
frame as REP 105 says), ``sensor_msgs/Imu``, ``geometry_msgs/PoseStamped``,
``QuaternionStamped``, ``TwistStamped``, ``Vector3Stamped``, ``sensor_msgs/NavSatFix``,
``std_msgs/Float64``/``Float32`` (relative altitude), ``mavros_msgs/RCIn``/``RCOut`` and
``mavros_msgs/State``. Every frame conversion goes through
:func:`windval.io.logs.frames.to_ned_frd`. Times are the header stamps (UTC, Unix seconds); a
zero stamp falls back to the bag's record time (counted in a note); stamps before 2000 are
simulation time and need ``start_time``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from windval.errors import ConfigError, DataError, FormatError
from windval.io.common import check_options
from windval.io.logs.mapping import load_mapping, merge_mappings
from windval.io.logs.streams import (
    UasStreams,
    change_mask,
    empty_events,
    events_frame,
    parse_start_time,
    relative_height,
    stream_frame,
)
from windval.io.logs.tabular import FramesSpec
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = ["rosbag_streams", "sniff_rosbag", "PRESETS", "TopicSpec", "RosMapping", "MAVROS_MSGS"]

FORMAT = "rosbag"

#: Message definitions of the MAVROS types read (not in rosbags' stores); used to read
#: bags that do not carry their definitions, and to write test bags.
MAVROS_MSGS = {
    "mavros_msgs/msg/State": (
        "std_msgs/Header header\nbool connected\nbool armed\nbool guided\n"
        "bool manual_input\nstring mode\nuint8 system_status\n"
    ),
    "mavros_msgs/msg/RCIn": "std_msgs/Header header\nuint8 rssi\nuint16[] channels\n",
    "mavros_msgs/msg/RCOut": "std_msgs/Header header\nuint16[] channels\n",
}

#: The roles a topic can fill, and the message types each accepts.
ROLES: dict[str, tuple[str, ...]] = {
    "attitude": (
        "nav_msgs/msg/Odometry",
        "sensor_msgs/msg/Imu",
        "geometry_msgs/msg/PoseStamped",
        "geometry_msgs/msg/QuaternionStamped",
    ),
    "rates": (
        "sensor_msgs/msg/Imu",
        "nav_msgs/msg/Odometry",
        "geometry_msgs/msg/TwistStamped",
        "geometry_msgs/msg/Vector3Stamped",
    ),
    "velocity": (
        "nav_msgs/msg/Odometry",
        "geometry_msgs/msg/TwistStamped",
        "geometry_msgs/msg/Vector3Stamped",
    ),
    "local_position": ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"),
    "position": ("sensor_msgs/msg/NavSatFix",),
    "rel_alt": ("std_msgs/msg/Float64", "std_msgs/msg/Float32"),
    "rc": ("mavros_msgs/msg/RCIn",),
    "rc_out": ("mavros_msgs/msg/RCOut",),
    "state": ("mavros_msgs/msg/State",),
}
_UNIX_2000_NS = 946_684_800 * 10**9


class TopicSpec(BaseModel):
    """Where one role comes from.

    Attributes
    ----------
    topic : str or list of str
        Topic name, or candidates (the first present is used).
    frame : {"world", "body"}, optional
        Frame of a velocity's ``TwistStamped``/``Vector3Stamped`` (default ``world``; an
        ``Odometry`` twist is always in the body frame, REP 105).
    optional : bool
        When True a missing topic is skipped instead of an error.
    """

    model_config = ConfigDict(extra="forbid")

    topic: str | list[str]
    frame: Literal["world", "body"] | None = None
    optional: bool = False


class RosMapping(BaseModel):
    """A bag's topic mapping (preset, YAML file or options).

    Attributes
    ----------
    topics : dict
        Role (a key of :data:`ROLES`) -> topic name, candidates or :class:`TopicSpec`.
    frames : FramesSpec
        World and body frames of the messages (ENU/FLU, REP 103, by default).
    source : str, optional
        Vehicle description (e.g. ``"DJI M100 multirotor"``; the word ``multirotor`` lets
        the wind methods accept the log).
    description : str
    notes : list of str
    """

    model_config = ConfigDict(extra="forbid")

    topics: dict[str, str | list[str] | TopicSpec] = Field(default_factory=dict)
    frames: FramesSpec = Field(default_factory=lambda: FramesSpec(world="enu", body="flu"))
    source: str | None = None
    description: str = ""
    notes: list[str] = Field(default_factory=list)


#: Built-in topic mappings. ``mavros``: the MAVROS topics (ENU/FLU, REP 103). Its
#: ``rc`` is the pilot's input ``/mavros/rc/in``; ``/mavros/rc/out`` (servo and motor
#: outputs, not sticks) is read into ``native["rc_out"]`` only.
PRESETS: dict[str, dict[str, Any]] = {
    "mavros": {
        "description": "MAVROS topics (ArduPilot or PX4 through mavros)",
        "topics": {
            "attitude": ["/mavros/imu/data", "/mavros/local_position/pose"],
            "rates": {"topic": "/mavros/imu/data", "optional": True},
            "velocity": {
                "topic": "/mavros/local_position/velocity_local",
                "frame": "world",
                "optional": True,
            },
            "local_position": {"topic": "/mavros/local_position/pose", "optional": True},
            "position": {"topic": "/mavros/global_position/global", "optional": True},
            "rel_alt": {"topic": "/mavros/global_position/rel_alt", "optional": True},
            "rc": {"topic": "/mavros/rc/in", "optional": True},
            "rc_out": {"topic": "/mavros/rc/out", "optional": True},
            "state": {"topic": "/mavros/state", "optional": True},
        },
        "notes": [
            "MAVROS: NavSatFix altitude is above the WGS-84 ellipsoid; /mavros/rc/out are "
            "servo/motor outputs (native rc_out), the sticks are /mavros/rc/in"
        ],
    },
    "dji_osdk": {
        "description": "DJI Onboard-SDK-ROS 3.x topics (dji_sdk node)",
        "topics": {
            "attitude": "/dji_sdk/attitude",
            "rates": {"topic": "/dji_sdk/angular_velocity_fused", "optional": True},
            "velocity": {"topic": "/dji_sdk/velocity", "frame": "world", "optional": True},
            "local_position": {"topic": "/dji_sdk/local_position", "optional": True},
            "position": {"topic": "/dji_sdk/gps_position", "optional": True},
            "rel_alt": {"topic": "/dji_sdk/height_above_takeoff", "optional": True},
        },
        "notes": [
            "dji_osdk preset: topics and frames (attitude FLU body to ENU ground, velocity "
            "ENU, angular_velocity_fused FLU) as documented by DJI's Onboard-SDK-ROS 3.x; "
            "not checked on a real DJI bag"
        ],
    },
}


# --------------------------------------------------------------------------------------
# Mapping
# --------------------------------------------------------------------------------------


def _merge(*layers: Mapping[str, Any]) -> RosMapping:
    cfg = merge_mappings(layers, RosMapping, "topics", "ROS topic", "roles to topic names")
    unknown = sorted(set(cfg.topics) - set(ROLES))
    if unknown:
        raise ConfigError(
            f"unknown role(s) {unknown} in the topic mapping; use: {', '.join(ROLES)}"
        )
    return cfg


def _spec(value: str | list[str] | TopicSpec) -> TopicSpec:
    return value if isinstance(value, TopicSpec) else TopicSpec(topic=value)


def _auto_topics(types: Mapping[str, str]) -> tuple[str | None, dict[str, Any]]:
    """A preset name, or roles from the only topic of each message type."""
    if any(t.startswith("/mavros/") for t in types):
        return "mavros", {}
    if "/dji_sdk/attitude" in types:
        return "dji_osdk", {}
    by_type: dict[str, list[str]] = {}
    for topic, msgtype in types.items():
        by_type.setdefault(msgtype, []).append(topic)

    def only(msgtype: str) -> str | None:
        hits = by_type.get(msgtype, [])
        return hits[0] if len(hits) == 1 else None

    odom = only("nav_msgs/msg/Odometry")
    imu = only("sensor_msgs/msg/Imu")
    pose = only("geometry_msgs/msg/PoseStamped")
    roles: dict[str, Any] = {}
    if imu:
        roles.update(attitude=imu, rates=imu)
    elif odom:
        roles.update(attitude=odom, rates=odom)
    elif pose:
        roles.update(attitude=pose)
    if odom:
        roles.update(velocity=odom, local_position=odom)
    elif pose:
        roles["local_position"] = pose
    if nav := only("sensor_msgs/msg/NavSatFix"):
        roles["position"] = nav
    return None, roles


# --------------------------------------------------------------------------------------
# Messages
# --------------------------------------------------------------------------------------


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 10**9 + int(stamp.nanosec)


def _quat(q: Any) -> list[float]:
    return [q.w, q.x, q.y, q.z]


def _xyz(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


def _extract(role: str, msgtype: str, msg: Any) -> Any:
    """The values one message gives a role (None: the message has none)."""
    short = msgtype.rsplit("/", 1)[-1]
    if role == "attitude":
        if short == "Imu":
            if msg.orientation_covariance[0] == -1.0:  # REP 145: no orientation estimate
                return None
            return _quat(msg.orientation)
        if short == "QuaternionStamped":
            return _quat(msg.quaternion)
        return _quat(msg.pose.pose.orientation if short == "Odometry" else msg.pose.orientation)
    if role == "rates":
        if short == "Imu":
            return _xyz(msg.angular_velocity)
        if short == "Odometry":
            return _xyz(msg.twist.twist.angular)
        return _xyz(msg.twist.angular if short == "TwistStamped" else msg.vector)
    if role == "velocity":
        if short == "Odometry":
            return _xyz(msg.twist.twist.linear)
        return _xyz(msg.twist.linear if short == "TwistStamped" else msg.vector)
    if role == "local_position":
        return _xyz(msg.pose.pose.position if short == "Odometry" else msg.pose.position)
    if role == "position":
        fix = int(msg.status.status) >= 0  # NavSatStatus STATUS_NO_FIX = -1
        nan = float("nan")
        return [msg.latitude, msg.longitude, msg.altitude] if fix else [nan, nan, nan]
    if role == "rel_alt":
        return [msg.data]
    if role in ("rc", "rc_out"):
        return [int(c) for c in msg.channels]
    if role == "state":
        return (bool(msg.armed), str(msg.mode))
    raise AssertionError(role)


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in MAVROS_MSGS.items():
        store.register(get_types_from_msg(text, name))
    return store


class _Topic:
    """Times and values collected for the roles one topic fills."""

    def __init__(self, roles: list[str]) -> None:
        self.roles = roles
        self.stamp: list[int] = []
        self.logtime: list[int] = []
        self.values: dict[str, list[Any]] = {r: [] for r in roles}


def _read_bag(
    path: str, topics: dict[str, list[str]], report: ReadReport
) -> tuple[dict[str, _Topic], dict[str, str]]:
    """Collect the mapped topics' messages (one pass); topic -> message type of the bag."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:  # pragma: no cover - a main dependency
        raise ConfigError("reading ROS bags needs rosbags: pip install rosbags") from None
    out = {t: _Topic(roles) for t, roles in topics.items()}
    try:
        with AnyReader([Path(path)], default_typestore=_typestore()) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            conns = [c for c in reader.connections if c.topic in out]
            # (an empty connection list would make rosbags read every message)
            for conn, logtime, raw in reader.messages(connections=conns) if conns else ():
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                    got = {r: _extract(r, conn.msgtype, msg) for r in out[conn.topic].roles}
                    header = getattr(msg, "header", None)
                    stamp = _ns(header.stamp) if header is not None else 0
                except Exception as exc:
                    report.drop(f"{conn.topic}: undecodable message ({type(exc).__name__})")
                    continue
                rec = out[conn.topic]
                rec.stamp.append(stamp)
                rec.logtime.append(int(logtime))
                for r, v in got.items():
                    rec.values[r].append(v)
    except (FormatError, ConfigError):
        raise
    except Exception as exc:
        raise FormatError(f"not a readable ROS bag or MCAP file ({exc})", path=path) from None
    return out, types


def _times(rec: _Topic, topic: str, shift: int | None, report: ReadReport) -> np.ndarray:
    stamp = np.asarray(rec.stamp, dtype=np.int64)
    zero = stamp == 0
    if zero.any():
        report.notes.append(
            f"{topic}: {int(zero.sum())} message(s) without a header stamp use the bag's "
            "record time"
        )
        stamp = np.where(zero, np.asarray(rec.logtime, dtype=np.int64), stamp)
    if shift is not None:
        stamp = stamp + shift
    return stamp.astype("datetime64[ns]")


def _float_rows(values: list[Any], width: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, width) float array (NaN rows for messages without values) and the present mask."""
    present = np.array([v is not None for v in values], dtype=bool)
    arr = np.full((len(values), width), np.nan)
    if present.any():
        arr[present] = np.asarray([v for v in values if v is not None], dtype=np.float64)
    return arr, present


# --------------------------------------------------------------------------------------
# The reader
# --------------------------------------------------------------------------------------


def rosbag_streams(
    path: str | os.PathLike[str],
    *,
    start_time: object = None,
    preset: str | None = None,
    topics: Mapping[str, Any] | None = None,
    mapping: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    **options: object,
) -> UasStreams:
    """Read a ROS 1 bag, a ROS 2 bag's storage file (``.db3``) or an MCAP file.

    Parameters
    ----------
    path : path-like
        ``.bag`` (ROS 1), ``.mcap`` or ``.db3`` (the storage file inside a ROS 2 bag folder).
    start_time : str or datetime, optional
        UTC of the first message, for bags stamped in simulation time (before 2000).
    preset : str, optional
        A built-in topic mapping (:data:`PRESETS`: ``mavros``, ``dji_osdk``).
    topics : mapping, optional
        ``{"attitude": "/imu", "velocity": {"topic": "/vel", "frame": "body"}, ...}``.
    mapping : path-like or mapping, optional
        A YAML file (or dict) with the :class:`RosMapping` keys (``topics``, ``frames`` ...).
    **options
        None other are accepted.

    Returns
    -------
    UasStreams
        ``attitude``, ``rates``, ``velocity``, ``local_position``, ``position`` and ``rc``
        streams in NED/FRD; MAVROS ``State`` as mode and arming events; every mapped topic
        also in ``native`` (as read, in the bag's frames).

    Raises
    ------
    ConfigError
        For an unknown preset or role, a mapped topic missing, or a topic of a message type
        its role cannot take.
    FormatError
        When the file is not a readable bag.
    DataError
        When no attitude is left, or simulation-time stamps need ``start_time``.
    """
    check_options(options, set(), FORMAT)
    path = os.fspath(path)
    report = ReadReport(path=path, format=FORMAT)
    if preset is not None and preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; known: {', '.join(sorted(PRESETS))}")
    file_map = load_mapping(mapping, RosMapping, "ROS topic")
    _, types = _read_bag(path, {}, report)  # the bag's topics and types
    if preset is None and not topics and not file_map.get("topics"):
        preset, auto = _auto_topics(types)
        if preset is not None:
            report.notes.append(f"topic mapping: preset {preset} (recognised from the topics)")
        elif "attitude" in auto:
            file_map = {**file_map, "topics": auto}
            report.notes.append(
                "topic mapping guessed from the message types: "
                + ", ".join(f"{k}<-{v}" for k, v in auto.items())
            )
        else:
            raise ConfigError(
                "no topic mapping: give preset=mavros, topics={'attitude': ...} or mapping=FILE; "
                "topics: " + ", ".join(f"{t} ({m})" for t, m in sorted(types.items())),
                path=path,
            )
    cfg = _merge(*([PRESETS[preset]] if preset else []), file_map, {"topics": topics})
    report.notes.extend(cfg.notes)
    roles = _resolve(cfg, types, path)
    if "attitude" not in roles:
        raise DataError("no attitude topic is mapped", path=path)
    by_topic: dict[str, list[str]] = {}
    for role, (topic, _) in roles.items():
        by_topic.setdefault(topic, []).append(role)
    recs, _ = _read_bag(path, by_topic, report)
    shift = _time_shift(recs, start_time, path, report)
    return _assemble(path, cfg, roles, types, recs, shift, report)


def _resolve(
    cfg: RosMapping, types: Mapping[str, str], path: str
) -> dict[str, tuple[str, TopicSpec]]:
    out = {}
    for role, value in cfg.topics.items():
        spec = _spec(value)
        cands = [spec.topic] if isinstance(spec.topic, str) else list(spec.topic)
        found = next((t for t in cands if t in types), None)
        if found is None:
            if spec.optional:
                continue
            raise ConfigError(
                f"topic {spec.topic!r} (mapped to {role}) is not in the bag; topics: "
                + ", ".join(sorted(types)),
                path=path,
            )
        if types[found] not in ROLES[role]:
            raise ConfigError(
                f"topic {found} is {types[found]}, which {role} cannot take (it takes: "
                + ", ".join(ROLES[role])
                + ")",
                path=path,
            )
        out[role] = (found, spec)
    return out


def _time_shift(
    recs: Mapping[str, _Topic], start_time: object, path: str, report: ReadReport
) -> int | None:
    """None for UTC stamps; the shift putting simulation-time stamps at ``start_time``."""
    stamps = np.concatenate([np.asarray(r.stamp or [0], dtype=np.int64) for r in recs.values()])
    stamps = stamps[stamps > 0]
    if stamps.size == 0 or np.median(stamps) >= _UNIX_2000_NS:
        if start_time is not None:
            report.notes.append("start_time ignored: the header stamps are UTC")
        return None
    if start_time is None:
        raise DataError(
            "the header stamps are before 2000 (simulation time, not UTC); give start_time "
            "(UTC of the first message)",
            path=path,
        )
    t0 = parse_start_time(start_time).astype(np.int64)
    report.notes.append(f"header stamps are simulation time: shifted to start at {start_time}")
    return int(t0 - stamps.min())


def _assemble(
    path: str,
    cfg: RosMapping,
    roles: Mapping[str, tuple[str, TopicSpec]],
    types: Mapping[str, str],
    recs: Mapping[str, _Topic],
    shift: int | None,
    report: ReadReport,
) -> UasStreams:
    from windval.io.logs.frames import to_ned_frd  # scipy: imported when a bag is read

    world, body = cfg.frames.world, cfg.frames.body
    streams: dict[str, pd.DataFrame] = {}
    native: dict[str, pd.DataFrame] = {}
    events = empty_events()
    for role in [r for r in ROLES if r in roles]:  # the attitude first
        topic, spec = roles[role]
        rec = recs[topic]
        t = _times(rec, topic, shift, report)
        vals = rec.values[role]
        what = f"{topic} ({role})"
        if role == "attitude":
            q, present = _float_rows(vals, 4)
            if (~present).any():
                report.notes.append(
                    f"{topic}: {int((~present).sum())} Imu message(s) without an orientation"
                )
            out = to_ned_frd(world, body, quaternion=q[present])
            bad = ~out.valid
            if bad.any():
                report.drop(
                    f"{what}: quaternion not finite or not normalisable", count=int(bad.sum())
                )
            if out.renormalised:
                report.notes.append(
                    f"{topic}: {out.renormalised} quaternion(s) of norm further than 1e-3 from 1 "
                    "normalised"
                )
            ok = out.valid
            streams["attitude"] = stream_frame(
                t[present][ok],
                {"roll": out.roll[ok], "pitch": out.pitch[ok], "yaw": out.yaw[ok]},
                report,
                what,
            )
            native[_native_name(topic)] = stream_frame(
                t, dict(zip(("qw", "qx", "qy", "qz"), q.T, strict=True)), None, what
            )
        elif role in ("rates", "velocity", "local_position"):
            v, _ = _float_rows(vals, 3)
            native[_native_name(topic, role)] = stream_frame(
                t, dict(zip(("x", "y", "z"), v.T, strict=True)), None, what
            )
            if role == "rates":
                frd = to_ned_frd(world, body, body_vectors={"w": v}).vectors["w"]
                cols = dict(zip(("p", "q", "r"), np.degrees(frd).T, strict=True))
            elif role == "local_position":
                ned = to_ned_frd(world, body, world_vectors={"p": v}).vectors["p"]
                cols = dict(zip(("pn", "pe", "pd"), ned.T, strict=True))
            else:
                in_body = types[topic].endswith("/Odometry") or spec.frame == "body"
                ned = (
                    _body_velocity(v, t, streams, world, body, report)
                    if in_body
                    else (to_ned_frd(world, body, world_vectors={"v": v}).vectors["v"])
                )
                cols = dict(zip(("vn", "ve", "vd"), ned.T, strict=True))
                report.notes.append(
                    f"velocity from {topic}: "
                    + (
                        "body frame, rotated by the attitude"
                        if in_body
                        else f"{world.upper()} world"
                    )
                )
            streams[role] = stream_frame(t, cols, report, what)
        elif role in ("position", "rel_alt"):
            v, _ = _float_rows(vals, 3 if role == "position" else 1)
            cols = (
                dict(zip(("lat", "lon", "alt"), v.T, strict=True))
                if role == "position"
                else {"rel_alt": v[:, 0]}
            )
            frame = stream_frame(t, cols, report, what)
            native[_native_name(topic)] = frame
            prev = streams.get("position")
            streams["position"] = frame if prev is None else prev.join(frame, how="outer")
        elif role in ("rc", "rc_out"):
            width = max((len(c) for c in vals), default=0)
            arr = np.full((len(vals), max(width, 1)), np.nan)
            for i, c in enumerate(vals):
                arr[i, : len(c)] = c
            arr[(arr == 0) | (arr == 65535)] = np.nan
            cols = {f"c{i + 1}": arr[:, i] for i in range(min(width, 16))}
            frame = stream_frame(t, cols, report, what)
            native[_native_name(topic)] = frame
            if role == "rc":
                streams["rc"] = frame
        elif role == "state":
            events = _state_events(t, vals)
            native[_native_name(topic)] = stream_frame(
                t,
                {
                    "armed": np.array([a for a, _ in vals]),
                    "mode": np.array([m for _, m in vals], dtype=object),
                },
                None,
                what,
            )
    _derive_height(streams, report)
    if streams.get("attitude") is None or streams["attitude"].empty:
        raise DataError(
            f"no attitude left in {roles['attitude'][0]} ({report.reasons_text()})", path=path
        )
    report.records_read = int(sum(len(r.stamp) for r in recs.values()))
    report.notes.append(
        "topics: "
        + ", ".join(f"{role}<-{topic}" for role, (topic, _) in roles.items())
        + f"; frames {world.upper()}/{body.upper()} converted to NED/FRD"
    )
    return UasStreams(
        format=FORMAT,
        raw_files=[Path(path).name],
        source=cfg.source or f"ROS bag ({Path(path).name})",
        streams=streams,
        params={},
        events=events,
        time_attrs={
            "time_reference": "ROS header stamps (UTC)"
            if shift is None
            else "ROS header stamps (simulation time) shifted to the user-given start_time"
        },
        report=report,
        native=native,
    )


def _derive_height(streams: dict[str, pd.DataFrame], report: ReadReport) -> None:
    """``rel_alt`` from the NavSatFix altitude when neither it nor a local position is read."""
    pos = streams.get("position")
    if pos is None or "rel_alt" in pos or "local_position" in streams or "alt" not in pos:
        return
    if np.isfinite(pos["alt"]).any():
        rel, base = relative_height(pos["alt"].to_numpy())
        streams["position"] = pos.assign(rel_alt=rel)
        report.notes.append(
            f"height above take-off: NavSatFix altitude minus its first value ({base:.2f} m; "
            "the bag is taken to start on the ground)"
        )


def _native_name(topic: str, role: str = "") -> str:
    name = topic.strip("/").replace("/", "_") or "topic"
    return f"{name}_{role}" if role in ("rates", "velocity") else name


def _body_velocity(
    v: np.ndarray,
    t: np.ndarray,
    streams: Mapping[str, pd.DataFrame],
    world: str,
    body: str,
    report: ReadReport,
) -> np.ndarray:
    """A body-frame velocity rotated to NED by the attitude interpolated to its times."""
    from windval.io.logs.frames import to_ned_frd

    att = streams.get("attitude")
    if att is None or att.empty:
        raise ConfigError("a body-frame velocity needs an attitude topic mapped before it")
    # the NED/FRD attitude at the velocity's times (yaw unwrapped for the interpolation)
    x = att.index.values.astype(np.int64).astype(np.float64)
    g = t.astype("datetime64[ns]").astype(np.int64).astype(np.float64)
    e = {}
    for c in ("roll", "pitch", "yaw"):
        y = np.degrees(np.unwrap(np.radians(att[c].to_numpy())))
        e[c] = np.interp(g, x, y, left=np.nan, right=np.nan)
    outside = np.isnan(e["roll"])
    if outside.any():
        report.notes.append(
            f"{int(outside.sum())} body-frame velocity sample(s) outside the attitude's span "
            "are NaN"
        )
    out = to_ned_frd(
        "ned",
        "frd",
        euler_deg=np.column_stack([e["roll"], e["pitch"], e["yaw"]]),
        body_to_world={"v": to_ned_frd(world, body, body_vectors={"v": v}).vectors["v"]},
    )
    return out.vectors["v"]


def _state_events(t: np.ndarray, vals: list[tuple[bool, str]]) -> pd.DataFrame:
    if not vals:
        return empty_events()
    armed = np.array([a for a, _ in vals])
    mode = np.array([m for _, m in vals], dtype=object)
    order = np.argsort(t, kind="stable")
    t, armed, mode = t[order], armed[order], mode[order]
    ch_mode, ch_arm = change_mask(mode), change_mask(armed)
    times = np.concatenate([t[ch_mode], t[ch_arm]])
    kinds = np.array(["mode"] * int(ch_mode.sum()) + ["armed"] * int(ch_arm.sum()), dtype=object)
    values = np.concatenate(
        [mode[ch_mode], np.where(armed[ch_arm], "armed", "disarmed").astype(object)]
    )
    return events_frame(times, kinds, values, np.full(times.size, -1, dtype=np.int64))


def sniff_rosbag(head: bytes, path: str) -> int:
    """Score a file's first bytes as a ROS 1 bag, an MCAP file or a ROS 2 SQLite bag.

    Parameters
    ----------
    head : bytes
    path : str

    Returns
    -------
    int
        90 for the ROS 1 bag or MCAP magic, 60 for SQLite with a ``.db3`` name, else 0.
    """
    if head.startswith(b"#ROSBAG V2.0") or head.startswith(b"\x89MCAP0\r\n"):
        return 90
    if head.startswith(b"SQLite format 3\x00") and path.lower().endswith(".db3"):
        return 60
    return 0


READER = Reader(
    name=FORMAT,
    kind="log",
    description="ROS 1 bag, ROS 2 bag (.db3) or MCAP file through rosbags (presets: "
    + ", ".join(sorted(PRESETS))
    + ")",
    sniff=sniff_rosbag,
    read=rosbag_streams,
    extensions=(".bag", ".mcap", ".db3"),
    options={
        "preset": "built-in topic mapping: " + ", ".join(sorted(PRESETS)),
        "topics": "mapping {role: topic}, e.g. {attitude: /imu/data, position: /fix}",
        "mapping": "YAML file (or dict) with topics, frames {world, body}, source ...",
    },
)
