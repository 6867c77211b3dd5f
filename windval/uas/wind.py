"""Wind from a UAS state dataset: the notebook API over the array estimator.

:func:`estimate_wind` takes the UAS state dataset of :func:`windval.open_dataset`
(any log format) and returns a CF dataset of wind on the same time grid, with
standard errors, the model used and QC flags; baselines can be computed side by
side. It is a pure function of datasets and descriptors.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import xarray as xr

from windval import contract
from windval.clock import utc_days
from windval.config.aircraft import Aircraft, load_aircraft
from windval.errors import ConfigError, DataError, ModelError, WindvalError
from windval.io.common import OPTIONS_NOT_APPLIED
from windval.state.segments import airborne_mask
from windval.uas.baselines import steady_inversion, tilt_method
from windval.uas.drbwindpro import drbwindpro
from windval.uas.result import QC_DESCRIPTIONS, QC_FLAGS, WindEstimate
from windval.uas.schedule import grid_interval, translation_flags
from windval.uas.significance import tilt_calibration_weakness

__all__ = [
    "METHODS",
    "NOTE_ATTRS",
    "estimate_wind",
    "estimate_winds",
    "concat_estimates",
    "state_arrays",
    "summarise_estimate",
    "estimate_variables",
    "add_estimate_flags",
    "aircraft_warning",
    "level_for_flight",
    "plausibility_note",
    "result_attrs",
]

#: Attribute of an estimate that carries each in-flight correction's note
#: (:func:`windval.uas.inflight.flight_corrections`).
NOTE_ATTRS = {"trim": "attitude_trim_source", "heading": "heading_offset_source"}

#: Methods of :func:`estimate_wind`.
METHODS = ("drbwindpro", "steady", "tilt", "ekf", "all")

_REQUIRED = {
    "platform_roll": "roll",
    "platform_pitch": "pitch",
    "platform_yaw": "yaw",
    "velocity_north": "vn",
    "velocity_east": "ve",
    "velocity_down": "vd",
}
_RATES = {"platform_roll_rate": "p", "platform_pitch_rate": "q", "platform_yaw_rate": "r"}
_SUFFIX = {"steady": "_steady", "tilt": "_tilt", "ekf": "_ekf"}


def state_arrays(ds: xr.Dataset, *, need_velocity: bool = True) -> dict[str, np.ndarray]:
    """Arrays the estimator needs, in SI units and radians, from a UAS state dataset.

    Every variable is converted from its own ``units`` attribute (pint), so a state in
    other units (``rad``, ``knot`` ...) gives the same arrays, and one in wrong units (a
    velocity in ``degree``) is an error here, where the data enter.

    Parameters
    ----------
    ds : xarray.Dataset
        UAS state (``platform_roll`` ... in degrees, ``velocity_*`` in m/s).
    need_velocity : bool
        Require the inertial velocity and the heading (the tilt method needs neither; without
        a heading its direction is NaN). Without it the velocity is still read where the
        dataset has it (the tilt method's translation flag), else it is NaN.

    Returns
    -------
    dict
        ``time`` [s from the first sample], ``roll``, ``pitch``, ``yaw`` [rad], ``p``,
        ``q``, ``r`` [rad/s], ``vn``, ``ve``, ``vd`` [m/s], and where present ``d_roll``,
        ``d_pitch`` [rad] (commanded lean angles), ``throttle`` and ``d_yaw`` [−1..1].

    Raises
    ------
    DataError
        When a required variable is missing or its units are missing or wrong.
    """
    required = dict(_REQUIRED)
    velocity = {}
    if not need_velocity:
        for name in ("velocity_north", "velocity_east", "velocity_down"):
            velocity[name] = required.pop(name)
        if "platform_yaw" not in ds:  # tilt speed needs no heading; direction is then NaN
            required.pop("platform_yaw")
    missing = [name for name in required if name not in ds]
    if missing:
        raise DataError(
            "the UAS dataset lacks " + ", ".join(missing) + "; wind estimation needs attitude "
            "(with heading) and the inertial velocity of the aircraft"
        )
    if need_velocity and not (
        np.isfinite(ds["velocity_north"].values).any()
        and np.isfinite(ds["velocity_east"].values).any()
    ):
        raise DataError(
            "the log has no valid horizontal velocity (velocity_north/velocity_east are all "
            "missing: no GPS velocity, or the autopilot flagged it invalid, e.g. PX4 "
            "vehicle_local_position.v_xy_valid false); this method needs it, the tilt method "
            "does not (--method tilt with a calibrated aircraft)"
        )
    t = ds["time"].values
    out: dict[str, np.ndarray] = {
        "time": (t - t[0]).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    }
    for name, key in required.items():
        out[key] = _in_units(ds, name, "rad" if name.startswith("platform_") else "m s-1")
    for name, key in velocity.items():  # optional: read where present
        out[key] = _in_units(ds, name, "m s-1") if name in ds else np.full(t.size, np.nan)
    if "yaw" not in out:
        out["yaw"] = np.full(t.size, np.nan)
    for name, key in _RATES.items():
        out[key] = _in_units(ds, name, "rad s-1") if name in ds else np.zeros(t.size)
    if "commanded_roll" in ds and "commanded_pitch" in ds:
        out["d_roll"] = _in_units(ds, "commanded_roll", "rad")
        out["d_pitch"] = _in_units(ds, "commanded_pitch", "rad")
    if "stick_throttle" in ds:
        out["throttle"] = _in_units(ds, "stick_throttle", "1")
    if "stick_yaw" in ds:
        out["d_yaw"] = _in_units(ds, "stick_yaw", "1")
    return out


def _in_units(ds: xr.Dataset, name: str, to: str) -> np.ndarray:
    """``ds[name]`` in ``to`` (:func:`windval.contract.in_units`: checked where data enter)."""
    source = ds.encoding.get("source")
    return contract.in_units(ds[name], to, source=source).values.astype(np.float64)


def estimate_variables(result: WindEstimate, suffix: str) -> dict[str, xr.Variable]:
    out = {}
    for name, values in result.as_dict().items():
        if name == "qc" or (suffix and name in ("ascent_rate_model", "climb_rate")):
            continue
        attrs = contract.cf_attrs(name + suffix, source=f"windval {result.method}")
        out[name + suffix] = xr.Variable("time", np.asarray(values, dtype=np.float64), attrs=attrs)
    if result.systematic_components is not None and not suffix:
        for k, name in enumerate(("northward_wind", "eastward_wind")):
            attrs = contract.cf_attrs(
                f"{name}_systematic_component", source=f"windval {result.method}"
            )
            # CF 2.4: dimensions other than space and time go first
            out[f"{name}_systematic_component"] = xr.Variable(
                ("wind_error_source", "time"), result.systematic_components[:, :, k].T, attrs=attrs
            )
        out["wind_error_source"] = xr.Variable(
            "wind_error_source",
            np.array(result.systematic_sources, dtype=str),
            attrs=contract.cf_attrs("wind_error_source"),
        )
    return out


def add_estimate_flags(ds: xr.Dataset, result: WindEstimate, suffix: str) -> None:
    tests = {
        meaning: ((result.qc & bit) != 0, QC_DESCRIPTIONS.get(meaning, meaning))
        for meaning, bit in QC_FLAGS.items()
    }
    for base in ("eastward_wind", "northward_wind", "wind_speed", "wind_from_direction"):
        if base + suffix in ds:
            contract.add_qc(ds, base + suffix, tests)


def _run(
    method: str,
    arrays: dict[str, np.ndarray],
    ds: xr.Dataset,
    aircraft: Aircraft,
    smooth: bool,
    wind_time_constant: float | None,
    q_w: float | None,
) -> WindEstimate:
    a = arrays
    if method == "drbwindpro":
        return drbwindpro(
            aircraft,
            a["time"],
            a["roll"],
            a["pitch"],
            a["yaw"],
            a["p"],
            a["q"],
            a["r"],
            a["vn"],
            a["ve"],
            a["vd"],
            d_roll=a.get("d_roll"),
            d_pitch=a.get("d_pitch"),
            throttle=a.get("throttle"),
            d_yaw=a.get("d_yaw"),
            wind_time_constant=wind_time_constant,
            q_w=q_w,
            smooth=smooth,
        )
    if method == "steady":
        return steady_inversion(
            aircraft, a["time"], a["roll"], a["pitch"], a["yaw"], a["vn"], a["ve"], a["vd"]
        )
    if method == "tilt":
        if aircraft.tilt_calibration is None:
            raise ModelError(
                f"aircraft {aircraft.name!r} has no tilt calibration; fit one with "
                "'windval calibrate' against a reference anemometer"
            )
        return tilt_method(
            a["time"],
            a["roll"],
            a["pitch"],
            a["yaw"],
            calibration=aircraft.tilt_calibration,
            aircraft=aircraft,
            vn=a["vn"],
            ve=a["ve"],
            vd=a.get("vd"),
        )
    if method == "ekf":
        if "eastward_wind_ekf" not in ds:
            inactive = [
                n for n in str(ds.attrs.get("windval_notes", "")).split(" | ") if "all zero" in n
            ]
            why = (
                f"its {inactive[0].split(' inactive')[0]} are all zero"
                if inactive
                else "none logged: DataFlash XKF2/NKF2, MAVLink WIND or PX4 wind"
            )
            raise DataError(f"the log has no active autopilot EKF wind ({why})")
        return _ekf_result(ds, a["time"])
    raise ModelError(f"unknown method {method!r}; one of {', '.join(METHODS)}")


def _ekf_result(ds: xr.Dataset, time: np.ndarray) -> WindEstimate:
    """The autopilot's EKF wind, already converted to CF by the state builder."""
    nan = np.full(time.size, np.nan)

    def values(name: str) -> np.ndarray:
        return ds[name].values.astype(np.float64)

    return WindEstimate(
        time=time,
        eastward_wind=values("eastward_wind_ekf"),
        northward_wind=values("northward_wind_ekf"),
        wind_speed=values("wind_speed_ekf"),
        wind_from_direction=values("wind_from_direction_ekf"),
        ascent_rate_model=nan,
        climb_rate=nan,
        qc=np.zeros(time.size, dtype=np.uint8),
        method="ekf",
    )


def estimate_wind(
    ds: xr.Dataset,
    aircraft: str | Aircraft = "3dr-solo-2018",
    method: Literal["drbwindpro", "steady", "tilt", "ekf", "all"] = "drbwindpro",
    *,
    smooth: bool = False,
    wind_time_constant: float | None = None,
    q_w: float | None = None,
    include_vertical: bool = False,
    force_vehicle: bool = False,
) -> xr.Dataset:
    """Estimate the wind from a UAS state dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        UAS state from :func:`windval.open_dataset` on a flight log.
    aircraft : str or Aircraft
        Aircraft descriptor name (``instruments/<name>.yaml``), path, or object.
        The default is the paper's published 3DR Solo models, whose tilt gains are
        several times larger than real Solo data show: calibrate or identify your
        aircraft before trusting absolute speeds.
    method : {"drbwindpro", "steady", "tilt", "ekf", "all"}
        ``drbwindpro``: the Kalman filter of the wind-augmented models, scheduled over
        ascent rate; ``steady``: steady-state inversion of the same models; ``tilt``:
        tilt-angle method with the aircraft's calibration; ``ekf``: the autopilot's own
        EKF wind; ``all``: DRBWindPro as the primary variables and every available
        baseline beside it (``*_steady``, ``*_tilt``, ``*_ekf``).
    smooth : bool
        RTS-smoothed DRBWindPro estimate (post-processing, no lag).
    wind_time_constant : float, optional
        t63 of the wind estimate [s] (the one tuning knob); default from the descriptor.
    q_w : float, optional
        Wind random-walk PSD [(m/s)^2/s], overriding the time constant.
    include_vertical : bool
        Also return the filter's vertical wind as ``upward_air_velocity``. It is poorly
        determined (it rests on the throttle input, its trim and the plunge model, which
        was identified at hover only, and climb-rate controllers reject updrafts), so it
        stays inside the filter unless asked for.
    force_vehicle : bool
        Estimate with the multirotor methods although the log is of a VTOL or a fixed wing
        (``windval_vehicle_kind`` of the state, :func:`windval.state.build.vehicle_kind`):
        e.g. a QuadPlane's VTOL hovers. Samples outside a hover get the
        ``forward_flight`` QC bit. Without it such a log is refused (the ``ekf`` method,
        the autopilot's own wind, is never refused).

    Returns
    -------
    xarray.Dataset
        On the UAS ``time``: ``eastward_wind``, ``northward_wind``, ``wind_speed``,
        ``wind_from_direction`` with ``*_standard_error`` (filter methods),
        ``ascent_rate_model``, ``climb_rate`` and ``qc_*`` flags; the flight's ``latitude``,
        ``longitude`` and ``height`` (where the log has them) as coordinates and its
        ``trajectory`` identifier: a CF single trajectory (``featureType = "trajectory"``).
    """
    if method not in METHODS:
        raise ModelError(f"unknown method {method!r}; one of {', '.join(METHODS)}")
    if wind_time_constant is not None and not (
        np.isfinite(wind_time_constant) and wind_time_constant > 0
    ):
        raise ConfigError(
            f"the wind time constant must be a positive number of seconds, not {wind_time_constant}"
        )
    kind = str(ds.attrs.get("windval_vehicle_kind", "unknown"))
    not_multirotor = kind not in ("multirotor", "unknown") and method != "ekf"
    if not_multirotor and not (force_vehicle and kind in ("vtol", "fixed_wing")):
        evidence = ds.attrs.get("windval_vehicle_evidence", "")
        label = {"vtol": "VTOL", "fixed_wing": "fixed wing"}.get(kind, "ground or water vehicle")
        raise DataError(
            f"the log is of a {label} ({evidence}), and the wind methods are "
            "multirotor methods (a hovering, position-holding aircraft); estimate a VTOL's "
            "hovers with --force-vehicle (force_vehicle=True: forward flight is flagged), or "
            "use --method ekf (the autopilot's own wind)"
            + ("" if kind in ("vtol", "fixed_wing") else "; a ground or water vehicle cannot")
        )
    ac = aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)
    ac, level_note = level_for_flight(ac, ds["time"].values)
    arrays = state_arrays(ds, need_velocity=method not in ("tilt", "ekf"))
    runs = ["drbwindpro", "steady", "tilt", "ekf"] if method == "all" else [method]
    out = xr.Dataset(coords={"time": ds["time"]})
    notes = [f"systematic error: {level_note}"] if level_note and method != "ekf" else []
    on_ground = ~airborne_mask(ds, unknown_height=True)
    forward = _forward_flight(ds, arrays, ac, kind) & ~on_ground if not_multirotor else None
    for i, name in enumerate(runs):
        try:
            result = _run(name, arrays, ds, ac, smooth, wind_time_constant, q_w)
        except (ModelError, DataError) as exc:
            if method != "all" or i == 0:
                raise
            notes.append(f"{name} baseline not computed: {exc.message}")
            continue
        result.qc = result.qc.astype(np.uint16) | np.where(on_ground, QC_FLAGS["not_airborne"], 0)
        if forward is not None and name != "ekf":
            result.qc |= np.where(forward, QC_FLAGS["forward_flight"], 0).astype(np.uint16)
        unchecked = int(result.flag("translation_unchecked").sum())
        if unchecked:
            notes.append(
                f"{name}: translation not checked on {unchecked} of {result.qc.size} samples "
                "(no GPS velocity for more than 1 s): QC bit translation_unchecked"
            )
        for key in ("translation_note", "envelope_note", "input_note"):
            if result.info.get(key):
                notes.append(f"{name}: {result.info[key]}")
        suffix = "" if i == 0 else _SUFFIX[name]
        out = out.assign(estimate_variables(result, suffix))
        add_estimate_flags(out, result, suffix)
        if i == 0:
            primary = result
    if include_vertical:
        if primary.states is None or "Wz" not in primary.state_names:
            raise ModelError(f"method {primary.method!r} has no vertical wind state")
        wz = primary.states[:, primary.state_names.index("Wz")]
        out["upward_air_velocity"] = xr.Variable(
            "time",
            -wz,
            contract.cf_attrs(
                "upward_air_velocity",
                comment="filter state Wz (positive down) negated; poorly determined: it rests "
                "on the throttle input, its trim and the hover plunge model",
            ),
        )
    position = [n for n in ("latitude", "longitude", "height") if n in ds.variables]
    out = out.assign_coords({n: ds[n].variable for n in position})
    out.attrs = contract.global_attrs(
        title=f"UAS wind estimate ({primary.method})",
        source=str(ds.attrs.get("source", "unknown")),
        raw_files=str(ds.attrs.get("raw_files", "")).split("; "),
        history=f"estimate_wind(method={method!r}, aircraft={ac.name!r}, smooth={smooth})",
        featureType="trajectory",
        aircraft=ac.name,
        method=primary.method,
    )
    out.attrs.update(result_attrs(ac, primary, notes))
    if ds.attrs.get(OPTIONS_NOT_APPLIED):  # options of the input that did not apply
        out.attrs[OPTIONS_NOT_APPLIED] = ds.attrs[OPTIONS_NOT_APPLIED]
        for note in str(ds.attrs[OPTIONS_NOT_APPLIED]).split("; "):
            contract.append_history(out, f"input option {note}")
    trajectory = str(ds["trajectory"].values) if "trajectory" in ds.variables else None
    raw = str(ds.attrs.get("raw_files", "")).split("; ")[0]
    return contract.trajectory_layout(out, trajectory_id=trajectory or Path(raw).stem or "flight")


