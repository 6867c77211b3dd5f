"""In-flight heading: each flight's compass error from its own accelerations.

A wind direction from a drone is only as good as its heading: the tilt the wind causes is
measured in the body and turned to the earth by the autopilot's yaw, so a compass error of
2 deg (magnetic interference, a mounting error, a declination left out) turns every wind of
the flight by 2 deg. No hover tells the two apart, nor does a trim sweep (a heading error
turns the wind and the trim's signature alike). Accelerations do: the aircraft accelerates
where it truly leans, and the GPS velocity sees where that is. The horizontal thrust of the
logged attitude, turned to the earth by the logged yaw, points ``delta`` off the true one;
over a few seconds of stick pulses (a *heading check*) the velocity the aircraft gains says
by how much (ArduPilot's EKF-GSF yaw estimator uses the same physics to align a compass-less
EKF in flight).

The fit (:func:`fit_heading_offset`) is least squares on 1-s intervals of the
horizontal momentum balance in the earth frame::

    dv = (f - delta * J f - D v + c) dt,       J f = (-f_E, f_N)

``f`` is the horizontal thrust acceleration of the logged attitude and yaw (scipy's
``Rotation``; the thrust balances gravity and the vertical acceleration), ``D`` a linear
drag rate and ``c = D W + (level error)`` a constant over the check: the wind and a
body-fixed level error do not turn while the heading holds, so neither biases ``delta``; the
gusts are the residual. A lag of the velocity behind the thrust is fitted too
(``f(t - tau) = f - tau df/dt``). ``delta J f`` is the turn by ``delta`` to first order
only: the fit turns the thrust by the offset found so far and fits again (Gauss-Newton)
until the rest is nil. Its standard error is the least-squares one, inflated for
the residual's autocorrelation (:func:`windval.uas.calibration.stats.effective_sample_factor`).

:func:`flight_heading` finds the pulses in a flight's UAS state by itself (airborne, holding
its height and one heading, ground speed above ``min_speed``, at least two pulses in
different directions), fits the offset there and returns the aircraft with that flight's offset
(``conventions.attitude_trim["psi"]``, logged minus true heading) and its standard error,
which the estimators take off the yaw (:func:`windval.uas.result.trimmed_heading`) and
whose standard error replaces the assumed heading bias in the systematic error
(:data:`windval.uas.uncertainty.HEADING_BIAS_DEG`).

Field procedure: after the trim sweep, at the measurement height, in LOITER (POSCTL on PX4),
push the pitch stick forward until the aircraft flies about 4 m/s, hold it 4 s, let go
(LOITER brakes and holds), wait 6 s; then the same backwards, right and left (50 s in all).
Keep the heading: do not yaw during the pulses.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import xarray as xr
from scipy.spatial.transform import Rotation

from windval.config.aircraft import Aircraft, Quantity
from windval.errors import DataError
from windval.uas.calibration.stats import effective_sample_factor
from windval.uas.result import unwrap_finite
from windval.uas.schedule import moving_average
from windval.uas.uncertainty import HEADING_BIAS_DEG

__all__ = [
    "HeadingSettings",
    "HeadingFit",
    "check_spans",
    "fit_heading_offset",
    "flight_heading",
    "with_heading_offset",
]

GRAVITY = 9.80665


@dataclasses.dataclass(frozen=True)
class HeadingSettings:
    """How a flight's heading check is found and fitted.

    Attributes
    ----------
    min_speed : float
        Least horizontal ground speed of a pulse [m/s] (2-s mean); a hover drifts less.
    max_climb : float
        Largest vertical speed [m/s] (2-s mean): climbs and descents are not pulses.
    max_yaw_rate_dps : float
        Largest yaw rate [deg/s] (2-s mean): the heading must hold.
    max_turn_deg : float
        Largest change of heading over the check [deg], from its first pulse's heading: the
        wind and a level error are a constant of the fit only while the heading holds (a box
        flown nose first turns a 1-deg roll level error with each leg, at right angles to
        its thrust as a heading error is, and gave a 2.3-deg offset out of none).
    min_pulses : int
        Least number of pulses.
    min_spread_deg : float
        Least angle between two pulses' directions [deg]: a check flies its pulses in
        different directions, while two runs the same way are a transit, interrupted.
    join_s : float
        Pulses less than this apart form one check [s].
    pad_s : float
        Samples kept either side of the check [s] (the acceleration before a pulse reaches
        ``min_speed``, the braking after it).
    interval_s : float
        Length of the fit's intervals [s].
    max_se_deg : float
        Largest standard error of an offset that is used [deg]: one less certain than the
        heading bias assumed without a check (:data:`~windval.uas.uncertainty.HEADING_BIAS_DEG`)
        would turn the winds by more error than it takes off (slow pulses in gusts), so the
        logged heading is kept.
    """

    min_speed: float = 1.5
    max_climb: float = 0.5
    max_yaw_rate_dps: float = 5.0
    max_turn_deg: float = 10.0
    min_pulses: int = 2
    min_spread_deg: float = 60.0
    join_s: float = 20.0
    pad_s: float = 5.0
    interval_s: float = 1.0
    max_se_deg: float = HEADING_BIAS_DEG


@dataclasses.dataclass(frozen=True)
class HeadingFit:
    """The heading offset of a flight.

    Attributes
    ----------
    offset, offset_se : float
        Logged minus true heading, and its standard error [rad].
    drag_rate : float
        The fitted linear drag rate ``D`` [1/s] (a by-product; about ``-X_u``).
    n : int
        Intervals used.
    rmse : float
        Residual of the fit [m/s per interval].
    """

    offset: float
    offset_se: float
    drag_rate: float
    n: int
    rmse: float


def _seconds(uas: xr.Dataset) -> np.ndarray:
    t = uas["time"].values
    return (t - t[0]).astype("timedelta64[ns]").astype(np.int64) * 1e-9


def check_spans(
    uas: xr.Dataset, settings: HeadingSettings | None = None
) -> tuple[int, int, int] | None:
    """The flight's heading check: first and last sample (padded) and its number of pulses.

    Parameters
    ----------
    uas : xarray.Dataset
        UAS state with ``platform_yaw`` [degree], ``velocity_north``, ``velocity_east``,
        ``velocity_down`` [m/s] and ``height``.
    settings : HeadingSettings, optional

    Returns
    -------
    tuple of (int, int, int) or None
        ``(first, last, pulses)``; None without a check that meets the settings.
    """
    s = settings or HeadingSettings()
    need = ("platform_yaw", "velocity_north", "velocity_east")
    if any(v not in uas for v in need) or uas.sizes.get("time", 0) < 20:
        return None
    ts = _seconds(uas)
    dt = float(np.median(np.diff(ts)))
    w = max(int(round(2.0 / dt)), 1)
    vn = uas["velocity_north"].values.astype(float)
    ve = uas["velocity_east"].values.astype(float)
    yaw = np.radians(uas["platform_yaw"].values.astype(float))
    # 2-s means that skip missing samples (a short dropout is bridged, a gap is no pulse),
    # and the yaw rate between the samples that have a yaw (a missing one is no turn)
    w |= 1
    have = np.isfinite(yaw)
    turn, rate = np.full(ts.size, np.nan), np.full(ts.size, np.nan)
    if have.sum() >= 2:
        turn = np.degrees(unwrap_finite(yaw))
        rate[have] = np.gradient(turn[have], ts[have])
    rate = moving_average(rate, w)
    speed = np.hypot(moving_average(vn, w), moving_average(ve, w))
    with np.errstate(invalid="ignore"):
        ok = (speed >= s.min_speed) & (np.abs(rate) <= s.max_yaw_rate_dps)
        if "velocity_down" in uas:
            climb = moving_average(uas["velocity_down"].values.astype(float), w)
            ok &= np.abs(climb) <= s.max_climb
        if "height" in uas:
            ok &= moving_average(uas["height"].values.astype(float), w) > 2.0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
    runs = [(a, b - 1) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= w]
    if not runs:
        return None

    def held(a: int, b: int, ref: float) -> bool:  # the heading within max_turn_deg
        with np.errstate(invalid="ignore"):
            return not np.any(np.abs(turn[a : b + 1] - ref) > s.max_turn_deg)

    groups: list[list[tuple[int, int]]] = [[runs[0]]]
    refs = [float(np.nanmean(turn[runs[0][0] : runs[0][1] + 1]))]
    for run in runs[1:]:
        g = groups[-1]
        if ts[run[0]] - ts[g[-1][1]] <= s.join_s and held(g[0][0], run[1], refs[-1]):
            g.append(run)
        else:
            groups.append([run])
            refs.append(float(np.nanmean(turn[run[0] : run[1] + 1])))
    best, ref = None, 0.0
    for g, r in zip(groups, refs, strict=True):
        heads = [np.arctan2(np.nanmean(ve[a : b + 1]), np.nanmean(vn[a : b + 1])) for a, b in g]
        spread = max(
            (abs(np.degrees(np.angle(np.exp(1j * (x - y))))) for x in heads for y in heads),
            default=0.0,
        )
        enough = len(g) >= s.min_pulses and spread >= s.min_spread_deg
        if enough and (best is None or len(g) > len(best)):
            best, ref = g, r
    if best is None:
        return None
    pad = int(round(s.pad_s / dt))
    first, last = max(best[0][0] - pad, 0), min(best[-1][1] + pad, ts.size - 1)
    # the padding stops where the heading leaves the check's
    with np.errstate(invalid="ignore"):
        off = np.abs(turn - ref) > s.max_turn_deg
    before = np.flatnonzero(off[first : best[0][0]])
    if before.size:
        first += int(before[-1]) + 1
    after = np.flatnonzero(off[best[-1][1] + 1 : last + 1])
    if after.size:
        last = best[-1][1] + int(after[0])
    return first, last, len(best)


def _thrust_acceleration(
    roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray, a_down: np.ndarray
) -> np.ndarray:
    """Horizontal (north, east) thrust acceleration [m s-2] of an attitude (rad, NED/FRD).

    The thrust is along the body's -z axis, with the magnitude that balances gravity and the
    vertical acceleration ``a_down``.
    """
    down = Rotation.from_euler("ZYX", np.column_stack([yaw, pitch, roll])).apply([0.0, 0.0, 1.0])
    thrust = (GRAVITY - a_down) / down[:, 2]
    return -thrust[:, None] * down[:, :2]


def _momentum_rows(
    ts: np.ndarray, v: np.ndarray, f: np.ndarray, pairs: list[tuple[int, int]]
) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares rows of the momentum balance over each interval ``(a, b)``.

    Unknowns: ``delta``, ``D``, a lag of the velocity behind the thrust (``f(t - tau)``
    taken as ``f - tau df/dt``), and ``c`` north and east; two rows (north, east) per
    interval.
    """
    jf = np.column_stack([-f[:, 1], f[:, 0]])
    rows, rhs = [], []
    for a, b in pairs:
        seg = slice(a, b + 1)
        tt = ts[seg]
        integral = {
            k: np.trapezoid(x[seg], tt, axis=0) for k, x in (("f", f), ("jf", jf), ("v", v))
        }
        dv = v[b] - v[a] - integral["f"]
        tau = tt[-1] - tt[0]
        for k in range(2):
            row = np.zeros(5)
            row[0] = -integral["jf"][k]
            row[1] = -integral["v"][k]
            row[2] = -(f[b, k] - f[a, k])
            row[3 + k] = tau
            rows.append(row)
            rhs.append(dv[k])
    return np.array(rows), np.array(rhs)


