"""Block averages and profiles: values worked by hand, pandas as an oracle, real samples."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.validation.helpers import wind_dataset
from windval import contract
from windval.errors import ConfigError, DataError
from windval.validation.averages import (
    averaged_variables,
    block_average,
    parse_period,
    profile_average,
    vector_mean,
    wind_only,
    yamartino_std,
)


def test_blocks_start_inclusive_aligned_to_midnight_by_hand():
    # samples at 18:04:59, 18:05:00 (start of the next block, inclusive), 18:09:59.999
    ds = wind_dataset(
        ["2018-06-05 18:04:59", "2018-06-05 18:05:00", "2018-06-05 18:09:59.999"],
        [1.0, 3.0, 1.0],
        [0.0, 0.0, 2.0],
    )
    out = block_average(ds, "300s", min_coverage=0.0)
    assert np.array_equal(
        out["time"].values,
        np.array(["2018-06-05T18:00:00", "2018-06-05T18:05:00"], dtype="datetime64[ns]"),
    )
    # block 18:05 holds (3, 0) and (1, 2): vector mean (2, 1)
    assert out["eastward_wind"].values.tolist() == [1.0, 2.0]
    assert out["northward_wind"].values.tolist() == [0.0, 1.0]
    assert out["wind_speed"].values[1] == pytest.approx(np.sqrt(5.0))
    # from-direction of a vector towards (E 2, N 1): atan2(-2, -1) = 243.43 deg
    assert out["wind_from_direction"].values[1] == pytest.approx(243.434948822922)
    # scalar mean of the speeds 3 and sqrt(5)
    assert out["wind_speed_scalar_mean"].values[1] == pytest.approx((3 + np.sqrt(5)) / 2)
    assert out["n_samples"].values.tolist() == [1, 2]
    bounds = out["time_bounds"].values
    assert (bounds[:, 1] - bounds[:, 0] == np.timedelta64(300, "s")).all()
    assert out["time"].attrs["bounds"] == "time_bounds"
    assert "300 s" in out["eastward_wind"].attrs["cell_methods"]


def test_yamartino_and_unit_vector_mean_by_hand():
    # two samples from 350 and 10 degrees at 2 m/s: unit-vector mean 0 (north), R = cos 10
    north, east = contract.wind_components(np.array([2.0, 2.0]), np.array([350.0, 10.0]))
    ds = wind_dataset(["2018-06-05 12:00:00", "2018-06-05 12:00:30"], east, north)
    out = block_average(ds, "60s", min_coverage=0.0)
    assert out["wind_from_direction_unit_vector_mean"].values[0] % 360 == pytest.approx(
        0.0, abs=1e-9
    )
    # eps = sin 10 deg; asin(eps) = 10 deg; (1 + 0.1547 eps^3) = 1.000810
    assert out["wind_from_direction_standard_deviation"].values[0] == pytest.approx(
        10.0 * (1 + (2 / np.sqrt(3) - 1) * np.sin(np.radians(10)) ** 3), rel=1e-12
    )
    assert float(yamartino_std(xr.DataArray(1.0))) == 0.0


def test_coverage_rule_and_flag():
    # 10 s samples: a 60 s block with 4 samples covers 40/60
    t = pd.date_range("2018-06-05 12:00:00", periods=10, freq="10s")
    ds = wind_dataset(t, np.ones(10), np.zeros(10))
    out = block_average(ds, "60s", min_coverage=0.75)
    assert out["n_samples"].values.tolist() == [6, 4]
    assert out["sample_coverage"].values == pytest.approx([1.0, 4 / 6])
    low = contract.qc_mask(out, "wind_speed", ["insufficient_coverage"]).values
    assert low.tolist() == [False, True]
    assert np.isfinite(out["wind_speed"].values).all()  # values kept, flag says why


def test_paper_hover_flights_give_two_one_one_blocks():
    """The hover table has 2, 1 and 1 five-minute rows for flights 18:05-18:15, 18:19-18:27
    and 20:08-20:17 EDT; 10 Hz samples over each flight and the 75 % rule give the same."""
    counts = []
    for a, b in (("22:05", "22:15"), ("22:19", "22:27"), ("00:08", "00:17")):
        day = "2018-06-05" if a.startswith("22") else "2018-06-06"
        t = pd.date_range(f"{day} {a}", f"{day} {b}", freq="100ms", inclusive="left")
        ds = wind_dataset(t, np.full(t.size, 2.0), np.zeros(t.size))
        out = block_average(ds, "300s")
        ok = ~contract.qc_mask(out, "wind_speed", ["insufficient_coverage"]).values
        counts.append(int(ok.sum()))
    assert counts == [2, 1, 1]


def test_flagged_samples_left_out_and_counted():
    ds = wind_dataset(
        ["2018-06-05 12:00:00", "2018-06-05 12:00:20", "2018-06-05 12:00:40"],
        [1.0, 100.0, 3.0],
        [0.0, 0.0, 0.0],
    )
    bad = np.array([False, True, False])
    contract.add_qc(ds, "eastward_wind", {"spike": (bad, "a spike")})
    out = block_average(ds, "60s", min_coverage=0.0)
    assert out["eastward_wind"].values[0] == pytest.approx(2.0)
    assert out["n_samples"].values[0] == 2
    count = out["flagged_sample_count"].sel(qc_test_meaning="spike").values
    assert count.tolist() == [1]
    assert contract.qc_mask(out, "wind_speed", ["spike"]).values.tolist() == [True]
    kept = block_average(ds, "60s", min_coverage=0.0, exclude_flagged=False)
    assert kept["eastward_wind"].values[0] == pytest.approx(104.0 / 3)


def test_time_bounds_midpoint_places_end_stamped_averages():
    # a 10-min average stamped at its end (12:10) belongs to the block 12:00-12:10
    ds = wind_dataset(["2018-06-05 12:10:00"], [1.0], [1.0])
    ds["time"].attrs["bounds"] = "time_bounds"
    ds["time_bounds"] = (
        ("time", "nv"),
        np.array([["2018-06-05T12:00", "2018-06-05T12:10"]], dtype="datetime64[ns]"),
    )
    out = block_average(ds, "600s")
    assert out["time"].values[0] == np.datetime64("2018-06-05T12:00", "ns")
    assert out["sample_coverage"].values[0] == 1.0


def _errors(name: str, values: list[float], units: str | None = None) -> tuple:
    attrs = contract.cf_attrs(name)
    if units is not None:
        attrs["units"] = units
    return ("time", values, attrs)


def test_standard_errors_propagated_by_hand():
    ds = wind_dataset(["2018-06-05 12:00:00", "2018-06-05 12:00:30"], [1.0, 2.0], [0.0, 0.0])
    ds["eastward_wind_standard_error"] = _errors("eastward_wind_standard_error", [0.2, 0.4])
    ds["northward_wind_standard_error"] = _errors("northward_wind_standard_error", [0.1, 0.1])
    out = block_average(ds, "60s")
    # no correlation time: fully correlated bound sqrt(mean(se^2)) = sqrt((0.04 + 0.16) / 2)
    assert out["eastward_wind_standard_error"].values[0] == pytest.approx(np.sqrt(0.1))
    # errors correlated over one sample (tau = dt = 30 s): independent, sqrt(0.2) / 2
    tau = "eastward_wind_error_correlation_time"
    ds[tau] = _errors(tau, [30.0, 30.0])
    out = block_average(ds, "60s")
    assert out["eastward_wind_standard_error"].values[0] == pytest.approx(np.sqrt(0.2) / 2)
    # speed along east (1.5 m/s): its error is the eastward one; direction: north error / S
    assert out["wind_speed_standard_error"].values[0] == pytest.approx(np.sqrt(0.2) / 2)
    assert out["wind_from_direction_standard_error"].values[0] == pytest.approx(
        np.degrees(0.1 / 1.5)
    )
    # over tau = 3 samples the variance triples, capped by the fully correlated bound
    ds[tau] = _errors(tau, [90.0, 90.0])
    out = block_average(ds, "60s")
    assert out["eastward_wind_standard_error"].values[0] == pytest.approx(np.sqrt(0.1))


def test_errors_and_wind_in_other_units_are_converted_on_entry():
    """Wind in cm s-1 with errors in knots and a correlation time in minutes: as in SI."""
    times = ["2018-06-05 12:00:00", "2018-06-05 12:00:30"]
    si = wind_dataset(times, [1.0, 2.0], [0.0, 0.0])
    si["eastward_wind_standard_error"] = _errors("eastward_wind_standard_error", [0.2, 0.4])
    si["eastward_wind_error_correlation_time"] = _errors(
        "eastward_wind_error_correlation_time", [30.0, 30.0]
    )
    si["northward_wind_standard_error"] = _errors("northward_wind_standard_error", [0.1, 0.1])
    knot = 1852.0 / 3600.0  # m/s: one nautical mile (1852 m, exact) per hour
    other = wind_dataset(times, [100.0, 200.0], [0.0, 0.0])  # cm s-1
    for name in ("eastward_wind", "northward_wind"):
        other[name].attrs["units"] = "cm s-1"
    other["eastward_wind_standard_error"] = _errors(
        "eastward_wind_standard_error", [0.2 / knot, 0.4 / knot], "knot"
    )
    other["eastward_wind_error_correlation_time"] = _errors(
        "eastward_wind_error_correlation_time", [0.5, 0.5], "min"
    )
    other["northward_wind_standard_error"] = _errors(
        "northward_wind_standard_error", [10.0, 10.0], "cm/s"
    )
    a, b = block_average(si, "60s"), block_average(other, "60s")
    assert b["eastward_wind_standard_error"].values[0] == pytest.approx(np.sqrt(0.2) / 2)
    for name in ("eastward_wind", "wind_speed", "eastward_wind_standard_error"):
        assert b[name].values == pytest.approx(a[name].values, rel=1e-12), name
        assert b[name].attrs["units"] == "m s-1"
    other["northward_wind_standard_error"].attrs["units"] = "degree"
    with pytest.raises(DataError, match=r"northward_wind_standard_error.*'degree'.*not a speed"):
        block_average(other, "60s")


def test_speed_and_direction_only_inputs():
    ds = wind_dataset(["2018-06-05 12:00:00"], [-1.0], [0.0])
    ds = ds.drop_vars(["eastward_wind", "northward_wind"])  # wind from the east at 1 m/s
    out = block_average(ds, "60s")
    assert out["eastward_wind"].values[0] == pytest.approx(-1.0)
    assert out["wind_from_direction"].values[0] == pytest.approx(90.0)


def test_periods():
    assert parse_period("5min") == np.timedelta64(300, "s")
    assert parse_period(1) == np.timedelta64(1, "s")
    for bad in ("7min", "-5s", "soon", 0):
        with pytest.raises(ConfigError):
            parse_period(bad)
    with pytest.raises(DataError):
        block_average(xr.Dataset({"x": ("y", [1.0])}))


def test_real_sonic_against_pandas(samples):
    """Block means of the real NCAS sonic day equal pandas' resample of the components."""
    import windval

    ds = windval.open_dataset(samples / "gill_windsonic" / "ncas_cvao_sonic_2017-08-30.txt")
    out = block_average(ds, "300s", min_coverage=0.0)
    frame = pd.DataFrame(
        {"u": ds["eastward_wind"].values, "v": ds["northward_wind"].values},
        index=pd.DatetimeIndex(ds["time"].values),
    )
    ok = np.isfinite(frame["u"]) & np.isfinite(frame["v"])
    expected = frame[ok].resample("300s").mean().dropna()
    ours = out[["eastward_wind", "northward_wind"]].to_dataframe()
    ours = ours[["eastward_wind", "northward_wind"]].dropna()
    assert len(ours) == len(expected) > 20
    assert np.allclose(ours["eastward_wind"].values, expected["u"].values, atol=1e-12)
    assert np.allclose(ours["northward_wind"].values, expected["v"].values, atol=1e-12)
    counts = frame[ok].resample("300s").size()
    assert out["n_samples"].sel(time=counts.index).values.tolist() == counts.tolist()


