"""A campaign over many days: ``dates:``, ``--days N``, the days' seeds, the season products."""

from __future__ import annotations

import base64
import csv
import datetime as dt
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from windval.campaign.schema import MAX_DAYS, expand_days, load_campaign, with_days
from windval.campaign.season import DAILY_COLUMNS, FIGURE_CAPTION
from windval.campaign.twin import day_scenarios, simulate_campaign
from windval.errors import ConfigError
from windval.simulate.twin.scenario import DAY_SPEED_SIGMA, day_seed, day_weather
from windval.simulate.twin.spec import parse_clock

CAMPAIGN = Path(__file__).resolve().parents[2] / "campaigns" / "kentland-2018.yaml"
DAY = dt.date(2018, 6, 5)


def _write(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(CAMPAIGN.read_text())
    edit(data)
    path = tmp_path / "season.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


# --------------------------------------------------------------------------- dates:


def test_dates_as_a_list_and_as_a_range(tmp_path):
    listed = load_campaign(
        _write(tmp_path, lambda d: d.update(dates=["2018-06-05", "2018-06-07", "2018-06-10"]))
    )
    assert listed.days == [DAY, dt.date(2018, 6, 7), dt.date(2018, 6, 10)]
    ranged = load_campaign(
        _write(tmp_path, lambda d: d.update(dates={"start": "2018-06-05", "end": "2018-07-04"}))
    )
    assert len(ranged.days) == 30 and ranged.days[-1] == dt.date(2018, 7, 4)
    assert load_campaign(CAMPAIGN).days == [DAY]  # no dates: the one day


@pytest.mark.parametrize(
    ("dates", "needle", "message"),
    [
        ({"start": "2018-06-05", "end": "2018-06-01"}, "end:", r"dates\.end: the range ends"),
        ({"start": "2018-06-05", "end": "2019-06-10"}, "dates:", r"dates: 371 days; .* at most"),
        (
            ["2018-06-05", "2018-06-06", "2018-06-06"],
            "- '2018-06-06'",
            r"dates\.2: 2018-06-06 is listed",
        ),
        (
            ["2018-06-05", "2018-06-08", "2018-06-07"],
            "2018-06-07",
            r"dates\.2: 2018-06-07 comes before",
        ),
        (["2018-06-06", "2018-06-07"], "2018-06-06", r"dates\.0: the first day is 2018-06-06"),
        ([], "dates:", r"dates: an empty list"),
        ("yesterday", "dates:", r"dates: Input should be a valid list"),
        (["2018-06-05", "2018-13-40"], "2018-13-40", r"dates\.1: Input should be a valid date"),
        ({"start": "2018-06-05"}, "dates:", r"dates\.end: Field required"),
        (
            {"start": "2018-06-05", "end": "2018-06-06", "step": 2},
            "step:",
            r"dates\.step: Extra inputs",
        ),
    ],
)
def test_hostile_dates_are_one_error_at_their_line(tmp_path, dates, needle, message):
    path = _write(tmp_path, lambda d: d.update(dates=dates))
    with pytest.raises(ConfigError, match=message) as err:
        load_campaign(path)
    assert err.value.path == str(path)
    assert err.value.line is not None
    if needle != "dates:":
        lines = [i for i, t in enumerate(path.read_text().splitlines(), 1) if needle in t]
        assert err.value.line in lines
    assert "\n" not in err.value.format()


def test_too_many_listed_days(tmp_path):
    days = [str(DAY + dt.timedelta(days=k)) for k in range(MAX_DAYS + 1)]
    with pytest.raises(ConfigError, match=r"dates: 367 days"):
        load_campaign(_write(tmp_path, lambda d: d.update(dates=days)))


def test_dates_and_a_flight_date_exclude_each_other(tmp_path):
    def edit(d):
        d["dates"] = ["2018-06-05", "2018-06-06"]
        d["flights"][2]["date"] = "2018-06-06"

    path = _write(tmp_path, edit)
    with pytest.raises(ConfigError, match=r"flights\.2\.date: with dates:") as err:
        load_campaign(path)
    assert err.value.line == _line_of(path, "date: '2018-06-06'") or err.value.line > 0


@settings(max_examples=15, deadline=None)
@given(st.sets(st.integers(1, 400), max_size=12), st.booleans())
def test_listed_days_round_trip_and_a_repeat_is_refused(tmp_path_factory, offsets, repeat):
    days = [DAY] + [DAY + dt.timedelta(days=k) for k in sorted(offsets)]
    listed = [str(d) for d in days]
    if repeat:
        listed.append(listed[-1])
    path = _write(tmp_path_factory.mktemp("d"), lambda d: d.update(dates=listed))
    if repeat:
        with pytest.raises(ConfigError, match="listed twice"):
            load_campaign(path)
    else:
        assert load_campaign(path).days == days


@pytest.mark.parametrize("days", [0, -3, MAX_DAYS + 1, 2.5, True])
def test_with_days_refuses_what_is_no_number_of_days(days):
    with pytest.raises(ConfigError, match="--days"):
        with_days(load_campaign(CAMPAIGN), days)


@pytest.mark.parametrize("command", ["simulate", "campaign"])
def test_cli_days_error_is_one_line_exit_2(tmp_path, capsys, command):
    from windval.cli import main

    status = main([command, str(CAMPAIGN), "--out", str(tmp_path), "--days", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and err[0].startswith("windval: error: ")
    assert "--days: 0 is not a whole number of days" in err[0]


def test_one_day_is_the_campaign_as_written():
    c = load_campaign(CAMPAIGN)
    one = with_days(c, 1)
    assert one.dates is None and expand_days(one) is one
    assert [f.name for f in expand_days(one).flights] == [f.name for f in c.flights]
    [(scenario, seed)] = day_scenarios(one, 3)
    assert seed == 3 and scenario.day == DAY
    assert [i.truth_stem for i in scenario.instruments] == ["sonic", "sr-sodar", "lr-sodar"]


def test_each_flight_is_flown_on_each_day_with_its_own_name_and_log():
    c = expand_days(with_days(load_campaign(CAMPAIGN), 3))
    assert len(c.flights) == 3 * 15
    first = [f for f in c.flights if f.name.startswith("hover-1805-")]
    assert [(f.name, f.log, f.date) for f in first] == [
        (f"hover-1805-2018060{k}", f"flights/hover-1805-2018060{k}.bin", dt.date(2018, 6, k))
        for k in (5, 6, 7)
    ]
    assert expand_days(c) is c  # expanding twice changes nothing
    assert len({f.name for f in c.flights}) == len(c.flights)


def test_the_days_share_one_mission_per_flight_of_the_schedule():
    # a mission's 50-Hz excitation is megabytes: a season holds one per scheduled flight, the
    # same mission the one-day campaign flies (hover_mission/profile_mission of its entry)
    c = load_campaign(CAMPAIGN)
    [(one, _)] = day_scenarios(c, 0)
    flown = {f.name: f.mission for f in one.flights if not f.identification}
    by_name: dict[str, list] = {}
    for scenario, _ in day_scenarios(with_days(c, 3), 0):
        for f in scenario.flights:
            if not f.identification:
                by_name.setdefault(f.name.rsplit("-", 1)[0], []).append(f.mission)
    assert sorted(by_name) == sorted(flown)
    for name, missions in by_name.items():
        assert len(missions) == 3 and all(m is missions[0] for m in missions)
        assert repr(missions[0]) == repr(flown[name])
        assert np.array_equal(missions[0].excitation, flown[name].excitation)
    # hover-1819 turns after its hover on every day (the `after` names follow the copies)
    assert by_name["hover-1819"][0].windows["trim_sweep"][0] > parse_clock("18:19")


# --------------------------------------------------------------------------- day seeds


def test_day_seeds_are_reproducible_and_do_not_depend_on_the_number_of_days():
    c = load_campaign(CAMPAIGN)
    three = day_scenarios(with_days(c, 3), 11)
    five = day_scenarios(with_days(c, 5), 11)
    for (a, sa), (b, sb) in zip(three, five[:3], strict=True):
        assert sa == sb and a.day == b.day
        assert a.atmosphere == b.atmosphere
        assert [f.name for f in a.flights] == [f.name for f in b.flights]
    assert three[0][1] == 11  # the first day is the one-day twin's
    assert three[0][0].atmosphere == c.twin.atmosphere
    seeds = [s for _, s in five]
    assert len(set(seeds)) == 5
    assert day_scenarios(with_days(c, 3), 12)[1][1] != three[1][1]


def test_day_weather_is_independent_from_day_to_day_with_the_documented_spread():
    # 400 days of one seed: the log speed factors are N(0, DAY_SPEED_SIGMA) draws (a normal
    # sample's standard error of the standard deviation is sigma / sqrt(2 n) ~ 3.5 %), and
    # consecutive days are uncorrelated (lag-1 autocorrelation ~ N(0, 1 / sqrt(n)) = 0.05).
    spec = load_campaign(CAMPAIGN).twin.atmosphere
    base = spec.schedule[0].speed_10m
    logs = np.array(
        [math.log(day_weather(spec, 5, k).schedule[0].speed_10m / base) for k in range(1, 401)]
    )
    assert abs(logs.std(ddof=1) / DAY_SPEED_SIGMA - 1.0) < 0.12
    assert abs(logs.mean()) < 4 * DAY_SPEED_SIGMA / math.sqrt(400)
    lag1 = np.corrcoef(logs[:-1], logs[1:])[0, 1]
    assert abs(lag1) < 0.2
    turns = [
        (day_weather(spec, 5, k).schedule[0].direction_10m - spec.schedule[0].direction_10m)
        for k in range(1, 401)
    ]
    turns = (np.array(turns) + 180.0) % 360.0 - 180.0
    assert np.corrcoef(logs, turns)[0, 1] ** 2 < 0.04  # speed and direction independent
    assert day_weather(spec, 5, 0) is spec
    assert day_weather(spec, 5, 7) == day_weather(spec, 5, 7)
    assert day_seed(5, 7) == day_seed(5, 7) != day_seed(6, 7)


def test_two_day_twin_sonic_files_first_day_as_the_one_day_twin(tmp_path):
    c = load_campaign(CAMPAIGN)
    window = ("18:00", "18:10")
    one = simulate_campaign(c, tmp_path / "one", only=["sonic"], window=window)
    two = simulate_campaign(c, tmp_path / "two", only=["sonic"], window=window, days=2)
    assert [p.name for p in one.raw] == ["sonic_20180605.txt"]
    assert [p.name for p in two.raw] == ["sonic_20180605.txt", "sonic_20180606.txt"]
    assert [p.name for p in two.truth] == ["sonic_20180605.nc", "sonic_20180606.nc"]
    assert one.raw[0].read_bytes() == two.raw[0].read_bytes()
    assert two.raw[0].read_bytes() != two.raw[1].read_bytes()


def test_no_two_days_of_a_twin_write_one_file(tmp_path):
    # as --days 366 (2018-06-05 .. 2019-06-05) does, in two days: an ASC day is MMDD.sdr as
    # the instrument names it, YYYYMMDD.sdr when the days span more than one year
    c = load_campaign(_write(tmp_path, lambda d: d.update(dates=["2018-06-05", "2019-06-05"])))
    paths = [task.path for scenario, _ in day_scenarios(c, 0) for task in scenario.instruments]
    assert len(paths) == len(set(paths))
    assert {p for p in paths if p.endswith(".sdr")} == {
        "lr-sodar/20180605.sdr",
        "lr-sodar/20190605.sdr",
    }
    one_year = load_campaign(_write(tmp_path, lambda d: d.update(dates=["2018-06-05"])))
    ((scenario, _),) = day_scenarios(one_year, 0)
    assert [t.path for t in scenario.instruments if t.path.endswith(".sdr")] == [
        "lr-sodar/0605.sdr"
    ]


# --------------------------------------------------------------------------- the season


@pytest.fixture(scope="module")
def two_day_run(tmp_path_factory):
    """The reduced Kentland campaign over two days of its twin, 18:00-18:20: (path, run)."""
    import windval.campaign
    from tests.campaign.conftest import reduced_kentland

    folder = tmp_path_factory.mktemp("season")
    path = reduced_kentland(folder, models=["published"])
    return path, windval.campaign.run(path, folder / "out", window=("18:00", "18:20"), days=2)


@pytest.mark.slow
def test_a_two_day_twin_campaign_has_season_products(two_day_run, tmp_path):
    import windval.campaign

    path, result = two_day_run
    summary = json.loads(result.summary.read_text())
    assert summary["flights"] == ["hover-1805-20180605", "hover-1805-20180606"]
    season = summary["season"]
    assert season["days"] == ["2018-06-05", "2018-06-06"]
    assert (result.out / "tables" / "season-daily.csv").is_file()
    assert (result.out / "tables" / "season-heights.csv").is_file()
    [figure] = season["figures"]
    assert figure["caption"] == FIGURE_CAPTION
    assert (result.out / "figures" / figure["file"]).is_file()
    assert summary["products"]["figures"][0] == figure["file"]
    # the daily rows pool that day's hover rows: block-weighted MBE, RMSE from mean squares
    cols = season["daily"]["columns"]
    for row in season["daily"]["rows"]:
        r = dict(zip(cols, row, strict=True))
        if r["against"] != "references":
            continue
        hov = [
            x
            for x in summary["comparisons"]
            if x.get("flight") == f"hover-1805-{r['day'].replace('-', '')}" and x["n"]
        ]
        n = np.array([x["n"] for x in hov])
        mbe = np.array([x["speed_mbe"] for x in hov])
        rmse = np.array([x["speed_rmse"] for x in hov])
        assert r["n_blocks"] == n.sum()
        assert r["speed_mbe_m_s"] == pytest.approx((n * mbe).sum() / n.sum(), abs=1e-3)
        assert r["speed_rmse_m_s"] == pytest.approx(
            math.sqrt((n * rmse**2).sum() / n.sum()), abs=1e-3
        )
    # the series comparison spans both days: 18:00-18:20 is four 5-min blocks a day
    sonic = next(x for x in summary["comparisons"] if x["name"].startswith("sonic-vs-sr-sodar"))
    assert sonic["n"] == 8
    one = windval.campaign.run(path, tmp_path / "one", window=("18:00", "18:20"))
    assert "season" not in json.loads(one.summary.read_text())


@pytest.mark.slow
def test_report_html_shows_the_season_after_the_headline(two_day_run):
    _, result = two_day_run
    summary = json.loads(result.summary.read_text())
    season = summary["season"]
    html = result.report.read_text()
    order = [html.index(f"<h2{h}") for h in (">Headline", ' id="season">Season', ">Figures")]
    assert order == sorted(order)
    section = html[order[1] : order[2]]
    assert "2 days, 2018-06-05 .. 2018-06-06" in section
    assert "tables/season-daily.csv" in section and "tables/season-heights.csv" in section
    # the daily table: every row of tables/season-daily.csv, cell for cell (the CSV written
    # from the same rows: an oracle for the HTML, not for the numbers)
    with (result.out / "tables" / "season-daily.csv").open(newline="") as f:
        header, *rows = list(csv.reader(f))
    assert header == list(DAILY_COLUMNS) == season["daily"]["columns"]
    assert len(rows) == len(season["daily"]["rows"]) >= 2
    cells = re.findall(r"<td>([^<]*)</td>", section)
    assert len(cells) == len(rows) * len(header)
    for got, want in zip(cells, (v for row in rows for v in row), strict=True):
        assert got == want or float(got) == pytest.approx(float(want), rel=1e-3)
    # the figure inline, the report's figure 1, listed under Figures with its section
    file = result.out / "figures" / season["figures"][0]["file"]
    uri = "data:image/png;base64," + base64.b64encode(file.read_bytes()).decode("ascii")
    assert f'<figure id="figure-1"><img src="{uri}"' in section
    listed = html[order[2] : html.index("<h2>Aircraft models</h2>")]
    assert f'<a href="#figure-1">figures/{file.name}</a> (Season): {FIGURE_CAPTION}' in listed
    # every figure once, none of the season's tables under the aircraft models
    figures = list((result.out / "figures").glob("*.png"))
    assert html.count('<figure id="figure-') == len(figures) == len(summary["products"]["figures"])
    models = html[html.index("<h2>Aircraft models</h2>") :]
    assert "season-daily" not in models and "season-heights" not in models


def test_calibration_on_the_other_days_accepts_dates(tmp_path):
    def edit(d):
        d["dates"] = ["2018-06-05", "2018-06-06"]
        d["calibration"] = {"reference": "sonic"}
        d["estimation"]["models"] = ["published", "calibrated"]

    c = load_campaign(_write(tmp_path, edit))
    assert {f.date for f in expand_days(c).flights} == {DAY, dt.date(2018, 6, 6)}
