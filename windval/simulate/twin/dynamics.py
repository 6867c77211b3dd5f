"""Nonlinear rigid-body quadrotor dynamics with rotor aerodynamics, compiled with numba.

State (17 values, SI, NED world / FRD body)::

    0:3   position north, east, down [m]
    3:6   velocity north, east, down [m s-1] (inertial)
    6:10  attitude quaternion (w, x, y, z), body -> NED
    10:13 body rates p, q, r [rad s-1]
    13:17 rotor speeds [rad s-1]

The forces and moments are RotorPy's aerodynamic model (see :mod:`.airframe`); the wind enters
through the air-relative velocity of each rotor hub and of the body.  Integration is classical
fourth-order Runge-Kutta at a fixed step with the commanded rotor speeds held over the step
(RotorPy integrates the same equations with ``scipy.integrate.solve_ivp``), the quaternion
renormalised after each step.  Everything runs in compiled loops: one step costs a few
microseconds, two to three orders of magnitude below a ``solve_ivp`` step.
"""

from __future__ import annotations

import numpy as np

from windval._numba import njit
from windval.simulate.twin.airframe import GRAVITY, Airframe

__all__ = [
    "N_STATE",
    "RigidBody",
    "hover_state",
    "climb_trim",
    "linearisation",
    "quaternion_from_euler",
    "euler_from_quaternion",
]

#: Length of the state vector.
N_STATE = 17

# indices into Airframe.params_array()
_MASS, _KETA, _KM, _KD, _KZ, _KH, _KFLAP = 0, 1, 2, 3, 4, 5, 6
_CD = 7
_TAU, _WMIN, _WMAX, _G = 10, 11, 12, 13
_I, _IINV, _RPOS, _SPIN = 14, 23, 32, 44


