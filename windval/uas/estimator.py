"""The DRBWindPro wind estimator and its baselines, on plain arrays.

:func:`estimate_wind` runs the wind-augmented Kalman filter (optionally the RTS
smoother) of the identified closed-loop models on a flight resampled to a uniform time
grid, scheduling the model by the smoothed climb rate.  :func:`steady_inversion`,
:func:`tilt_method` and :func:`ekf_wind` are baselines on the same arrays.

Conventions of every result: ``eastward_wind`` / ``northward_wind`` are the velocity
of the air over ground towards east / north (CF), ``wind_from_direction`` is where the
wind comes from, degrees clockwise from true north, ``wind_speed`` in m/s.

Equilibrium definitions (research notes 5.9): the attitude equilibrium is zero
(calm-air level), never a segment mean (that would remove the mean-wind signal); the
horizontal velocity equilibrium is zero; the vertical output is ``VD + V_zeq`` of the
scheduled model; the heading reference is the first heading of the flight; the throttle
trim of each model segment is the median throttle of the segment (it only affects the
internal vertical wind, which is not published).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from windval.errors import DataError, ModelError
from windval.schema import wind_speed_direction
from windval.uas.aircraft import Aircraft, TiltCalibration, load_aircraft
from windval.uas.models import (
    augmented_model,
    linear_model,
    observability,
    static_inversion,
)
from windval.uas.observer import (
    DiscreteSystem,
    ObserverNoise,
    estimation_system,
    initial_covariance,
    kalman_filter,
    q_w_for_time_constant,
    wind_t63,
)

__all__ = [
    "QC_FLAGS",
    "CF_ATTRIBUTES",
    "WindEstimate",
    "estimate_wind",
    "steady_inversion",
    "tilt_method",
    "ekf_wind",
    "wind_speed_direction",
    "smooth_climb_rate",
    "schedule_models",
]

#: QC bits of :attr:`WindEstimate.qc` (flag_masks / flag_meanings).
QC_FLAGS: dict[str, int] = {
    "outside_envelope": 1,
    "tilt_beyond_linear_range": 2,
    "model_switch_transient": 4,
    "input_unknown": 8,
    "velocity_gap": 16,
    "heading_change": 32,
}
_QC_DESCRIPTIONS = {
    "outside_envelope": "smoothed climb rate outside the identified envelope "
    "(descent or climb above the fastest model); nearest model used",
    "tilt_beyond_linear_range": "tilt larger than the linear range of the models",
    "model_switch_transient": "within a few wind time constants after a model switch",
    "input_unknown": "commanded lean angle unknown; zero input used",
    "velocity_gap": "no GPS velocity for more than one second: wind is predicted only",
    "heading_change": "yaw rate above 5 deg/s (or shortly after): heading-frame wind lags",
}

#: CF attributes of the outputs, for the dataset wrapper.
CF_ATTRIBUTES: dict[str, dict[str, str]] = {
    "eastward_wind": {"standard_name": "eastward_wind", "units": "m s-1"},
    "northward_wind": {"standard_name": "northward_wind", "units": "m s-1"},
    "eastward_wind_standard_error": {
        "standard_name": "eastward_wind standard_error",
        "units": "m s-1",
    },
    "northward_wind_standard_error": {
        "standard_name": "northward_wind standard_error",
        "units": "m s-1",
    },
    "wind_speed": {"standard_name": "wind_speed", "units": "m s-1"},
    "wind_speed_standard_error": {"standard_name": "wind_speed standard_error", "units": "m s-1"},
    "wind_from_direction": {"standard_name": "wind_from_direction", "units": "degree"},
    "wind_from_direction_standard_error": {
        "standard_name": "wind_from_direction standard_error",
        "units": "degree",
    },
    "ascent_rate_model": {
        "long_name": "equilibrium ascent rate of the model used",
        "units": "m s-1",
    },
    "climb_rate": {"long_name": "smoothed climb rate used for model scheduling", "units": "m s-1"},
    "qc": {
        "long_name": "quality flags of the UAS wind estimate",
        "flag_masks": ", ".join(str(v) for v in QC_FLAGS.values()),
        "flag_meanings": " ".join(QC_FLAGS),
    },
}

_YAW_RATE_LIMIT = np.radians(5.0)
_VELOCITY_GAP_S = 1.0


@dataclass
class WindEstimate:
    """Wind on the input time grid (see the module docstring for conventions).

    Attributes
    ----------
    time : ndarray
        The input time (s).
    eastward_wind, northward_wind : ndarray
        m/s (moving towards east / north).
    eastward_wind_standard_error, northward_wind_standard_error : ndarray or None
        One-sigma errors from the filter (or smoother) covariance; None for baselines
        without a covariance.
    wind_speed, wind_from_direction : ndarray
        m/s and degrees (from, clockwise from north; NaN at zero speed).
    wind_speed_standard_error, wind_from_direction_standard_error : ndarray or None
        Linearised from the covariance (m/s, degrees).
    ascent_rate_model : ndarray
        Ascent rate of the model used per sample (m/s; NaN where none).
    climb_rate : ndarray
        Smoothed climb rate used for scheduling (m/s).
    qc : ndarray of uint8
        Bit flags, see :data:`QC_FLAGS`.
    method : str
        ``"drbwindpro"``, ``"drbwindpro-smoothed"``, ``"steady_inversion"``,
        ``"tilt"`` or ``"ekf"``.
    q_w : float or None
        Wind random-walk PSD used ((m/s)^2/s).
    wind_time_constant : dict
        t63 (s) of the wind estimate per model rate, ``{rate: (t63_x, t63_y)}``.
    states : ndarray or None
        Filter states (N, 12) ``[phi theta psi u v w p q r Wx Wy Wz]`` (heading frame).
    state_names : tuple of str
    info : dict
        Diagnostics (filter blocks, switches, ...).
    """

    time: np.ndarray
    eastward_wind: np.ndarray
    northward_wind: np.ndarray
    wind_speed: np.ndarray
    wind_from_direction: np.ndarray
    ascent_rate_model: np.ndarray
    climb_rate: np.ndarray
    qc: np.ndarray
    method: str
    eastward_wind_standard_error: np.ndarray | None = None
    northward_wind_standard_error: np.ndarray | None = None
    wind_speed_standard_error: np.ndarray | None = None
    wind_from_direction_standard_error: np.ndarray | None = None
    q_w: float | None = None
    wind_time_constant: dict[float, tuple[float, float]] = field(default_factory=dict)
    states: np.ndarray | None = None
    state_names: tuple[str, ...] = ()
    info: dict = field(default_factory=dict)

    def flag(self, name: str) -> np.ndarray:
        """Boolean array of one QC flag."""
        return (self.qc & QC_FLAGS[name]) != 0

    def as_dict(self) -> dict[str, np.ndarray]:
        """The per-sample output arrays by CF-style variable name."""
        return {k: getattr(self, k) for k in CF_ATTRIBUTES if getattr(self, k, None) is not None}


# ---------------------------------------------------------------------------------------
# helpers


def _speed_direction_se(
    wn: np.ndarray, we: np.ndarray, cov: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Linearised SE of speed (m/s) and direction (deg); cov is (N, 2, 2) in (N, E)."""
    u2 = wn**2 + we**2
    with np.errstate(invalid="ignore", divide="ignore"):
        var_s = (wn**2 * cov[:, 0, 0] + we**2 * cov[:, 1, 1] + 2 * wn * we * cov[:, 0, 1]) / u2
        var_d = (we**2 * cov[:, 0, 0] + wn**2 * cov[:, 1, 1] - 2 * wn * we * cov[:, 0, 1]) / u2**2
    return np.sqrt(np.maximum(var_s, 0)), np.degrees(np.sqrt(np.maximum(var_d, 0)))


