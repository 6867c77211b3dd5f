"""Calibrating an aircraft from one record (a hover, or flights already joined) beside a
reference anemometer: the tilt curve, the axis gains or the isotropic gains of the linear
tilt fit, the trim, the envelope, and what is calibrated and what assumed.
"""

from __future__ import annotations

import datetime
from collections.abc import Sequence

import numpy as np
import pandas as pd
import xarray as xr

from windval.clock import utc_days
from windval.config.aircraft import Aircraft, Quantity, TiltCalibration
from windval.errors import ConfigError, DataError
from windval.uas.calibration.align import (
    aligned_tilt_and_reference,
    median_step,
    reference_on_uas_time,
)
from windval.uas.calibration.gains import (
    apply_axis_gains,
    fit_axis_gains,
    isotropic_models,
    steady_state_agreement,
)
from windval.uas.calibration.tilt import Curve, TiltFit, fit_tilt_curve
from windval.uas.significance import slope_weakness

__all__ = ["DEFAULT_LEVEL_SIGMA_DEG", "calibrate", "climb_rate_of"]

_MODELS_NOT_CALIBRATED = "The models are not calibrated"

#: Assumed day-to-day standard error of the attitude's level [deg] (IMU level, trim,
#: payload): the tilt estimate's systematic error no single day's fit can see.  0.5 deg
#: makes +-2 SE cover >= 90 % of the Crowe Solo's cross-day 60-s errors both ways (100 %
#: March->June, 95 % June->March; chosen on that check, so not tested by it; on the data
#: set's second aircraft, the "mav", it covers 100 % / 85 %): docs/estimator.md section 5.
DEFAULT_LEVEL_SIGMA_DEG = 0.5


