"""A held-out airframe's flights, simulated with RotorPy (independent of windval's twin).

The vehicle is RotorPy's :class:`rotorpy.vehicles.multirotor.Multirotor` with its own
controller :class:`rotorpy.controllers.quadrotor_control.SE3Control`: a DJI-class
quadrotor of 1.4 kg scaled from RotorPy's Hummingbird parameter set, with physical rotor
drag (RotorPy's ``k_d``, the H force ``-omega k_d v`` at every hub) chosen for about 1 deg
of steady tilt per m/s of wind, RotorPy's induced inflow (``k_z``), translational lift
(``k_h``) and a small quadratic parasitic drag.  Nothing of windval's aircraft models,
simulator or twin is used.

Each flight (60-120 s) takes off, climbs and descends at about 3 m/s between heights of
5 and 90 m with holds of 2-4 s only, and lands, holding its horizontal position with a
heading of its own, in a wind of its own: a mean of 2-6 m/s from a random direction, a
power-law shear with height, and turbulence (first-order Gauss-Markov per axis, time scale
L/U with L = 60 m, sigma 0.12 U + 0.15 m/s horizontally).  RotorPy's Dryden model needs
torch, which is not installed: the turbulence is generated here (seeded).

Every flight is logged as the issue describes, as a CSV at 10 Hz: a Hamilton quaternion
(scalar first) of the body in an ENU world and an FLU body, the velocity in the body frame,
body rates in rad/s, time in seconds from the start, an absolute altitude (take-off at
612 m), and an ultrasonic anemometer on the airframe reporting the apparent air velocity
in the body axes, with noise (0.15 m/s per axis), a blockage gain of 0.97 on the
horizontal axes and a rotor downwash of 0.8 m/s down the body's z axis. The true wind at
the vehicle is kept beside (``truth_*`` columns, not mapped).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

GRAVITY = 9.81
SIM_DT = 0.02  # one controller update and one RK2 step of RotorPy's dynamics
LOG_EVERY = 5  # 10 Hz log
TAKEOFF_ALT = 612.0
VERSION = 1

MAPPING = {
    "columns": {
        "attitude.qw": "qw",
        "attitude.qx": "qx",
        "attitude.qy": "qy",
        "attitude.qz": "qz",
        "velocity.x": "vel_x",
        "velocity.y": "vel_y",
        "velocity.z": "vel_z",
        "rates.p": {"column": "ang_x", "units": "rad/s"},
        "rates.q": {"column": "ang_y", "units": "rad/s"},
        "rates.r": {"column": "ang_z", "units": "rad/s"},
        "position.alt": "altitude",
        "anemometer.x": "sonic_x",
        "anemometer.y": "sonic_y",
        "anemometer.z": "sonic_z",
    },
    "frames": {"world": "enu", "body": "flu"},
    "velocity_frame": "body",
    "time_column": "time",
    "time_format": "elapsed_s",
}


def dji_class_params() -> dict:
    """RotorPy's Hummingbird parameter set scaled to a 1.4-kg DJI-class quadrotor."""
    from rotorpy.vehicles.hummingbird_params import quad_params

    p = dict(quad_params)
    mass = 1.4
    d = 0.25  # arm length [m]
    hover_speed = 800.0  # rad/s
    k_eta = mass * GRAVITY / (4 * hover_speed**2)
    # steady tilt per m/s of relative wind: 4 k_d omega / (m g) = tan(1 deg)
    k_d = mass * GRAVITY * np.tan(np.radians(1.0)) / (4 * hover_speed)
    s = np.sqrt(0.5)
    p.update(
        mass=mass,
        Ixx=0.016,
        Iyy=0.016,
        Izz=0.028,
        rotor_radius=0.12,
        rotor_pos={
            "r1": d * np.array([s, s, 0]),
            "r2": d * np.array([s, -s, 0]),
            "r3": d * np.array([-s, -s, 0]),
            "r4": d * np.array([-s, s, 0]),
        },
        c_Dx=0.008,
        c_Dy=0.008,
        c_Dz=0.016,
        k_eta=k_eta,
        k_m=k_eta * quad_params["k_m"] / quad_params["k_eta"],
        k_d=k_d,
        k_z=2.0 * k_d,
        k_h=4.0e-3,
        tau_m=0.04,
        rotor_speed_max=1400.0,
        kp_att=150.0,
        kd_att=20.0,
    )
    return p