def test_dask_backed_input_gives_the_same(samples):
    import windval

    ds = windval.open_dataset(samples / "asc_sodar" / "valcex_mcrae_20120101_first24records.sdr")
    eager = block_average(ds, "600s")
    lazy = block_average(ds.chunk({"time": 5}), "600s")
    assert lazy["eastward_wind"].chunks is not None
    xr.testing.assert_allclose(eager["wind_speed"], lazy["wind_speed"].compute())
    assert (eager["qc_wind_speed"].values == lazy["qc_wind_speed"].values).all()


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-20, 20, allow_nan=False), st.floats(-20, 20, allow_nan=False)),
        min_size=1,
        max_size=30,
    )
)
def test_vector_mean_speed_never_exceeds_scalar_mean(pairs):
    east, north = np.array(pairs).T
    t = pd.date_range("2018-06-05 12:00", periods=len(pairs), freq="1s")
    out = block_average(wind_dataset(t, east, north), "60s", min_coverage=0.0)
    vec = out["wind_speed"].values
    scal = out["wind_speed_scalar_mean"].values
    assert np.all(vec <= scal + 1e-9)
    starts = out["time"].values.astype("datetime64[s]").astype(np.int64)
    assert np.all(starts % 60 == 0)


def test_profile_bins_centred_on_gates_by_hand():
    t = pd.date_range("2018-06-05 22:00", periods=6, freq="1s")
    heights = np.array([4.0, 9.0, 14.99, 15.0, 21.0, 26.0])
    ds = wind_dataset(t, [1.0, 3.0, 5.0, 7.0, 9.0, 11.0], np.zeros(6))
    ds["height"] = ("time", heights)
    out = profile_average(ds, 10.0)
    # bins [-5, 5) -> 0 m, [5, 15) -> 10 m, [15, 25) -> 20 m, [25, 35) -> 30 m
    assert out["height"].values.tolist() == [0.0, 10.0, 20.0, 30.0]
    assert out["eastward_wind"].values.tolist() == [1.0, 4.0, 8.0, 11.0]
    assert out["n_samples"].values.tolist() == [1, 2, 2, 1]
    assert out["height_bounds"].values[1].tolist() == [5.0, 15.0]
    assert out["time"].values[1] == np.datetime64("2018-06-05T22:00:01.5", "ns")
    assert np.array_equal(
        out["time_bounds"].values[2],
        np.array(["2018-06-05T22:00:03", "2018-06-05T22:00:04"], dtype="datetime64[ns]"),
    )


