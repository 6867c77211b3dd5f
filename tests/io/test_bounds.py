"""Damaged input (issue 15): plausibility bounds, empty outputs, non-regular files.

Each test damages a real sample the way the reviewer did and checks the value against the
undamaged read of the same record (the oracle) and the descriptor's bounds.
"""

from __future__ import annotations

import os
import re
import threading
from pathlib import Path

import numpy as np
import pytest

from windval.api import open_dataset
from windval.cli import main
from windval.config.instruments import load_descriptor
from windval.contract.qc import qc_mask
from windval.errors import DataError, FormatError
from windval.io.bounds import BOUNDS_FLAG, bound_streams, era
from windval.io.common import as_ns, read_bytes
from windval.io.registry import read

GILL = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt"
MINI = "asc_sodar/asc_minisodar_realtime_WHPS_20140302_0015-0030.txt"
SDR = "asc_sodar/valcex_primet_test_reduced.sdr"
CSV = "uas/crowe2020_solo_sonic/data_032620-concat-solo.csv"


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("latin-1"))
    return path


def _lines(samples: Path, name: str) -> list[str]:
    return (samples / name).read_bytes().decode("latin-1").splitlines()


def test_gill_speeds_times_1000_are_blanked_and_flagged(samples, tmp_path):
    lines = _lines(samples, GILL)
    damaged = list(lines)
    for i in (10, 11, 12):  # "Q,+002.58,+001.00,M,00," -> U and V x 1000: "Q,+2580.0,+1000.0"
        damaged[i] = re.sub(
            r"Q,([+-])\d(\d)(\d)\.(\d)(\d),([+-])\d(\d)(\d)\.(\d)(\d),",
            r"Q,\g<1>\g<2>\g<3>\g<4>\g<5>.0,\g<6>\g<7>\g<8>\g<9>\g<10>.0,",
            damaged[i],
        )
        assert damaged[i] != lines[i]
    good = open_dataset(samples / GILL)
    ds = open_dataset(_write(tmp_path, "gill.txt", "\n".join(damaged) + "\n"))
    assert ds.sizes["time"] == good.sizes["time"]  # every record kept
    limit = load_descriptor("gill-windsonic").bounds.wind_speed_m_s[1]
    speed = ds["wind_speed"].values
    assert np.nanmax(speed) <= limit
    bad = qc_mask(ds, "wind_speed", [BOUNDS_FLAG]).values
    assert bad.sum() == 3
    # the three damaged records: speed 1000 x the undamaged one (> 60 m/s), now NaN
    assert (good["wind_speed"].values[bad] * 1000 > limit).all()
    assert np.isnan(speed[bad]).all() and np.isnan(ds["eastward_wind"].values[bad]).all()
    np.testing.assert_array_equal(speed[~bad], good["wind_speed"].values[~bad])
    assert "outside_physical_bounds" in ds.attrs["windval_notes"] or BOUNDS_FLAG in str(
        ds.attrs.get("windval_notes")
    )
    assert ds.attrs["windval_records_flagged"] >= 3


def test_gill_bit_flipped_date_in_2117_is_dropped_and_counted(samples, tmp_path):
    lines = _lines(samples, GILL)
    damaged = list(lines)
    damaged[20] = damaged[20].replace("2017-", "2117-")
    good = open_dataset(samples / GILL)
    ds = open_dataset(_write(tmp_path, "gill.txt", "\n".join(damaged) + "\n"))
    assert ds.sizes["time"] == good.sizes["time"] - 1
    assert ds["time"].values.max() == good["time"].values.max()  # 2017, no 2117
    assert "outside the instrument's era (2000-" in ds.attrs["windval_drop_reasons"]


