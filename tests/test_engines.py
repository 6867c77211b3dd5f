"""One xarray engine per format (``engine="asc_sdr"`` ...), beside ``engine="windval"``."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import windval
from windval import backend
from windval.errors import WindvalError
from windval.io.registry import READERS, sniff_format
from windval.state.segments import segments_on_time

from .conftest import SAMPLES

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"

#: Reader options that make a flight log's state small enough for a quick test.
OPTIONS = {
    "dataflash": {"rate_hz": 5},
    "tlog": {"rate_hz": 5},
    "ulog": {"rate_hz": 5, "start_time": "2021-04-21T06:30:58Z"},
    "uas_csv": {"start_time": "2020-03-26T17:56:05Z", "sample_rate_hz": 10},
    "asc_minisodar": {"utc_offset": 0},
    "remtech_dat": {"utc_offset": 0},
}


def _smallest_sample(name: str) -> Path | None:
    """The smallest real sample of a format (by content), or None."""
    if not SAMPLES.is_dir():
        return None
    found = []
    for path in sorted(p for p in SAMPLES.rglob("*") if p.is_file()):
        try:
            if sniff_format(path) == name:
                found.append(path)
        except WindvalError:
            continue
    return min(found, key=lambda p: p.stat().st_size) if found else None


def _same(a: xr.Dataset, b: xr.Dataset, path: Path) -> None:
    """Identical but for the time stamp of the read in ``history`` (and the backend's
    ``windval_read_report_of``, which every backend dataset carries: see windval.backend)."""
    a, b = a.load(), b.load()
    for ds in (a, b):
        ds.attrs.pop("history", None)
    if "windval_read_report_of" in a.attrs or path.suffix != ".nc":
        assert a.attrs.pop("windval_read_report_of") == path.name
    xr.testing.assert_identical(a, b)


def test_entry_points_are_the_registry_table():
    entry = tomllib.loads(PYPROJECT.read_text())["project"]["entry-points"]["xarray.backends"]
    assert entry.pop("windval") == "windval.backend:WindvalBackendEntrypoint"
    assert entry == {name: f"windval.backend:{backend.ENGINE_PREFIX}{name}" for name in READERS}
    engines = xr.backends.list_engines()
    for name in READERS:
        assert type(engines[name]) is backend.format_engine(name)
        assert issubclass(backend.format_engine(name), backend.WindvalBackendEntrypoint)


@pytest.mark.parametrize("name", [n for n in READERS if n != "netcdf"])
def test_engine_opens_its_sample_as_open_dataset(name):
    path = _smallest_sample(name)
    if path is None:
        pytest.skip(f"no real {name} sample in {SAMPLES} (../shared/samples)")
    options = OPTIONS.get(name, {})
    expected = windval.open_dataset(path, **options)
    if READERS[name].kind == "log":  # the backend puts the segment table on time (windval.backend)
        expected = segments_on_time(expected)
    _same(xr.open_dataset(path, engine=name, **options), expected, path)


def test_netcdf_engine_reads_what_windval_wrote(samples, tmp_path):
    source = windval.open_dataset(samples / "gill_windsonic" / "ncas_cvao_sonic_2017-08-30.txt")
    path = windval.to_netcdf(source, tmp_path / "sonic.nc")
    _same(xr.open_dataset(path, engine="netcdf"), windval.open_dataset(path), path)


def test_engine_refuses_another_format(samples):
    sdr = samples / "asc_sodar" / "valcex_mcrae_20120101_first24records.sdr"
    with pytest.raises(windval.ConfigError, match="engine 'asc_sdr' reads asc_sdr files"):
        xr.open_dataset(sdr, engine="asc_sdr", format="tlog")
    with pytest.raises(WindvalError, match="no valid Gill WindSonic messages"):
        xr.open_dataset(sdr, engine="gill_windsonic")


def test_open_mfdataset_of_the_engine_closes(tmp_path):
    # xarray's own open_mfdataset calls every dataset's closer on close() and on leaving a
    # with block (it was a TypeError: no closer was set)
    from windval.io.writers.gill_windsonic import write_gill_windsonic

    paths = []
    for k in range(2):
        t = np.datetime64("2018-06-05T18:00:00") + np.arange(5) * np.timedelta64(1, "s")
        t = t + np.timedelta64(k * 10, "s")
        status = np.full(5, "00")
        path = tmp_path / f"sonic{k}.txt"
        paths.append(write_gill_windsonic(path, t, np.full(5, 90.0), np.full(5, 2.0), status))
    with xr.open_mfdataset(paths, engine="windval", combine="nested", concat_dim="time") as ds:
        assert ds.sizes["time"] == 10
    ds = xr.open_mfdataset(paths, engine="windval", combine="nested", concat_dim="time")
    ds.close()