def level_for_flight(aircraft: Aircraft, time: np.ndarray) -> tuple[Aircraft, str | None]:
    """The aircraft with its tilt calibration's level error for a flight at ``time``.

    On one of the calibration's days the flight-to-flight level it measured applies, on
    any other the day-to-day one (:meth:`~windval.config.aircraft.TiltCalibration.for_days`).

    Parameters
    ----------
    aircraft : Aircraft
    time : ndarray of datetime64
        The flight's sample times (UTC; NaT ignored).

    Returns
    -------
    (Aircraft, str or None)
        The descriptor (a copy where the level changes) and the note on which level applies
        (None without a tilt calibration or a level error).
    """
    tc = aircraft.tilt_calibration
    if tc is None:
        return aircraft, None
    new, note = tc.for_days(utc_days(time))
    if new is not tc:
        aircraft = aircraft.model_copy(update={"tilt_calibration": new})
    return aircraft, note


#: ArduPlane's VTOL (QuadPlane) flight modes: QSTABILIZE, QHOVER, QLOITER, QLAND, QRTL,
#: QAUTOTUNE, QACRO; every other mode of a plane flies on its wing.
_VTOL_HOVER_MODE = re.compile(r"^Q[A-Z]+$")


def _forward_flight(
    ds: xr.Dataset, arrays: dict[str, np.ndarray], ac: Aircraft, kind: str
) -> np.ndarray:
    """Samples of a VTOL or fixed wing that are not rotor-borne: a fixed wing always; a
    VTOL outside its VTOL flight modes where the log names them (ArduPlane's Q modes; a
    slow drift in those is the ``translation`` bit's business), else wherever it is faster
    over ground than the envelope's ``max_ground_speed``."""
    n = ds.sizes["time"]
    if kind == "fixed_wing":
        return np.ones(n, dtype=bool)
    mode = ds.get("flight_mode")
    if mode is not None and "flag_meanings" in mode.attrs:
        names = dict(
            zip(np.atleast_1d(mode.attrs["flag_values"]).tolist(),
                mode.attrs["flag_meanings"].split(), strict=True)
        )  # fmt: skip
        hover_modes = [k for k, v in names.items() if _VTOL_HOVER_MODE.match(v)]
        if hover_modes:
            known = np.isin(mode.values, list(names))
            return known & ~np.isin(mode.values, hover_modes)
    if "vn" in arrays and "ve" in arrays:
        return translation_flags(ac, arrays["vn"], arrays["ve"], 0, grid_interval(arrays["time"]))
    return np.zeros(n, dtype=bool)


