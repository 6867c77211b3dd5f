"""Tests of the Gill WindSonic reader: real NCAS sample, synthetic messages, robustness."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import windval
import windval.io.ground.gill_messages as gm
import windval.io.ground.gill_windsonic as gw
from tests.conftest import SAMPLES, cf_high_priority_failures
from windval import contract
from windval.config.instruments import load_descriptor
from windval.errors import ConfigError, DataError, WindvalError
from windval.io.ground.gill_windsonic import (
    DEFAULT_UV_POLARITY,
    gill_checksum,
    nmea_checksum,
    read_gill_windsonic,
    sniff_gill_windsonic,
)
from windval.io.netcdf import to_netcdf

CVAO = SAMPLES / "gill_windsonic" / "ncas_cvao_sonic_2017-08-30.txt"
UNTIMED = {"start_time": "2018-06-05T13:00:00-04:00", "output_rate_hz": 4}
START_UTC = np.datetime64("2018-06-05T17:00:00", "ns")


# --------------------------------------------------------------------------- helpers


def gill(body: str, checksum: bool = True, prefix: str = "") -> str:
    """A Gill message line: ``<STX>body<ETX>hh`` (hh = XOR computed here)."""
    tail = f"{_xor(body):02X}" if checksum else ""
    return f"{prefix}\x02{body}\x03{tail}"


def nmea(body: str) -> str:
    """An NMEA sentence ``$body*hh`` with its checksum computed here."""
    return f"${body}*{_xor(body):02X}"


def _xor(text: str) -> int:
    value = 0
    for byte in text.encode("latin-1"):
        value ^= byte
    return value


def write(tmp_path: Path, lines: list[str], name: str = "sonic.txt", end: str = "\r\n") -> Path:
    path = tmp_path / name
    path.write_bytes((end.join(lines) + end).encode("latin-1"))
    return path


def qc_bits(ds: xr.Dataset, var: str, meaning: str) -> np.ndarray:
    return contract.qc_mask(ds, var, [meaning]).values


@pytest.fixture(params=["fast", "general"])
def parse_path(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test through the fixed-layout fast path and through the general regex path."""
    monkeypatch.setattr(gm, "MIN_TEMPLATE_LINES", 1 if request.param == "fast" else 10**9)
    return request.param


@pytest.fixture(scope="module")
def cvao() -> xr.Dataset:
    if not CVAO.is_file():
        pytest.skip(f"real sample not found at {CVAO} (../shared/samples beside the clone)")
    return read_gill_windsonic(CVAO)


# --------------------------------------------------------------------------- checksums


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ("Q,229,002.74,M,00,", 0x16),  # manual, polar
        ("Q,,000.04,M,00,", 0x2A),  # manual, CSV low wind
        ("Q,156,000.05,M,00,", 0x19),  # manual
        ("Q,160,000.04,M,00,", 0x1D),  # manual, fixed-field held direction
        ("Q,349,000.05,M,00,", 0x15),  # captured lines quoted in a public Arduino parser
        ("Q,031,000.06,M,00,", 0x1A),
    ],
)
def test_gill_checksum_matches_the_manual(body: str, expected: int) -> None:
    assert gill_checksum(body) == expected
    assert gill_checksum(body.encode()) == expected


def test_nmea_checksum_is_xor_between_dollar_and_star() -> None:
    body = "IIMWV,120,R,002.10,M,A"
    assert nmea_checksum(body) == _xor(body)


# --------------------------------------------------------------------------- real sample


def test_cvao_keeps_4413_of_4661_lines_and_counts_the_rest(cvao: xr.Dataset) -> None:
    assert cvao.sizes["time"] == 4413
    assert cvao.attrs["windval_records_read"] == 4413
    assert cvao.attrs["windval_records_dropped"] == 248
    assert (
        cvao.attrs["windval_drop_reasons"] == "truncated or garbled line (first at line 162): 248"
    )
    assert "lines: 4661" in cvao.attrs["windval_notes"]
    assert cvao.attrs["windval_records_flagged"] == 0
    assert set(cvao["sensor_status"].values.tolist()) == {"00"}


def test_cvao_first_record_matches_the_file(cvao: xr.Dataset) -> None:
    # Line 1: 2017-08-30 00:00:02,UTC,2017-08-30T00:00:02.864523 <STX>Q,+002.58,+001.00,M,00,<ETX>
    first = cvao.isel(time=0)
    assert first["time"].values == np.datetime64("2017-08-30T00:00:02.864523", "ns")
    assert float(first["u_gill"]) == 2.58
    assert float(first["v_gill"]) == 1.00
    assert first["sensor_status"].item() == "00"
    assert int(first["source_line"]) == 1
    # default polarity: +U = wind from north, +V = wind from east
    assert float(first["northward_wind"]) == -2.58
    assert float(first["eastward_wind"]) == -1.00
    assert float(first["wind_speed"]) == pytest.approx(math.hypot(2.58, 1.00), abs=1e-12)
    assert float(first["wind_from_direction"]) == pytest.approx(
        math.degrees(math.atan2(1.00, 2.58)), abs=1e-9
    )


