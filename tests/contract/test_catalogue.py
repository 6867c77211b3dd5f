"""The CF catalogue, the DSG layouts and the NetCDF encoding, checked on every sample.

Oracles: the catalogue YAML files as written (not the code that reads them),
compliance-checker (cf:1.8), cf_xarray, plain ``xr.open_dataset``, MetPy and pint.
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import windval
from tests.conftest import SAMPLES, cf_high_priority_failures
from windval import contract
from windval.contract.catalogue import CATALOGUE_DIR
from windval.io.netcdf import to_netcdf

#: Every sample windval reads, with the options its file needs (time zone, start time).
SAMPLE_FILES = {
    "asc_sodar/valcex_mcrae_20120101_first24records.sdr": {},
    "asc_sodar/valcex_primet_test_reduced.sdr": {},
    "asc_sodar/asc_minisodar_realtime_WHPS_20140302_0015-0030.txt": {"utc_offset": -5},
    "remtech_sodar/niwe_20231207.dat": {"utc_offset": 5.5},
    "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt": {},
    "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin": {},
    "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin": {},
    "uas/ardupilot_bin/plane-3.8.2dev_pixracer_truncated64k_2017-10-29.BIN": {},
    "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-17.tlog": {},
    "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-25.tlog": {},
    "uas/mavlink_tlog/quadplane-3.10dev_sitl_vtol_2018-08-08.tlog": {},
    "uas/px4_ulog/px4_cubeorange_vtol_sample_log_small.ulg": {},
    "uas/px4_ulog/px4_auavx21_quad_sample.ulg": {"start_time": "2021-04-21T06:30:58Z"},
    "uas/crowe2020_solo_sonic/data_032620-concat-solo.csv": {},
    "uas/crowe2020_solo_sonic/drone_and_sonic_data_060320-concat-mav.csv": {"utc_offset": 0},
}
#: The reduced set CI runs for the compliance sweep (one file of each layout and reader kind).
QUICK = {
    "asc_sodar/valcex_primet_test_reduced.sdr",
    "asc_sodar/asc_minisodar_realtime_WHPS_20140302_0015-0030.txt",
    "remtech_sodar/niwe_20231207.dat",
    "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt",
    "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin",
    "uas/crowe2020_solo_sonic/data_032620-concat-solo.csv",
}


def _params(names):
    return [
        pytest.param(n, marks=() if n in QUICK else pytest.mark.slow, id=Path(n).name)
        for n in names
    ]


def _datasets(name: str) -> list[tuple[str, xr.Dataset]]:
    ds = windval.open_dataset(SAMPLES / name, **SAMPLE_FILES[name])
    out = [("data", ds)]
    if ds.attrs["featureType"] == "trajectory" and "velocity_north" in ds:
        # e.g. no sample with attitude, rates and velocity: nothing to estimate
        with contextlib.suppress(windval.errors.WindvalError):
            out.append(("estimate", windval.estimate_wind(ds, method="all")))
    return out


def _yaml_entries() -> dict[str, dict]:
    out: dict[str, dict] = {}
    for path in sorted(CATALOGUE_DIR.glob("*.yaml")):
        out.update(yaml.safe_load(path.read_text()))
    return out


@pytest.mark.parametrize("name", _params(SAMPLE_FILES))
def test_every_variable_has_catalogue_attributes(samples, name):
    for _, ds in _datasets(name):
        for var_name, var in ds.variables.items():
            assert contract.in_catalogue(str(var_name)), f"{var_name} not in the catalogue"
            entry = contract.catalogue_entry(str(var_name), **_fields_of(var))
            for key in ("units", "standard_name", "cf_role"):
                assert var.attrs.get(key) == entry.get(key), (var_name, key)
            if var_name != "time_bounds":
                assert "long_name" in var.attrs, var_name


def _fields_of(var: xr.Variable) -> dict[str, str]:
    """Dummy values for every placeholder (units and standard names are never templated)."""
    return {k: "x" for k in ("tag", "labels", "column", "what", "label", "stream")}


@pytest.mark.parametrize("name", _params(SAMPLE_FILES))
def test_every_file_written_is_cf_clean_in_its_feature_type(samples, name, tmp_path):
    for kind, ds in _datasets(name):
        path = to_netcdf(ds, tmp_path / f"{kind}.nc")
        assert cf_high_priority_failures(path, tmp_path) == [], (name, kind)
        back = xr.open_dataset(path)
        assert back.attrs["featureType"] == ds.attrs["featureType"]
        role = "trajectory_id" if ds.attrs["featureType"] == "trajectory" else "timeseries_id"
        ids = [v for v in back.variables.values() if v.attrs.get("cf_role") == role]
        assert len(ids) == 1
        assert {"latitude", "longitude"} <= set(back.coords)


def test_no_inline_units_or_standard_names_in_the_package():
    root = Path(windval.__file__).parent
    inline = re.compile(
        r"""["'](units|standard_name|long_name)["']\s*:|\b(standard_name|long_name)="""
    )
    allowed = {"contract", "config/units.py", "io/netcdf.py"}
    hits = []
    for path in root.rglob("*.py"):
        rel = path.relative_to(root).as_posix()
        if any(rel.startswith(a) for a in allowed):
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if inline.search(line):
                hits.append(f"{rel}:{i}: {line.strip()}")
    assert hits == []


