"""Baseline wind estimates on the same arrays as DRBWindPro: the steady inversion of the
scheduled model, the tilt method of a calibrated aircraft, and the autopilot's EKF wind.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

import numpy as np

from windval.config.aircraft import Aircraft, TiltCalibration
from windval.contract import wind_speed_direction
from windval.errors import DataError, ModelError
from windval.uas.drag import steady_wind
from windval.uas.result import (
    QC_FLAGS,
    WindEstimate,
    as_array,
    resolve_aircraft,
    rotate_to_heading,
    rotate_to_ned,
    trimmed_attitude,
    trimmed_heading,
)
from windval.uas.schedule import (
    envelope_flags,
    grid_interval,
    schedule_flight,
    translation_flags,
    velocity_gaps,
)
from windval.uas.uncertainty import systematic_components

__all__ = ["steady_inversion", "tilt_method", "ekf_wind"]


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
        With the systematic error of the descriptor's parameter, trim and level standard
        errors (:func:`windval.uas.uncertainty.systematic_components`, as DRBWindPro's),
        and, for a calibrated descriptor, a random error: the tilt calibration's residual
        scatter of its window means (``residual_sigma``) per component, correlated over
        its window (``average_s``), so that a mean over that window has it as its random
        error.
    """
    ac = resolve_aircraft(aircraft)
    time = as_array("time", time, None)
    n = len(time)
    roll, pitch, yaw = (
        as_array(k, v, n) for k, v in (("roll", roll), ("pitch", pitch), ("yaw", yaw))
    )
    vn, ve = as_array("vn", vn, n), as_array("ve", ve, n)
    dt = grid_interval(time)
    if climb_rate is not None:
        climb = as_array("climb_rate", climb_rate, n)
    elif vd is not None:
        climb = -as_array("vd", vd, n)
    elif fixed_ascent_rate is not None:
        climb = np.full(n, fixed_ascent_rate)
    else:
        raise DataError("steady_inversion needs vd or climb_rate to choose the model")
    rates, idx, climb_s = schedule_flight(ac, dt, climb, fixed_ascent_rate)
    yaw = trimmed_heading(ac, yaw)
    vx, vy = rotate_to_heading(vn, ve, yaw)
    roll_t, pitch_t = trimmed_attitude(ac, roll, pitch)
    wx, wy, drag = steady_wind(ac, rates, idx, pitch_t, roll_t, vx, vy, frame=frame)
    wn, we = rotate_to_ned(wx, wy, yaw)
    speed, direction = wind_speed_direction(wn, we)
    qc = envelope_flags(ac, climb_s, roll, pitch)
    qc[translation_flags(ac, vn, ve, 0, dt)] |= QC_FLAGS["translation"]
    errors = _steady_errors(ac, rates, idx, pitch_t, roll_t, yaw, wn, we, speed, drag)
    return WindEstimate(
        **errors,
        time=time,
        eastward_wind=we,
        northward_wind=wn,
        wind_speed=speed,
        wind_from_direction=direction,
        ascent_rate_model=rates[idx].astype(float),
        climb_rate=climb_s,
        qc=qc,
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
    aircraft: Aircraft | str | None = None,
    vn: np.ndarray | None = None,
    ve: np.ndarray | None = None,
    vd: np.ndarray | None = None,
) -> WindEstimate:
    """Tilt method: speed from the tilt angle, direction from the tilt azimuth.

    A multirotor holding position leans into the wind, so the horizontal component of
    its thrust points to where the wind comes from: ``from = yaw + atan2(sin(phi),
    -cos(phi) sin(theta))``.  The speed follows a calibration curve of the tilt
    ``tilt = arccos(cos(phi) cos(theta))`` (radians): ``a*sqrt(tan(tilt)) + b``
    (``"sqrt_tan"``) or ``a*tilt + b`` (``"linear"``).

    Like the models, the curve holds for a position-holding aircraft only: a translating
    one leans to accelerate and against its own drag, and that tilt is no wind.  So the
    samples faster over ground than the aircraft's ``envelope.max_ground_speed`` get the
    same ``translation`` bit as DRBWindPro and the steady inversion.  Where that cannot be
    checked it is said, never passed silently: samples more than 1 s from a GPS velocity
    get ``translation_unchecked``; without any velocity (or without ``aircraft``) nothing
    can be checked, and ``info["translation_note"]`` says so (``estimate_wind`` puts it
    in ``windval_notes``).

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
    aircraft : Aircraft or str, optional
        Whose ``envelope.max_ground_speed`` bounds the position hold.
    vn, ve : array_like, optional
        Inertial velocity (m/s; NaN where missing) for the translation check; ``time``
        must then be a uniform grid.
    vd : array_like, optional
        Down velocity (m/s) for the envelope check.

    Returns
    -------
    WindEstimate
        ``qc`` (uint16) has the ``translation`` and ``translation_unchecked`` bits, and the
        envelope bits as the model methods have them: ``outside_envelope`` where the climb
        rate (``-vd``, smoothed as the models' schedule smooths it) is outside the
        calibration data's (``calibration.climb_rate_min/max``; the aircraft's envelope
        for a calibration that does not record them), ``tilt_beyond_linear_range`` above
        the calibration's largest tilt (or the envelope's ``max_tilt``). ``info`` has the
        ``translation_note`` / ``envelope_note`` when nothing could be checked.  With a
        calibration that records its scatter and parameter errors,
        ``wind_speed_standard_error`` is the random error of a mean over the calibration's
        window (``calibration.residual_sigma``: the fit's residual scatter) and
        ``wind_speed_systematic_error`` the curve's parameter error,
        ``sqrt(x² σ_a² + σ_b² + 2 x ρ σ_a σ_b + (a dx/dtilt σ_level)²)`` with ``x`` the
        curve's regressor and ``σ_level`` the calibration's assumed day-to-day level
        error (``level_sigma``); the same random error is on each wind component, with the
        calibration's window as its correlation time, and the systematic one along the
        wind (``|u_c| / U`` of it on component ``u_c``), so that a block mean carries both.
        NaN where the tilt is 90 deg or more (upside down).
    """
    if calibration is not None:
        curve, a, b = calibration.curve, calibration.a.si(), calibration.b.si()
    ac = resolve_aircraft(aircraft) if aircraft is not None else None
    if curve is None or a is None:
        raise ModelError("tilt_method needs a calibration (curve, a, b)")
    time = as_array("time", time, None)
    n = len(time)
    roll, pitch, yaw = (
        as_array(k, v, n) for k, v in (("roll", roll), ("pitch", pitch), ("yaw", yaw))
    )
    if ac is not None:
        yaw = trimmed_heading(ac, yaw)
    tilt = np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))
    # Beyond 90 deg of tilt (upside down: a crash, or attitude not yet aligned) the
    # aircraft leans into no wind: no estimate there.
    tilt = np.where(tilt < 0.5 * np.pi, tilt, np.nan)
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
    qc = np.zeros(n, dtype=np.uint16)
    info = {}
    have_v = None
    if vn is not None and ve is not None:
        vn, ve = as_array("vn", vn, n), as_array("ve", ve, n)
        have_v = np.isfinite(vn) & np.isfinite(ve)
    if aircraft is None or have_v is None or not have_v.any():
        # a property of the whole input, said once (every sample flagged would leave a hover
        # log without a velocity, such as a Solo beside a sonic, nothing to compare)
        why = "no aircraft envelope" if aircraft is None else "no ground (GPS) velocity"
        info["translation_note"] = (
            f"translation not checked on any sample ({why}): a translating aircraft's lean "
            "reads as wind, and no QC bit marks it"
        )
    else:
        dt = grid_interval(time)
        qc[translation_flags(resolve_aircraft(aircraft), vn, ve, 0, dt)] |= QC_FLAGS["translation"]
        qc[velocity_gaps(have_v, dt)] |= QC_FLAGS["translation_unchecked"]
    climb = np.full(n, np.nan)
    if vd is not None:
        vd = as_array("vd", vd, n)
        if np.isfinite(vd).any():
            climb = schedule_flight(ac, grid_interval(time), -vd, None)[2] if ac else -vd
    lo, hi, max_tilt = _tilt_envelope(calibration, ac)
    if lo is not None and np.isfinite(climb).any():
        with np.errstate(invalid="ignore"):
            qc[(climb < lo) | (climb > hi)] |= QC_FLAGS["outside_envelope"]
    elif lo is not None:
        info["envelope_note"] = (
            "climb rate not checked against the tilt calibration's envelope (no vertical "
            "velocity): a climb or descent outside it is not flagged"
        )
    if max_tilt is not None:
        with np.errstate(invalid="ignore"):
            qc[tilt > max_tilt] |= QC_FLAGS["tilt_beyond_linear_range"]
    random_se = systematic_se = None
    errors: dict[str, np.ndarray] = {}
    if calibration is not None and calibration.residual_sigma is not None:
        x = np.sqrt(np.tan(tilt)) if curve == "sqrt_tan" else tilt
        var = calibration.parameter_variance(x)
        if calibration.level_sigma is not None:  # a day's level error moves the tilt
            with np.errstate(divide="ignore", invalid="ignore"):
                dx = (
                    1.0 / (2.0 * np.cos(tilt) ** 2 * np.maximum(x, 0.05))
                    if curve == "sqrt_tan"
                    else np.ones_like(tilt)
                )
            var = var + (a * dx * calibration.level_sigma.si({})) ** 2
        systematic_se = np.sqrt(var)
        random_se = calibration.window_sigma(speed)
        errors = _tilt_component_errors(wn, we, speed, random_se, systematic_se, calibration)
    return WindEstimate(
        time=time,
        eastward_wind=we,
        northward_wind=wn,
        wind_speed=speed,
        wind_from_direction=direction,
        ascent_rate_model=np.full(n, np.nan),
        climb_rate=climb,
        qc=qc,
        method="tilt",
        info=info,
        wind_speed_standard_error=random_se,
        wind_speed_systematic_error=systematic_se,
        **errors,
    )