def test_minisodar_negated_speeds_are_flagged(samples, tmp_path):
    text = (samples / MINI).read_bytes().decode("latin-1")
    # the 50 m gate's SPD 2.01 and the 40 m gate's 0.76 negated
    damaged = text.replace("  50   2.01 ", "  50  -2.01 ").replace("  40   0.76 ", "  40  -0.76 ")
    assert damaged != text
    good = open_dataset(samples / MINI, utc_offset=-5)
    ds = open_dataset(_write(tmp_path, "mini.txt", damaged), utc_offset=-5)
    bad = qc_mask(ds, "wind_speed", [BOUNDS_FLAG]).values
    assert bad.sum() == 2
    np.testing.assert_allclose(sorted(good["wind_speed"].values[bad]), [0.76, 2.01])
    assert np.isnan(ds["wind_speed"].values[bad]).all()
    assert (ds["wind_speed"].values[~bad & np.isfinite(ds["wind_speed"].values)] >= 0).all()


def test_minisodar_year_9999_is_dropped_never_wrapped(samples, tmp_path):
    text = (samples / MINI).read_bytes().decode("latin-1")
    damaged = text.replace("03/02/2014 00:30:00", "03/02/9999 00:30:00", 1)
    path = _write(tmp_path, "mini.txt", damaged)
    with pytest.raises(DataError, match="invalid averaging period"):
        open_dataset(path, utc_offset=-5)  # the one record is gone: no 1815 record
    assert main(["convert", str(path), "--utc-offset", "-5", "-o", str(tmp_path / "o.nc")]) == 2
    assert not (tmp_path / "o.nc").exists()


def test_as_ns_never_wraps():
    t = np.array(["2014-03-02T00:15", "9999-12-31T00:00", "NaT"], dtype="datetime64[s]")
    out = as_ns(t)
    assert out[0] == np.datetime64("2014-03-02T00:15", "ns")
    assert np.isnat(out[1]) and np.isnat(out[2])  # plain astype gives 1816-03-29 for [1]
    assert t[1].astype("datetime64[ns]").astype("datetime64[Y]").astype(int) + 1970 < 1900


def test_csv_log_year_9999_is_not_1815(samples, tmp_path):
    lines = _lines(samples, CSV)
    damaged = list(lines)
    damaged[5] = damaged[5].replace("2020-", "9999-", 1)
    good = read(samples / CSV)
    streams = read(_write(tmp_path, "log.csv", "\n".join(damaged) + "\n"))
    att = streams.streams["attitude"]
    assert att.index.min() == good.streams["attitude"].index.min()  # 2020, not 1815
    assert len(att) == len(good.streams["attitude"]) - 1
    # every stamp in 9999: no time left, an error (before: a whole flight in 1815)
    every = [lines[0]] + [line.replace("2020-", "9999-", 1) for line in lines[1:]]
    path = _write(tmp_path, "all.csv", "\n".join(every) + "\n")
    with pytest.raises(DataError):
        read(path)
    assert main(["convert", str(path), "-o", str(tmp_path / "o.nc")]) == 2


def test_csv_log_mixed_time_zones_are_no_internal_error(samples, tmp_path, capsys):
    lines = _lines(samples, CSV)
    damaged = list(lines)
    # a naive stamp, and one whose zone lost its minutes ("+05"): pandas sees mixed zones
    damaged[3] = damaged[3].replace("+00:00", "", 1)
    damaged[4] = damaged[4].replace("+00:00", "+05", 1)
    path = _write(tmp_path, "log.csv", "\n".join(damaged) + "\n")
    for command in (["info"], ["convert", "-o", str(tmp_path / "a.nc")]):
        assert main([*command, str(path)]) == 2  # the naive stamp needs --utc-offset
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    state = open_dataset(path, utc_offset=0)  # with it, the "+05" cell alone is unreadable
    good = open_dataset(samples / CSV)
    assert state.attrs["windval_records_dropped"] == good.attrs["windval_records_dropped"] + 1