def test_cvao_speed_is_hypot_of_u_and_v(cvao: xr.Dataset) -> None:
    np.testing.assert_allclose(
        cvao["wind_speed"], np.hypot(cvao["u_gill"], cvao["v_gill"]), rtol=0, atol=1e-12
    )
    u = -cvao["eastward_wind"].values
    v = -cvao["northward_wind"].values
    np.testing.assert_allclose(np.hypot(u, v), cvao["wind_speed"], atol=1e-12)


def test_cvao_default_polarity_gives_the_ne_trades(cvao: xr.Dataset) -> None:
    direction = cvao["wind_from_direction"].values
    assert np.all((direction >= 0) & (direction < 360))
    nnw_to_ne = (direction >= 300) | (direction <= 60)
    assert int(nnw_to_ne.sum()) == 4397  # 99.6 % of 4413, as in the research note
    assert DEFAULT_UV_POLARITY == "u_from_north_v_from_east"


def test_cvao_manual_tunnel_polarity_would_give_ssw() -> None:
    if not CVAO.is_file():
        pytest.skip(f"real sample not found at {CVAO}")
    ds = read_gill_windsonic(CVAO, uv_polarity="u_from_south_v_from_west")
    direction = ds["wind_from_direction"].values
    assert np.mean((direction >= 120) & (direction <= 240)) > 0.99


def test_cvao_follows_the_contract_and_is_recognised(cvao: xr.Dataset) -> None:
    assert contract.validate(cvao) == []
    assert windval.sniff_format(CVAO) == "gill_windsonic"
    assert cvao.attrs["featureType"] == "timeSeries"
    assert cvao["time"].attrs["comment"].startswith("host time stamp 2 of 2")
    for name in ("eastward_wind", "northward_wind", "wind_speed", "wind_from_direction"):
        assert contract.by_standard_name(cvao, name).name == name
        assert cvao[name].attrs["ancillary_variables"] == f"qc_{name}"


def test_cvao_through_open_dataset_uses_the_paper_descriptor() -> None:
    if not CVAO.is_file():
        pytest.skip(f"real sample not found at {CVAO}")
    ds = windval.open_dataset(CVAO)
    assert ds.attrs["instrument"] == "gill-windsonic"
    assert ds.attrs["measurement_height_agl_m"] == 10.0
    assert ds.sizes["time"] == 4413


def _reopen(path: Path) -> xr.Dataset:
    with xr.open_dataset(path) as opened:
        back = opened.load()
    # windval.io.netcdf stores time as float64 microseconds, and xarray decodes floats to ns
    # by float multiplication (errors below 0.5 us); round back to the contract's us.
    # (Reported to the lead: int64 microseconds would round-trip exactly.)
    times = back["time"].values.astype("datetime64[ns]")
    rounded = (times + np.timedelta64(500, "ns")).astype("datetime64[us]").astype("datetime64[ns]")
    return back.assign_coords(time=xr.Variable("time", rounded, back["time"].attrs))


def test_cvao_netcdf_round_trip_is_identical(cvao: xr.Dataset, tmp_path: Path) -> None:
    path = to_netcdf(cvao, tmp_path / "cvao.nc")
    xr.testing.assert_identical(cvao, _reopen(path))


def test_cvao_netcdf_passes_cf_checker(cvao: xr.Dataset, tmp_path: Path) -> None:
    path = to_netcdf(cvao, tmp_path / "cvao.nc")
    failures = cf_high_priority_failures(path, tmp_path, "cf:1.8")
    assert failures == [], f"compliance-checker cf:1.8 high-priority failures: {failures}"


def test_cvao_fast_and_general_paths_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    if not CVAO.is_file():
        pytest.skip(f"real sample not found at {CVAO}")
    fast = read_gill_windsonic(CVAO)
    monkeypatch.setattr(gm, "MIN_TEMPLATE_LINES", 10**9)
    general = read_gill_windsonic(CVAO)
    fast.attrs.pop("history")
    general.attrs.pop("history")
    xr.testing.assert_identical(fast, general)


# --------------------------------------------------------------------------- polar


