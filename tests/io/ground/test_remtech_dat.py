"""Tests of the Remtech PA-0 SoDAR ``.DAT`` reader (format ``remtech_dat``).

The real NIWE day file lives in ``../shared/samples/remtech_sodar/`` (never
copied here); the NCCOOS variant is built from the text quoted in the research
note (``shared/research/instrument-formats.md`` section 2).
"""

from __future__ import annotations

import tempfile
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
from windval.io.ground.remtech_dat import read_remtech_dat, sniff_remtech_dat
from windval.io.netcdf import to_netcdf

NIWE = SAMPLES / "remtech_sodar" / "niwe_20231207.dat"

# The NCCOOS 2007 block exactly as quoted in the research note (no "$", no GPS, no ALT line).
NCCOOS_QUOTED = """\
   BL# MONTH   DAY  YEAR  HOUR   MIN  VAL1  VAL2  VAL3  VAL4
     0     5    15  2007     0     0  1231  2416   395     0
  SPU1  SPU2  SPU3  SPU4 NOIS1 NOIS2 NOIS3 NOIS4 FEMAX SOFTW
     1     1     2     0   362   362   351     0   361  8179
  FE11  FE12  FE21  FE22  SNR1  SNR2  SNR3  SNR4 CHECK   JAM
     8     9     9     9    88    87    79     0    34 -9999
   810 -9999 -9999 -9999 -9999
"""
# Synthetic further gates in the same five columns (ALT CT SPEED DIR W).
NCCOOS_ROWS = """\
    70   120   350   270    -5
    50   300   250   180     3
    30   900   100    90 -9999
"""


def _nccoos_text(with_alt_line: bool = False) -> str:
    head, first_row = NCCOOS_QUOTED.rsplit("\n", 2)[0], NCCOOS_QUOTED.rsplit("\n", 2)[1]
    alt = "   ALT    CT SPEED   DIR     W\n" if with_alt_line else ""
    block = f"{head}\n{alt}{first_row}\n{NCCOOS_ROWS}"
    second = block.replace(
        "     0     5    15  2007     0     0", "     1     5    15  2007     0    15"
    )
    return block + "\n" + second


@pytest.fixture(scope="module")
def niwe() -> Path:
    if not NIWE.is_file():
        pytest.skip(f"real Remtech sample not found at {NIWE} (../shared/samples is absent)")
    return NIWE


@pytest.fixture(scope="module")
def ds_niwe(niwe: Path) -> xr.Dataset:
    return read_remtech_dat(niwe, utc_offset=5.5)


def _gate(ds: xr.Dataset, var: str, local: str, height: float, offset: float = 5.5) -> float:
    utc = np.datetime64(local) - np.timedelta64(int(offset * 60), "m")
    return float(ds[var].sel(time=utc, height=height))


# --------------------------------------------------------------------------- the real day


def test_niwe_day_blocks_times_and_heights(ds_niwe):
    ds = ds_niwe
    assert ds.sizes["time"] == 97
    assert ds.attrs["windval_records_read"] == 97
    assert ds.attrs["windval_records_dropped"] == 0
    # First block: 2023-12-07 00:00 local (IST, +5.5 h) -> 2023-12-06 18:30 UTC.
    assert ds["time"].values[0] == np.datetime64("2023-12-06T18:30:00", "ns")
    assert ds["time"].values[-1] == np.datetime64("2023-12-07T18:20:00", "ns")  # 23:50 local
    assert bool(np.all(np.diff(ds["time"].values) > np.timedelta64(0, "s")))
    # Block numbers decrease with time (19753 -> 19657); the dataset is time-sorted anyway.
    blocks = ds["block_number"].values
    assert blocks[0] == 19753 and blocks[-1] == 19657
    assert bool(np.all(np.diff(blocks) < 0))
    np.testing.assert_array_equal(ds["height"].values, np.arange(30.0, 201.0, 10.0))
    assert ds["height"].attrs["units"] == "m" and ds["height"].attrs["positive"] == "up"
    np.testing.assert_array_equal(ds["beam"].values, [1, 2, 3, 4])
    assert "600 s" in ds["wind_speed"].attrs["cell_methods"]
    assert "start or the end" in ds["time"].attrs["comment"]
    assert "SOFTW 9065" in ds.attrs["source"]
    assert ds.attrs["featureType"] == "timeSeriesProfile"