def result_attrs(ac: Aircraft, result: WindEstimate, notes: list[str]) -> dict[str, Any]:
    """Global attributes of an estimate's dataset that describe its method's result.

    Parameters
    ----------
    ac : Aircraft
    result : WindEstimate
        The (primary) estimate.
    notes : list of str
        Notes so far; the result's systematic-error notes are added after them.

    Returns
    -------
    dict
        ``wind_random_walk_psd`` (the filter's), ``wind_time_constant_s`` (per model),
        ``aircraft_warning`` (:func:`aircraft_warning`) and ``windval_notes``, where they
        apply (``windval estimate`` and ``windval live`` alike).
    """
    attrs: dict[str, Any] = {}
    if result.q_w is not None:
        attrs["wind_random_walk_psd"] = float(result.q_w)
    if result.wind_time_constant:
        attrs["wind_time_constant_s"] = "; ".join(
            f"{rate:g} m/s: x {tx:.2f}, y {ty:.2f}"
            for rate, (tx, ty) in sorted(result.wind_time_constant.items())
        )
    warning = aircraft_warning(ac, result.method)
    if warning:
        attrs["aircraft_warning"] = " ".join(warning.split())
    sys_notes = result.info.get("systematic_notes") if result.info else None
    notes = [*notes, *(f"systematic error: {n}" for n in sys_notes or ())]
    if notes:
        attrs["windval_notes"] = " | ".join(notes)
    return attrs


