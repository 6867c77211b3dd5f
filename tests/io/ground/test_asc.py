"""Tests of the ASC SoDAR readers (tagged-record ``.sdr`` and MiniSoDAR real-time).

The samples are real instrument files in ``../shared/samples/asc_sodar`` (see
SOURCES.md there); they are read in place, never copied into the repository.
Hand-checked values below were read off the files with a text editor.
"""

from __future__ import annotations

import datetime as dt
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import windval
from tests.conftest import SAMPLES
from windval import contract
from windval.config.instruments import InstrumentDescriptor, load_descriptor
from windval.errors import ConfigError, DataError, WindvalError
from windval.io.combine import CONCAT_OPTIONS
from windval.io.ground.asc_minisodar import read_asc_minisodar, sniff_asc_minisodar
from windval.io.ground.asc_sdr import read_asc_sdr, sniff_asc_sdr
from windval.io.netcdf import to_netcdf
from windval.io.registry import sniff_format
from windval.io.writers.asc_sdr import write_asc_sdr

ASC = SAMPLES / "asc_sodar"
MCRAE = ASC / "valcex_mcrae_20120101_first24records.sdr"
PRIMET = ASC / "valcex_primet_test_reduced.sdr"
MINI = ASC / "asc_minisodar_realtime_WHPS_20140302_0015-0030.txt"
LINES_PER_RECORD = 136  # SDR + H + 96 spectra + 38 other rows in the McRae file

needs_samples = pytest.mark.skipif(
    not MCRAE.is_file() or not PRIMET.is_file() or not MINI.is_file(),
    reason=f"real ASC sample files not found in {ASC} (../shared/samples/asc_sodar)",
)


def utc(text: str) -> np.datetime64:
    return np.datetime64(text, "ns")


@pytest.fixture(scope="module")
def mcrae() -> xr.Dataset:
    return read_asc_sdr(MCRAE)


@pytest.fixture(scope="module")
def primet() -> xr.Dataset:
    return read_asc_sdr(PRIMET)


@pytest.fixture(scope="module")
def mini() -> xr.Dataset:
    return read_asc_minisodar(MINI, utc_offset=-5)


def mcrae_lines() -> list[str]:
    return MCRAE.read_text(encoding="latin-1").splitlines(keepends=True)


# --------------------------------------------------------------------------------------
# .sdr: hand-checked values
# --------------------------------------------------------------------------------------


@needs_samples
def test_mcrae_first_record_and_heights(mcrae):
    assert mcrae.sizes["time"] == 24
    # SDR 120101000000 UTC-08 -> 2012-01-01 08:00 UTC
    assert mcrae["time"].values[0] == utc("2012-01-01T08:00")
    assert mcrae["time"].values[-1] == utc("2012-01-01T09:55")
    np.testing.assert_array_equal(mcrae["height"].values, np.arange(15.0, 396.0, 10.0))
    first = mcrae.isel(time=0).sel(height=15.0)
    assert float(first["wind_speed"]) == pytest.approx(1.2)
    assert float(first["wind_from_direction"]) == 227.0
    assert float(first["eastward_wind"]) == pytest.approx(0.90)
    assert float(first["northward_wind"]) == pytest.approx(0.85)
    assert float(first["upward_air_velocity"]) == pytest.approx(0.17)
    assert float(first["wind_speed_raw"]) == pytest.approx(4.0)
    assert float(first["wind_from_direction_raw"]) == 308.0
    assert mcrae.attrs["windval_records_read"] == 24
    assert mcrae.attrs["windval_records_dropped"] == 0


@needs_samples
def test_interior_blank_gate_stays_nan_at_its_height(mcrae):
    # Line 935 (record 00:30 PST = 08:30 UTC): "VCW ... 0.35  0.33        0.16 ..."
    rec = mcrae.sel(time=utc("2012-01-01T08:30"))
    w = rec["upward_air_velocity"]
    assert float(w.sel(height=135.0)) == pytest.approx(0.35)
    assert float(w.sel(height=145.0)) == pytest.approx(0.33)
    assert np.isnan(float(w.sel(height=155.0)))
    assert float(w.sel(height=165.0)) == pytest.approx(0.16)
    assert float(w.sel(height=175.0)) == pytest.approx(0.38)
    # The raw value exists there, so the instrument rejected it.
    assert np.isfinite(float(rec["upward_air_velocity_raw"].sel(height=155.0)))
    assert bool(
        contract.qc_mask(mcrae, "upward_air_velocity", ["rejected_by_instrument"]).sel(
            time=utc("2012-01-01T08:30"), height=155.0
        )
    )
    # Line 2423 (01:25 PST): "VC1 ... -0.22        0.11": beam 1 blank at 135 m.
    vc1 = mcrae["radial_velocity_of_scatterers_away_from_instrument"].sel(
        time=utc("2012-01-01T09:25"), beam=1
    )
    assert float(vc1.sel(height=125.0)) == pytest.approx(0.22)  # file -0.22, sign flipped
    assert np.isnan(float(vc1.sel(height=135.0)))
    assert float(vc1.sel(height=145.0)) == pytest.approx(-0.11)  # file 0.11