def fit_heading_offset(uas: xr.Dataset, settings: HeadingSettings | None = None) -> HeadingFit:
    """Fit the heading offset on a stretch of UAS state with horizontal accelerations.

    Parameters
    ----------
    uas : xarray.Dataset
        UAS state (``platform_roll``, ``platform_pitch``, ``platform_yaw`` [degree],
        ``velocity_north``, ``velocity_east`` [m/s]; ``velocity_down`` where logged), cut to
        the pulses (:func:`check_spans`). The attitude's level error needs no trim here: it
        holds still with the heading and goes into the constant.
    settings : HeadingSettings, optional
        ``interval_s``.

    Returns
    -------
    HeadingFit

    Raises
    ------
    DataError
        Without the variables, or with fewer than 8 complete intervals.

    Examples
    --------
    See ``tests/uas/test_heading.py``: pulses worked by hand from ``dv/dt = f - D (v - W)``,
    logged with a yaw 3 deg off, give back the 3 deg.
    """
    s = settings or HeadingSettings()
    need = ("platform_roll", "platform_pitch", "platform_yaw", "velocity_north", "velocity_east")
    missing = [v for v in need if v not in uas]
    if missing:
        raise DataError(f"fitting the heading needs {', '.join(missing)}")
    ts = _seconds(uas)
    rad = {k: np.radians(uas[f"platform_{k}"].values.astype(float)) for k in ("roll", "pitch")}
    yaw = np.radians(uas["platform_yaw"].values.astype(float))
    v = np.column_stack([uas["velocity_north"].values, uas["velocity_east"].values]).astype(float)
    vd = uas["velocity_down"].values.astype(float) if "velocity_down" in uas else np.zeros(ts.size)
    good = np.isfinite(v).all(axis=1) & np.isfinite(yaw) & np.isfinite(vd)
    good &= np.isfinite(rad["roll"]) & np.isfinite(rad["pitch"])
    if good.sum() < 20:
        raise DataError(f"only {int(good.sum())} complete samples to fit the heading")
    ts, v, vd, yaw = ts[good], v[good], vd[good], yaw[good]
    roll, pitch = rad["roll"][good], rad["pitch"][good]
    a_down = np.gradient(vd, ts) if ts.size > 2 else np.zeros(ts.size)
    # 1-s intervals between samples (no interval across a gap of more than two samples)
    dt_med = float(np.median(np.diff(ts)))
    step = max(int(round(s.interval_s / dt_med)), 1)
    idx = np.arange(0, ts.size, step)
    pairs = [
        (a, b) for a, b in itertools.pairwise(idx) if ts[b] - ts[a] <= 1.5 * step * dt_med + 1e-9
    ]
    if len(pairs) < 8:
        raise DataError(
            f"only {len(pairs)} complete {s.interval_s:g}-s intervals to fit the heading"
        )
    # the model is linear in delta only for small offsets (f turned by delta is
    # f cos(delta) - J f sin(delta)): Gauss-Newton, the thrust turned by the offset so far
    # and the rest fitted again, until the rest is below 1e-9 rad (two or three rounds)
    delta = 0.0
    for _ in range(20):
        a_mat, y = _momentum_rows(
            ts, v, _thrust_acceleration(roll, pitch, yaw - delta, a_down), pairs
        )
        coef, *_ = np.linalg.lstsq(a_mat, y, rcond=None)
        delta += float(coef[0])
        if abs(coef[0]) < 1e-9:
            break
    n = len(pairs)
    res = y - a_mat @ coef
    dof = max(y.size - coef.size, 1)
    cov = float(res @ res) / dof * np.linalg.pinv(a_mat.T @ a_mat)
    inflation = max(effective_sample_factor(a_mat[k::2, 0], res[k::2]) for k in range(2))
    return HeadingFit(
        offset=delta,
        offset_se=float(np.sqrt(cov[0, 0] * inflation)),
        drag_rate=float(coef[1]),
        n=int(n),
        rmse=float(np.sqrt(np.mean(res**2))),
    )