def plausibility_note(name: str) -> str:
    """The one-line note of an estimate whose aircraft carries a plausibility warning.

    Examples
    --------
    >>> plausibility_note("3dr-solo-2018")[:60]
    'aircraft 3dr-solo-2018 carries a plausibility warning, so it'
    """
    return (
        f"aircraft {name} carries a plausibility warning, so its absolute wind speeds are "
        "suspect until you calibrate or identify your aircraft (details in the output's "
        "aircraft_warning attribute and docs/estimator.md)"
    )


def aircraft_warning(ac: Aircraft, method: str) -> str | None:
    """The descriptor's warning that concerns an estimate by ``method``.

    The descriptor's ``warning`` is about its models (DRBWindPro, steady inversion); the
    tilt method rests on the tilt calibration alone, whose own significance is tested;
    the autopilot's EKF wind uses neither.
    """
    if method.startswith(("drbwindpro", "steady")):
        return ac.warning
    if method == "tilt":
        weak = tilt_calibration_weakness(ac.tilt_calibration)
        if weak:
            return (
                f"Tilt calibration not significant: {weak}; the tilt-method speeds of "
                f"{ac.name} are not calibrated (calibrate again against a reference wind)."
            )
    return None


def _source_of(ds: xr.Dataset) -> str:
    """The file a dataset was read from (``encoding["source"]``), else its raw file names."""
    return str(ds.encoding.get("source") or ds.attrs.get("raw_files") or "the UAS dataset")