@njit(cache=True)
def _rotation(s: np.ndarray, r: np.ndarray) -> None:
    """Body -> NED rotation matrix of the state's quaternion, into ``r`` (3x3)."""
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    r[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
    r[0, 1] = 2.0 * (qx * qy - qw * qz)
    r[0, 2] = 2.0 * (qx * qz + qw * qy)
    r[1, 0] = 2.0 * (qx * qy + qw * qz)
    r[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
    r[1, 2] = 2.0 * (qy * qz - qw * qx)
    r[2, 0] = 2.0 * (qx * qz - qw * qy)
    r[2, 1] = 2.0 * (qy * qz + qw * qx)
    r[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)


@njit(cache=True)
def derivative(
    s: np.ndarray, cmd: np.ndarray, wind: np.ndarray, p: np.ndarray, ds: np.ndarray, fb: np.ndarray
) -> None:
    """Time derivative of the state, into ``ds``; the body-axis force [N] into ``fb`` (3).

    Parameters
    ----------
    s : ndarray (17,)
        State.
    cmd : ndarray (4,)
        Commanded rotor speeds [rad s-1] (clipped to the airframe's limits).
    wind : ndarray (3,)
        Wind at the vehicle, NED, air moving towards [m s-1].
    p : ndarray
        :meth:`Airframe.params_array`.
    """
    r = np.empty((3, 3))
    _rotation(s, r)
    # air-relative velocity in body axes: R^T (v - wind)
    dvn, dve, dvd = s[3] - wind[0], s[4] - wind[1], s[5] - wind[2]
    ua = r[0, 0] * dvn + r[1, 0] * dve + r[2, 0] * dvd
    va = r[0, 1] * dvn + r[1, 1] * dve + r[2, 1] * dvd
    wa = r[0, 2] * dvn + r[1, 2] * dve + r[2, 2] * dvd
    pr, qr, rr = s[10], s[11], s[12]
    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    keta, km, kd, kz, kh, kflap = p[_KETA], p[_KM], p[_KD], p[_KZ], p[_KH], p[_KFLAP]
    for i in range(4):
        rx, ry, rz = p[_RPOS + 3 * i], p[_RPOS + 3 * i + 1], p[_RPOS + 3 * i + 2]
        # hub air velocity: va + omega x r
        hx = ua + qr * rz - rr * ry
        hy = va + rr * rx - pr * rz
        hz = wa + pr * ry - qr * rx
        w = s[13 + i]
        thrust = keta * w * w + kh * (hx * hx + hy * hy)
        f1 = -kd * w * hx
        f2 = -kd * w * hy
        f3 = -thrust - kz * w * hz
        fx += f1
        fy += f2
        fz += f3
        mx += ry * f3 - rz * f2
        my += rz * f1 - rx * f3
        mz += rx * f2 - ry * f1
        # flapping moment -k_flap w (h x e_z) and rotor drag torque about body z
        mx += -kflap * w * hy
        my += kflap * w * hx
        mz += p[_SPIN + i] * km * w * w
    speed = np.sqrt(ua * ua + va * va + wa * wa)
    fx -= p[_CD] * speed * ua
    fy -= p[_CD + 1] * speed * va
    fz -= p[_CD + 2] * speed * wa
    fb[0], fb[1], fb[2] = fx, fy, fz
    m = p[_MASS]
    ds[0], ds[1], ds[2] = s[3], s[4], s[5]
    ds[3] = (r[0, 0] * fx + r[0, 1] * fy + r[0, 2] * fz) / m
    ds[4] = (r[1, 0] * fx + r[1, 1] * fy + r[1, 2] * fz) / m
    ds[5] = (r[2, 0] * fx + r[2, 1] * fy + r[2, 2] * fz) / m + p[_G]
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    ds[6] = 0.5 * (-qx * pr - qy * qr - qz * rr)
    ds[7] = 0.5 * (qw * pr + qy * rr - qz * qr)
    ds[8] = 0.5 * (qw * qr - qx * rr + qz * pr)
    ds[9] = 0.5 * (qw * rr + qx * qr - qy * pr)
    # Euler's equation: I wdot = M - w x (I w)
    i0, i1, i2, i3, i4, i5, i6, i7, i8 = (
        p[_I],
        p[_I + 1],
        p[_I + 2],
        p[_I + 3],
        p[_I + 4],
        p[_I + 5],
        p[_I + 6],
        p[_I + 7],
        p[_I + 8],
    )
    lx = i0 * pr + i1 * qr + i2 * rr
    ly = i3 * pr + i4 * qr + i5 * rr
    lz = i6 * pr + i7 * qr + i8 * rr
    ex = mx - (qr * lz - rr * ly)
    ey = my - (rr * lx - pr * lz)
    ez = mz - (pr * ly - qr * lx)
    ds[10] = p[_IINV] * ex + p[_IINV + 1] * ey + p[_IINV + 2] * ez
    ds[11] = p[_IINV + 3] * ex + p[_IINV + 4] * ey + p[_IINV + 5] * ez
    ds[12] = p[_IINV + 6] * ex + p[_IINV + 7] * ey + p[_IINV + 8] * ez
    tau = p[_TAU]
    for i in range(4):
        c = min(max(cmd[i], p[_WMIN]), p[_WMAX])
        ds[13 + i] = (c - s[13 + i]) / tau


@njit(cache=True)
def rk4_step(
    s: np.ndarray, cmd: np.ndarray, wind: np.ndarray, p: np.ndarray, dt: float, fb: np.ndarray
) -> None:
    """Advance ``s`` in place by ``dt`` (RK4, inputs held); ``fb`` gets the force at the start."""
    n = s.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    scratch = np.empty(3)
    derivative(s, cmd, wind, p, k1, fb)
    for j in range(n):
        tmp[j] = s[j] + 0.5 * dt * k1[j]
    derivative(tmp, cmd, wind, p, k2, scratch)
    for j in range(n):
        tmp[j] = s[j] + 0.5 * dt * k2[j]
    derivative(tmp, cmd, wind, p, k3, scratch)
    for j in range(n):
        tmp[j] = s[j] + dt * k3[j]
    derivative(tmp, cmd, wind, p, k4, scratch)
    for j in range(n):
        s[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    norm = np.sqrt(s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9])
    for j in range(6, 10):
        s[j] /= norm


@njit(cache=True)
def _open_loop(
    s0: np.ndarray, cmds: np.ndarray, winds: np.ndarray, p: np.ndarray, dt: float, substeps: int
) -> np.ndarray:
    n = cmds.shape[0]
    out = np.empty((n + 1, s0.shape[0]))
    s = s0.copy()
    out[0] = s
    fb = np.empty(3)
    h = dt / substeps
    for k in range(n):
        for _ in range(substeps):
            rk4_step(s, cmds[k], winds[k], p, h, fb)
        out[k + 1] = s
    return out


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Body -> NED quaternion (w, x, y, z) of ZYX Euler angles [rad]."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_from_quaternion(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles roll, pitch, yaw [rad] of quaternions ``(..., 4)`` (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def hover_state(airframe: Airframe, yaw: float = 0.0, height: float = 0.0) -> np.ndarray:
    """State of a level vehicle at ``height`` [m] with every rotor at hover speed."""
    s = np.zeros(N_STATE)
    s[2] = -height
    s[6:10] = quaternion_from_euler(0.0, 0.0, yaw)
    s[13:17] = airframe.hover_rotor_speed
    return s


class RigidBody:
    """The compiled dynamics of one airframe, stepped from Python.

    Parameters
    ----------
    airframe : Airframe

    Examples
    --------
    >>> from windval.simulate.twin.airframe import SOLO
    >>> body = RigidBody(SOLO)
    >>> s = hover_state(SOLO, height=10.0)
    >>> s = body.step(s, np.full(4, SOLO.hover_rotor_speed), np.zeros(3), 0.01)
    >>> bool(abs(s[5]) < 1e-9)  # hover: no vertical acceleration
    True
    """

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe
        self.params = airframe.params_array()

    def derivative(self, state: np.ndarray, cmd: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """Time derivative of ``state`` for commanded rotor speeds ``cmd`` and ``wind``."""
        ds = np.empty(N_STATE)
        derivative(
            np.asarray(state, float),
            np.asarray(cmd, float),
            np.asarray(wind, float),
            self.params,
            ds,
            np.empty(3),
        )
        return ds

    def step(
        self,
        state: np.ndarray,
        cmd: np.ndarray,
        wind: np.ndarray,
        dt: float,
        substeps: int = 4,
    ) -> np.ndarray:
        """The state after ``dt`` [s] with ``cmd`` [rad s-1] and ``wind`` [m s-1] held."""
        return self.run(state, np.atleast_2d(cmd), np.atleast_2d(wind), dt, substeps)[-1]

    def run(
        self,
        state: np.ndarray,
        cmds: np.ndarray,
        winds: np.ndarray,
        dt: float,
        substeps: int = 4,
    ) -> np.ndarray:
        """States ``(n + 1, 17)`` after ``n`` steps of ``dt`` with ``cmds[k]`` and ``winds[k]``."""
        cmds = np.ascontiguousarray(cmds, dtype=float)
        winds = np.ascontiguousarray(np.broadcast_to(winds, (cmds.shape[0], 3)), dtype=float)
        return _open_loop(
            np.asarray(state, float).copy(), cmds, winds, self.params, float(dt), int(substeps)
        )


def climb_trim(airframe: Airframe, ascent_rate: float) -> float:
    """Rotor speed of a level, steady climb at ``ascent_rate`` [m s-1, up] in still air [rad s-1].

    The four rotors carry the weight and the parasitic drag of the climb, less the induced
    inflow's loss (``4 (k_eta w^2 - k_z w V_z) = m g + c_Dz V_z^2``), solved for ``w``.
    """
    vz = float(ascent_rate)
    a, b = 4.0 * airframe.k_eta, -4.0 * airframe.k_z * vz
    c = -(airframe.mass * GRAVITY + airframe.drag[2] * vz * abs(vz))
    return float((-b + np.sqrt(b * b - 4.0 * a * c)) / (2.0 * a))


#: The derivatives :func:`linearisation` returns, with the state each one perturbs.
_LINEAR_TERMS = {
    "X_u": ("u", 0, "a"),
    "X_theta": ("theta", 0, "a"),
    "Y_v": ("v", 1, "a"),
    "Y_phi": ("phi", 1, "a"),
    "M_u": ("u", 1, "m"),
    "L_v": ("v", 0, "m"),
    "Z_w": ("w", 2, "a"),
}


def linearisation(airframe: Airframe, ascent_rate: float, step: float = 1e-6) -> dict[str, float]:
    """The twin's true small-perturbation derivatives at a steady climb in still air.

    Central differences of :func:`derivative` about the level climb at ``ascent_rate`` with
    the rotors at :func:`climb_trim` (held: ALT_HOLD changes the collective only to second
    order), heading north, so that the heading frame is NED: the acceleration derivatives
    ``X_u = d(du/dt)/du``, ``X_theta``, ``Y_v``, ``Y_phi``, ``Z_w`` and the angular ones
    ``M_u = d(dq/dt)/du`` and ``L_v = d(dp/dt)/dv`` (the rotors' flapping), SI units, in the
    sign convention of :mod:`windval.uas.models` (the twin imports nothing of it).

    By hand, for this airframe model: ``X_u = Y_v = -(4 k_d w + c_Dx V_z) / m``,
    ``X_theta = -g + X_u V_z``, ``Y_phi = g - Y_v V_z`` and ``M_u = 4 k_flap w / I_yy``,
    ``L_v = -4 k_flap w / I_xx``: the drag derivatives grow with the ascent rate through the
    rotor speed (induced inflow) and the parasitic drag of the climb.

    Parameters
    ----------
    airframe : Airframe
    ascent_rate : float
        Climb rate [m s-1, positive up].
    step : float, default 1e-6
        Perturbation [m s-1 or rad].

    Returns
    -------
    dict of str to float
    """
    w = climb_trim(airframe, ascent_rate)
    params = airframe.params_array()
    out: dict[str, float] = {}
    for name, (state, row, kind) in _LINEAR_TERMS.items():
        sides = []
        for sign in (1.0, -1.0):
            s = hover_state(airframe, height=50.0)
            s[13:17] = w
            s[5] = -float(ascent_rate)
            angles = {"phi": 0.0, "theta": 0.0}
            if state in angles:
                angles[state] = sign * step
                s[6:10] = quaternion_from_euler(angles["phi"], angles["theta"], 0.0)
            else:
                s[3 + "uvw".index(state)] += sign * step
            ds = np.empty(N_STATE)
            derivative(s, np.full(4, w), np.zeros(3), params, ds, np.empty(3))
            sides.append(ds[3 + row] if kind == "a" else ds[10 + row])
        out[name] = float((sides[0] - sides[1]) / (2.0 * step))
    return out
