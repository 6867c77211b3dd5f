"""windval.api: open_reference, the reference anemometer as one wind time series."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import windval
from windval.errors import ConfigError, DataError

MARCH = "uas/crowe2020_solo_sonic/data_032620-concat-solo.csv"
BIN_344 = "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"
SDR = "asc_sodar/valcex_mcrae_20120101_first24records.sdr"
GILL = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt"


def test_the_reference_columns_of_a_tabular_log(samples):
    ref = windval.open_reference(samples / MARCH, source="log")
    # oracle: the CSV read by pandas (the sonic's columns, one row per second)
    csv = pd.read_csv(samples / MARCH)
    np.testing.assert_allclose(ref["wind_speed"].values, csv["sonic_wind"].to_numpy())
    np.testing.assert_allclose(ref["wind_from_direction"].values, csv["sonic_wind_dir"].to_numpy())
    t = pd.to_datetime(csv["datetime"], utc=True).dt.tz_localize(None).to_numpy("M8[ns]")
    np.testing.assert_array_equal(ref["time"].values.astype("M8[ns]"), t)
    # components of a wind from 90 degrees (east) at 1 m/s point west: u = -1, v = 0 (by hand)
    k = np.argmin(np.abs(csv["sonic_wind_dir"].to_numpy() - 90.0))
    s, d = csv["sonic_wind"].iloc[k], np.radians(csv["sonic_wind_dir"].iloc[k])
    assert ref["eastward_wind"].values[k] == pytest.approx(-s * np.sin(d))
    assert ref["northward_wind"].values[k] == pytest.approx(-s * np.cos(d))
    assert ref["wind_speed"].attrs["units"] == "m s-1"
    # "auto" decides by the format: the same for a log
    auto = windval.open_reference(samples / MARCH)
    np.testing.assert_array_equal(auto["wind_speed"].values, ref["wind_speed"].values)


def test_a_point_anemometer_file(samples):
    ref = windval.open_reference(samples / GILL, source="anemometer")
    sonic = windval.open_dataset(samples / GILL)
    np.testing.assert_array_equal(ref["time"].values, sonic["time"].values)
    np.testing.assert_array_equal(ref["wind_speed"].values, sonic["wind_speed"].values)
    assert set(ref.data_vars) == {
        "wind_speed",
        "wind_from_direction",
        "eastward_wind",
        "northward_wind",
    }
    assert "ncas_cvao_sonic_2017-08-30.txt" in ref.attrs["raw_files"]


@pytest.mark.parametrize(
    ("path", "source", "error", "message"),
    [
        (SDR, "auto", ConfigError, "holds wind speed on (time, height)"),
        (BIN_344, "anemometer", ConfigError, "is a flight log (dataflash)"),
        (GILL, "log", ConfigError, "not a flight log with reference columns"),
        (BIN_344, "log", DataError, "the log has no reference wind columns"),
    ],
)
def test_what_is_not_a_reference_is_a_clear_error(samples, path, source, error, message):
    with pytest.raises(error, match=message.replace("(", r"\(").replace(")", r"\)")) as info:
        windval.open_reference(samples / path, source=source)
    assert str(samples / path) in str(info.value)
    with pytest.raises(ConfigError, match="source must be"):
        windval.open_reference(samples / path, source="sonic")


def test_a_foreign_anemometer_in_knots_is_converted(tmp_path):
    import xarray as xr

    t = np.array(["2018-06-05T13:00", "2018-06-05T13:00:01"], "M8[ns]")
    ds = xr.Dataset(
        {
            "ff": ("time", [10.0, 20.0], {"standard_name": "wind_speed", "units": "knot"}),
            "dd": (
                "time",
                [0.5 * np.pi, np.pi],
                {"standard_name": "wind_from_direction", "units": "rad"},
            ),
        },
        coords={"time": t},
    )
    ds.to_netcdf(tmp_path / "kn.nc")
    ref = windval.open_reference(tmp_path / "kn.nc", source="anemometer")
    # 1 knot = 1852 m / 3600 s exactly; pi/2 rad = 90 degrees
    np.testing.assert_allclose(ref["wind_speed"].values, [10 * 1852 / 3600, 20 * 1852 / 3600])
    np.testing.assert_allclose(ref["wind_from_direction"].values, [90.0, 180.0])
    ds["ff"].attrs["units"] = "K"
    ds.to_netcdf(tmp_path / "k.nc")
    with pytest.raises(DataError, match="not a speed"):
        windval.open_reference(tmp_path / "k.nc", source="anemometer")


def test_components_only_several_speeds_and_a_sonic_netcdf_as_a_log(tmp_path):
    import xarray as xr

    t = np.array(["2018-06-05T13:00", "2018-06-05T13:00:01"], "M8[ns]")
    attrs = {"units": "m s-1"}
    uv = xr.Dataset(
        {
            "u": ("time", [-3.0, 0.0], {**attrs, "standard_name": "eastward_wind"}),
            "v": ("time", [0.0, 4.0], {**attrs, "standard_name": "northward_wind"}),
        },
        coords={"time": t},
    )
    uv.to_netcdf(tmp_path / "uv.nc")
    ref = windval.open_reference(tmp_path / "uv.nc")
    # towards the west at 3 m/s comes from the east (90); towards the north from 180
    np.testing.assert_allclose(ref["wind_speed"].values, [3.0, 4.0])
    np.testing.assert_allclose(ref["wind_from_direction"].values, [90.0, 180.0])
    two = xr.Dataset(
        {n: ("time", [1.0, 2.0], {**attrs, "standard_name": "wind_speed"}) for n in ("a", "b")},
        coords={"time": t},
    )
    two.to_netcdf(tmp_path / "two.nc")
    with pytest.raises(ConfigError, match="several wind_speed variables"):
        windval.open_reference(tmp_path / "two.nc")
    with pytest.raises(ConfigError, match="is a NetCDF file, not a flight log"):
        windval.open_reference(tmp_path / "uv.nc", source="log")
    # directions are wrapped to [0, 360)
    neg = uv.assign(
        d=(
            "time",
            [-0.5 * np.pi, 3 * np.pi],
            {"standard_name": "wind_from_direction", "units": "rad"},
        )
    )
    neg = neg.assign(s=("time", [1.0, 1.0], {**attrs, "standard_name": "wind_speed"}))
    neg.to_netcdf(tmp_path / "neg.nc")
    np.testing.assert_allclose(
        windval.open_reference(tmp_path / "neg.nc")["wind_from_direction"].values, [270.0, 180.0]
    )