def test_vector_mean_over_records():
    ds = wind_dataset(
        ["2018-06-05 12:00", "2018-06-05 12:05"],
        [[1.0, 0.0], [3.0, 2.0]],
        [[0.0, 1.0], [0.0, 1.0]],
        height=[30.0, 40.0],
    )
    out = vector_mean(ds, "time")
    assert out["eastward_wind"].values.tolist() == [2.0, 1.0]
    assert out["wind_speed"].values[1] == pytest.approx(np.hypot(1.0, 1.0))


def test_real_uas_estimate_one_second_blocks_against_pandas(samples):
    """1-s averages of a real ArduCopter log's wind estimate and its track (height, position
    coordinates on time) equal pandas' means over the same valid, unflagged samples."""
    import windval

    log = samples / "uas" / "ardupilot_bin" / "copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"
    est = windval.estimate_wind(windval.open_dataset(log))
    out = block_average(est, "1s", min_coverage=0.0)
    dt = float(np.median(np.diff(est["time"].values)) / np.timedelta64(1, "s"))
    ok = (
        np.isfinite(est["eastward_wind"].values)
        & np.isfinite(est["northward_wind"].values)
        & (est["qc_eastward_wind"].values == 0)
        & (est["qc_northward_wind"].values == 0)
    )
    frame = pd.DataFrame(
        {
            "u": est["eastward_wind"].values,
            "h": np.where(np.isfinite(est["height"].values), est["height"].values, np.nan),
            "se2": est["eastward_wind_standard_error"].values ** 2,
            # the estimate's random errors are correlated over tau (in samples)
            "se2_tau": est["eastward_wind_standard_error"].values ** 2
            * np.maximum(est["eastward_wind_error_correlation_time"].values / dt, 1.0),
        },
        index=pd.DatetimeIndex(est["time"].values),
    )[ok]
    expected = frame.resample("1s").mean()
    n = frame["u"].resample("1s").count()
    got = out.sel(time=expected.index)
    assert np.allclose(got["eastward_wind"].values, expected["u"].values, equal_nan=True)
    assert np.allclose(got["height"].values, expected["h"].values, equal_nan=True)
    random = np.sqrt(np.minimum(expected["se2"], expected["se2_tau"] / n)).values
    assert np.allclose(got["eastward_wind_standard_error"].values, random, equal_nan=True)
    assert got["height"].attrs["standard_name"] == "height" and "height" in out.coords


