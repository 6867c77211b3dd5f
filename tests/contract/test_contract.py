"""Tests of the data contract, the NetCDF writer, descriptors and the CLI."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import windval
from tests.conftest import cf_high_priority_failures
from windval import contract
from windval.cli import main
from windval.config.instruments import load_descriptor
from windval.errors import ConfigError, DataError, FormatError, OutputError
from windval.io.common import parse_utc_token, resolve_utc_offset
from windval.io.netcdf import to_netcdf


def _profile_dataset() -> xr.Dataset:
    times = np.array(["2018-06-05T13:00:00", "2018-06-05T13:05:00.123456"], dtype="datetime64[ns]")
    heights = [10.0, 20.0, 30.0]
    speed = np.array([[1.0, 2.0, np.nan], [3.0, 4.0, 5.0]])
    ds = xr.Dataset(
        {"wind_speed": (("time", "height"), speed, contract.cf_attrs("wind_speed"))},
        coords={"time": contract.time_coord(times), "height": contract.height_coord(heights)},
        attrs=contract.global_attrs(
            title="test",
            source="synthetic",
            raw_files=["a.txt"],
            history="made in a test",
            featureType="timeSeriesProfile",
        ),
    )
    contract.add_qc(ds, "wind_speed", {"too_fast": (speed > 4.5, "speed above 4.5 m/s")})
    contract.add_qc(ds, "wind_speed", {"gap": (np.isnan(speed), "missing value")})
    return ds


def test_add_qc_packs_bits_and_links_ancillary():
    ds = _profile_dataset()
    qc = ds["qc_wind_speed"]
    assert qc.dtype == np.int32
    assert qc.attrs["flag_meanings"] == "too_fast gap"
    np.testing.assert_array_equal(qc.attrs["flag_masks"], [1, 2])
    assert qc.attrs["flag_masks"].dtype == np.int32
    np.testing.assert_array_equal(qc.values, [[0, 0, 2], [0, 0, 1]])
    assert ds["wind_speed"].attrs["ancillary_variables"] == "qc_wind_speed"
    np.testing.assert_array_equal(contract.qc_mask(ds, "wind_speed", ["gap"]).values[0], [0, 0, 1])
    # The same meaning again ORs into the same bit.
    contract.add_qc(ds, "wind_speed", {"too_fast": (np.ones((2, 3), bool), "speed above 4.5 m/s")})
    assert ds["qc_wind_speed"].attrs["flag_meanings"] == "too_fast gap"
    assert int(ds["qc_wind_speed"].values[0, 2]) == 3


def test_add_qc_to_several_variables_gives_each_its_own_bits():
    ds = _profile_dataset()  # wind_speed has qc: too_fast (1), gap (2)
    ds["wind_from_direction"] = (
        ("time", "height"),
        np.full((2, 3), 90.0),
        contract.cf_attrs("wind_from_direction"),
    )
    ds["eastward_wind"] = (("time", "height"), np.ones((2, 3)), contract.cf_attrs("eastward_wind"))
    calm = np.array([[True, False, False], [False, False, True]])
    contract.add_qc(
        ds, ["wind_speed", "wind_from_direction", "eastward_wind"], {"calm": (calm, "calm")}
    )
    # the existing qc gains bit 4; the two new ones get bit 1, by hand
    np.testing.assert_array_equal(ds["qc_wind_speed"].values, [[4, 0, 2], [0, 0, 5]])
    for name in ("wind_from_direction", "eastward_wind"):
        qc = ds[f"qc_{name}"]
        np.testing.assert_array_equal(qc.values, [[1, 0, 0], [0, 0, 1]])
        assert qc.attrs["flag_meanings"] == "calm"
        assert qc.attrs["long_name"] == contract.cf_attrs(f"qc_{name}")["long_name"]
        assert ds[name].attrs["ancillary_variables"] == f"qc_{name}"
    ds["qc_eastward_wind"].values[0, 0] = 0  # each has its own values
    assert int(ds["qc_wind_from_direction"].values[0, 0]) == 1


def test_validate_accepts_contract_and_reports_problems():
    ds = _profile_dataset()
    assert contract.validate(ds) == []
    bad = ds.isel(time=[1, 0])
    assert "time is not strictly increasing" in contract.validate(bad)
    bad = ds.copy()
    bad["wind_speed"].attrs["standard_name"] = "speed"
    assert any("standard_name" in p for p in contract.validate(bad))


def test_time_is_kept_at_microseconds():
    t = contract.to_utc_datetime64(["2020-01-01T00:00:00.123456789"])
    assert t[0] == np.datetime64("2020-01-01T00:00:00.123456", "ns")


def test_by_standard_name_prefers_the_variable_named_after_it():
    ds = _profile_dataset()
    ds["wind_speed_raw"] = ds["wind_speed"].copy()
    assert contract.by_standard_name(ds, "wind_speed").name == "wind_speed"
    with pytest.raises(KeyError):
        contract.by_standard_name(ds, "eastward_wind")


def test_netcdf_round_trip_is_identical_and_cf_clean(tmp_path):
    ds = _profile_dataset()
    path = to_netcdf(ds, tmp_path / "out.nc")
    back = windval.open_dataset(path)
    xr.testing.assert_identical(ds, back)
    assert cf_high_priority_failures(path, tmp_path) == []
    assert not list(tmp_path.glob(".*.tmp")), "temporary file left behind"


def test_netcdf_write_is_atomic_on_failure(tmp_path):
    target = tmp_path / "out.nc"
    target.write_bytes(b"previous content")
    ds = _profile_dataset()
    ds["bad"] = xr.Variable("time", np.array([object(), object()]))
    with pytest.raises((TypeError, ValueError)):
        to_netcdf(ds, target)
    assert target.read_bytes() == b"previous content"
    assert not list(tmp_path.glob(".*.tmp"))


def test_netcdf_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        to_netcdf(_profile_dataset(), tmp_path / "nope" / "x.nc")


@pytest.mark.parametrize(
    ("token", "hours"),
    [("UTC-08", -8.0), ("UTC+05:30", 5.5), ("UTC", 0.0), ("UTC+1", 1.0), ("EDT", None)],
)
def test_parse_utc_token(token, hours):
    assert parse_utc_token(token) == hours


def test_resolve_utc_offset_rules():
    assert resolve_utc_offset(-4, None, "f", required=True, what="x") == -4.0
    assert resolve_utc_offset("UTC-04", None, "f", required=True, what="x") == -4.0
    assert resolve_utc_offset(None, {"utc_offset_h": 5.5}, "f", required=True, what="x") == 5.5
    assert resolve_utc_offset(None, {}, "f", required=False, what="x") is None
    with pytest.raises(DataError, match="--utc-offset"):
        resolve_utc_offset(None, {"utc_offset_h": None}, "f", required=True, what="stamps")
    with pytest.raises(ConfigError):
        resolve_utc_offset("soon", None, "f", required=True, what="x")
    with pytest.raises(ConfigError):
        resolve_utc_offset(20, None, "f", required=True, what="x")


def test_descriptor_errors_point_at_the_yaml_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("id: x\nkind: sodar\nmake: ASC\nmodel: m\nname: n\nformat: asc_sdr\nspecs: 1\n")
    with pytest.raises(ConfigError) as err:
        load_descriptor(bad)
    assert err.value.line == 7
    broken = tmp_path / "broken.yaml"
    broken.write_text("id: x\nkind: [sodar\n")
    with pytest.raises(ConfigError) as err:
        load_descriptor(broken)
    assert err.value.line is not None
    with pytest.raises(ConfigError, match="unknown descriptor"):
        load_descriptor("no-such-instrument")


def test_unknown_content_is_a_format_error(tmp_path):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x00\x01 nothing windval knows")
    with pytest.raises(FormatError, match="not recognised"):
        windval.open_dataset(junk)


def test_cli_errors_are_one_line_exit_2(tmp_path, capsys):
    junk = tmp_path / "junk.txt"
    junk.write_text("hello\n")
    assert main(["info", str(junk)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"windval: error: {junk}: ")
    assert main(["convert", str(junk)]) == 2  # missing -o
    assert capsys.readouterr().err.startswith("windval: error: Missing option")
    assert main(["convert", str(junk), "-o", str(junk)]) == 2
    assert "overwrite an input" in capsys.readouterr().err
    assert junk.read_text() == "hello\n"


def test_cli_version_and_help(capsys):
    assert main(["--version"]) == 0
    assert windval.__version__ in capsys.readouterr().out
    for command in ("convert", "info", "formats"):
        assert main([command, "--help"]) == 0
        assert "Usage:" in capsys.readouterr().out


def test_xarray_backend_opens_netcdf_written_by_windval(tmp_path):
    from windval.backend import WindvalBackendEntrypoint

    ds = _profile_dataset()
    path = to_netcdf(ds, tmp_path / "x.nc")
    back = xr.open_dataset(path, engine=WindvalBackendEntrypoint)
    xr.testing.assert_identical(ds, back)


def test_text_lines_split_only_on_line_breaks():
    from windval.io.common import text_lines

    assert text_lines(b"a\r\nb\rc\nd\x0ce\x1cf\n") == ["a", "b", "c", "d\x0ce\x1cf"]
    assert text_lines(b"") == []


def test_add_qc_keeps_extra_attributes_and_single_flag_round_trip(tmp_path):
    ds = _profile_dataset().drop_vars("qc_wind_speed")
    ds["wind_speed"].attrs.pop("ancillary_variables")
    contract.add_qc(ds, "wind_speed", {"gap": (np.isnan(ds["wind_speed"].values), "missing")})
    ds["qc_wind_speed"].attrs["threshold"] = 4.5
    contract.add_qc(ds, "wind_speed", {"gap": (np.zeros((2, 3), bool), "missing")})
    assert ds["qc_wind_speed"].attrs["threshold"] == 4.5
    path = to_netcdf(ds, tmp_path / "one.nc")
    xr.testing.assert_identical(ds, windval.open_dataset(path))


@pytest.mark.parametrize("bad", [[1], {"h": 1}, True])
def test_utc_offset_of_wrong_type_is_a_config_error(bad):
    with pytest.raises(ConfigError):
        resolve_utc_offset(bad, None, "f", required=True, what="x")


def test_netcdf_time_round_trip_is_exact_to_the_microsecond(tmp_path):
    rng = np.random.default_rng(3)
    us = np.sort(rng.integers(1_500_000_000_000_000, 1_700_000_000_000_000, 2000))
    times = np.unique(us).astype("datetime64[us]").astype("datetime64[ns]")
    ds = xr.Dataset(
        {"wind_speed": ("time", np.ones(times.size), contract.cf_attrs("wind_speed"))},
        coords={"time": contract.time_coord(times)},
        attrs=contract.global_attrs(title="t", source="s", raw_files=["r"], history="h"),
    )
    ds["start"] = xr.Variable("time", times, attrs={"long_name": "a time variable"})
    back = windval.open_dataset(to_netcdf(ds, tmp_path / "t.nc"))
    xr.testing.assert_identical(ds, back)


def test_time_bounds_round_trip(tmp_path):
    times = np.array(["2014-03-02T00:30:00", "2014-03-02T00:45:00"], dtype="datetime64[ns]")
    ds = xr.Dataset(
        {"wind_speed": ("time", [1.0, 2.0], contract.cf_attrs("wind_speed"))},
        coords={"time": contract.time_coord(times, bounds="time_bounds")},
        attrs=contract.global_attrs(title="t", source="s", raw_files=["r"], history="h"),
    )
    ds["time_bounds"] = xr.Variable(
        ("time", "nv"), np.stack([times - np.timedelta64(15, "m"), times], 1)
    )
    back = windval.open_dataset(to_netcdf(ds, tmp_path / "b.nc"))
    assert back["time_bounds"].dtype == np.dtype("datetime64[ns]")
    xr.testing.assert_identical(ds, back)


def test_duplicate_time_stamps_are_dropped_with_their_line():
    from windval.io.common import sort_and_dedupe_time
    from windval.io.report import ReadReport

    t = np.array(["2020-01-01T00:00:01", "2020-01-01T00:00:00", "2020-01-01T00:00:01"], "M8[ns]")
    ds = xr.Dataset(
        {"source_line": ("time", [3, 5, 9]), "x": ("time", [1.0, 2.0, 3.0])},
        coords={"time": contract.time_coord(t)},
    )
    report = ReadReport("f", "test")
    out = sort_and_dedupe_time(ds, report)
    np.testing.assert_array_equal(out["x"].values, [2.0, 1.0])
    assert report.dropped["duplicate time stamp (first record kept)"] == 1
    assert report.first_line["duplicate time stamp (first record kept)"] == 9
