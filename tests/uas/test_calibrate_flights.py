"""Issue 17: calibration over many flights, each on its own clock and reference;
leave-one-flight-out validation and the check flights' metrics, against an independent
computation (pandas resampling and numpy's polyfit) on the real Crowe (2020) Solo data."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pandas as pd
import pytest

import windval
from windval.cli import main
from windval.config.aircraft import load_aircraft
from windval.uas.calibration import Flight, calibrate_flights
from windval.uas.calibration.flights import MIN_LEVEL_SIGMA_DEG

CROWE = "uas/crowe2020_solo_sonic/"
DAYS = {"mar": "data_032620-concat-solo.csv", "jun": "drone_and_sonic_data_060320-concat-solo.csv"}
RELATIVE = [
    "--option", "preset=crowe2020_solo", "--option", "time_column=t",
    "--option", "time_format=elapsed_s", "--option", "start_time=2021-01-01T00:00:00Z",
]  # fmt: skip


@pytest.fixture(scope="module")
def pieces(samples, tmp_path_factory):
    """Each day's three hovers (split at the gaps) as CSV logs with their own relative
    clock (seconds from their first row)."""
    out = tmp_path_factory.mktemp("crowe_pieces")
    paths = {}
    for tag, name in DAYS.items():
        x = pd.read_csv(samples / CROWE / name)
        t = pd.to_datetime(x["datetime"].str[:19])
        cut = [0, *np.flatnonzero(t.diff().dt.total_seconds() > 5), len(x)]
        for k, (a, b) in enumerate(itertools.pairwise(cut)):
            p = x.iloc[a:b].drop(columns="datetime")
            p.insert(0, "t", (t.iloc[a:b] - t.iloc[a]).dt.total_seconds().to_numpy())
            p.to_csv(out / f"{tag}{k}.csv", index=False)
            paths.setdefault(tag, []).append(out / f"{tag}{k}.csv")
    return paths


def _oracle_windows(path, window=60):
    """60-s means from the piece's own start, windows with at least half their samples."""
    x = pd.read_csv(path)
    tilt = np.arccos(np.cos(np.radians(x["solo_roll"])) * np.cos(np.radians(x["solo_pitch"])))
    ref = x["sonic_wind"] if "sonic_wind" in x else x["solo_wind"]
    df = pd.DataFrame({"tilt": tilt, "ref": ref, "w": (x["t"] // window).astype(int)})
    g = df.dropna().groupby("w")
    m = g.mean()
    return m[g.size() >= window / 2]


def test_many_flights_on_their_own_clocks_lofo_and_check(pieces, tmp_path, capsys):
    out, js = tmp_path / "solo.yaml", tmp_path / "solo.json"
    args = ["calibrate", *map(str, pieces["mar"]), "-o", str(out), *RELATIVE, "--average", "60",
            "--json", str(js)]  # fmt: skip
    for c in pieces["jun"]:
        args += ["--check", str(c)]
    assert main(args) == 0
    summary = json.loads(js.read_text())
    # leave one flight out, by hand: polyfit on the two other pieces, errors on the third
    wins = [_oracle_windows(p) for p in pieces["mar"]]
    errs = []
    for k, held in enumerate(wins):
        rest = pd.concat([w for j, w in enumerate(wins) if j != k])
        a, b = np.polyfit(rest["tilt"], rest["ref"], 1)
        errs.append(a * held["tilt"] + b - held["ref"])
    e = pd.concat(errs)
    lofo = summary["leave_one_flight_out"]["tilt"]["hover"]
    assert lofo["n"] == e.size
    # (windval's 1-Hz state grid and interpolated reference differ slightly from the rows)
    assert lofo["speed_rmse"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=0.02)
    assert lofo["speed_mbe"] == pytest.approx(np.mean(e), abs=0.01)
    assert set(lofo) == {"n", "speed_rmse", "speed_mbe", "r", "direction_rmse"}
    # the check flights with the fit of all three March pieces
    allm = pd.concat(wins)
    a, b = np.polyfit(allm["tilt"], allm["ref"], 1)
    jun = pd.concat([_oracle_windows(p) for p in pieces["jun"]])
    ec = a * jun["tilt"] + b - jun["ref"]
    check = summary["check"]["tilt"]["hover"]
    assert check["n"] == ec.size
    assert check["speed_mbe"] == pytest.approx(np.mean(ec), abs=0.02)
    assert check["speed_rmse"] == pytest.approx(np.sqrt(np.mean(ec**2)), abs=0.02)
    ac = load_aircraft(out)
    assert ac.tilt_calibration.calibrated and ac.tilt_calibration.assumed
    # one truth: the models' envelope is the calibration's (these exports have no vertical
    # speed: a hover, widened by 0.25 m/s), not the base Solo's -0.25 to 2.25 m/s
    assert ac.envelope.climb_rate_min.value == -0.25 and ac.envelope.climb_rate_max.value == 0.25
    # three flights are too few to measure the level error: the default is assumed
    assert ac.tilt_calibration.level_sigma.value == 0.5
    assert any("level error" in a for a in ac.tilt_calibration.assumed)
    text = capsys.readouterr().out
    assert "leave one flight out, tilt, hover" in text and "assumed: X_theta" in text


def test_reference_count_must_match(pieces, tmp_path, capsys):
    ref = str(pieces["mar"][0])
    args = ["calibrate", *map(str, pieces["mar"]), "-o", str(tmp_path / "x.yaml"), *RELATIVE,
            "--reference", ref, "--reference", ref]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "2 --reference files for 3 logs" in err[0]
    assert not (tmp_path / "x.yaml").exists()


def test_directions_from_the_heading_the_export_implies(pieces, tmp_path):
    # Issue 17, directions: the Crowe Solo export has no heading column, but its own
    # direction (solo_wind_dir) is the lean azimuth at heading 0 on 96 % of its rows; a
    # user mapping reads that heading (north) and the sonic's direction is the reference's.
    mapping = tmp_path / "heading.yaml"
    mapping.write_text("columns:\n  attitude.yaw: {column: solo_wind_dir, scale: 0.0}\n")
    js = tmp_path / "d.json"
    out = str(tmp_path / "d.yaml")
    args = ["-q", "calibrate", *map(str, pieces["mar"]), "-o", out, *RELATIVE,
            "--option", f"mapping={mapping}", "--average", "60", "--json", str(js)]  # fmt: skip
    assert main(args) == 0
    got = json.loads(js.read_text())["leave_one_flight_out"]["tilt"]["hover"]["direction_rmse"]
    # by hand: the lean azimuth of each 60-s window's mean attitude against the window's
    # vector-mean sonic direction (windows above 1 m/s)
    diffs = []
    for p in pieces["mar"]:
        x = pd.read_csv(p)
        ref = x["sonic_wind"]
        d = np.radians(x["sonic_wind_dir"])
        df = pd.DataFrame(
            {
                "roll": np.radians(x["solo_roll"]),
                "pitch": np.radians(x["solo_pitch"]),
                "wn": -ref * np.cos(d),
                "we": -ref * np.sin(d),
                "s": ref,
                "w": (x["t"] // 60).astype(int),
            }
        ).dropna()
        g = df.groupby("w")
        m = g.mean()[g.size() >= 30]
        est = np.degrees(np.arctan2(np.sin(m["roll"]), -np.cos(m["roll"]) * np.sin(m["pitch"])))
        obs = np.degrees(np.arctan2(-m["we"], -m["wn"]))
        dd = (est - obs + 180) % 360 - 180
        diffs.append(dd[m["s"] > 1.0])
    dd = pd.concat(diffs)
    assert got == pytest.approx(np.sqrt(np.mean(dd**2)), abs=1.0)
    assert 3.0 < got < 15.0  # the March hovers: 7.6 deg


def _oracle_level(paths, window=60):
    """The flight-to-flight level error [deg] by hand: each piece's mean leave-one-out error
    (numpy's polyfit on the other pieces' 60-s windows), their variance beyond their random
    part, through the pooled slope."""
    wins = [_oracle_windows(p, window) for p in paths]
    means, random_var = [], []
    for k, held in enumerate(wins):
        rest = pd.concat([w for j, w in enumerate(wins) if j != k])
        a, b = np.polyfit(rest["tilt"], rest["ref"], 1)
        e = a * held["tilt"] + b - held["ref"]
        means.append(e.mean())
        random_var.append(e.var(ddof=1) / e.size)
    a_all = np.polyfit(pd.concat(wins)["tilt"], pd.concat(wins)["ref"], 1)[0]
    return np.degrees(np.sqrt(np.var(means, ddof=1) - np.mean(random_var)) / a_all)


def test_one_days_flights_measure_the_flight_to_flight_level_and_assume_the_day_to_day(
    pieces, tmp_path
):
    # the six pieces on one relative day (2021-01-01): March and June both, so that the
    # pieces differ by a real level offset (the Solo's two days, 0.42 deg)
    out = tmp_path / "one-day.yaml"
    paths = [*pieces["mar"], *pieces["jun"]]
    args = ["-q", "calibrate", *map(str, paths), "-o", str(out), *RELATIVE,
            "--average", "60", "--curve", "linear"]  # fmt: skip
    assert main(args) == 0
    tc = load_aircraft(out).tilt_calibration
    oracle = _oracle_level(paths)
    assert 0.1 < oracle < 0.5
    assert tc.flight_level_sigma.value == pytest.approx(oracle, rel=0.1)
    assert tc.level_sigma.value == 0.5  # one day cannot see the day-to-day level: assumed
    assert any("level error" in a for a in tc.assumed)
    assert [str(d) for d in tc.dates] == ["2021-01-01"]
    # a flight on that day gets the flight-to-flight level, one on the next day the
    # day-to-day one; the systematic SE by hand: sqrt(x² σa² + σb² + 2xρσaσb + (a σlevel)²)
    opts = {"preset": "crowe2020_solo", "time_column": "t", "time_format": "elapsed_s"}
    ac = load_aircraft(out)
    for start, level in (("2021-01-01T00:00:00Z", oracle), ("2021-01-02T00:00:00Z", 0.5)):
        state = windval.open_state(pieces["jun"][0], **opts, start_time=start)
        est = windval.estimate_wind(state, ac, "tilt")
        x = np.arccos(
            np.cos(np.radians(state["platform_roll"].values))
            * np.cos(np.radians(state["platform_pitch"].values))
        )
        sa, sb, rho = tc.a.se, tc.b.se, tc.ab_correlation
        var = x**2 * sa**2 + sb**2 + 2 * x * rho * sa * sb + (tc.a.value * np.radians(level)) ** 2
        got = est["wind_speed_systematic_error"].values
        ok = np.isfinite(got)
        np.testing.assert_allclose(got[ok], np.sqrt(var[ok]), rtol=0.1 if level < 0.5 else 1e-9)
        assert ("flight-to-flight" if level < 0.5 else "day to day") in est.attrs["windval_notes"]


def test_flights_on_several_days_measure_the_day_to_day_level(pieces):
    # March's pieces on 2021-01-01 and June's on 2021-01-02: the scatter of the flights
    # holds the day-to-day level, which is then measured, not assumed
    opts = {"preset": "crowe2020_solo", "time_column": "t", "time_format": "elapsed_s"}
    fl = []
    for tag, start in (("mar", "2021-01-01T00:00:00Z"), ("jun", "2021-01-02T00:00:00Z")):
        for p in pieces[tag]:
            state = windval.open_state(p, **opts, start_time=start)
            ref = windval.open_reference(p, source="log", **opts, start_time=start)
            fl.append(Flight(p.stem, state, ref))
    new, report = calibrate_flights(
        fl, load_aircraft("3dr-solo-2018"), curve="linear", average_s=60.0
    )
    tc = new.tilt_calibration
    oracle = _oracle_level([*pieces["mar"], *pieces["jun"]])
    assert tc.flight_level_sigma.value == pytest.approx(oracle, rel=0.1)
    assert tc.level_sigma.value == pytest.approx(max(oracle, MIN_LEVEL_SIGMA_DEG), rel=0.1)
    assert not any("level error" in a for a in tc.assumed)
    assert [str(d) for d in tc.dates] == ["2021-01-01", "2021-01-02"]
    assert any("over 2 days" in n for n in report["notes"])