def calibrate(
    uas: xr.Dataset,
    reference: xr.Dataset,
    aircraft: Aircraft,
    *,
    curve: Curve = "sqrt_tan",
    average_s: float = 10.0,
    name: str | None = None,
    force: bool = False,
    level_sigma_deg: float = DEFAULT_LEVEL_SIGMA_DEG,
    dates: Sequence[datetime.date] | None = None,
) -> tuple[Aircraft, dict[str, object]]:
    """Calibrate an aircraft from a hover beside a reference anemometer.

    Parameters
    ----------
    uas : xarray.Dataset
        UAS state (``platform_roll``, ``platform_pitch``; ``platform_yaw`` and
        ``velocity_*`` for the per-axis gains).
    reference : xarray.Dataset
        Reference wind on ``time`` with ``wind_speed`` (and ``wind_from_direction``
        for the per-axis gains); interpolated onto the UAS time.
    aircraft : Aircraft
        Base descriptor.
    curve : {"sqrt_tan", "linear"}
    average_s : float
        Averaging window [s].
    name : str, optional
        Name of the new descriptor (default ``<base>-calibrated``).
    force : bool
        Keep a tilt fit that is not significant (:meth:`TiltFit.weakness`): its source
        then says so, and :func:`windval.uas.wind.estimate_wind` warns with every tilt
        estimate made with it.
    level_sigma_deg : float
        Assumed day-to-day level error [deg] (:data:`DEFAULT_LEVEL_SIGMA_DEG`), written as
        ``tilt_calibration.level_sigma`` and listed among the assumptions.
    dates : sequence of datetime.date, optional
        The UTC days of the data, ``tilt_calibration.dates`` (default: those of ``uas``'s
        time; :func:`~windval.uas.calibration.calibrate_flights` gives its flights' own,
        since it fits them on a common pseudo-clock).

    Returns
    -------
    aircraft : Aircraft
        New descriptor with ``tilt_calibration`` (and scaled ``X_u``/``Y_v`` when
        the per-axis gains could be fitted and are significant). The base descriptor's
        ``warning`` (about its models) is dropped when the axis gains calibrated the
        models, and kept, saying so, when only the tilt curve was fitted.
    report : dict
        The fits and their statistics (``tilt``, ``axis_gains``, ``axis_gains_skipped``,
        ``tilt_weakness``).

    Raises
    ------
    ConfigError
        An averaging window that is not finite and positive, or shorter than two samples
        of the reference or the UAS state.
    DataError
        A tilt fit that is not significant (the slope ``a`` within 2 standard errors of
        zero, or negative: the tilt does not follow the reference wind), unless ``force``.
    """
    if not (np.isfinite(average_s) and average_s > 0):
        raise ConfigError(
            f"the averaging window must be a positive number of seconds, not {average_s}"
        )
    ts, tr, ref_speed, tilt = aligned_tilt_and_reference(uas, reference)
    steps = {what: median_step(t) for what, t in (("reference", tr), ("UAS state", ts))}
    coarser = max(steps, key=steps.__getitem__)
    if average_s < 2.0 * steps[coarser]:
        raise ConfigError(
            f"the averaging window ({average_s:g} s) is shorter than two samples of the "
            f"{coarser} (one every {steps[coarser]:.3g} s); average over "
            f"{2.0 * steps[coarser]:.3g} s or more"
        )
    roll = np.radians(uas["platform_roll"].values.astype(float))
    pitch = np.radians(uas["platform_pitch"].values.astype(float))
    fit = fit_tilt_curve(ts, tilt, ref_speed, curve=curve, average_s=average_s)
    weak = fit.weakness()
    if weak and not force:
        raise DataError(
            f"the tilt fit is not significant: {weak}, so the hover's tilt does not follow "
            "the reference wind; hover longer, in stronger or more varied wind, or check the "
            "reference's position and clock (force it with --force / force=True: written "
            "with a warning)"
        )
    source = (
        f"fitted by windval to {uas.attrs.get('raw_files', '?')} against "
        f"{reference.attrs.get('raw_files', '?')}: {fit.n} windows of {average_s:g} s, "
        f"RMSE {fit.rmse:.3f} m/s, r {fit.r:.3f}"
    )
    if weak:
        source = f"NOT SIGNIFICANT ({weak}), kept by force; {source}"
    lin = fit if curve == "linear" else fit_tilt_curve(ts, tilt, ref_speed, average_s=average_s,
                                                        curve="linear")  # fmt: skip
    climb = climb_rate_of(uas, ts)
    tc = TiltCalibration(
        curve=fit.curve,
        a=Quantity(value=fit.a, se=fit.a_se, units="m/s" if curve == "sqrt_tan" else "m/s/rad"),
        b=Quantity(value=fit.b, se=fit.b_se, units="m/s"),
        source=source,
        average_s=float(average_s),
        residual_sigma=Quantity(
            value=fit.scatter,
            units="m/s",
            note=(
                f"the half-width holding 68 % of the {fit.n} window residuals (±1 SE "
                f"covers what it claims); their RMSE {fit.rmse:.3g} m/s holds the tails too"
            ),
        ),
        **_scatter_growth(fit),
        ab_correlation=float(np.clip(fit.ab_cov / (fit.a_se * fit.b_se), -1, 1))
        if fit.a_se > 0 and fit.b_se > 0
        else None,
        max_tilt=Quantity(value=float(np.degrees(np.nanmax(tilt))), units="deg"),
        level_sigma=Quantity(
            value=float(level_sigma_deg),
            units="deg",
            note="assumed day-to-day level error (systematic)",
        ),
        **_climb_envelope(climb),
        dates=sorted(set(dates)) if dates is not None else utc_days(uas["time"].values),
    )
    new = aircraft.model_copy(
        update={
            "name": name or f"{aircraft.name}-calibrated",
            "tilt_calibration": tc,
            "history": [*aircraft.history, f"tilt calibration {source}"],
        }
    )
    report: dict[str, object] = {"tilt": fit, "tilt_weakness": weak, "linear": lin}
    have_axes = all(v in uas for v in ("platform_yaw", "velocity_north", "velocity_east")) and (
        "wind_from_direction" in reference
    )
    gains = None
    if have_axes:
        d = np.radians(
            reference_on_uas_time(ts, tr, reference["wind_from_direction"].values, degrees=True)
        )
        wn, we = -ref_speed * np.cos(d), -ref_speed * np.sin(d)
        try:
            gains = fit_axis_gains(
                ts,
                roll,
                pitch,
                np.radians(uas["platform_yaw"].values.astype(float)),
                uas["velocity_north"].values.astype(float),
                uas["velocity_east"].values.astype(float),
                wn,
                we,
                average_s=average_s,
            )
        except DataError as exc:  # e.g. no reference direction: keep the tilt calibration
            report["axis_gains_skipped"] = exc.message
        else:
            hover = aircraft.parameters(min(aircraft.ascent_rates, key=abs))
            tests = (
                ("k_x", gains.k_x, gains.k_x_se, hover["X_theta"].value / hover["X_u"].value),
                ("k_y", gains.k_y, gains.k_y_se, hover["Y_phi"].value / hover["Y_v"].value),
            )
            weak_gains = [
                w for k, v, se, k0 in tests if (w := slope_weakness(k, v, se, sign=np.sign(k0)))
            ]
            if weak_gains:
                gains = None
                report["axis_gains_skipped"] = (
                    "the axis gains are not significant (" + "; ".join(weak_gains) + ")"
                )
    else:
        report["axis_gains_skipped"] = (
            "the log has no heading or velocity, or the reference no direction"
        )
    report["axis_gains"] = gains
    lin_weak = lin.weakness()
    if gains is not None:
        # no trim from the offsets: the models follow the tilt curve of the raw tilt (below),
        # whose b holds them already (with a trim too they read up to b above the curve)
        new = apply_axis_gains(
            new, gains, note="axis gains fitted against the reference", trim=False
        )
        calibrated = [
            "k_x, k_y (steady tilt-to-wind gains per axis, heading frame; X_u and Y_v of "
            "every ascent-rate model set from them)",
            "the axis fits' offsets: reported, not an attitude_trim (the tilt curve's "
            "offset b holds them; the base's trim is kept)",
            f"tilt_calibration ({fit.curve} curve of the tilt magnitude)",
        ]
    elif lin_weak:
        calibrated = [f"tilt_calibration ({fit.curve} curve, NOT SIGNIFICANT, kept by force)"]
    else:
        new = isotropic_models(new, lin)
        calibrated = [
            f"tilt_calibration ({fit.curve} curve of the tilt magnitude)",
            f"k_x = -k_y = {lin.a:.4g} m/s/rad (the linear tilt fit's slope; isotropic, as "
            "the data hold no per-axis wind; X_u and Y_v of every ascent-rate model set "
            "from it)",
        ]
    assumed = [
        "X_theta, Y_phi (so the drag time constants 1/|X_u|, 1/|Y_v|) and the attitude "
        "(M_*, L_*), plunge (Z_*) and yaw (N_*) derivatives: the base "
        f"{aircraft.name}'s, not identified (no system identification manoeuvres)",
        "one tilt-to-wind gain at every ascent rate (the calibration data's climb rates "
        "only are covered: outside them the estimates are flagged outside_envelope)",
        "the observer tuning and measurement noise of the base",
        f"a day-to-day level error of {level_sigma_deg:g} deg (one sigma), in the tilt "
        "method's systematic standard error: one day's data cannot measure it",
    ]
    if gains is not None or not lin_weak:  # the models get the calibration's envelope
        # ... and its curve: their steady airspeed is the tilt curve's (one truth)
        new = new.model_copy(
            update={"tilt_calibration": new.tilt_calibration.model_copy(
                update={"models_follow": True})}
        )  # fmt: skip
        calibrated.append(
            f"the models' steady airspeed: the tilt curve's speed along their own lean "
            f"direction (tilt_calibration.models_follow; offset b and the {fit.curve} shape "
            "included, so every method reads the same steady wind)"
        )
        calibrated.append(
            f"envelope climb rates {tc.climb_rate_min.value:+g} to "
            f"{tc.climb_rate_max.value:+g} m/s (the calibration data's, for every method: "
            "outside them flagged outside_envelope)"
        )
    new.tilt_calibration.calibrated[:] = calibrated
    new.tilt_calibration.assumed[:] = assumed
    report["calibrated"], report["assumed"] = calibrated, assumed
    report["steady_state_agreement"] = steady_state_agreement(new, ts, roll, pitch, average_s)
    if gains is None and lin_weak:
        # a forced, insignificant fit is no gain for the models: they keep the base's, and
        # its warning, saying so
        report["axis_gains_skipped"] = f"the linear tilt slope is not significant ({lin_weak})"
        warning = aircraft.warning
        if warning and not warning.startswith(_MODELS_NOT_CALIBRATED):
            warning = (
                f"{_MODELS_NOT_CALIBRATED}: the tilt fit of this descriptor is not "
                f"significant, so the model methods use {aircraft.name}'s gains. " + warning
            )
        return new.model_copy(update={"warning": warning}), report
    # the models are calibrated now (axis gains, or the isotropic tilt gain): the base's
    # warning about its published gains no longer applies, and their envelope is the
    # calibration data's climb rates, where the calibrated steady gains hold
    env = new.envelope.model_copy(
        update={"climb_rate_min": tc.climb_rate_min, "climb_rate_max": tc.climb_rate_max}
    )
    return new.model_copy(update={"warning": None, "envelope": env}), report