def test_polar_csv_low_wind_and_error_lines(tmp_path: Path, parse_path: str) -> None:
    lines = [
        gill("Q,229,002.74,M,00,"),
        gill("Q,,000.04,M,00,"),  # CSV: direction omitted below K
        gill("Q,,,M,04,"),  # CSV error: wind fields empty
        gill("Q,090,001.00,M,00,"),
    ]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    assert ds.sizes["time"] == 4
    np.testing.assert_array_equal(
        ds["time"].values, START_UTC + np.arange(4) * np.timedelta64(250, "ms")
    )
    np.testing.assert_allclose(ds["wind_speed"], [2.74, 0.04, np.nan, 1.0])
    np.testing.assert_allclose(ds["wind_from_direction"], [229, np.nan, np.nan, 90])
    assert ds["sensor_status"].values.tolist() == ["00", "00", "04", "00"]
    assert qc_bits(ds, "wind_from_direction", "direction_missing_low_wind").tolist() == [
        False, True, False, False,
    ]  # fmt: skip
    assert qc_bits(ds, "wind_speed", "sensor_status_not_ok").tolist() == [
        False, False, True, False,
    ]  # fmt: skip
    # wind from the east (090) blows towards the west
    assert float(ds["eastward_wind"][3]) == pytest.approx(-1.0)
    assert float(ds["northward_wind"][3]) == pytest.approx(0.0, abs=1e-12)
    assert "u_gill" not in ds
    assert contract.validate(ds) == []


def test_polar_fixed_field_held_direction_and_nine_padding(tmp_path: Path, parse_path: str) -> None:
    lines = [
        gill("Q,229,002.74,M,00,"),
        gill("Q,160,000.04,M,00,"),  # fixed field: last direction held below K
        gill("Q,999,999.99,M,04,"),  # fixed field error: padded with 9s
        gill("Q,156,000.05,M,00,"),  # at K: a real direction
    ]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    np.testing.assert_allclose(ds["wind_speed"], [2.74, 0.04, np.nan, 0.05])
    np.testing.assert_allclose(ds["wind_from_direction"], [229, 160, np.nan, 156])
    held = qc_bits(ds, "wind_from_direction", "direction_held_low_wind")
    assert held.tolist() == [False, True, False, False]
    padded = qc_bits(ds, "wind_speed", "error_padding")
    assert padded.tolist() == [False, False, True, False]
    assert qc_bits(ds, "eastward_wind", "sensor_status_not_ok").tolist() == [0, 0, 1, 0]
    assert ds.attrs["windval_records_flagged"] == 2


def test_every_unit_code_is_converted_to_m_s(tmp_path: Path, parse_path: str) -> None:
    lines = [gill(f"Q,090,010.00,{code},00,") for code in "MNPKF"]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    expected = [10.0, 10 * 1852 / 3600, 4.4704, 10 / 3.6, 0.0508]
    np.testing.assert_allclose(ds["wind_speed"], expected, rtol=1e-12)
    assert float(ds["wind_speed"][1]) == pytest.approx(5.1444, abs=1e-4)  # 10 knots


def test_any_node_address_and_selection(tmp_path: Path, parse_path: str) -> None:
    lines = [gill("A,010,001.00,M,00,"), gill("A,020,002.00,M,00,"), gill("Z,030,003.00,M,00,")]
    path = write(tmp_path, lines)
    ds = read_gill_windsonic(path, **UNTIMED)
    np.testing.assert_allclose(ds["wind_speed"], [1.0, 2.0])
    assert "node address Z (kept A" in ds.attrs["windval_drop_reasons"]
    only_z = read_gill_windsonic(path, node_address="Z", **UNTIMED)
    np.testing.assert_allclose(only_z["wind_speed"], [3.0])


def test_north_offset_is_added_to_directions(tmp_path: Path, parse_path: str) -> None:
    lines = [gill("Q,350,002.00,M,00,"), gill("Q,+002.00,+000.00,M,00,")]
    ds = read_gill_windsonic(write(tmp_path, lines), north_offset_deg=20, **UNTIMED)
    np.testing.assert_allclose(ds["wind_from_direction"], [10.0, 20.0])
    for i in range(2):
        d = math.radians(float(ds["wind_from_direction"][i]))
        assert float(ds["eastward_wind"][i]) == pytest.approx(-2.0 * math.sin(d))
        assert float(ds["northward_wind"][i]) == pytest.approx(-2.0 * math.cos(d))


# --------------------------------------------------------------------------- UV