def estimate_winds(
    states: Iterable[xr.Dataset],
    aircraft: str | Aircraft = "3dr-solo-2018",
    method: Literal["drbwindpro", "steady", "tilt", "ekf", "all"] = "drbwindpro",
    *,
    corrections: Callable[..., tuple[Aircraft, dict[str, str]]] | None = None,
    **options: Any,
) -> xr.Dataset:
    """Estimate the wind of several flights, each on its own, as one dataset along time.

    Parameters
    ----------
    states : iterable of xarray.Dataset
        UAS state datasets (from :func:`windval.open_dataset` or
        :func:`windval.api.open_state`); consumed one at a time, so a generator that opens
        each file keeps one log in memory.
    aircraft, method : see :func:`estimate_wind`
        The aircraft is loaded once for all flights.
    corrections : callable, optional
        Correct each flight by its own manoeuvres first:
        :func:`windval.uas.inflight.flight_corrections` (the attitude trim from a trim sweep,
        the compass error from a heading check, where the flight flew them, and which of
        them ``method`` takes), called as ``corrections(state, aircraft, method)``; each
        note becomes the estimate's attribute named by ``NOTE_ATTRS``
        (``attitude_trim_source``, ``heading_offset_source``). Passed
        in, not imported: the trim fit goes through :mod:`windval.uas.calibration`, which
        estimates with this module.
    **options
        Further keywords of :func:`estimate_wind` (``smooth``, ``wind_time_constant``,
        ``q_w``, ``include_vertical``).

    Returns
    -------
    xarray.Dataset
        The estimates concatenated along time (:func:`concat_estimates`).

    Raises
    ------
    WindvalError
        The first error of any flight, naming its file (``encoding["source"]``).

    Examples
    --------
    >>> import windval
    >>> from windval.uas.wind import estimate_winds
    >>> logs = ["morning.bin", "noon.bin"]
    >>> wind = estimate_winds(windval.open_state(p) for p in logs)  # doctest: +SKIP
    """
    ac = aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)
    parts = []
    for ds in states:
        if not isinstance(ds, xr.Dataset):
            raise TypeError(
                f"estimate_winds takes UAS state datasets (windval.open_state), not {ds!r}"
            )
        try:
            flight_ac, notes = (ac, {}) if corrections is None else corrections(ds, ac, method)
            part = estimate_wind(ds, flight_ac, method, **options)
        except WindvalError as exc:
            raise exc.with_path(_source_of(ds)) from None
        part.attrs.update({NOTE_ATTRS[k]: note for k, note in notes.items()})
        part.encoding["source"] = _source_of(ds)
        parts.append(part)
    return concat_estimates(parts)