def test_niwe_gates_checked_by_hand(ds_niwe):
    ds = ds_niwe
    # First block, top gate: "200 46 299 46 0 1 19 13 0".
    assert _gate(ds, "wind_speed", "2023-12-07T00:00", 200) == pytest.approx(2.99)
    assert _gate(ds, "wind_from_direction", "2023-12-07T00:00", 200) == 46.0
    assert _gate(ds, "upward_air_velocity", "2023-12-07T00:00", 200) == 0.0
    assert _gate(ds, "echo_strength", "2023-12-07T00:00", 200) == 46.0
    assert _gate(ds, "sigma_u", "2023-12-07T00:00", 200) == pytest.approx(0.19)
    assert _gate(ds, "sigma_v", "2023-12-07T00:00", 200) == pytest.approx(0.13)
    assert _gate(ds, "sigma_w", "2023-12-07T00:00", 200) == pytest.approx(0.01)
    assert _gate(ds, "etam", "2023-12-07T00:00", 200) == 0.0
    for sigma in ("sigma_u", "sigma_v", "sigma_w"):
        assert "units not documented" in ds[sigma].attrs["comment"]
        assert ds[sigma].attrs["cell_methods"].startswith("time: standard_deviation")
    # First block, bottom gate: "30 975 29 73 -8 1 14 2 0".
    assert _gate(ds, "wind_speed", "2023-12-07T00:00", 30) == pytest.approx(0.29)
    assert _gate(ds, "upward_air_velocity", "2023-12-07T00:00", 30) == pytest.approx(-0.08)
    assert _gate(ds, "echo_strength", "2023-12-07T00:00", 30) == 975.0
    # Second block, 190 m: "190 70 209 84 0 1 15 14 -9999" (ETAM missing).
    assert _gate(ds, "wind_speed", "2023-12-07T00:10", 190) == pytest.approx(2.09)
    assert _gate(ds, "wind_from_direction", "2023-12-07T00:10", 190) == 84.0
    assert np.isnan(_gate(ds, "etam", "2023-12-07T00:10", 190))
    # The last block (23:50 local) is all -9999: kept, all NaN.
    last = ds.isel(time=-1)
    assert bool(last["wind_speed"].isnull().all()) and bool(last["echo_strength"].isnull().all())


def test_niwe_profile_header_values(ds_niwe):
    first = ds_niwe.isel(time=0)
    np.testing.assert_array_equal(first["validations"].values, [73, 82, 121, 0])
    np.testing.assert_array_equal(first["false_signal_probability"].values, [1, 0, 0, 0])
    np.testing.assert_array_equal(first["beam_noise"].values, [4203, 4102, 4700, 18])
    np.testing.assert_array_equal(first["beam_snr"].values, [139, 139, 139, 0])
    assert ds_niwe["beam_snr"].dims == ("beam", "time")
    expected = {
        "max_ground_clutter": 503,
        "software_version": 9065,
        "fe11": 8,
        "fe12": 7,
        "fe21": 8,
        "fe22": 8,
        "check_value": 40,
        "jamming_indicator": 11100,
        "gps_latitude": 8.9636,
        "gps_longitude": 77.7201,
        "antenna_roll": -0.5,
        "antenna_pitch": 1.0,
        "antenna_azimuth": 0.0,
        "internal_temperature": 43.3,
        "air_pressure": 998.7,
        "air_temperature": 25.1,
        "relative_humidity": 86.0,
    }
    for name, value in expected.items():
        assert float(first[name]) == pytest.approx(value), name
    assert ds_niwe["air_temperature"].attrs["units"] == "degC"
    assert ds_niwe["air_pressure"].attrs["units"] == "hPa"
    assert ds_niwe["relative_humidity"].attrs["units"] == "percent"
    # The block GPS fixes give the station position (CF timeSeriesProfile: scalar lat/lon).
    assert ds_niwe["latitude"].attrs["standard_name"] == "latitude"
    assert ds_niwe["latitude"].ndim == 0 and "latitude" in ds_niwe.coords
    fixes = ds_niwe["gps_longitude"].values
    assert float(ds_niwe["longitude"]) == pytest.approx(float(np.nanmedian(fixes)))
    # FEMAX and SPU are -9999 in some blocks of the day: NaN there, not -9999.
    assert not (ds_niwe["max_ground_clutter"] == -9999).any()
    assert bool(ds_niwe["max_ground_clutter"].isnull().any())


