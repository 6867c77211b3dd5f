"""Indicators (contract/indicator.py): input units checked, attributes from the catalogue."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from windval import contract
from windval.contract.indicator import INDICATORS
from windval.errors import DataError
from windval.validation.averages import (
    block_average,
    profile_average,
    speed_direction,
    vector_mean,
)


def _wind(units: str = "m s-1", factor: float = 1.0) -> xr.Dataset:
    """The block_average docstring's four samples (values worked by hand below)."""
    t = pd.date_range("2018-06-05 18:04:00", periods=4, freq="150s")
    ds = xr.Dataset(
        {
            "eastward_wind": ("time", factor * np.array([1.0, 3.0, 2.0, 2.0])),
            "northward_wind": ("time", factor * np.array([0.0, 0.0, 2.0, 2.0])),
        },
        coords={"time": t},
    )
    for name in ("eastward_wind", "northward_wind"):
        ds[name].attrs.update(contract.cf_attrs(name), units=units)
    return ds


def test_block_average_numbers_and_attributes_from_the_declaration():
    out = block_average(_wind(), "300s", min_coverage=0.5)
    # by hand: blocks 18:00 (1, 0), 18:05 (mean of (3, 0) and (2, 2) = (2.5, 1)), 18:10 (2, 2)
    np.testing.assert_allclose(out["wind_speed"].values, [1.0, np.hypot(2.5, 1.0), np.hypot(2, 2)])
    np.testing.assert_allclose(out["wind_from_direction"].values[2], 225.0)
    for name in ("eastward_wind", "northward_wind", "wind_speed"):
        assert out[name].attrs["units"] == "m s-1"
        assert out[name].attrs["cell_methods"] == (
            "time: mean (interval: 150 s comment: vector mean of the samples in blocks "
            "[start, start + 300 s) aligned to 00:00 UTC)"
        )
    assert (
        out["wind_from_direction"].attrs["units"]
        == contract.cf_attrs("wind_from_direction")["units"]
    )
    assert out["n_samples"].attrs["units"] == "1"
    assert (
        out.attrs["history"]
        .splitlines()[-1]
        .endswith("block_average(period=300 s, min_coverage=0.5, exclude_flagged=True)")
    )


def test_inputs_in_other_units_give_the_same_numbers():
    a = block_average(_wind(), "300s", min_coverage=0.5)
    b = block_average(_wind("cm s-1", 100.0), "300s", min_coverage=0.5)
    np.testing.assert_allclose(a["wind_speed"].values, b["wind_speed"].values)
    assert b["eastward_wind"].attrs["units"] == "m s-1"


@pytest.mark.parametrize(
    "compute",
    [
        lambda ds: block_average(ds, "300s"),
        lambda ds: vector_mean(ds),
        speed_direction,
    ],
)
def test_wrong_units_are_a_one_line_data_error(compute):
    with pytest.raises(DataError) as err:
        compute(_wind("K"))
    assert "\n" not in str(err.value) and "'K'" in str(err.value)


def test_a_declared_input_not_used_is_checked_too():
    ds = _wind()
    ds["wind_speed"] = ("time", np.ones(4), {**contract.cf_attrs("wind_speed"), "units": "K"})
    with pytest.raises(DataError, match="wind_speed"):
        block_average(ds, "300s")


def test_every_indicator_of_the_averages_is_declared():
    for function in (block_average, profile_average, vector_mean, speed_direction):
        assert function.indicator is INDICATORS[function.__name__]


def test_vector_mean_and_speed_direction_attributes():
    mean = vector_mean(_wind())
    assert mean["wind_speed"].attrs["cell_methods"].startswith("time: mean")
    assert "vector_mean(dim=time, min_samples=1" in mean.attrs["history"]
    sd = speed_direction(_wind())
    np.testing.assert_allclose(sd["wind_speed"].values, [1.0, 3.0, np.hypot(2, 2), np.hypot(2, 2)])
    np.testing.assert_allclose(sd["wind_from_direction"].values[:2], [270.0, 270.0])
    assert sd["wind_speed"].attrs == {
        **contract.cf_attrs("wind_speed"),
        "units": "m s-1",
    }