@pytest.mark.parametrize(
    "name",
    [
        "asc_sodar/valcex_mcrae_20120101_first24records.sdr",
        "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt",
    ],
)
def test_block_averages_of_real_files_are_cf_clean(samples, tmp_path, name):
    import windval
    from tests.conftest import cf_high_priority_failures

    out = block_average(windval.open_dataset(samples / name), "60s")
    path = windval.to_netcdf(out, tmp_path / "blocks.nc")
    assert cf_high_priority_failures(path, tmp_path) == []
    back = windval.open_dataset(path)
    assert np.array_equal(back["time_bounds"].values, out["time_bounds"].values)
    assert (
        back["qc_wind_speed"].attrs["flag_meanings"] == out["qc_wind_speed"].attrs["flag_meanings"]
    )


def test_wind_only_keeps_the_means_and_drops_the_uncertainty():
    # an estimate-shaped dataset: components with QC, their errors, a track height
    times = [f"2018-06-05 18:00:{s:02d}" for s in range(0, 40, 10)]
    ds = wind_dataset(times, [1.0, 3.0, 2.0, 2.0], [0.0, 0.0, 2.0, 2.0])
    ds["eastward_wind_standard_error"] = _errors("eastward_wind_standard_error", [0.2] * 4)
    ds = ds.assign_coords(height=("time", [10.0, 12.0, 14.0, 16.0]))
    contract.add_qc(ds, "eastward_wind", {"gap": (np.array([False, True, False, False]), "x")})
    lean = wind_only(ds)
    assert "eastward_wind_standard_error" not in lean
    assert {"eastward_wind", "northward_wind", "qc_eastward_wind", "height"} <= set(lean.variables)
    full, thin = block_average(ds, "20s"), block_average(lean, "20s")
    # blocks 18:00 (1, 0) and (3, 0) flagged; 18:00:20 (2, 2) twice: worked by hand
    assert thin["eastward_wind"].values.tolist() == [1.0, 2.0]
    assert thin["height"].values.tolist() == [10.0, 15.0]
    for name in ("wind_speed", "wind_from_direction", "n_samples", "qc_wind_speed", "height"):
        assert np.array_equal(full[name].values, thin[name].values)
    assert "eastward_wind_standard_error" in full and "eastward_wind_standard_error" not in thin


