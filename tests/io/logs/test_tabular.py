"""Tests of the tabular UAS reader (windval.io.uas_csv): Crowe 2020 files, synthetic CSVs."""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import windval
from tests.conftest import SAMPLES
from windval.errors import ConfigError, DataError, FormatError, WindvalError
from windval.io.logs.streams import UasStreams
from windval.io.logs.tabular import PRESETS, csv_streams, sniff_uas_csv

CROWE = SAMPLES / "uas" / "crowe2020_solo_sonic"
MARCH_SOLO = CROWE / "data_032620-concat-solo.csv"
MARCH_MAV = CROWE / "data_032620-concat-mav.csv"
JUNE_SOLO = CROWE / "drone_and_sonic_data_060320-concat-solo.csv"
LF_SOLO = CROWE / "data_LF-concatenated_solo-sonic.csv"
SONIC_ONLY = CROWE / "data_LF-truncated_sonic.csv"


def _need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"real sample not found: {path} (../shared/samples)")
    return path


@pytest.fixture(scope="module")
def march() -> UasStreams:
    return csv_streams(_need(MARCH_SOLO))


def test_march_solo_rows_times_values(march):
    att = march.streams["attitude"]
    assert len(att) == 2428
    # The file's stamps carry +00:00: UTC, 17:56:05 to 18:48:06 (SOURCES.md says 17:56-18:48).
    assert att.index[0] == np.datetime64("2020-03-26T17:56:05")
    assert att.index[-1] == np.datetime64("2020-03-26T18:48:06")
    assert att["roll"].iloc[0] == 1.26 and att["pitch"].iloc[0] == 1.61
    assert list(att.columns) == ["roll", "pitch"]  # no yaw in these exports
    ref = march.native["reference"]
    assert ref["wind_speed"].iloc[0] == pytest.approx(3.7134735443745535)
    assert ref["wind_from_direction"].iloc[0] == pytest.approx(125.63206252477279)
    assert ref["solo_tilt"].iloc[0] == pytest.approx(2.0443292564650544)
    assert "preset crowe2020_solo" in " ".join(march.report.notes)
    assert march.report.records_dropped == 0
    assert "ISO 8601" in march.time_attrs["time_reference"]


def test_march_mav_preset_and_identical_columns():
    s = csv_streams(_need(MARCH_MAV), preset="crowe2020_mav")
    assert s.streams["attitude"]["roll"].iloc[0] == pytest.approx(1.1539562360294036)
    assert "columns identical in every row: mav_acc_y = mav_acc_z" in s.report.notes


def test_june_file_needs_utc_offset_and_flags_acc_bug():
    with pytest.raises(DataError, match="no time zone"):
        csv_streams(_need(JUNE_SOLO))
    s = csv_streams(JUNE_SOLO, utc_offset=0)
    att = s.streams["attitude"]
    assert len(att) == 2300
    assert att.index[0] == np.datetime64("2020-06-02T19:36:45")
    ref = s.native["reference"]
    assert ref["wind_speed"].iloc[0] == pytest.approx(1.9762085181171876)  # solo_wind = sonic
    assert "columns identical in every row: solo_acc_x = solo_acc_y = solo_acc_z" in s.report.notes
    s4 = csv_streams(JUNE_SOLO, utc_offset=-4)  # EDT: local = UTC - 4 h
    assert s4.streams["attitude"].index[0] == np.datetime64("2020-06-02T23:36:45")


def test_index_only_file_needs_start_time_and_rate():
    with pytest.raises(DataError, match="start_time"):
        csv_streams(_need(LF_SOLO))
    with pytest.raises(DataError, match="sample_rate_hz"):
        csv_streams(LF_SOLO, start_time="2020-03-26T17:59:07Z")
    s = csv_streams(LF_SOLO, start_time="2020-03-26T17:59:07Z", sample_rate_hz=1.0)
    att = s.streams["attitude"]
    assert len(att) == 2221
    assert att.index[0] == np.datetime64("2020-03-26T17:59:07")
    assert att.index[-1] == np.datetime64("2020-03-26T17:59:07") + np.timedelta64(2220, "s")
    assert att["roll"].iloc[0] == 2.52
    assert s.native["reference"]["wind_speed"].iloc[0] == pytest.approx(4.89150554408182)
    assert "index" not in s.native["reference"]


def test_sonic_only_file_is_not_a_uas_file():
    with pytest.raises(ConfigError, match="no column mapping"):
        csv_streams(_need(SONIC_ONLY))
    assert sniff_uas_csv(SONIC_ONLY.read_bytes()[:4096], "x") == 0