@needs_samples
def test_cleaned_speed_and_direction_match_components(mcrae):
    u = mcrae["eastward_wind"].values
    v = mcrae["northward_wind"].values
    speed = mcrae["wind_speed"].values
    direction = mcrae["wind_from_direction"].values
    valid = np.isfinite(speed)
    assert valid.sum() > 200
    # Blanks coincide across the cleaned horizontal rows.
    np.testing.assert_array_equal(valid, np.isfinite(u))
    np.testing.assert_array_equal(valid, np.isfinite(direction))
    hyp = np.hypot(u, v)[valid]
    # VCL has 0.1 m/s resolution, components 0.01 m/s.
    assert np.max(np.abs(hyp - speed[valid])) <= 0.05 + 0.0075
    calc = np.degrees(np.arctan2(-u, -v))[valid] % 360.0
    diff = np.abs((calc - direction[valid] + 180.0) % 360.0 - 180.0)
    # DCL rounds to 1 degree; the components' rounding (<= 0.0071 m/s) moves the angle too.
    tolerance = 0.5 + np.degrees(0.0075 / hyp) + 1e-9
    assert np.all(diff <= tolerance), diff[diff > tolerance]


@needs_samples
def test_radial_velocity_sign_and_beam_geometry(mcrae):
    radial_raw = mcrae["radial_velocity_of_scatterers_away_from_instrument_raw"]
    # VVW = -VR3 in the file; stored radials are positive away, so w_raw = radial(beam 3).
    np.testing.assert_array_equal(
        mcrae["upward_air_velocity_raw"].values, radial_raw.sel(beam=3).values
    )
    assert "sign flipped" in radial_raw.attrs["comment"]
    np.testing.assert_array_equal(mcrae["beam_azimuth"].values, [80.0, 170.0, 0.0])
    # The cleaned u, v follow from the cleaned radials and the header's AZI/ZEN.
    radial = mcrae["radial_velocity_of_scatterers_away_from_instrument"]
    zen = np.deg2rad(mcrae["beam_zenith"].values)  # (beam, time)
    az = np.deg2rad(mcrae["beam_azimuth"].values)
    w = radial.sel(beam=3).values
    h1 = (radial.sel(beam=1).values - w * np.cos(zen[0])[:, None]) / np.sin(zen[0])[:, None]
    h2 = (radial.sel(beam=2).values - w * np.cos(zen[1])[:, None]) / np.sin(zen[1])[:, None]
    det = np.sin(az[0]) * np.cos(az[1]) - np.cos(az[0]) * np.sin(az[1])
    u = (h1 * np.cos(az[1]) - h2 * np.cos(az[0])) / det
    v = (np.sin(az[0]) * h2 - np.sin(az[1]) * h1) / det
    valid = np.isfinite(mcrae["eastward_wind"].values)
    # Radials are rounded to 0.005 m/s; dividing by sin(15.5 deg) amplifies that to
    # about 0.04 m/s per beam, so allow 0.06 m/s (the median error is far smaller).
    for calc, name in ((u, "eastward_wind"), (v, "northward_wind")):
        err = np.abs(calc - mcrae[name].values)[valid]
        assert np.max(err) < 0.06 and np.median(err) < 0.015, name


@needs_samples
def test_no_accepted_value_has_snr_below_scl(mcrae):
    assert np.all(mcrae["snr_threshold"].values == -10.0)
    snr = mcrae["signal_to_noise_ratio"]
    radial = mcrae["radial_velocity_of_scatterers_away_from_instrument"]
    accepted = radial.notnull()
    assert int(accepted.sum()) > 800
    assert float(snr.where(accepted).min()) >= -10.0
    for name in ("eastward_wind", "wind_speed", "upward_air_velocity"):
        low = contract.qc_mask(mcrae, name, ["snr_below_threshold"])
        assert not bool((low & mcrae[name].notnull()).any()), name
        assert bool(low.any()), f"{name}: the test never fires"
    low = contract.qc_mask(mcrae, "radial_velocity_of_scatterers_away_from_instrument")
    assert not bool(
        (
            contract.qc_mask(
                mcrae, "radial_velocity_of_scatterers_away_from_instrument", ["snr_below_threshold"]
            )
            & accepted
        ).any()
    )
    assert bool(low.any())
    # rejected_by_instrument is exactly "cleaned blank, raw present".
    rejected = contract.qc_mask(mcrae, "wind_speed", ["rejected_by_instrument"])
    expected = mcrae["wind_speed"].isnull() & mcrae["wind_speed_raw"].notnull()
    np.testing.assert_array_equal(rejected.values, expected.values)
    qc = mcrae["qc_wind_speed"]
    assert qc.attrs["flag_meanings"].split() == ["rejected_by_instrument", "snr_below_threshold"]
    assert mcrae["wind_speed"].attrs["ancillary_variables"] == "qc_wind_speed"


@needs_samples
def test_snr_threshold_from_the_descriptor(tmp_path):
    base = load_descriptor("asc-4000i-lr-sodar")
    desc = base.model_copy(update={"qc": {"snr_min_db": 10.0}})
    ds = read_asc_sdr(MCRAE, descriptor=desc)
    low = contract.qc_mask(ds, "wind_speed", ["snr_below_threshold"])
    assert bool((low & ds["wind_speed"].notnull()).any())
    assert "qc.snr_min_db (10 dB)" in ds["qc_wind_speed"].attrs["flag_descriptions"]
    bad = base.model_copy(update={"qc": {"snr_min_db": "high"}})
    with pytest.raises(ConfigError):
        read_asc_sdr(MCRAE, descriptor=bad)


