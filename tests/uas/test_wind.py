"""Wind from UAS datasets end to end: simulated DataFlash logs, real logs, calibration."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import windval
from tests.conftest import cf_high_priority_failures
from windval import contract
from windval.cli import main
from windval.config.aircraft import load_aircraft
from windval.errors import DataError, ModelError
from windval.io.netcdf import to_netcdf
from windval.simulate import write_dataflash_log
from windval.simulate.linear import FlightPlan, simulate_flight
from windval.uas.calibration import (
    apply_axis_gains,
    calibrate,
    evaluate_tilt,
    fit_axis_gains,
    tilt_angle,
)
from windval.uas.models import linear_model, steady_tilt_gains
from windval.uas.wind import estimate_wind

START = np.datetime64("2018-06-05T22:05:00", "ns")
CROWE = "uas/crowe2020_solo_sonic/"


@pytest.fixture(scope="module")
def solo():
    return load_aircraft("3dr-solo-2018")


def _truth_on(w: xr.Dataset, sim) -> tuple[np.ndarray, np.ndarray]:
    t_sim = (START + (sim.time * 1e9).astype(np.int64).astype("timedelta64[ns]")).astype(np.int64)
    t = w["time"].values.astype(np.int64)
    return np.interp(t, t_sim, sim.wind_north), np.interp(t, t_sim, sim.wind_east)


def _vector_errors(wn, we, tn, te):
    speed = np.hypot(np.nanmean(wn), np.nanmean(we)) - np.hypot(np.mean(tn), np.mean(te))
    d_est = np.degrees(np.arctan2(-np.nanmean(we), -np.nanmean(wn)))
    d_tru = np.degrees(np.arctan2(-np.mean(te), -np.mean(tn)))
    return speed, (d_est - d_tru + 180.0) % 360.0 - 180.0


@pytest.fixture(scope="module")
def hover_log(solo, tmp_path_factory):
    sim = simulate_flight(solo, FlightPlan(hover_time=420.0), seed=11)
    path = write_dataflash_log(sim, tmp_path_factory.mktemp("twin") / "hover.bin")
    return sim, path


def test_hover_from_a_dataflash_log_meets_the_accuracy_targets(hover_log):
    sim, path = hover_log
    ds = windval.open_dataset(path)
    assert ds.attrs["time_fit_drift_ppm"] == pytest.approx(-25.0, abs=0.5)
    w = estimate_wind(ds)
    tn, te = _truth_on(w, sim)
    t_s = (w["time"].values - w["time"].values[0]) / np.timedelta64(1, "s")
    keep = (t_s >= 60) & (t_s < 360)
    speed_err, dir_err = _vector_errors(
        w["northward_wind"].values[keep], w["eastward_wind"].values[keep], tn[keep], te[keep]
    )
    assert abs(speed_err) < 0.05
    assert abs(dir_err) < 1.0
    # 60-s vector averages: RMSE below 0.1 m/s.
    errs = []
    for k in range(60, 360, 60):
        sl = (t_s >= k) & (t_s < k + 60)
        errs.append(
            _vector_errors(w.northward_wind.values[sl], w.eastward_wind.values[sl], tn[sl], te[sl])[
                0
            ]
        )
    assert np.sqrt(np.mean(np.square(errs))) < 0.1
    assert contract.validate(w) == []
    assert float(w["eastward_wind_standard_error"].median()) > 0


def test_climb_profile_in_10_m_bins(solo, tmp_path):
    plan = FlightPlan(start_height=10.0, hover_time=60.0, climb_rate=1.0, top_height=120.0)
    sim = simulate_flight(solo, plan, seed=5)
    ds = windval.open_dataset(write_dataflash_log(sim, tmp_path / "climb.bin"))
    w = estimate_wind(ds)
    tn, te = _truth_on(w, sim)
    h = w["height"].values
    climbing = np.abs(w["ascent_rate_model"].values - 1.0) < 1e-6
    climbing &= contract.qc_mask(w, "eastward_wind", ["model_switch_transient"]).values == 0
    n_bins = 0
    for lo in range(20, 120, 10):
        sl = climbing & (h >= lo) & (h < lo + 10)
        if sl.sum() < 50:
            continue
        n_bins += 1
        s_err, d_err = _vector_errors(
            w.northward_wind.values[sl], w.eastward_wind.values[sl], tn[sl], te[sl]
        )
        assert abs(s_err) < 0.2, f"bin {lo} m: speed error {s_err:.3f}"
        assert abs(d_err) < 5.0, f"bin {lo} m: direction error {d_err:.2f}"
    assert n_bins >= 8


def test_methods_side_by_side_and_their_errors(hover_log, solo):
    _, path = hover_log
    ds = windval.open_dataset(path)
    w = estimate_wind(ds, method="all")
    assert {"eastward_wind", "eastward_wind_steady"} <= set(w.data_vars)
    assert "tilt baseline not computed" in w.attrs["windval_notes"]
    assert "ekf baseline not computed" in w.attrs["windval_notes"]
    with pytest.raises(ModelError, match="calibrate"):
        estimate_wind(ds, method="tilt")
    with pytest.raises(DataError, match="EKF"):
        estimate_wind(ds, method="ekf")
    with pytest.raises(DataError, match="lacks"):
        estimate_wind(ds.drop_vars("velocity_north"))
    smooth = estimate_wind(ds, smooth=True)
    assert smooth.attrs["method"] == "drbwindpro-smoothed"
    assert "upward_air_velocity" not in w
    vertical = estimate_wind(ds, include_vertical=True)
    assert vertical["upward_air_velocity"].attrs["standard_name"] == "upward_air_velocity"
    with pytest.raises(ModelError, match="vertical"):
        estimate_wind(ds, method="steady", include_vertical=True)


def test_real_log_estimate_is_cf_and_round_trips(samples, tmp_path):
    ds = windval.open_dataset(
        samples / "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"
    )
    w = estimate_wind(ds, method="all")
    assert contract.validate(w) == []
    path = to_netcdf(w, tmp_path / "wind.nc")
    xr.testing.assert_identical(w, windval.open_dataset(path))
    assert cf_high_priority_failures(path, tmp_path) == []


def test_cli_estimate(hover_log, tmp_path, capsys):
    _, path = hover_log
    out = tmp_path / "wind.nc"
    assert main(["estimate", str(path), "-o", str(out), "--method", "all"]) == 0
    assert "wrote" in capsys.readouterr().out
    w = windval.open_dataset(out)
    assert contract.by_standard_name(w, "eastward_wind").name == "eastward_wind"


def _crowe(samples, name, **options):
    state = windval.open_dataset(samples / CROWE / name, rate_hz=1.0, **options)
    raw = windval.open_dataset(samples / CROWE / name, raw=True, **options)
    ref = xr.Dataset(
        {
            "wind_speed": ("time", raw["reference_wind_speed"].values),
            "wind_from_direction": ("time", raw["reference_wind_from_direction"].values),
        },
        coords={"time": raw["time_reference"].values},
    )
    return state, ref


def test_tilt_calibration_on_real_solo_data_fit_one_day_check_the_other(samples, solo):
    march, march_ref = _crowe(samples, "data_032620-concat-solo.csv")
    june, june_ref = _crowe(samples, "drone_and_sonic_data_060320-concat-solo.csv", utc_offset=0)
    new, report = calibrate(march, march_ref, solo, curve="linear", average_s=10.0)
    fit = report["tilt"]
    assert report["axis_gains"] is None  # the Crowe files have no heading
    # About 1 degree of tilt per m/s, not the 7-10 of the published models.
    assert 0.8 < fit.degrees_per_ms < 1.3
    k = steady_tilt_gains(linear_model(solo, 0.0))
    assert np.degrees(1 / abs(k.k_x)) > 7
    assert fit.a_se > 0 and fit.b_se > 0
    assert new.tilt_calibration is not None and new.tilt_calibration.a.se == pytest.approx(fit.a_se)
    t0 = june["time"].values[0]
    ts = (june["time"].values - t0) / np.timedelta64(1, "s")
    tr = (june_ref["time"].values - t0) / np.timedelta64(1, "s")
    ref = np.interp(ts, tr, june_ref["wind_speed"].values)
    tilt = tilt_angle(np.radians(june.platform_roll.values), np.radians(june.platform_pitch.values))
    check = evaluate_tilt(fit, ts, tilt, ref)
    # Measured: RMSE 0.69 m/s, bias +0.43 m/s over 231 10-s windows (mean wind 2.8 m/s).
    assert check["rmse"] < 0.8
    assert check["r"] > 0.7


def test_axis_gains_recover_a_known_truth(solo):
    # Truth: drag derivatives 5x smaller than published, so 5x less tilt per m/s of wind.
    truth = solo
    for rate in solo.ascent_rates:
        p = solo.parameters(rate)
        truth = truth.with_parameter(rate, "X_u", p["X_u"].value * 0.2)
        truth = truth.with_parameter(rate, "Y_v", p["Y_v"].value * 0.2)
    k_true = steady_tilt_gains(linear_model(truth, 0.0))

    def wind(h):
        return np.full_like(h, 1.5), np.full_like(h, -2.0)

    sim = simulate_flight(truth, FlightPlan(hover_time=1800.0), wind=wind, seed=3, heading_deg=30)
    fix = np.isfinite(sim.vn)
    vn = np.interp(sim.time, sim.time[fix], sim.vn[fix])
    ve = np.interp(sim.time, sim.time[fix], sim.ve[fix])
    # Long windows: the steady relation holds once the 7-s velocity response has settled.
    gains = fit_axis_gains(
        sim.time,
        sim.roll,
        sim.pitch,
        sim.yaw,
        vn,
        ve,
        sim.wind_north,
        sim.wind_east,
        average_s=30.0,
    )
    assert gains.k_x == pytest.approx(k_true.k_x, rel=0.05)
    assert gains.k_y == pytest.approx(k_true.k_y, rel=0.05)
    cal = apply_axis_gains(solo, gains, note="test")
    k_cal = steady_tilt_gains(linear_model(cal, 0.0))
    assert k_cal.k_x == pytest.approx(gains.k_x, rel=1e-9)
    assert any("steady gains k_x" in h and "every ascent rate" in h for h in cal.history)


def test_cli_calibrate_writes_a_loadable_aircraft(samples, tmp_path, capsys):
    out = tmp_path / "my-solo.yaml"
    args = [
        "calibrate",
        str(samples / CROWE / "data_032620-concat-solo.csv"),
        "-o",
        str(out),
        "--check",
        str(samples / CROWE / "drone_and_sonic_data_060320-concat-solo.csv"),
        "--option",
        "utc_offset=0",
    ]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "deg of tilt per m/s" in text and "check" in text
    cal = load_aircraft(out)
    assert cal.tilt_calibration is not None
    assert cal.name == "3dr-solo-2018-calibrated"


def test_tilt_method_with_a_calibrated_aircraft_on_a_log_without_heading(samples, tmp_path):
    out = tmp_path / "cal.yaml"
    csv = samples / CROWE / "data_032620-concat-solo.csv"
    assert main(["calibrate", str(csv), "-o", str(out)]) == 0
    state = windval.open_dataset(csv, rate_hz=1.0)
    w = estimate_wind(state, aircraft=str(out), method="tilt")
    assert np.isnan(w["wind_from_direction"]).all()
    # no ground velocity in the log: translation cannot be checked, and the output says so
    # once (a bit on every sample would leave this hover nothing to compare with the sonic)
    assert "velocity_north" not in state
    nowhere = "tilt: translation not checked on any sample (no ground (GPS) velocity)"
    assert nowhere in w.attrs["windval_notes"]
    assert not contract.qc_mask(w, "wind_speed").values.any()
    raw = windval.open_dataset(csv, raw=True)
    ref_mean = float(np.mean(raw["reference_wind_speed"]))
    assert float(np.nanmean(w["wind_speed"])) == pytest.approx(ref_mean, abs=0.3)


def test_each_flights_translation_note_survives_concatenation(samples, tmp_path, capsys):
    from windval.uas.wind import estimate_winds

    cal = tmp_path / "cal.yaml"
    csv = samples / CROWE / "data_032620-concat-solo.csv"
    assert main(["calibrate", str(csv), "-o", str(cal)]) == 0
    tlogs = samples / "uas/mavlink_tlog"
    blind = windval.open_dataset(tlogs / "copter-3.5.7_pixhawk_auto_2018-09-17.tlog")
    blind = blind.drop_vars(["velocity_north", "velocity_east", "velocity_down"])
    seeing = windval.open_dataset(tlogs / "copter-3.5.7_pixhawk_auto_2018-09-25.tlog")
    both = estimate_winds([seeing, blind], str(cal), "tilt")
    notes = both.attrs["windval_notes"].split(" | ")
    # one flight has a velocity (its gaps > 1 s flagged; the gaps are the state grid's causal
    # rule, state.build.long_gaps), the other none: each said, named
    assert any("2018-09-25: tilt: translation not checked on 195 of 13938" in n for n in notes)
    assert any("2018-09-17: tilt: translation not checked on any sample" in n for n in notes)
    capsys.readouterr()
    out = tmp_path / "w.nc"
    args = ["estimate", str(csv), "--aircraft", str(cal), "--method", "tilt", "-o", str(out)]
    assert main(args) == 0
    assert "translation not checked on any sample" in capsys.readouterr().err


def test_estimate_on_a_very_short_real_log(samples):
    # The truncated Plane sample gives only ten grid points: shorter than the smoothing window.
    ds = windval.open_dataset(
        samples / "uas/ardupilot_bin/plane-3.8.2dev_pixracer_truncated64k_2017-10-29.BIN"
    )
    w = estimate_wind(ds, method="steady", force_vehicle=True)  # a fixed wing: forced
    assert w.sizes["time"] == ds.sizes["time"] == 10


def test_ekf_baseline_passes_the_state_ekf_wind_through(hover_log):
    _, path = hover_log
    ds = windval.open_dataset(path)
    n = ds.sizes["time"]
    vn, ve = np.full(n, -2.0), np.full(n, 1.0)  # moving towards south-east: from NW
    speed, direction = contract.wind_speed_direction(vn, ve)
    ds = ds.assign(
        northward_wind_ekf=("time", vn),
        eastward_wind_ekf=("time", ve),
        wind_speed_ekf=("time", speed),
        wind_from_direction_ekf=("time", direction),
    )
    w = estimate_wind(ds, method="ekf")
    np.testing.assert_allclose(w["wind_speed"], np.hypot(2.0, 1.0))
    np.testing.assert_allclose(w["wind_from_direction"], np.degrees(np.arctan2(-1.0, 2.0)) % 360)
    both = estimate_wind(ds, method="all")
    np.testing.assert_allclose(both["eastward_wind_ekf"], 1.0)


BIN_344 = "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"


def test_estimate_winds_names_the_file_of_a_failing_flight_and_refuses_overlaps(samples, solo):
    from windval.errors import ConfigError
    from windval.uas.wind import concat_estimates, estimate_winds

    state = windval.open_dataset(samples / BIN_344)
    broken = state.drop_vars("velocity_north")
    broken.encoding["source"] = "flight-7.bin"
    with pytest.raises(DataError, match=r"^flight-7\.bin: the UAS dataset lacks velocity_north"):
        estimate_winds([state, broken], solo)
    # The same flight twice overlaps itself: one time axis cannot hold both.
    with pytest.raises(DataError, match="overlap in time"):
        estimate_winds([state, state], solo)
    one = estimate_wind(state, solo)
    assert concat_estimates([one]) is one
    with pytest.raises(ConfigError, match="differ in method"):
        concat_estimates([one, estimate_wind(state, solo, method="steady")])
    with pytest.raises(ConfigError, match="no wind estimates"):
        concat_estimates([])
    # The estimator takes datasets; opening a log is the API's (windval.open_state).
    with pytest.raises(TypeError, match="takes UAS state datasets"):
        estimate_winds([samples / BIN_344], solo)


def test_no_valid_horizontal_velocity_is_named(samples, solo):
    state = windval.open_dataset(samples / BIN_344)
    state["velocity_north"][:] = np.nan
    with pytest.raises(DataError, match="no valid horizontal velocity"):
        estimate_wind(state, solo)


TLOG_0917 = "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-17.tlog"


def _autopilot_armed_and_height(path):
    """pymavlink as the oracle: the autopilot's HEARTBEAT armed bit and its
    GLOBAL_POSITION_INT height above home, on the log's host clock."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path))
    beats, heights = [], []
    while (msg := log.recv_match(type=["HEARTBEAT", "GLOBAL_POSITION_INT"])) is not None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) != (1, 1):
            continue
        if msg.get_type() == "HEARTBEAT":
            beats.append((msg._timestamp, bool(msg.base_mode & 128)))  # MAV_MODE_FLAG_SAFETY_ARMED
        else:
            heights.append((msg._timestamp, msg.relative_alt / 1000.0))
    return np.array(beats), np.array(heights)


