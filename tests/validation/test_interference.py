"""Drone interference: beam geometry by hand and against pyproj.Geod, the SNR/noise test by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyproj
import pytest
import scipy.stats
import xarray as xr

import windval
from windval import contract
from windval.errors import ConfigError
from windval.validation.interference import (
    SodarGeometry,
    beam_volume_test,
    during_flights,
    flag_noise_jumps,
    in_beam_volume,
    local_offsets,
    noise_snr_jumps,
)

LAT0, LON0 = 37.1966, -80.5783  # Kentland Farm, near the KEAS laboratory

#: 1.4826..., the normal-consistent MAD factor: 1 / Phi^-1(3/4) (scipy.stats.norm)
NORMAL_MAD = 1.0 / scipy.stats.norm.ppf(0.75)


def test_local_offsets_against_geodesic():
    geod = pyproj.Geod(ellps="WGS84")
    lat = LAT0 + np.array([0.0005, -0.0003, 0.0])
    lon = LON0 + np.array([0.0004, -0.0007, 0.001])
    east, north = local_offsets(lat, lon, LAT0, LON0)
    az, _, dist = geod.inv(np.full(3, LON0), np.full(3, LAT0), lon, lat)
    assert np.hypot(east, north) == pytest.approx(dist, abs=1e-6)
    assert np.degrees(np.arctan2(east, north)) == pytest.approx(az, abs=1e-6)


def _track(points, start="2018-06-05 19:30:00"):
    """A UAS track at given (east, north, height) offsets from the antenna [m]."""
    e, n, h = np.array(points, dtype=float).T
    geod = pyproj.Geod(ellps="WGS84")
    az = np.degrees(np.arctan2(e, n))
    lon, lat, _ = geod.fwd(np.full(e.size, LON0), np.full(e.size, LAT0), az, np.hypot(e, n))
    t = pd.date_range(start, periods=e.size, freq="1s")
    return xr.Dataset(
        {"latitude": ("time", lat), "longitude": ("time", lon), "height": ("time", h)},
        coords={"time": t},
    )


def test_beam_cone_by_hand():
    geom = SodarGeometry(LAT0, LON0, [0.0, 90.0, 0.0], [15.0, 15.0, 0.0], beam_width=10.0)
    # at 60 m height the north beam's axis is 60 tan 15 = 16.08 m north; cone half-width
    # 5 deg: radius at s = 60/cos15 = 62.1 m is 62.1 tan 5 = 5.43 m
    axis_north = 60 * np.tan(np.radians(15))
    track = _track(
        [
            (0.0, axis_north, 60.0),  # on the north beam's axis
            (0.0, axis_north + 7.0, 60.0),  # 7 m off it (about 6.8 m perpendicular): outside
            (0.0, 0.0, 60.0),  # straight above: the vertical beam
            (4.0, 0.0, 60.0),  # 4 m off the vertical axis, radius 5.25 m: inside
            (30.0, -30.0, 60.0),  # away from every beam
            (0.0, 0.0, -1.0),  # below the antenna
        ]
    )
    inside = in_beam_volume(track, geom).values
    assert inside[0].tolist() == [True, False, False, False, False, False]
    assert inside[2].tolist() == [False, False, True, True, False, False]
    assert not inside[1].any()
    with_margin = in_beam_volume(track, SodarGeometry(LAT0, LON0, [0.0], [15.0], 10.0, margin=2.0))
    assert with_margin.values[0, 1]


def test_beam_volume_flags_the_records_of_the_passage(samples):
    sodar = windval.open_dataset(samples / "asc_sodar" / "valcex_mcrae_20120101_first24records.sdr")
    with pytest.raises(ConfigError, match="latitude is not known"):
        SodarGeometry.from_dataset(sodar, beam_width=10.0)  # the sample's site is unknown
    geom = SodarGeometry.from_dataset(sodar, LAT0, LON0, beam_width=10.0)
    assert geom.beam_zenith[:2] == [pytest.approx(15.52), pytest.approx(15.52)]
    # the drone is above the antenna for 10 s at 08:42:00-08:42:09 UTC (records every 5 min,
    # stamp meaning unknown: records at 08:40 and 08:45 may both hold it, conservatively)
    track = _track([(0.0, 0.0, 50.0)] * 10, start="2012-01-01 08:42:00")
    out = beam_volume_test(sodar, track, geom)
    flagged = contract.qc_mask(out, "wind_speed", ["drone_in_beam_volume"]).any("height")
    times = out["time"].values[flagged.values]
    assert np.array_equal(times, np.array(["2012-01-01T08:40", "2012-01-01T08:45"], "M8[ns]"))
    assert out["drone_in_beam_volume_count"].values.max() == 10


def _snr_dataset():
    t = pd.date_range("2018-06-05 15:00", periods=12, freq="300s")
    snr = np.array([10, 11, 9, 12, 8, 13, 7.5, 10.5, 0, 0.5, 1, 1.5])
    ds = xr.Dataset(
        {
            "beam_snr": (("beam", "time"), np.array([snr, snr + 100]), {"units": "1"}),
            "beam_noise": (("beam", "time"), np.ones((2, 12))),
            "wind_speed": ("time", np.ones(12), contract.cf_attrs("wind_speed")),
        },
        coords={"time": contract.time_coord(t, bounds="time_bounds"), "beam": [1, 2]},
    )
    ds["time_bounds"] = (
        ("time", "nv"),
        np.stack([t.values, t.values + np.timedelta64(300, "s")], 1),
    )
    return ds, (t[8], t[11] + pd.Timedelta("300s"))


def test_noise_snr_jump_statistic_by_hand():
    ds, flight = _snr_dataset()
    out = noise_snr_jumps(ds, [flight])
    # outside: 10 11 9 12 8 13 7.5 10.5 -> median 10.25; |x - m| sorted 0.25 0.25 0.75
    # 1.25 1.75 2.25 2.75 2.75 -> MAD 1.5; during: 0 0.5 1 1.5 -> median 0.75
    z = (0.75 - 10.25) / (NORMAL_MAD * 1.5)
    assert out["beam_snr_statistic"].values == pytest.approx([z, z])
    # no ties: the exact two-sided U p-value with U = 0 is 2 / C(12, 4)
    assert out["beam_snr_p_value"].values == pytest.approx([2 / 495, 2 / 495])
    assert out["beam_snr_n_during"].values.tolist() == [4, 4]
    assert out["beam_snr_interference"].values.tolist() == [1, 1]
    assert out["beam_noise_interference"].values.tolist() == [0, 0]  # no change at all


def test_a_lazily_opened_dataset_gives_the_same_statistics():
    # the campaign opens its instruments lazily (dask): the statistics stay computable
    ds, flight = _snr_dataset()
    lazy = noise_snr_jumps(ds.chunk(), [flight])
    eager = noise_snr_jumps(ds, [flight])
    for name in ("beam_snr_statistic", "beam_snr_p_value", "beam_snr_interference"):
        np.testing.assert_array_equal(np.asarray(lazy[name]), eager[name].values)


def test_the_study_detects_a_shift_too_small_to_flag_single_records():
    # the paper's finding (noise up during flights) is a shift of the whole distribution:
    # outside 10 11 9 12 8 13 7.5 10.5 (median 10.25, MAD 1.5, robust sd 1.4826 * 1.5: the
    # constant is 1 / Phi^-1(3/4));
    # during 12.6 13.1 13.6 14.1 (median 13.35): z = 3.1 / 2.2239 = 1.394
    ds, flight = _snr_dataset()
    noise = np.array([10, 11, 9, 12, 8, 13, 7.5, 10.5, 12.6, 13.1, 13.6, 14.1])
    ds["beam_noise"] = (("beam", "time"), np.array([noise, noise]))
    out = noise_snr_jumps(ds, [flight])
    assert out["beam_noise_statistic"].values == pytest.approx([3.1 / (NORMAL_MAD * 1.5)] * 2)
    # U = 1 (only 12.6 < 13 of the 32 pairs): two-sided exact p = 2 * 2 / C(12, 4)
    assert out["beam_noise_p_value"].values == pytest.approx([4 / 495] * 2)
    assert out["beam_noise_interference"].values.tolist() == [1, 1]
    assert noise_snr_jumps(ds, [flight], threshold=3.0)["beam_noise_interference"].sum() == 0
    # no single record is 3 robust sd away: none is flagged by the record test
    flagged = flag_noise_jumps(ds, [flight], indicators={"beam_noise": "increase"})
    assert not flagged["qc_wind_speed"].values.any()


def test_during_flights_excludes_touching_records_and_flags_jumps():
    ds, flight = _snr_dataset()
    assert during_flights(ds, [flight]).values.tolist() == [False] * 8 + [True] * 4
    out = flag_noise_jumps(ds, [flight])
    assert out["qc_wind_speed"].values.tolist() == [0] * 8 + [1] * 4