@needs_samples
def test_error_codes_keep_their_digits(mcrae):
    text = mcrae["error_code_text"].isel(time=0)
    code = mcrae["error_code"].isel(time=0)
    # ER1 04000 04000 04000 04000 04000     0 ... 04020   020   024 04024
    assert text.sel(beam=1, height=15.0).item() == "04000"
    assert int(code.sel(beam=1, height=15.0)) == 4000
    assert text.sel(beam=1, height=65.0).item() == "0"
    assert text.sel(beam=1, height=195.0).item() == "020"
    assert int(code.sel(beam=1, height=195.0)) == 20
    assert text.sel(beam=2, height=35.0).item() == "02"
    assert mcrae["error_code"].dtype == np.int32


@needs_samples
def test_header_settings_and_beams(mcrae):
    assert np.all(mcrae["averaging_period"].values == 300.0)
    assert np.all(mcrae["gate_spacing"].values == 10.0)
    assert mcrae["wind_speed"].attrs["cell_methods"] == "time: mean (interval: 300 s)"
    np.testing.assert_array_equal(mcrae["transmit_frequency"].isel(time=0).values, [2200, 2853])
    assert mcrae["transmit_frequency"].attrs["standard_name"] == "sound_frequency"
    # ZEN changes between records (15.51 / 15.52): a coordinate on (beam, time).
    zen = mcrae["beam_zenith"]
    assert zen.dims == ("beam", "time")
    assert set(np.unique(zen.sel(beam=1).values)) == {15.51, 15.52}
    assert np.all(zen.sel(beam=3).values == 0.0)
    assert "SVS 3.1.3.1" in mcrae.attrs["source"]
    assert mcrae.attrs["featureType"] == "timeSeriesProfile"
    assert "UTC-08" in mcrae.attrs["history"]
    assert "start or the end" in mcrae["time"].attrs["comment"]


@needs_samples
def test_report_notes_what_is_not_read(mcrae):
    notes = mcrae.attrs["windval_notes"]
    assert "Doppler spectra rows (F01..FV3) not read: 2304 rows" in notes  # 24 x 96
    assert "445, 455 m" in notes  # the H row's noise gates
    assert "DC x24" in notes


@needs_samples
def test_primet_reduced_file_has_only_speed_and_direction(primet):
    assert primet.sizes["time"] == 5
    assert primet["time"].values[0] == utc("2012-01-01T08:00")
    np.testing.assert_array_equal(primet["height"].values, np.arange(15.0, 396.0, 10.0))
    winds = {n for n in primet.data_vars if "wind" in n or "velocity" in n}
    assert winds == {"wind_speed", "wind_from_direction"}
    assert "beam" not in primet.dims
    assert float(primet["wind_speed"].isel(time=0, height=0)) == pytest.approx(0.2)
    assert float(primet["wind_from_direction"].isel(time=0, height=0)) == 276.0
    assert "455, 465 m" in primet.attrs["windval_notes"]
    assert contract.validate(primet) == []


@needs_samples
def test_utc_offset_option_overrides_the_token_and_is_recorded():
    ds = read_asc_sdr(MCRAE, utc_offset=-7)
    assert ds["time"].values[0] == utc("2012-01-01T07:00")
    assert "overriding the file's zone token(s) UTC-08" in ds.attrs["history"]
    with pytest.raises(ConfigError):
        read_asc_sdr(MCRAE, utc_offset="soon")
    with pytest.raises(ConfigError, match="unknown option"):
        read_asc_sdr(MCRAE, utc=-8)


@needs_samples
def test_include_raw_false_drops_raw_variables_but_keeps_qc():
    ds = read_asc_sdr(MCRAE, include_raw=False)
    assert not [n for n in ds.data_vars if n.endswith("_raw")]
    assert "rejected_by_instrument" in ds["qc_wind_speed"].attrs["flag_meanings"]
    with pytest.raises(ConfigError):
        read_asc_sdr(MCRAE, include_raw="no")


@needs_samples
def test_missing_zone_token_needs_an_offset(tmp_path):
    text = MCRAE.read_text(encoding="latin-1").replace(" UTC-08", "")
    path = tmp_path / "nozone.sdr"
    path.write_text(text, encoding="latin-1")
    with pytest.raises(DataError, match="time zone"):
        read_asc_sdr(path)
    ds = read_asc_sdr(path, utc_offset=-8)
    assert ds["time"].values[0] == utc("2012-01-01T08:00")


# --------------------------------------------------------------------------------------
# .sdr: damaged files
# --------------------------------------------------------------------------------------


@needs_samples
def test_truncated_mid_record_keeps_the_other_records(tmp_path):
    lines = mcrae_lines()
    text = "".join(lines)
    cut = len("".join(lines[: 23 * LINES_PER_RECORD + 121])) + 50  # inside the last VCL row
    path = tmp_path / "truncated.sdr"
    path.write_text(text[:cut], encoding="latin-1")
    ds = read_asc_sdr(path)
    assert ds.sizes["time"] == 24
    assert ds.attrs["windval_records_dropped"] == 1
    assert "row with a wrong width" in ds.attrs["windval_drop_reasons"]
    assert f"line {23 * LINES_PER_RECORD + 122}" in ds.attrs["windval_drop_reasons"]
    last = ds.isel(time=-1)
    assert last["wind_speed"].isnull().all()  # the cut row and everything after it
    assert last["eastward_wind"].notnull().any()  # rows before the cut are kept
    assert bool(contract.qc_mask(ds, "wind_speed", ["row_missing"]).isel(time=-1).all())
    ref = read_asc_sdr(MCRAE)
    xr.testing.assert_equal(
        ds["wind_speed"].isel(time=slice(0, 23)), ref["wind_speed"].isel(time=slice(0, 23))
    )
    # Cut inside the spectra: that record has no data rows and is dropped, and counted.
    cut = len("".join(lines[: 23 * LINES_PER_RECORD + 40])) + 77
    path.write_text(text[:cut], encoding="latin-1")
    ds = read_asc_sdr(path)
    assert ds.sizes["time"] == 23
    assert "record without data rows" in ds.attrs["windval_drop_reasons"]


