"""The campaign runner on real data: the Crowe et al. (2020) 3DR Solo and sonic files.

Calibration on one day, comparison on the other, both ways; values against pandas block
means of the run's NetCDF products; the same results on a dask.distributed LocalCluster;
the command line.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import windval.campaign
from tests.campaign.conftest import CROWE
from windval.cli import main

PERIOD = 300.0


def _rows(run, key="comparisons"):
    return {r["name"]: r for r in json.loads(run.summary.read_text())[key]}


@pytest.fixture(scope="module")
def crowe_run(samples, tmp_path_factory):
    out = tmp_path_factory.mktemp("crowe") / "out"
    data = samples / "uas" / "crowe2020_solo_sonic"
    return windval.campaign.run(CROWE, out, data=data)


def test_crowe_calibrates_on_one_day_and_compares_on_the_other(crowe_run):
    run = crowe_run
    rows = _rows(run)
    summary = json.loads(run.summary.read_text())
    assert summary["twin"] is False and "truth" not in summary
    fits = {c["day"]: c["fit_flights"] for c in summary["calibration"]}
    assert fits == {"2020-03-26": ["solo-0602"], "2020-06-02": ["solo-0326"]}
    for day, other in (("2020-03-26", "drone_and_sonic_data_060320"), ("2020-06-02", "032620")):
        text = (run.out / "aircraft" / f"calibrated-for-{day}.yaml").read_text()
        assert other in text  # the tilt calibration's source: the other day's file
    sonic = xr.open_dataset(run.out / "netcdf" / "sonic.nc")
    for flight, (lo, hi) in {
        "solo-0326": ("2020-03-26T17:56", "2020-03-26T18:48"),
        "solo-0602": ("2020-06-02T19:36", "2020-06-02T20:24"),
    }.items():
        est = xr.open_dataset(run.out / "netcdf" / "estimates" / f"{flight}.calibrated.nc")
        lo_t, hi_t = np.datetime64(lo), np.datetime64(hi)
        est = est.isel(time=np.flatnonzero((est.time.values >= lo_t) & (est.time.values < hi_t)))
        # both have a direction (the tilt azimuth at the assumed heading 0, reader option
        # heading_deg, and the sonic's): 300-s vector means, speed and direction from them
        means = []
        for d in (sonic, est):
            ok = np.isfinite(d["eastward_wind"].values) & np.isfinite(d["northward_wind"].values)
            if "qc_wind_speed" in d:
                ok &= d["qc_wind_speed"].values == 0
            idx = pd.DatetimeIndex(d.time.values[ok])
            uv = pd.DataFrame(
                {"u": d["eastward_wind"].values[ok], "v": d["northward_wind"].values[ok]}, idx
            )
            g = uv.resample("300s", origin="epoch")
            m, n = g.mean(), g.count()["u"]
            means.append(m[np.minimum(n * 1.0 / PERIOD, 1.0) >= 0.75])
        both = pd.concat(means, axis=1, join="inner", keys=["ref", "uas"])
        speed = {k: np.hypot(both[k]["u"], both[k]["v"]).values for k in ("ref", "uas")}
        frm = {
            k: np.degrees(np.arctan2(-both[k]["u"], -both[k]["v"])).values for k in ("ref", "uas")
        }
        diff = speed["uas"] - speed["ref"]
        ddir = (frm["uas"] - frm["ref"] + 180.0) % 360.0 - 180.0
        row = rows[f"hover-300s/{flight}/sonic/calibrated"]
        assert row["n"] == diff.size > 3
        assert row["speed_mbe"] == pytest.approx(diff.mean(), abs=1e-9)
        assert row["speed_rmse"] == pytest.approx(np.sqrt(np.mean(diff**2)), abs=1e-9)
        assert row["speed_only"] is False and row["n_direction"] == row["n"]
        assert row["direction_rmse"] == pytest.approx(np.sqrt(np.mean(ddir**2)), abs=1e-6)
        # the tilt method beside a sonic: within 1 m/s and 20 deg, as on the real Solo data
        assert row["speed_rmse"] < 1.0 and row["direction_rmse"] < 20.0
        # the tilt method beside a sonic: within 1 m/s, as on the real Solo data
        assert row["speed_rmse"] < 1.0


def test_dask_local_cluster_gives_the_serial_results(crowe_run, samples, tmp_path):
    import dask
    from distributed import Client, LocalCluster

    data = samples / "uas" / "crowe2020_solo_sonic"
    # worker processes: HDF5 (netCDF4) is not thread-safe, so threads of one process could
    # read and write NetCDF products at the same time. Spawned, as the campaign's own
    # clusters are: a worker forked from this multi-threaded test process hung in CI on a
    # logging stream lock held by another thread at the fork
    with (
        dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}),
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        run = windval.campaign.run(CROWE, tmp_path / "out", data=data, client=client)
    assert _rows(run) == _rows(crowe_run)
    assert len(run.made) == len(crowe_run.records)


def test_cli_runs_crowe_on_real_data(samples, tmp_path, capsys):
    data = samples / "uas" / "crowe2020_solo_sonic"
    args = ["campaign", str(CROWE), "--data", str(data), "--out", str(tmp_path / "o")]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "products made" in out and "report.html" in out
    assert main([*args, "-q"]) == 0
    assert capsys.readouterr().out == ""