def test_speed_valid_but_w_missing_in_22_gates(ds_niwe):
    speed_ok = ds_niwe["wind_speed"].notnull()
    w_missing = ds_niwe["upward_air_velocity"].isnull()
    assert int((speed_ok & w_missing).sum()) == 22
    assert int((~speed_ok & ~w_missing).sum()) == 0


def _blocks_from_text(path: Path) -> dict[np.datetime64, dict[float, tuple[float, float]]]:
    """Local time -> {height: (SPEED cm/s, DIR deg)} of every block, read from the text.

    A block's time is on the line after ``BL# MONTH DAY YEAR HOUR MIN``; its gates follow the
    ``ALT CT SPEED DIR ...`` header up to a blank line or ``$``; -9999 marks a missing value.
    """
    blocks: dict[np.datetime64, dict[float, tuple[float, float]]] = {}
    lines = path.read_text(encoding="latin-1").splitlines()
    when = None
    i = 0
    while i < len(lines):
        words = lines[i].split()
        if words[:2] == ["BL#", "MONTH"]:
            _bl, month, day, year, hour, minute, *_ = (int(x) for x in lines[i + 1].split())
            when = np.datetime64(f"{year:04d}-{month:02d}-{day:02d}T{hour:02d}:{minute:02d}")
        elif words[:4] == ["ALT", "CT", "SPEED", "DIR"] and when is not None:
            rows = blocks.setdefault(when, {})
            for line in lines[i + 1 :]:
                i += 1
                if not line.strip() or line.strip() == "$":
                    if rows:
                        break
                    continue
                alt, _ct, speed, direction, *_ = (float(x) for x in line.split())
                rows[alt] = (speed, direction)
        i += 1
    return blocks


def test_speed_direction_and_components_against_the_raw_text_and_metpy(ds_niwe, niwe):
    from metpy.calc import wind_components
    from metpy.units import units

    # Speed and direction of every gate of every block, against the file's text.
    blocks = _blocks_from_text(niwe)
    assert len(blocks) == ds_niwe.sizes["time"]
    assert blocks[np.datetime64("2023-12-07T00:00")][200.0] == (299.0, 46.0)  # by eye
    n_valid = 0
    for local, rows in blocks.items():
        at = ds_niwe.sel(time=local - np.timedelta64(330, "m"))  # IST = UTC+05:30
        for alt, (speed_cm_s, direction) in rows.items():
            speed, frm = (
                float(at["wind_speed"].sel(height=alt)),
                float(at["wind_from_direction"].sel(height=alt)),
            )
            if speed_cm_s == -9999 or direction == -9999:
                assert np.isnan(speed) or np.isnan(frm)
                continue
            n_valid += 1
            assert speed == pytest.approx(speed_cm_s / 100.0)
            assert frm == direction % 360.0  # the file writes north as 360, the contract as 0
    # Components of the whole day against MetPy's wind_components (an independent
    # implementation of the meteorological convention).
    s, d = ds_niwe["wind_speed"], ds_niwe["wind_from_direction"]
    ok = (s.notnull() & d.notnull()).values
    assert ok.sum() == n_valid > 0
    u, v = wind_components(s.values[ok] * units("m/s"), d.values[ok] * units.degree)
    np.testing.assert_allclose(ds_niwe["eastward_wind"].values[ok], u.m_as("m/s"), atol=1e-12)
    np.testing.assert_allclose(ds_niwe["northward_wind"].values[ok], v.m_as("m/s"), atol=1e-12)
    # By hand: 2.99 m/s from 46 deg blows towards south-west.
    u0 = _gate(ds_niwe, "eastward_wind", "2023-12-07T00:00", 200)
    v0 = _gate(ds_niwe, "northward_wind", "2023-12-07T00:00", 200)
    assert u0 == pytest.approx(-2.99 * np.sin(np.deg2rad(46)))
    assert v0 == pytest.approx(-2.99 * np.cos(np.deg2rad(46)))
    assert u0 < 0 and v0 < 0
    assert bool((ds_niwe["eastward_wind"].isnull().values == ~ok).all())


def test_contract_and_netcdf_round_trip(ds_niwe, tmp_path):
    assert contract.validate(ds_niwe) == []
    path = to_netcdf(ds_niwe, tmp_path / "remtech.nc")
    with xr.open_dataset(path) as back:
        xr.testing.assert_identical(ds_niwe, back.load())