@needs_samples
def test_garbage_lines_are_dropped_and_counted(tmp_path):
    lines = mcrae_lines()
    lines.insert(2000, "VCL  1.2 x\n")  # a damaged VCL row before record 15's real one
    lines.insert(500, "#### garbage \x00\xff line\n")
    lines.insert(10, "random text\n")
    path = tmp_path / "garbage.sdr"
    path.write_text("".join(lines), encoding="latin-1")
    ds = read_asc_sdr(path)
    ref = read_asc_sdr(MCRAE)
    assert ds.sizes["time"] == 24
    assert ds.attrs["windval_records_dropped"] == 3
    assert "unrecognised line (first at line 11): 2" in ds.attrs["windval_drop_reasons"]
    # The real VCL row of that record is still read (the damaged one is skipped).
    xr.testing.assert_equal(ds["wind_speed"], ref["wind_speed"])


@needs_samples
def test_row_with_a_wrong_width_is_dropped_alone(tmp_path):
    lines = mcrae_lines()
    i = 4 * LINES_PER_RECORD + 121
    assert lines[i].startswith("VCL")
    lines[i] = lines[i][:20] + lines[i][21:]  # one character lost: all later fields shift
    path = tmp_path / "width.sdr"
    path.write_text("".join(lines), encoding="latin-1")
    ds = read_asc_sdr(path)
    ref = read_asc_sdr(MCRAE)
    assert ds.sizes["time"] == 24
    assert ds.attrs["windval_drop_reasons"].startswith(
        f"row with a wrong width (not the gates of the H row) (first at line {i + 1}): 1"
    )
    assert ds["wind_speed"].isel(time=4).isnull().all()
    xr.testing.assert_equal(ds["wind_from_direction"], ref["wind_from_direction"])
    missing = contract.qc_mask(ds, "wind_speed", ["row_missing"])
    assert bool(missing.isel(time=4).all()) and not bool(missing.isel(time=5).any())
    # Not claimed as the instrument's rejection.
    rejected = contract.qc_mask(ds, "wind_speed", ["rejected_by_instrument"])
    assert not bool(rejected.isel(time=4).any())


@needs_samples
def test_record_without_h_row_is_dropped(tmp_path):
    lines = mcrae_lines()
    del lines[5 * LINES_PER_RECORD + 1]
    path = tmp_path / "noh.sdr"
    path.write_text("".join(lines), encoding="latin-1")
    ds = read_asc_sdr(path)
    assert ds.sizes["time"] == 23
    assert ds.attrs["windval_drop_reasons"] == (
        f"record without an H (heights) row (first at line {5 * LINES_PER_RECORD + 1}): 1"
    )


@needs_samples
def test_crlf_and_stripped_trailing_blanks_read_the_same(tmp_path, mcrae):
    lines = mcrae_lines()
    crlf = tmp_path / "crlf.sdr"
    crlf.write_bytes("".join(x.rstrip("\n") + "\r\n" for x in lines).encode("latin-1"))
    stripped = tmp_path / "stripped.sdr"
    stripped.write_text("".join(x.rstrip() + "\n" for x in lines), encoding="latin-1")
    for path in (crlf, stripped):
        ds = read_asc_sdr(path)
        for name in ("wind_speed", "eastward_wind", "signal_to_noise_ratio", "error_code"):
            xr.testing.assert_equal(ds[name], mcrae[name])


@needs_samples
def test_records_out_of_order_and_repeated_are_sorted_and_deduplicated(tmp_path, mcrae):
    lines = mcrae_lines()
    records = [lines[i * LINES_PER_RECORD : (i + 1) * LINES_PER_RECORD] for i in range(24)]
    shuffled = records[5:] + records[:5] + [records[3]]
    path = tmp_path / "shuffled.sdr"
    path.write_text("".join(line for rec in shuffled for line in rec), encoding="latin-1")
    ds = read_asc_sdr(path)
    assert ds.sizes["time"] == 24
    assert "duplicate time stamp" in ds.attrs["windval_drop_reasons"]
    xr.testing.assert_equal(ds["wind_speed"], mcrae["wind_speed"])


@needs_samples
def test_nothing_usable_is_a_data_error(tmp_path):
    path = tmp_path / "empty.sdr"
    path.write_text("no records here\n")
    with pytest.raises(DataError, match=r"no valid ASC \.sdr records"):
        read_asc_sdr(path)
    path.write_text(MCRAE.read_text(encoding="latin-1").splitlines()[0] + "\n")
    with pytest.raises(DataError, match="record without an H"):
        read_asc_sdr(path)


# --------------------------------------------------------------------------------------
# MiniSoDAR real-time record
# --------------------------------------------------------------------------------------