def concat_estimates(parts: Sequence[xr.Dataset]) -> xr.Dataset:
    """Join wind estimates of separate flights along time.

    Parameters
    ----------
    parts : sequence of xarray.Dataset
        Results of :func:`estimate_wind` with the same method and aircraft, in any order.

    Returns
    -------
    xarray.Dataset
        Sorted by time, in the CF contiguous ragged-array layout of trajectories: the
        flights' samples one after another on ``time``, ``trajectory(trajectory)`` naming
        each flight and ``row_size(trajectory)`` counting its samples; ``raw_files`` lists
        every flight's files, ``windval_notes`` every flight's notes (those not shared by
        all under the flight's name) and ``history`` says how many were joined. One part is
        returned unchanged.

    Raises
    ------
    ConfigError
        When ``parts`` is empty, or the parts differ in method or aircraft.
    DataError
        When two flights overlap in time (two aircraft at once cannot share one time axis:
        estimate them into separate files).
    """
    parts = list(parts)
    if not parts:
        raise ConfigError("no wind estimates to join")
    if len(parts) == 1:
        return parts[0]
    for key in ("method", "aircraft"):
        values = sorted({str(p.attrs.get(key)) for p in parts})
        if len(values) > 1:
            raise ConfigError(f"the estimates differ in {key} ({', '.join(values)})")
    parts.sort(key=lambda p: p["time"].values[0])
    for a, b in itertools.pairwise(parts):
        if b["time"].values[0] <= a["time"].values[-1]:
            names = " and ".join(Path(_source_of(p)).name for p in (a, b))
            raise DataError(
                f"the flights {names} overlap in time; estimate them into separate files"
            )
    ids = [str(p["trajectory"].values) if "trajectory" in p.coords else "" for p in parts]
    bare = [p.drop_vars("trajectory", errors="ignore") for p in parts]
    out = xr.concat(
        bare,
        dim="time",
        data_vars="all",
        coords="minimal",
        compat="override",
        join="outer",  # flights may differ in their error sources (NaN where one has none)
        combine_attrs="override",
    )
    # CF contiguous ragged array: the flights one after another on time, each named once.
    out = out.assign_coords(
        trajectory=xr.Variable("trajectory", np.array(ids), contract.cf_attrs("trajectory"))
    )
    counts = np.array([p.sizes["time"] for p in parts], dtype=np.int32)
    out["row_size"] = xr.Variable("trajectory", counts, contract.cf_attrs("row_size"))
    out.attrs["raw_files"] = "; ".join(str(p.attrs.get("raw_files", "")) for p in parts)
    # every flight's notes (the first flight's attributes are the rest's): a note all flights
    # share once, the others under their flight
    notes = [[n for n in str(p.attrs.get("windval_notes", "")).split(" | ") if n] for p in parts]
    common = set(notes[0]).intersection(*notes[1:])
    joined: list[str] = []
    for flight, flight_notes in zip(ids, notes, strict=True):
        for note in flight_notes:
            text = note if note in common else f"{flight or 'flight'}: {note}"
            if text not in joined:
                joined.append(text)
    out.attrs.pop("windval_notes", None)
    if joined:
        out.attrs["windval_notes"] = " | ".join(joined)
    contract.append_history(out, f"concatenated the estimates of {len(parts)} flights along time")
    return out


