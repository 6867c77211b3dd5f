"""The summary rows of the validation jobs: one list of figures, ``ROW_KEYS``."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from windval import contract
from windval.campaign.validate.rows import difference_row, figures_row, has_direction
from windval.validation.metrics import ROW_KEYS


def test_figures_row_puts_the_figures_in_row_keys_order_and_none_for_the_missing():
    row = figures_row("a", {"n": 0, "candidate": "c", "reference": "r"}, kind="profile")
    assert list(row) == ["name", *ROW_KEYS, "kind"]
    assert row["n"] == 0 and row["reference"] == "r" and row["candidate"] == "c"
    assert all(row[k] is None for k in ROW_KEYS if k not in ("n", "reference", "candidate"))


def test_figures_row_refuses_a_figure_that_is_not_a_row_key():
    with pytest.raises(ValueError, match="speed_mbee"):
        figures_row("a", {"speed_mbee": 1.0})


def test_difference_row_figures_worked_by_hand():
    """Differences 1, -1, 3 m/s (MBE 1, RMSE sqrt(11/3)) and 10, NaN, -20 deg (MBE -5,
    RMSE sqrt(250)); NaN becomes None."""
    diff = xr.Dataset(
        {
            "wind_speed_difference": ("height", np.array([1.0, -1.0, 3.0])),
            "wind_from_direction_difference": ("height", np.array([10.0, np.nan, -20.0])),
        }
    )
    row = difference_row(diff, "p", "sodar", "uas", bin_m=10.0, missing=math.nan)
    assert list(row) == ["name", *ROW_KEYS, "n_direction", "bin_m", "missing"]
    assert row["n"] == 3 and row["n_direction"] == 2
    assert row["speed_mbe"] == pytest.approx(1.0)
    assert row["speed_rmse"] == pytest.approx(math.sqrt(11 / 3))
    assert row["direction_mbe"] == pytest.approx(-5.0)
    assert row["direction_rmse"] == pytest.approx(math.sqrt(250.0))
    assert row["height_m"] is None and row["period_s"] is None and row["missing"] is None


def test_a_direction_is_found_by_standard_name_as_validation_finds_it() -> None:
    t = np.array(["2018-06-05T18:00", "2018-06-05T18:00:01"], "datetime64[ns]")

    def one(name: str, standard_name: str, values: list[float]) -> xr.Dataset:
        ds = xr.Dataset({name: ("time", np.array(values))}, coords={"time": t})
        ds[name].attrs.update(contract.cf_attrs(standard_name))
        return ds

    assert has_direction(one("wdir", "wind_from_direction", [np.nan, 90.0]))  # another name
    assert has_direction(one("u", "eastward_wind", [1.0, np.nan]))
    assert not has_direction(one("wdir", "wind_from_direction", [np.nan, np.nan]))
    assert not has_direction(one("wind_speed", "wind_speed", [1.0, 2.0]))  # speed only
