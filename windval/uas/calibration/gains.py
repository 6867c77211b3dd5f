"""Steady tilt-to-wind gains: fitted per heading-frame axis (``W_x − V_x = k_x·θ + c_x``,
``W_y − V_y = k_y·φ + c_y``), set into every ascent-rate model's drag derivatives ``X_u``,
``Y_v`` so that their steady gains are the calibrated ones, the isotropic gains of a linear
tilt fit, the attitude trim the offsets imply, and how far the models' steady inversion is
from the tilt curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from windval.config.aircraft import Aircraft, Quantity
from windval.errors import DataError
from windval.uas.calibration.stats import complete_window_means, fit_line
from windval.uas.calibration.tilt import TiltFit, tilt_angle, tilt_speed
from windval.uas.drag import steady_wind
from windval.uas.result import trimmed_attitude

__all__ = [
    "AxisGains",
    "fit_axis_gains",
    "set_model_gains",
    "apply_axis_gains",
    "with_attitude_trim",
    "isotropic_models",
    "steady_state_agreement",
]


@dataclass(frozen=True)
class AxisGains:
    """Fitted steady tilt-to-wind gains per heading-frame axis.

    Attributes
    ----------
    k_x, k_y : float
        Gains [m/s per rad]: ``W_x − V_x = k_x θ + c_x``, ``W_y − V_y = k_y φ + c_y``.
    k_x_se, k_y_se : float
        Standard errors [m/s per rad] (autocorrelation-corrected).
    c_x, c_y : float
        Offsets [m/s] (attitude trim, mounting): ``theta_0 = -c_x/k_x``.
    n : int
        Windows used.
    theta_trim, phi_trim : float
        The attitude trim the offsets imply [rad].
    theta_trim_se, phi_trim_se : float
        Their standard errors [rad].
    """

    k_x: float
    k_y: float
    k_x_se: float
    k_y_se: float
    c_x: float
    c_y: float
    n: int
    theta_trim: float = 0.0
    phi_trim: float = 0.0
    theta_trim_se: float = float("nan")
    phi_trim_se: float = float("nan")


def fit_axis_gains(
    time_s: np.ndarray,
    roll: np.ndarray,
    pitch: np.ndarray,
    yaw: np.ndarray,
    vn: np.ndarray,
    ve: np.ndarray,
    wind_north: np.ndarray,
    wind_east: np.ndarray,
    *,
    average_s: float = 10.0,
) -> AxisGains:
    """Fit the steady tilt-to-wind gains per heading-frame axis.

    Parameters
    ----------
    time_s : array_like
        Time [s].
    roll, pitch, yaw : array_like
        Attitude [rad].
    vn, ve : array_like
        Inertial velocity [m/s].
    wind_north, wind_east : array_like
        Reference wind, moving-towards components [m/s].
    average_s : float
        Averaging window [s].

    Returns
    -------
    AxisGains
    """
    c, s = np.cos(yaw), np.sin(yaw)
    wx = c * wind_north + s * wind_east - (c * vn + s * ve)
    wy = -s * wind_north + c * wind_east - (-s * vn + c * ve)
    theta, wxm, phi, wym = complete_window_means(time_s, pitch, wx, roll, wy, window=average_s)
    if theta.size < 5:
        raise DataError(f"only {theta.size} complete {average_s:g}-s windows; need at least 5")
    fx, fy = fit_line(theta, wxm), fit_line(phi, wym)
    trims = [_trim_of(f) for f in (fx, fy)]
    return AxisGains(
        k_x=fx["a"],
        k_y=fy["a"],
        k_x_se=float(np.sqrt(fx["cov"][0, 0])),
        k_y_se=float(np.sqrt(fy["cov"][0, 0])),
        c_x=fx["b"],
        c_y=fy["b"],
        n=int(theta.size),
        theta_trim=trims[0][0],
        theta_trim_se=trims[0][1],
        phi_trim=trims[1][0],
        phi_trim_se=trims[1][1],
    )


def _trim_of(fit: dict[str, object]) -> tuple[float, float]:
    """Trim angle ``-c/k`` of a fit ``W - V = k angle + c`` and its standard error."""
    k, c, cov = fit["a"], fit["b"], fit["cov"]
    if k == 0:
        return 0.0, float("nan")
    var = cov[1, 1] / k**2 + c**2 * cov[0, 0] / k**4 - 2 * c * cov[0, 1] / k**3
    return float(-c / k), float(np.sqrt(max(var, 0.0)))


def set_model_gains(
    aircraft: Aircraft,
    k_x: float,
    k_y: float,
    *,
    k_x_se: float | None,
    k_y_se: float | None,
    note: str,
) -> Aircraft:
    """Set every rate's ``X_u`` and ``Y_v`` so that each model's steady gains *are* the
    calibrated ones.

    One truth per aircraft: the calibration measured one tilt-to-wind relation, so every
    ascent-rate model gets it, in the descriptor's velocity frame (``body``:
    ``X_θ/X_u + V_zeq = k_x``, ``Y_φ/Y_v − V_zeq = k_y``; ``heading``: ``X_θ/X_u = k_x``).
    Scaling each rate's published ratio by the hover's factor would keep the published
    rate-to-rate differences (5.7 to 8.2 m/s per rad for the Solo's k_x), which no
    calibration measured. ``X_θ``, ``Y_φ`` and every other derivative stay as they were
    (assumed, not calibrated): at steady state only the ratios matter.  A drag curve of the
    base (``drag``, :mod:`windval.uas.drag`) is dropped: the calibrated relation already
    holds the drag's growth with airspeed over the calibration's range, and the models must
    reproduce it, not bend it again.

    Parameters
    ----------
    aircraft : Aircraft
        The base descriptor.
    k_x, k_y : float
        Calibrated steady gains [m/s per rad] (``k_x > 0``, ``k_y < 0``).
    k_x_se, k_y_se : float or None
        Their standard errors [m/s per rad], carried to ``X_u``/``Y_v`` relatively; the
        standard errors of ``X_θ``/``Y_φ`` become 0, so that the steady gain's standard
        error is the calibrated one (the base's published SE of ``X_θ`` would otherwise be
        counted on top, and that of ``X_u``, absolute, on a value the calibration changed).
        None: ``X_u``/``Y_v`` keep their old relative standard errors.
    note : str
        Recorded in the history.

    Returns
    -------
    Aircraft
    """
    body = aircraft.conventions.frame == "body"
    new = aircraft
    changed = []
    for rate in aircraft.ascent_rates:
        p = aircraft.parameters(rate)
        for name, num, k, k_se, shift in (
            ("X_u", "X_theta", k_x, k_x_se, -rate),
            ("Y_v", "Y_phi", k_y, k_y_se, rate),
        ):
            target = k + (shift if body else 0.0)
            if target == 0 or num not in p:
                raise DataError(f"{aircraft.name}: no steady gain {k:.3g} at {rate:g} m/s")
            old = p[name]
            factor = old.si() / old.value if old.value else 1.0  # units of the old entry
            value = p[num].si() / target / factor
            if k_se is not None and np.isfinite(k_se):
                # the calibrated ratio carries the steady gain's standard error, all of it in
                # X_u (Y_v): X_theta (Y_phi) keeps its value, and its published SE, which
                # the ratio's calibration replaces, becomes 0
                se = abs(value) * k_se / abs(k)
                new = new.with_parameter(rate, num, p[num].value, se=0.0)
            else:  # no calibrated SE: the old relative SE, not its absolute one
                se = abs(value) * old.se / abs(old.value) if old.se and old.value else None
            new = new.with_parameter(rate, name, value, se=se)
            changed.append(f"{name}({rate:g}) {old.value:.4g} -> {value:.4g}")
    dropped = (
        "; the base's drag curve is dropped (the calibrated relation is the steady truth, "
        "windval.uas.drag)"
        if aircraft.drag is not None
        else ""
    )
    return new.model_copy(
        update={
            "drag": None,
            "history": [
                *new.history,
                f"{note}: steady gains k_x {k_x:.4g}, k_y {k_y:.4g} m/s/rad at every ascent "
                f"rate ({'; '.join(changed)}); X_theta, Y_phi and the attitude, plunge and "
                "yaw derivatives are the base's (assumed, not calibrated)" + dropped,
            ],
        }
    )


def apply_axis_gains(
    aircraft: Aircraft, gains: AxisGains, *, note: str, trim: bool = True
) -> Aircraft:
    """Give every rate's model the fitted steady gains, and the offsets as the trim.

    Parameters
    ----------
    aircraft : Aircraft
        The base descriptor.
    gains : AxisGains
        Fitted gains; every ascent rate gets the same (:func:`set_model_gains`).
    note : str
        Recorded in the new descriptor's history.
    trim : bool
        Set the offsets as ``attitude_trim``.  False for models that follow a tilt curve
        (``tilt_calibration.models_follow``): the curve of the raw tilt holds the offsets
        in its ``b`` already, and a trim would count them twice.

    Returns
    -------
    Aircraft
        A new descriptor (``X_u``, ``Y_v`` changed; ``X_θ``, ``Y_φ`` unchanged).
    """
    new = set_model_gains(
        aircraft, gains.k_x, gains.k_y, k_x_se=gains.k_x_se, k_y_se=gains.k_y_se,
        note=f"{note} (fitted k_x {gains.k_x:.3g}±{gains.k_x_se:.2g}, k_y "
        f"{gains.k_y:.3g}±{gains.k_y_se:.2g} m/s/rad from {gains.n} windows)",
    )  # fmt: skip
    if trim and np.isfinite(gains.theta_trim_se) and np.isfinite(gains.phi_trim_se):
        new = with_attitude_trim(new, gains.theta_trim, gains.phi_trim, gains.theta_trim_se,
                         gains.phi_trim_se, note)  # fmt: skip
    return new


def with_attitude_trim(
    aircraft: Aircraft, theta: float, phi: float, theta_se: float, phi_se: float, note: str
) -> Aircraft:
    """Copy with ``conventions.attitude_trim`` phi and theta set (degrees, with standard
    errors); its other entries (a heading offset ``psi``) are kept."""
    trim = {
        **aircraft.conventions.attitude_trim,
        "phi": Quantity(value=float(np.degrees(phi)), se=float(np.degrees(phi_se)),
                        units="deg", note=note),
        "theta": Quantity(value=float(np.degrees(theta)), se=float(np.degrees(theta_se)),
                          units="deg", note=note),
    }  # fmt: skip
    conv = aircraft.conventions.model_copy(update={"attitude_trim": trim})
    hist = (
        f"attitude trim phi {np.degrees(phi):+.3f} ± {np.degrees(phi_se):.3f} deg, "
        f"theta {np.degrees(theta):+.3f} ± {np.degrees(theta_se):.3f} deg ({note})"
    )
    return aircraft.model_copy(update={"conventions": conv, "history": [*aircraft.history, hist]})


def isotropic_models(aircraft: Aircraft, lin: TiltFit) -> Aircraft:
    """Models that reproduce the tilt curve at steady state, without per-axis data.

    Every rate gets ``k_x = a``, ``k_y = -a`` of the linear fit (:func:`set_model_gains`);
    the curve itself, offset ``b`` and shape, is the models' steady airspeed through
    ``tilt_calibration.models_follow`` (:func:`windval.uas.drag.curve_airspeed`), which the
    caller sets.
    """
    return set_model_gains(
        aircraft, lin.a, -lin.a, k_x_se=lin.a_se, k_y_se=lin.a_se,
        note="isotropic steady gains from the linear tilt fit",
    )  # fmt: skip


def steady_state_agreement(
    aircraft: Aircraft, ts: np.ndarray, roll: np.ndarray, pitch: np.ndarray, average_s: float
) -> dict[str, float]:
    """How far the models' steady inversion (no ground velocity, on the tilt curve the
    models follow) is from the tilt curve on a calibration's window means, over every model
    rate: the ``median`` and ``largest`` relative difference (speeds below 0.5 m/s count as
    0.5 m/s).
    """
    tc = aircraft.tilt_calibration
    th, ph = complete_window_means(ts, pitch, roll, window=average_s)
    phi_t, theta_t = trimmed_attitude(aircraft, ph, th)
    tilt_speed_ = np.maximum(tilt_speed(tc, tilt_angle(ph, th)), 0.0)
    rel = []
    zero, one_model = np.zeros_like(th), np.zeros(th.size, int)
    for rate in aircraft.ascent_rates:
        rates = np.array([rate])
        wx, wy, _ = steady_wind(aircraft, rates, one_model, theta_t, phi_t, zero, zero)
        rel.append(np.abs(np.hypot(wx, wy) - tilt_speed_) / np.maximum(tilt_speed_, 0.5))
    r = np.concatenate(rel) if rel else np.array([np.nan])
    return {"median": float(np.median(r)), "largest": float(np.max(r))}