def test_uv_messages_polarity_padding_and_calm(tmp_path: Path, parse_path: str) -> None:
    lines = [
        gill("Q,+001.59,-002.74,M,00,"),
        gill("Q,+999.99,+999.99,M,04,"),
        gill("Q,+000.00,+000.00,M,00,"),
        gill("Q,-001.00,+000.00,N,00,"),
    ]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    np.testing.assert_allclose(ds["u_gill"], [1.59, np.nan, 0.0, -1852 / 3600])
    # +U = from north -> northward = -U; +V = from east -> eastward = -V
    assert float(ds["northward_wind"][0]) == pytest.approx(-1.59)
    assert float(ds["eastward_wind"][0]) == pytest.approx(2.74)
    assert float(ds["wind_from_direction"][0]) == pytest.approx(
        math.degrees(math.atan2(-2.74, 1.59)) + 360
    )
    assert float(ds["wind_from_direction"][3]) == pytest.approx(180.0)
    assert math.isnan(float(ds["wind_from_direction"][2]))
    assert qc_bits(ds, "wind_from_direction", "direction_undefined_calm").tolist() == [
        False, False, True, False,
    ]  # fmt: skip
    assert qc_bits(ds, "u_gill", "error_padding").tolist() == [False, True, False, False]
    assert "sign convention u_from_north_v_from_east" in ds["u_gill"].attrs["comment"]


def test_uv_polarity_can_be_set(tmp_path: Path) -> None:
    path = write(tmp_path, [gill("Q,+001.00,+002.00,M,00,")])
    manual = read_gill_windsonic(path, uv_polarity="u_from_south_v_from_west", **UNTIMED)
    assert float(manual["northward_wind"][0]) == 1.0
    assert float(manual["eastward_wind"][0]) == 2.0
    with pytest.raises(ConfigError, match="uv_polarity"):
        read_gill_windsonic(path, uv_polarity="upside_down", **UNTIMED)


# --------------------------------------------------------------------------- NMEA


def test_nmea_iimwv_and_wimwv(tmp_path: Path, parse_path: str) -> None:
    lines = [
        nmea("IIMWV,120,R,002.10,M,A"),
        nmea("IIMWV,121,R,002.20,M,V"),
        nmea("WIMWV,122,R,004.00,N,00"),  # M15: Gill status code
        nmea("WIMWV,123,R,002.00,K,04"),
        "$IIMWV,124,R,002.00,M,A*00",  # wrong checksum
        "$IIMWV,125,R,002.50,M,A",  # no checksum: accepted
    ]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    np.testing.assert_allclose(ds["wind_from_direction"], [120, 121, 122, 123, 125])
    np.testing.assert_allclose(ds["wind_speed"], [2.1, 2.2, 4 * 1852 / 3600, 2 / 3.6, 2.5])
    assert ds["sensor_status"].values.tolist() == ["A", "V", "00", "04", "A"]
    assert qc_bits(ds, "wind_speed", "nmea_void").tolist() == [0, 1, 0, 0, 0]
    assert qc_bits(ds, "wind_speed", "sensor_status_not_ok").tolist() == [0, 1, 0, 1, 0]
    assert ds.attrs["windval_drop_reasons"] == "checksum mismatch (first at line 5): 1"
    # the failing line still took its message slot on the untimed clock
    assert ds["time"].values[-1] == START_UTC + np.timedelta64(1250, "ms")


def test_gill_checksum_failure_is_dropped_and_lines_without_one_kept(
    tmp_path: Path, parse_path: str
) -> None:
    lines = [gill("Q,229,002.74,M,00,"), "\x02Q,229,002.75,M,00,\x0316", gill("Q,1,2,M,00,", False)]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    np.testing.assert_allclose(ds["wind_speed"], [2.74, 2.0])
    assert ds.attrs["windval_drop_reasons"] == "checksum mismatch (first at line 2): 1"


# --------------------------------------------------------------------------- framing


BANNER = [
    "WINDSONIC (Gill Instruments Ltd)",
    "2368-110-01",
    "RS485/RS422 (CFG)",
    "CHECKSUM ROM:E15C E15C *PASS*",
    "CHECKSUM FAC:0A42 0A42 *PASS*",
    "CHECKSUM ENG:12BE 12BE *FAIL*",
]


def test_power_up_banner_is_skipped_and_counted(tmp_path: Path, parse_path: str) -> None:
    lines = [*BANNER, gill("Q,229,002.74,M,00,"), gill("Q,230,002.75,M,00,")]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    assert ds.sizes["time"] == 2
    assert ds.attrs["windval_drop_reasons"] == "power-up banner line (first at line 1): 6"
    assert "failed checksum" in ds.attrs["windval_notes"]
    # banner lines do not advance the untimed clock
    assert ds["time"].values[0] == START_UTC


def test_polled_mode_with_echoes_and_blank_lines(tmp_path: Path, parse_path: str) -> None:
    lines = ["?", "Q", gill("Q,229,002.74,M,00,"), "", "Q", gill("Q,231,002.70,M,00,"), "!"]
    ds = read_gill_windsonic(write(tmp_path, lines, end="\r"), **UNTIMED)  # L2: <CR> only
    np.testing.assert_allclose(ds["wind_speed"], [2.74, 2.70])
    np.testing.assert_array_equal(
        ds["time"].values, [START_UTC, START_UTC + np.timedelta64(250, "ms")]
    )
    assert ds.attrs["windval_drop_reasons"] == (
        "poll command echo (first at line 1): 4; blank line (first at line 4): 1"
    )