def test_registry_sniffs_and_opens_the_sample(niwe):
    assert windval.sniff_format(niwe) == "remtech_dat"
    ds = windval.open_dataset(niwe, utc_offset="UTC+05:30")
    assert ds.attrs["windval_instrument"] == "remtech-pa0-sr-sodar"
    assert ds["time"].values[0] == np.datetime64("2023-12-06T18:30:00", "ns")


def test_missing_utc_offset_is_a_data_error(niwe):
    with pytest.raises(DataError, match="time zone"):
        read_remtech_dat(niwe)
    # The shipped descriptor leaves utc_offset_h null on purpose.
    with pytest.raises(DataError, match="utc-offset"):
        windval.open_dataset(niwe)


def test_unknown_option_and_bad_descriptor_are_config_errors(niwe, tmp_path):
    with pytest.raises(ConfigError, match="unknown option"):
        read_remtech_dat(niwe, utc_offset=0, timezone="IST")
    base = load_descriptor("remtech-pa0-sr-sodar")
    bad = base.model_copy(update={"reader": {**base.reader, "speed_units": "m"}})  # not a speed
    with pytest.raises(ConfigError, match="speed_units"):
        read_remtech_dat(niwe, descriptor=bad, utc_offset=0)
    typo = base.model_copy(update={"reader": {**base.reader, "fill": -999}})
    with pytest.raises(ConfigError, match="unknown reader option"):
        read_remtech_dat(niwe, descriptor=typo, utc_offset=0)


# --------------------------------------------------------------------------- descriptor


def test_descriptor_matches_the_paper_table():
    d = load_descriptor("remtech-pa0-sr-sodar")
    assert (d.kind, d.make, d.model, d.name, d.format) == (
        "sodar",
        "Remtech",
        "PA-0",
        "SR-SoDAR",
        "remtech_dat",
    )
    spec = d.specifications
    assert spec["range_m"] == [10, 200]
    assert spec["gate_spacing_m"] == 10
    assert spec["averaging_s"] == 300
    assert spec["accuracy"] == {
        "wind_speed": "< 0.2 m/s above 6 m/s",
        "wind_direction": "3° above 2 m/s",
    }
    assert d.reader["utc_offset_h"] is None
    assert d.reader["fill_value"] == -9999
    assert d.reader["speed_units"] == "cm/s"
    assert d.qc["snr_min"] is None and d.qc["val_min"] is None
    paper = SAMPLES.parent / "seed" / "drbwindpro-paper.tex"
    if paper.is_file():
        row = next(ln for ln in paper.read_text().splitlines() if ln.strip().startswith("Remtech"))
        assert "10 - 200 m" in row and "10 m" in row and "300 s" in row
        assert "< 0.2 m/s above 6 m/s" in row and "$3^\\circ$ above 2 m/s" in row


# --------------------------------------------------------------------------- QC


def _descriptor(**qc: object) -> InstrumentDescriptor:
    base = load_descriptor("remtech-pa0-sr-sodar")
    return base.model_copy(update={"qc": {**base.qc, **qc}})


def test_qc_skipped_without_thresholds_and_said_so(ds_niwe):
    assert not [v for v in ds_niwe.data_vars if str(v).startswith("qc_")]
    notes = ds_niwe.attrs["windval_notes"]
    assert "profile_snr_below_threshold not run" in notes
    assert "few_validations not run" in notes


