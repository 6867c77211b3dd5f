"""A reference anemometer's wind found in a dataset (windval.validation.reference)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from windval import contract
from windval.errors import ConfigError
from windval.validation.reference import point_wind, reference_dataset


def _var(name: str, values: list[float], units: str, dims: tuple[str, ...] = ("time",)):
    return (dims, np.array(values), {"standard_name": name, "units": units})


def test_components_give_speed_and_direction_worked_by_hand():
    """Air moving west at 2 m/s (u = -2, v = 0) comes from the east (90 deg); moving
    north at 1 km/h comes from the south (180 deg) at 1/3.6 m/s."""
    ds = xr.Dataset(
        {
            "eastward_wind": _var("eastward_wind", [-2.0, 0.0], "m s-1"),
            "northward_wind": _var("northward_wind", [0.0, 1.0], "m s-1"),
        }
    )
    ds["northward_wind"].values[1] = 1 / 3.6
    speed, direction = point_wind(ds, "x")
    assert speed == pytest.approx([2.0, 1 / 3.6])
    assert direction == pytest.approx([90.0, 180.0])


def test_speed_in_knots_is_converted_and_a_profile_is_refused():
    ds = xr.Dataset({"wind_speed": _var("wind_speed", [1.0], "knot")})
    speed, direction = point_wind(ds, "x")
    assert speed == pytest.approx([1852 / 3600]) and direction is None
    sodar = xr.Dataset({"wind_speed": _var("wind_speed", [[1.0]], "m s-1", ("time", "height"))})
    with pytest.raises(ConfigError, match="not the wind of one point anemometer"):
        point_wind(sodar, "sodar.sdr")


def test_reference_dataset_has_the_components_of_its_direction():
    t = np.array(["2018-06-05T17:00:00"], "datetime64[ns]")
    ds = reference_dataset(t, np.array([2.0]), np.array([90.0]), what="w", attrs={}, raw_file="f")
    assert ds["eastward_wind"].values == pytest.approx([-2.0])
    assert ds["northward_wind"].values == pytest.approx([0.0], abs=1e-12)
    assert "f" in str(ds.attrs["raw_files"])
    assert contract.by_standard_name(ds, "wind_speed").name == "wind_speed"