def _moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred NaN-aware moving average over n samples (odd)."""
    n = min(n, x.size if x.size % 2 else x.size - 1)  # a kernel longer than x breaks "same"
    if n <= 1:
        return x.copy()
    valid = np.isfinite(x)
    xv = np.where(valid, x, 0.0)
    k = np.ones(n)
    num = np.convolve(xv, k, mode="same")
    den = np.convolve(valid.astype(float), k, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, np.nan)


def smooth_climb_rate(climb_rate: np.ndarray, dt: float, window: float) -> np.ndarray:
    """Centred, NaN-aware moving average of the climb rate.

    Parameters
    ----------
    climb_rate : array_like
        Climb rate (m/s, positive up); NaN where unknown.
    dt : float
        Grid interval (s).
    window : float
        Averaging window (s).

    Returns
    -------
    ndarray
        Smoothed climb rate; gaps are bridged by linear interpolation first.
    """
    c = np.asarray(climb_rate, float)
    valid = np.isfinite(c)
    if not valid.any():
        raise DataError("no valid climb rate (vertical velocity) to schedule the models")
    if not valid.all():
        idx = np.arange(len(c))
        c = np.interp(idx, idx[valid], c[valid])
    n = max(1, int(round(window / dt)))
    return _moving_average(c, n | 1)


def schedule_models(climb_rate: np.ndarray, rates: np.ndarray, hysteresis: float) -> np.ndarray:
    """Nearest-rate model index with hysteresis.

    A switch from model ``i`` to a neighbour happens only once the climb rate is more
    than ``hysteresis`` past the midpoint between the two model rates; the first sample
    takes the nearest model.

    Parameters
    ----------
    climb_rate : ndarray
        Smoothed climb rate (m/s).
    rates : ndarray
        Model ascent rates, sorted ascending (m/s).
    hysteresis : float
        Dead band beyond each midpoint (m/s).

    Returns
    -------
    ndarray of int
        Index into ``rates`` per sample.
    """
    rates = np.asarray(rates, float)
    c = np.asarray(climb_rate, float)
    n = len(c)
    if len(rates) == 1:
        return np.zeros(n, dtype=np.int64)
    mids = 0.5 * (rates[1:] + rates[:-1])
    lo = np.searchsorted(mids + hysteresis, c, side="left")  # lowest level allowed
    hi = np.searchsorted(mids - hysteresis, c, side="right")  # highest level allowed
    out = np.empty(n, dtype=np.int64)
    level = int(np.searchsorted(mids, c[0]))
    k = 0
    while k < n:
        # run until the current level leaves the allowed band
        bad = np.flatnonzero((lo[k:] > level) | (hi[k:] < level))
        stop = n if bad.size == 0 else k + int(bad[0])
        out[k:stop] = level
        if stop < n:
            level = int(np.clip(level, lo[stop], hi[stop]))
        k = stop
    return out


def _dilate(mask: np.ndarray, n_after: int) -> np.ndarray:
    """Extend each True by n_after samples forward."""
    if n_after <= 0 or not mask.any():
        return mask.copy()
    starts = np.concatenate([[0], np.cumsum(mask)])
    idx = np.arange(len(mask))
    lo = np.maximum(idx - n_after, 0)
    return (starts[idx + 1] - starts[lo]) > 0


def _as_array(name: str, v: object, n: int | None) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim != 1:
        raise DataError(f"{name} must be one-dimensional")
    if n is not None and len(a) != n:
        raise DataError(f"{name} has {len(a)} samples, expected {n}")
    return a


def _grid_interval(time: np.ndarray) -> float:
    if len(time) < 2:
        raise DataError("need at least two samples")
    d = np.diff(time)
    dt = float(np.median(d))
    if not dt > 0 or np.any(np.abs(d - dt) > 1e-6 * max(1.0, abs(dt)) + 1e-9):
        raise DataError("time must be a uniform, increasing grid (resample first)")
    return dt


def _rotate_to_heading(
    vn: np.ndarray, ve: np.ndarray, psi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(psi), np.sin(psi)
    return c * vn + s * ve, -s * vn + c * ve


def _rotate_to_ned(
    wx: np.ndarray, wy: np.ndarray, psi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(psi), np.sin(psi)
    return c * wx - s * wy, s * wx + c * wy


def _resolve(aircraft: Aircraft | str) -> Aircraft:
    return aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)


def _schedule(
    aircraft: Aircraft,
    dt: float,
    climb: np.ndarray,
    fixed_ascent_rate: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sorted rates, model index per sample, smoothed climb)."""
    rates = np.array(sorted(aircraft.ascent_rates))
    obs = aircraft.observer
    smoothed = smooth_climb_rate(climb, dt, obs.climb_rate_smoothing.si())
    if fixed_ascent_rate is not None:
        i = int(np.argmin(np.abs(rates - fixed_ascent_rate)))
        if abs(rates[i] - fixed_ascent_rate) > 1e-6:
            raise ModelError(
                f"no model at ascent rate {fixed_ascent_rate} m/s (available {list(rates)})"
            )
        return rates, np.full(len(climb), i, dtype=np.int64), smoothed
    idx = schedule_models(smoothed, rates, obs.schedule_hysteresis.si())
    return rates, idx, smoothed


