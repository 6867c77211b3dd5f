"""End-to-end conventions through files: simulate -> DataFlash log -> state -> wind.

Sign and frame conventions of the wind, the tilt, the commanded angles and the sticks;
UTC of the boot-clock fit (drift, leap seconds); segmentation of simulated climbs; and
calibration against references on other time grids.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import windval
from windval.config.aircraft import load_aircraft
from windval.errors import DataError
from windval.simulate import write_dataflash_log
from windval.simulate.linear import FlightPlan, SensorNoise, simulate_flight
from windval.state.segments import segment_flight
from windval.uas.calibration import calibrate
from windval.uas.models import linear_model, steady_tilt_gains

BIN_364 = "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"


@pytest.fixture(scope="module")
def solo():
    return load_aircraft("3dr-solo-2018")


def _steady(speed: float, from_deg: float):
    f = np.radians(from_deg)

    def wind(h):
        return np.full_like(h, -speed * np.cos(f)), np.full_like(h, -speed * np.sin(f))

    return wind


def _utc(s: str) -> np.datetime64:
    return np.datetime64(s.rstrip("Z"), "ns")


@pytest.mark.parametrize("heading", [0.0, 65.0, 300.0])
@pytest.mark.parametrize("from_deg", [0.0, 90.0, 180.0, 270.0])
def test_steady_wind_direction_tilt_and_command_signs(solo, tmp_path, heading, from_deg):
    sim = simulate_flight(
        solo,
        FlightPlan(hover_time=60.0),
        wind=_steady(1.5, from_deg),
        turbulence=False,
        heading_deg=heading,
        seed=1,
    )
    ds = windval.open_dataset(write_dataflash_log(sim, tmp_path / "w.bin"))
    w = windval.estimate_wind(ds)
    late = slice(200, None)  # after the filter has settled
    we, wn = np.nanmean(w["eastward_wind"][late]), np.nanmean(w["northward_wind"][late])
    f = np.radians(from_deg)
    assert we == pytest.approx(-1.5 * np.sin(f), abs=0.1)
    assert wn == pytest.approx(-1.5 * np.cos(f), abs=0.1)
    d = w["wind_from_direction"].values[late]
    err = np.degrees(np.angle(np.nanmean(np.exp(1j * np.radians(d - from_deg)))))
    assert abs(err) < 2.0
    # Tilt into the wind: the heading-frame wind (moving towards) has the sign of the pitch
    # gain times the pitch, and of the roll gain times the roll.
    psi = np.radians(heading)
    wx = np.cos(psi) * -np.cos(f) * 1.5 + np.sin(psi) * -np.sin(f) * 1.5
    wy = -np.sin(psi) * -np.cos(f) * 1.5 + np.cos(psi) * -np.sin(f) * 1.5
    k = steady_tilt_gains(linear_model(solo, 0.0))
    pitch, roll = float(ds["platform_pitch"].mean()), float(ds["platform_roll"].mean())
    if abs(wx) > 0.3:
        assert np.sign(pitch) == np.sign(wx / k.k_x)
        assert np.sign(float(ds["commanded_pitch"].mean())) == np.sign(pitch)
        assert np.sign(float(ds["stick_pitch"].mean())) == np.sign(pitch)  # back = nose up
    if abs(wy) > 0.3:
        assert np.sign(roll) == np.sign(wy / k.k_y)
        assert np.sign(float(ds["commanded_roll"].mean())) == np.sign(roll)
        assert np.sign(float(ds["stick_roll"].mean())) == np.sign(roll)  # right = right down
    if from_deg == 0.0 and heading == 0.0:
        assert pitch < 0  # nose north into a north wind: nose down
    if from_deg == 90.0 and heading == 0.0:
        assert roll > 0  # nose north, wind from the east: right wing down


@pytest.mark.parametrize(
    ("start", "drift"),
    [
        ("2018-06-05T22:05:00Z", -200.0),
        ("2018-06-05T22:05:00Z", 200.0),
        ("2016-06-05T12:00:00Z", 0.0),  # GPS - UTC = 17 s
        ("2016-12-31T23:59:40Z", -200.0),  # the 2017 leap second during the flight
        ("2016-12-31T23:59:40Z", 200.0),
    ],
)
def test_utc_grid_matches_the_simulated_start(solo, tmp_path, start, drift):
    sim = simulate_flight(solo, FlightPlan(hover_time=40.0), seed=2)
    path = write_dataflash_log(sim, tmp_path / "t.bin", start_utc=start, clock_drift_ppm=drift)
    ds = windval.open_dataset(path)
    assert ds.attrs["time_fit_fixes_rejected"] == 0
    assert ds.attrs["time_fit_residual_max_abs_s"] < 0.002
    assert ds.attrs["time_fit_drift_ppm"] == pytest.approx(drift, abs=5.0)
    # The grid point nearest the start holds the first simulated roll.
    t0 = _utc(start)
    t = ds["time"].values
    lag = (t - t0).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    assert 0.0 <= lag[0] < 0.1 + 0.003
    truth = np.interp(lag, sim.time, np.degrees(sim.roll))
    assert np.nanmax(np.abs(ds["platform_roll"].values - truth)) < 0.05


@pytest.mark.parametrize("rate", [0.5, 1.0, 1.5, 2.0])
def test_simulated_climb_segments_report_the_climb_rate(solo, tmp_path, rate):
    plan = FlightPlan(
        start_height=10.0, hover_time=20.0, climb_rate=rate, top_height=50.0, final_hover=20.0
    )
    sim = simulate_flight(solo, plan, seed=2)
    seg = segment_flight(windval.open_dataset(write_dataflash_log(sim, tmp_path / "c.bin")))
    climbs = seg[seg.kind == "climb"]
    assert len(climbs) == 1
    assert climbs.iloc[0].mean_ascent_rate == pytest.approx(rate, abs=0.1)
    # The log starts and ends in the air: no take-off, no landing.
    assert not seg.kind.isin(["takeoff", "landing"]).any()


def test_hover_log_in_the_air_has_no_takeoff(solo, tmp_path):
    sim = simulate_flight(solo, FlightPlan(hover_time=30.0), seed=4)
    seg = segment_flight(windval.open_dataset(write_dataflash_log(sim, tmp_path / "h.bin")))
    assert list(seg[seg.kind != "mode"].kind) == ["hover"]


def test_real_short_hovers_have_one_takeoff_and_landing_per_flight(samples):
    seg = segment_flight(windval.open_dataset(samples / BIN_364))
    flight = seg[seg.kind.isin(["takeoff", "hover", "landing"])]
    assert list(flight.kind) == ["takeoff", "hover", "landing"] * 2


@pytest.fixture(scope="module")
def hover(solo, tmp_path_factory):
    wind = _steady(2.5, 127.0)
    sim = simulate_flight(solo, FlightPlan(hover_time=200.0), wind=wind, seed=3, heading_deg=30)
    ds = windval.open_dataset(write_dataflash_log(sim, tmp_path_factory.mktemp("cal") / "c.bin"))
    return sim, ds


def _reference(sim, rate_hz: float, *, offset_s: float = 0.0, shift_s: float = 0.0):
    t = np.arange(offset_s, sim.time[-1], 1.0 / rate_hz)
    wn = np.interp(t, sim.time, sim.wind_north)
    we = np.interp(t, sim.time, sim.wind_east)
    time = _utc("2018-06-05T22:05:00Z") + np.round((t + shift_s) * 1e9).astype("timedelta64[ns]")
    return xr.Dataset(
        {
            "wind_speed": ("time", np.hypot(wn, we)),
            "wind_from_direction": ("time", np.degrees(np.arctan2(-we, -wn)) % 360.0),
        },
        coords={"time": time},
    )


@pytest.mark.parametrize(("rate_hz", "offset_s"), [(4.0, 0.0), (1.0, 0.5)])
def test_calibrate_against_a_reference_on_another_grid(solo, hover, rate_hz, offset_s):
    sim, ds = hover
    k = steady_tilt_gains(linear_model(solo, 0.0))
    new, rep = calibrate(ds, _reference(sim, rate_hz, offset_s=offset_s), solo)
    assert rep["tilt"].n >= 17
    gains = rep["axis_gains"]
    assert gains.k_x == pytest.approx(k.k_x, rel=0.1)
    assert gains.k_y == pytest.approx(k.k_y, rel=0.1)
    # The models are calibrated now: the base's "calibrate first" warning is gone (finding 7).
    assert solo.warning and new.warning is None


def test_calibrate_skips_nans_in_the_reference(solo, hover):
    sim, ds = hover
    clean = _reference(sim, 4.0)
    ref = clean.copy(deep=True)
    ref["wind_speed"].values[::37] = np.nan  # one missing sample every 9 s
    ref["wind_from_direction"].values[5::37] = np.nan
    _, rep_clean = calibrate(ds, clean, solo)
    _, rep = calibrate(ds, ref, solo)
    assert rep["tilt"].n >= rep_clean["tilt"].n - 1
    assert rep["tilt"].a == pytest.approx(rep_clean["tilt"].a, rel=0.02)
    assert rep["axis_gains"].k_x == pytest.approx(rep_clean["axis_gains"].k_x, rel=0.02)
    assert rep["axis_gains"].k_y == pytest.approx(rep_clean["axis_gains"].k_y, rel=0.02)


@pytest.mark.parametrize("shift_s", [-10_000.0, 10_000.0])
def test_calibrate_with_a_reference_outside_the_flight_is_a_clear_error(solo, hover, shift_s):
    sim, ds = hover
    with pytest.raises(DataError, match="no valid speed during the UAS record"):
        calibrate(ds, _reference(sim, 4.0, shift_s=shift_s), solo)


def test_gps_velocity_fallback_keeps_the_wind_direction(solo, tmp_path):
    # No navigation-filter velocity: the state falls back to GPS speed/course and VZ.
    sim = simulate_flight(
        solo,
        FlightPlan(hover_time=60.0),
        wind=_steady(1.5, 225.0),
        turbulence=False,
        noise=SensorNoise(0.5, 1.0, 1.0, 0.1, 0.15),
        heading_deg=300.0,
        seed=6,
    )
    from windval.io.dataflash.reader import read_dataflash
    from windval.io.logs.dataflash import streams_from_messages
    from windval.io.report import ReadReport
    from windval.state.build import build_state

    path = write_dataflash_log(sim, tmp_path / "g.bin")
    log = read_dataflash(path)
    messages = {k: v for k, v in log.messages.items() if k != "XKF1"}
    streams = streams_from_messages(
        messages,
        params=log.params,
        text=[t for _, t in log.text],
        fmt="dataflash",
        path=str(path),
        report=ReadReport(path=str(path), format="dataflash"),
    )
    ds = build_state(streams)
    assert "GPS" in ds["velocity_north"].attrs["source"]
    w = windval.estimate_wind(ds)
    d = w["wind_from_direction"].values[200:]
    err = np.degrees(np.angle(np.nanmean(np.exp(1j * np.radians(d - 225.0)))))
    assert abs(err) < 2.0


def test_twin_position_and_gps_velocity_between_fixes(solo, tmp_path):
    # 1 m/s north, 0.5 m/s east, fixes every 0.2 s on the 0.1 s grid (NaN in between);
    # GPS rows written every 0.1 s.
    from dataclasses import replace

    sim = simulate_flight(solo, FlightPlan(hover_time=60.0), wind=None, seed=7)
    fix = np.isfinite(sim.vn)
    moving = replace(
        sim,
        vn=np.where(fix, 1.0, np.nan),
        ve=np.where(fix, 0.5, np.nan),
        vd=np.where(fix, 0.0, np.nan),
    )
    path = write_dataflash_log(moving, tmp_path / "m.bin", gps_interval_s=0.1)
    raw = windval.open_dataset(path, raw=True)
    lat = raw["position_lat"].values
    north = (lat[-1] - lat[0]) * 111_320.0
    assert north == pytest.approx(60.0, abs=0.5)
    assert np.allclose(raw["gps_speed"].values[1:], np.hypot(1.0, 0.5), atol=0.02)
    assert np.allclose(raw["gps_course"].values[1:], np.degrees(np.arctan2(0.5, 1.0)), atol=0.5)


def test_heading_across_north_on_a_finer_grid(solo, tmp_path):
    # Heading 0 with 1 deg yaw noise: the logged yaw jumps between ~359 and ~1 deg.
    sim = simulate_flight(
        solo,
        FlightPlan(hover_time=40.0),
        wind=_steady(1.5, 90.0),
        turbulence=False,
        seed=8,
        heading_deg=0.0,
    )
    ds = windval.open_dataset(write_dataflash_log(sim, tmp_path / "n.bin"), rate_hz=50)
    yaw = ds["platform_yaw"].values
    assert np.isfinite(yaw).all() and ((yaw >= 0) & (yaw < 360)).all()
    assert np.abs((yaw + 180.0) % 360.0 - 180.0).max() < 5.0
    w = windval.estimate_wind(ds)
    d = w["wind_from_direction"].values[1000:]
    assert abs(np.degrees(np.angle(np.nanmean(np.exp(1j * np.radians(d - 90.0)))))) < 2.0