def test_truncated_lines_are_counted_with_their_first_line(tmp_path: Path, parse_path: str) -> None:
    lines = [gill("Q,229,002.74,M,00,"), "\x02Q,+002.29,+000.", "01.52,M,00,\x033E", "Q,22"]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    assert ds.sizes["time"] == 1
    assert ds.attrs["windval_drop_reasons"] == "truncated or garbled line (first at line 2): 3"


# --------------------------------------------------------------------------- time sources


def test_host_prefix_zone_suffix_and_token(tmp_path: Path, parse_path: str) -> None:
    lines = [
        gill("Q,229,002.74,M,00,", prefix="2018-06-05T14:00:00.250+01:00 "),
        gill("Q,229,002.74,M,00,", prefix="2018-06-05 14:00:01,UTC+01,x "),
        gill("Q,229,002.74,M,00,", prefix="[2018-06-05 13:00:02.5Z] "),
    ]
    ds = read_gill_windsonic(write(tmp_path, lines))
    expected = np.array(
        ["2018-06-05T13:00:00.25", "2018-06-05T13:00:01", "2018-06-05T13:00:02.5"],
        dtype="datetime64[ns]",
    )
    np.testing.assert_array_equal(ds["time"].values, expected)


def test_host_prefix_without_zone_needs_utc_offset(tmp_path: Path, parse_path: str) -> None:
    lines = [gill(f"Q,229,002.7{i},M,00,", prefix=f"2018-06-05 13:00:0{i}.000 ") for i in range(3)]
    path = write(tmp_path, lines)
    with pytest.raises(DataError, match="no time zone"):
        read_gill_windsonic(path)
    ds = read_gill_windsonic(path, utc_offset=-4)  # EDT
    assert ds["time"].values[0] == START_UTC
    assert "UTC-4 h" in ds.attrs["windval_notes"]


def test_host_time_duplicates_are_dropped_and_counted(tmp_path: Path, parse_path: str) -> None:
    stamp = "2018-06-05T17:00:00.000Z "
    lines = [gill("Q,229,002.74,M,00,", prefix=stamp), gill("Q,230,002.00,M,00,", prefix=stamp)]
    ds = read_gill_windsonic(write(tmp_path, lines))
    assert ds.sizes["time"] == 1
    assert float(ds["wind_speed"][0]) == 2.74
    assert "duplicate time stamp" in ds.attrs["windval_drop_reasons"]


def test_untimed_capture_needs_start_time_and_rate(tmp_path: Path) -> None:
    path = write(tmp_path, [gill("Q,229,002.74,M,00,")])
    with pytest.raises(DataError, match="start_time") as excinfo:
        read_gill_windsonic(path)
    assert "output_rate_hz" in str(excinfo.value)
    with pytest.raises(DataError, match="output_rate_hz"):
        read_gill_windsonic(path, start_time="2018-06-05T17:00:00Z")
    with pytest.raises(DataError, match="no time zone"):
        read_gill_windsonic(path, start_time="2018-06-05T13:00:00", output_rate_hz=4)
    ds = read_gill_windsonic(
        path, start_time="2018-06-05T13:00:00", output_rate_hz=4, utc_offset=-4
    )
    assert ds["time"].values[0] == START_UTC
    # the paper's descriptor knows the rate (P3 = 4 Hz)
    ds = read_gill_windsonic(path, descriptor="gill-windsonic", start_time="2018-06-05T17:00:00Z")
    assert ds["time"].values[0] == START_UTC