def _envelope_flags(
    aircraft: Aircraft, climb: np.ndarray, roll: np.ndarray, pitch: np.ndarray
) -> np.ndarray:
    env = aircraft.envelope
    qc = np.zeros(len(climb), dtype=np.uint8)
    out = (climb < env.climb_rate_min.si()) | (climb > env.climb_rate_max.si())
    qc[out] |= QC_FLAGS["outside_envelope"]
    with np.errstate(invalid="ignore"):
        tilt = np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))
        qc[tilt > env.max_tilt.si({})] |= QC_FLAGS["tilt_beyond_linear_range"]
    return qc


# ---------------------------------------------------------------------------------------
# DRBWindPro


def _q_w(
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


def estimate_wind(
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
        the input is taken as zero and flagged ``input_unknown``; the mean wind moves
        by less than about 1 % (notes 4.4), only the fast dynamics suffer.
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

    Returns
    -------
    WindEstimate

    Raises
    ------
    windval.errors.DataError
        Inconsistent or non-uniform arrays, no valid data.
    windval.errors.ModelError
        An unobservable model, an impossible time constant.
    """
    ac = _resolve(aircraft)
    time = _as_array("time", time, None)
    n = len(time)
    arrays = {
        name: _as_array(name, v, n)
        for name, v in dict(
            roll=roll, pitch=pitch, yaw=yaw, p=p, q=q, r=r, vn=vn, ve=ve, vd=vd
        ).items()
    }
    dt = _grid_interval(time)
    noise = ObserverNoise.from_aircraft(ac)
    climb = -arrays["vd"] if climb_rate is None else _as_array("climb_rate", climb_rate, n)
    rates, idx, climb_s = _schedule(ac, dt, climb, fixed_ascent_rate)
    used = np.unique(idx)
    qw = _q_w(ac, noise, dt, q_w, wind_time_constant, frame)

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
    psi = arrays["yaw"]
    yaw_ok = np.isfinite(psi)
    if not yaw_ok.any():
        raise DataError("no valid heading (yaw)")
    unwrapped = np.full(n, np.nan)
    unwrapped[yaw_ok] = np.unwrap(psi[yaw_ok])
    psi_ref = unwrapped[np.flatnonzero(yaw_ok)[0]]
    vx, vy = _rotate_to_heading(arrays["vn"], arrays["ve"], psi)
    z = np.column_stack([
        arrays["roll"], arrays["pitch"], unwrapped - psi_ref, vx, vy,
        arrays["vd"] + v_zeq, arrays["p"], arrays["q"], arrays["r"],
    ])  # fmt: skip

    # -- inputs -------------------------------------------------------------------------
    unknown = np.zeros(n, bool)
    u = np.zeros((n, 4))
    for col, (name, v) in enumerate((("d_roll", d_roll), ("d_pitch", d_pitch))):
        if v is None:
            unknown[:] = True
        else:
            a = _as_array(name, v, n)
            bad = ~np.isfinite(a)
            unknown |= bad
            u[:, col] = np.where(bad, 0.0, a)
    if throttle is not None:
        thr = _as_array("throttle", throttle, n)
        for j in range(len(systems)):
            sel = mi == j
            # trim = median of each contiguous run of the same model
            edges = np.flatnonzero(np.diff(np.concatenate([[0], sel.astype(int), [0]])))
            for a0, a1 in zip(edges[::2], edges[1::2], strict=True):
                seg = thr[a0:a1]
                trim = np.nanmedian(seg) if np.isfinite(seg).any() else 0.0
                u[a0:a1, 2] = np.where(np.isfinite(seg), seg - trim, 0.0)
    if d_yaw is not None:
        yv = _as_array("d_yaw", d_yaw, n)
        u[:, 3] = np.where(np.isfinite(yv), yv, 0.0)

    # -- initial state: static inversion of the first valid second ------------------------
    x0 = _initial_state(augs[mi[0]], z, u, dt, init_window)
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
    wx, wy = xs[:, wind_idx[0]], xs[:, wind_idx[1]]
    wn, we = _rotate_to_ned(wx, wy, psi)
    c, s = np.cos(psi), np.sin(psi)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (N, 2, 2): NE <- xy
    cov_ne = rot @ cov @ rot.transpose(0, 2, 1)
    speed, direction = wind_speed_direction(wn, we)
    se_speed, se_dir = _speed_direction_se(wn, we, cov_ne)

    # -- quality flags ------------------------------------------------------------------
    qc = _envelope_flags(ac, climb_s, arrays["roll"], arrays["pitch"])
    switch = np.flatnonzero(np.diff(idx)) + 1
    trans = np.zeros(n, bool)
    factor = ac.observer.switch_transient
    for k in switch:
        span = int(np.ceil(factor * max(t63[float(rates[idx[k]])]) / dt))
        trans[k : k + span] = True
    qc[trans] |= QC_FLAGS["model_switch_transient"]
    qc[unknown] |= QC_FLAGS["input_unknown"]
    have_v = np.isfinite(vx) & np.isfinite(vy)
    last = np.maximum.accumulate(np.where(have_v, np.arange(n), -1))
    gap = (last < 0) | ((np.arange(n) - last) * dt > _VELOCITY_GAP_S)
    qc[gap] |= QC_FLAGS["velocity_gap"]
    yaw_rate = np.abs(_moving_average(arrays["r"], max(1, int(round(1.0 / dt))) | 1))
    span = int(np.ceil(factor * max(max(v) for v in t63.values()) / dt))
    qc[_dilate(np.nan_to_num(yaw_rate) > _YAW_RATE_LIMIT, span)] |= QC_FLAGS["heading_change"]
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
        eastward_wind_standard_error=np.sqrt(cov_ne[:, 1, 1]),
        northward_wind_standard_error=np.sqrt(cov_ne[:, 0, 0]),
        wind_speed_standard_error=se_speed,
        wind_from_direction_standard_error=se_dir,
        q_w=qw,
        wind_time_constant=t63,
        states=xs,
        state_names=augs[0].state_names,
        info={"switches": len(switch), **res.info},
    )


def _initial_state(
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


# ---------------------------------------------------------------------------------------
# baselines


def steady_inversion(
    aircraft: Aircraft | str,
    time: np.ndarray,
    roll: np.ndarray,
    pitch: np.ndarray,
    yaw: np.ndarray,
    vn: np.ndarray,
    ve: np.ndarray,
    vd: np.ndarray | None = None,
    *,
    climb_rate: np.ndarray | None = None,
    frame: Literal["heading", "body"] | None = None,
    fixed_ascent_rate: float | None = None,
) -> WindEstimate:
    """Steady-state inversion of the same models, sample by sample (notes 1.6).

    ``Wx = Vx + k_x*theta``, ``Wy = Vy + k_y*phi`` in the heading frame, with the gains
    of the scheduled model, rotated to east/north with each sample's heading.  Samples
    without a GPS velocity give NaN (average afterwards).

    Parameters
    ----------
    aircraft : Aircraft or str
    time : array_like
        Uniform grid (s).
    roll, pitch, yaw : array_like
        Attitude (rad).
    vn, ve : array_like
        Inertial velocity (m/s; NaN where missing).
    vd : array_like, optional
        Down velocity (m/s) for scheduling when ``climb_rate`` is not given.
    climb_rate : array_like, optional
        Climb rate (m/s, up) for scheduling.
    frame : {"heading", "body"}, optional
    fixed_ascent_rate : float, optional
        Use one model only.

    Returns
    -------
    WindEstimate
        Without standard errors.
    """
    ac = _resolve(aircraft)
    time = _as_array("time", time, None)
    n = len(time)
    roll, pitch, yaw = (
        _as_array(k, v, n) for k, v in (("roll", roll), ("pitch", pitch), ("yaw", yaw))
    )
    vn, ve = _as_array("vn", vn, n), _as_array("ve", ve, n)
    dt = _grid_interval(time)
    if climb_rate is not None:
        climb = _as_array("climb_rate", climb_rate, n)
    elif vd is not None:
        climb = -_as_array("vd", vd, n)
    elif fixed_ascent_rate is not None:
        climb = np.full(n, fixed_ascent_rate)
    else:
        raise DataError("steady_inversion needs vd or climb_rate to choose the model")
    rates, idx, climb_s = _schedule(ac, dt, climb, fixed_ascent_rate)
    vx, vy = _rotate_to_heading(vn, ve, yaw)
    wx = np.full(n, np.nan)
    wy = np.full(n, np.nan)
    for i in np.unique(idx):
        sel = idx == i
        model = linear_model(ac, float(rates[i]), frame=frame)
        wx[sel], wy[sel], _ = static_inversion(model, pitch[sel], roll[sel], vx[sel], vy[sel])
    wn, we = _rotate_to_ned(wx, wy, yaw)
    speed, direction = wind_speed_direction(wn, we)
    return WindEstimate(
        time=time,
        eastward_wind=we,
        northward_wind=wn,
        wind_speed=speed,
        wind_from_direction=direction,
        ascent_rate_model=rates[idx].astype(float),
        climb_rate=climb_s,
        qc=_envelope_flags(ac, climb_s, roll, pitch),
        method="steady_inversion",
    )


def tilt_method(
    time: np.ndarray,
    roll: np.ndarray,
    pitch: np.ndarray,
    yaw: np.ndarray,
    *,
    calibration: TiltCalibration | None = None,
    curve: Literal["sqrt_tan", "linear"] | None = None,
    a: float | None = None,
    b: float = 0.0,
) -> WindEstimate:
    """Tilt method: speed from the tilt angle, direction from the tilt azimuth.

    A multirotor holding position leans into the wind, so the horizontal component of
    its thrust points to where the wind comes from: ``from = yaw + atan2(sin(phi),
    -cos(phi) sin(theta))``.  The speed follows a calibration curve of the tilt
    ``tilt = arccos(cos(phi) cos(theta))`` (radians): ``a*sqrt(tan(tilt)) + b``
    (``"sqrt_tan"``) or ``a*tilt + b`` (``"linear"``).

    Parameters
    ----------
    time : array_like
        Time (s).
    roll, pitch, yaw : array_like
        Attitude (rad).
    calibration : TiltCalibration, optional
        Curve and coefficients (e.g. ``aircraft.tilt_calibration``).
    curve : {"sqrt_tan", "linear"}, optional
        Used with ``a`` and ``b`` when no calibration is given.
    a, b : float
        Coefficients (m/s; for "linear" ``a`` is m/s per radian).

    Returns
    -------
    WindEstimate
        ``qc`` is zero (the tilt method has no envelope); no standard errors.
    """
    if calibration is not None:
        curve, a, b = calibration.curve, calibration.a.si(), calibration.b.si()
    if curve is None or a is None:
        raise ModelError("tilt_method needs a calibration (curve, a, b)")
    time = _as_array("time", time, None)
    n = len(time)
    roll, pitch, yaw = (
        _as_array(k, v, n) for k, v in (("roll", roll), ("pitch", pitch), ("yaw", yaw))
    )
    tilt = np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))
    if curve == "sqrt_tan":
        speed = a * np.sqrt(np.tan(tilt)) + b
    elif curve == "linear":
        speed = a * tilt + b
    else:
        raise ModelError(f"unknown tilt curve {curve!r}")
    speed = np.maximum(speed, 0.0)
    azimuth = np.arctan2(np.sin(roll), -np.cos(roll) * np.sin(pitch))
    frm = yaw + azimuth
    wn, we = -speed * np.cos(frm), -speed * np.sin(frm)
    _, direction = wind_speed_direction(wn, we)  # NaN without a heading; the speed is not
    return WindEstimate(
        time=time,
        eastward_wind=we,
        northward_wind=wn,
        wind_speed=speed,
        wind_from_direction=direction,
        ascent_rate_model=np.full(n, np.nan),
        climb_rate=np.full(n, np.nan),
        qc=np.zeros(n, dtype=np.uint8),
        method="tilt",
    )


def ekf_wind(vwn: np.ndarray, vwe: np.ndarray) -> Mapping[str, np.ndarray]:
    """ArduPilot EKF wind (XKF2/NKF2 ``VWN``, ``VWE``) as CF wind.

    ``VWN``/``VWE`` are the north/east components of the wind velocity estimate
    ("moving towards"), so they are the northward/eastward wind directly.

    Parameters
    ----------
    vwn, vwe : array_like
        EKF wind states (m/s).  If every sample is exactly zero the EKF did not
        estimate wind (no drag fusion or airspeed sensor): all NaN is returned.

    Returns
    -------
    dict
        ``eastward_wind``, ``northward_wind``, ``wind_speed`` (m/s),
        ``wind_from_direction`` (degrees).
    """
    wn = np.array(vwn, dtype=float)
    we = np.array(vwe, dtype=float)
    if wn.shape != we.shape:
        raise DataError("VWN and VWE must have the same shape")
    if np.all(np.nan_to_num(wn) == 0) and np.all(np.nan_to_num(we) == 0):
        wn[:] = np.nan
        we[:] = np.nan
    speed, direction = wind_speed_direction(wn, we)
    return {
        "eastward_wind": we,
        "northward_wind": wn,
        "wind_speed": speed,
        "wind_from_direction": direction,
    }
