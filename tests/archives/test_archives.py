"""Archives of daily SoDAR files and hourly sonic files, opened lazily with dask.

The files are written by windval's ground-format writers (``tests/archives/synthetic.py``),
which return what they wrote: the oracles are those values, averaged with pandas, never the
code under test. Every lazy result is also compared with the in-memory (numpy) path of the
same function, exactly.
"""

from __future__ import annotations

import os
import pickle
import shutil

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from dask.order import diagnostics

import windval
from tests.archives.synthetic import write_lr_days, write_sonic_hours, write_sr_days
from tests.conftest import cf_high_priority_failures
from windval import backend
from windval.errors import ConfigError, DataError
from windval.io.combine import CONCAT_OPTIONS, concat_along_time
from windval.validation import block_average, compare
from windval.validation.qc import fill_value_test, gill_status_test, range_test, snr_test

DAYS = 3
LR_STEP_S = 60
LR_HEIGHTS = np.arange(30.0, 151.0, 5.0)


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    root = tmp_path_factory.mktemp("archive")
    return {
        "sr": write_sr_days(root / "sr", "2018-06-01", DAYS),
        "lr": write_lr_days(
            root / "lr", "2018-06-01", DAYS, step_s=LR_STEP_S, heights=LR_HEIGHTS, full_rows=False
        ),
        "sonic": write_sonic_hours(root / "sonic", "2018-06-01T10", 3),
    }


OPTIONS = {"sr": {"utc_offset": -4}, "lr": {}, "sonic": {}}


_EAGER: dict[tuple[str, str], xr.Dataset] = {}


def _open(archive, name, lazy=True, **kw):
    """The archive lazily (a new dask graph) or in memory (read once per module run)."""
    if lazy:
        return windval.open_mfdataset(archive[name].paths, **OPTIONS[name], **kw)
    key = (str(archive[name].paths[0]), name)
    if key not in _EAGER:
        _EAGER[key] = windval.open_datasets(archive[name].paths, **OPTIONS[name])
    return _EAGER[key].copy()


def _attrs(ds):
    """Global attributes but the history (time-stamped) and the file list of the report."""
    return {k: v for k, v in ds.attrs.items() if k not in ("history", "windval_read_report_of")}


def _assert_same(lazy: xr.Dataset, eager: xr.Dataset) -> None:
    """Identical values, dtypes, dimensions and variable attributes; same global attributes."""
    computed = lazy.compute()
    xr.testing.assert_identical(computed.drop_attrs(deep=False), eager.drop_attrs(deep=False))
    assert _attrs(computed) == _attrs(eager)


def _on_dask(ds: xr.Dataset) -> list[str]:
    return sorted(str(n) for n, v in ds.data_vars.items() if v.chunks is not None)