def _profile(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Commanded vertical speed on the simulation grid: take-off, 3 m/s climbs and
    descents between 5 and 90 m with short holds, landing; smoothed over 1.5 s."""
    legs: list[tuple[float, float]] = [(1.0, 0.0)]  # on the ground
    z = 0.0
    top = rng.uniform(55.0, 90.0)
    legs.append(((top - z) / 3.0, 3.0))
    z = top
    for _ in range(int(rng.integers(0, 2))):
        legs.append((rng.uniform(2.0, 4.0), 0.0))
        low = rng.uniform(5.0, 25.0)
        legs.append(((z - low) / 3.0, -3.0))
        z = low
        legs.append((rng.uniform(1.0, 3.0), 0.0))
        high = rng.uniform(50.0, 90.0)
        legs.append(((high - z) / 3.0, 3.0))
        z = high
    legs.append((rng.uniform(2.0, 4.0), 0.0))
    legs.append((z / 3.0, -3.0))
    legs.append((3.0, 0.0))
    t_end = sum(d for d, _ in legs)
    t = np.arange(0.0, t_end, SIM_DT)
    w = np.zeros_like(t)
    t0 = 0.0
    for dur, vz in legs:
        w[(t >= t0) & (t < t0 + dur)] = vz
        t0 += dur
    k = int(1.5 / SIM_DT)
    kernel = np.hanning(k) / np.hanning(k).sum()
    w = np.convolve(w, kernel, mode="same")
    zref = np.cumsum(w) * SIM_DT
    w = w - (zref[-1] / t_end)  # land where it took off
    return t, w


def _turbulence(rng: np.random.Generator, n: int, speed: float) -> np.ndarray:
    """Gauss-Markov turbulence [m/s], (n, 3), time scale L/U, L = 60 m."""
    tau = 60.0 / max(speed, 1.0)
    sig = np.array([0.12 * speed + 0.15, 0.12 * speed + 0.15, 0.3])
    a = np.exp(-SIM_DT / tau)
    out = np.zeros((n, 3))
    e = rng.standard_normal((n, 3)) * sig * np.sqrt(1 - a**2)
    out[0] = rng.standard_normal(3) * sig
    for i in range(1, n):
        out[i] = a * out[i - 1] + e[i]
    return out


def simulate_flight(seed: int) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """One flight: the logged columns (10 Hz) and its wind and heading."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.multirotor import Multirotor

    rng = np.random.default_rng(seed)
    params = dji_class_params()
    vehicle = Multirotor(params, control_abstraction="cmd_motor_speeds", aero=True)
    control = SE3Control(params)
    t, vz_cmd = _profile(rng)
    z_cmd = np.cumsum(vz_cmd) * SIM_DT
    az_cmd = np.gradient(vz_cmd, SIM_DT)
    speed = rng.uniform(2.0, 6.0)
    wind_from = rng.uniform(0.0, 360.0)  # meteorological, degrees from north
    yaw = rng.uniform(-np.pi, np.pi)  # ENU yaw of the nose from east, counter-clockwise
    to = np.radians(wind_from + 180.0)
    mean_enu = speed * np.array([np.sin(to), np.cos(to), 0.0])
    turb = _turbulence(rng, t.size, speed)
    hover = np.sqrt(params["mass"] * GRAVITY / (4 * params["k_eta"]))
    state = {
        "x": np.zeros(3),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]),  # [x, y, z, w]
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover),
    }
    rows = []
    zero = np.zeros(3)
    for i, ti in enumerate(t):
        height = max(state["x"][2], 0.0)
        shear = (max(height, 5.0) / 50.0) ** 0.12
        wind = mean_enu * shear + turb[i]
        state["wind"] = wind
        flat = {
            "x": np.array([0.0, 0.0, z_cmd[i]]),
            "x_dot": np.array([0.0, 0.0, vz_cmd[i]]),
            "x_ddot": np.array([0.0, 0.0, az_cmd[i]]),
            "x_dddot": zero,
            "x_ddddot": zero,
            "yaw": yaw,
            "yaw_dot": 0.0,
        }
        cmd = np.clip(
            control.update(ti, state, flat)["cmd_motor_speeds"],
            params["rotor_speed_min"],
            params["rotor_speed_max"],
        )
        if i % LOG_EVERY == 0:
            rows.append((ti, {k: np.array(v, float) for k, v in state.items()}, wind.copy()))
        s = Multirotor._pack_state(state)
        k1 = vehicle._s_dot_fn(ti, s, cmd)
        k2 = vehicle._s_dot_fn(ti + SIM_DT, s + SIM_DT * k1, cmd)
        s = s + 0.5 * SIM_DT * (k1 + k2)
        state = Multirotor._unpack_state(s)
        state["q"] = state["q"] / np.linalg.norm(state["q"])
    n = len(rows)
    tt = np.array([r[0] for r in rows])
    q = np.array([r[1]["q"] for r in rows])  # [x, y, z, w] body FLU -> world ENU
    v = np.array([r[1]["v"] for r in rows])
    w = np.array([r[1]["w"] for r in rows])
    x = np.array([r[1]["x"] for r in rows])
    truth = np.array([r[2] for r in rows])
    rot = Rotation.from_quat(q)
    v_body = rot.inv().apply(v)
    apparent = rot.inv().apply(truth - v)  # the air's velocity relative to the airframe
    apparent[:, :2] *= 0.97
    apparent[:, 2] -= 0.8
    apparent += rng.standard_normal((n, 3)) * 0.15
    cols = {
        "time": np.round(tt, 3),
        "qw": q[:, 3],
        "qx": q[:, 0],
        "qy": q[:, 1],
        "qz": q[:, 2],
        "vel_x": v_body[:, 0] + rng.standard_normal(n) * 0.03,
        "vel_y": v_body[:, 1] + rng.standard_normal(n) * 0.03,
        "vel_z": v_body[:, 2] + rng.standard_normal(n) * 0.05,
        "ang_x": w[:, 0],
        "ang_y": w[:, 1],
        "ang_z": w[:, 2],
        "altitude": TAKEOFF_ALT + x[:, 2] + rng.standard_normal(n) * 0.05,
        "sonic_x": apparent[:, 0],
        "sonic_y": apparent[:, 1],
        "sonic_z": apparent[:, 2],
        "truth_east": truth[:, 0],
        "truth_north": truth[:, 1],
    }
    info = {
        "seed": seed,
        "mean_speed": float(speed),
        "wind_from": float(wind_from),
        "yaw_enu_deg": float(np.degrees(yaw)),
        "duration_s": float(t[-1]),
        "max_tilt_deg": float(np.degrees(np.max(_tilt(rot)))),
    }
    return cols, info


