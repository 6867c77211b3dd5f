"""The campaign runner on a reduced Kentland day (its twin), and the notebook on that day.

Values are checked against independent computations from the run's NetCDF products: block
means with pandas, speed and direction with MetPy, differences by hand; compliance with the
IOOS compliance checker. The real-data runs (Crowe et al. 2020) are in test_real_data.py.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import metpy.calc as mpcalc
import nbformat
import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml
from metpy.units import units
from nbclient import NotebookClient

import windval
import windval.campaign
from tests.campaign.conftest import reduced_kentland
from tests.conftest import cf_high_priority_failures
from windval.cli import main
from windval.errors import ConfigError
from windval.validation.averages import profile_average
from windval.validation.metrics import ROW_KEYS
from windval.validation.windows import profile_comparison

PERIOD = 300.0


def _rows(run, key="comparisons"):
    return {r["name"]: r for r in json.loads(run.summary.read_text())[key]}


def _valid(ds: xr.Dataset, names=("eastward_wind", "northward_wind")) -> np.ndarray:
    ok = np.ones(ds.sizes["time"], dtype=bool)
    for n in names:
        ok &= np.isfinite(ds[n].values)
        if f"qc_{n}" in ds:
            ok &= ds[f"qc_{n}"].values == 0
    return ok


def _blocks(ds: xr.Dataset, sample_s: float, *, mid: np.ndarray | None = None) -> pd.DataFrame:
    """300-s vector means of valid samples, blocks aligned to 00:00 UTC, 75 % coverage."""
    ok = _valid(ds)
    t = (mid if mid is not None else ds["time"].values)[ok]
    df = pd.DataFrame(
        {"e": ds["eastward_wind"].values[ok], "n": ds["northward_wind"].values[ok]},
        index=pd.DatetimeIndex(t),
    )
    g = df.resample(f"{PERIOD:g}s", origin="epoch")
    means, count = g.mean(), g.count()["e"]
    keep = np.minimum(count * sample_s / PERIOD, 1.0) >= 0.75
    means = means[keep]
    u, v = means["e"].values * units("m/s"), means["n"].values * units("m/s")
    means["speed"] = mpcalc.wind_speed(u, v).m
    means["direction"] = mpcalc.wind_direction(u, v, convention="from").m
    return means


def _differences(ref: pd.DataFrame, cand: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    both = pd.merge(ref, cand, left_index=True, right_index=True, suffixes=("_r", "_c"))
    ds = both["speed_c"].values - both["speed_r"].values
    dd = ((both["direction_c"].values - both["direction_r"].values + 180.0) % 360.0) - 180.0
    return ds, dd


def _check(row, ds, dd):
    assert row["n"] == ds.size > 0
    assert row["speed_mbe"] == pytest.approx(np.mean(ds), abs=1e-9)
    assert row["speed_rmse"] == pytest.approx(np.sqrt(np.mean(ds**2)), abs=1e-9)
    assert row["direction_mbe"] == pytest.approx(np.mean(dd), abs=1e-7)
    assert row["direction_rmse"] == pytest.approx(np.sqrt(np.mean(dd**2)), abs=1e-7)


# --------------------------------------------------------------------------- the twin day


def test_every_output_exists(kentland_run):
    _, run = kentland_run
    out = run.out
    assert run.plan.twin and (out / "twin" / "flights" / "hover-1805.bin").is_file()
    for name in ("sonic", "sr-sodar", "lr-sodar"):
        assert (out / "netcdf" / f"{name}.nc").is_file()
    for sodar in ("sr-sodar", "lr-sodar"):
        assert (out / "netcdf" / f"{sodar}.interference.nc").is_file()
        assert (out / "tables" / f"reliability_{sodar}.csv").is_file()
        assert (out / "figures" / f"reliability_{sodar}.png").is_file()
    for flight in ("hover-1805", "profile-1844"):
        for model in ("identified", "published"):
            assert (out / "netcdf" / "estimates" / f"{flight}.{model}.nc").is_file()
        assert (out / "figures" / f"truth_{flight}.png").is_file()
    assert (out / "netcdf" / "blocks.nc").is_file()
    assert (out / "aircraft" / "identified.yaml").is_file()
    for table in (
        "sonic-vs-sr-sodar",
        "sr-vs-lr-sodar",
        "hover",
        "profiles",
        "profiles_by_height",
        "truth",
        "identification",
    ):
        assert (out / "tables" / f"{table}.csv").is_file(), table
    figures = {p.name for p in (out / "figures").glob("*.png")}
    assert "sonic-vs-sr-sodar_sonic_10m.png" in figures
    assert {f"sr-vs-lr-sodar_sr-sodar_{h}m.png" for h in (30, 70, 110)} <= figures
    assert "sonic-vs-sr-sodar_sonic_10m_scatter.png" in figures  # the IEC-style scatter
    assert "hover_hover-1805.png" in figures
    assert {"profiles_profile-1844_sr-sodar.png", "profiles_profile-1844_lr-sodar.png"} <= figures
    assert any(f.startswith("identification_") for f in figures)
    # issue 18: bias per speed bin, each SoDAR's time-height view
    assert {"sonic-vs-sr-sodar_speed_bins.png", "sr-vs-lr-sodar_speed_bins.png"} <= figures
    assert {"hover_sonic_speed_bins.png", "hover_sr-sodar_speed_bins.png"} <= figures
    assert {"time_height_sr-sodar.png", "time_height_lr-sodar.png"} <= figures
    assert run.summary.is_file() and run.report.is_file()


def test_summary_json_schema(kentland_run):
    _, run = kentland_run
    summary = json.loads(run.summary.read_text())
    assert summary["twin"] is True and summary["campaign"] == "kentland-2018"
    assert set(summary["models"]) == {"identified", "published"}
    for key in ("comparisons", "truth"):
        assert summary[key], key
        for row in summary[key]:
            assert {"name", *ROW_KEYS} <= set(row), row["name"]
            assert isinstance(row["n"], int)
            for k in ("speed_mbe", "speed_rmse", "direction_mbe", "direction_rmse"):
                assert row[k] is None or math.isfinite(row[k])
    names = _rows(run)
    assert {"sonic-vs-sr-sodar/sonic@10m"} | {
        f"sr-vs-lr-sodar/sr-sodar@{h}m" for h in (30, 70, 110)
    } <= set(names)
    for model in ("identified", "published"):
        for ref in ("sonic", "sr-sodar"):
            assert f"hover/hover-1805/{ref}/{model}" in names
            assert f"hover/all/{ref}/{model}" in names
        for sodar in ("sr-sodar", "lr-sodar"):
            row = names[f"profiles/profile-1844/{sodar}/{model}"]
            assert row["stationarity"] in ("valid", "inconclusive")
    truth = {(r["name"], r["model"]) for r in summary["truth"]}
    assert truth == {
        (f, m) for f in ("hover-1805", "profile-1844") for m in ("identified", "published")
    }
    assert summary["identification"]["rates"] == [0.0, 1.5]


def test_sonic_vs_sodar_row_from_the_netcdf_products_with_pandas(kentland_run):
    _, run = kentland_run
    sonic = xr.open_dataset(run.out / "netcdf" / "sonic.nc")
    sr = xr.open_dataset(run.out / "netcdf" / "sr-sodar.nc").sel(height=10.0)
    lo, hi = np.datetime64("2018-06-05T22:00"), np.datetime64("2018-06-05T23:05")  # EDT + 4 h
    sonic = sonic.isel(time=np.flatnonzero((sonic.time.values >= lo) & (sonic.time.values < hi)))
    sr = sr.isel(time=np.flatnonzero((sr.time.values >= lo) & (sr.time.values < hi)))
    step = float(np.median(np.diff(sonic.time.values)) / np.timedelta64(1, "s"))
    bounds = sr["time_bounds"].values
    mid = bounds[:, 0] + (bounds[:, 1] - bounds[:, 0]) / 2
    ds, dd = _differences(_blocks(sonic, step), _blocks(sr, PERIOD, mid=mid))
    _check(_rows(run)["sonic-vs-sr-sodar/sonic@10m"], ds, dd)
    table = pd.read_csv(run.out / "tables" / "sonic-vs-sr-sodar.csv")
    assert list(table["sensor"]) == ["sonic", "sr-sodar"]
    assert table["speed_mbe_m_s"][0] == pytest.approx(np.mean(ds), abs=0.006)
    assert table["n_blocks"][0] == ds.size


def test_hover_rows_and_absolute_value_average_from_the_products(kentland_run):
    _, run = kentland_run
    sonic = xr.open_dataset(run.out / "netcdf" / "sonic.nc")
    est = xr.open_dataset(run.out / "netcdf" / "estimates" / "hover-1805.identified.nc")
    lo, hi = np.datetime64("2018-06-05T22:05"), np.datetime64("2018-06-05T22:15")
    est = est.isel(time=np.flatnonzero((est.time.values >= lo) & (est.time.values < hi)))
    est = est.isel(time=np.flatnonzero(np.abs(est["height"].values - 10.0) <= 5.0))
    step = float(np.median(np.diff(sonic.time.values)) / np.timedelta64(1, "s"))
    ds, dd = _differences(_blocks(sonic, step), _blocks(est, 0.1))
    assert ds.size == 2  # 18:05-18:10 and 18:10-18:15 EDT: the paper's two rows
    _check(_rows(run)["hover/hover-1805/sonic/identified"], ds, dd)
    table = pd.read_csv(run.out / "tables" / "hover.csv")
    last = table[(table["model"] == "identified") & (table["flight"] == "absolute value average")]
    assert float(last["speed_bias_sonic_m_s"].iloc[0]) == pytest.approx(
        np.mean(np.abs(ds)), abs=0.006
    )


def test_truth_rows_from_the_truth_files(kentland_run):
    _, run = kentland_run
    truth = xr.open_dataset(run.out / "twin" / "truth" / "hover-1805.nc")
    rows = {(r["name"], r["model"]): r for r in json.loads(run.summary.read_text())["truth"]}
    lo, hi = np.datetime64("2018-06-05T22:05"), np.datetime64("2018-06-05T22:15")
    for model in ("identified", "published"):
        est = xr.open_dataset(run.out / "netcdf" / "estimates" / f"hover-1805.{model}.nc")
        parts = []
        for d in (truth, est):
            d = d.isel(time=np.flatnonzero((d.time.values >= lo) & (d.time.values < hi)))
            parts.append(d.isel(time=np.flatnonzero(np.abs(d["height"].values - 10.0) <= 5.0)))
        ds, dd = _differences(_blocks(parts[0], 0.1), _blocks(parts[1], 0.1))
        _check(rows[("hover-1805", model)], ds, dd)


#: One product of each writer (an instrument with its QC and interference flags, an estimate,
#: the fused grid); the slow run checks every product.
_COMPLIANCE = (
    "sr-sodar.nc",
    "estimates/profile-1844.identified.nc",
    "blocks.nc",
)


def test_profile_rows_of_each_model_are_windval_validation_profile_comparisons(kentland_run):
    # the runner averages each SoDAR once per flight and differences every model against
    # those means; windval.validation.profile_comparison on each model must agree
    _, run = kentland_run
    comp = run.plan.campaign.comparison("profiles")
    est = {
        m: windval.open_dataset(run.out / "netcdf" / "estimates" / f"profile-1844.{m}.nc").load()
        for m in ("identified", "published")
    }

    def span(ds, prefix):
        return tuple(np.datetime64(ds.attrs[f"{prefix}_{k}"].rstrip("Z")) for k in ("start", "end"))

    spans = [
        span(xr.open_dataset(run.out / "netcdf" / "estimates" / f"{f}.identified.nc"), "flight")
        for f in ("hover-1805", "profile-1844")
    ]
    flight = spans[1]
    rows = _rows(run)
    for sodar_name in ("sr-sodar", "lr-sodar"):
        sodar = windval.open_dataset(run.out / "netcdf" / f"{sodar_name}.nc").load()
        wind = ("eastward_wind", "northward_wind", "wind_speed", "wind_from_direction")
        keep = [v for v in sodar.data_vars if v in wind or v[3:] in wind or v == "time_bounds"]
        sodar = sodar[keep].sel(height=slice(5.0, 125.0))  # the profile's 10-120 m bins
        for model, e in est.items():
            t0, t1 = span(e, "climb")
            climb = e.isel(time=np.flatnonzero((e.time.values >= t0) & (e.time.values < t1)))
            profile = profile_average(climb, comp.bin_m)
            diff, verdict = profile_comparison(
                profile, sodar, flight, before="15min", after="15min", flights=spans
            )
            ds = diff["wind_speed_difference"].values
            dd = diff["wind_from_direction_difference"].values
            row = rows[f"profiles/profile-1844/{sodar_name}/{model}"]
            assert row["stationarity"] == verdict.label
            assert row["n"] == np.isfinite(ds).sum() > 0
            assert row["speed_mbe"] == pytest.approx(np.nanmean(ds), abs=1e-9)
            assert row["speed_rmse"] == pytest.approx(np.sqrt(np.nanmean(ds**2)), abs=1e-9)
            assert row["direction_mbe"] == pytest.approx(np.nanmean(dd), abs=1e-7)


def test_netcdf_products_are_compliance_checker_clean(kentland_run, tmp_path):
    _, run = kentland_run
    for name in _COMPLIANCE:
        assert cf_high_priority_failures(run.out / "netcdf" / name, tmp_path) == [], name


@pytest.mark.slow
def test_every_netcdf_product_is_compliance_checker_clean(kentland_run, tmp_path):
    _, run = kentland_run
    paths = sorted((run.out / "netcdf").rglob("*.nc")) + sorted(
        (run.out / "twin" / "truth").glob("*.nc")
    )
    assert len(paths) > len(_COMPLIANCE)
    for path in paths:
        assert cf_high_priority_failures(path, tmp_path) == [], path.name


def test_report_is_self_contained(kentland_run):
    _, run = kentland_run
    html = run.report.read_text()
    figures = list((run.out / "figures").glob("*.png"))
    assert html.count('src="data:image/png;base64,') == len(figures)
    assert "http://" not in html.replace("http://www.w3.org", "") and "https://" not in html
    assert 'src="figures/' not in html and "<link" not in html
    for table in ("sonic-vs-sr-sodar", "hover", "profiles", "truth", "identification"):
        assert f"tables/{table}.csv" in html
    # the list of figures: every file once, linked to the figure with its caption
    listed = html[html.index("<h2>Figures</h2>") : html.index("<h2>Aircraft models</h2>")]
    for f in figures:
        assert listed.count(f">figures/{f.name}</a>") == 1, f.name
    assert html.count('<figure id="figure-') == len(figures)


def test_a_second_run_skips_everything_and_an_edit_remakes_what_depends_on_it(
    kentland_run, tmp_path
):
    path, run = kentland_run
    out = tmp_path / "out"
    shutil.copytree(run.out, out)
    # the manifest's paths are relative to the run folder: a copy is up to date at once
    campaign = path
    again = windval.campaign.run(campaign, out)
    assert again.made == [] and "twin" in again.skipped
    # a raw file touched with the same content: still up to date (its hash decides)
    raw = out / "twin" / "sr-sodar" / "20180605.dat"
    raw.touch()
    assert windval.campaign.run(campaign, out).made == []
    # a comparison edited: only its validation part and the report are made again
    data = yaml.safe_load(path.read_text())
    data["comparisons"][0]["period"] = "600s"
    edited = tmp_path / "edited.yaml"
    edited.write_text(yaml.safe_dump(data, sort_keys=False))
    result = windval.campaign.run(edited, out)
    assert set(result.made) == {"series/sonic-vs-sr-sodar", "report"}
    # a figure deleted: its part is made again (the same figure: the report stays as it is)
    figure = out / "figures" / "hover_hover-1805.png"
    before = figure.read_bytes()
    figure.unlink()
    result = windval.campaign.run(edited, out)
    assert set(result.made) == {"hover/hover"}
    assert figure.read_bytes() == before
    # so is a SoDAR's time-height view (an output of its reliability task)
    (out / "figures" / "time_height_sr-sodar.png").unlink()
    assert set(windval.campaign.run(edited, out).made) == {"reliability/sr-sodar"}
    assert (out / "figures" / "time_height_sr-sodar.png").is_file()


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("edit", "args", "message"),
    [
        (
            lambda d: d["comparisons"][0].update(reference="sonik"),
            [],
            r"kentland-reduced\.yaml:\d+: comparisons\.0\.reference: unknown instrument 'sonik'",
        ),
        (lambda d: d.pop("twin"), [], r"data folder no-real-data-here does not exist"),
        (None, ["--window", "18:00"], r"'18:00' is not HH:MM-HH:MM"),
        (None, ["--window", "19:00-18:00"], r"window: the end must be after the start"),
        (None, ["--workers", "2", "--scheduler", "tcp://x:1"], r"--scheduler or --workers"),
        (None, ["--data", "/no/such/folder"], r"--data: no folder"),
    ],
)
def test_cli_bad_input_is_one_line(tmp_path, capsys, edit, args, message):
    path = reduced_kentland(tmp_path)
    if edit is not None:
        data = yaml.safe_load(path.read_text())
        edit(data)
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    status = main(["campaign", str(path), "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and err[0].startswith("windval: error: ")
    assert __import__("re").search(message, err[0]), err[0]


def test_the_output_folder_is_never_the_data_folder(tmp_path):
    path = reduced_kentland(tmp_path)
    (tmp_path / "data").mkdir()
    with pytest.raises(ConfigError, match="never writes over raw data"):
        windval.campaign.run(path, tmp_path / "data", data=tmp_path / "data")


# --------------------------------------------------------------------------- the whole day


@pytest.mark.slow
def test_the_whole_kentland_day(tmp_path):
    run = windval.campaign.run("kentland-2018", tmp_path / "out")
    summary = json.loads(run.summary.read_text())
    assert len(summary["flights"]) == 15
    hovers = [r for r in summary["truth"] if r["name"].startswith("hover-")]
    assert len(hovers) == 6
    assert {r["stationarity"] for r in summary["comparisons"] if r.get("kind") == "profile"} <= {
        "valid",
        "inconclusive",
    }

    # against the twin's truth (pooled over the 300-s blocks; docs/campaigns.md measured
    # 0.32 m/s and 4.5 deg for the hovers, 0.48 m/s for the profiles with the identified
    # model; the published model 1.75 and 2.75 m/s, a fraction of the wind)
    def pooled(model, kind, key):
        rows = [r for r in summary["truth"] if r["model"] == model and r["kind"] == kind]
        n = sum(r["n"] for r in rows)
        return math.sqrt(sum(r["n"] * r[key] ** 2 for r in rows) / n)

    assert pooled("identified", "hover", "speed_rmse") < 0.45
    assert pooled("identified", "hover", "direction_rmse") < 8.0
    assert pooled("identified", "profile", "speed_rmse") < 0.7
    for kind in ("hover", "profile"):
        identified = pooled("identified", kind, "speed_rmse")
        assert pooled("published", kind, "speed_rmse") > 3 * identified


# --------------------------------------------------------------------------- the notebook

# docs/notebooks/kentland-2018.ipynb on the reduced day (in this file, so that pytest-xdist's
# --dist loadfile makes the reduced day once for both)
NOTEBOOK = Path(__file__).resolve().parents[2] / "docs" / "notebooks" / "kentland-2018.ipynb"


def test_the_kentland_notebook_runs_on_the_reduced_day(kentland_run, tmp_path, monkeypatch):
    path, run = kentland_run
    # the notebook's run finds every product up to date: it runs in seconds
    monkeypatch.setenv("WINDVAL_CAMPAIGN", str(path))
    monkeypatch.setenv("WINDVAL_OUT", str(run.out))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = json.dumps([o.get("text", "") for o in outputs])
    assert "0 products made" in text  # everything was up to date


def test_headline_pools_the_blocks_from_the_truth_files(kentland_run):
    _, run = kentland_run
    summary = json.loads(run.summary.read_text())
    head = {(r["kind"], r["model"], r["ascent_rate"]): r for r in summary["headline"]["truth"]}
    assert {k[:2] for k in head} == {
        (k, m) for k in ("hover", "profile") for m in ("identified", "published")
    }
    assert ("profile", "identified", 1.5) in head  # per rate, beside all rates (None)
    truth = xr.open_dataset(run.out / "twin" / "truth" / "hover-1805.nc")
    lo, hi = np.datetime64("2018-06-05T22:05"), np.datetime64("2018-06-05T22:15")
    est = xr.open_dataset(run.out / "netcdf" / "estimates" / "hover-1805.identified.nc")
    parts = []
    for d in (truth, est):
        d = d.isel(time=np.flatnonzero((d.time.values >= lo) & (d.time.values < hi)))
        parts.append(d.isel(time=np.flatnonzero(np.abs(d["height"].values - 10.0) <= 5.0)))
    ds, _ = _differences(_blocks(parts[0], 0.1), _blocks(parts[1], 0.1))
    hover = head[("hover", "identified", None)]  # the reduced day's one hover
    assert hover["n"] == ds.size
    assert hover["speed_rmse"] == pytest.approx(np.sqrt(np.mean(ds**2)), abs=0.006)
    assert hover["mean_abs_bias"] == pytest.approx(np.mean(np.abs(ds)), abs=0.006)
    refs = {(r["reference"], r["model"]) for r in summary["headline"]["references"]}
    assert ("sonic", "identified") in refs and ("sr-sodar", "published") in refs
    pairs = {r["name"] for r in summary["headline"]["sensors"]}
    assert "sonic-vs-sr-sodar/sonic@10m" in pairs
    assert "Headline" in run.report.read_text()


def test_calibrate_trim_writes_the_trim_the_campaign_fitted_on_the_same_log(kentland_run, tmp_path):
    # hover-1805 flies its trim sweep before the hover: `windval calibrate --trim` on its log
    # (one flight pools to itself) writes the trim the campaign's estimate noted
    _, run = kentland_run
    log = run.out / "twin" / "flights" / "hover-1805.bin"
    est = windval.open_dataset(run.out / "netcdf" / "estimates" / "hover-1805.identified.nc")
    out = tmp_path / "trimmed.yaml"
    ident = str(run.out / "aircraft" / "identified.yaml")
    args = ["calibrate", "--trim", str(log), "-o", str(out), "--aircraft", ident]
    assert main([*args, "--option", "rate_hz=10", "-q"]) == 0
    trim = windval.load_aircraft(out).conventions.attitude_trim
    noted = est.attrs["attitude_trim_source"]
    assert f"roll {trim['phi'].value:+.2f} +- {trim['phi'].se:.2f} deg" in noted
    assert f"pitch {trim['theta'].value:+.2f} +- {trim['theta'].se:.2f} deg" in noted