def test_means_keep_the_input_coordinates_in_order_with_their_indexes():
    # a profiler with gate labels indexed on height (sel(gate=...)) and its station position
    times = [f"2018-06-05 18:00:{s:02d}" for s in range(0, 40, 10)]
    east = [[1.0, 1.0], [1.0, 3.0], [1.0, 2.0], [1.0, 2.0]]
    north = [[1.0, 0.0], [1.0, 0.0], [1.0, 2.0], [1.0, 2.0]]
    ds = wind_dataset(times, east, north, height=[10.0, 20.0])
    ds = ds.assign_coords(gate=("height", ["a", "b"]), station="s1", latitude=37.2)
    ds = ds.set_xindex("gate")
    for out in (block_average(ds, "20s", min_coverage=0.0), vector_mean(ds)):
        assert "gate" in out.xindexes
        assert float(out["latitude"]) == 37.2 and str(out["station"].values) == "s1"
        kept = ["height", "gate", "station", "latitude"]  # the input's order (time: blocks')
        assert [c for c in out.coords if c in ds.coords and c != "time"] == kept
    blocks = block_average(ds, "20s", min_coverage=0.0)
    # gate b: 18:00:00 holds (1, 0) and (3, 0), 18:00:20 holds (2, 2) twice
    assert blocks.sel(gate="b")["eastward_wind"].values.tolist() == [2.0, 2.0]
    assert blocks.sel(gate="b")["northward_wind"].values.tolist() == [0.0, 2.0]
    # over all four records of gate b: (8/4, 4/4)
    assert vector_mean(ds).sel(gate="b")["eastward_wind"].item() == 2.0
    assert vector_mean(ds).sel(gate="a")["wind_speed"].item() == pytest.approx(np.sqrt(2.0))


@pytest.mark.parametrize(
    "name",
    [
        "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin",  # errors, track
        "asc_sodar/valcex_mcrae_20120101_first24records.sdr",  # beams, gates, text
        "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt",
    ],
)
def test_the_averaged_variables_alone_give_the_same_means(samples, name):
    """What the season's jobs read (``averaged_variables``) is all the means are made of:
    block and profile means of those alone are those of the whole dataset, errors included."""
    import windval

    ds = windval.open_dataset(samples / name)
    if name.endswith(".bin"):
        ds = windval.estimate_wind(ds)
        suffixes = ("_standard_error", "_systematic_component")
        assert {f"eastward_wind{s}" for s in suffixes} <= set(averaged_variables(ds))
    part = ds[averaged_variables(ds)]
    assert len(part.data_vars) < len(ds.data_vars)

    def same(a: xr.Dataset, b: xr.Dataset) -> None:
        # the history line names the call's time: not what is compared
        a.attrs.pop("history"), b.attrs.pop("history")
        xr.testing.assert_identical(a, b)

    same(block_average(part, "60s"), block_average(ds, "60s"))
    if name.endswith(".bin"):
        climb = ds.isel(time=slice(0, 3000))
        same(profile_average(climb[averaged_variables(climb)]), profile_average(climb))
