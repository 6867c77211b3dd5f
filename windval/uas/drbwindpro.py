"""The DRBWindPro wind estimator on plain arrays.

The array-level estimator :func:`drbwindpro` runs the wind-augmented Kalman filter
(optionally the RTS smoother) of the identified closed-loop models on a flight resampled
to a uniform time grid, scheduling the model by the smoothed climb rate. The baselines on
the same arrays are in :mod:`windval.uas.baselines`.

Equilibrium definitions (research notes 5.9): the attitude equilibrium is the descriptor's
``attitude_trim`` (calm-air level: zero unless calibrated), never a segment mean (that
would remove the mean-wind signal); the
horizontal velocity equilibrium is zero; the vertical output is ``VD + V_zeq`` of the
scheduled model; the heading reference is the first heading of the flight; the throttle
trim of each model segment is the median throttle of the segment (it only affects the
internal vertical wind, which is not published).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from windval.config.aircraft import Aircraft
from windval.contract import wind_speed_direction
from windval.errors import DataError, ModelError
from windval.uas.drag import wind_from_states
from windval.uas.kalman import (
    DiscreteSystem,
    ObserverNoise,
    estimation_system,
    initial_covariance,
    kalman_filter,
    one_blas_thread,
    q_w_for_time_constant,
    wind_t63,
)
from windval.uas.models import (
    augmented_model,
    linear_model,
    observability,
    static_inversion,
)
from windval.uas.result import (
    QC_FLAGS,
    WindEstimate,
    as_array,
    resolve_aircraft,
    rotate_to_heading,
    trimmed_attitude,
    trimmed_heading,
    unwrap_finite,
)
from windval.uas.schedule import (
    dilate,
    envelope_flags,
    grid_interval,
    moving_average,
    schedule_flight,
    switch_transients,
    translation_flags,
    velocity_gaps,
)
from windval.uas.uncertainty import (
    adaptive_random_error,
    error_model,
    estimate_error_fields,
    smoother_random_error,
    velocity_period,
    wind_errors,
)

__all__ = [
    "drbwindpro",
    "initial_state",
    "wind_process_noise",
    "unknown_input_flags",
    "STRUCTURE_LAG",
    "YAW_RATE_LIMIT",
]


YAW_RATE_LIMIT = np.radians(5.0)

#: Lag of the structure function that measures the wind variability, in wind time
#: constants (t63): long enough for the estimate's errors to decorrelate, short enough
#: to see the turbulence at the filter's own time scale.
STRUCTURE_LAG = 1.0


def unknown_input_flags(unknown: np.ndarray) -> tuple[np.ndarray, str | None]:
    """Where to set ``input_unknown``, and the note of a log without any command.

    A log that carries no commanded lean angle at all (a ROS bag, a DJI export) gets no bit
    (the measured attitude stands in for the command on every sample, and a bit on every
    sample would leave no estimate unflagged: the precedent of a log without velocity) but a
    note; a log whose commands are missing on some samples gets the bit there.

    Parameters
    ----------
    unknown : ndarray of bool
        Samples without a command.

    Returns
    -------
    mask : ndarray of bool
    note : str or None
    """
    unknown = np.asarray(unknown, bool)
    if unknown.size and unknown.all():
        return np.zeros_like(unknown), (
            "no commanded lean angle (roll, pitch or both) in the log: the measured attitude "
            "stands in for the missing command on every sample (QC bit input_unknown marks "
            "samples whose logged command is missing)"
        )
    return unknown, None


def wind_process_noise(
    aircraft: Aircraft,
    noise: ObserverNoise,
    dt: float,
    q_w: float | None,
    wind_time_constant: float | None,
    frame: Literal["heading", "body"] | None,
) -> float:
    if q_w is not None:
        if not q_w > 0:
            raise ModelError(f"q_w must be positive, got {q_w}")
        return float(q_w)
    obs = aircraft.observer
    if wind_time_constant is None and obs.wind_psd is not None:
        return obs.wind_psd.si({"m": 2, "s": -3})
    t63 = wind_time_constant if wind_time_constant is not None else obs.wind_time_constant.si()
    ref_rate = min(aircraft.ascent_rates)
    aug = augmented_model(linear_model(aircraft, ref_rate, frame=frame), "reduced")
    return q_w_for_time_constant(aug, noise, t63, dt, axis="x")


@one_blas_thread()
def drbwindpro(
    aircraft: Aircraft | str,
    time: np.ndarray,
    roll: np.ndarray,
    pitch: np.ndarray,
    yaw: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    r: np.ndarray,
    vn: np.ndarray,
    ve: np.ndarray,
    vd: np.ndarray,
    *,
    d_roll: np.ndarray | None = None,
    d_pitch: np.ndarray | None = None,
    throttle: np.ndarray | None = None,
    d_yaw: np.ndarray | None = None,
    climb_rate: np.ndarray | None = None,
    wind_time_constant: float | None = None,
    q_w: float | None = None,
    smooth: bool = False,
    frame: Literal["heading", "body"] | None = None,
    fixed_ascent_rate: float | None = None,
    init_window: float = 1.0,
    initial_wind_sigma: float | None = None,
    uncertainty_window: float = 120.0,
) -> WindEstimate:
    """DRBWindPro: wind from multirotor motion with the identified closed-loop models.

    The 12-state wind-augmented model without position states (research notes 1.4,
    5.11) is filtered on the uniform grid of ``time``; GPS velocity may be missing
    (NaN), e.g. 5 Hz fixes on a 10 Hz grid or gaps.  The model of the nearest ascent
    rate to the smoothed climb rate is used (with hysteresis); the state and covariance
    carry across switches.  Measured velocities are rotated into the heading frame with
    each sample's heading and the wind back with the same heading.

    Parameters
    ----------
    aircraft : Aircraft or str
        Descriptor or descriptor name.
    time : array_like
        Uniform time grid (s).
    roll, pitch, yaw : array_like
        Attitude (rad); yaw from true north, clockwise.
    p, q, r : array_like
        Body rates (rad/s).
    vn, ve, vd : array_like
        Inertial velocity north, east, down (m/s); NaN where missing.
    d_roll, d_pitch : array_like, optional
        Commanded lean angles (rad, ArduPilot ATT.DesRoll/DesPitch).  If None (or NaN)
        the measured (trimmed) attitude stands in for the command and the sample is flagged
        ``input_unknown``: the autopilot tracks its command, and zero instead would make a
        closed-loop model read the wind low.  The descriptor's
        ``attitude_trim`` is removed from them as from the measured attitude: the
        autopilot's attitude controller holds its own (level-error carrying) estimate on
        the command, so a trim removed from one and not the other is a steady
        command-attitude offset that the closed-loop model reads as wind (docs/estimator.md,
        hover accuracy).
    throttle : array_like, optional
        Normalised throttle stick (-1..1); the trim (median per model segment) is
        removed.  None: zero (affects only the internal vertical wind).
    d_yaw : array_like, optional
        Normalised yaw stick; None: zero.
    climb_rate : array_like, optional
        Climb rate for scheduling (m/s, positive up); default ``-vd``.  It is smoothed
        with the descriptor's ``climb_rate_smoothing``.
    wind_time_constant : float, optional
        t63 (s) of the wind estimate (hover model, longitudinal axis); default from the
        descriptor.  Ignored if ``q_w`` is given.
    q_w : float, optional
        Wind random-walk PSD ((m/s)^2/s), overriding the time constant.
    smooth : bool, default False
        Return the RTS-smoothed wind (non-causal; lower noise, no lag).
    frame : {"heading", "body"}, optional
        Velocity-state frame of the models; default from the descriptor.
    fixed_ascent_rate : float, optional
        Use only the model of this rate (no scheduling).
    init_window : float, default 1
        The wind is initialised by the static inversion of the mean of the first
        ``init_window`` seconds of valid data.
    initial_wind_sigma : float, optional
        Inflate the initial wind standard deviation (m/s); default from the descriptor,
        else the steady-state covariance.
    uncertainty_window : float, default 120
        Window (s) over which the local wind variability is estimated for the random
        error (:mod:`windval.uas.uncertainty`).

    Returns
    -------
    WindEstimate
        With a calibrated descriptor (``tilt_calibration.residual_sigma`` and
        ``average_s``), the random error includes the calibration's window scatter about
        its steady relation, correlated over its window (as the steady inversion's).

    Raises
    ------
    windval.errors.DataError
        Inconsistent or non-uniform arrays, no valid data.
    windval.errors.ModelError
        An unobservable model, an impossible time constant.
    """
    ac = resolve_aircraft(aircraft)
    time = as_array("time", time, None)
    n = len(time)
    arrays = {
        name: as_array(name, v, n)
        for name, v in dict(
            roll=roll, pitch=pitch, yaw=yaw, p=p, q=q, r=r, vn=vn, ve=ve, vd=vd
        ).items()
    }
    dt = grid_interval(time)
    noise = ObserverNoise.from_aircraft(ac)
    climb = -arrays["vd"] if climb_rate is None else as_array("climb_rate", climb_rate, n)
    rates, idx, climb_s = schedule_flight(ac, dt, climb, fixed_ascent_rate)
    used = np.unique(idx)
    qw = wind_process_noise(ac, noise, dt, q_w, wind_time_constant, frame)

    # -- systems per used model -----------------------------------------------------------
    systems: list[DiscreteSystem] = []
    augs = []
    t63: dict[float, tuple[float, float]] = {}
    local = np.empty(len(rates), dtype=np.int64)
    for j, i in enumerate(used):
        aug = augmented_model(linear_model(ac, float(rates[i]), frame=frame), "reduced")
        observability(aug, require=True)
        sysd = estimation_system(aug, noise, qw).discretize(dt)
        systems.append(sysd)
        augs.append(aug)
        t63[float(rates[i])] = (wind_t63(sysd, aug, "x"), wind_t63(sysd, aug, "y"))
        local[i] = j
    mi = local[idx]
    v_zeq = rates[idx]

    # -- measurements -----------------------------------------------------------------
    psi = trimmed_heading(ac, arrays["yaw"])
    yaw_ok = np.isfinite(psi)
    if not yaw_ok.any():
        raise DataError("no valid heading (yaw)")
    unwrapped = unwrap_finite(psi)
    psi_ref = unwrapped[np.flatnonzero(yaw_ok)[0]]
    vx, vy = rotate_to_heading(arrays["vn"], arrays["ve"], psi)
    roll_t, pitch_t = trimmed_attitude(ac, arrays["roll"], arrays["pitch"])
    z = np.column_stack([
        roll_t, pitch_t, unwrapped - psi_ref, vx, vy,
        arrays["vd"] + v_zeq, arrays["p"], arrays["q"], arrays["r"],
    ])  # fmt: skip

    # -- inputs -------------------------------------------------------------------------
    unknown = np.zeros(n, bool)
    u = np.zeros((n, 4))
    commands = [None if v is None else as_array(name, v, n) for name, v in (
        ("d_roll", d_roll), ("d_pitch", d_pitch))]  # fmt: skip
    # the autopilot flies its own attitude estimate onto the commanded lean, so the commands
    # carry the same level error as the measured attitude: trim them alike (each on its own
    # when only one is logged)
    zero = np.zeros(n)
    trimmed = trimmed_attitude(
        ac,
        zero if commands[0] is None else commands[0],
        zero if commands[1] is None else commands[1],
    )
    commands = [None if c is None else t for c, t in zip(commands, trimmed, strict=True)]
    # where no command is known, the measured attitude stands in for it: the autopilot
    # tracks its command, and a closed-loop model given zero instead reads the wind 1-3 m/s
    # low (the twin: docs/estimator.md, "Logs without commands")
    for col, (a, att) in enumerate(zip(commands, (roll_t, pitch_t), strict=True)):
        stand_in = np.where(np.isfinite(att), att, 0.0)
        if a is None:
            unknown[:] = True
            u[:, col] = stand_in
        else:
            bad = ~np.isfinite(a)
            unknown |= bad
            u[:, col] = np.where(bad, stand_in, a)
    if throttle is not None:
        thr = as_array("throttle", throttle, n)
        for j in range(len(systems)):
            sel = mi == j
            # trim = median of each contiguous run of the same model
            edges = np.flatnonzero(np.diff(np.concatenate([[0], sel.astype(int), [0]])))
            for a0, a1 in zip(edges[::2], edges[1::2], strict=True):
                seg = thr[a0:a1]
                trim = np.nanmedian(seg) if np.isfinite(seg).any() else 0.0
                u[a0:a1, 2] = np.where(np.isfinite(seg), seg - trim, 0.0)
    if d_yaw is not None:
        yv = as_array("d_yaw", d_yaw, n)
        u[:, 3] = np.where(np.isfinite(yv), yv, 0.0)
    u = _delayed_inputs(u, time, augs, mi)

    # -- initial state: static inversion of the first valid second ------------------------
    x0 = initial_state(augs[mi[0]], z, u, dt, init_window)
    sigma0 = initial_wind_sigma
    if sigma0 is None and ac.observer.initial_wind_sigma is not None:
        sigma0 = ac.observer.initial_wind_sigma.si()
    p0 = None
    wind_idx = list(augs[0].wind_states)
    if sigma0 is not None:
        p0 = initial_covariance(systems, z, mi)
        for w in wind_idx:
            p0[w, w] = max(p0[w, w], sigma0**2)

    res = kalman_filter(
        systems, z, u, model_index=mi, x0=x0, P0=p0, smooth=smooth, cov_states=wind_idx[:2]
    )
    xs = res.x_smooth if smooth else res.x
    cov = res.cov_smooth if smooth else res.cov
    assert xs is not None and cov is not None
    # the drag's growth with airspeed, which the linear models lack (windval.uas.drag)
    wn, we, drag = wind_from_states(ac, rates, idx, xs, augs[0].state_names, psi)
    speed, direction = wind_speed_direction(wn, we)
    # -- random error adapted to the wind variability; systematic error ------------------
    have_v = np.isfinite(vx) & np.isfinite(vy)
    period = velocity_period(have_v)
    t63_max = max(max(v) for v in t63.values())
    lag = int(np.ceil(STRUCTURE_LAG * t63_max / dt))
    models = [
        error_model(sysd, aug, noise, period, lag=lag)
        for sysd, aug in zip(systems, augs, strict=True)
    ]
    last = np.maximum.accumulate(np.where(have_v, np.arange(n), -1))
    phase = np.where(last >= 0, np.arange(n) - last, 0)
    wind_xy = {"x": res.x[:, wind_idx[0]], "y": res.x[:, wind_idx[1]]}
    rnd = adaptive_random_error(models, mi, wind_xy, phase, dt, window=uncertainty_window)
    var_xy = np.stack([rnd["var"]["x"], rnd["var"]["y"]], axis=-1)
    wx_i, wy_i = wind_idx[0], wind_idx[1]
    model_var = np.stack([res.var[:, wx_i], res.var[:, wy_i]], axis=-1)
    gap_now = (np.arange(n) - last) > period
    var_xy[gap_now] = np.maximum(var_xy[gap_now], model_var[gap_now])
    if smooth:
        assert res.var_smooth is not None
        exact = smoother_random_error(
            systems, augs, noise, mi, np.isfinite(z), rnd["q"],
            initial_covariance(systems, z, mi) if p0 is None else p0,
        )  # fmt: skip
        smoothed = np.stack([exact["x"], exact["y"]], axis=-1)
        # in gaps the smoother's own covariance (it interpolates across them)
        smooth_model = np.stack([res.var_smooth[:, wx_i], res.var_smooth[:, wy_i]], -1)
        var_xy = np.where(gap_now[:, None], np.maximum(smoothed, smooth_model), smoothed)
    err = wind_errors(
        ac, wn=wn, we=we, psi=psi, var_xy=var_xy,
        tau_xy=(rnd["tau"]["x"] * dt, rnd["tau"]["y"] * dt),
        sigma_psi=noise.measurement_sigma["psi"], dt=dt,
        rates=rates[used], model_index=mi, theta=xs[:, 1], phi=xs[:, 0], drag=drag,
    )  # fmt: skip

    # -- quality flags ------------------------------------------------------------------
    qc = envelope_flags(ac, climb_s, arrays["roll"], arrays["pitch"])
    factor = ac.observer.switch_transient
    trans = switch_transients(idx, rates, t63, factor, dt)
    qc[trans] |= QC_FLAGS["model_switch_transient"]
    unknown, input_note = unknown_input_flags(unknown)
    qc[unknown] |= QC_FLAGS["input_unknown"]
    qc[velocity_gaps(np.isfinite(vx) & np.isfinite(vy), dt)] |= QC_FLAGS["velocity_gap"]
    yaw_rate = np.abs(moving_average(arrays["r"], max(1, int(round(1.0 / dt))) | 1))
    span = int(np.ceil(factor * max(max(v) for v in t63.values()) / dt))
    qc[dilate(np.nan_to_num(yaw_rate) > YAW_RATE_LIMIT, span)] |= QC_FLAGS["heading_change"]
    qc[translation_flags(ac, arrays["vn"], arrays["ve"], span, dt)] |= QC_FLAGS["translation"]
    bad_heading = ~yaw_ok
    wn[bad_heading] = we[bad_heading] = np.nan

    return WindEstimate(
        time=time,
        eastward_wind=we,
        northward_wind=wn,
        wind_speed=speed,
        wind_from_direction=direction,
        ascent_rate_model=v_zeq.astype(float),
        climb_rate=climb_s,
        qc=qc,
        method="drbwindpro-smoothed" if smooth else "drbwindpro",
        **estimate_error_fields(err),
        wind_random_walk_psd_estimate=0.5 * (rnd["q"]["x"] + rnd["q"]["y"]),
        q_w=qw,
        wind_time_constant=t63,
        states=xs,
        state_names=augs[0].state_names,
        info={
            "switches": int(np.count_nonzero(np.diff(idx))),
            "systematic_notes": err["notes"],
            "input_note": input_note,
            **res.info,
        },
    )


#: Dead-time parameter of each input column.
_LAGS = ("tau_roll", "tau_pitch", "tau_plunge", "tau_yaw")


def _delayed_inputs(u: np.ndarray, time: np.ndarray, augs: list, mi: np.ndarray) -> np.ndarray:
    """Inputs delayed by the models' command dead times (linear interpolation)."""
    out = u.copy()
    for j, aug in enumerate(augs):
        sel = mi == j
        for col, name in enumerate(_LAGS):
            tau = float(aug.base.parameters.get(name, 0.0))
            if tau != 0.0 and sel.any():
                out[sel, col] = np.interp(time[sel] - tau, time, u[:, col])
    return out


def initial_state(
    aug: object, z: np.ndarray, u: np.ndarray, dt: float, window: float
) -> np.ndarray:
    """Static inversion of the mean of the first valid ``window`` seconds."""
    n = len(z)
    att_ok = np.all(np.isfinite(z[:, [0, 1, 2, 6, 7, 8]]), axis=1)
    vel_ok = np.all(np.isfinite(z[:, 3:6]), axis=1)
    ok = np.flatnonzero(att_ok & vel_ok)
    if ok.size == 0:
        raise DataError("no sample with attitude, rates and velocity to start the filter")
    first = ok[0]
    last = first + max(1, int(round(window / dt)))
    sel = np.arange(first, min(last, n))
    zz = z[sel]
    mean = np.array([np.nanmean(zz[:, j]) for j in range(zz.shape[1])])
    du = u[sel].mean(axis=0)
    model = aug.base  # type: ignore[attr-defined]
    phi, theta, psi, vx, vy, vz, pr, qr, rr = mean
    wx, wy, wz = static_inversion(model, theta, phi, vx, vy, vz, du[2])
    x0 = np.zeros(12)
    x0[:9] = [phi, theta, psi, vx - wx, vy - wy, vz - float(wz), pr, qr, rr]
    x0[9:] = [wx, wy, wz]
    return x0