def with_heading_offset(aircraft: Aircraft, offset: float, se: float, note: str) -> Aircraft:
    """Copy with ``conventions.attitude_trim["psi"]`` set (degrees, with its standard error)."""
    trim = {
        **aircraft.conventions.attitude_trim,
        "psi": Quantity(
            value=float(np.degrees(offset)), se=float(np.degrees(se)), units="deg", note=note
        ),
    }
    conv = aircraft.conventions.model_copy(update={"attitude_trim": trim})
    hist = f"heading offset {np.degrees(offset):+.2f} ± {np.degrees(se):.2f} deg ({note})"
    return aircraft.model_copy(update={"conventions": conv, "history": [*aircraft.history, hist]})


def flight_heading(
    uas: xr.Dataset, aircraft: Aircraft, *, settings: HeadingSettings | None = None
) -> tuple[Aircraft, str]:
    """The aircraft with this flight's heading offset, fitted on its heading check.

    Parameters
    ----------
    uas : xarray.Dataset
        The flight's UAS state.
    aircraft : Aircraft
        Its descriptor (returned unchanged when the flight has no check, the fit fails or
        its standard error is above ``settings.max_se_deg``).
    settings : HeadingSettings, optional

    Returns
    -------
    (Aircraft, str)
        The descriptor with ``conventions.attitude_trim["psi"]`` set, and a one-line note.
    """
    s = settings or HeadingSettings()
    span = check_spans(uas, s)
    if span is None:
        return aircraft, (
            "no heading check in the flight (stick pulses of at least "
            f"{s.min_speed:g} m/s in {s.min_pulses} directions): the logged heading is used "
            "(its assumed error is the systematic source psi_bias)"
        )
    first, last, pulses = span
    try:
        fit = fit_heading_offset(uas.isel(time=slice(first, last + 1)), s)
    except DataError as exc:
        return aircraft, f"the heading check could not give a heading ({exc.message}): logged"
    t = uas["time"].values
    when = f"{np.datetime_as_string(t[first], 's')}Z-{np.datetime_as_string(t[last], 's')}Z"
    found = (
        f"heading offset from the flight's own heading check ({pulses} pulses, {when}): "
        f"{np.degrees(fit.offset):+.2f} +- {np.degrees(fit.offset_se):.2f} deg "
        "(logged minus true)"
    )
    if np.degrees(fit.offset_se) > s.max_se_deg:
        return aircraft, (
            f"{found}, no better than the assumed heading bias of {s.max_se_deg:g} deg: the "
            "logged heading is used"
        )
    return with_heading_offset(aircraft, fit.offset, fit.offset_se, found), found