def _scatter_growth(fit: TiltFit) -> dict[str, object]:
    """``residual_floor`` and ``residual_relative`` of a fit whose scatter grows with the
    wind (:func:`~windval.uas.calibration.stats.window_scatter`), else nothing."""
    if not (np.isfinite(fit.scatter_floor) and np.isfinite(fit.scatter_relative)):
        return {}
    return {
        "residual_floor": Quantity(
            value=fit.scatter_floor, units="m/s",
            note=(
                "the window scatter's growth with the wind: sigma(U) = sqrt(floor^2 + "
                "(relative U)^2), its shape from the robust scatter of the slower and the "
                "faster half of the windows, its size such that +-1 sigma(U) holds 68 % of "
                "the residuals"
            ),
        ),
        "residual_relative": fit.scatter_relative,
    }  # fmt: skip


def climb_rate_of(uas: xr.Dataset, ts: np.ndarray) -> np.ndarray | None:
    """Climb rate [m/s, up] of the state, smoothed over 5 s, or None without one."""
    if "height" in uas and np.isfinite(uas["height"].values).sum() > 2:
        h = pd.Series(uas["height"].values.astype(float)).interpolate(limit_area="inside")
        c = np.gradient(h.to_numpy(), ts)
    elif "velocity_down" in uas and np.isfinite(uas["velocity_down"].values).any():
        c = -uas["velocity_down"].values.astype(float)
    else:
        return None
    n = max(1, int(round(5.0 / max(median_step(ts), 1e-9))))
    return pd.Series(c).rolling(n, center=True, min_periods=1).mean().to_numpy()


def _climb_envelope(climb: np.ndarray | None) -> dict[str, Quantity]:
    """The calibration data's climb-rate range (2nd to 98th percentile, widened by
    0.25 m/s as the published envelope is); a log without a vertical speed is taken as a
    hover (the Crowe exports), said in the note."""
    if climb is None or not np.isfinite(climb).any():
        note = "no vertical speed in the calibration data: taken as a hover"
        lo = hi = 0.0
    else:
        lo, hi = (float(v) for v in np.nanpercentile(climb, [2, 98]))
        note = "2nd-98th percentile of the calibration data's smoothed climb rate"
    return {
        "climb_rate_min": Quantity(value=round(lo - 0.25, 3), units="m/s", note=note),
        "climb_rate_max": Quantity(value=round(hi + 0.25, 3), units="m/s", note=note),
    }