def test_templates_fields_families_and_like():
    raw = _yaml_entries()
    # fields: filled from keywords; other keywords are attributes
    attrs = contract.cf_attrs("sigma_w", tag="SDW", comment="c")
    assert attrs == {
        "units": "m s-1",
        "long_name": raw["sigma_w"]["long_name"].format(tag="SDW"),
        "comment": "c",
    }
    with pytest.raises(KeyError, match="field"):
        contract.cf_attrs("sigma_w")
    # families: the name fills the key's placeholder; {AXIS} is the same in capitals
    assert contract.cf_attrs("n_accepted_v")["long_name"] == "number of accepted samples of V (NV)"
    # like: a variant starts from its base, without the standard name
    raw_speed = contract.cf_attrs("wind_speed_raw")
    assert raw_speed["units"] == raw["wind_speed"]["units"]
    assert "standard_name" not in raw_speed
    assert raw_speed["long_name"] == "raw (unfiltered) " + raw["wind_speed"]["long_name"]
    # qc_ comes first, whatever the variable's own family
    assert contract.cf_attrs("qc_wind_speed_steady")["standard_name"] == "quality_flag"
    with pytest.raises(KeyError, match="not in the CF catalogue"):
        contract.cf_attrs("no_such_variable")


def test_cf_xarray_finds_the_primary_variable(samples):
    pytest.importorskip("cf_xarray")
    sdr = windval.open_dataset(SAMPLES / "asc_sodar/valcex_mcrae_20120101_first24records.sdr")
    assert "wind_speed_raw" in sdr
    assert sdr.cf["wind_speed"].name == "wind_speed"
    assert contract.by_standard_name(sdr, "wind_speed").name == "wind_speed"
    assert sdr.cf["timeseries_id"].name == "station"
    state = windval.open_dataset(
        SAMPLES / "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"
    )
    est = windval.estimate_wind(state, method="all")
    assert {"wind_speed_steady", "wind_speed"} <= set(est)
    assert est.cf["wind_speed"].name == "wind_speed"
    assert est.cf["trajectory_id"].name == "trajectory"
    assert est.cf["latitude"].name == "latitude" and est["latitude"].dims == ("time",)
    np.testing.assert_array_equal(est["height"].values, state["height"].values)


def test_plain_xarray_decodes_time_exactly(samples, tmp_path):
    ds = windval.open_dataset(SAMPLES / "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt")
    assert ds.sizes["time"] == 4413
    path = to_netcdf(ds, tmp_path / "gill.nc")
    with xr.open_dataset(path) as plain:
        np.testing.assert_array_equal(plain["time"].values, ds["time"].values)
    np.testing.assert_array_equal(windval.open_dataset(path)["time"].values, ds["time"].values)


def test_compression_is_default_and_can_be_turned_off(samples, tmp_path):
    import netCDF4

    ds = windval.open_dataset(SAMPLES / "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt")
    small = to_netcdf(ds, tmp_path / "z.nc")
    big = to_netcdf(ds, tmp_path / "raw.nc", compress=False)
    assert small.stat().st_size < 0.7 * big.stat().st_size
    with netCDF4.Dataset(small) as nc:
        assert nc["eastward_wind"].filters()["zlib"] and nc["time"].filters()["zlib"]
    with netCDF4.Dataset(big) as nc:
        assert not nc["eastward_wind"].filters()["zlib"]
    xr.testing.assert_identical(windval.open_dataset(small), windval.open_dataset(big))


def test_backend_keywords_and_open_mfdataset(samples):
    logs = sorted((SAMPLES / "uas/mavlink_tlog").glob("copter-3.5.7_*.tlog"))
    one = xr.open_dataset(
        logs[0], engine="windval", rate_hz=5, decode_times=False, mask_and_scale=False
    )
    assert one["time"].dtype == np.float64 and "since" in one["time"].attrs["units"]
    with xr.set_options(use_new_combine_kwarg_defaults=True):
        both = xr.open_mfdataset(logs, engine="windval", rate_hz=5)
    parts = [windval.open_dataset(p, rate_hz=5) for p in logs]
    assert both.sizes["time"] == sum(p.sizes["time"] for p in parts)
    assert both["segment_kind"].dims == ("time",)
    assert both.attrs["windval_read_report_of"] == logs[0].name
    assert windval.backend.WindvalBackendEntrypoint.url == ""


def test_wind_speed_direction_matches_metpy():
    mpcalc = pytest.importorskip("metpy.calc")
    from metpy.units import units

    rng = np.random.default_rng(1)
    u, v = rng.normal(0, 5, 200), rng.normal(0, 5, 200)
    speed, direction = contract.wind_speed_direction(v, u)
    np.testing.assert_allclose(speed, mpcalc.wind_speed(u * units("m/s"), v * units("m/s")).m)
    np.testing.assert_allclose(
        direction, mpcalc.wind_direction(u * units("m/s"), v * units("m/s")).m, atol=1e-9
    )


def test_estimator_checks_units_where_data_enter(samples):
    state = windval.open_dataset(
        SAMPLES / "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"
    )
    from windval.uas.wind import state_arrays

    ref = state_arrays(state)
    knots = state.copy()
    knots["velocity_north"] = state["velocity_north"] / 0.514444
    knots["velocity_north"].attrs = dict(state["velocity_north"].attrs, units="knot")
    np.testing.assert_allclose(state_arrays(knots)["vn"], ref["vn"], rtol=1e-6)
    bad = state.copy()
    bad["velocity_north"].attrs = dict(state["velocity_north"].attrs, units="degree")
    with pytest.raises(windval.errors.DataError, match=r"'velocity_north'.* has units 'degree'"):
        windval.estimate_wind(bad)


def test_text_attributes_of_every_catalogue_entry_are_strings():
    """``units: 1`` in YAML is an integer; written as such it is not a UDUNITS string."""
    from windval.contract import catalogue

    entries = [*catalogue._EXACT.items(), *((f.key, f.attrs) for f in catalogue._FAMILIES)]
    for name, attrs in entries:
        for key in ("units", "standard_name", "long_name"):
            if attrs.get(key) is not None:
                assert isinstance(attrs[key], str), (name, key, attrs[key])
