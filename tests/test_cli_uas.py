"""The UAS commands (estimate, calibrate) on real logs: inputs, options and their errors."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import xarray as xr

import windval
from windval.api import open_state
from windval.cli import main
from windval.config.aircraft import load_aircraft
from windval.uas.inflight import flight_corrections
from windval.uas.wind import estimate_wind

BIN_344 = "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"
BIN_364 = "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"
SDR = "asc_sodar/valcex_mcrae_20120101_first24records.sdr"
GILL = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt"
CROWE = "uas/crowe2020_solo_sonic/"
MARCH = CROWE + "data_032620-concat-solo.csv"
JUNE = CROWE + "drone_and_sonic_data_060320-concat-solo.csv"
ULOG_NO_GPS = "uas/px4_ulog/px4_auavx21_quad_sample.ulg"
ULOG_NO_VXY = "uas/px4_ulog/px4_cubeorange_vtol_sample_log_small.ulg"


def test_estimate_on_a_state_netcdf_equals_the_estimate_on_the_log(samples, tmp_path, capsys):
    state_nc = tmp_path / "state.nc"
    assert main(["convert", str(samples / BIN_344), "-o", str(state_nc)]) == 0
    a, b = tmp_path / "from-log.nc", tmp_path / "from-state.nc"
    assert main(["estimate", str(samples / BIN_344), "-o", str(a)]) == 0
    assert main(["estimate", str(state_nc), "-o", str(b)]) == 0
    capsys.readouterr()
    from_log, from_state = windval.open_dataset(a), windval.open_dataset(b)
    np.testing.assert_array_equal(from_state["time"].values, from_log["time"].values)
    np.testing.assert_allclose(from_state["wind_speed"], from_log["wind_speed"], rtol=1e-9)


def test_in_flight_says_what_it_found_on_a_log_without_the_manoeuvres(samples, tmp_path):
    # a real ALT_HOLD log: no trim sweep and no heading check, so the descriptor's trim and
    # the logged heading stay, and the output says so
    # (the same estimate as without the flag: tests/uas/test_heading.py, on arrays)
    out = tmp_path / "e.nc"
    assert main(["estimate", str(samples / BIN_344), "-o", str(out), "--in-flight"]) == 0
    est = windval.open_dataset(out)
    assert "no heading turn" in est.attrs["attitude_trim_source"]
    assert "no heading check" in est.attrs["heading_offset_source"]


def test_in_flight_on_a_one_second_log_is_refused_like_the_plain_estimate(
    samples, tmp_path, capsys
):
    # the truncated 64-KiB ArduPlane log (1 s, 10 samples): the in-flight corrections find
    # no manoeuvre in it (no traceback from a smoothing window longer than the log), and the
    # estimate refuses the fixed wing as it does without them (exit 2, one line)
    log = str(samples / "uas/ardupilot_bin/plane-3.8.2dev_pixracer_truncated64k_2017-10-29.BIN")
    for extra in ([], ["--in-flight"]):
        assert main(["estimate", log, "-o", str(tmp_path / "e.nc"), *extra]) == 2
        assert "fixed wing" in capsys.readouterr().err
    _, notes = flight_corrections(open_state(log), load_aircraft("3dr-solo-2018"))
    assert "no heading turn" in notes["trim"] and "no heading check" in notes["heading"]


def test_a_state_netcdf_keeps_its_grid_and_says_so(samples, tmp_path, capsys):
    state_nc = tmp_path / "state.nc"
    assert main(["convert", str(samples / BIN_344), "-o", str(state_nc)]) == 0
    out = tmp_path / "e.nc"
    assert main(["estimate", str(state_nc), "-o", str(out), "--rate-hz", "5"]) == 0
    err = capsys.readouterr().err
    assert "rate_hz 5 Hz not applied: the state file is on its 10 Hz grid" in err
    est = windval.open_dataset(out)
    assert "rate_hz 5 Hz not applied" in est.attrs["history"]
    assert np.all(np.diff(est["time"].values) == np.timedelta64(100, "ms"))


@pytest.mark.parametrize("path", [SDR, GILL])
def test_estimate_on_a_ground_sensor_says_it_is_not_a_flight_log(samples, tmp_path, capsys, path):
    assert main(["estimate", str(samples / path), "-o", str(tmp_path / "e.nc")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a flight log" in err[0] and str(samples / path) in err[0]
    assert "unknown option" not in err[0]


def test_estimate_errors_name_the_file_that_failed(samples, tmp_path, capsys):
    args = ["estimate", str(samples / BIN_344), str(samples / ULOG_NO_VXY), "-o", "x.nc"]
    assert main([*args, "--force-vehicle"]) == 2  # the ULog is of a VTOL
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"windval: error: {samples / ULOG_NO_VXY}: ")
    assert "no valid horizontal velocity" in err[0] and "v_xy_valid" in err[0]


def test_ulog_without_gps_time_gives_an_example_not_a_derived_time(samples, tmp_path, capsys):
    assert main(["estimate", str(samples / ULOG_NO_GPS), "-o", str(tmp_path / "e.nc")]) == 2
    err = capsys.readouterr().err
    assert "for example 2021-04-21T06:30:58Z: an example, not a time read from this log" in err
    assert "start_time=YYYY-MM-DDThh:mm:ssZ" in err


def test_estimate_of_several_logs_is_each_log_estimated_on_its_own(samples, tmp_path, capsys):
    out = tmp_path / "both.nc"
    assert main(["estimate", str(samples / BIN_364), str(samples / BIN_344), "-o", str(out)]) == 0
    capsys.readouterr()
    both = windval.open_dataset(out)
    solo = load_aircraft("3dr-solo-2018")
    parts = [estimate_wind(windval.open_dataset(samples / p), solo) for p in (BIN_344, BIN_364)]
    assert both.sizes["time"] == sum(p.sizes["time"] for p in parts)
    np.testing.assert_allclose(
        both["wind_speed"].values, np.concatenate([p["wind_speed"].values for p in parts])
    )
    assert "copter-3.4.4" in both.attrs["raw_files"] and "copter-3.6.4" in both.attrs["raw_files"]


def test_plausibility_note_is_one_sentence_once_and_quiet_silences_it(samples, tmp_path, capsys):
    logs = [str(samples / BIN_344), str(samples / BIN_364)]
    assert main(["estimate", *logs, "-o", str(tmp_path / "e.nc")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    notes = [line for line in err if "plausibility" in line]
    assert len(notes) == 1 and len(notes[0]) < 300 and notes[0].count(". ") == 0
    assert "aircraft_warning attribute" in notes[0]
    detail = windval.open_dataset(tmp_path / "e.nc").attrs["aircraft_warning"]
    assert detail.startswith("Physical plausibility") and len(detail) > 600
    assert main(["estimate", *logs, "-o", str(tmp_path / "q.nc"), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


def test_estimate_takes_utc_offset_and_notes_that_gps_time_needs_none(samples, tmp_path, capsys):
    out = tmp_path / "e.nc"
    assert main(["estimate", str(samples / BIN_344), "-o", str(out), "--utc-offset", "+05:30"]) == 0
    assert "utc_offset +5.5 h not applied: the flight log is timed by its own (GPS) clock" in (
        capsys.readouterr().err
    )
    assert "utc_offset +5.5 h not applied" in windval.open_dataset(out).attrs["history"]
    assert main(["estimate", str(samples / BIN_344), "-o", str(out), "--utc-offset", "abc"]) == 2
    assert "is not a UTC offset" in capsys.readouterr().err


# ------------------------------------------------------------------------------- calibrate


def test_calibrate_checks_every_input_before_writing(samples, tmp_path, capsys):
    out = tmp_path / "cal.yaml"
    args = ["calibrate", str(samples / MARCH), "-o", str(out), "--check", str(samples / SDR)]
    assert main(args) == 2
    assert "not a flight log" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("value", ["0", "-3", "nan", "inf", "abc"])
def test_calibrate_average_must_be_positive(samples, tmp_path, capsys, value):
    # Finding 8: nan gave a RuntimeWarning, then an internal error.
    out = tmp_path / "cal.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["calibrate", str(samples / MARCH), "-o", str(out), "--average", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("windval: error: Invalid value for '--average'")
    assert "finite number greater than 0" in err[0] or "not a number" in err[0]
    assert not out.exists()


def test_calibrate_average_needs_two_samples_per_window(samples, tmp_path, capsys):
    # Finding 12: --average 0.001 on 1 Hz data wrote "2445 windows of 0.001 s".
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", str(samples / MARCH), "-o", str(out), "--average", "0.001"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shorter than two samples" in err[0] and "2 s or more" in err[0]
    assert not out.exists()


def test_wind_time_constant_inf_is_refused_without_a_python_warning(samples, tmp_path, capsys):
    # Finding 8: "RuntimeWarning: divide by zero" before the rc-2 error.
    out = tmp_path / "e.nc"
    args = ["estimate", str(samples / BIN_344), "-o", str(out), "--wind-time-constant", "inf"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'--wind-time-constant': 'inf' is not a finite number" in err[0]


def test_a_tilt_calibrated_aircraft_estimates_tilt_without_warnings(samples, tmp_path, capsys):
    # Findings 7 and 8: the "calibrate first" note for a tilt-calibrated aircraft, and
    # "RuntimeWarning: invalid value in sqrt" where the 3.4.4 log turns over (95.6 deg of
    # tilt at 14:17:50.3, its crash): no estimate there.
    cal = tmp_path / "solo.yaml"
    assert main(["calibrate", str(samples / MARCH), "-o", str(cal)]) == 0
    capsys.readouterr()
    out = tmp_path / "tilt.nc"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        args = ["estimate", str(samples / BIN_344), "--aircraft", str(cal), "--method", "tilt"]
        assert main([*args, "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "note:" not in err and "Warning" not in err
    ds = windval.open_dataset(out)
    assert "aircraft_warning" not in ds.attrs
    state = open_state(samples / BIN_344)
    roll, pitch = np.radians(state["platform_roll"]), np.radians(state["platform_pitch"])
    upside_down = (np.cos(roll) * np.cos(pitch) < 0).values
    assert upside_down.sum() == 2
    assert np.isnan(ds["wind_speed"].values[upside_down]).all()
    assert np.isfinite(ds["wind_speed"].values[~upside_down & np.isfinite(roll.values)]).all()


def test_calibrate_refuses_a_fit_that_is_not_significant_unless_forced(samples, tmp_path, capsys):
    # Finding 6: a fit with a within its SE of zero was written with no warning. The
    # reference: the Gill sonic of Cape Verde 2017 moved onto the March flight's time.
    gill = windval.open_dataset(samples / GILL)
    state = open_state(samples / MARCH, rate_hz=1.0)
    moved = gill.assign_coords(time=gill["time"] - (gill["time"][0] - state["time"][0]))
    windval.to_netcdf(moved, tmp_path / "elsewhere.nc")
    out = tmp_path / "weak.yaml"
    args = ["calibrate", str(samples / MARCH), "--reference", str(tmp_path / "elsewhere.nc"),
            "--curve", "sqrt_tan"]  # fmt: skip
    assert main([*args, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the tilt fit is not significant: a = -1.9" in err[0]
    assert "--force" in err[0] and not out.exists()
    assert main([*args, "-o", str(out), "--force"]) == 0
    err = capsys.readouterr().err
    assert "note: WARNING: the tilt fit is not significant" in err
    assert load_aircraft(out).tilt_calibration.source.startswith("NOT SIGNIFICANT")
    est = tmp_path / "tilt.nc"
    assert main(["estimate", str(samples / BIN_344), "--aircraft", str(out), "--method", "tilt",
                 "-o", str(est)]) == 0  # fmt: skip
    assert "tilt calibration of 3dr-solo-2018-calibrated is not significant" in (
        capsys.readouterr().err
    )


def test_estimate_winds_takes_states_and_refuses_paths_clearly(samples):
    # Finding 8 was an AttributeError ('str' object has no attribute 'encoding') for a path;
    # the estimator takes datasets (issue 16: opening files is the API's), and says so.
    from windval.uas.wind import estimate_winds

    path = samples / BIN_344
    by_state = estimate_winds([open_state(path)])
    one = estimate_winds(open_state(p) for p in [path])
    np.testing.assert_array_equal(one["wind_speed"].values, by_state["wind_speed"].values)
    with pytest.raises(TypeError, match=r"takes UAS state datasets \(windval.open_state\)"):
        estimate_winds([str(path)])


@pytest.mark.parametrize(
    ("reference", "message"),
    [(SDR, "holds wind speed on (time, height)"), (BIN_344, "is a flight log (dataflash)")],
)
def test_calibrate_reference_must_be_an_anemometer(samples, tmp_path, capsys, reference, message):
    out = tmp_path / "cal.yaml"
    args = [
        "calibrate",
        str(samples / MARCH),
        "-o",
        str(out),
        "--reference",
        str(samples / reference),
    ]
    assert main([*args, "--utc-offset", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "not" in err[0]
    assert not out.exists()


def test_calibrate_a_state_netcdf_against_a_reference_file(samples, tmp_path, capsys):
    from windval import contract

    # The reference: the log's own sonic columns, written as a point-anemometer NetCDF.
    raw = windval.open_dataset(samples / MARCH, raw=True)
    ref = xr.Dataset(
        {
            "wind_speed": (
                "time",
                raw["reference_wind_speed"].values,
                contract.cf_attrs("wind_speed"),
            )
        },
        coords={"time": contract.time_coord(raw["time_reference"].values)},
    )
    ref.attrs = contract.global_attrs(
        title="sonic", source="sonic", raw_files=["march"], history="t", featureType="timeSeries"
    )
    windval.to_netcdf(ref, tmp_path / "sonic.nc")
    assert main(["convert", str(samples / MARCH), "-o", str(tmp_path / "state.nc")]) == 0
    own, other = tmp_path / "own.yaml", tmp_path / "other.yaml"
    assert main(["calibrate", str(samples / MARCH), "-o", str(own)]) == 0
    args = ["calibrate", str(tmp_path / "state.nc"), "--reference", str(tmp_path / "sonic.nc")]
    assert main([*args, "-o", str(other)]) == 0
    capsys.readouterr()
    a, b = load_aircraft(own).tilt_calibration, load_aircraft(other).tilt_calibration
    # Same data, the state on its 10 Hz grid instead of 1 Hz: the fit agrees closely.
    assert b.a.si() == pytest.approx(a.a.si(), rel=0.05)
    assert b.b.si() == pytest.approx(a.b.si(), abs=0.3)
    # Without --reference, a state file cannot supply reference columns: a clear error.
    assert main(["calibrate", str(tmp_path / "state.nc"), "-o", str(tmp_path / "x.yaml")]) == 2
    assert "keeps no reference wind columns" in capsys.readouterr().err


def test_open_state_refuses_a_netcdf_of_a_sonic(samples, tmp_path):
    windval.to_netcdf(windval.open_dataset(samples / GILL), tmp_path / "sonic.nc")
    with pytest.raises(windval.DataError, match="gill_windsonic data, no windval UAS state"):
        open_state(tmp_path / "sonic.nc")
    with pytest.raises(windval.DataError, match="not a flight log"):
        windval.open_dataset(tmp_path / "sonic.nc", rate_hz=10)


@pytest.mark.parametrize(
    ("option", "message"),
    [("rate_hz=abc", "rate_hz 'abc' is not a number"), ("rate_hz=0", "outside 0.1..1000 Hz")],
)
def test_bad_state_options_are_one_line_errors(samples, capsys, option, message):
    assert main(["info", str(samples / BIN_344), "--option", option]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "internal error" not in err[0]


def test_an_invalid_start_time_is_refused_even_where_gps_time_wins(samples, capsys):
    assert main(["info", str(samples / BIN_344), "--option", "start_time=yesterday"]) == 2
    assert "start_time 'yesterday' is not an ISO 8601 time" in capsys.readouterr().err


def test_calibrate_without_reference_columns_names_the_log(samples, tmp_path, capsys):
    assert main(["calibrate", str(samples / BIN_344), "-o", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"windval: error: {samples / BIN_344}: the log has no reference wind")


def test_estimate_summary_counts_every_sample_and_the_median_of_the_unflagged(
    samples, tmp_path, capsys
):
    # Finding 12: "726 samples" counted the finite ones (of 7006) and the median was over
    # flagged samples too (on the ground, outside the envelope ...).
    out = tmp_path / "e.nc"
    assert main(["estimate", str(samples / BIN_364), "-o", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    ds = xr.open_dataset(out)  # plain xarray and CF flag attributes as the oracle
    speed, qc = ds["wind_speed"].values, ds["qc_wind_speed"].values
    finite = np.isfinite(speed)
    good = finite & (qc == 0)
    n_flagged = int((finite & (qc != 0)).sum())
    assert f"{speed.size} samples, {int(finite.sum())} with an estimate" in line
    assert f"{n_flagged} ({100 * n_flagged / finite.sum():.0f} %) flagged (" in line
    attrs = ds["qc_wind_speed"].attrs
    bit = dict(zip(attrs["flag_meanings"].split(), attrs["flag_masks"], strict=True))[
        "not_airborne"
    ]
    assert f"not_airborne {int((finite & (qc & bit != 0)).sum())}" in line
    assert line.endswith(f"median speed of the {int(good.sum())} unflagged: "
                         f"{np.median(speed[good]):.2f} m/s")  # fmt: skip
    assert speed.size == 7006 and finite.sum() == 726


@pytest.mark.parametrize(
    ("log", "why"),
    [
        ("uas/mavlink_tlog/quadplane-3.10dev_sitl_vtol_2018-08-08.tlog", "its MAVLink WIND "
         "messages are all zero"),
        (BIN_364, "its EKF wind states are all zero"),
        ("uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-17.tlog", "none logged"),
    ],
)  # fmt: skip
def test_ekf_method_says_which_autopilot_wind_is_missing(samples, tmp_path, capsys, log, why):
    # Finding 12: a tlog with all-zero WIND messages was told "XKF2/NKF2 VWN/VWE all zero".
    args = ["estimate", str(samples / log), "--method", "ekf", "-o", str(tmp_path / "e.nc")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"no active autopilot EKF wind ({why}" in err[0]


QUADPLANE = "uas/mavlink_tlog/quadplane-3.10dev_sitl_vtol_2018-08-08.tlog"
PLANE = "uas/ardupilot_bin/plane-3.8.2dev_pixracer_truncated64k_2017-10-29.BIN"


def _quadplane_modes_and_params(path):
    """pymavlink as the oracle: the vehicle's mode names (HEARTBEAT) on the vehicle's UTC
    (the host's reception time corrected by the median SYSTEM_TIME offset) and its
    parameters."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path))
    modes, params, offsets = [], {}, []
    kinds = ["HEARTBEAT", "PARAM_VALUE", "SYSTEM_TIME"]
    while (msg := log.recv_match(type=kinds)) is not None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) != (1, 1):
            continue
        if msg.get_type() == "PARAM_VALUE":
            params[msg.param_id] = msg.param_value
        elif msg.get_type() == "SYSTEM_TIME":
            offsets.append(msg.time_unix_usec * 1e-6 - msg._timestamp)
        else:
            modes.append((msg._timestamp, mavutil.mode_string_v10(msg)))
    shift = float(np.median(offsets))
    return [(t + shift, m) for t, m in modes], params


