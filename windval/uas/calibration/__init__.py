"""Calibrating an aircraft against a reference anemometer.

The published 3DR Solo models imply 7–10° of steady tilt per m/s of wind; real
Solo data beside a sonic anemometer show about 1° per m/s. Calibration is what
ties a user's aircraft to real wind:

* :func:`fit_tilt_curve` fits the tilt method's speed curve
  ``speed = a·sqrt(tan(tilt)) + b`` (or ``a·tilt + b``) with standard errors, from
  a hover beside a reference anemometer (attitude only; no heading needed).
* :func:`fit_axis_gains` fits the steady tilt-to-wind gains per axis
  (``W_x − V_x = k_x·θ + c_x``, ``W_y − V_y = k_y·φ + c_y`` in the heading frame)
  when heading and velocity are logged, and :func:`apply_axis_gains` scales the
  models' drag derivatives ``X_u``, ``Y_v`` so that their steady gains
  ``X_θ/X_u``, ``Y_φ/Y_v`` match.
* :func:`calibrate` runs either on a UAS state dataset and a reference wind, and
  returns a new aircraft descriptor with the fit and its uncertainty recorded; the
  offsets of the per-axis fit become the descriptor's ``attitude_trim`` (a 1 deg trim
  error is about 1 m/s of bias once the gains are about 57 m/s per rad).
* :func:`fit_attitude_trim` fits the trim from a hover whose heading turns (no
  reference needed: a body-fixed offset turns with the aircraft, the wind does not).
* :func:`calibration_transfer` reports a calibration honestly: fitted on one data set,
  checked on another and back, per averaging window, bias and RMSE apart.

Standard errors account for autocorrelated windows: consecutive window means of a
hover are not independent (the wind and the aircraft's response have memories of tens
of seconds), so the textbook least-squares errors are inflated by the effective sample
size (Bartlett's factor ``1 + 2 sum_k rho_x(k) rho_e(k)`` for a slope, ``1 + 2 sum_k
rho_e(k)`` for an offset, summed while both autocorrelations are positive).

All functions are pure (no file access); ``windval calibrate`` wraps them.

The package has one module per job: :mod:`.stats` (window means, the straight-line fit
with autocorrelation-corrected standard errors, slope significance), :mod:`.tilt` (the
tilt curve), :mod:`.gains` (axis gains, model gains, the trim the offsets imply, the
steady-state agreement), :mod:`.attitude_trim` (the trim from a turning hover),
:mod:`.align` (the reference on the UAS time), :mod:`.single` (:func:`calibrate`),
:mod:`.transfer` (:func:`calibration_transfer`), :mod:`.flights`
(:func:`calibrate_flights`) and :mod:`.summary` (:func:`calibration_summary`).
"""

from __future__ import annotations

from windval.uas.calibration.align import aligned_tilt_and_reference
from windval.uas.calibration.attitude_trim import TrimFit, apply_attitude_trim, fit_attitude_trim
from windval.uas.calibration.flights import CLIMB_BINS, Flight, calibrate_flights
from windval.uas.calibration.gains import (
    AxisGains,
    apply_axis_gains,
    fit_axis_gains,
    set_model_gains,
    steady_state_agreement,
)
from windval.uas.calibration.single import DEFAULT_LEVEL_SIGMA_DEG, calibrate
from windval.uas.calibration.stats import complete_window_means, effective_sample_factor
from windval.uas.calibration.summary import calibration_summary
from windval.uas.calibration.tilt import (
    TiltFit,
    evaluate_tilt,
    fit_tilt_curve,
    tilt_angle,
    tilt_speed,
)
from windval.uas.calibration.transfer import calibration_transfer
from windval.uas.significance import MIN_T_RATIO, slope_weakness, tilt_calibration_weakness

__all__ = [
    "TiltFit",
    "AxisGains",
    "tilt_angle",
    "complete_window_means",
    "fit_tilt_curve",
    "tilt_speed",
    "fit_axis_gains",
    "apply_axis_gains",
    "set_model_gains",
    "steady_state_agreement",
    "calibrate",
    "evaluate_tilt",
    "aligned_tilt_and_reference",
    "TrimFit",
    "fit_attitude_trim",
    "apply_attitude_trim",
    "calibration_transfer",
    "Flight",
    "calibrate_flights",
    "calibration_summary",
    "CLIMB_BINS",
    "DEFAULT_LEVEL_SIGMA_DEG",
    "effective_sample_factor",
    "slope_weakness",
    "tilt_calibration_weakness",
    "MIN_T_RATIO",
]
