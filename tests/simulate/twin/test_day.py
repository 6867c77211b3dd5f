"""A reduced twin day end to end: every file reads back, the sonic meets its specification,
the SoDARs are disturbed only when the drone is in their beams, and the truth is CF.

The reduced day is 18:00-18:45 EDT of the Kentland campaign (two hovers and two profiles);
the whole day is the slow test at the end.  Independent oracles: pymavlink reads the logs,
the seed's accuracy table bounds the sonic, compliance-checker the truth files.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import windval
from tests.conftest import cf_high_priority_failures
from windval.campaign.schema import load_campaign
from windval.campaign.twin import identification_flights, scenario_from_campaign, simulate_campaign
from windval.io.logs.dataflash import dataflash_streams
from windval.simulate.twin.run import run_twin

CAMPAIGN = Path(__file__).resolve().parents[3] / "campaigns" / "kentland-2018.yaml"
WINDOW = ("18:00", "18:45")
SEED = 3


@pytest.fixture(scope="module")
def day(tmp_path_factory):
    out = tmp_path_factory.mktemp("twin-day")
    result = simulate_campaign(CAMPAIGN, out, seed=SEED, window=WINDOW)
    return out, result


@pytest.fixture(scope="module")
def quiet_sky(tmp_path_factory):
    """The same SoDARs with no drone in the sky (every other draw identical)."""
    out = tmp_path_factory.mktemp("twin-quiet")
    campaign = load_campaign(CAMPAIGN)
    scenario = scenario_from_campaign(campaign, SEED)
    scenario = dataclasses.replace(scenario, flights=[])
    run_twin(
        scenario,
        out,
        seed=SEED,
        only=["sr-sodar", "lr-sodar"],
        window=(18 * 3600.0, 18.75 * 3600.0),
    )
    return out


def _reader_options(name: str) -> dict:
    return dict(load_campaign(CAMPAIGN).instruments[name].reader)


def test_every_file_is_written_where_the_campaign_reads_it(day):
    out, result = day
    names = {p.relative_to(out).as_posix() for p in result.raw}
    assert names == {
        "flights/hover-1805.bin",
        "flights/hover-1819.bin",
        "flights/profile-1836.bin",
        "flights/profile-1844.bin",
        "sonic/sonic_20180605.txt",
        "sr-sodar/20180605.dat",
        "lr-sodar/0605.sdr",
    }
    truth = {p.name for p in result.truth}
    assert {"hover-1805.nc", "sonic.nc", "sr-sodar.nc", "lr-sodar.nc"} <= truth
    for p in result.raw + result.truth:
        assert p.stat().st_mode & 0o044 == 0o044  # readable by others, like any file


@pytest.mark.parametrize("name", ["sonic", "sr-sodar", "lr-sodar"])
def test_instrument_files_read_back_on_the_truth_times(day, name):
    out, _ = day
    campaign = load_campaign(CAMPAIGN)
    pattern = campaign.instruments[name].files
    (path,) = sorted(out.glob(pattern))
    ds = windval.open_dataset(path, **_reader_options(name))
    truth = xr.open_dataset(out / "truth" / f"{name}.nc")
    if name == "sonic":
        dropped = ds.attrs["windval_records_dropped"]
        assert 0 < dropped < 0.03 * truth.sizes["time"]  # the truncated lines
        assert ds.sizes["time"] + dropped == truth.sizes["time"]
        # host stamps: 15 +- 5 ms after the sensor's output time
        idx = np.searchsorted(truth.time.values, ds.time.values) - 1
        lag = (ds.time.values - truth.time.values[idx]).astype("timedelta64[us]").astype(float)
        assert np.all((lag > 0) & (lag < 50_000))
    else:
        assert np.array_equal(ds.time.values, truth.time.values)
        assert set(truth.height.values) <= set(ds.height.values)


def test_flight_logs_read_back_with_windval_and_pymavlink(day):
    from pymavlink import mavutil

    out, _ = day
    path = out / "flights" / "hover-1805.bin"
    truth = xr.open_dataset(out / "truth" / "hover-1805.nc")
    streams = dataflash_streams(path)
    att = streams.streams["attitude"]
    assert len(att) == truth.sizes["time"]
    # the UTC fit ties GPS receive times to fix epochs: samples come out early by the GPS
    # latency (0.12 s), a documented constant; the clock drift is removed
    offset = (att.index.values - truth.time.values).astype("timedelta64[us]").astype(float) / 1e6
    assert np.median(offset) == pytest.approx(-0.12, abs=0.02)
    assert np.ptp(offset) < 0.02
    mlog = mavutil.mavlink_connection(str(path))
    rolls, versions = [], set()
    while (m := mlog.recv_match(type=["ATT", "MSG"])) is not None:
        if m.get_type() == "ATT":
            rolls.append(m.Roll)
        else:
            versions.add(m.Message)
    assert len(rolls) == len(att)
    assert np.allclose(rolls, att["roll"].values, atol=0.006)
    assert any("ArduCopter V4" in v for v in versions)
    state = windval.open_dataset(path)
    hover = state.sel(time=slice("2018-06-05T22:05:30", "2018-06-05T22:14:30"))
    assert hover["height"].values.mean() == pytest.approx(10.0, abs=0.6)
    assert set(state["segment_flight_mode"].values) == {"LOITER"}


def test_sonic_agrees_with_its_truth_within_the_sensor_specification(day):
    # seed's table: speed within 1 % at 12 m/s, direction within 0.5 degree; the polar
    # message prints 0.01 m/s and whole degrees
    out, _ = day
    ds = windval.open_dataset(out / "sonic" / "sonic_20180605.txt")
    truth = xr.open_dataset(out / "truth" / "sonic.nc")
    idx = np.searchsorted(truth.time.values, ds.time.values) - 1
    ok = ds["sensor_status"].values == "00"
    speed = ds["wind_speed"].values[ok]
    true_speed = truth["wind_speed"].values[idx][ok]
    err = np.abs(speed - true_speed)
    assert np.quantile(err / np.maximum(true_speed, 0.5), 0.95) <= 0.01 + 1e-9 + 0.005 / 0.5
    assert np.quantile(err - 0.01 * true_speed, 0.95) <= 0.005
    fast = true_speed > 1.0
    derr = (
        ds["wind_from_direction"].values[ok] - truth["wind_from_direction"].values[idx][ok] + 180
    ) % 360 - 180
    assert np.quantile(np.abs(derr[fast]), 0.95) <= 0.5 + 0.5


def test_sodar_interference_appears_only_when_the_drone_is_in_the_beam(day, quiet_sky):
    out, _ = day
    # ASC LR-SoDAR: beam SNR and reported winds
    flown = windval.open_dataset(out / "lr-sodar" / "0605.sdr")
    quiet = windval.open_dataset(quiet_sky / "lr-sodar" / "0605.sdr")
    truth = xr.open_dataset(out / "truth" / "lr-sodar.nc")
    in_beam = truth["drone_in_beam"].transpose("time", "beam").values.astype(bool)
    low = slice(30, 150)
    snr = "signal_to_noise_ratio"
    d_snr = (quiet[snr] - flown[snr]).sel(height=low).values  # (beam, time, height)
    for b in range(3):
        drop = np.nanmean(d_snr[b], axis=1)
        assert np.all(drop[~in_beam[:, b]] < 1.5)  # sidelobes: the drone at 10 m barely counts
    drop1 = np.nanmean(d_snr[0], axis=1)
    assert in_beam[:, 0].sum() >= 3
    assert np.mean(drop1[in_beam[:, 0]]) > 5.0  # in the beam: noise up, SNR down
    dv = np.abs((flown["wind_speed"] - quiet["wind_speed"]).sel(height=low).values)
    any_beam = in_beam.any(axis=1)
    assert np.nanmax(dv[~any_beam]) < 0.3  # reported winds change only with the drone in a beam
    assert np.nanmax(dv[any_beam]) > 1.0  # ... and then they are corrupted
    # Remtech SR-SoDAR: noise rises and gates are dropped, only with the drone in a beam
    opts = _reader_options("sr-sodar")
    flown = windval.open_dataset(out / "sr-sodar" / "20180605.dat", **opts)
    quiet = windval.open_dataset(quiet_sky / "sr-sodar" / "20180605.dat", **opts)
    truth = xr.open_dataset(out / "truth" / "sr-sodar.nc")
    in_beam = truth["drone_in_beam"].values.astype(bool).any(axis=0)
    # gates up to 120 m (the profiles' range) below each quiet profile's top valid gate: the
    # top gate sits at the SNR margin, where a side lobe's few tenths of a dB (a drone
    # hovering at 10 m beside the beams) can tip it either way
    sp, sq = (d["wind_speed"].sel(height=slice(0, 120)).values for d in (flown, quiet))
    valid = np.isfinite(sq)
    top = valid.shape[1] - 1 - np.argmax(valid[:, ::-1], axis=1)
    below_top = np.arange(valid.shape[1])[None, :] < top[:, None]
    lost = np.isnan(sp) & valid
    assert not (lost & below_top)[~in_beam].any()
    assert lost[in_beam].any()
    rise = flown["beam_noise"].values / quiet["beam_noise"].values  # (beam, time)
    assert np.all(rise[:3, ~in_beam] < 1.2)
    assert rise[:3, in_beam].max() > 2.0


def test_truth_files_are_cf_compliant(day, tmp_path):
    out, _ = day
    for name in ("hover-1805.nc", "lr-sodar.nc", "sonic.nc"):
        assert cf_high_priority_failures(out / "truth" / name, tmp_path) == [], name


def test_same_seed_same_files_and_subsets_are_identical(day, tmp_path):
    out, _ = day
    again = simulate_campaign(
        CAMPAIGN, tmp_path, seed=SEED, window=WINDOW, only=["hover-1819", "sonic"]
    )
    for p in again.raw:
        assert p.read_bytes() == (out / p.relative_to(tmp_path)).read_bytes(), p.name
    other = simulate_campaign(
        CAMPAIGN, tmp_path / "other", seed=SEED + 1, window=WINDOW, only=["sonic"]
    )
    assert other.raw[0].read_bytes() != (out / "sonic" / "sonic_20180605.txt").read_bytes()


def test_identification_flights_in_one_call(tmp_path):
    logs = identification_flights(CAMPAIGN, tmp_path, seed=SEED, ascent_rates=[0.0])
    assert [p.name for p in logs] == ["ident-0.0-1.bin", "ident-0.0-2.bin", "ident-0.0-3.bin"]
    state = windval.open_dataset(logs[0])
    assert set(state["segment_flight_mode"].values) == {"ALT_HOLD"}
    # the pilot's roll sweep is in the sticks and the lean targets (ALT_HOLD: sticks = lean)
    cmd = state["commanded_roll"].values
    assert np.nanmax(np.abs(cmd)) > 4.0
    truth = xr.open_dataset(tmp_path / "truth" / "ident-0.0-1.nc")
    assert truth["wind_speed"].mean() < 1.0  # calm air
    assert truth.attrs["mission"] == "identification"


@pytest.mark.slow
def test_the_whole_day(tmp_path):
    result = simulate_campaign(CAMPAIGN, tmp_path, seed=SEED)
    assert len(result.raw) == 15 + 15 + 3
    campaign = load_campaign(CAMPAIGN)
    for name, entry in campaign.instruments.items():
        (path,) = sorted(tmp_path.glob(entry.files))
        ds = windval.open_dataset(path, **dict(entry.reader))
        assert ds.sizes["time"] > 100, name
    for f in campaign.flights:
        state = windval.open_dataset(tmp_path / f.log)
        assert state.sizes["time"] > 1000, f.name


def test_disturbed_records_are_those_the_validation_geometry_flags(day):
    # an independent implementation of the beam-volume test (windval.validation.interference,
    # on the files the twin wrote) must flag every record whose noise the drone raised
    from windval.simulate.flight_log import local_to_geodetic
    from windval.validation.interference import SodarGeometry, beam_volume_test

    out, _ = day
    campaign = load_campaign(CAMPAIGN)
    site = (campaign.site.latitude, campaign.site.longitude, campaign.site.elevation_m)
    pos = campaign.instruments["lr-sodar"].position
    lat, lon = local_to_geodetic(pos.north, pos.east, site)
    sodar = windval.open_dataset(out / "lr-sodar" / "0605.sdr")
    tracks = [windval.open_dataset(p) for p in sorted((out / "flights").glob("*.bin"))]
    # the twin's "near the beam": three half-power half widths (5 deg) around the axis
    geometry = SodarGeometry.from_dataset(sodar, float(lat), float(lon), beam_width=30.0)
    flagged = beam_volume_test(sodar, tracks, geometry)["drone_in_beam_volume_count"].values > 0
    truth = xr.open_dataset(out / "truth" / "lr-sodar.nc")
    disturbed = truth["drone_noise_increase"].max("beam").values > 3.0
    assert disturbed.sum() >= 3
    assert not (disturbed & ~flagged).any()


@pytest.mark.slow
def test_flights_on_dask_workers_give_the_serial_files(day, tmp_path):
    """The flights and instruments as tasks on two worker processes (the campaign's
    ``--workers 2``): the same raw files byte for byte, the same truth but its history."""
    from windval.campaign.executor import DaskExecutor

    out, _ = day
    only = ["hover-1805", "hover-1819", "sonic"]
    # spawned workers (the campaign's default; 26 s here, mostly their start): forked ones
    # died on the sonic (its atmosphere kernel is numba parallel=True, and the day's sonic
    # started numba's thread pool in this process before the fork)
    with DaskExecutor(workers=2) as ex:
        result = simulate_campaign(
            CAMPAIGN, tmp_path, seed=SEED, window=WINDOW, only=only, map_tasks=ex.map
        )
    names = [p.relative_to(tmp_path).as_posix() for p in result.raw]
    assert names == ["flights/hover-1805.bin", "flights/hover-1819.bin", "sonic/sonic_20180605.txt"]
    for p in result.raw:
        assert p.read_bytes() == (out / p.relative_to(tmp_path)).read_bytes(), p.name
    for p in result.truth:
        with xr.open_dataset(p) as a, xr.open_dataset(out / p.relative_to(tmp_path)) as b:
            a.attrs.pop("history"), b.attrs.pop("history")
            xr.testing.assert_identical(a, b)