@pytest.mark.parametrize(("log", "kind"), [(QUADPLANE, "VTOL"), (PLANE, "fixed wing")])
def test_non_multirotor_logs_are_refused_with_a_way_out(samples, tmp_path, capsys, log, kind):
    # Finding 5: a QuadPlane estimated with the Solo models gave 3.71 m/s (95 %: 27.9) in
    # a SITL wind of 0; the ArduPlane log was estimated too.
    out = tmp_path / "e.nc"
    assert main(["estimate", str(samples / log), "-o", str(out), "--method", "all"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"the log is of a {kind} (ArduPlane firmware with Q_ENABLE" in err[0]
    assert "--force-vehicle" in err[0] and "--method ekf" in err[0] and not out.exists()


def test_a_forced_quadplane_flags_its_forward_flight(samples, tmp_path, capsys):
    modes, params = _quadplane_modes_and_params(samples / QUADPLANE)
    assert params["Q_ENABLE"] == 1  # the oracle agrees: a QuadPlane
    out = tmp_path / "e.nc"
    args = ["estimate", str(samples / QUADPLANE), "-o", str(out), "--force-vehicle"]
    assert main(args) == 0
    capsys.readouterr()
    ds = windval.open_dataset(out)
    qc = ds["qc_wind_speed"]
    bits = dict(zip(qc.attrs["flag_meanings"].split(), qc.attrs["flag_masks"], strict=True))
    forward = (qc.values & bits["forward_flight"]) != 0
    ground = (qc.values & bits["not_airborne"]) != 0
    t = ds["time"].values.astype("datetime64[ns]").astype(np.int64) * 1e-9
    stamps = np.array([m[0] for m in modes])
    names = np.array([m[1] for m in modes])
    now = names[np.clip(np.searchsorted(stamps, t) - 1, 0, None)]
    changes = stamps[np.flatnonzero(names[1:] != names[:-1]) + 1]
    settled = np.min(np.abs(t[:, None] - changes[None, :]), axis=1) > 5.0
    wing = settled & ~ground & np.isin(now, ["GUIDED", "CIRCLE"])
    assert wing.sum() > 300 and forward[wing].all()  # flying on its wing: flagged
    hover = settled & ~ground & np.char.startswith(now.astype(str), "Q")
    assert hover.sum() > 300
    assert not forward[hover].any()  # in its VTOL modes it is rotor-borne


def test_calibrate_takes_a_rate_option_for_the_estimates_read(samples, tmp_path, capsys):
    """``--option rate_hz=...`` was passed beside calibrate's own 1-Hz read: an internal
    error (TypeError).  The fit stays on the 1-s grid (the same descriptor's curve as
    without the option); the rate is the estimates' read, on which DRBWindPro's error
    scale is measured."""
    plain, fast = tmp_path / "plain.yaml", tmp_path / "fast.yaml"
    assert main(["calibrate", str(samples / MARCH), "-o", str(plain), "--average", "60"]) == 0
    args = ["calibrate", str(samples / MARCH), "-o", str(fast), "--average", "60"]
    assert main([*args, "--option", "rate_hz=2"]) == 0
    capsys.readouterr()
    a, b = load_aircraft(plain).tilt_calibration, load_aircraft(fast).tilt_calibration
    assert (a.a.value, a.b.value) == (b.a.value, b.b.value)


def test_calibrate_trim_without_a_turn_or_with_a_reference_is_one_line(samples, tmp_path, capsys):
    # the real ALT_HOLD log has no heading turn: nothing to pool, nothing written
    out = tmp_path / "trimmed.yaml"
    assert main(["calibrate", "--trim", str(samples / BIN_344), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "no flight has a heading turn" in err and len(err.splitlines()) == 1
    assert not out.exists()
    ref = str(samples / GILL)
    assert (
        main(["calibrate", "--trim", str(samples / BIN_344), "-o", str(out), "--reference", ref])
        == 2
    )
    assert "takes no --reference" in capsys.readouterr().err
