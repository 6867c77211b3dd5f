"""compare() and ``windval compare`` end to end on real samples and foreign CF NetCDF."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import windval
from tests.validation.helpers import rotated
from windval.cli import main
from windval.errors import ConfigError, DataError
from windval.validation import compare

GILL = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt"
ASC = "asc_sodar/valcex_mcrae_20120101_first24records.sdr"


def _pandas_block_speeds(ds: xr.Dataset, scale: float = 1.0) -> pd.Series:
    """Vector-mean block speeds by pandas (the oracle), 300-s blocks from midnight."""
    frame = pd.DataFrame(
        {"u": ds["eastward_wind"].values * scale, "v": ds["northward_wind"].values * scale},
        index=pd.DatetimeIndex(ds["time"].values),
    ).dropna()
    means = frame.resample("300s", origin="start_day").mean().dropna()
    return np.hypot(means["u"], means["v"])


def test_sonic_against_itself_scaled_and_turned(samples):
    ref = windval.open_dataset(samples / GILL)
    cand = rotated(ref, 10.0, scale=1.1)
    result = compare(ref, cand, "300s", min_coverage=0.0)
    speeds = _pandas_block_speeds(ref)
    assert result.n == len(speeds)
    assert result.speed_mbe == pytest.approx(0.1 * speeds.mean(), rel=1e-9)
    assert result.speed_rmse == pytest.approx(0.1 * np.sqrt((speeds**2).mean()), rel=1e-9)
    assert result.direction_mbe == pytest.approx(10.0, abs=1e-9)
    assert result.direction_rmse == pytest.approx(10.0, abs=1e-9)
    lazy = compare(ref.chunk({"time": 700}), cand.chunk({"time": 900}), "300s", min_coverage=0.0)
    eager, chunked = result.to_dict(), lazy.to_dict()
    assert chunked.pop("notes") == eager.pop("notes")
    assert chunked == pytest.approx(eager)


def test_sodar_at_a_gate_against_itself_turned(samples):
    ref = windval.open_dataset(samples / ASC)
    cand = rotated(ref, -5.0)
    result = compare(ref, cand, "300s", height=95.0)
    # every 5-min record with a cleaned wind at 95 m is one block
    valid = np.isfinite(ref["wind_speed"].sel(height=95.0).values)
    valid &= ref["qc_wind_speed"].sel(height=95.0).values == 0
    assert result.n == int(valid.sum()) > 10
    assert result.speed_mbe == pytest.approx(0.0, abs=1e-12)
    assert result.direction_mbe == pytest.approx(-5.0, abs=1e-9)
    assert "gate 95 m" in result.notes[0]


def test_height_rules(samples):
    sodar = windval.open_dataset(samples / ASC)
    sonic = windval.open_dataset(samples / GILL)
    with pytest.raises(ConfigError, match="give the comparison height"):
        compare(sodar, sodar)
    with pytest.raises(DataError, match="no gate within"):
        compare(sodar, sodar, height=1000.0)
    with pytest.raises(DataError, match="point sensor measures at 10 m"):
        compare(sonic, sodar, height=95.0)
    with pytest.raises(DataError, match="do not overlap"):
        compare(sonic, sodar, height=10.0, height_tolerance=100.0)
    for bad in (float("nan"), float("inf"), -5.0):
        with pytest.raises(ConfigError, match="finite number >= 0"):
            compare(sodar, sodar, height=bad)
        with pytest.raises(ConfigError, match="finite number >= 0"):
            compare(sodar, sodar, height=70.0, height_tolerance=bad)


def test_foreign_cf_netcdf_by_standard_name(tmp_path, samples):
    """A plain xarray file whose variables carry the wind standard names under other names."""
    sonic = windval.open_dataset(samples / GILL)
    foreign = xr.Dataset(
        {
            "u": (
                "t",
                sonic["eastward_wind"].values,
                {"standard_name": "eastward_wind", "units": "m s-1"},
            ),
            "v": (
                "t",
                sonic["northward_wind"].values,
                {"standard_name": "northward_wind", "units": "m s-1"},
            ),
        },
        coords={"t": ("t", sonic["time"].values, {"standard_name": "time"})},
    ).rename({"t": "time"})
    path = tmp_path / "foreign.nc"
    foreign.to_netcdf(path)
    result = compare(sonic, windval.open_dataset(path), "300s")
    assert result.n > 20
    assert result.speed_rmse == pytest.approx(0.0, abs=1e-9)


def test_cli_compare_writes_json(tmp_path, samples, capsys):
    out = tmp_path / "c.json"
    code = main(
        ["compare", str(samples / ASC), str(samples / ASC), "--height", "95", "--json", str(out)]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "MBE" in printed and "RMSE" in printed
    data = json.loads(out.read_text())
    for key in ("n", "speed_mbe", "speed_rmse", "direction_mbe", "direction_rmse"):
        assert key in data
    assert data["speed_mbe"] == 0.0 and data["height_m"] == 95.0
    assert oct(out.stat().st_mode & 0o777) == "0o644"


def test_cli_compare_errors_are_one_line(samples, capsys):
    code = main(
        ["compare", str(samples / ASC), str(samples / ASC), "--period", "7min", "--height", "95"]
    )
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("windval: error:") and "24 h" in err[0]
    code = main(["compare", str(samples / ASC), str(samples / ASC)])
    assert code == 2
    assert "--height" in capsys.readouterr().err


def test_cli_compare_windval_netcdf_turned(tmp_path, samples, capsys):
    """End to end: the real sonic file against a windval NetCDF of itself turned by 10 deg."""
    turned = windval.to_netcdf(
        rotated(windval.open_dataset(samples / GILL), 10.0), tmp_path / "t.nc"
    )
    out = tmp_path / "c.json"
    assert main(["compare", str(samples / GILL), str(turned), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["direction_mbe"] == pytest.approx(10.0, abs=1e-6)
    assert data["direction_rmse"] == pytest.approx(10.0, abs=1e-6)
    assert data["speed_mbe"] == pytest.approx(0.0, abs=1e-9)
    assert data["n"] > 20


def _valid_blocks(path, offset, height=30.0):
    """Starts of the 300-s blocks holding a valid record at the gate (the oracle)."""
    ds = windval.open_dataset(path, utc_offset=offset)
    ok = np.isfinite(ds["wind_speed"].sel(height=height).values)
    t = ds["time"].values[ok].astype("datetime64[s]").astype(np.int64)
    return set((t // 300).tolist())


def test_cli_compare_options_and_a_flight_log(samples, capsys):
    path = samples / "remtech_sodar" / "niwe_20231207.dat"
    remtech = str(path)
    assert main(["compare", remtech, remtech, "--height", "30", "--utc-offset", "5.5"]) == 0
    same = capsys.readouterr().out
    n_same = len(_valid_blocks(path, 5.5))
    assert "gate 30 m" in same and f"n = {n_same} blocks" in same
    # one side's own offset wins over --utc-offset (shifted by 17.5 h)
    code = main(
        [
            "compare",
            remtech,
            remtech,
            "--height",
            "30",
            "--utc-offset",
            "5.5",
            "--cand-option",
            "utc_offset=-12",
        ]
    )
    n_shifted = len(_valid_blocks(path, 5.5) & _valid_blocks(path, -12))
    assert code == 0 and f"n = {n_shifted} blocks" in capsys.readouterr().out
    assert n_shifted < n_same
    log = samples / "uas" / "ardupilot_bin" / "copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"
    assert main(["compare", str(samples / GILL), str(log)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"windval: error: {log}: the dataset has no wind") and "estimate" in err
