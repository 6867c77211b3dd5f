"""In-flight attitude trim: each flight's level error from its own heading turn.

An autopilot's attitude estimate carries a level error that stays constant through a flight
and changes from flight to flight (an EKF's tilt error, an IMU mounted a little off level:
0.1-0.5 deg, worth about as many tenths of a m/s at 1 deg of tilt per m/s). It is fixed to
the body: when the aircraft yaws it turns with it, while the tilt the wind causes stays fixed
to the earth. A hover that turns through full circles (a *trim sweep*: a steady
constant-rate yaw) therefore separates the two, with no reference anemometer
(:func:`windval.uas.calibration.fit_attitude_trim`).

:func:`flight_trim` finds the turn in a flight's UAS state by itself (airborne, holding its
height, the heading changing steadily), fits the trim there, and returns the aircraft with
that flight's trim and its standard error, which the estimator's systematic error then
carries (``conventions.attitude_trim``). Without such a turn the descriptor's trim is kept,
with its level-error scatter as the standard error, and the note says so.

Field procedure: before each measurement, at the measurement height, yaw six full circles at
a steady 24 deg/s (90 s; twelve in 180 s where the schedule allows) and hold 10 s; keep the
position (LOITER / POSCTL). Any steady turn
of at least one circle at 2-45 deg/s is found and used, but turbulence during the turn is
what limits the trim's precision (its standard error is printed): the gusts at the turn's
own frequency look like a level error, and a faster turn puts that frequency where the
gusts are weaker (three circles in 90 s: 0.083 deg RMS on the twin, six: 0.059 deg), and a
longer one averages more of them (twelve in 180 s: 0.041 deg against 0.062 deg for six in
90 s on the same flights; ``docs/estimator.md``, in-flight trim).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import xarray as xr

from windval.config.aircraft import Aircraft
from windval.errors import ConfigError, DataError
from windval.uas.calibration import apply_attitude_trim, fit_attitude_trim
from windval.uas.calibration.gains import with_attitude_trim
from windval.uas.result import unwrap_finite
from windval.uas.schedule import moving_average

__all__ = ["TrimSettings", "flight_trim", "pooled_trim", "turning_span"]


@dataclasses.dataclass(frozen=True)
class TrimSettings:
    """How a flight's heading turn is found and used.

    Attributes
    ----------
    min_rate_dps : float
        Least yaw rate of a turning sample [deg/s] (2-s mean).
    max_rate_dps : float
        Largest: faster turns are manoeuvres, not a steady sweep [deg/s].
    max_climb : float
        Largest vertical speed of a hovering sample [m/s].
    min_span_deg : float
        Least heading change of the turn [deg]: below one circle the trim and the wind's
        tilt are poorly told apart.
    pad_s : float
        Samples kept either side of the turn [s].
    wind_block_circles : float
        Length over which the wind is taken as constant in the fit, in circles of the turn:
        the turn is cut into ``circles / wind_block_circles`` (rounded, at least one) equal
        blocks. Two: with one circle per block the wind absorbs part of the offset's turning
        signal and the standard error comes out about 1.2x too small (measured on the twin,
        ``docs/estimator.md``); a turn of less than three circles is one block.
    average_s : float
        Averaging window of the fit's equations [s].
    """

    min_rate_dps: float = 2.0
    max_rate_dps: float = 45.0
    max_climb: float = 0.4
    min_span_deg: float = 330.0
    pad_s: float = 5.0
    wind_block_circles: float = 2.0
    average_s: float = 2.0


def turning_span(
    uas: xr.Dataset, settings: TrimSettings | None = None
) -> tuple[int, int, float] | None:
    """The longest steady heading turn of a flight: first and last sample, heading change.

    Parameters
    ----------
    uas : xarray.Dataset
        UAS state with ``platform_yaw`` [degree], ``velocity_down`` and ``height``.
    settings : TrimSettings, optional

    Returns
    -------
    tuple of (int, int, float) or None
        Sample indices ``[first, last]`` of the turn (padded) and its heading change [deg];
        None without one.
    """
    s = settings or TrimSettings()
    if "platform_yaw" not in uas:
        return None
    t = uas["time"].values
    ts = (t - t[0]).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    if ts.size < 10:
        return None
    dt = float(np.median(np.diff(ts)))
    yaw = unwrap_finite(np.radians(uas["platform_yaw"].values.astype(float)))
    have = np.isfinite(yaw)
    w = max(int(round(2.0 / dt)), 1)
    if ts.size <= w or have.sum() < 2:  # shorter than the 2-s smoothing, or no yaw
        return None
    kernel = np.ones(w) / w
    # the yaw rate between the samples that have a yaw, smoothed over 2 s skipping the
    # missing ones: a dropout shorter than that is bridged, a longer gap ends the turn
    rate = np.full(ts.size, np.nan)
    rate[have] = np.gradient(yaw[have], ts[have])
    rate = np.degrees(moving_average(rate, w))
    with np.errstate(invalid="ignore"):
        ok = (np.abs(rate) >= s.min_rate_dps) & (np.abs(rate) <= s.max_rate_dps)
    if "velocity_down" in uas:
        vz = np.convolve(np.nan_to_num(uas["velocity_down"].values.astype(float)), kernel, "same")
        ok &= np.abs(vz) <= s.max_climb
    if "height" in uas:
        ok &= np.nan_to_num(uas["height"].values.astype(float), nan=0.0) > 2.0
    # runs of turning samples, one sign of rate
    best = None
    k = 0
    n = ok.size
    while k < n:
        if not ok[k]:
            k += 1
            continue
        j = k
        sign = np.sign(rate[k])
        while j + 1 < n and ok[j + 1] and np.sign(rate[j + 1]) == sign:
            j += 1
        span = abs(float(np.degrees(np.nanmax(yaw[k : j + 1]) - np.nanmin(yaw[k : j + 1]))))
        if best is None or span > best[2]:
            best = (k, j, span)
        k = j + 1
    if best is None or best[2] < s.min_span_deg:
        return None
    pad = int(round(s.pad_s / dt))
    return max(best[0] - pad, 0), min(best[1] + pad, n - 1), best[2]


def flight_trim(
    uas: xr.Dataset,
    aircraft: Aircraft,
    *,
    ascent_rate: float = 0.0,
    settings: TrimSettings | None = None,
) -> tuple[Aircraft, str]:
    """The aircraft with this flight's attitude trim, fitted on its heading turn.

    Parameters
    ----------
    uas : xarray.Dataset
        The flight's UAS state.
    aircraft : Aircraft
        Its model (the hover gains ``X_theta/X_u``, ``Y_phi/Y_v`` weigh the fit).
    ascent_rate : float
        Model rate of the turn (0: a hover).
    settings : TrimSettings, optional

    Returns
    -------
    (Aircraft, str)
        The descriptor with ``conventions.attitude_trim`` set to the flight's trim and its
        standard error (unchanged when the flight has no turn or the fit fails), and a
        one-line note of what was done.

    Examples
    --------
    See ``tests/uas/test_trim.py``: a hover whose measured attitude carries a body-fixed
    offset, turning once in a steady wind, gives back the offset.
    """
    s = settings or TrimSettings()
    span = turning_span(uas, s)
    if span is None:
        return aircraft, (
            "no heading turn of a full circle in the flight: the descriptor's attitude trim "
            "is used (its standard error is the level error's scatter between flights)"
        )
    first, last, degrees = span
    part = uas.isel(time=slice(first, last + 1))
    t = uas["time"].values
    blocks = max(1, math.floor(degrees / 360.0 / s.wind_block_circles + 0.5))
    # equal blocks over the part; one sample more, so that the last sample is in the last
    part_s = float((t[last] - t[first]) / np.timedelta64(1, "s"))
    block_s = (part_s + float(np.median(np.diff(t)) / np.timedelta64(1, "s"))) / blocks
    try:
        fit = fit_attitude_trim(
            part,
            aircraft,
            ascent_rate=ascent_rate,
            average_s=s.average_s,
            wind_block_s=block_s,
            min_heading_span=s.min_span_deg * 0.9,
        )
    except (DataError, ConfigError) as exc:  # ConfigError: no model at the turn's rate
        return aircraft, f"the heading turn could not give a trim ({exc.message}): descriptor's"
    when = f"{np.datetime_as_string(t[first], 's')}Z-{np.datetime_as_string(t[last], 's')}Z"
    note = (
        f"attitude trim from the flight's own heading turn ({degrees:.0f} deg, {when}; "
        f"wind constant over {blocks} block(s) of {block_s:.0f} s): "
        f"roll {np.degrees(fit.phi):+.2f} +- {np.degrees(fit.phi_se):.2f} deg, "
        f"pitch {np.degrees(fit.theta):+.2f} +- {np.degrees(fit.theta_se):.2f} deg"
    )
    return apply_attitude_trim(aircraft, fit, note=note), note


def pooled_trim(
    states: Sequence[xr.Dataset],
    aircraft: Aircraft,
    *,
    names: Sequence[str] | None = None,
    settings: TrimSettings | None = None,
) -> tuple[Aircraft, list[str]]:
    """The aircraft with the attitude trim of several flights, each from its own turn.

    Each flight's trim comes from :func:`flight_trim`; the flights that have a turn are
    pooled per axis by their inverse variances, and the standard error of the mean is
    inflated by the scatter between the flights when that is larger than their own
    standard errors allow (the Birge ratio ``sqrt(chi2 / (n - 1))``, when above 1). The
    level error changes from flight to flight, so the pooled trim is the aircraft's usual
    one; a flight with its own turn is better corrected by its own
    (``windval estimate --in-flight``, the campaign's ``estimation.trim: flight``).

    Parameters
    ----------
    states : sequence of xarray.Dataset
        The flights' UAS states.
    aircraft : Aircraft
    names : sequence of str, optional
        The flights' names for the notes (default: their positions).
    settings : TrimSettings, optional

    Returns
    -------
    (Aircraft, list of str)
        The descriptor with the pooled ``attitude_trim`` (roll and pitch; a heading offset
        is kept), and a note per flight and one for the pool.

    Raises
    ------
    DataError
        When no flight has a heading turn that gives a trim.

    Examples
    --------
    See ``tests/uas/test_trim.py``: two hovers flown with offsets of 0.3 and 0.1 deg of roll
    pool to 0.2 deg, with a standard error of half their difference.
    """
    names = list(names) if names is not None else [f"flight {k + 1}" for k in range(len(states))]
    values: dict[str, list[tuple[float, float]]] = {"phi": [], "theta": []}
    notes = []
    for name, uas in zip(names, states, strict=True):
        fitted, note = flight_trim(uas, aircraft, settings=settings)
        notes.append(f"{name}: {note}")
        if fitted is aircraft:
            continue
        trim = fitted.conventions.attitude_trim
        for axis in values:
            values[axis].append((trim[axis].value, trim[axis].se))
    n = len(values["phi"])
    if n == 0:
        raise DataError(
            "no flight has a heading turn that gives a trim: yaw at least one full circle at "
            "2-45 deg/s while hovering (a trim sweep: twelve circles in 180 s)"
        )
    pooled = {}
    for axis, pairs in values.items():
        x, se = np.array(pairs).T
        w = 1.0 / se**2
        mean = float(np.sum(w * x) / np.sum(w))
        err = float(np.sqrt(1.0 / np.sum(w)))
        if n > 1:
            err *= max(1.0, float(np.sqrt(np.sum(w * (x - mean) ** 2) / (n - 1))))
        pooled[axis] = (np.radians(mean), np.radians(err))
    note = (
        f"attitude trim pooled over {n} of {len(states)} flights' own heading turns: "
        f"roll {np.degrees(pooled['phi'][0]):+.2f} +- {np.degrees(pooled['phi'][1]):.2f} deg, "
        f"pitch {np.degrees(pooled['theta'][0]):+.2f} +- {np.degrees(pooled['theta'][1]):.2f} deg"
    )
    new = with_attitude_trim(
        aircraft, pooled["theta"][0], pooled["phi"][0], pooled["theta"][1], pooled["phi"][1], note
    )
    return new, [*notes, note]
