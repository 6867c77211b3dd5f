"""fuse(): placement on the grid worked by hand, QC carried through, CF compliance, dask."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import windval
from tests.conftest import cf_high_priority_failures
from tests.validation.helpers import wind_dataset
from windval import contract
from windval.errors import DataError
from windval.validation import fuse


def _sources():
    t_sonic = pd.date_range("2018-06-05 18:00", periods=1200, freq="500ms")  # 10 min at 2 Hz
    sonic = wind_dataset(t_sonic, np.full(1200, 1.0), np.zeros(1200))
    sonic.attrs["measurement_height_agl_m"] = 10.0
    bad = np.zeros(1200, dtype=bool)
    bad[:7] = True
    contract.add_qc(sonic, "eastward_wind", {"sensor_status_not_ok": (bad, "status not OK")})
    t_sodar = pd.date_range("2018-06-05 18:00", periods=2, freq="300s")
    gates = [10.0, 20.0, 30.0]
    east = np.array([[2.0, 3.0, 4.0], [5.0, 6.0, 7.0]])
    sodar = wind_dataset(t_sodar, east, np.zeros((2, 3)), height=gates)
    contract.add_qc(
        sodar,
        "eastward_wind",
        {"snr_below_threshold": (np.array([[False, True, False], [False, False, False]]), "SNR")},
    )
    t_uas = pd.date_range("2018-06-05 18:05", periods=3000, freq="100ms")
    uas = wind_dataset(t_uas, np.full(3000, 9.0), np.zeros(3000))
    uas = uas.assign_coords(  # a trajectory: position coordinates on time
        height=("time", np.full(3000, 21.0)),
        latitude=("time", np.full(3000, 37.2)),
        longitude=("time", np.linspace(-80.5, -80.4, 3000)),
    )
    return {"SA": sonic, "SR-SoDAR": sodar, "hover": uas}


def test_fuse_by_hand():
    fused = fuse(_sources(), "300s", heights=[10.0, 15.0, 20.0, 30.0])
    assert fused.sizes == {"source": 3, "time": 2, "height": 4, "qc_test": 2, "nv": 2}
    speed = fused["eastward_wind"].sel(source_name="SR-SoDAR").values
    # gates 10/20/30 on the grid; 15 m is 5 m from two gates: not closer than half a spacing;
    # the flagged sample (first record, 20 m) is left out of the mean
    assert np.array_equal(speed, [[2, np.nan, np.nan, 4], [5, np.nan, 6, 7]], equal_nan=True)
    sonic = fused["eastward_wind"].sel(source_name="SA").values
    assert np.array_equal(sonic[:, 0], [1.0, 1.0]) and np.isnan(sonic[:, 1:]).all()
    uas = fused["eastward_wind"].sel(source_name="hover").values  # 21 m -> 20 m, second block
    assert np.isnan(uas[0]).all() and uas[1, 2] == 9.0
    assert fused["source_height"].sel(source_name="hover").values[1, 2] == 21.0
    counts = fused["flagged_sample_count"]
    assert counts.sel(source_name="SA", qc_test_meaning="sensor_status_not_ok").values[0, 0] == 7
    snr = contract.qc_mask(fused, "wind_speed", ["snr_below_threshold"])
    assert snr.sel(source_name="SR-SoDAR").values[0].tolist() == [False, False, True, False]
    cover = contract.qc_mask(fused, "wind_speed", ["insufficient_coverage"])
    assert not cover.sel(source_name="SA").values[:, 0].any()
    assert cover.sel(source_name="SA").values[:, 1:].all()  # no data at those heights
    assert fused.attrs["featureType"] == "timeSeriesProfile"
    lat = fused["latitude"].values
    # the stations' positions are unknown; the track's is its block mean (one block here)
    assert np.isnan(lat[:2]).all() and lat[2] == pytest.approx(37.2)
    assert fused["longitude"].values[2] == pytest.approx(-80.45)


def test_fused_file_is_cf_clean_and_reads_back(tmp_path):
    fused = fuse(_sources(), "300s")
    assert fused["height"].values.tolist() == [10.0, 20.0, 30.0]
    path = windval.to_netcdf(fused, tmp_path / "fused.nc")
    assert cf_high_priority_failures(path, tmp_path) == []
    back = windval.open_dataset(path)
    assert np.array_equal(back["wind_speed"].values, fused["wind_speed"].values, equal_nan=True)
    assert back["source_name"].values.tolist() == ["SA", "SR-SoDAR", "hover"]


def test_fuse_dask_and_lazy_export():
    src = _sources()
    lazy = {k: v.chunk({"time": 500}) for k, v in src.items()}
    a = fuse(src, "300s")
    b = windval.fuse(lazy, "300s")
    assert np.array_equal(a["wind_speed"].values, b["wind_speed"].values, equal_nan=True)
    assert (a["qc_wind_speed"].values == b["qc_wind_speed"].values).all()


def test_fuse_refuses_sources_years_apart():
    src = _sources()
    late = src["SA"].assign_coords(time=src["SA"]["time"].values + np.timedelta64(3650, "D"))
    with pytest.raises(DataError, match="span"):
        fuse({"a": src["SR-SoDAR"], "b": late}, "1s")


def test_fuse_converts_each_source_by_its_units():
    """A SoDAR in knots and a sonic in cm s-1 fuse to the m/s values; a source in K is refused."""
    src = _sources()
    knot = 1852.0 / 3600.0  # m/s: one nautical mile per hour, by definition
    other = dict(src)
    other["SR-SoDAR"] = src["SR-SoDAR"].copy()
    other["SA"] = src["SA"].copy()
    for name, units, size in (("SR-SoDAR", "knot", knot), ("SA", "cm s-1", 0.01)):
        for var in ("eastward_wind", "northward_wind"):
            other[name][var] = (src[name][var] / size).assign_attrs(src[name][var].attrs)
            other[name][var].attrs["units"] = units
    heights = [10.0, 20.0, 30.0]
    a, b = fuse(src, "300s", heights=heights), fuse(other, "300s", heights=heights)
    for var in ("eastward_wind", "wind_speed", "wind_from_direction"):
        assert np.allclose(a[var].values, b[var].values, rtol=1e-12, equal_nan=True), var
    assert b["eastward_wind"].sel(source_name="SR-SoDAR").values[0, 0] == pytest.approx(2.0)
    other["SA"]["northward_wind"].attrs["units"] = "K"
    with pytest.raises(DataError, match=r"'northward_wind' .*units 'K'"):
        fuse(other, "300s", heights=heights)