@pytest.mark.parametrize("name", ["sr", "lr", "sonic"])
def test_open_mfdataset_is_lazy_per_file_and_equals_open_datasets(archive, name):
    written = archive[name]
    lazy = _open(archive, name)
    on_time = [n for n, v in lazy.data_vars.items() if "time" in v.dims]
    assert sorted(map(str, on_time)) == _on_dask(lazy)  # every variable on time is lazy
    # one chunk per file along time: a local day of records, an hour of the sonic (a record
    # repeated at the top of the next day's file is dropped from that file's chunk)
    per_file = {"sr": 288, "lr": 86_400 // LR_STEP_S, "sonic": 4 * 3600}[name]
    assert lazy["eastward_wind"].chunks[0] == (per_file,) * len(written.paths)
    eager = _open(archive, name, lazy=False)
    _assert_same(lazy, eager)
    # the report covers every file, and the duplicates across files are counted
    duplicates = written.time.size - np.unique(written.time).size
    assert lazy.attrs["windval_records_read"] == np.unique(written.time).size
    assert lazy.attrs["windval_records_dropped"] == duplicates
    if duplicates:
        assert (
            f"repeated time stamps across files (first kept): {duplicates}"
            in (lazy.attrs["windval_drop_reasons"])
        )
    assert lazy.attrs["windval_read_report_of"] == "; ".join(p.name for p in written.paths)
    # the values are the ones written (first of each repeated record; they are equal)
    _, first = np.unique(written.time, return_index=True)
    assert np.array_equal(lazy["time"].values, written.time[first])
    assert np.allclose(
        lazy["eastward_wind"].values, written.east[first], rtol=0, atol=1e-12, equal_nan=True
    )


def test_xarray_open_mfdataset_with_the_windval_engine(archive):
    paths = archive["lr"].paths
    combined = xr.open_mfdataset(
        paths, engine="windval", combine="nested", concat_dim="time", **CONCAT_OPTIONS
    )
    assert "eastward_wind" in _on_dask(combined)
    assert combined["eastward_wind"].chunks[0][0] == np.unique(archive["lr"].time[:1440]).size
    assert combined.attrs["windval_read_report_of"] == paths[0].name  # xarray: first file's
    names = ["eastward_wind", "qc_eastward_wind"]
    deduped = combined[names].drop_duplicates("time").compute()
    ours = _open(archive, "lr", lazy=False)
    for name in names:
        assert np.array_equal(
            deduped[name].values, ours[name].values, equal_nan=ours[name].dtype.kind == "f"
        )


def _oracle_blocks(time, east, north, *, period="300s", sample_s, min_coverage=0.75):
    """Vector means of the written components in UTC blocks [start, start + period), pandas."""
    _, first = np.unique(time, return_index=True)
    frame = pd.DataFrame({"e": east[first], "n": north[first]}, index=time[first]).dropna()
    grouped = frame.groupby(frame.index.floor(period))
    blocks = grouped.mean()
    count = grouped.size()
    blocks["speed"] = np.hypot(blocks["e"], blocks["n"])
    blocks["direction"] = np.degrees(np.arctan2(-blocks["e"], -blocks["n"])) % 360.0
    blocks["count"] = count
    enough = np.minimum(1.0, count * sample_s / pd.Timedelta(period).total_seconds())
    return blocks[enough >= min_coverage - 1e-9]


def test_block_average_of_a_lazy_archive_is_lazy_and_exact(archive):
    lazy_in = _open(archive, "lr")
    lazy = block_average(lazy_in, "300s")
    assert "wind_speed" in _on_dask(lazy) and "qc_wind_speed" in _on_dask(lazy)
    _assert_same(lazy, block_average(_open(archive, "lr", lazy=False), "300s"))
    # the independent oracle: pandas means of what was written, gate 70 m
    w = archive["lr"]
    k = int(np.flatnonzero(w.height == 70.0)[0])
    oracle = _oracle_blocks(w.time, w.east[:, k], w.north[:, k], sample_s=LR_STEP_S)
    got = lazy.sel(height=70.0).compute()
    good = got["qc_wind_speed"].values == 0
    times = pd.DatetimeIndex(got["time"].values[good])
    assert list(times) == list(oracle.index)
    assert got["wind_speed"].values[good] == pytest.approx(oracle["speed"].values, rel=1e-12)
    assert got["n_samples"].values[good].tolist() == oracle["count"].tolist()
    # the long sonic record: 60-s means of 4-Hz samples, with its QC carried through
    sonic = block_average(_open(archive, "sonic"), "60s")
    assert "flagged_sample_count" in _on_dask(sonic)
    _assert_same(sonic, block_average(_open(archive, "sonic", lazy=False), "60s"))


def test_lazy_block_average_reads_each_file_once_and_holds_few_at_a_time(archive):
    """Graph inspection: in dask's order of execution, how many parsed files are held."""
    lazy = block_average(_open(archive, "lr"), "300s")
    graph = dict(lazy.__dask_graph__())
    reads = [k for k in graph if str(k).startswith("windval-read-")]
    assert len(reads) == DAYS  # one read task per file, shared by all its variables
    info, _ = diagnostics(graph)
    events = sorted(
        (t, d) for k in reads for t, d in ((info[k].order, 1), (info[k].order + info[k].age, -1))
    )
    held = np.cumsum([d for _, d in events])
    assert held.max() <= 2 < DAYS  # never the whole archive
    backend.cache_clear()
    lazy.compute()
    assert backend.cache_info().misses == DAYS  # each file parsed once


def test_building_lazy_results_computes_nothing(archive):
    from dask.callbacks import Callback

    class Forbid(Callback):
        def _start(self, dsk):
            raise AssertionError("something was computed while the graph was built")

    sr, lr, sonic = (_open(archive, n) for n in ("sr", "lr", "sonic"))
    with Forbid():
        block_average(sr, "300s")
        block_average(sonic, "60s")
        snr_test(lr, threshold=15.0)
        range_test(lr)
        fill_value_test(lr, fill_values=[0.0])
        gill_status_test(sonic)


@pytest.mark.parametrize(
    "height",
    [pytest.param(30.0, marks=pytest.mark.slow), 70.0, pytest.param(110.0, marks=pytest.mark.slow)],
)
def test_compare_sr_with_lr_lazily_matches_the_eager_path_and_the_oracle(archive, height):
    lazy = compare(_open(archive, "sr"), _open(archive, "lr"), "300s", height=height)
    eager = compare(
        _open(archive, "sr", lazy=False), _open(archive, "lr", lazy=False), "300s", height=height
    )
    assert lazy.to_dict() == eager.to_dict()
    sr, lr = archive["sr"], archive["lr"]
    ks = int(np.flatnonzero(sr.height == height)[0])
    kl = int(np.flatnonzero(lr.height == height)[0])
    ref = _oracle_blocks(sr.time, sr.east[:, ks], sr.north[:, ks], sample_s=300)
    cand = _oracle_blocks(lr.time, lr.east[:, kl], lr.north[:, kl], sample_s=LR_STEP_S)
    both = ref.add_suffix("_ref").join(cand.add_suffix("_cand"), how="inner")
    d_speed = both["speed_cand"] - both["speed_ref"]
    d_dir = (both["direction_cand"] - both["direction_ref"] + 180.0) % 360.0 - 180.0
    assert lazy.n == len(both) > 0.9 * DAYS * 288
    assert lazy.speed_mbe == pytest.approx(d_speed.mean(), rel=1e-9)
    assert lazy.speed_rmse == pytest.approx(np.sqrt((d_speed**2).mean()), rel=1e-9)
    assert lazy.direction_mbe == pytest.approx(d_dir.mean(), rel=1e-9, abs=1e-12)
    assert lazy.direction_rmse == pytest.approx(np.sqrt((d_dir**2).mean()), rel=1e-9)


def test_qc_tests_on_a_lazy_archive_are_lazy_and_exact(archive):
    lr_lazy, lr_eager = _open(archive, "lr"), _open(archive, "lr", lazy=False)
    for test in (
        lambda ds: snr_test(ds, threshold=16.0),
        lambda ds: range_test(ds, {"wind_speed": (0.0, 9.0)}),
        lambda ds: fill_value_test(ds, fill_values=[0.0]),
    ):
        out = test(lr_lazy)
        assert "qc_eastward_wind" in _on_dask(out)
        _assert_same(out, test(lr_eager))
    # oracle: a sample is flagged when the SNR written for it (every beam the same) is low
    flagged = snr_test(lr_lazy, threshold=16.0)
    bit = 1 << str(flagged["qc_eastward_wind"].attrs["flag_meanings"]).split().index(
        "snr_below_threshold"
    )
    _, first = np.unique(archive["lr"].time, return_index=True)
    low = (flagged["qc_eastward_wind"].values & bit) != 0
    assert np.array_equal(low, archive["lr"].snr[first] < 16.0)
    sonic_lazy, sonic_eager = _open(archive, "sonic"), _open(archive, "sonic", lazy=False)
    out = gill_status_test(sonic_lazy)
    assert "qc_wind_speed" in _on_dask(out)
    _assert_same(out, gill_status_test(sonic_eager))


def test_block_averages_written_in_one_pass_are_cf_clean(archive, tmp_path):
    lazy = block_average(_open(archive, "sr").sel(height=[30.0, 70.0, 110.0]), "300s")
    backend.cache_clear()
    path = windval.to_netcdf(lazy, tmp_path / "sr-300s.nc")
    assert backend.cache_info().misses == DAYS  # every file parsed once for the whole write
    back = windval.open_dataset(path)
    eager = block_average(_open(archive, "sr", lazy=False).sel(height=[30.0, 70.0, 110.0]), "300s")
    for name in ("wind_speed", "wind_from_direction", "n_samples", "qc_wind_speed"):
        assert np.array_equal(back[name].values, eager[name].values, equal_nan=True)
    assert cf_high_priority_failures(path, tmp_path) == []
    # the concatenated archive itself, written from dask a file at a time, reads back equal
    whole = windval.to_netcdf(_open(archive, "sr"), tmp_path / "sr-archive.nc")
    assert cf_high_priority_failures(whole, tmp_path) == []
    again = windval.open_dataset(whole)
    eager = _open(archive, "sr", lazy=False)
    for name in ("eastward_wind", "wind_speed", "validations"):
        assert np.array_equal(again[name].values, eager[name].values, equal_nan=True)
    assert again.attrs["windval_records_dropped"] == DAYS - 1


@pytest.mark.parametrize(
    "processes",
    [False, pytest.param(True, marks=pytest.mark.slow, id="processes")],
    ids=["threads", "processes"],
)
def test_archive_on_a_local_cluster(archive, processes):
    """Files opened on the workers (parallel=True), computed on the cluster; the graph pickles
    (worker processes read the files themselves)."""
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=processes, dashboard_address=":0"
        ) as cluster,
        distributed.Client(cluster),
    ):
        sr = _open(archive, "sr", parallel=True)  # each file opened on a worker
        lr = _open(archive, "lr", parallel=True)
        on_cluster = compare(sr, lr, "300s", height=70.0)
        blocks = block_average(lr, "300s").compute()
    eager = compare(
        _open(archive, "sr", lazy=False), _open(archive, "lr", lazy=False), "300s", height=70.0
    )
    assert on_cluster.to_dict() == eager.to_dict()
    xr.testing.assert_identical(
        blocks.drop_attrs(deep=False),
        block_average(_open(archive, "lr", lazy=False), "300s").drop_attrs(deep=False),
    )