@needs_samples
def test_minisodar_heights_time_and_fills(mini):
    np.testing.assert_array_equal(mini["height"].values, np.arange(30.0, 201.0, 10.0))
    assert mini.sizes["time"] == 1
    # 03/02/2014 00:15:00 TO 00:30:00 local, UTC-05 -> time = end = 05:30 UTC
    assert mini["time"].values[0] == utc("2014-03-02T05:30")
    np.testing.assert_array_equal(
        mini["time_bounds"].values[0], [utc("2014-03-02T05:15"), utc("2014-03-02T05:30")]
    )
    assert mini["time"].attrs["bounds"] == "time_bounds"
    assert mini["wind_speed"].attrs["cell_methods"] == "time: mean (interval: 900 s)"
    top = mini.isel(time=0).sel(height=200.0)
    assert np.isnan(float(top["wind_speed"])) and np.isnan(float(top["wind_from_direction"]))
    assert float(top["intensity_w"]) == 38.0  # not a fill
    assert np.isnan(float(mini["wind_speed"].isel(time=0).sel(height=60.0)))
    assert float(mini["upward_air_velocity"].isel(time=0).sel(height=60.0)) == pytest.approx(-0.26)


@needs_samples
def test_minisodar_directions_and_rotated_components(mini):
    rec = mini.isel(time=0)
    heights = [30.0, 40.0, 50.0]
    np.testing.assert_array_equal(rec["wind_from_direction"].sel(height=heights), [157, 83, 118])
    np.testing.assert_allclose(rec["wind_speed"].sel(height=heights), [0.96, 0.76, 2.01])
    east = rec["eastward_wind"].sel(height=heights).values
    north = rec["northward_wind"].sel(height=heights).values
    direction = np.degrees(np.arctan2(-east, -north)) % 360.0
    diff = (direction - [157, 83, 118] + 180.0) % 360.0 - 180.0
    assert np.all(np.abs(diff) < 0.6), direction
    np.testing.assert_allclose(np.hypot(east, north), [0.96, 0.76, 2.01], atol=0.01)
    # 50 m: U = -0.86, V = -1.81 in the antenna frame, ARA = 93 degrees.
    a = np.deg2rad(93.0)
    assert east[2] == pytest.approx(-0.86 * np.cos(a) - 1.81 * np.sin(a))
    assert north[2] == pytest.approx(-1.81 * np.cos(a) + 0.86 * np.sin(a))
    assert float(rec["u_antenna"].sel(height=50.0)) == pytest.approx(-0.86)
    assert float(rec["antenna_rotation_angle"]) == 93.0


@needs_samples
def test_minisodar_record_values(mini):
    rec = mini.isel(time=0)
    assert float(rec["noise_u"]) == 33.0
    assert float(rec["noise_v"]) == 36.0
    assert float(rec["noise_w"]) == 35.0
    assert float(rec["enclosure_temperature"]) == pytest.approx(8.6)
    assert float(rec["battery_voltage"]) == pytest.approx(13.93)
    assert rec["antenna_status"].item() == "FAULT"
    assert rec["ac_status"].item() == "N/A"
    assert float(rec["snr_w"].sel(height=30.0)) == 7.0
    assert float(rec["n_accepted_u"].sel(height=30.0)) == 168.0
    assert float(rec["wind_speed_of_gust"].sel(height=30.0)) == pytest.approx(3.11)
    assert float(rec["wind_gust_from_direction"].sel(height=30.0)) == 166.0
    np.testing.assert_array_equal(rec["beam_zenith"].values, [16.0, 16.0])
    assert mini.attrs["station"] == "WHPS"
    assert "VR1.48a" in mini.attrs["source"]


@needs_samples
def test_minisodar_missing_offset_is_a_data_error():
    with pytest.raises(DataError, match="time zone"):
        read_asc_minisodar(MINI)
    with pytest.raises(DataError, match="time zone"):
        windval.open_dataset(MINI)  # default descriptor asc-minisodar: utc_offset_h null
    ds = windval.open_dataset(MINI, utc_offset="UTC-05")
    assert ds["time"].values[0] == utc("2014-03-02T05:30")


@needs_samples
def test_minisodar_offset_and_fills_from_the_descriptor():
    base = load_descriptor("asc-minisodar")
    desc = base.model_copy(update={"reader": {"utc_offset_h": -5, "fill_values": [9999]}})
    ds = read_asc_minisodar(MINI, descriptor=desc)
    assert ds["time"].values[0] == utc("2014-03-02T05:30")
    # 99.99 is no longer a fill: the speed at 200 m stays as written.
    assert float(ds["wind_speed"].isel(time=0).sel(height=200.0)) == pytest.approx(99.99)
    bad = base.model_copy(update={"reader": {"utc_offset_h": -5, "fills": [1]}})
    with pytest.raises(ConfigError, match="unknown reader option"):
        read_asc_minisodar(MINI, descriptor=bad)


@needs_samples
def test_minisodar_several_records_back_to_back(tmp_path):
    text = MINI.read_text(encoding="latin-1")
    second = text.replace("00:15:00 TO 03/02/2014 00:30:00", "00:30:00 TO 03/02/2014 00:45:00")
    second = second.replace("  50   2.01  118", "  50   3.01  118")
    path = tmp_path / "two.txt"
    path.write_text(second + text + text, encoding="latin-1")  # out of order and repeated
    ds = read_asc_minisodar(path, utc_offset=-5)
    assert ds.sizes["time"] == 2
    np.testing.assert_array_equal(
        ds["time"].values, [utc("2014-03-02T05:30"), utc("2014-03-02T05:45")]
    )
    np.testing.assert_allclose(ds["wind_speed"].sel(height=50.0).values, [2.01, 3.01])
    assert "duplicate time stamp" in ds.attrs["windval_drop_reasons"]