def test_toa5_table_with_nan(tmp_path: Path) -> None:
    lines = [
        '"TOA5","KEAS","CR1000","1234","CR1000.Std.32","CPU:sonic.CR1","4321","Sonic"',
        '"TIMESTAMP","RECORD","WS_ms","WindDir","Diag"',
        '"TS","RN","m/s","Deg",""',
        '"","","Smp","Smp","Smp"',
        '"2018-06-05 13:00:00.25",0,2.31,181,0',
        '"2018-06-05 13:00:00.5",1,"NAN","NAN",4',
        '"2018-06-05 13:00:00.75",2,0.03,"NAN",0',
        '"2018-06-05 13:00:01",3,1.5',
    ]
    path = write(tmp_path, lines, name="sonic.dat")
    assert sniff_gill_windsonic(path.read_bytes(), str(path)) > 0
    with pytest.raises(DataError, match="no time zone"):
        read_gill_windsonic(path)
    ds = read_gill_windsonic(path, utc_offset=-4)  # columns guessed: one speed, one direction
    np.testing.assert_array_equal(
        ds["time"].values, START_UTC + np.array([250, 500, 750], "timedelta64[ms]")
    )
    np.testing.assert_allclose(ds["wind_speed"], [2.31, np.nan, 0.03])
    np.testing.assert_allclose(ds["wind_from_direction"], [181, np.nan, np.nan])
    assert "end of the logger" in ds["time"].attrs["comment"]
    assert "row without 5 fields (first at line 8): 1" in ds.attrs["windval_drop_reasons"]
    assert "sensor_status" not in ds
    assert qc_bits(ds, "wind_from_direction", "direction_missing_low_wind").tolist() == [0, 0, 1]
    mapped = read_gill_windsonic(
        path, utc_offset=-4, speed_column="WS_ms", direction_column="WindDir", status_column="Diag"
    )
    assert mapped["sensor_status"].values.tolist() == ["00", "04", "00"]
    assert qc_bits(mapped, "wind_speed", "sensor_status_not_ok").tolist() == [0, 1, 0]
    assert contract.validate(mapped) == []
    with pytest.raises(ConfigError, match="not a column"):
        read_gill_windsonic(path, utc_offset=-4, speed_column="WS", direction_column="WindDir")


def test_toa5_uv_columns_and_ambiguous_names(tmp_path: Path) -> None:
    lines = [
        '"TOA5","KEAS","CR6","1","OS","CPU:x.CR6","1","Fast"',
        '"TIMESTAMP","RECORD","Ux","Vy","WS_avg","WS_max"',
        '"TS","RN","knots","knots","m/s","m/s"',
        '"","","Smp","Smp","Avg","Max"',
        '"2018-06-05 17:00:00",0,1.0,-2.0,2.2,3.0',
    ]
    path = write(tmp_path, lines, name="uv.dat")
    with pytest.raises(ConfigError, match="speed_column"):
        read_gill_windsonic(path, utc_offset=0)
    ds = read_gill_windsonic(path, utc_offset=0, u_column="Ux", v_column="Vy")
    k = 1852 / 3600
    assert float(ds["u_gill"][0]) == pytest.approx(1.0 * k)
    assert float(ds["eastward_wind"][0]) == pytest.approx(2.0 * k)
    assert float(ds["northward_wind"][0]) == pytest.approx(-1.0 * k)


def test_toa5_stamp_edge_cases(tmp_path: Path) -> None:
    lines = [
        '"TOA5","a","CR1000","1","o","p","s","t"',
        '"TIMESTAMP","RECORD","WS","WD"',
        '"TS","RN","m/s","Deg"',
        '"","","Smp","Smp"',
        '"2018-06-05 13:00:00",0,1,10',
        '"2018-06-05 18:00:01+01:00",1,2,20',  # carries its own zone: honoured
        '"9999-06-05 13:00:02",2,3,30',  # outside 1970-2200: dropped
        '"2018-06-05 13:00:03",3,1e400,40',  # not finite: NaN
    ]
    ds = read_gill_windsonic(write(tmp_path, lines, name="t.dat"), utc_offset=-4)
    np.testing.assert_array_equal(
        ds["time"].values, START_UTC + np.array([0, 1, 3], "timedelta64[s]")
    )
    np.testing.assert_allclose(ds["wind_speed"], [1, 2, np.nan])
    assert "invalid logger time stamp (first at line 7): 1" in ds.attrs["windval_drop_reasons"]


def test_configuration_dialogue_and_forced_rate_clock(tmp_path: Path, parse_path: str) -> None:
    stamp = "2018-06-05T10:00:00.000Z "
    lines = [
        "*Q",
        "CONFIGURATION MODE",
        "D3",
        "M2,U1,O1,L1,P3,B3,H1,NQ,F1,E2,T1,S4,C2,G0,K50,",
        "Q",
        gill("Q,229,002.74,M,00,", prefix=stamp),
        gill("Q,230,002.75,M,00,", prefix=stamp.replace("00.000", "00.250")),
    ]
    path = write(tmp_path, lines)
    host = read_gill_windsonic(path)
    assert host["time"].values[0] == np.datetime64("2018-06-05T10:00:00", "ns")
    assert host.attrs["windval_drop_reasons"] == (
        "configuration-mode dialogue (first at line 1): 4; poll command echo (first at line 5): 1"
    )
    rate = read_gill_windsonic(path, time_source="rate", **UNTIMED)
    np.testing.assert_array_equal(
        rate["time"].values, [START_UTC, START_UTC + np.timedelta64(250, "ms")]
    )
    with pytest.raises(ConfigError, match="1970-2200"):
        read_gill_windsonic(
            path, time_source="rate", start_time="9999-01-01T00:00:00Z", output_rate_hz=4
        )


# --------------------------------------------------------------------------- options, errors