def test_samples_on_the_ground_are_flagged_not_airborne(samples):
    # Finding 10: estimates on the ground were unflagged (tlogs have minutes on the ground).
    path = samples / TLOG_0917
    state = windval.open_dataset(path)
    est = estimate_wind(state)
    qc = est["qc_wind_speed"]
    bit = qc.attrs["flag_masks"][qc.attrs["flag_meanings"].split().index("not_airborne")]
    assert bit == 128  # the earlier bits keep their values
    flagged = (qc.values & bit) != 0
    beats, heights = _autopilot_armed_and_height(path)
    t = state["time"].values.astype("datetime64[ns]").astype(np.int64) * 1e-9
    last = np.searchsorted(beats[:, 0], t) - 1
    armed = np.where(last >= 0, beats[np.clip(last, 0, None), 1], 0).astype(bool)
    # away from an arming change (the host clock of the tlog is ~2 s off GPS time)
    changes = beats[np.flatnonzero(np.diff(beats[:, 1])) + 1, 0]
    settled = np.min(np.abs(t[:, None] - changes[None, :]), axis=1) > 5.0
    height = np.interp(t, heights[:, 0], heights[:, 1])
    assert (~armed & settled).sum() > 4000  # minutes on the ground, disarmed
    assert flagged[~armed & settled].all()
    assert not flagged[(height > 3.0) & settled].any()  # in the air: never this bit
    low = armed & settled & (height < 0.3)
    # armed on the ground: measured 135 of 156 flagged; the other 21 are the first 1-2 s of
    # a climb-out (0.5-2.2 m up and climbing at 0.6-1.7 m/s in the GPS-timed state, while
    # the host-timed GLOBAL_POSITION_INT still says < 0.3 m)
    assert low.sum() > 100 and flagged[low].mean() > 0.8
