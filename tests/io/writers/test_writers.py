"""Round trips of the ground-format writers through windval's readers.

Independent oracles: the Gill manual's checksum vectors, the real sample files' layouts
(the writers' output must look like them, line for line), and values chosen here.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from windval.io.ground.asc_sdr import read_asc_sdr
from windval.io.ground.gill_windsonic import read_gill_windsonic
from windval.io.ground.remtech_dat import read_remtech_dat
from windval.io.registry import sniff_format
from windval.io.writers.asc_sdr import header_line, write_asc_sdr
from windval.io.writers.gill_windsonic import polar_message, write_gill_windsonic
from windval.io.writers.remtech_dat import RemtechBlock, write_remtech_dat

# --------------------------------------------------------------------------- Gill


@pytest.mark.parametrize(
    ("direction", "speed", "status", "text"),
    [
        (229, 2.74, "00", "Q,229,002.74,M,00,\x0316"),  # Gill manual example
        (None, 0.04, "00", "Q,,000.04,M,00,\x032A"),  # manual: low wind, CSV mode
        (156, 0.05, "00", "Q,156,000.05,M,00,\x0319"),  # manual
        (None, None, "04", "Q,,,M,04,\x0334"),  # manual's failed reading (true checksum 34)
    ],
)
def test_polar_messages_match_the_manual(direction, speed, status, text):
    assert polar_message(direction, speed, status) == "\x02" + text


def _gill_file(tmp_path, speed, direction, status, keep=None):
    t0 = np.datetime64("2018-06-05T17:00:00.000000")
    host = t0 + (np.arange(speed.size) * 250_000 + 13_000).astype("timedelta64[us]")
    path = write_gill_windsonic(tmp_path / "sonic.txt", host, direction, speed, status, keep=keep)
    return path, host


def test_gill_round_trip_with_failures_low_wind_and_truncated_lines(tmp_path):
    speed = np.array([2.74, 0.04, np.nan, 12.0, 3.333, 5.0])
    direction = np.array([229.0, np.nan, np.nan, 359.6, 10.4, 90.0])
    status = np.array(["00", "00", "04", "00", "00", "00"])
    keep = np.array([0, 0, 0, 0, 0, 9])  # the last line is cut after 9 characters
    path, host = _gill_file(tmp_path, speed, direction, status, keep)
    assert sniff_format(path) == "gill_windsonic"
    ds = read_gill_windsonic(path)
    assert ds.sizes["time"] == 5
    assert ds.attrs["windval_records_dropped"] == 1
    assert np.array_equal(ds["time"].values, host[:5].astype("datetime64[ns]"))
    assert ds["sensor_status"].values.tolist() == ["00", "00", "04", "00", "00"]
    sp = ds["wind_speed"].values
    assert sp[[0, 1, 3, 4]] == pytest.approx([2.74, 0.04, 12.0, 3.33])
    assert np.isnan(sp[2])
    d = ds["wind_from_direction"].values
    assert d[[0, 3, 4]] == pytest.approx([229.0, 0.0, 10.0])
    assert np.isnan(d[1])  # no direction below the low-wind threshold


def test_gill_lines_look_like_the_real_host_logged_file(tmp_path, samples):
    path, _ = _gill_file(tmp_path, np.array([2.5]), np.array([300.0]), np.array(["00"]))
    ours = path.read_bytes().split(b" ", 2)
    real = (samples / "gill_windsonic" / "ncas_cvao_sonic_2017-08-30.txt").read_bytes()
    first = real.split(b"\n", 1)[0].split(b" ", 2)
    # 'YYYY-MM-DD hh:mm:ss,UTC,ISO' then the STX message, like the NCAS host log
    assert len(ours[1]) == len(first[1])
    assert ours[1][8:13] == first[1][8:13] == b",UTC,"
    assert ours[2][:3] == first[2][:3] == b"\x02Q,"


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    speeds=st.lists(st.floats(0.05, 60.0), min_size=1, max_size=30),
    directions=st.lists(st.floats(0.0, 359.49), min_size=30, max_size=30),
)
def test_gill_writer_reader_property(tmp_path, speeds, directions):
    speed = np.round(np.array(speeds), 2)
    direction = np.array(directions[: speed.size])
    path, _ = _gill_file(tmp_path, speed, direction, np.full(speed.size, "00"))
    ds = read_gill_windsonic(path)
    assert ds["wind_speed"].values == pytest.approx(speed, abs=1e-9)
    assert ds["wind_from_direction"].values == pytest.approx(np.round(direction) % 360, abs=1e-9)


# --------------------------------------------------------------------------- Remtech


def _remtech_blocks(n: int = 3) -> list[RemtechBlock]:
    alt = np.arange(200.0, 0.0, -10.0)
    blocks = []
    for i in range(n):
        speed = 250.0 + 10.0 * np.arange(alt.size) + i
        speed[0] = np.nan  # top gate failed
        body = {
            "ALT": alt,
            "CT": np.full(alt.size, 120.0),
            "SPEED": speed,
            "DIR": np.full(alt.size, 300.0 + i),
            "W": np.full(alt.size, -3.0),
            "SW": np.full(alt.size, 20.0),
            "SU": np.full(alt.size, 40.0),
            "SV": np.full(alt.size, 45.0),
            "ETAM": np.zeros(alt.size),
        }
        header = {"VAL1": 80, "VAL2": 82, "VAL3": 90, "NOIS1": 4000 + i, "SNR1": 139, "SOFTW": 9065}
        t = np.datetime64("2018-06-05T13:05") + np.timedelta64(5 * i, "m")
        gps = (37.197, -80.578, 0.0, 0.0, 0.0, 31.0, 943.0, 28.0, 55.0)
        blocks.append(RemtechBlock(t, 1 + i, header, body, gps))
    return blocks


def test_remtech_round_trip(tmp_path):
    path = write_remtech_dat(tmp_path / "20180605.dat", _remtech_blocks())
    assert sniff_format(path) == "remtech_dat"
    ds = read_remtech_dat(path, utc_offset=-4)
    assert ds["time"].values[0] == np.datetime64("2018-06-05T17:05")
    assert ds.sizes == {"time": 3, "height": 20, "beam": 4}
    sp = ds["wind_speed"].sel(height=10.0).values
    assert sp == pytest.approx([4.40, 4.41, 4.42])  # cm/s -> m/s; 250 + 10*19 + i cm/s
    assert np.isnan(ds["wind_speed"].sel(height=200.0).values).all()
    assert ds["wind_from_direction"].sel(height=50.0).values == pytest.approx([300, 301, 302])
    assert ds["upward_air_velocity"].values == pytest.approx(-0.03)
    assert ds["beam_noise"].sel(beam=1).values == pytest.approx([4000, 4001, 4002])
    assert ds["latitude"].values == pytest.approx(37.197)


def test_remtech_blocks_look_like_the_real_file(tmp_path, samples):
    path = write_remtech_dat(tmp_path / "20180605.dat", _remtech_blocks(1))
    ours = path.read_text().splitlines()
    real = (samples / "remtech_sodar" / "niwe_20231207.dat").read_text().splitlines()
    # same labels at the same columns, same blank-line rhythm up to the body
    for a, b in zip(ours[:16], real[:16], strict=True):
        if not any(ch.isdigit() for ch in b):
            assert a == b
        else:
            assert len(a.rstrip()) == len(b.rstrip())


# --------------------------------------------------------------------------- ASC


def _asc_file(tmp_path, n=2):
    heights = np.array([30.0, 35.0, 40.0, 45.0, 425.0, 435.0])  # 4 gates + 2 noise gates
    g = heights.size
    rows = {}
    rng = np.random.default_rng(0)
    for b in (1, 2, 3):
        rows[f"P {b}"] = np.round(rng.uniform(40, 100, (n, g)))
        rows[f"VR{b}"] = np.round(rng.uniform(-2, 2, (n, g)), 2)
        vc = rows[f"VR{b}"].copy()
        vc[:, 3:] = np.nan
        rows[f"VC{b}"] = vc
        rows[f"SN{b}"] = np.round(rng.uniform(-5, 40, (n, g)))
        rows[f"ER{b}"] = np.array([["0", "04000", "0", "04024", "", ""]] * n)
    u = np.round(rng.uniform(-5, 5, (n, g)), 2)
    v = np.round(rng.uniform(-5, 5, (n, g)), 2)
    u[:, 3:] = v[:, 3:] = np.nan
    speed, direction = np.hypot(u, v), np.degrees(np.arctan2(-u, -v)) % 360
    rows.update(
        {"VCU": u, "VCV": v, "VCW": np.zeros((n, g)), "VCL": speed, "DCL": np.round(direction)}
    )
    header = {
        "AVE": [30],
        "MIN": [30],
        "MAX": [410],
        "NOI": [420],
        "STP": [5],
        "AZI": [317, 47, 0],
        "ZEN": [15.52, 15.52, 0],
        "SCL": [-10],
    }
    times = [np.datetime64("2018-06-05T13:00:30") + np.timedelta64(30 * i, "s") for i in range(n)]
    path = write_asc_sdr(tmp_path / "0605.sdr", times, -4, header, heights, rows)
    return path, rows


def test_asc_round_trip(tmp_path):
    path, rows = _asc_file(tmp_path)
    assert sniff_format(path) == "asc_sdr"
    ds = read_asc_sdr(path)
    assert ds["time"].values[0] == np.datetime64("2018-06-05T17:00:30")
    assert ds["height"].values.tolist() == [30.0, 35.0, 40.0, 45.0]  # noise gates not on it
    assert np.allclose(ds["eastward_wind"].values[:, :3], rows["VCU"][:, :3])
    assert np.isnan(ds["eastward_wind"].values[:, 3]).all()
    assert np.allclose(ds["wind_speed"].values[:, :3], np.round(rows["VCL"][:, :3], 1))
    snr = ds["signal_to_noise_ratio"].values
    assert np.allclose(snr[0], rows["SN1"][:, :4])
    # radials: the file is positive toward the antenna, the dataset away from it
    assert np.allclose(
        ds["radial_velocity_of_scatterers_away_from_instrument_raw"].values[1], -rows["VR2"][:, :4]
    )
    assert ds["error_code_text"].values[0, 0].tolist() == ["0", "04000", "0", "04024"]
    assert ds["beam_zenith"].values.tolist() == [15.52, 15.52, 0.0]


def test_asc_header_keys_are_six_character_fields(samples):
    real = (samples / "asc_sodar" / "valcex_mcrae_20120101_first24records.sdr").open().readline()
    ours = header_line(
        np.datetime64("2012-01-01T00:00:00"),
        -8,
        {"AVE": [300], "MIN": [10], "MAX": [400], "NOI": [440], "STP": [10]},
        "3.1.3.1",
    )
    assert real.startswith(ours.removesuffix(" SVS 3.1.3.1"))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(values=st.lists(st.one_of(st.none(), st.floats(-99.99, 999.99)), min_size=6, max_size=6))
@example(values=[0.005, -0.005, 0.015, None, 999.99, -99.99])
def test_asc_fields_round_trip_property(tmp_path, values):
    heights = np.array([30.0, 35.0, 40.0, 45.0, 50.0, 55.0])
    arr = np.array([[np.nan if v is None else v for v in values]])
    header = {"AVE": [30], "NOI": [1000], "STP": [5]}
    path = write_asc_sdr(
        tmp_path / "p.sdr",
        [np.datetime64("2018-06-05T13:00:30")],
        -4,
        header,
        heights,
        {"VCU": arr},
    )
    ds = read_asc_sdr(path)
    got = ds["eastward_wind"].values[0]
    # the file holds two decimals, correctly rounded (np.round(0.005, 2) is 0.0, the text 0.01)
    want = np.array([float(f"{v:.2f}") for v in arr[0]])
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.allclose(got[~np.isnan(got)], want[~np.isnan(want)], atol=1e-9)