def test_qc_profile_flags_with_thresholds(niwe):
    ds = read_remtech_dat(niwe, descriptor=_descriptor(snr_min=135, val_min=50), utc_offset=5.5)
    assert contract.validate(ds) == []
    for var in ("wind_speed", "wind_from_direction", "eastward_wind", "northward_wind"):
        qc = ds[f"qc_{var}"]
        assert qc.attrs["flag_meanings"] == "profile_snr_below_threshold few_validations"
        assert (
            qc.attrs["fail_profile_snr_min"] == 135.0 and qc.attrs["fail_validations_min"] == 50.0
        )
        assert qc.attrs["flag_assessments"].split() == ["Bad"] * len(
            qc.attrs["flag_meanings"].split()
        )
        # Beam 4 is unused all day (VAL4 = SNR4 = 0), so only beams 1-3 are tested.
        np.testing.assert_array_equal(qc.attrs["few_validations_beams"], [1, 2, 3])
        assert var in ds[var].attrs["ancillary_variables"]
    few = contract.qc_mask(ds, "wind_speed", ["few_validations"]).isel(height=0).values
    low_snr = contract.qc_mask(ds, "wind_speed", ["profile_snr_below_threshold"]).isel(height=0)
    # By hand: block 1 (00:00) VAL 73 82 121, SNR 139 139 139 -> passes both;
    # block 2 (00:10) VAL 54 48 127 -> few validations; SNR 139 138 129 -> low SNR.
    assert not few[0] and few[1]
    assert not bool(low_snr[0]) and bool(low_snr[1])
    # Profile-level: the same flag at every height of a profile.
    qc = ds["qc_wind_speed"].values
    assert bool((qc == qc[:, :1]).all())
    vals = ds["validations"].sel(beam=[1, 2, 3])
    np.testing.assert_array_equal(few, (vals < 50).any("beam").values)
    assert ds.attrs["windval_records_flagged"] == int(
        ((vals < 50).any("beam") | (ds["beam_snr"].sel(beam=[1, 2, 3]) < 135).any("beam")).sum()
    )


def test_qc_configured_beams(niwe):
    desc = _descriptor(snr_min=135, tilted_beams=[1, 2], vertical_beam=3)
    ds = read_remtech_dat(niwe, descriptor=desc, utc_offset=5.5)
    np.testing.assert_array_equal(
        ds["qc_wind_speed"].attrs["profile_snr_below_threshold_beams"], [1, 2]
    )
    np.testing.assert_array_equal(
        ds["qc_upward_air_velocity"].attrs["profile_snr_below_threshold_beams"], [3]
    )
    w_flag = contract.qc_mask(ds, "upward_air_velocity").isel(height=0).values
    np.testing.assert_array_equal(w_flag, (ds["beam_snr"].sel(beam=3) < 135).values)
    with pytest.raises(ConfigError, match="not in the file"):
        read_remtech_dat(niwe, descriptor=_descriptor(snr_min=1, tilted_beams=[7]), utc_offset=0)


# --------------------------------------------------------------------------- NCCOOS variant


@pytest.mark.parametrize("with_alt_line", [False, True])
def test_nccoos_variant_parses(tmp_path, with_alt_line):
    path = tmp_path / "20070515.dat"
    path.write_text(_nccoos_text(with_alt_line))
    assert windval.sniff_format(path) == "remtech_dat"
    ds = read_remtech_dat(path, utc_offset=-4)  # NCCOOS sites ran on EDT
    assert contract.validate(ds) == []
    assert ds.sizes["time"] == 2
    np.testing.assert_array_equal(
        ds["time"].values,
        np.array(["2007-05-15T04:00", "2007-05-15T04:15"], dtype="datetime64[ns]"),
    )
    np.testing.assert_array_equal(ds["height"].values, [30.0, 50.0, 70.0, 810.0])
    np.testing.assert_array_equal(ds["block_number"].values, [0, 1])
    np.testing.assert_array_equal(ds["validations"].isel(time=0).values, [1231, 2416, 395, 0])
    assert float(ds["software_version"][0]) == 8179
    assert bool(ds["jamming_indicator"].isnull().all())  # JAM -9999
    assert bool(ds["wind_speed"].sel(height=810.0).isnull().all())
    assert float(ds["wind_speed"].isel(time=0).sel(height=70.0)) == pytest.approx(3.5)
    assert float(ds["upward_air_velocity"].isel(time=0).sel(height=70.0)) == pytest.approx(-0.05)
    assert np.isnan(float(ds["upward_air_velocity"].isel(time=0).sel(height=30.0)))
    for absent in ("gps_latitude", "air_temperature", "sigma_w", "etam"):
        assert absent not in ds
    assert np.isnan(float(ds["latitude"]))  # no GPS in the NCCOOS file: position unknown
    if not with_alt_line:
        assert "NCCOOS layout" in ds.attrs["windval_notes"]


def test_blocks_with_different_heights_do_not_misalign(tmp_path):
    text = _nccoos_text(with_alt_line=True)
    first, second = text.split("\n\n")
    second = second.replace("    50   300   250   180     3", "    60   300   250   180     3")
    path = tmp_path / "mixed.dat"
    path.write_text(first + "\n\n" + second)
    ds = read_remtech_dat(path, utc_offset=0)
    np.testing.assert_array_equal(ds["height"].values, [30.0, 50.0, 60.0, 70.0, 810.0])
    speed = ds["wind_speed"]
    assert float(speed.isel(time=0).sel(height=50.0)) == pytest.approx(2.5)
    assert np.isnan(float(speed.isel(time=0).sel(height=60.0)))
    assert float(speed.isel(time=1).sel(height=60.0)) == pytest.approx(2.5)
    assert np.isnan(float(speed.isel(time=1).sel(height=50.0)))
    assert float(speed.isel(time=1).sel(height=70.0)) == pytest.approx(3.5)