def summarise_estimate(ds: xr.Dataset, var: str = "wind_speed") -> dict[str, Any]:
    """Counts and the median of an estimate, over its unflagged samples.

    Parameters
    ----------
    ds : xarray.Dataset
        A wind estimate (:func:`estimate_wind`, :func:`estimate_winds`).
    var : str
        The variable summarised.

    Returns
    -------
    dict
        ``samples`` (all samples on ``time``), ``estimated`` (with a finite value),
        ``flagged`` (finite, with a QC bit set), ``flagged_fraction`` (of the estimated
        ones; NaN without any), ``median`` over the unflagged samples (NaN without any),
        and ``flag_counts`` (samples per QC meaning, among the estimated ones); the
        median is in the variable's own units.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> from windval import contract
    >>> speed = ("time", [1.0, 2.0, 9.0, np.nan])
    >>> ds = xr.Dataset({"wind_speed": speed}, coords={"time": range(4)})
    >>> ground = np.array([0, 0, 1, 1], dtype=bool)
    >>> ds = contract.add_qc(ds, "wind_speed", {"not_airborne": (ground, "on the ground")})
    >>> s = summarise_estimate(ds)
    >>> s["samples"], s["estimated"], s["flagged"], s["median"]
    (4, 3, 1, 1.5)
    """
    values = np.asarray(ds[var].values, dtype=np.float64)
    finite = np.isfinite(values)
    flagged = contract.qc_mask(ds, var).values & finite
    good = finite & ~flagged
    counts = {}
    qc_name = f"qc_{var}"
    if qc_name in ds:
        qc = ds[qc_name].values
        meanings = ds[qc_name].attrs["flag_meanings"].split()
        for meaning, mask in zip(
            meanings, np.atleast_1d(ds[qc_name].attrs["flag_masks"]), strict=True
        ):
            n = int((((qc & int(mask)) != 0) & finite).sum())
            if n:
                counts[meaning] = n
    return {
        "samples": int(values.size),
        "estimated": int(finite.sum()),
        "flagged": int(flagged.sum()),
        "flagged_fraction": float(flagged.sum() / finite.sum()) if finite.any() else float("nan"),
        "median": float(np.median(values[good])) if good.any() else float("nan"),
        "flag_counts": counts,
    }