def _tilt(rot: Rotation) -> np.ndarray:
    zb = rot.apply(np.array([0.0, 0.0, 1.0]))
    return np.arccos(np.clip(zb[:, 2], -1.0, 1.0))


def write_csv(path: Path, cols: dict[str, np.ndarray]) -> None:
    """The columns as a CSV (header, then one row per sample)."""
    names = list(cols)
    data = np.column_stack([cols[k] for k in names])
    tmp = path.with_suffix(".tmp-csv")
    np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt="%.7g")
    tmp.replace(path)


def generate(folder: Path, n_flights: int = 40, seed: int = 2026) -> list[Path]:
    """The flights' CSVs (and ``mapping.yaml``, ``flights.json``) in ``folder``, made once:
    files already there (same version and seed) are kept."""
    import yaml

    folder.mkdir(parents=True, exist_ok=True)
    meta_path = folder / "flights.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    if meta.get("version") != VERSION or meta.get("seed") != seed:
        meta = {"version": VERSION, "seed": seed, "flights": {}}
    (folder / "mapping.yaml").write_text(yaml.safe_dump(MAPPING, sort_keys=False))
    paths = []
    for k in range(n_flights):
        path = folder / f"flight{k:02d}.csv"
        if not (path.exists() and path.name in meta["flights"]):
            cols, info = simulate_flight(seed * 1000 + k)
            write_csv(path, cols)
            meta["flights"][path.name] = info
            meta_path.write_text(json.dumps(meta, indent=1))
        paths.append(path)
    return paths