def test_out_of_order_and_repeated_blocks_are_sorted_and_deduplicated(tmp_path):
    text = _nccoos_text()
    first, second = text.split("\n\n")
    path = tmp_path / "order.dat"
    path.write_text(second + "\n\n" + first + "\n\n" + first)
    ds = read_remtech_dat(path, utc_offset=0)
    assert ds.sizes["time"] == 2
    np.testing.assert_array_equal(ds["block_number"].values, [0, 1])
    assert "sorted by time" in ds.attrs["windval_notes"]
    assert "duplicate time stamp" in ds.attrs["windval_drop_reasons"]


# --------------------------------------------------------------------------- damaged input


def _line_of(lines: list[str], text: str, start: int = 0) -> int:
    return next(i for i in range(start, len(lines)) if lines[i].startswith(text))


def test_damaged_copy_keeps_valid_blocks_and_reports(niwe, tmp_path):
    lines = niwe.read_text(encoding="latin-1").split("\n")
    # 1. Non-numeric value in the first block's 200 m row.
    r1 = _line_of(lines, "   200    46   299")
    lines[r1] = lines[r1].replace("299", "2x9")
    # 2. Wrong number of fields in the second block's 190 m row.
    b2 = _line_of(lines, " 19752 ")
    r2 = _line_of(lines, "   190 ", b2)
    lines[r2] = lines[r2][:-6]
    # 3. Garbled header of block 19748 (00:50): the year is unreadable.
    b5 = _line_of(lines, " 19748 ")
    lines[b5] = lines[b5].replace("2023", "2O23")
    text = "\n".join(lines)
    # 4. Truncated last block, cut in the middle of its 100 m row, no final line end.
    last = text.rindex("   100 -9999")
    text = text[: last + 9]
    path = tmp_path / "damaged.dat"
    path.write_text(text, encoding="latin-1")

    ds = read_remtech_dat(path, utc_offset=5.5)
    assert ds.sizes["time"] == 96
    assert 19748 not in ds["block_number"].values
    assert ds["block_number"].values[-1] == 19657  # the truncated block keeps its 200..110 m rows
    last_block = ds.isel(time=-1)
    assert bool(last_block["echo_strength"].isnull().all())
    assert contract.validate(ds) == []
    # The damaged gates are missing, their neighbours intact.
    assert np.isnan(_gate(ds, "wind_speed", "2023-12-07T00:00", 200))
    assert _gate(ds, "wind_speed", "2023-12-07T00:00", 190) == pytest.approx(2.88)
    assert np.isnan(_gate(ds, "wind_speed", "2023-12-07T00:10", 190))
    assert _gate(ds, "wind_speed", "2023-12-07T00:10", 200) == pytest.approx(2.15)
    reasons = ds.attrs["windval_drop_reasons"]
    assert f"body row with non-numeric value (first at line {r1 + 1}): 1" in reasons
    assert f"body row with wrong number of fields (first at line {r2 + 1}): 1" in reasons
    assert f"block header garbled (header values non-numeric) (first at line {b5}): 1" in reasons
    assert "last line without line end (file truncated?)" in reasons
    assert ds.attrs["windval_records_dropped"] == 4


def test_truncated_in_a_header_drops_only_that_block(niwe, tmp_path):
    text = niwe.read_text(encoding="latin-1")
    cut = text.rindex("  SPU1")
    path = tmp_path / "cut.dat"
    path.write_text(text[:cut], encoding="latin-1")
    ds = read_remtech_dat(path, utc_offset=5.5)
    assert ds.sizes["time"] == 96
    assert "block without body rows (truncated?)" in ds.attrs["windval_drop_reasons"]


def test_nothing_usable_is_a_data_error(tmp_path):
    path = tmp_path / "empty.dat"
    path.write_text("   BL# MONTH   DAY  YEAR  HOUR   MIN\n  junk\n")
    with pytest.raises(DataError, match="no valid Remtech"):
        read_remtech_dat(path, utc_offset=0)
    path.write_bytes(b"")
    with pytest.raises(DataError):
        read_remtech_dat(path, utc_offset=0)


