"""Time stamps written into outputs honour SOURCE_DATE_EPOCH: the same input, the same bytes."""

from __future__ import annotations

import time

import pytest

from windval.cli import main
from windval.contract.attrs import now_utc

GILL = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt"

#: 1528212000 s after 1970-01-01 00:00 UTC, by hand: 17687 days (2018-06-05) + 15:20:00.
EPOCH, STAMP = "1528212000", "2018-06-05T15:20:00Z"


def _next_second() -> None:
    """Wait until the wall clock's second changes (so a clock stamp would differ)."""
    start = int(time.time())
    while int(time.time()) == start:
        time.sleep(0.02)


def test_converting_twice_with_source_date_epoch_gives_the_same_bytes(
    samples, tmp_path, monkeypatch, capsys
):
    import netCDF4

    monkeypatch.setenv("SOURCE_DATE_EPOCH", EPOCH)
    first, second = tmp_path / "a.nc", tmp_path / "b.nc"
    assert main(["convert", str(samples / GILL), "-o", str(first)]) == 0
    _next_second()
    assert main(["convert", str(samples / GILL), "-o", str(second)]) == 0
    with netCDF4.Dataset(first) as nc:
        assert nc.getncattr("history").startswith(f"{STAMP} windval ")
    # netCDF-C writes no HDF5 object times: nothing else in the file depends on the clock
    assert first.read_bytes() == second.read_bytes()


def test_a_malformed_source_date_epoch_is_one_line_exit_2(samples, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    assert main(["convert", str(samples / GILL), "-o", str(tmp_path / "a.nc")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("windval: error: SOURCE_DATE_EPOCH='yesterday'")
    assert not (tmp_path / "a.nc").exists()


def test_without_source_date_epoch_the_clock(monkeypatch):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    assert abs(now_utc().timestamp() - time.time()) < 5
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "")
    assert abs(now_utc().timestamp() - time.time()) < 5
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "-1")
    with pytest.raises(Exception, match="SOURCE_DATE_EPOCH"):
        now_utc()