@needs_samples
def test_minisodar_damaged_gate_row_keeps_its_height_with_nan_and_a_flag(tmp_path):
    lines = MINI.read_text(encoding="latin-1").splitlines(keepends=True)
    lines[10] = lines[10][:30] + "\n"  # a truncated gate row (140 m)
    lines.insert(6, "@@@ noise @@@\n")  # a line that is no gate row at all
    path = tmp_path / "damaged.txt"
    path.write_text("".join(lines), encoding="latin-1")
    ds = read_asc_minisodar(path, utc_offset=-5)
    whole = read_asc_minisodar(MINI, utc_offset=-5)
    # The height axis of the file is kept whole: 18 gates, 30-200 m (the sample's header).
    np.testing.assert_array_equal(ds["height"].values, np.arange(30.0, 201.0, 10.0))
    gate = ds.sel(height=140.0).isel(time=0)
    assert np.isnan(gate["wind_speed"]) and np.isnan(gate["wind_from_direction"])
    flags = ds["qc_wind_speed"].attrs["flag_meanings"].split()
    bit = int(ds["qc_wind_speed"].attrs["flag_masks"][flags.index("gate_row_unreadable")])
    assert int(gate["qc_wind_speed"]) & bit
    assert int(ds["qc_wind_speed"].sel(height=150.0).isel(time=0)) & bit == 0
    reasons = ds.attrs["windval_drop_reasons"]
    assert "gate row with an unreadable height (first at line 7): 1" in reasons
    assert "gate rows missing" not in reasons
    assert "unreadable gate row(s)" in ds.attrs["windval_notes"]
    # Every other gate as read from the undamaged file (and as printed: DIR 157, 83, 118).
    for name in ("wind_speed", "wind_from_direction", "eastward_wind", "upward_air_velocity"):
        np.testing.assert_array_equal(
            ds[name].drop_sel(height=140.0).values, whole[name].drop_sel(height=140.0).values
        )
    np.testing.assert_array_equal(
        ds["wind_from_direction"].isel(time=0).sel(height=[30.0, 40.0, 50.0]), [157, 83, 118]
    )


@needs_samples
def test_minisodar_gate_row_with_a_garbled_height_takes_the_one_between_its_neighbours(tmp_path):
    text = MINI.read_text(encoding="latin-1")
    row = next(line for line in text.splitlines() if line.startswith("  60 "))
    path = tmp_path / "height.txt"
    path.write_text(text.replace(row, "  6X" + row[4:], 1), encoding="latin-1")
    ds = read_asc_minisodar(path, utc_offset=-5)
    assert ds.sizes["height"] == 18
    assert np.isnan(ds["wind_speed"].sel(height=60.0).isel(time=0))
    assert ds.attrs["windval_records_flagged"] == 1


# --------------------------------------------------------------------------------------
# All samples: sniffing, contract, NetCDF, CF
# --------------------------------------------------------------------------------------

CASES = [
    (MCRAE, "asc_sdr", {}),
    (PRIMET, "asc_sdr", {}),
    (MINI, "asc_minisodar", {"utc_offset": -5}),
]


@needs_samples
@pytest.mark.parametrize(("path", "fmt", "options"), CASES, ids=["mcrae", "primet", "mini"])
def test_sniffing_recognises_the_content_even_renamed(tmp_path, path, fmt, options):
    assert sniff_format(path) == fmt
    for name in ("renamed.dat", "renamed.txt", "no_extension"):
        copy = tmp_path / name
        shutil.copyfile(path, copy)
        assert sniff_format(copy) == fmt
    head = path.read_bytes()[:65536]
    other = sniff_asc_minisodar if fmt == "asc_sdr" else sniff_asc_sdr
    assert other(head, str(path)) == 0


@needs_samples
@pytest.mark.parametrize(("path", "fmt", "options"), CASES, ids=["mcrae", "primet", "mini"])
def test_contract_and_netcdf_round_trip(tmp_path, path, fmt, options):
    # compliance-checker runs on every sample's file in tests/contract/test_catalogue.py
    ds = windval.open_dataset(path, **options)
    assert ds.attrs["windval_format"] == fmt
    assert contract.validate(ds) == []
    out = to_netcdf(ds, tmp_path / "out.nc")
    with xr.open_dataset(out) as back:
        back.load()
    xr.testing.assert_identical(ds, back)


def test_descriptors_load_and_match_the_paper():
    lr = load_descriptor("asc-4000i-lr-sodar")
    assert isinstance(lr, InstrumentDescriptor)
    assert (lr.kind, lr.make, lr.model, lr.name, lr.format) == (
        "sodar",
        "ASC",
        "4000i",
        "LR-SoDAR",
        "asc_sdr",
    )
    assert lr.specifications["range_m"] == [30, 410]
    assert lr.specifications["gate_spacing_m"] == 5
    assert lr.specifications["averaging_s"] == 30
    assert lr.specifications["accuracy_wind_speed"] == "< 5 m/s above 2 m/s"
    assert lr.reader["utc_offset_h"] is None
    assert lr.qc["snr_min_db"] is None
    mini = load_descriptor("asc-minisodar")
    assert mini.format == "asc_minisodar"
    assert mini.reader["utc_offset_h"] is None
    assert mini.reader["fill_values"] == [99.99, 9999]