def _tilt_component_errors(
    wn: np.ndarray,
    we: np.ndarray,
    speed: np.ndarray,
    random_se: np.ndarray,
    systematic_se: np.ndarray,
    calibration: TiltCalibration,
) -> dict[str, np.ndarray]:
    """The tilt method's errors on the wind components, so that a block mean carries them
    (:func:`windval.validation.averages.block_average` averages component errors).

    The random error is the same on both components (the scatter of a window mean has no
    preferred direction), correlated over the calibration's window (``average_s``): a block
    of that length keeps it, a longer one shrinks it as ``sqrt(average_s / length)``.  The
    systematic error (the curve's parameters, the level) is along the wind: ``|u_c| / U``
    of it on each component ``u_c``.  Without a heading the components, and so these, are
    NaN."""
    with np.errstate(invalid="ignore", divide="ignore"):
        share_n = np.where(speed > 0, np.abs(wn) / speed, np.nan)
        share_e = np.where(speed > 0, np.abs(we) / speed, np.nan)
    have = np.isfinite(wn) & np.isfinite(we)
    out = {
        "northward_wind_standard_error": np.where(have, random_se, np.nan),
        "eastward_wind_standard_error": np.where(have, random_se, np.nan),
        "northward_wind_systematic_error": systematic_se * share_n,
        "eastward_wind_systematic_error": systematic_se * share_e,
    }
    if calibration.average_s:
        tau = np.where(have, float(calibration.average_s), np.nan)
        out["northward_wind_error_correlation_time"] = tau
        out["eastward_wind_error_correlation_time"] = tau.copy()
    return out