def test_attitude_beyond_physical_limits_is_dropped_and_counted(samples, tmp_path):
    lines = _lines(samples, CSV)
    header = lines[0].split(",")
    roll, pitch = header.index("solo_roll"), header.index("solo_pitch")
    damaged = list(lines)
    for i, (col, value) in enumerate([(roll, "1e308"), (pitch, "8760"), (pitch, "-95")], 10):
        cells = damaged[i].split(",")
        cells[col] = value
        damaged[i] = ",".join(cells)
    cells = damaged[20].split(",")
    cells[roll] = "175"  # upside down: possible (the crash of a real tlog sample), kept
    damaged[20] = ",".join(cells)
    good = read(samples / CSV)
    streams = read(_write(tmp_path, "log.csv", "\n".join(damaged) + "\n"))
    att, ref = streams.streams["attitude"], good.streams["attitude"]
    assert len(att) == len(ref) - 3
    assert att["roll"].abs().max() == 175 and att["pitch"].abs().max() <= 90
    reason = "attitude: roll beyond ±180 deg, pitch beyond ±90 deg, or not finite"
    assert streams.report.dropped[reason] == 3
    assert "attitude: 1 sample(s) with |roll| over 90 deg (upside down) kept" in (
        streams.report.notes
    )
    state = open_dataset(_write(tmp_path, "log2.csv", "\n".join(damaged) + "\n"))
    assert float(np.nanmax(np.abs(state["platform_pitch"].values))) <= 90


def test_bound_streams_leaves_a_sane_log_alone(samples):
    streams = read(samples / CSV)
    before = len(streams.streams["attitude"])
    assert len(bound_streams(streams).streams["attitude"]) == before


def test_sdr_with_every_value_damaged_is_an_error_unless_allowed(samples, tmp_path):
    text = (samples / SDR).read_bytes().decode("latin-1")
    lines = text.splitlines()
    good = open_dataset(samples / SDR)
    assert np.isfinite(good["wind_speed"].values).any()
    # every value of a data row (all rows but the SDR header and the H heights) x 1000

    def scaled(m: re.Match[str]) -> str:
        return f"{float(m.group()) * 1000:g}".rjust(len(m.group()))

    out = []
    for line in lines:
        if line[:3] not in ("SDR", "H  "):
            line = line[:3] + re.sub(r" *\S+", scaled, line[3:])
        out.append(line)
    path = _write(tmp_path, "0101.sdr", "\n".join(out) + "\n")
    with pytest.raises(DataError, match="no valid wind_speed"):
        open_dataset(path)
    ds = open_dataset(path, allow_empty=True)
    assert "allow_empty" in ds.attrs["windval_notes"]
    target = tmp_path / "o.nc"
    assert main(["convert", str(path), "-o", str(target)]) == 2
    assert not target.exists()
    assert main(["convert", str(path), "--allow-empty", "-o", str(target)]) == 0
    assert target.exists()


def test_era_upper_year_is_next_year():
    import datetime as dt

    bounds = load_descriptor("asc-minisodar").bounds
    lo, hi = era(bounds, today=dt.date(2026, 12, 23))
    assert lo == np.datetime64("1990-01-01", "ns") and hi == np.datetime64("2028-01-01", "ns")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.sdr"
    os.mkfifo(fifo)
    result: list[object] = []

    def attempt() -> None:
        for call in (lambda: read_bytes(fifo), lambda: read(fifo), lambda: open_dataset(fifo)):
            try:
                call()
            except FormatError as exc:
                result.append(str(exc))

    worker = threading.Thread(target=attempt, daemon=True)
    worker.start()
    worker.join(10)
    if worker.is_alive():  # the old code blocks here: unblock it by opening the write end
        with open(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK), "wb"):
            pass
        worker.join(10)
        pytest.fail("reading a FIFO blocked")
    assert len(result) == 3 and all("FIFO" in r for r in result)
    for command in (
        ["info"],
        ["convert", "-o", str(tmp_path / "a.nc")],
        ["estimate", "-o", str(tmp_path / "b.nc")],
    ):
        assert main([*command, str(fifo)]) == 2


def test_a_symlink_loop_is_one_error_line(tmp_path, capsys):
    loop = tmp_path / "loop.sdr"
    os.symlink(loop, loop)
    for command in (
        ["info"],
        ["convert", "-o", str(tmp_path / "a.nc")],
        ["estimate", "-o", str(tmp_path / "b.nc")],
    ):
        assert main([*command, str(loop)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "symbolic links" in err[0], err