def test_unknown_option_and_bad_values_are_config_errors(tmp_path: Path) -> None:
    path = write(tmp_path, [gill("Q,229,002.74,M,00,")])
    with pytest.raises(ConfigError, match="unknown option"):
        read_gill_windsonic(path, utc_ofset=1)
    with pytest.raises(ConfigError, match="output_rate_hz"):
        read_gill_windsonic(path, start_time="2018-06-05T17:00:00Z", output_rate_hz=-1)
    with pytest.raises(ConfigError, match="start_time"):
        read_gill_windsonic(path, start_time="yesterday", output_rate_hz=4)


def test_nothing_usable_is_a_data_error(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="no valid"):
        read_gill_windsonic(write(tmp_path, ["garbage", "\x02Q,12"]), **UNTIMED)
    empty = tmp_path / "empty.txt"
    empty.write_bytes(b"")
    with pytest.raises(DataError):
        read_gill_windsonic(empty, **UNTIMED)


def test_polar_dataset_round_trips_and_passes_cf(tmp_path: Path) -> None:
    lines = [gill("Q,229,002.74,M,00,"), gill("Q,,000.04,M,00,"), gill("Q,999,999.99,M,04,")]
    ds = read_gill_windsonic(write(tmp_path, lines), **UNTIMED)
    path = to_netcdf(ds, tmp_path / "polar.nc")
    xr.testing.assert_identical(ds, _reopen(path))
    failures = cf_high_priority_failures(path, tmp_path)
    assert failures == [], f"compliance-checker cf:1.8 high-priority failures: {failures}"


# --------------------------------------------------------------------------- sniffer, descriptor


def test_sniffer_scores_by_content() -> None:
    assert sniff_gill_windsonic(gill("Q,229,002.74,M,00,").encode(), "x") > 50
    assert sniff_gill_windsonic(nmea("WIMWV,120,R,002.10,M,A").encode(), "x") > 50
    assert sniff_gill_windsonic(b"WINDSONIC (Gill Instruments Ltd)\r\n", "x") > 50
    assert sniff_gill_windsonic(b'"TOA5","a"\r\n"TIMESTAMP","RECORD","Temp"\r\n', "x") == 0
    assert sniff_gill_windsonic(b"SDR 120101000000 UTC-08\n", "x") == 0


def test_descriptor_is_the_paper_sa() -> None:
    desc = load_descriptor("gill-windsonic")
    assert desc.kind == "sonic_anemometer"
    assert (desc.make, desc.model, desc.name, desc.format) == (
        "Gill Instruments", "WindSonic", "SA", "gill_windsonic",
    )  # fmt: skip
    assert desc.specifications["averaging_s"] == 0.25
    assert desc.specifications["accuracy"] == {
        "wind_speed": "< 1.0% at 12 m/s",
        "wind_direction": "0.5° at 12 m/s",
    }
    assert desc.specifications["measurement_height_agl_m"] == 10.0
    assert desc.reader["uv_polarity"] == DEFAULT_UV_POLARITY
    assert desc.reader["north_offset_deg"] == 0
    assert desc.reader["output_rate_hz"] == 4
    assert desc.reader["utc_offset_h"] is None
    assert desc.qc["ok_statuses"] == ["00", "A"]


def test_descriptor_with_unknown_reader_key_is_rejected(tmp_path: Path) -> None:
    text = (
        Path(gw.__file__).resolve().parents[3] / "instruments" / "gill-windsonic.yaml"
    ).read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("north_offset_deg: 0.0", "north_ofset_deg: 0.0"), encoding="utf-8")
    path = write(tmp_path, [gill("Q,229,002.74,M,00,")])
    with pytest.raises(ConfigError, match="north_ofset_deg"):
        read_gill_windsonic(path, descriptor=bad, **UNTIMED)


# --------------------------------------------------------------------------- robustness


def _read_bytes(data: bytes, **options: object) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.txt"
        path.write_bytes(data)
        try:
            ds = read_gill_windsonic(path, **options)
        except WindvalError:
            return
        assert isinstance(ds, xr.Dataset)
        assert contract.validate(ds) == []


FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.binary(max_size=600))
def test_arbitrary_bytes_give_a_dataset_or_a_windval_error(data: bytes) -> None:
    _read_bytes(data)
    _read_bytes(data, **UNTIMED)


@FUZZ
@given(st.lists(st.text(alphabet='0123456789,.+-NANTS "\x02\x03', max_size=40), max_size=8))
def test_arbitrary_toa5_rows_give_a_dataset_or_a_windval_error(rows: list[str]) -> None:
    header = (
        '"TOA5","a","CR1000","1","o","p","s","t"\r\n"TIMESTAMP","RECORD","WS","WD","Diag"\r\n'
        '"TS","RN","m/s","Deg",""\r\n"","","Smp","Smp","Smp"\r\n'
    )
    data = (header + "\r\n".join(rows)).encode("latin-1")
    _read_bytes(data, utc_offset=0)
    _read_bytes(data, utc_offset=0, status_column="Diag")


