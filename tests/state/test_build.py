"""Tests of GPS time, the boot-clock fit, the UAS state dataset and segmentation."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import windval
from tests.conftest import cf_high_priority_failures
from windval import contract
from windval.clock import fit_boot_clock, gps_minus_utc, gps_to_utc
from windval.errors import DataError
from windval.io.logs.streams import UasStreams
from windval.io.netcdf import to_netcdf
from windval.io.report import ReadReport
from windval.state.build import build_state, long_gaps, normalise_stick
from windval.state.segments import segment_flight

BIN_344 = "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"
BIN_364 = "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"
BIN_PLANE = "uas/ardupilot_bin/plane-3.8.2dev_pixracer_truncated64k_2017-10-29.BIN"


@pytest.mark.parametrize(
    ("gps_iso", "offset"),
    [
        ("1980-01-06T00:00:00", 0),
        ("2016-12-31T23:59:59", 17),
        ("2017-01-01T00:00:17.999", 17),  # UTC 2016-12-31T23:59:60.999: still 17 s
        ("2017-01-01T00:00:18", 18),  # UTC 2017-01-01T00:00:00
        ("2026-12-13T00:00:00", 18),
        ("2012-07-01T00:00:16", 16),
    ],
)
def test_leap_seconds_table(gps_iso, offset):
    assert gps_minus_utc(np.array([gps_iso], dtype="datetime64[ns]"))[0] == offset


def test_gps_week_to_utc_known_answer():
    # GPS week 1928 started 2016-12-18 (Sunday); 2016-12-23 14:15:21 UTC is
    # 5 days + 14:15:21 + 17 leap seconds into it.
    ms = ((5 * 24 + 14) * 3600 + 15 * 60 + 21 + 17) * 1000
    assert gps_to_utc([1928], [ms])[0] == np.datetime64("2016-12-23T14:15:21", "ns")


def test_clock_fit_recovers_drift_and_rejects_outliers():
    rng = np.random.default_rng(1)
    boot = np.arange(0, 1800e6, 200e3)  # 30 min of 5 Hz fixes, µs
    drift = -55e-6
    truth0 = np.datetime64("2018-06-05T22:00:00", "ns")
    utc_s = boot * 1e-6 * (1 + drift) + rng.normal(0, 0.01, boot.size)
    utc_s[::97] += 0.5  # late fixes
    utc = truth0 + (utc_s * 1e9).astype("int64").astype("timedelta64[ns]")
    fit = fit_boot_clock(boot, utc, source="test")
    assert fit.drift_ppm == pytest.approx(-55.0, abs=1.0)
    assert fit.n_rejected == pytest.approx(boot.size // 97 + 1, abs=2)
    assert 0.008 < fit.residual_std_s < 0.012
    err = (fit.to_utc(boot[1::97]) - utc[1::97]).astype(np.int64) * 1e-9
    assert np.max(np.abs(err)) < 0.05
    with pytest.raises(DataError, match="start_time"):
        fit_boot_clock([], np.array([], dtype="datetime64[ns]"), source="x")


def test_clock_fit_survives_a_third_of_the_fixes_one_second_late():
    rng = np.random.default_rng(2)
    boot = np.arange(0, 600e6, 200e3)
    utc_s = boot * 1e-6 * (1 + 200e-6) + rng.normal(0, 0.005, boot.size)
    late = rng.random(boot.size) < 0.33
    utc_s[late] += 1.0
    utc = np.datetime64("2018-06-05T22:00:00", "ns") + (utc_s * 1e9).astype("int64").astype(
        "timedelta64[ns]"
    )
    fit = fit_boot_clock(boot, utc, source="test")
    assert fit.drift_ppm == pytest.approx(200.0, abs=2.0)
    assert fit.n_rejected == int(late.sum())
    assert fit.residual_max_abs_s < 0.03


def test_clock_fit_keeps_fixes_one_stamp_step_off():
    # An autopilot that stamps GPS fixes on a 50 Hz loop: receive times are quantised to
    # 20 ms, so UTC - stamp takes a few values 20 ms apart and its MAD is 0. A 1 ms floor of
    # the robust scale rejected every fix one step off (copter 3.6.4: 123 of 365).
    rng = np.random.default_rng(3)
    gps_s = np.arange(0, 700, 0.2)  # fixes at 5 Hz on the GPS scale, 700 s
    drift = -17.5e-6
    arrival = gps_s + rng.uniform(0.0, 0.02, gps_s.size)  # latency (dithers the ticks)
    phase = 0.0071  # of the 50 Hz loop against the GPS second
    boot_s = np.floor((arrival / (1 + drift) - phase) / 0.02) * 0.02 + phase  # its tick
    utc = np.datetime64("2019-03-27T14:53:18", "ns") + (gps_s * 1e9).astype("int64").astype(
        "timedelta64[ns]"
    )
    fit = fit_boot_clock(boot_s * 1e6, utc, source="test")
    assert fit.n_rejected == 0
    assert fit.drift_ppm == pytest.approx(-17.5, abs=1.5)
    assert 0.005 < fit.residual_std_s < 0.009  # 20 ms steps: 20 / sqrt(12) = 5.8 ms, and more


def test_copter_364_clock_fit_uses_every_fix(samples):
    # Oracle: the least-squares line of GPS.GMS against GPA.SMS over every fix with
    # Status >= 3, read by pymavlink (docs/uas-logs.md: -17.5 ppm, 7.9 ms).
    from pymavlink import mavutil

    mlog = mavutil.mavlink_connection(str(samples / BIN_364))
    gms, sms, status = [], [], []
    while (msg := mlog.recv_match(type=["GPS", "GPA"])) is not None:
        if msg.get_type() == "GPS":
            gms.append(msg.GMS)
            status.append(msg.Status)
        else:
            sms.append(msg.SMS)
    ok = np.asarray(status) >= 3
    x = np.asarray(sms, dtype=np.float64)[ok] * 1e-3
    y = np.asarray(gms, dtype=np.float64)[ok] * 1e-3 - x
    slope, intercept = np.polyfit(x, y, 1)
    ds = windval.open_dataset(samples / BIN_364)
    assert ds.attrs["time_fit_fixes_used"] == ok.sum() == 365
    assert ds.attrs["time_fit_fixes_rejected"] == 0
    assert ds.attrs["time_fit_drift_ppm"] == pytest.approx(slope * 1e6, abs=0.01)
    assert ds.attrs["time_fit_drift_ppm"] == pytest.approx(-17.5, abs=0.05)
    std = float(np.std(y - (intercept + slope * x)))
    assert ds.attrs["time_fit_residual_std_s"] == pytest.approx(std, abs=1e-5)
    assert ds.attrs["time_fit_residual_std_s"] == pytest.approx(0.0079, abs=5e-5)


def test_normalise_stick_like_arducopter():
    pwm = np.array([1100, 1300, 1500, 1510, 1700, 1900, 2100, np.nan])
    n = normalise_stick(pwm, pwm_min=1100, pwm_max=1900, trim=1500, dead_zone=20)
    np.testing.assert_allclose(n, [-1, -180 / 380, 0, 0, 180 / 380, 1, 1, np.nan], equal_nan=True)
    np.testing.assert_allclose(
        normalise_stick(pwm[:3], pwm_min=1100, pwm_max=1900, trim=1500, reversed_=True),
        [1, 0.5, 0],
    )


def test_copter_344_state_utc_uses_the_right_leap_second(samples):
    from pymavlink import mavutil

    path = samples / BIN_344
    ds = windval.open_dataset(path)
    assert ds.attrs["windval_format"] == "dataflash"
    assert contract.validate(ds) == []
    # First GPS fix, by pymavlink (which assumes 18 leap seconds, so it is 1 s early in 2016)
    # and by us (17 s in 2016).
    mlog = mavutil.mavlink_connection(str(path))
    gps = mlog.recv_match(type="GPS", condition="GPS.Status>=3")
    week, ms = int(gps.GWk), int(gps.GMS)
    utc = gps_to_utc([week], [ms])[0]
    ours = np.datetime64(pd.Timestamp(utc), "ns")
    pymav = np.datetime64(int(gps._timestamp * 1e9), "ns")
    assert (pymav - ours) / np.timedelta64(1, "ms") == pytest.approx(-1000.0, abs=60.0)
    assert ds.attrs["time_fit_fixes_used"] == 753
    assert -160 < ds.attrs["time_fit_drift_ppm"] < -130  # research note: -146 ppm
    assert ds.attrs["time_fit_residual_std_s"] < 0.05
    assert ds["time"].values[0] >= np.datetime64("2016-12-23T14:15:20")
    assert ds["time"].values[-1] <= np.datetime64("2016-12-23T14:17:53")
    dt = np.diff(ds["time"].values).astype(np.int64)
    assert np.all(dt == 100_000_000)
    # ALT_HOLD from t ~ 85 s at 8-12 m (SOURCES.md).
    mode = ds["flight_mode"]
    names = dict(zip(mode.attrs["flag_values"], mode.attrs["flag_meanings"].split(), strict=True))
    assert names[2] == "ALT_HOLD" and names[0] == "STABILIZE"
    althold = ds["height"].where(mode == 2).dropna("time")
    assert 5.0 < float(althold.median()) < 13.0
    kinds = list(ds["segment_kind"].values)
    assert kinds.count("takeoff") == 1 and kinds.count("landing") == 1
    assert "hover" in kinds and "climb" in kinds
    # Attitude on the grid is the linear interpolation of the ATT messages, decoded here by
    # pymavlink (ATT messages in file order = the raw stream's order; the times are the
    # reader's, from the clock fit).
    raw = windval.open_dataset(path, raw=True)
    t_att = raw["time_attitude"].values.astype(np.int64)
    mlog.rewind()
    roll = []
    while (att := mlog.recv_match(type="ATT")) is not None:
        roll.append(att.Roll)
    assert len(roll) == t_att.size == 1502
    roll = np.asarray(roll)
    grid = ds["time"].values.astype(np.int64)
    k = np.searchsorted(t_att, grid, side="right") - 1  # the ATT message at or before
    inside = (k >= 0) & (k < t_att.size - 1)
    inside[inside] &= (t_att[k[inside] + 1] - t_att[k[inside]]) < 300_000_000  # no gap
    k, g = k[inside], grid[inside]
    w = (g - t_att[k]) / (t_att[k + 1] - t_att[k])
    expected = roll[k] + w * (roll[k + 1] - roll[k])
    assert k.size > 1000  # nearly every grid point of the 151-s flight
    # The state builder interpolates on float64 nanoseconds since 1970 (256 ns steps), so it
    # differs from this exact interpolation by up to the roll rate x 128 ns (2.7e-5 deg at
    # the 390 deg/s of this log).
    np.testing.assert_allclose(ds["platform_roll"].values[inside], expected, atol=1e-4)
    assert np.median(np.abs(ds["platform_roll"].values[inside] - expected)) < 1e-5


def test_copter_364_hover_segments(samples):
    ds = windval.open_dataset(samples / BIN_364, rate_hz=5)
    assert ds.attrs["grid_rate_hz"] == 5.0
    seg = ds[[v for v in ds.data_vars if v.startswith("segment_")]].to_dataframe()
    hovers = seg[seg.segment_kind == "hover"]
    assert len(hovers) == 2
    dur = (hovers.segment_end - hovers.segment_start).dt.total_seconds()
    assert dur.max() > 15
    assert np.all(np.abs(hovers.segment_mean_height - 3.0) < 1.0)
    assert np.all(np.abs(hovers.segment_mean_ascent_rate) < 0.1)
    assert ds.attrs["angle_max_deg"] > 0


def test_truncated_plane_log_reports_the_dropped_tail(samples):
    ds = windval.open_dataset(samples / BIN_PLANE)
    assert ds.attrs["windval_records_dropped"] == 1
    assert "truncated last message" in ds.attrs["windval_drop_reasons"]


def test_state_netcdf_round_trip_and_cf(samples, tmp_path):
    ds = windval.open_dataset(samples / BIN_344)
    path = to_netcdf(ds, tmp_path / "state.nc")
    xr.testing.assert_identical(ds, windval.open_dataset(path))
    assert cf_high_priority_failures(path, tmp_path) == []


def test_log_without_gps_needs_start_time(samples, tmp_path):
    from windval.io.dataflash.reader import read_dataflash
    from windval.io.logs.dataflash import streams_from_messages

    log = read_dataflash(samples / BIN_344)
    messages = {k: v for k, v in log.messages.items() if k not in ("GPS", "GPA")}
    kwargs = dict(params=log.params, text=[], fmt="dataflash", path="x.bin")
    with pytest.raises(DataError, match="start_time"):
        streams_from_messages(messages, report=ReadReport("x", "dataflash"), **kwargs)
    streams = streams_from_messages(
        messages, report=ReadReport("x", "dataflash"), start_time="2016-12-23T14:00:00Z", **kwargs
    )
    t0 = streams.stream("attitude").index[0]
    assert t0 >= pd.Timestamp("2016-12-23T14:00:00")
    assert "user-given start_time" in streams.time_attrs["time_reference"]


def _synthetic_streams() -> UasStreams:
    """A 160 s flight at 25 Hz: ground 10 s, climb to 10 m, hover, 1 m/s climb, land."""
    rate = 25.0
    sec = np.arange(0, 160, 1 / rate)
    h = np.interp(sec, [0, 10, 20, 60, 110, 150, 160], [0, 0, 10, 10, 60, 0, 0])
    t = np.datetime64("2018-06-05T22:00:00", "ns") + (sec * 1e9).astype("timedelta64[ns]")
    idx = pd.DatetimeIndex(t)
    zeros = np.zeros_like(sec)
    att = pd.DataFrame(
        {
            "roll": zeros,
            "pitch": zeros,
            "yaw": (355 + 0.2 * sec) % 360,
            "des_roll": zeros,
            "des_pitch": np.where((sec > 30) & (sec < 40), 5 * np.sin(2 * np.pi * 0.5 * sec), 0),
        },
        index=idx,
    )
    vel = pd.DataFrame({"vn": zeros, "ve": zeros, "vd": -np.gradient(h, 1 / rate)}, index=idx)
    pos = pd.DataFrame({"lat": zeros + 37.2, "lon": zeros - 80.6, "rel_alt": h}, index=idx)
    events = pd.DataFrame(
        {
            "time": [t[0], t[200]],
            "kind": ["mode", "armed"],
            "value": ["LOITER", "armed"],
            "number": [5, -1],
        }
    )
    return UasStreams(
        format="synthetic",
        raw_files=["synthetic"],
        source="test",
        params={},
        streams={"attitude": att, "velocity": vel, "position": pos},
        events=events,
        time_attrs={},
        report=ReadReport("synthetic", "synthetic"),
    )


def test_segmentation_of_a_known_flight():
    ds = build_state(_synthetic_streams(), site_ground_offset=1.5)
    assert float(ds["height"].max()) == pytest.approx(61.5)
    seg = segment_flight(ds)
    flight = seg[seg.kind.isin(["takeoff", "climb", "hover", "descent", "landing"])]
    assert list(flight.kind) == ["takeoff", "climb", "hover", "climb", "descent", "landing"]
    climb = flight[flight.kind == "climb"].iloc[1]
    assert climb.mean_ascent_rate == pytest.approx(1.0, abs=0.05)
    hover = flight[flight.kind == "hover"].iloc[0]
    assert hover.mean_height == pytest.approx(11.5, abs=0.5)
    assert (hover.end - hover.start).total_seconds() == pytest.approx(40, abs=4)
    exc = seg[seg.kind == "excitation_pitch"]
    assert len(exc) == 1
    assert exc.iloc[0].start <= pd.Timestamp("2018-06-05T22:00:32")
    assert exc.iloc[0].end >= pd.Timestamp("2018-06-05T22:00:38")


def test_grid_interpolates_and_keeps_gaps():
    s = _synthetic_streams()
    att = s.streams["attitude"]
    s.streams["attitude"] = att.drop(
        att.index[(att.index > att.index[500]) & (att.index < att.index[600])]
    )
    ds = build_state(s, rate_hz=10)
    roll = ds["platform_roll"].values
    gap = (ds["time"].values > att.index[500].to_datetime64()) & (
        ds["time"].values < att.index[600].to_datetime64()
    )
    assert np.isnan(roll[gap]).all() and np.isfinite(roll[~gap]).all()
    yaw = ds["platform_yaw"].values
    assert np.all((yaw[~gap] >= 0) & (yaw[~gap] < 360))
    assert np.nanmax(np.abs(np.diff(np.unwrap(np.radians(yaw[~gap]))))) < np.radians(1)


@pytest.fixture(scope="module")
def bin_head(samples) -> bytes:
    return (samples / BIN_364).read_bytes()[:60_000]


def _open_bytes(tmp_path_factory, data: bytes):
    path = tmp_path_factory.mktemp("fuzz") / "x.bin"
    path.write_bytes(data)
    try:
        return windval.open_dataset(path, format="dataflash")
    except windval.WindvalError:
        return None


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def test_gap_rule_is_three_median_intervals_of_the_past_ten_seconds():
    # worked by hand (s): 30 s at 10 Hz, a 0.7-s gap, 20 s at 4 Hz (a stream whose rate
    # changes, as the 2018-09-25 tlog's ATTITUDE does), a 0.7-s gap, 2.5 s at 4 Hz, a 1-s gap
    ten_hz = np.arange(300) * 0.1  # 0 .. 29.9
    four_hz = 30.6 + np.arange(81) * 0.25  # 30.6 .. 50.6
    tail = 51.3 + np.arange(11) * 0.25  # 51.3 .. 53.8
    x = np.round(np.concatenate([ten_hz, four_hz, tail, [54.8]]) * 1e6) * 1e3  # ns
    long = long_gaps(x)
    assert long.size == x.size - 1
    # 29.9 -> 30.6: the past 10 s are 0.1-s intervals: limit max(0.3, 0.5) = 0.5 s, blanked;
    # 50.6 -> 51.3: the past 10 s are 0.25-s intervals: limit 0.75 s, bridged (the median
    # over the whole log, 0.1 s, would blank it); 53.8 -> 54.8: 1 s > 0.75 s, blanked
    assert list(np.flatnonzero(np.diff(x) > 0.5e9)) == [299, 380, 391]
    assert list(np.flatnonzero(long)) == [299, 391]


@settings(deadline=None, max_examples=40)
@given(st.lists(st.floats(0.01, 3.0), min_size=2, max_size=200), st.integers(1, 198))
def test_gap_rule_is_causal(steps, cut):
    # the limit after a sample depends on nothing later than the next sample: the live
    # path's window and the whole log agree wherever the window holds the past 10 s
    x = np.round(np.cumsum([0.0, *steps]) * 1e6) * 1e3  # ns, whole µs like the logs
    cut = min(cut, x.size - 2)
    assert np.array_equal(long_gaps(x[: cut + 2]), long_gaps(x)[: cut + 1])


@settings(
    max_examples=int(os.environ.get("WINDVAL_FUZZ_EXAMPLES", 40)),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    cuts=st.lists(st.tuples(st.integers(0, 59_999), st.binary(max_size=40)), max_size=6),
    length=st.integers(2_000, 60_000),
)
def test_damaged_logs_give_a_state_or_our_error(bin_head, tmp_path_factory, cuts, length):
    data = bytearray(bin_head[:length])
    for pos, junk in cuts:
        pos = min(pos, len(data))
        data[pos : pos + len(junk)] = junk
    ds = _open_bytes(tmp_path_factory, bytes(data))
    if ds is not None:
        assert contract.validate(ds) == []


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.binary(max_size=3000))
def test_arbitrary_bytes_as_dataflash(tmp_path_factory, data):
    _open_bytes(tmp_path_factory, b"\xa3\x95\x80" + data)


@pytest.mark.parametrize(
    ("sample", "kind"),
    [  # the kinds the samples' provenance (SOURCES.md, file names) gives
        ("ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin", "multirotor"),
        ("ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin", "multirotor"),
        ("ardupilot_bin/plane-3.8.2dev_pixracer_truncated64k_2017-10-29.BIN", "fixed_wing"),
        ("mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-17.tlog", "multirotor"),
        ("mavlink_tlog/quadplane-3.10dev_sitl_vtol_2018-08-08.tlog", "vtol"),
        ("px4_ulog/px4_cubeorange_vtol_sample_log_small.ulg", "vtol"),
        ("crowe2020_solo_sonic/data_032620-concat-solo.csv", "multirotor"),
        ("crowe2020_solo_sonic/data_032620-concat-mav.csv", "multirotor"),
    ],
)
def test_the_state_says_what_kind_of_vehicle_flew(samples, sample, kind):
    # Finding 5: fixed-wing and VTOL logs were estimated as if a Solo had flown them.
    ds = windval.open_dataset(samples / "uas" / sample)
    assert ds.attrs["windval_vehicle_kind"] == kind, ds.attrs["windval_vehicle_evidence"]