def test_sniffer_scores():
    assert sniff_uas_csv(_need(MARCH_SOLO).read_bytes()[:4096], "x") == 60
    assert sniff_uas_csv(b"t,ROLL,Pitch,x\n1,2,3,4\n", "x") == 30
    assert sniff_uas_csv(b"a,b,c\n1,2,3\n", "x") == 0
    assert sniff_uas_csv(b"\x00\xff\xfe", "x") == 0
    assert windval.sniff_format(MARCH_SOLO) == "uas_csv"


def test_open_dataset_crowe():
    ds = windval.open_dataset(_need(MARCH_SOLO), rate_hz=1.0)
    assert "platform_yaw" not in ds  # the Crowe files carry no heading
    assert ds.sizes["time"] >= 2428
    assert float(ds["platform_roll"].isel(time=0)) == pytest.approx(1.26)


def test_assumed_heading_gives_the_authors_own_solo_direction():
    """heading_deg=0: the tilt azimuth is the authors' ``solo_wind_dir`` (their oracle)."""
    from windval.uas.baselines import tilt_method

    s = csv_streams(_need(MARCH_SOLO), heading_deg=0)
    att = s.streams["attitude"]
    assert (att["yaw"] == 0.0).all()
    assert any("heading assumed 0 deg" in n and "not measured" in n for n in s.report.notes)
    est = tilt_method(
        np.arange(len(att), dtype=float),
        np.radians(att["roll"].to_numpy()),
        np.radians(att["pitch"].to_numpy()),
        np.radians(att["yaw"].to_numpy()),
        curve="linear",
        a=50.0,
    )
    theirs = s.native["reference"]["solo_wind_dir"].to_numpy()
    ok = np.isfinite(theirs) & np.isfinite(est.wind_from_direction)
    diff = (est.wind_from_direction[ok] - theirs[ok] + 180.0) % 360.0 - 180.0
    assert ok.sum() > 2000 and np.mean(np.abs(diff) < 1.0) > 0.9


@pytest.mark.parametrize("value", ["north", float("nan"), float("inf"), True])
def test_assumed_heading_must_be_a_number(value):
    with pytest.raises(ConfigError, match="heading_deg must be a"):
        csv_streams(_need(MARCH_SOLO), heading_deg=value)


def test_assumed_heading_is_refused_when_the_log_has_one():
    text = "time,roll,pitch,yaw\n2021-07-01T10:00:00Z,1,2,3\n2021-07-01T10:00:01Z,1,2,3\n"
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "f.csv"
        path.write_text(text)
        with pytest.raises(ConfigError, match="without a heading"):
            csv_streams(path, heading_deg=90)


# ---------------------------------------------------------------------------------------
# Synthetic CSVs
# ---------------------------------------------------------------------------------------

DEG = 57.29577951308232
MESSY = """time,roll_rad,pitch_rad,yaw,sonic,comment
2021-07-01T10:00:00Z,0.1,0.2,350,3.0,ok
2021-07-01T10:00:01Z,abc,0.2,10,3.1,bad roll
not-a-time,0.1,0.2,10,3.2,bad time
2021-07-01T10:00:03Z,0.1,0.2
2021-07-01T10:00:02Z,0.1,0.2,370,,empty sonic
2021-07-01T10:00:02Z,0.3,0.2,10,3.3,repeated

"""
MAPPING = {
    "attitude.roll": {"column": "roll_rad", "scale": DEG},
    "attitude.pitch": {"column": "pitch_rad", "scale": DEG},
    "attitude.yaw": "yaw",
    "reference.wind_speed": "sonic",
}


