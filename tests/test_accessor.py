"""The ds.windval accessor: registered by windval's openers, calling the existing API."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import xarray as xr

import windval
from windval import contract
from windval.validation import qc as vqc
from windval.validation.averages import block_average, speed_direction
from windval.validation.compare import compare

SONIC = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt"


def test_registered_by_api_not_by_import_windval():
    code = (
        "import xarray as xr, windval; a = hasattr(xr.Dataset(), 'windval'); "
        "windval.open_dataset; print(a, hasattr(xr.Dataset(), 'windval'))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]


def _same(a: xr.Dataset, b: xr.Dataset) -> None:
    """Identical but for the time stamps of history."""
    assert (
        a.attrs.pop("history").splitlines()[-1][20:] == b.attrs.pop("history").splitlines()[-1][20:]
    )
    xr.testing.assert_identical(a, b)


def test_methods_are_the_api(samples):
    ds = windval.open_dataset(samples / SONIC)
    _same(ds.windval.block_average("300s"), block_average(ds, "300s"))
    _same(ds.windval.speed_direction(), speed_direction(ds))
    ranged = vqc.range_test(ds, {"wind_speed": (0.0, 5.0)})
    xr.testing.assert_identical(
        ranged.windval.qc_mask("wind_speed", ["outside_valid_range"]),
        contract.qc_mask(ranged, "wind_speed", ["outside_valid_range"]),
    )
    xr.testing.assert_identical(
        ranged.windval.qc_mask("wind_speed", assessments=["Suspect"]),
        contract.qc_mask(ranged, "wind_speed", assessments=["Suspect"]),
    )
    assert ranged.windval.qc_tests("wind_speed") == contract.qc_tests(ranged, "wind_speed")
    shifted = ds.copy()
    shifted["eastward_wind"] = ds["eastward_wind"] + 0.5
    mine = ds.windval.compare(shifted, period="600s")
    theirs = compare(ds, shifted, period="600s")
    np.testing.assert_allclose(mine.speed_rmse, theirs.speed_rmse)
    assert mine.n == theirs.n