def test_sniffer_scores():
    assert sniff_remtech_dat(NCCOOS_QUOTED.encode(), "x.txt") > 0
    body_only = b"   ALT    CT SPEED   DIR     W    SW    SU    SV  ETAM\n\n   200    46\n"
    assert sniff_remtech_dat(body_only, "x") > 0
    assert sniff_remtech_dat(NCCOOS_QUOTED.encode(), "x") > sniff_remtech_dat(body_only, "x")
    assert sniff_remtech_dat(b"HT SPD DIR W SDW IW\n 30 1.2 180 0.1\n", "x.txt") == 0
    assert sniff_remtech_dat(b"\x89HDF\r\n\x1a\n", "x.nc") == 0


# --------------------------------------------------------------------------- robustness


def _read_bytes_as_file(folder: Path, data: bytes) -> None:
    path = folder / "fuzz.dat"
    path.write_bytes(data)
    try:
        ds = read_remtech_dat(path, utc_offset=0)
    except WindvalError:
        return
    assert isinstance(ds, xr.Dataset)
    assert contract.validate(ds) == []


_FUZZ = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@_FUZZ
@given(data=st.binary(max_size=3000))
def test_arbitrary_bytes_give_dataset_or_windval_error(data):
    with tempfile.TemporaryDirectory() as folder:
        _read_bytes_as_file(Path(folder), data)


_HEAD_CACHE: dict[str, bytes] = {}


def _sample_head() -> bytes:
    if "head" not in _HEAD_CACHE:
        if not NIWE.is_file():
            pytest.skip(f"real Remtech sample not found at {NIWE}")
        _HEAD_CACHE["head"] = NIWE.read_bytes()[:20000]
    return _HEAD_CACHE["head"]


_EDIT = st.tuples(
    st.sampled_from(["replace", "delete", "insert", "truncate"]),
    st.floats(min_value=0.0, max_value=1.0, allow_nan=False),
    st.binary(min_size=1, max_size=8)
    | st.sampled_from([b"-9999", b"\n", b" ", b"$\n", b"BL#", b"ALT", b"x", b"1e999", b"\r"]),
)


@_FUZZ
@given(edits=st.lists(_EDIT, min_size=1, max_size=12))
def test_mutated_sample_gives_dataset_or_windval_error(edits):
    data = bytearray(_sample_head())
    for op, where, chunk in edits:
        pos = int(where * len(data))
        if op == "replace":
            data[pos : pos + len(chunk)] = chunk
        elif op == "delete":
            del data[pos : pos + len(chunk)]
        elif op == "insert":
            data[pos:pos] = chunk
        else:
            del data[pos:]
    with tempfile.TemporaryDirectory() as folder:
        _read_bytes_as_file(Path(folder), bytes(data))


def test_niwe_directions_are_in_0_360(ds_niwe):
    # Line 609 of the NIWE day has DIR = 360 at 50 m (wind from north): it must read 0.
    d = ds_niwe["wind_from_direction"].values
    finite = d[np.isfinite(d)]
    assert finite.size > 400
    assert finite.min() >= 0.0 and finite.max() < 360.0
    assert (finite == 0.0).sum() >= 1


def test_direction_360_reads_0_and_impossible_directions_are_nan(tmp_path):
    text = _nccoos_text(with_alt_line=True).replace(
        "    70   120   350   270    -5", "    70   120   350   360    -5", 1
    )
    text = text.replace("    50   300   250   180     3", "    50   300   250   400     3", 1)
    path = tmp_path / "dir.dat"
    path.write_text(text)
    ds = read_remtech_dat(path, utc_offset=0)
    first = ds.isel(time=0)
    assert float(first["wind_from_direction"].sel(height=70.0)) == 0.0
    assert float(first["northward_wind"].sel(height=70.0)) == pytest.approx(-3.5)
    assert np.isnan(float(first["wind_from_direction"].sel(height=50.0)))
    assert np.isnan(float(first["eastward_wind"].sel(height=50.0)))
    assert float(first["wind_speed"].sel(height=50.0)) == pytest.approx(2.5)  # speed kept
    assert "outside 0-360" in ds.attrs["windval_notes"]
    assert contract.validate(ds) == []
