"""What every wind estimate shares: the result type, its QC bits, frames and inputs.

Conventions of every result: ``eastward_wind`` / ``northward_wind`` are the velocity
of the air over ground towards east / north (CF), ``wind_from_direction`` is where the
wind comes from, degrees clockwise from true north, ``wind_speed`` in m/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from windval.config.aircraft import Aircraft, load_aircraft
from windval.errors import DataError

__all__ = [
    "QC_FLAGS",
    "QC_DESCRIPTIONS",
    "OUTPUTS",
    "WindEstimate",
    "as_array",
    "resolve_aircraft",
    "rotate_to_heading",
    "rotate_to_ned",
    "speed_direction_se",
    "trimmed_attitude",
    "trimmed_heading",
    "unwrap_finite",
]


#: QC bits of :attr:`WindEstimate.qc` (flag_masks / flag_meanings).
QC_FLAGS: dict[str, int] = {
    "outside_envelope": 1,
    "tilt_beyond_linear_range": 2,
    "model_switch_transient": 4,
    "input_unknown": 8,
    "velocity_gap": 16,
    "heading_change": 32,
    "translation": 64,
    "not_airborne": 128,
    "forward_flight": 256,
    "translation_unchecked": 512,
}


QC_DESCRIPTIONS = {
    "outside_envelope": "smoothed climb rate outside the identified envelope "
    "(descent or climb above the fastest model); nearest model used",
    "tilt_beyond_linear_range": "tilt larger than the linear range of the models",
    "model_switch_transient": "within a few wind time constants after a model switch",
    "input_unknown": "commanded lean angle unknown; the measured attitude used as the command",
    "velocity_gap": "no GPS velocity for more than one second: wind is predicted only",
    "heading_change": "yaw rate above 5 deg/s (or shortly after): heading-frame wind lags",
    "translation": "ground speed above the envelope's max_ground_speed (or within a few wind "
    "time constants, at least 1 s, of it): the models and the tilt calibration are "
    "position-hold models, the estimate is not a wind",
    "not_airborne": "on the ground (before take-off, after landing, or disarmed: height below "
    "the segmentation's ground height, or the autopilot disarmed): no wind is sensed",
    "forward_flight": "a VTOL or fixed wing estimated as a multirotor (forced) in wing-borne "
    "flight: a fixed wing always, a VTOL outside its VTOL modes (or, where the log names no "
    "modes, faster over ground than the envelope's max_ground_speed)",
    "translation_unchecked": "tilt method, no GPS velocity for more than one second: "
    "translation (and, for a forced VTOL whose log names no flight modes, forward flight) "
    "could not be checked (a log with no velocity at all says so in windval_notes)",
}


#: The per-sample outputs of an estimate (names of the CF catalogue).
OUTPUTS: tuple[str, ...] = (
    "eastward_wind",
    "northward_wind",
    "eastward_wind_standard_error",
    "northward_wind_standard_error",
    "wind_speed",
    "wind_speed_standard_error",
    "wind_from_direction",
    "wind_from_direction_standard_error",
    "eastward_wind_systematic_error",
    "northward_wind_systematic_error",
    "wind_speed_systematic_error",
    "eastward_wind_error_correlation_time",
    "northward_wind_error_correlation_time",
    "wind_random_walk_psd_estimate",
    "ascent_rate_model",
    "climb_rate",
)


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
        One-sigma *random* errors: the filter's (smoother's) error with its gains,
        adapted to the wind variability the velocity innovations show
        (:mod:`windval.uas.uncertainty`); None for baselines.
    wind_speed, wind_from_direction : ndarray
        m/s and degrees (from, clockwise from north; NaN at zero speed).
    wind_speed_standard_error, wind_from_direction_standard_error : ndarray or None
        Linearised from the covariance (m/s, degrees).
    ascent_rate_model : ndarray
        Ascent rate of the model used per sample (m/s; NaN where none).
    climb_rate : ndarray
        Smoothed climb rate used for scheduling (m/s).
    qc : ndarray of unsigned int
        Bit flags, see :data:`QC_FLAGS` (uint8 from the model estimators, uint16 from the tilt
        method, whose ``translation_unchecked`` is bit 512; the dataset API adds
        ``not_airborne`` and ``forward_flight`` and widens it).
    method : str
        ``"drbwindpro"``, ``"drbwindpro-smoothed"``, ``"steady_inversion"``,
        ``"tilt"`` or ``"ekf"``.
    eastward_wind_systematic_error, northward_wind_systematic_error : ndarray or None
        One-sigma systematic error from the descriptor's parameter (and trim) standard
        errors: a bias shared by a whole segment, not noise.
    wind_speed_systematic_error : ndarray or None
    systematic_sources : tuple of str
        Names of the systematic error sources (``k_x@0``, ``theta_trim`` ...).
    systematic_components : ndarray or None
        (N, n_sources, 2): signed north and east contribution of each source (m/s, one
        standard error); average these before squaring.
    eastward_wind_error_correlation_time, northward_wind_error_correlation_time : ndarray or None
        Integrated autocorrelation time of the random error (s): the random error of an
        N-sample mean is about ``SE * sqrt(tau / (N dt))``.
    wind_random_walk_psd_estimate : ndarray or None
        Local horizontal wind random-walk PSD estimated from the innovations ((m/s)^2/s).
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
    eastward_wind_systematic_error: np.ndarray | None = None
    northward_wind_systematic_error: np.ndarray | None = None
    wind_speed_systematic_error: np.ndarray | None = None
    systematic_sources: tuple[str, ...] = ()
    systematic_components: np.ndarray | None = None
    eastward_wind_error_correlation_time: np.ndarray | None = None
    northward_wind_error_correlation_time: np.ndarray | None = None
    wind_random_walk_psd_estimate: np.ndarray | None = None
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
        return {k: getattr(self, k) for k in OUTPUTS if getattr(self, k, None) is not None}


def speed_direction_se(
    wn: np.ndarray, we: np.ndarray, cov: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Linearised SE of speed (m/s) and direction (deg); cov is (N, 2, 2) in (N, E)."""
    u2 = wn**2 + we**2
    with np.errstate(invalid="ignore", divide="ignore"):
        var_s = (wn**2 * cov[:, 0, 0] + we**2 * cov[:, 1, 1] + 2 * wn * we * cov[:, 0, 1]) / u2
        var_d = (we**2 * cov[:, 0, 0] + wn**2 * cov[:, 1, 1] - 2 * wn * we * cov[:, 0, 1]) / u2**2
    return np.sqrt(np.maximum(var_s, 0)), np.degrees(np.sqrt(np.maximum(var_d, 0)))