@needs_samples
def test_many_records_keep_their_stamps_and_values(tmp_path):
    # speed is measured in tests/benchmarks/bench_asc_sodar.py, not here
    lines = mcrae_lines()
    records = [lines[i * LINES_PER_RECORD : (i + 1) * LINES_PER_RECORD] for i in range(24)]
    start = dt.datetime(2012, 1, 1)
    out = []
    for k in range(240):
        rec = list(records[k % 24])
        stamp = (start + dt.timedelta(seconds=30 * k)).strftime("%y%m%d%H%M%S")
        rec[0] = "SDR " + stamp + rec[0][16:]
        out.extend(rec)
    path = tmp_path / "two-hours.sdr"
    path.write_text("".join(out), encoding="latin-1")
    ds = read_asc_sdr(path)
    # the stamps are local time, UTC-08
    expected = np.datetime64("2012-01-01T08:00:00", "ns") + np.arange(240) * np.timedelta64(30, "s")
    np.testing.assert_array_equal(ds["time"].values, expected)
    first = read_asc_sdr(MCRAE)
    for name in ("wind_speed", "wind_from_direction"):
        np.testing.assert_array_equal(ds[name].values[24:48], first[name].values)


# --------------------------------------------------------------------------------------
# Daily files MMDD.sdr of several years: the date is the records', two names are two files
# --------------------------------------------------------------------------------------


def _year_file(folder: Path, year: int, east: float, *, name: str = "0605.sdr") -> Path:
    """Four 30-s records of 5 June ``year`` (UTC-04) at three gates, east = ``east``."""
    n, heights = 4, np.array([30.0, 35.0, 40.0])
    times = [
        np.datetime64(f"{year}-06-05T13:00:30") + np.timedelta64(30 * i, "s") for i in range(n)
    ]
    speed = float(np.hypot(east, 0.5))
    rows = {
        "VCU": np.full((n, 3), east),
        "VCV": np.full((n, 3), 0.5),
        "VCL": np.full((n, 3), round(speed, 1)),
        "DCL": np.full((n, 3), 250.0),
    }
    folder.mkdir(parents=True, exist_ok=True)
    header = {"AVE": [30], "NOI": [1000], "STP": [5]}
    return write_asc_sdr(folder / name, times, -4, header, heights, rows)


@pytest.fixture
def two_years(tmp_path) -> list[Path]:
    """``sodar/2018/0605.sdr`` and ``sodar/2019/0605.sdr`` (east 1 and 2 m/s), written by
    windval's ASC writer; the 2019 file ends with a damaged line (a drop reason of its own)."""
    paths = [_year_file(tmp_path / "sodar" / str(y), y, e) for y, e in ((2018, 1.0), (2019, 2.0))]
    with paths[1].open("a", encoding="ascii") as f:
        f.write("damaged line\n")
    return paths


def _year_stamps(year: int) -> np.ndarray:
    # 13:00:30 local at UTC-04 is 17:00:30 UTC; every 30 s
    return np.datetime64(f"{year}-06-05T17:00:30", "ns") + np.arange(4) * np.timedelta64(30, "s")


def test_the_date_of_a_sdr_file_is_its_records_not_its_name(tmp_path):
    # a file named as another day of another year, in a folder of a third: 2018's records
    path = _year_file(tmp_path / "2020", 2018, 1.0, name="1231.sdr")
    ds = read_asc_sdr(path)
    np.testing.assert_array_equal(ds["time"].values, _year_stamps(2018))


def test_files_of_one_name_in_two_year_folders_are_both_read(two_years):
    a, b = (read_asc_sdr(p) for p in two_years)
    np.testing.assert_array_equal(a["time"].values, _year_stamps(2018))
    np.testing.assert_array_equal(b["time"].values, _year_stamps(2019))
    expected = np.concatenate([_year_stamps(2018), _year_stamps(2019)])
    east = np.repeat([1.0, 2.0], 4)  # what the writer wrote
    folder = two_years[0].parents[1]
    eager = windval.open_datasets(list(reversed(two_years)))  # any order: sorted by time
    lazy = windval.open_mfdataset(str(folder / "*" / "0605.sdr"))
    for ds in (eager, lazy):
        np.testing.assert_array_equal(ds["time"].values, expected)
        np.testing.assert_array_equal(ds["eastward_wind"].values[:, 0], east)
        # every listing of the files tells them apart by their folder
        assert ds.attrs["raw_files"] == "2018/0605.sdr; 2019/0605.sdr"
        assert ds.attrs["title"].endswith(" from 2018/0605.sdr to 2019/0605.sdr (2 files)")
        assert ds.attrs["windval_drop_reasons"].startswith("2019/0605.sdr: unrecognised line")
        assert ds.attrs["windval_records_dropped"] == 1
        assert ds.attrs["windval_records_read"] == 8
    computed = lazy.compute()
    xr.testing.assert_identical(computed.drop_attrs(deep=False), eager.drop_attrs(deep=False))
    assert lazy.attrs["windval_read_report_of"] == "2018/0605.sdr; 2019/0605.sdr"
    # xarray's own open_mfdataset on the windval engine keeps both files too
    xds = xr.open_mfdataset(
        two_years, engine="windval", combine="nested", concat_dim="time", **CONCAT_OPTIONS
    )
    np.testing.assert_array_equal(xds["time"].values, expected)
    np.testing.assert_array_equal(xds["eastward_wind"].values[:, 0], east)