def _tilt_envelope(
    calibration: TiltCalibration | None, aircraft: Aircraft | None
) -> tuple[float | None, float | None, float | None]:
    """Climb-rate range [m/s] and largest tilt [rad] of a tilt calibration: its own when
    recorded, else the aircraft's envelope (None where neither says)."""
    lo = hi = max_tilt = None
    env = aircraft.envelope if aircraft is not None else None
    if calibration is not None and calibration.climb_rate_min is not None:
        lo, hi = calibration.climb_rate_min.si(), calibration.climb_rate_max.si()
    elif env is not None:
        lo, hi = env.climb_rate_min.si(), env.climb_rate_max.si()
    if calibration is not None and calibration.max_tilt is not None:
        max_tilt = calibration.max_tilt.si({})
    elif env is not None:
        max_tilt = env.max_tilt.si({})
    return lo, hi, max_tilt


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


def _steady_errors(
    ac: Aircraft,
    rates: np.ndarray,
    idx: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    yaw: np.ndarray,
    wn: np.ndarray,
    we: np.ndarray,
    speed: np.ndarray,
    drag: Mapping[str, np.ndarray] | None,
) -> dict[str, object]:
    """The steady inversion's standard errors (see :func:`steady_inversion`)."""
    sources, comps, _ = systematic_components(ac, rates, idx, theta, phi, yaw, drag=drag)
    with np.errstate(invalid="ignore", divide="ignore"):
        along = (wn[:, None] * comps[:, :, 0] + we[:, None] * comps[:, :, 1]) / speed[:, None]
    out: dict[str, object] = {
        "northward_wind_systematic_error": np.sqrt(np.sum(comps[:, :, 0] ** 2, axis=1)),
        "eastward_wind_systematic_error": np.sqrt(np.sum(comps[:, :, 1] ** 2, axis=1)),
        "wind_speed_systematic_error": np.sqrt(np.sum(along**2, axis=1)),
        "systematic_sources": tuple(sources),
        "systematic_components": comps,
    }
    tc = ac.tilt_calibration
    if tc is not None and tc.residual_sigma is not None and tc.average_s:
        n = speed.size
        sigma = tc.window_sigma(speed)
        tau = np.full(n, float(tc.average_s))
        out.update(
            eastward_wind_standard_error=sigma,
            northward_wind_standard_error=sigma,
            wind_speed_standard_error=sigma,
            eastward_wind_error_correlation_time=tau,
            northward_wind_error_correlation_time=tau,
        )
    return out