def as_array(name: str, v: object, n: int | None) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim != 1:
        raise DataError(f"{name} must be one-dimensional")
    if n is not None and len(a) != n:
        raise DataError(f"{name} has {len(a)} samples, expected {n}")
    return a


def rotate_to_heading(
    vn: np.ndarray, ve: np.ndarray, psi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(psi), np.sin(psi)
    return c * vn + s * ve, -s * vn + c * ve


def unwrap_finite(angle: np.ndarray) -> np.ndarray:
    """Angles [rad] unwrapped over their finite samples; NaN where they are missing.

    ``numpy.unwrap`` carries a NaN into every later sample; a log's dropouts must not.

    Examples
    --------
    >>> unwrap_finite(np.array([3.0, np.nan, -3.0])).round(3)
    array([3.   ,   nan, 3.283])
    """
    out = np.full(angle.shape, np.nan)
    ok = np.isfinite(angle)
    if ok.any():
        out[ok] = np.unwrap(angle[ok])
    return out


def rotate_to_ned(wx: np.ndarray, wy: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(psi), np.sin(psi)
    return c * wx - s * wy, s * wx + c * wy


def resolve_aircraft(aircraft: Aircraft | str) -> Aircraft:
    return aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)


def trimmed_attitude(
    aircraft: Aircraft, roll: np.ndarray, pitch: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch minus the descriptor's ``attitude_trim`` (rad): the perturbations the
    models are written in.  A 1 deg trim error is ``k`` m/s per rad x 0.0175 of bias."""
    trim = aircraft.conventions.attitude_trim
    phi0 = trim["phi"].si({}) if "phi" in trim else 0.0
    theta0 = trim["theta"].si({}) if "theta" in trim else 0.0
    return roll - phi0, pitch - theta0


def trimmed_heading(aircraft: Aircraft, yaw: np.ndarray) -> np.ndarray:
    """Heading minus the descriptor's ``attitude_trim["psi"]`` (rad): the flight's compass
    error (logged minus true, :func:`windval.uas.heading.flight_heading`); zero unless
    fitted."""
    trim = aircraft.conventions.attitude_trim
    return yaw - trim["psi"].si({}) if "psi" in trim else yaw
