"""The run's read cache: the file's values, a private copy, a rewritten file read again."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from windval import contract
from windval.campaign import reads
from windval.io.netcdf import to_netcdf


def _write(path, east):
    t = contract.to_utc_datetime64(pd.date_range("2018-06-05 18:00", periods=len(east), freq="1s"))
    ds = xr.Dataset(
        {"eastward_wind": ("time", np.asarray(east, float), contract.cf_attrs("eastward_wind"))},
        coords={"time": contract.time_coord(t)},
    )
    ds.attrs = contract.global_attrs(title="t", source="hand-made", raw_files=[], history="t")
    to_netcdf(ds, path)


@pytest.fixture(autouse=True)
def _empty_cache():
    reads.clear()
    yield
    reads.clear()


def test_the_file_values_and_a_private_copy(tmp_path):
    path = tmp_path / "a.nc"
    _write(path, [1.0, 2.0, 3.0])
    first = reads.open_once(path)
    assert first["eastward_wind"].values.tolist() == [1.0, 2.0, 3.0]
    first["eastward_wind"].values[:] = -9.0  # a caller changing what it got
    first.attrs["title"] = "changed"
    again = reads.open_once(path)
    assert again["eastward_wind"].values.tolist() == [1.0, 2.0, 3.0]
    assert again.attrs["title"] == "t"


def test_a_rewritten_file_is_read_again(tmp_path):
    path = tmp_path / "a.nc"
    _write(path, [1.0, 2.0, 3.0])
    assert reads.open_once(path)["eastward_wind"].values.tolist() == [1.0, 2.0, 3.0]
    st = os.stat(path)
    _write(path, [4.0, 5.0, 6.0])
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))  # a new stamp, same size
    assert reads.open_once(path)["eastward_wind"].values.tolist() == [4.0, 5.0, 6.0]


def test_a_file_rewritten_with_the_same_size_and_time_is_read_again(tmp_path):
    path = tmp_path / "a.nc"
    _write(path, [1.0, 2.0, 3.0])
    mtime = path.stat().st_mtime_ns
    reads.open_once(path)
    _write(path, [7.0, 8.0, 9.0])  # atomically: a new inode
    os.utime(path, ns=(mtime, mtime))  # a coarse clock: the same modification time
    assert reads.open_once(path)["eastward_wind"].values.tolist() == [7.0, 8.0, 9.0]


def test_the_cache_holds_at_most_its_bytes(tmp_path, monkeypatch):
    paths = []
    for i in range(3):
        paths.append(tmp_path / f"{i}.nc")
        _write(paths[-1], np.full(1000, float(i)))
    one = reads.open_once(paths[0]).nbytes
    reads.clear()
    monkeypatch.setattr(reads, "CACHE_BYTES", 2 * one)
    monkeypatch.setattr(reads, "LARGEST_KEPT", one)
    for p in paths:
        reads.open_once(p)
    kept = [key[0] for key in reads._CACHE]
    assert kept == [os.path.abspath(paths[1]), os.path.abspath(paths[2])]  # the oldest dropped


def test_a_missing_file_gives_the_readers_error(tmp_path):
    from windval.errors import WindvalError

    with pytest.raises((WindvalError, OSError)):
        reads.open_once(tmp_path / "absent.nc")


def test_a_dataset_larger_than_the_cache_is_not_kept(tmp_path, monkeypatch):
    path = tmp_path / "big.nc"
    _write(path, np.zeros(1000))
    monkeypatch.setattr(reads, "LARGEST_KEPT", 100)
    assert reads.open_once(path)["eastward_wind"].values.sum() == 0.0
    assert len(reads._CACHE) == 0


def test_a_changed_file_named_by_an_option_reads_again(tmp_path, monkeypatch):
    # a notebook edits the CSV mapping a log is read with, and runs again
    calls = []
    monkeypatch.setattr(reads, "open_dataset", lambda path, **o: calls.append(o) or xr.Dataset())
    log, mapping = tmp_path / "a.csv", tmp_path / "map.yaml"
    log.write_text("t\n")
    mapping.write_text("a: 1\n")
    reads.open_once(log, mapping=str(mapping))
    reads.open_once(log, mapping=str(mapping))
    assert len(calls) == 1
    mapping.write_text("a: 22\n")
    reads.open_once(log, mapping=str(mapping))
    assert len(calls) == 2


def test_a_read_not_kept_is_taken_from_the_cache_but_not_put_there(tmp_path):
    once, kept = tmp_path / "once.nc", tmp_path / "kept.nc"
    _write(once, [1.0, 2.0])
    _write(kept, [3.0, 4.0])
    assert reads.open_once(once, keep=False)["eastward_wind"].values.tolist() == [1.0, 2.0]
    assert len(reads._CACHE) == 0
    reads.open_once(kept)
    assert len(reads._CACHE) == 1
    # a file already kept is given from the cache (a private copy) and stays there
    got = reads.open_once(kept, keep=False)
    got["eastward_wind"].values[:] = -9.0
    assert len(reads._CACHE) == 1
    assert reads.open_once(kept)["eastward_wind"].values.tolist() == [3.0, 4.0]