@needs_samples
def test_real_files_of_one_name_in_two_year_folders(tmp_path):
    # the McRae day as 2012/0101.sdr and, its stamps moved to 2013 (nothing else changed),
    # as 2013/0101.sdr: both years read, each record's values those of its day
    lines = mcrae_lines()
    (tmp_path / "2012").mkdir()
    (tmp_path / "2013").mkdir()
    shutil.copyfile(MCRAE, tmp_path / "2012" / "0101.sdr")
    moved = ["SDR 13" + line[6:] if line.startswith("SDR 12") else line for line in lines]
    (tmp_path / "2013" / "0101.sdr").write_text("".join(moved), encoding="latin-1")
    ds = windval.open_mfdataset(str(tmp_path / "*" / "0101.sdr"))
    first = read_asc_sdr(MCRAE)
    assert ds.sizes["time"] == 48
    year = np.timedelta64(366, "D")  # 2012-01-01 to 2013-01-01: 2012 has a 29 February
    np.testing.assert_array_equal(ds["time"].values[:24], first["time"].values)
    np.testing.assert_array_equal(ds["time"].values[24:], first["time"].values + year)
    assert str(ds["time"].values[24])[:19] == "2013-01-01T08:00:00"  # 00:00 at UTC-08
    for name in ("wind_speed", "wind_from_direction"):
        np.testing.assert_array_equal(ds[name].values[:24], first[name].values)
        np.testing.assert_array_equal(ds[name].values[24:], first[name].values)
    assert ds.attrs["raw_files"] == "2012/0101.sdr; 2013/0101.sdr"


# --------------------------------------------------------------------------------------
# Robustness: any input gives a Dataset or a WindvalError
# --------------------------------------------------------------------------------------

_SDR_HEAD = MCRAE.read_bytes()[:40000] if MCRAE.is_file() else b""
_MINI_BYTES = MINI.read_bytes() if MINI.is_file() else b""
_ALPHABET = b" 0123456789.-+eE\n\rSDRHVCULWTOZ/:\x00\xff"
_MUTATION = st.tuples(
    st.integers(min_value=0, max_value=2**31),
    st.sampled_from(["replace", "insert", "delete", "duplicate"]),
    st.binary(min_size=1, max_size=8),
    st.integers(min_value=1, max_value=300),
)


def _mutate(data: bytes, mutations: list[tuple[int, str, bytes, int]]) -> bytes:
    buf = bytearray(data)
    for pos, op, chunk, size in mutations:
        i = pos % (len(buf) + 1)
        if op == "replace":
            buf[i : i + len(chunk)] = bytes(_ALPHABET[c % len(_ALPHABET)] for c in chunk)
        elif op == "insert":
            buf[i:i] = chunk
        elif op == "delete":
            del buf[i : i + size]
        else:
            j = (pos // 7) % (len(buf) + 1)
            buf[i:i] = buf[j : j + size]
    return bytes(buf)


def _read_any(path: Path) -> None:
    for reader, options in ((read_asc_sdr, {}), (read_asc_minisodar, {"utc_offset": -5})):
        try:
            ds = reader(path, **options)
        except WindvalError:
            continue
        assert isinstance(ds, xr.Dataset)
        assert contract.validate(ds) == []


@pytest.fixture(scope="module")
def fuzz_file(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "input"


@needs_samples
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.binary(max_size=3000))
def test_arbitrary_bytes_give_a_dataset_or_a_windval_error(fuzz_file, data):
    fuzz_file.write_bytes(data)
    _read_any(fuzz_file)


@needs_samples
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutations=st.lists(_MUTATION, min_size=1, max_size=25))
def test_mutated_sdr_gives_a_dataset_or_a_windval_error(fuzz_file, mutations):
    fuzz_file.write_bytes(_mutate(_SDR_HEAD, mutations))
    _read_any(fuzz_file)


@needs_samples
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutations=st.lists(_MUTATION, min_size=1, max_size=10))
def test_mutated_minisodar_gives_a_dataset_or_a_windval_error(fuzz_file, mutations):
    fuzz_file.write_bytes(_mutate(_MINI_BYTES, mutations))
    _read_any(fuzz_file)


@needs_samples
def test_direction_360_reads_0_and_impossible_directions_are_nan(tmp_path):
    # MiniSoDAR: DIR 360 (from north) at 30 m, DIR 400 at 40 m; GDIR 360 at 50 m.
    lines = MINI.read_text(encoding="latin-1").splitlines(keepends=True)
    for k, line in enumerate(lines):
        if line.startswith("  30   0.96  157"):
            lines[k] = line.replace("  30   0.96  157", "  30   0.96  360", 1)
        elif line.startswith("  40   0.76   83"):
            lines[k] = line.replace("  40   0.76   83", "  40   0.76  400", 1)
        elif line.startswith("  50   2.01  118"):
            lines[k] = line.replace("5.61  132", "5.61  360", 1)
    path = tmp_path / "mini.txt"
    path.write_text("".join(lines), encoding="latin-1")
    rec = read_asc_minisodar(path, utc_offset=-5).isel(time=0)
    assert float(rec["wind_from_direction"].sel(height=30.0)) == 0.0
    assert np.isnan(float(rec["wind_from_direction"].sel(height=40.0)))
    assert float(rec["wind_gust_from_direction"].sel(height=50.0)) == 0.0
    # .sdr: a DCL field of 360 reads 0.
    sdr = mcrae_lines()[: 2 * LINES_PER_RECORD]
    k = next(i for i, line in enumerate(sdr) if line.startswith("DCL"))
    field = sdr[k][3:9]
    sdr[k] = sdr[k][:3] + "   360" + sdr[k][9:]
    path = tmp_path / "dir.sdr"
    path.write_text("".join(sdr), encoding="latin-1")
    ds = read_asc_sdr(path)
    first = ds["wind_from_direction"].isel(time=0, height=0)
    assert float(first) == 0.0, field
    d = ds["wind_from_direction"].values
    assert np.nanmax(d) < 360.0 and np.nanmin(d) >= 0.0
