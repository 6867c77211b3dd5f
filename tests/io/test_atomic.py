"""Atomic output files: the mode ``open()`` would give, links, read-only targets, failures.

The oracle for permissions is the operating system itself: a file created in the same
folder with a plain ``open(path, "w")`` under the same umask.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from windval import contract
from windval.config.aircraft import load_aircraft, save_aircraft
from windval.errors import OutputError
from windval.io.atomic import atomic_output, check_output, write_bytes
from windval.io.dataflash.writer import DataFlashWriter
from windval.io.netcdf import to_netcdf

posix = pytest.mark.skipif(os.name != "posix", reason="POSIX file modes")


@pytest.fixture
def umask():
    """Set the process umask for one test (restored afterwards)."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda mask: os.umask(mask)
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _plain_open_mode(folder: Path) -> int:
    probe = folder / "probe-open"
    with open(probe, "w"):
        pass
    mode = _mode(probe)
    probe.unlink()
    return mode


def _small_dataset() -> xr.Dataset:
    t = np.array(["2020-01-01T00:00:00", "2020-01-01T00:00:01"], dtype="datetime64[ns]")
    ds = xr.Dataset(
        {"wind_speed": ("time", np.array([1.0, 2.0]), contract.cf_attrs("wind_speed"))},
        coords={"time": contract.time_coord(t)},
    )
    ds.attrs = contract.global_attrs(
        title="t", source="test", raw_files=["x"], history="test", featureType="timeSeries"
    )
    return ds


def _write_netcdf(path: Path) -> None:
    to_netcdf(_small_dataset(), path)


def _write_yaml(path: Path) -> None:
    save_aircraft(load_aircraft("3dr-solo-2018"), path)


def _write_dataflash(path: Path) -> None:
    w = DataFlashWriter()
    w.define_standard("ATT")
    w.write_columns("ATT", TimeUS=np.arange(3) * 1000, Roll=0.0, Pitch=0.0, Yaw=0.0)
    w.save(path)


WRITERS = {"netcdf": _write_netcdf, "aircraft-yaml": _write_yaml, "dataflash": _write_dataflash}


@posix
@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002])
@pytest.mark.parametrize("writer", list(WRITERS))
def test_new_files_get_the_mode_open_would_give(tmp_path, umask, mask, writer):
    umask(mask)
    target = tmp_path / "out"
    WRITERS[writer](target)
    assert _mode(target) == _plain_open_mode(tmp_path) == 0o666 & ~mask
    assert not list(tmp_path.glob(".*.tmp"))


@posix
@pytest.mark.parametrize("mode", [0o600, 0o664, 0o640])
@pytest.mark.parametrize("writer", list(WRITERS))
def test_a_replaced_file_keeps_its_mode(tmp_path, umask, mode, writer):
    umask(0o077)  # a umask that would give 0600: the old file's mode must win
    target = tmp_path / "out"
    target.write_bytes(b"old")
    os.chmod(target, mode)
    WRITERS[writer](target)
    assert target.read_bytes() != b"old"
    assert _mode(target) == mode


@posix
def test_a_symbolic_link_is_written_through(tmp_path):
    real = tmp_path / "data" / "wind.nc"
    real.parent.mkdir()
    real.write_bytes(b"old")
    link = tmp_path / "latest.nc"
    link.symlink_to(real)
    to_netcdf(_small_dataset(), link)
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert xr.open_dataset(real, engine="netcdf4").sizes["time"] == 2
    assert not list(real.parent.glob(".*.tmp")) and not list(tmp_path.glob(".*.tmp"))


@posix
def test_a_read_only_output_is_refused_and_kept(tmp_path):
    target = tmp_path / "out.nc"
    target.write_bytes(b"keep me")
    os.chmod(target, 0o444)
    with pytest.raises(OutputError, match="read-only; refusing to replace it"):
        to_netcdf(_small_dataset(), target)
    assert target.read_bytes() == b"keep me" and _mode(target) == 0o444


def test_a_directory_or_missing_folder_is_refused(tmp_path):
    with pytest.raises(OutputError, match="is a directory"):
        check_output(tmp_path)
    with pytest.raises(OutputError, match="does not exist"):
        write_bytes(tmp_path / "no" / "x.bin", b"x")


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "x.bin"
    target.write_bytes(b"old")
    with pytest.raises(ZeroDivisionError), atomic_output(target) as tmp:
        tmp.write_bytes(b"half")
        _ = 1 / 0
    assert target.read_bytes() == b"old"
    assert not list(tmp_path.glob(".*.tmp"))


def test_an_os_error_while_writing_names_the_path_and_cause(tmp_path):
    target = tmp_path / "x.bin"
    full = r"x\.bin: cannot write: No space left on device"
    with pytest.raises(OutputError, match=full), atomic_output(target):
        raise OSError(28, "No space left on device")
    assert not target.exists() and not list(tmp_path.glob(".*.tmp"))


def _convert_under_a_file_size_limit(limit: int, sample: Path, *targets: Path):
    """``windval convert`` of one sample to each target in a child with ``ulimit -f``;
    the stderr lines of each run, as (exit status, lines)."""
    code = (
        "import contextlib, io, json, resource, sys\n"
        "from windval.cli import main\n"
        f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, resource.RLIM_INFINITY))\n"
        f"for target in {[str(t) for t in targets]!r}:\n"
        "    err = io.StringIO()\n"
        "    with contextlib.redirect_stderr(err):\n"
        f"        rc = main(['convert', {str(sample)!r}, '-o', target])\n"
        "    print(rc, json.dumps(err.getvalue()))\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    out = []
    for line in run.stdout.strip().splitlines():
        rc, text = line.split(" ", 1)
        out.append((int(rc), json.loads(text).strip().splitlines()))
    return out


@pytest.mark.skipif(not hasattr(os, "setsid"), reason="POSIX resource limits")
def test_the_file_size_limit_is_a_one_line_error_naming_the_path(samples, tmp_path):
    # The NetCDF library hides the OS error (RuntimeError "NetCDF: HDF error"); the cause is
    # found from the file-size limit, for a new output and one that is replaced. Finding 13:
    # the Gill sample under 'ulimit -f 64' stops at 65090 bytes, short of the limit, and the
    # error said only "RuntimeError: NetCDF: HDF error".
    sample, limit = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt", 65536
    new, old = tmp_path / "new.nc", tmp_path / "old.nc"
    old.write_bytes(b"old")
    for target, (rc, err) in zip(
        (new, old), _convert_under_a_file_size_limit(limit, samples / sample, new, old), strict=True
    ):
        assert rc == 2
        assert len(err) == 1 and err[0].startswith(f"windval: error: {target}: cannot write: ")
        assert f"File too large: the file-size limit of {limit} bytes was reached" in err[0]
    assert not new.exists() and old.read_bytes() == b"old"
    assert not list(tmp_path.glob(".*.tmp"))
