"""compare() and ``windval compare`` end to end on real samples and foreign CF NetCDF."""

from __future__ import annotations

import importlib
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
    for key in ("speed_bins", "direction_sectors"):
        lazy_bins, eager_bins = chunked.pop(key), eager.pop(key)
        assert len(lazy_bins) == len(eager_bins)
        for a, b in zip(lazy_bins, eager_bins, strict=True):
            assert a == pytest.approx(b)
    assert chunked == pytest.approx(eager)
    # the candidate is the reference times 1.1: the line through the origin is 1.1, exactly
    assert eager["slope_origin"] == pytest.approx(1.1, rel=1e-9)
    assert eager["slope"] == pytest.approx(1.1, rel=1e-9)
    assert eager["offset"] == pytest.approx(0.0, abs=1e-9) and eager["r2"] == pytest.approx(1.0)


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


# --- units of a foreign CF NetCDF --------------------------------------------------------------

#: One knot in m/s, by definition: one nautical mile (1852 m exactly) per hour (3600 s).
KNOT = 1852.0 / 3600.0  # 0.514444... m/s


def _foreign_wind(tmp_path, sonic, name, factor, units, *, polar=False, direction_units=None):
    """A plain xarray CF NetCDF of the sonic turned by 10 deg and 10 % faster, in ``units``.

    The values are the m/s ones divided by ``factor`` (the unit's size in m/s, worked by
    hand); with ``polar`` the file holds speed and from-direction instead of the components.
    """
    turned = rotated(sonic, 10.0, scale=1.1)
    if polar:
        direction = turned["wind_from_direction"].values
        if direction_units == "rad":
            direction = np.radians(direction)
        data = {
            "ff": ("time", turned["wind_speed"].values / factor, {"units": units}),
            "dd": ("time", direction, {"units": direction_units}),
        }
        data["ff"][2]["standard_name"] = "wind_speed"
        data["dd"][2]["standard_name"] = "wind_from_direction"
    else:
        data = {
            c: ("time", turned[f"{c}ward_wind"].values / factor, {"units": units})
            for c in ("east", "north")
        }
        for c in data:
            data[c][2]["standard_name"] = f"{c}ward_wind"
    foreign = xr.Dataset(data, coords={"time": ("time", sonic["time"].values)})
    for var in foreign.data_vars.values():
        if var.attrs["units"] is None:
            del var.attrs["units"]
    path = tmp_path / f"{name}.nc"
    foreign.to_netcdf(path)
    return path