def test_bad_rows_dropped_and_counted_with_lines(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text(MESSY)
    s = csv_streams(p, columns=MAPPING)
    att = s.streams["attitude"]
    assert list(att.index) == [
        pd.Timestamp("2021-07-01T10:00:00"),
        pd.Timestamp("2021-07-01T10:00:02"),
    ]
    np.testing.assert_allclose(att["roll"], [0.1 * DEG, 0.1 * DEG])
    np.testing.assert_allclose(att["yaw"], [350.0, 10.0])  # 370 wrapped to [0, 360)
    ref = s.native["reference"]
    assert np.isnan(ref["wind_speed"].iloc[1])  # an empty cell is missing, not an error
    assert list(ref["comment"]) == ["ok", "empty sonic"]  # text column kept
    rep = s.report
    assert rep.dropped["unparseable number in column 'roll_rad'"] == 1
    assert rep.first_line["unparseable number in column 'roll_rad'"] == 3
    assert rep.first_line["unparseable time"] == 4
    assert rep.first_line["wrong number of fields"] == 5
    assert rep.first_line["repeated time stamp (first row kept)"] == 7
    assert rep.records_dropped == 4 and rep.records_read == 2


def test_mapping_yaml_file_and_errors(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text(MESSY)
    good = tmp_path / "map.yaml"
    good.write_text(
        "columns:\n  attitude.roll: {column: roll_rad, scale: 57.29577951308232}\n"
        "  attitude.pitch: pitch_rad\ntime_column: time\n"
    )
    s = csv_streams(p, mapping=good)
    assert s.streams["attitude"]["pitch"].iloc[0] == pytest.approx(0.2)
    bad = tmp_path / "bad.yaml"
    bad.write_text("columns:\n  attitude.roll: roll_rad\ntime_colum: time\n")
    with pytest.raises(ConfigError) as info:
        csv_streams(p, mapping=bad)
    assert info.value.line == 3
    with pytest.raises(ConfigError, match="unknown mapping target"):
        csv_streams(p, columns={"attitude.rol": "roll_rad"})
    with pytest.raises(ConfigError, match="not in the file"):
        csv_streams(p, columns={"attitude.roll": "nope"})
    with pytest.raises(ConfigError, match="unknown preset"):
        csv_streams(p, preset="nope")
    with pytest.raises(DataError, match="no attitude column"):
        csv_streams(p, columns={"velocity.vn": "sonic"})
    with pytest.raises(ConfigError, match="unknown option"):
        csv_streams(p, columns=MAPPING, rate_hz=3)


def test_time_formats(tmp_path):
    p = tmp_path / "u.csv"
    p.write_text("t,roll,pitch\n1593597600,1,2\n1593597601.5,3,4\n")
    s = csv_streams(p, time_column="t", time_format="unix")
    assert list(s.streams["attitude"].index) == [
        pd.Timestamp("2020-07-01T10:00:00"),
        pd.Timestamp("2020-07-01T10:00:01.5"),
    ]
    assert "guessed" in " ".join(s.report.notes)
    q = tmp_path / "l.csv"
    q.write_text("when;roll;pitch\n01/07/2020 06:00:00;1;2\n")
    s = csv_streams(q, time_column="when", time_format="%d/%m/%Y %H:%M:%S", utc_offset="UTC-04")
    assert s.streams["attitude"].index[0] == pd.Timestamp("2020-07-01T10:00:00")
    e = tmp_path / "e.csv"
    e.write_text("sec,roll,pitch\n0,1,2\n0.5,1,2\n")
    s = csv_streams(e, time_column="sec", time_format="elapsed_s", start_time="2020-07-01T10:00Z")
    assert s.streams["attitude"].index[1] == pd.Timestamp("2020-07-01T10:00:00.5")


def test_far_outlier_time_is_dropped(tmp_path):
    rows = "\n".join(f"2021-07-01T10:00:{i:02d}Z,1,2" for i in range(30))
    p = tmp_path / "o.csv"
    p.write_text("datetime,roll,pitch\n" + rows + "\n2121-07-01T10:00:00Z,1,2\n")
    s = csv_streams(p)
    assert len(s.streams["attitude"]) == 30
    assert s.report.dropped["time far outside the file's time span"] == 1


def test_empty_and_header_only(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("")
    with pytest.raises(FormatError, match="empty"):
        csv_streams(p, columns=MAPPING)
    p.write_text("time,roll,pitch\n")
    with pytest.raises(DataError, match="no data row"):
        csv_streams(p)


@settings(max_examples=60, deadline=None)
@given(st.text(alphabet=st.sampled_from(list('0123456789.,-:TZ+e \n\r"ab;')), max_size=400))
def test_arbitrary_text(text):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "x.csv"
        p.write_text("datetime,roll,pitch\n" + text)
        try:
            s = csv_streams(p, utc_offset=0)
        except WindvalError:
            return
        assert isinstance(s, UasStreams)
        assert s.streams["attitude"].index.is_unique


@settings(max_examples=40, deadline=None)
@given(st.binary(max_size=2000))
def test_arbitrary_bytes(data):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "x.csv"
        p.write_bytes(data)
        for kwargs in ({}, {"preset": "crowe2020_solo"}):
            with contextlib.suppress(WindvalError):
                csv_streams(p, **kwargs)


def test_presets_documented():
    assert set(PRESETS) == {"crowe2020_solo", "crowe2020_mav"}
    for preset in PRESETS.values():
        assert "Crowe" in preset["source"] and preset["notes"]