def test_lazy_archives_pickle(archive):
    """What a worker process receives: the graph of a lazy archive, pickled and computed."""
    lazy = block_average(_open(archive, "lr"), "300s")
    again = pickle.loads(pickle.dumps(lazy))
    backend.cache_clear()  # as in a new process: the files are parsed again
    xr.testing.assert_identical(again.compute(), lazy.compute())
    assert backend.cache_info().misses == DAYS


def test_a_file_changed_after_opening_is_an_error(archive, tmp_path):
    paths = [shutil.copy(p, tmp_path / p.name) for p in archive["sr"].paths[:2]]
    lazy = windval.open_mfdataset(paths, utc_offset=-4)
    with open(paths[1], "a") as fh:
        fh.write("\n")
    os.utime(paths[1], ns=(1, 1))
    with pytest.raises(DataError, match="changed after it was opened"):
        lazy["eastward_wind"].compute()


def test_open_mfdataset_arguments(archive, tmp_path):
    folder = archive["sr"].paths[0].parent
    by_glob = windval.open_mfdataset(str(folder / "*.dat"), utc_offset=-4)
    assert by_glob.sizes["time"] == np.unique(archive["sr"].time).size
    with pytest.raises(ConfigError, match="no file matches"):
        windval.open_mfdataset(str(tmp_path / "*.dat"))
    with pytest.raises(ConfigError, match="different formats"):
        windval.open_mfdataset([archive["sr"].paths[0], archive["lr"].paths[0]], utc_offset=-4)


def test_files_with_different_qc_tests_are_put_on_one_set_of_bits():
    from windval import contract

    def part(day, tests):
        t = pd.date_range(f"2018-06-0{day}", periods=3, freq="1h")
        ds = xr.Dataset(
            {"wind_speed": ("time", np.ones(3), contract.cf_attrs("wind_speed"))},
            coords={"time": contract.time_coord(t)},
            attrs={"raw_files": f"day{day}.txt", "windval_records_read": 3},
        )
        return contract.add_qc(ds, "wind_speed", tests)

    a = part(1, {"low_snr": ([True, False, False], "a"), "spike": ([False, True, False], "b")})
    b = part(2, {"spike": ([True, False, False], "b"), "row_missing": ([0, 0, 1], "c")})
    for merged in (concat_along_time([a, b]), concat_along_time([a.chunk(), b.chunk()])):
        qc = merged["qc_wind_speed"]
        assert qc.attrs["flag_meanings"] == "low_snr spike row_missing"
        assert qc.attrs["flag_masks"].tolist() == [1, 2, 4]
        # by hand: day 1 keeps its bits; day 2's spike (bit 1) becomes 2, row_missing 4
        assert qc.values.tolist() == [1, 2, 0, 2, 0, 4]