def _cli_metrics(tmp_path, ref, cand):
    out = tmp_path / f"{cand.stem}.json"
    assert main(["compare", str(ref), str(cand), "--min-coverage", "0", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    return {k: data[k] for k in ("n", "speed_mbe", "speed_rmse", "direction_mbe", "direction_rmse")}


def test_foreign_wind_in_cm_per_s_and_knots_gives_the_m_per_s_metrics(tmp_path, samples):
    """The audit's bug: cm s-1 gave speed_mbe +99 where m s-1 gave +1; now all agree."""
    ref = samples / GILL
    sonic = windval.open_dataset(ref)
    files = {
        "m s-1": _foreign_wind(tmp_path, sonic, "si", 1.0, "m s-1"),
        "cm s-1": _foreign_wind(tmp_path, sonic, "cm", 0.01, "cm s-1"),
        "knot": _foreign_wind(tmp_path, sonic, "kn", KNOT, "knot"),
        "knot, rad": _foreign_wind(
            tmp_path, sonic, "kn_rad", KNOT, "knot", polar=True, direction_units="rad"
        ),
        "km/h, degree": _foreign_wind(
            tmp_path, sonic, "kmh", 1000.0 / 3600.0, "km/h", polar=True, direction_units="degree"
        ),
    }
    speeds = _pandas_block_speeds(sonic)  # the oracle: +10 % speed, +10 deg direction
    api = {
        u: compare(sonic, windval.open_dataset(p), "300s", min_coverage=0.0).to_dict()
        for u, p in files.items()
    }
    cli = {u: _cli_metrics(tmp_path, ref, p) for u, p in files.items()}
    for units in files:
        got = api[units]
        assert got["n"] == len(speeds) == cli[units]["n"], units
        assert got["speed_mbe"] == pytest.approx(0.1 * speeds.mean(), rel=1e-9), units
        assert got["speed_rmse"] == pytest.approx(0.1 * np.sqrt((speeds**2).mean()), rel=1e-9)
        assert got["direction_mbe"] == pytest.approx(10.0, abs=1e-6), units
        assert got["direction_rmse"] == pytest.approx(10.0, abs=1e-6), units
        for key, value in cli[units].items():
            assert value == pytest.approx(api["m s-1"][key], rel=1e-9, abs=1e-9), (units, key)


@pytest.mark.parametrize(
    ("units", "direction_units", "variable", "said"),
    [
        ("K", None, "east", "units 'K', which are not a speed"),
        (None, None, "east", "has no units attribute"),
        ("m s-1", "1", "dd", "units '1', which are not an angle"),
        ("m s-1", None, "dd", "has no units attribute"),
    ],
)
def test_foreign_wind_in_units_that_are_not_a_speed_is_refused(
    tmp_path, samples, capsys, units, direction_units, variable, said
):
    sonic = windval.open_dataset(samples / GILL)
    polar = variable == "dd"
    bad = _foreign_wind(
        tmp_path, sonic, "bad", 1.0, units, polar=polar, direction_units=direction_units
    )
    assert main(["compare", str(samples / GILL), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"windval: error: {bad}: variable '{variable}'"), err[0]
    assert said in err[0]
    with pytest.raises(DataError, match=said) as caught:
        compare(sonic, windval.open_dataset(bad), "300s")
    assert caught.value.path == str(bad)


def _speed_only_candidate(ref: xr.Dataset, scale: float) -> xr.Dataset:
    """A tilt-method-like series: speed valid, components and direction NaN everywhere."""
    cand = ref.copy()
    cand["wind_speed"] = ref["wind_speed"] * scale
    cand["wind_speed"].attrs = ref["wind_speed"].attrs
    for name in ("eastward_wind", "northward_wind", "wind_from_direction"):
        if name in cand:
            cand[name] = xr.full_like(ref[name], np.nan)
    return cand


def test_a_series_without_direction_is_compared_by_scalar_speed(samples):
    ref = windval.open_dataset(samples / GILL)
    cand = _speed_only_candidate(ref, 1.1)
    result = compare(ref, cand, "300s", min_coverage=0.0, names=("sonic", "tilt"))
    # the oracle: pandas' scalar block means of the valid speeds
    frame = pd.DataFrame(
        {"s": ref["wind_speed"].where(ref["qc_wind_speed"] == 0).values},
        index=pd.DatetimeIndex(ref["time"].values),
    ).dropna()
    means = frame.resample("300s", origin="start_day").mean().dropna()["s"]
    assert result.n == len(means) > 10
    assert result.speed_mbe == pytest.approx(0.1 * means.mean(), rel=1e-9)
    assert result.speed_rmse == pytest.approx(0.1 * np.sqrt((means**2).mean()), rel=1e-9)
    assert np.isnan(result.direction_mbe) and result.n_direction == 0
    assert "speed only: block means of scalar speed (tilt has no direction)" in result.notes


def test_cli_compare_speed_only_netcdf_and_its_sample_count(tmp_path, samples, capsys):
    ref = windval.open_dataset(samples / GILL)
    path = windval.to_netcdf(_speed_only_candidate(ref, 1.0), tmp_path / "tilt.nc")
    assert main(["-v", "compare", str(path), str(samples / GILL)]) == 0
    out = capsys.readouterr()
    assert "speed only: block means of scalar speed (tilt.nc has no direction)" in out.out
    n = int(out.out.split("n = ")[1].split()[0])
    assert n > 10
    steps = ref.sizes["time"]
    assert f"read {path}: netcdf, {steps} time steps" in out.err


def test_comparison_carries_the_iec_line_and_bins_by_hand():
    """One sample per 60-s block: the blocks are the samples, so the line is worked by hand.

    Reference east winds 1, 2, 3, 4 m/s, candidate 1.5, 2, 3.5, 4 (north 0): least squares
    slope Σdx·dy / Σdx² = 4.5/5 = 0.9, offset 2.75 - 0.9 × 2.5 = 0.5; through the origin
    Σxy/Σx² = 32/30; residuals 0.1, -0.3, 0.3, -0.1: SSE 0.2 of SST 4.25 -> R² 1 - 0.2/4.25;
    bins [1, 2): bias 0.5, [2, 3): 0, [3, 4): 0.5, [4, 5): 0; mean |bias| 0.25.
    """
    from tests.validation.helpers import wind_dataset
    from windval.validation import compare

    times = [f"2018-06-05T22:0{k}:00Z" for k in range(4)]
    ref = wind_dataset(times, [1.0, 2.0, 3.0, 4.0], [0.0] * 4)
    cand = wind_dataset(times, [1.5, 2.0, 3.5, 4.0], [0.0] * 4)
    d = compare(ref, cand, "60s").to_dict()
    assert d["n"] == 4
    assert d["slope"] == pytest.approx(0.9)
    assert d["offset"] == pytest.approx(0.5)
    assert d["slope_origin"] == pytest.approx(32 / 30)
    assert d["r2"] == pytest.approx(1 - 0.2 / 4.25)
    assert d["mean_abs_bias"] == pytest.approx(0.25)
    assert [(b["low"], b["n"], b["speed_mbe"]) for b in d["speed_bins"]] == [
        (1.0, 1, pytest.approx(0.5)),
        (2.0, 1, pytest.approx(0.0)),
        (3.0, 1, pytest.approx(0.5)),
        (4.0, 1, pytest.approx(0.0)),
    ]
    (sector,) = d["direction_sectors"]  # from the west: 270 deg
    assert (sector["low"], sector["high"], sector["n"]) == (270.0, 300.0, 4)


def test_compare_each_averages_the_reference_once_and_gives_each_pair_s_comparison(
    samples, monkeypatch
):
    # the module (the package's ``compare`` attribute is the function)
    module = importlib.import_module("windval.validation.compare")
    ref = windval.open_dataset(samples / GILL)
    candidates = {
        "turned": rotated(ref, 10.0, scale=1.1),
        "tilt": _speed_only_candidate(ref, 1.1),
        "scaled": rotated(ref, 0.0, scale=0.9),
    }
    pairs = {
        name: compare(ref, cand, "300s", min_coverage=0.0, names=("sonic", name)).to_dict()
        for name, cand in candidates.items()
    }
    calls = []
    average = module.block_average
    monkeypatch.setattr(
        module, "block_average", lambda ds, *a, **k: calls.append(1) or average(ds, *a, **k)
    )
    found = module.compare_each(ref, candidates, "300s", min_coverage=0.0, reference_name="sonic")
    # the reference once with direction, once speed only (for the tilt), each candidate once
    assert len(calls) == 2 + 3
    assert {name: c.to_dict() for name, c in found.items()} == pairs
    assert pairs["turned"]["direction_mbe"] == pytest.approx(10.0, abs=1e-9)
    assert "speed only: block means of scalar speed (tilt has no direction)" in found["tilt"].notes