def _sample_lines() -> list[bytes]:
    if CVAO.is_file():
        lines = CVAO.read_bytes().splitlines(keepends=True)
        return lines[:80] + lines[160:164] + lines[2380:2390]
    stamp = b"2017-08-30 00:00:02,UTC,2017-08-30T00:00:02.864523 "
    return [stamp + gill("Q,+002.58,+001.00,M,00,").encode() + b"\n"] * 80


MUTATION = st.tuples(st.integers(0, 10**6), st.integers(0, 10**6), st.binary(max_size=3))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(MUTATION, max_size=12), st.booleans())
def test_mutated_sample_lines_give_a_dataset_or_a_windval_error(
    mutations: list[tuple[int, int, bytes]], fast: bool
) -> None:
    lines = _sample_lines()
    for which, where, new in mutations:
        i = which % len(lines)
        line = lines[i]
        k = where % (len(line) + 1)
        lines[i] = line[:k] + new + line[k + (where % 3 == 0) :]
    old = gm.MIN_TEMPLATE_LINES
    gm.MIN_TEMPLATE_LINES = 16 if fast else 10**9
    try:
        _read_bytes(b"".join(lines))
        _read_bytes(b"".join(lines), utc_offset=0, **UNTIMED)
    finally:
        gm.MIN_TEMPLATE_LINES = old


@pytest.mark.parametrize(
    "damaged",
    [
        b"2017-08-30T00:0O:05.166992",  # a letter in the minutes: no longer a stamp at all
        b"2017-08-30T00:00:05.16X992",  # a letter in the fraction: fewer digits
    ],
)
def test_damaged_microsecond_host_stamp_is_dropped_and_counted(cvao, tmp_path, parse_path, damaged):
    # Line 2 of the CVAO day: "2017-08-30 00:00:04,UTC,2017-08-30T00:00:05.166992 <STX>Q,...".
    # Before, damage to the microsecond stamp fell back to the whole-second stamp (1.17 s
    # early), silently.
    data = CVAO.read_bytes()
    assert data.count(b"2017-08-30T00:00:05.166992") == 1
    path = tmp_path / "damaged.txt"
    path.write_bytes(data.replace(b"2017-08-30T00:00:05.166992", damaged, 1))
    ds = read_gill_windsonic(path)
    reasons = ds.attrs["windval_drop_reasons"]
    assert "damaged host time stamp" in reasons and "(first at line 2): 1" in reasons
    assert ds.sizes["time"] == cvao.sizes["time"] - 1 == 4412
    assert np.datetime64("2017-08-30T00:00:04", "ns") not in ds["time"].values
    kept = cvao.drop_sel(time=np.datetime64("2017-08-30T00:00:05.166992", "ns"))
    np.testing.assert_array_equal(ds["time"].values, kept["time"].values)
    np.testing.assert_array_equal(ds["wind_speed"].values, kept["wind_speed"].values)


@pytest.mark.parametrize("offset", [None, -4])
def test_host_prefix_with_a_damaged_zone_token_is_dropped_and_counted(
    cvao, tmp_path, parse_path, offset
):
    # Line 1001 of the CVAO day: "2017-08-30 00:38:10,UTC,2017-08-30T00:38:11.687641 ...".
    # Before, one damaged UTC token made the whole file "carry no time zone" (refused), and
    # with an offset of -4 h that one line was placed at 04:38:11, 1.6 h after the real end.
    data = CVAO.read_bytes().split(b"\n")
    assert data[1000].startswith(b"2017-08-30 00:38:10,UTC,2017-08-30T00:38:11.687641 ")
    data[1000] = data[1000].replace(b",UTC,", b",UXC,")
    path = tmp_path / "damaged-zone.txt"
    path.write_bytes(b"\n".join(data))
    ds = read_gill_windsonic(path, **({} if offset is None else {"utc_offset": offset}))
    reasons = ds.attrs["windval_drop_reasons"]
    assert "damaged host time stamp (no time zone" in reasons
    assert "(first at line 1001): 1" in reasons
    kept = cvao.drop_sel(time=np.datetime64("2017-08-30T00:38:11.687641", "ns"))
    np.testing.assert_array_equal(ds["time"].values, kept["time"].values)
    np.testing.assert_array_equal(ds["wind_speed"].values, kept["wind_speed"].values)
    assert ds.attrs["windval_records_dropped"] == cvao.attrs["windval_records_dropped"] + 1
    assert ds["time"].values[-1] == cvao["time"].values[-1]  # nothing hours late
