"""QC tests declared once (contract/qc_tests.yaml): assessments and thresholds on qc_<var>.

The oracle is a dataset whose flags are worked out by hand; cf_xarray decodes the flags as
an independent reader of flag_masks/flag_meanings.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import windval
from tests.conftest import cf_high_priority_failures
from windval import contract
from windval.contract.qc import QC_TESTS
from windval.io.netcdf import to_netcdf
from windval.validation import qc as vqc
from windval.validation.averages import block_average


def _sonic() -> xr.Dataset:
    """Six samples at 1 Hz: speeds -1, 2, 3, 45, 5, 6 m/s from 90 degrees."""
    times = pd.date_range("2018-06-05 18:00:00", periods=6, freq="1s").values
    speed = np.array([-1.0, 2.0, 3.0, 45.0, 5.0, 6.0])
    ds = xr.Dataset(
        {
            "wind_speed": ("time", speed, contract.cf_attrs("wind_speed")),
            "wind_from_direction": (
                "time",
                np.full(6, 90.0),
                contract.cf_attrs("wind_from_direction"),
            ),
        },
        coords={"time": contract.time_coord(times)},
    )
    ds.attrs = contract.global_attrs(title="t", source="s", raw_files=["a"], history="test")
    return ds


def test_every_declared_test_is_bad_or_suspect_and_named_once():
    assert {t.assessment for t in QC_TESTS.values()} <= {"Bad", "Suspect"}
    names = [n for t in QC_TESTS.values() for n in t.thresholds]
    assert len(names) == len(set(names))
    assert QC_TESTS["outside_valid_range"].thresholds.keys() == {"fail_min", "fail_max"}


def test_range_test_writes_assessment_and_thresholds_worked_by_hand():
    ds = vqc.range_test(_sonic(), {"wind_speed": (0.0, 40.0)})
    qc = ds["qc_wind_speed"]
    # by hand: -1 < 0 and 45 > 40 fail; the other four pass; one test, bit 1
    np.testing.assert_array_equal(qc.values, [1, 0, 0, 1, 0, 0])
    assert qc.attrs["flag_meanings"] == "outside_valid_range"
    assert qc.attrs["flag_assessments"] == "Bad"
    assert qc.attrs["fail_min"] == 0.0 and qc.attrs["fail_max"] == 40.0
    # the direction got its physical limits [0, 360] and nothing failed
    assert ds["qc_wind_from_direction"].attrs["fail_max"] == 360.0
    assert int(ds["qc_wind_from_direction"].sum()) == 0
    # an open side writes no threshold
    open_top = vqc.range_test(_sonic(), {"wind_speed": (0.0, None)})["qc_wind_speed"]
    assert "fail_max" not in open_top.attrs and open_top.attrs["fail_min"] == 0.0


def test_cf_xarray_decodes_the_flags(tmp_path):
    cfx = pytest.importorskip("cf_xarray")
    assert cfx
    ds = vqc.range_test(_sonic(), {"wind_speed": (0.0, 40.0)})
    contract.add_qc(ds, "wind_speed", {"my_own_test": (np.arange(6) == 2, "a test of one's own")})
    flags = ds["qc_wind_speed"].cf.flags
    np.testing.assert_array_equal(flags["outside_valid_range"].values, [1, 0, 0, 1, 0, 0])
    np.testing.assert_array_equal(flags["my_own_test"].values, [0, 0, 1, 0, 0, 0])
    # an undeclared meaning is Suspect; qc_mask can keep only the Bad tests
    assert ds["qc_wind_speed"].attrs["flag_assessments"] == "Bad Suspect"
    bad = contract.qc_mask(ds, "wind_speed", assessments=["Bad"])
    np.testing.assert_array_equal(bad.values, [1, 0, 0, 1, 0, 0])
    tests = contract.qc_tests(ds, "wind_speed")
    assert [(t["bit"], t["meaning"], t["assessment"]) for t in tests] == [
        (1, "outside_valid_range", "Bad"),
        (2, "my_own_test", "Suspect"),
    ]
    assert tests[0]["thresholds"] == {"fail_min": 0.0, "fail_max": 40.0}
    # the NetCDF round trip keeps them
    path = to_netcdf(ds, tmp_path / "qc.nc")
    back = windval.open_dataset(path)
    assert contract.qc_tests(back, "wind_speed") == tests


def test_real_file_with_assessments_and_thresholds_stays_cf_compliant(samples, tmp_path):
    sonic = windval.open_dataset(samples / "gill_windsonic" / "ncas_cvao_sonic_2017-08-30.txt")
    sonic = vqc.range_test(sonic, {"wind_speed": (0.0, 5.0)})
    qc = sonic["qc_wind_speed"]
    assert qc.attrs["fail_max"] == 5.0
    assert qc.attrs["flag_assessments"].split()[-1] == "Bad"
    flagged = contract.qc_mask(sonic, "wind_speed", ["outside_valid_range"])
    np.testing.assert_array_equal(flagged.values, (sonic["wind_speed"] > 5.0).values)
    path = to_netcdf(sonic, tmp_path / "sonic.nc")
    assert cf_high_priority_failures(path, tmp_path) == []


def test_undeclared_threshold_is_refused():
    with pytest.raises(ValueError, match="declares no threshold 'fail_speed_max'"):
        contract.add_qc(
            _sonic(),
            "wind_speed",
            {"outside_valid_range": (np.zeros(6, bool), "x", {"fail_speed_max": 3.0})},
        )


def test_block_average_coverage_threshold_and_carried_assessment():
    ds = vqc.range_test(_sonic(), {"wind_speed": (0.0, 40.0)})
    blocks = block_average(ds, "2s", min_coverage=0.75)
    qc = blocks["qc_wind_speed"]
    assert qc.attrs["fail_coverage_min"] == 0.75
    meanings = qc.attrs["flag_meanings"].split()
    assessments = dict(zip(meanings, qc.attrs["flag_assessments"].split(), strict=True))
    assert assessments == {"insufficient_coverage": "Bad", "outside_valid_range": "Bad"}
    # by hand: blocks [0,2) [2,4) [4,6) hold samples (-1, 2) (3, 45) (5, 6); the flagged
    # -1 and 45 leave one valid sample of two (coverage 0.5 < 0.75) in the first two
    bit = {m: int(b) for m, b in zip(meanings, qc.attrs["flag_masks"], strict=True)}
    np.testing.assert_array_equal(
        qc.values,
        [bit["insufficient_coverage"] | bit["outside_valid_range"]] * 2 + [0],
    )


def test_readers_use_only_declared_tests(samples):
    paths = {
        "asc_sdr": samples / "asc_sodar" / "valcex_mcrae_20120101_first24records.sdr",
        "gill": samples / "gill_windsonic" / "ncas_cvao_sonic_2017-08-30.txt",
    }
    for path in paths.values():
        ds = windval.open_dataset(path)
        for name in ds.data_vars:
            if str(name).startswith("qc_"):
                meanings = ds[name].attrs["flag_meanings"].split()
                assert set(meanings) <= set(QC_TESTS), (path.name, name, meanings)
                assert len(ds[name].attrs["flag_assessments"].split()) == len(meanings)
