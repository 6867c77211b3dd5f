"""Closed-loop flight: pilot, ArduCopter-like autopilot, rigid body and wind, compiled.

One compiled loop runs at 400 Hz (ArduCopter's main loop rate): the pilot model turns the
mission's legs into stick positions, the autopilot (see :mod:`.controller`) turns sticks
and its navigation estimates into rotor speed commands, the rigid body (:mod:`.dynamics`)
is advanced with RK4, and the wind at the vehicle (:mod:`.atmosphere`) is evaluated at
50 Hz.  The autopilot sees the state through its sensors: navigation errors (position,
velocity, attitude: :mod:`.sensors` draws them) and a noisy, biased, filtered gyro.
Everything the logs and the truth need is recorded at 50 Hz.

The pilot
    Flies *legs*: move to a height at a climb rate, hold until a time, in a flight mode
    (ALT_HOLD or LOITER); the throttle stick is the climb rate through the dead band (the
    pilot eases off in the last 1.5 m).  In ALT_HOLD the pilot corrects the horizontal drift
    by eye (a soft proportional-derivative hold on the position, as a human does) and adds
    the mission's excitation (sinusoidal stick inputs of the identification flights); an
    optional fifth excitation column scales that hold (0: the pilot lets the aircraft go, as
    in the steady translations of a drag flight, and takes it back to the target after).  In
    LOITER the roll and pitch sticks are a velocity target in the heading frame (LOIT_SPEED at
    full stick, as ArduCopter's LOITER); released, the vehicle brakes and holds where it
    stopped (the heading check of :class:`~.missions.HeadingCheck`).  The final leg lands;
    after touch-down the motors are disarmed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from windval._numba import njit
from windval.simulate.twin.airframe import Airframe
from windval.simulate.twin.atmosphere import Atmosphere, wind_point
from windval.simulate.twin.controller import GAIN_INDEX, Gains
from windval.simulate.twin.dynamics import N_STATE, quaternion_from_euler, rk4_step

__all__ = ["COLUMNS", "FlightRecord", "Leg", "fly", "MODE_ALT_HOLD", "MODE_LOITER"]

#: ArduCopter mode numbers.
MODE_ALT_HOLD = 2
MODE_LOITER = 5

_HZ = 400
_REC_EVERY = 8  # 50 Hz records

#: Columns of the 50 Hz record.
COLUMNS: tuple[str, ...] = (
    "t",
    "pn", "pe", "pd",
    "vn", "ve", "vd",
    "roll", "pitch", "yaw",
    "p", "q", "r",
    "w1", "w2", "w3", "w4",
    "wind_n", "wind_e", "wind_d",
    "roll_t", "pitch_t", "yaw_t",
    "p_t", "q_t", "r_t",
    "stick_roll", "stick_pitch", "stick_thr", "stick_yaw",
    "mode", "armed",
    "f1", "f2", "f3", "f4",
    "fx", "fy", "fz",
    "throttle", "alt_t", "climb_t", "thr_hover",
    "out_roll", "out_pitch", "out_yaw",
    "landed",
    "roll_d", "pitch_d",
    "vn_t", "ve_t",
    "leg",
)  # fmt: skip
_C = {name: i for i, name in enumerate(COLUMNS)}
_NCOL = len(COLUMNS)

_g = GAIN_INDEX
_ANGLE_MAX = _g["angle_max"]
_POSXY_P, _VELXY_P, _VELXY_I, _VELXY_D = (
    _g["pos_xy_p"],
    _g["vel_xy_p"],
    _g["vel_xy_i"],
    _g["vel_xy_d"],
)
_VELXY_IMAX, _VELXY_FILT, _SPEED_XY = _g["vel_xy_imax"], _g["vel_xy_filt_hz"], _g["speed_xy_max"]
_POSZ_P, _VELZ_P = _g["pos_z_p"], _g["vel_z_p"]
_ACCZ_P, _ACCZ_I, _ACCZ_IMAX, _ACCZ_FILT = (
    _g["acc_z_p"],
    _g["acc_z_i"],
    _g["acc_z_imax"],
    _g["acc_z_filt_hz"],
)
_SPEED_UP, _SPEED_DN, _ACCEL_Z, _THR_DZ = (
    _g["pilot_speed_up"],
    _g["pilot_speed_dn"],
    _g["pilot_accel_z"],
    _g["thr_dz"],
)
_INPUT_TC, _ACC_RP, _ACC_Y = _g["input_tc"], _g["accel_rp_max"], _g["accel_y_max"]
_ANG_RP, _ANG_Y = _g["ang_rp_p"], _g["ang_y_p"]
_RAT_P, _RAT_I, _RAT_D, _RAT_IMAX, _RAT_FILT = (
    _g["rat_rp_p"],
    _g["rat_rp_i"],
    _g["rat_rp_d"],
    _g["rat_rp_imax"],
    _g["rat_rp_filt_hz"],
)
_YAW_P, _YAW_I, _YAW_IMAX, _YAW_FILT = (
    _g["rat_y_p"],
    _g["rat_y_i"],
    _g["rat_y_imax"],
    _g["rat_y_filt_hz"],
)
_GYRO_FILT, _YAW_STICK, _SPIN_ARM = _g["gyro_filt_hz"], _g["yaw_stick_rate"], _g["spin_arm"]

_ROLL_FAC = np.array([-0.5, 0.5, 0.5, -0.5])
_PITCH_FAC = np.array([0.5, -0.5, 0.5, -0.5])


@dataclass(frozen=True)
class Leg:
    """One leg of a mission: move to ``height`` at ``rate``, then hold until ``until``.

    Attributes
    ----------
    height : float
        Target height above the take-off point [m], as the autopilot estimates it.  0 is a
        ground leg: wait on the ground until ``until`` (the first leg: arming to take-off),
        or land (the last leg: touch down and disarm).  A ground leg ends on the land
        detector, not on the estimated height, so take-off is on time whatever the
        barometer's error.
    rate : float
        Climb or descent rate of the pilot's throttle [m s-1] (> 0).
    until : float
        Time to hold the height until [s after the start of the record].
    mode : int
        ArduCopter flight mode number (:data:`MODE_ALT_HOLD` or :data:`MODE_LOITER`).
    """

    height: float
    rate: float
    until: float
    mode: int = MODE_LOITER


@dataclass
class FlightRecord:
    """The 50 Hz record of one simulated flight (columns :data:`COLUMNS`, SI, NED/FRD).

    Attributes
    ----------
    data : numpy.ndarray
        ``(n, len(COLUMNS))``.
    start : float
        Time of the first record [s after local midnight].
    origin : tuple of float
        Take-off point, metres east and north of the campaign origin.
    """

    data: np.ndarray
    start: float
    origin: tuple[float, float]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, _C[name]]

    @property
    def time(self) -> np.ndarray:
        """Seconds after local midnight."""
        return self.start + self.data[:, 0]

    @property
    def height(self) -> np.ndarray:
        """Height above the take-off point [m]."""
        return -self.data[:, _C["pd"]]


@njit(cache=True)
def _lowpass(alpha_hz: float, dt: float) -> float:
    if alpha_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * alpha_hz)
    return dt / (dt + rc)


@njit(cache=True)
def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _euler(s: np.ndarray) -> tuple[float, float, float]:
    w, x, y, z = s[6], s[7], s[8], s[9]
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    sp = 2 * (w * y - z * x)
    sp = min(max(sp, -1.0), 1.0)
    pitch = math.asin(sp)
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


@njit(cache=True)
def _level(s: np.ndarray, yaw: float) -> None:
    s[6] = math.cos(yaw / 2)
    s[7] = 0.0
    s[8] = 0.0
    s[9] = math.sin(yaw / 2)


@njit(cache=True)
def _shape(
    des: float, tgt: float, rate: float, tc: float, amax: float, dt: float
) -> tuple[float, float]:
    """Input shaping: the target approaches ``des`` with time constant tc, accel <= amax."""
    want = (des - tgt) / tc
    lim = amax * dt
    d = min(max(want - rate, -lim), lim)
    rate += d
    tgt += rate * dt
    return tgt, rate


@njit(cache=True)
def _fly(
    s0: np.ndarray,
    p: np.ndarray,
    g: np.ndarray,
    legs: np.ndarray,
    excite: np.ndarray,
    nav: np.ndarray,
    atm: tuple,
    origin_e: float,
    origin_n: float,
    t_atm0: float,
    thr_hover: float,
    n_steps: int,
    seed: int,
    gyro_bias: np.ndarray,
    gyro_noise: float,
    accel_noise: float,
) -> np.ndarray:
    np.random.seed(seed)
    dt = 1.0 / _HZ
    s = s0.copy()
    n_rec = n_steps // _REC_EVERY + 1
    rec = np.zeros((n_rec, _NCOL))
    fb = np.zeros(3)
    wind = np.zeros(3)
    cmd = np.zeros(4)
    f = np.zeros(4)
    mass = p[0]
    grav = p[13]
    wmax = p[12]
    ang_max = g[_ANGLE_MAX]
    # controller state
    _, _, yaw0 = _euler(s)
    roll_t = pitch_t = 0.0
    roll_rt = pitch_rt = yaw_rt = 0.0
    yaw_t = yaw0
    i_rate = np.zeros(3)
    d_filt = np.zeros(3)
    e_prev = np.zeros(3)
    yaw_err_f = 0.0
    gyro_f = np.zeros(3)
    acc_up_f = 0.0
    acc_err_f = 0.0
    i_acc = 0.0
    i_vel = np.zeros(2)
    dv_filt = np.zeros(2)
    ev_prev = np.zeros(2)
    pos_t_n = s[0]
    pos_t_e = s[1]
    alt_t = -s[2]
    climb_t = 0.0
    armed = True
    landed = True
    ground_time = 0.0
    leg = 0
    reached = False
    n_legs = legs.shape[0]
    a_gyro = _lowpass(g[_GYRO_FILT], dt)
    a_acc = _lowpass(g[_ACCZ_FILT], dt)
    a_d = _lowpass(g[_RAT_FILT], dt)
    a_ye = _lowpass(g[_YAW_FILT], dt)
    a_dv = _lowpass(g[_VELXY_FILT], dt)
    # pilot's perception of the drift (first-order lag of 0.4 s)
    a_pilot = dt / (dt + 0.4)
    pil_n = pil_e = pil_vn = pil_ve = 0.0
    thr_out = 0.0
    out_r = out_p = out_y = 0.0
    roll_d = pitch_d = 0.0
    vn_t = ve_t = 0.0
    stick = np.zeros(4)
    j = 0
    for k in range(n_steps + 1):
        t = k * dt
        k50 = min(k // _REC_EVERY, nav.shape[0] - 1)
        if k % _REC_EVERY == 0:
            wind_point(
                origin_e + s[1],
                origin_n + s[0],
                max(-s[2], 0.0),
                t_atm0 + t,
                atm,
                wind,
            )
        # ---------------------------------------------------------- estimates
        roll, pitch, yaw = _euler(s)
        roll_e = roll + nav[k50, 6]
        pitch_e = pitch + nav[k50, 7]
        yaw_e = _wrap(yaw + nav[k50, 8])
        pn_e = s[0] + nav[k50, 0]
        pe_e = s[1] + nav[k50, 1]
        h_e = -(s[2] + nav[k50, 2])
        vn_e = s[3] + nav[k50, 3]
        ve_e = s[4] + nav[k50, 4]
        vup_e = -(s[5] + nav[k50, 5])
        for a in range(3):
            meas = s[10 + a] + gyro_bias[a] + gyro_noise * np.random.standard_normal()
            gyro_f[a] += a_gyro * (meas - gyro_f[a])
        # vertical acceleration (NED down) from the specific force of the last step
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        a_down = (-sp * fb[0] + sr * cp * fb[1] + cr * cp * fb[2]) / mass + grav
        if landed:
            a_down = 0.0
        acc_up_f += a_acc * ((-a_down + accel_noise * np.random.standard_normal()) - acc_up_f)
        # ---------------------------------------------------------- pilot
        tgt_h = legs[leg, 0]
        rate = legs[leg, 1]
        until = legs[leg, 2]
        mode = int(legs[leg, 3])
        last = leg == n_legs - 1
        dh = tgt_h - h_e
        rc = 0.0
        if tgt_h <= 0.0:
            # a ground leg: wait on the ground, or land (stick down until the land detector
            # says landed).  The pilot goes by the vehicle being on the ground, never by the
            # altimeter: on the ground the estimated height is the barometer's error, which
            # can stay tens of centimetres off zero for minutes.
            if armed and not landed:
                rc = -max(0.5, rate * min(1.0, max(h_e, 0.0) / 3.0))
            else:
                reached = True
        elif not reached:
            if abs(dh) < 0.05:
                reached = True
            else:
                rc = math.copysign(rate * min(1.0, max(abs(dh), 0.2) / 1.5), dh)
        if reached and t >= until and not last:
            leg += 1
            reached = False
        if rc > 0.0:
            st = g[_THR_DZ] + (1.0 - g[_THR_DZ]) * rc / g[_SPEED_UP]
        elif rc < 0.0:
            st = -g[_THR_DZ] + (1.0 - g[_THR_DZ]) * rc / g[_SPEED_DN]
        else:
            st = 0.0
        pil_n += a_pilot * (pn_e - pil_n)
        pil_e += a_pilot * (pe_e - pil_e)
        pil_vn += a_pilot * (vn_e - pil_vn)
        pil_ve += a_pilot * (ve_e - pil_ve)
        cy, sy = math.cos(yaw_e), math.sin(yaw_e)
        stick[:] = 0.0
        if mode == MODE_ALT_HOLD and not landed and excite[k50, 4] > 0.0:
            hold = excite[k50, 4]
            xf = cy * (pil_n - pos_t_n) + sy * (pil_e - pos_t_e)
            yr = -sy * (pil_n - pos_t_n) + cy * (pil_e - pos_t_e)
            vf = cy * pil_vn + sy * pil_ve
            vr = -sy * pil_vn + cy * pil_ve
            stick[1] = hold * min(max(0.03 * xf + 0.12 * vf, -0.15), 0.15) / ang_max
            stick[0] = hold * min(max(-(0.03 * yr + 0.12 * vr), -0.15), 0.15) / ang_max
        stick[0] += excite[k50, 0]
        stick[1] += excite[k50, 1]
        stick[2] = min(max(st + excite[k50, 2], -1.0), 1.0)
        stick[3] = excite[k50, 3]
        for a in range(4):
            stick[a] = min(max(stick[a], -1.0), 1.0)
        # ---------------------------------------------------------- vertical (AltHold/Loiter)
        sthr = stick[2]
        if sthr > g[_THR_DZ]:
            climb_cmd = (sthr - g[_THR_DZ]) / (1.0 - g[_THR_DZ]) * g[_SPEED_UP]
        elif sthr < -g[_THR_DZ]:
            climb_cmd = (sthr + g[_THR_DZ]) / (1.0 - g[_THR_DZ]) * g[_SPEED_DN]
        else:
            climb_cmd = 0.0
        on_ground = s[2] >= -0.02
        if landed and climb_cmd > 0.0 and armed:
            landed = False
        if on_ground and climb_cmd < 0.0 and not landed:
            ground_time += dt
            if ground_time > 1.0:
                landed = True
                if last:
                    armed = False
        else:
            ground_time = 0.0
        lim = g[_ACCEL_Z] * dt
        climb_t += min(max(climb_cmd - climb_t, -lim), lim)
        if landed:
            climb_t = 0.0
            alt_t = h_e
            i_acc = 0.0
            acc_err_f = 0.0
        else:
            alt_t += climb_t * dt
        vz_t = climb_t + g[_POSZ_P] * (alt_t - h_e)
        vz_t = min(max(vz_t, -g[_SPEED_DN] - 0.5), g[_SPEED_UP] + 0.5)
        az_t = g[_VELZ_P] * (vz_t - vup_e)
        acc_err_f += a_acc * ((az_t - acc_up_f) - acc_err_f)
        if not landed:
            i_acc += g[_ACCZ_I] * acc_err_f * dt
            i_acc = min(max(i_acc, -g[_ACCZ_IMAX]), g[_ACCZ_IMAX])
        thr = thr_hover + g[_ACCZ_P] * acc_err_f + i_acc
        boost = max(math.cos(roll_e) * math.cos(pitch_e), 0.5)
        thr = min(max(thr / boost, 0.0), 1.0)
        # ---------------------------------------------------------- horizontal
        if landed:
            pos_t_n, pos_t_e = pn_e, pe_e
            i_vel[:] = 0.0
            roll_d = pitch_d = 0.0
            vn_t = ve_t = 0.0
        elif mode == MODE_LOITER:
            if stick[0] != 0.0 or stick[1] != 0.0:
                # the pilot's roll and pitch sticks: a velocity target in the autopilot's
                # heading frame (LOIT_SPEED at full stick); the position target leads the
                # vehicle by it, so on release the vehicle brakes and holds where it stops
                vf_s = -stick[1] * g[_SPEED_XY]
                vr_s = stick[0] * g[_SPEED_XY]
                pos_t_n = pn_e + (cy * vf_s - sy * vr_s) / g[_POSXY_P]
                pos_t_e = pe_e + (sy * vf_s + cy * vr_s) / g[_POSXY_P]
            vn_t = g[_POSXY_P] * (pos_t_n - pn_e)
            ve_t = g[_POSXY_P] * (pos_t_e - pe_e)
            sp_t = math.hypot(vn_t, ve_t)
            if sp_t > g[_SPEED_XY]:
                vn_t *= g[_SPEED_XY] / sp_t
                ve_t *= g[_SPEED_XY] / sp_t
            ev0 = vn_t - vn_e
            ev1 = ve_t - ve_e
            dv_filt[0] += a_dv * ((ev0 - ev_prev[0]) / dt - dv_filt[0])
            dv_filt[1] += a_dv * ((ev1 - ev_prev[1]) / dt - dv_filt[1])
            ev_prev[0], ev_prev[1] = ev0, ev1
            i_vel[0] += g[_VELXY_I] * ev0 * dt
            i_vel[1] += g[_VELXY_I] * ev1 * dt
            imax = g[_VELXY_IMAX]
            ni = math.hypot(i_vel[0], i_vel[1])
            if ni > imax:
                i_vel[0] *= imax / ni
                i_vel[1] *= imax / ni
            an = g[_VELXY_P] * ev0 + i_vel[0] + g[_VELXY_D] * dv_filt[0]
            ae = g[_VELXY_P] * ev1 + i_vel[1] + g[_VELXY_D] * dv_filt[1]
            a_fwd = cy * an + sy * ae
            a_right = -sy * an + cy * ae
            pitch_d = math.atan(-a_fwd / grav)
            roll_d = math.atan(a_right * math.cos(pitch_d) / grav)
        else:
            vn_t = ve_t = 0.0
            roll_d = stick[0] * ang_max
            pitch_d = stick[1] * ang_max
        lean = math.hypot(roll_d, pitch_d)
        if lean > ang_max:
            roll_d *= ang_max / lean
            pitch_d *= ang_max / lean
        yaw_rate_cmd = stick[3] * g[_YAW_STICK]
        # ---------------------------------------------------------- attitude
        if landed:
            roll_t, roll_rt, pitch_t, pitch_rt = roll_e, 0.0, pitch_e, 0.0
            yaw_t, yaw_rt = yaw_e, 0.0
        else:
            roll_t, roll_rt = _shape(roll_d, roll_t, roll_rt, g[_INPUT_TC], g[_ACC_RP], dt)
            pitch_t, pitch_rt = _shape(pitch_d, pitch_t, pitch_rt, g[_INPUT_TC], g[_ACC_RP], dt)
            lim = g[_ACC_Y] * dt
            yaw_rt += min(max(yaw_rate_cmd - yaw_rt, -lim), lim)
            yaw_t = _wrap(yaw_t + yaw_rt * dt)
        dphi = g[_ANG_RP] * (roll_t - roll_e) + roll_rt
        dthe = g[_ANG_RP] * (pitch_t - pitch_e) + pitch_rt
        dpsi = g[_ANG_Y] * _wrap(yaw_t - yaw_e) + yaw_rt
        cre, sre = math.cos(roll_e), math.sin(roll_e)
        cpe, spe = math.cos(pitch_e), math.sin(pitch_e)
        p_t = dphi - spe * dpsi
        q_t = cre * dthe + sre * cpe * dpsi
        r_t = -sre * dthe + cre * cpe * dpsi
        # ---------------------------------------------------------- rates
        outs = np.zeros(3)
        tgts = (p_t, q_t)
        for a in range(2):
            e = tgts[a] - gyro_f[a]
            d_filt[a] += a_d * ((e - e_prev[a]) / dt - d_filt[a])
            e_prev[a] = e
            if not landed:
                i_rate[a] = min(max(i_rate[a] + g[_RAT_I] * e * dt, -g[_RAT_IMAX]), g[_RAT_IMAX])
            else:
                i_rate[a] = 0.0
            outs[a] = min(max(g[_RAT_P] * e + i_rate[a] + g[_RAT_D] * d_filt[a], -1.0), 1.0)
        ey = r_t - gyro_f[2]
        yaw_err_f += a_ye * (ey - yaw_err_f)
        if not landed:
            i_rate[2] = min(
                max(i_rate[2] + g[_YAW_I] * yaw_err_f * dt, -g[_YAW_IMAX]), g[_YAW_IMAX]
            )
        else:
            i_rate[2] = 0.0
        outs[2] = min(max(g[_YAW_P] * yaw_err_f + i_rate[2], -1.0), 1.0)
        out_r, out_p, out_y = outs[0], outs[1], outs[2]
        # ---------------------------------------------------------- mixer
        if not armed:
            for i in range(4):
                f[i] = 0.0
            thr_out = 0.0
        elif landed:
            for i in range(4):
                f[i] = g[_SPIN_ARM]
            thr_out = g[_SPIN_ARM]
        else:
            rp_max = -1e9
            rp_min = 1e9
            for i in range(4):
                v = _ROLL_FAC[i] * out_r + _PITCH_FAC[i] * out_p
                f[i] = v
                rp_max = max(rp_max, v)
                rp_min = min(rp_min, v)
            span = rp_max - rp_min
            if span > 1.0:
                for i in range(4):
                    f[i] /= span
                rp_max /= span
                rp_min /= span
            thr_c = min(max(thr, -rp_min), 1.0 - rp_max)
            # yaw: the largest fraction of out_y that keeps every motor within [0, 1]
            ys = 1.0
            for i in range(4):
                yv = 0.5 * p[44 + i] * out_y
                base = thr_c + f[i]
                if yv > 1e-9:
                    ys = min(ys, (1.0 - base) / yv)
                elif yv < -1e-9:
                    ys = min(ys, base / -yv)
            ys = max(ys, 0.0)
            for i in range(4):
                f[i] = min(max(thr_c + f[i] + ys * 0.5 * p[44 + i] * out_y, 0.0), 1.0)
            thr_out = thr_c
        for i in range(4):
            cmd[i] = wmax * math.sqrt(f[i]) if armed else 0.0
        # ---------------------------------------------------------- record
        if k % _REC_EVERY == 0 and j < n_rec:
            r = rec[j]
            r[0] = t
            for a in range(6):
                r[1 + a] = s[a]
            r[7], r[8], r[9] = roll, pitch, yaw
            r[10], r[11], r[12] = s[10], s[11], s[12]
            for a in range(4):
                r[13 + a] = s[13 + a]
            r[17], r[18], r[19] = wind[0], wind[1], wind[2]
            r[20], r[21], r[22] = roll_t, pitch_t, yaw_t
            r[23], r[24], r[25] = p_t, q_t, r_t
            for a in range(4):
                r[26 + a] = stick[a]
            r[30] = mode
            r[31] = 1.0 if armed else 0.0
            for a in range(4):
                r[32 + a] = f[a]
            r[36], r[37], r[38] = fb[0], fb[1], fb[2]
            r[39] = thr_out
            r[40] = alt_t
            r[41] = climb_t
            r[42] = thr_hover
            r[43], r[44], r[45] = out_r, out_p, out_y
            r[46] = 1.0 if landed else 0.0
            r[47], r[48] = roll_d, pitch_d
            r[49], r[50] = vn_t, ve_t
            r[51] = leg
            j += 1
        if k == n_steps:
            break
        # ---------------------------------------------------------- physics
        rk4_step(s, cmd, wind, p, dt, fb)
        if s[2] >= 0.0:
            s[2] = 0.0
            if s[5] > 0.0:
                s[5] = 0.0
            s[3] = 0.0  # ground friction
            s[4] = 0.0
            _, _, yg = _euler(s)
            _level(s, yg)
            s[10] = s[11] = s[12] = 0.0
    return rec[:j]


def fly(
    legs: list[Leg],
    *,
    airframe: Airframe,
    gains: Gains,
    atmosphere: Atmosphere,
    start: float,
    duration: float,
    origin: tuple[float, float] = (0.0, 0.0),
    heading: float = 0.0,
    excitation: np.ndarray | None = None,
    navigation_error: np.ndarray | None = None,
    gyro_bias: np.ndarray | None = None,
    gyro_noise: float = 0.003,
    accel_noise: float = 0.05,
    seed: int = 0,
) -> FlightRecord:
    """Fly one mission and return its 50 Hz record.

    Parameters
    ----------
    legs : list of Leg
        The mission (times relative to ``start``); the vehicle starts armed on the ground at
        the take-off point, level, heading ``heading``.
    airframe : Airframe
    gains : Gains
    atmosphere : Atmosphere
        Must cover ``start`` to ``start + duration``.
    start : float
        Time of the first record [s after local midnight].
    duration : float
        Length of the record [s].
    origin : tuple of float
        Take-off point [m east, m north of the campaign origin].
    heading : float
        Initial heading [rad from true north].
    excitation : ndarray, optional
        ``(n50, 4)`` stick excitation (roll, pitch, throttle, yaw; -1..1) at 50 Hz, or
        ``(n50, 5)`` with the pilot's horizontal hold as a fifth column (1: holds the
        position in ALT_HOLD, 0: lets go; default 1).
    navigation_error : ndarray, optional
        ``(n50, 9)`` errors of the autopilot's estimates at 50 Hz: position N, E, D [m],
        velocity N, E, D [m s-1], roll, pitch, yaw [rad].
    gyro_bias : ndarray, optional
        Gyro bias [rad s-1] (3).
    gyro_noise, accel_noise : float
        White noise of the gyro [rad s-1] and accelerometer [m s-2] at 400 Hz.
    seed : int

    Returns
    -------
    FlightRecord
    """
    n_steps = int(round(duration * _HZ))
    n50 = n_steps // _REC_EVERY + 1
    leg_array = np.array([[lg.height, lg.rate, lg.until, lg.mode] for lg in legs], dtype=float)
    given = np.zeros((n50, 4)) if excitation is None else np.asarray(excitation, float)
    if given.ndim != 2 or given.shape[1] not in (4, 5):
        raise ValueError("excitation needs 4 or 5 columns")
    exc = np.ones((given.shape[0], 5))  # the fifth column, the pilot's hold: on unless given
    exc[:, : given.shape[1]] = given
    nav = np.zeros((n50, 9)) if navigation_error is None else np.asarray(navigation_error, float)
    if exc.shape[0] < n50 or nav.shape[0] < n50:
        raise ValueError("excitation and navigation_error need one row per 50 Hz record")
    s0 = np.zeros(N_STATE)
    s0[6:10] = quaternion_from_euler(0.0, 0.0, heading)
    s0[13:17] = airframe.rotor_speed_min
    rec = _fly(
        s0,
        airframe.params_array(),
        gains.array(),
        leg_array,
        np.ascontiguousarray(exc),
        np.ascontiguousarray(nav),
        atmosphere.packed,
        float(origin[0]),
        float(origin[1]),
        float(start),
        airframe.hover_throttle,
        n_steps,
        int(seed) % (2**31),
        np.zeros(3) if gyro_bias is None else np.asarray(gyro_bias, float),
        float(gyro_noise),
        float(accel_noise),
    )
    return FlightRecord(data=rec, start=float(start), origin=(float(origin[0]), float(origin[1])))
