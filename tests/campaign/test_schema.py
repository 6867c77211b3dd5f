"""The campaign file: the shipped Kentland 2018 campaign and errors that name line and field."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from windval.campaign.schema import available_campaigns, load_campaign
from windval.campaign.twin import scenario_from_campaign
from windval.errors import ConfigError
from windval.simulate.twin.instruments import beam_vectors

CAMPAIGN = Path(__file__).resolve().parents[2] / "campaigns" / "kentland-2018.yaml"


def test_kentland_campaign_is_valid_and_as_the_seed_describes():
    c = load_campaign(CAMPAIGN)
    assert "kentland-2018" in available_campaigns()
    assert (c.site.latitude, c.site.longitude, c.site.time_zone) == (
        37.197,
        -80.578,
        "America/New_York",
    )
    assert c.site.elevation_m == pytest.approx(610.0)
    assert c.instruments["sonic"].height_m == 10.0
    hovers = [(f.start, f.end) for f in c.flights if f.kind == "hover"]
    assert hovers == [("18:05", "18:15"), ("18:19", "18:27"), ("20:08", "20:17")]
    rates = {f.ascent_rate for f in c.flights if f.kind == "profile"}
    assert rates == {0.5, 1.0, 1.5, 2.0}
    assert all("15:30" <= f.start <= "20:00" for f in c.flights if f.kind == "profile")
    assert c.identification is not None and c.identification.date < c.date
    assert len(c.identification.flights()) == 15
    assert c.data_dir == (CAMPAIGN.parent / c.data).resolve()


def _first_entry_height(campaign, sodar: str) -> float:
    """Lowest height at which the flight-site column is inside a tilted beam (half-power)."""
    scen = scenario_from_campaign(campaign)
    task = next(i for i in scen.instruments if i.name == sodar)
    beams = beam_vectors(task.setup)
    take_off = campaign.aircraft.take_off
    for h in np.arange(5.0, 200.0, 0.5):
        v = np.array([take_off.east - task.setup.east, take_off.north - task.setup.north, h])
        v /= np.linalg.norm(v)
        ang = np.degrees(np.arccos(np.clip(beams[:2] @ v, -1, 1)))
        if (ang < task.setup.beam_width_deg).any():
            return float(h)
    return math.inf


@pytest.mark.parametrize("sodar", ["sr-sodar", "lr-sodar"])
def test_the_drone_enters_each_sodar_beam_near_60_m(sodar):
    # the seed's appendix: the quadrotor entered the sampling volume near 60 m AGL
    assert 50.0 <= _first_entry_height(load_campaign(CAMPAIGN), sodar) <= 70.0


def _broken(tmp_path, edit) -> Path:
    data = yaml.safe_load(CAMPAIGN.read_text())
    edit(data)
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _seg(**change):
    """An identification manoeuvre entry (the yaw sweep of the first hover flight)."""
    return {"flight": "ident-0.0-1", "axis": "yaw", "start": 200.0, "end": 260.0, **change}


def _line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


def test_unknown_section_is_an_error_at_its_line(tmp_path):
    path = _broken(tmp_path, lambda d: d.update(comparsions={"x": 1}))
    with pytest.raises(ConfigError) as err:
        load_campaign(path)
    assert err.value.line == _line_of(path, "comparsions:")
    assert "comparsions" in err.value.message


def test_bad_time_zone_names_the_field(tmp_path):
    path = _broken(tmp_path, lambda d: d["site"].update(time_zone="Mars/Olympus"))
    with pytest.raises(ConfigError, match=r"site\.time_zone: .*unknown time zone") as err:
        load_campaign(path)
    assert err.value.line == _line_of(path, "time_zone:")


def test_hover_without_end_names_its_flight(tmp_path):
    path = _broken(tmp_path, lambda d: d["flights"][1].pop("end"))
    with pytest.raises(ConfigError, match=r"flights\.1\.name|flights\.1: |flights\.1") as err:
        load_campaign(path)
    assert "hover needs an end" in err.value.message
    assert err.value.line == _line_of(path, "name: hover-1819")


def test_unknown_descriptor_is_an_error_at_the_descriptor(tmp_path):
    path = _broken(tmp_path, lambda d: d["instruments"]["sonic"].update(descriptor="gill-windsock"))
    with pytest.raises(
        ConfigError, match=r"instruments\.sonic\.descriptor: unknown descriptor"
    ) as err:
        load_campaign(path)
    assert err.value.line == _line_of(path, "descriptor: gill-windsock")


def test_bad_clock_time_and_bad_rate(tmp_path):
    path = _broken(tmp_path, lambda d: d["flights"][0].update(start="25:61"))
    with pytest.raises(ConfigError, match=r"flights\.0\.start: .*not a clock time"):
        load_campaign(path)
    path = _broken(tmp_path, lambda d: d["flights"][4].update(ascent_rate=-1))
    with pytest.raises(ConfigError, match=r"flights\.4\.ascent_rate"):
        load_campaign(path)


def test_identification_must_precede_the_campaign(tmp_path):
    path = _broken(tmp_path, lambda d: d["identification"].update(date="2018-06-06"))
    with pytest.raises(ConfigError, match=r"identification\.date: identification flights precede"):
        load_campaign(path)


def test_twin_schedule_errors_name_the_entry(tmp_path):
    path = _broken(tmp_path, lambda d: d["twin"]["atmosphere"]["schedule"][2].update(speed_10m=-1))
    with pytest.raises(ConfigError, match=r"twin\.atmosphere\.schedule\.2\.speed_10m"):
        load_campaign(path)


def test_instrument_twin_changes_are_checked(tmp_path):
    path = _broken(
        tmp_path, lambda d: d["instruments"]["lr-sodar"].update(twin={"snr_surfac_db": 3})
    )
    with pytest.raises(ConfigError, match=r"instruments\.lr-sodar\.twin\.snr_surfac_db") as err:
        load_campaign(path)
    assert err.value.line == _line_of(path, "snr_surfac_db")


# --- the runner's sections: comparisons, estimation, calibration, interference, outputs


def test_kentland_comparisons_are_the_seed_tables():
    c = load_campaign(CAMPAIGN)
    by_name = {comp.name: comp for comp in c.comparisons}
    ground = by_name["sonic-vs-sr-sodar"]
    assert (ground.kind, ground.references, ground.candidate, ground.heights) == (
        "series",
        ["sonic"],
        "sr-sodar",
        [10.0],
    )
    assert ground.window is not None and ground.window.seconds() == (13 * 3600.0, 20.5 * 3600.0)
    assert by_name["sr-vs-lr-sodar"].heights == [30.0, 70.0, 110.0]
    assert by_name["hover"].references == ["sonic", "sr-sodar"]
    assert by_name["profiles"].references == ["sr-sodar", "lr-sodar"]
    assert all(comp.period_s == 300.0 for comp in c.comparisons)
    assert c.estimation.models == ["identified", "published"]
    assert {c.instruments[n].stamp for n in ("sr-sodar", "lr-sodar")} == {"end"}


def test_crowe_campaign_calibrates_on_the_other_day():
    c = load_campaign(CAMPAIGN.parent / "crowe-2020.yaml")
    assert c.estimation.models == ["calibrated"] and c.estimation.method == "tilt"
    assert c.calibration is not None and c.calibration.reference == "sonic"
    assert c.instruments["sonic"].source == "flight_logs"
    assert sorted({c.flight_date(f).isoformat() for f in c.flights}) == [
        "2020-03-26",
        "2020-06-02",
    ]


@pytest.mark.parametrize(
    ("edit", "needle", "message"),
    [
        (
            lambda d: d["comparisons"][0].update(reference="sonik"),
            "reference: sonik",
            r"comparisons\.0\.reference: unknown instrument 'sonik'",
        ),
        (
            lambda d: d["comparisons"][1].update(candidate="lr-sodr"),
            "candidate: lr-sodr",
            r"comparisons\.1\.candidate: unknown instrument 'lr-sodr'",
        ),
        (
            lambda d: d["comparisons"][2].update(flights=["hover-1805", "profile-1532"]),
            "- profile-1532",
            r"comparisons\.2\.flights\.1: 'profile-1532' is a profile, not a hover",
        ),
        (
            lambda d: d["comparisons"][3].update(reference=["sr-sodar", "sonic"]),
            ("- sonic", -1),
            r"comparisons\.3\.reference\.1: 'sonic' is no profiler",
        ),
        (
            lambda d: d["comparisons"][0].update(period="7min"),
            "period: 7min",
            r"comparisons\.0\.period: .*divide",
        ),
        (
            lambda d: d["comparisons"][0].update(period="fast"),
            "period: fast",
            r"comparisons\.0\.period: .*not a duration",
        ),
        (
            lambda d: d["comparisons"][2].update(candidate="sonic"),
            "candidate: sonic",
            r"comparisons\.2\.candidate: a hover comparison compares the UAS estimates",
        ),
        (
            lambda d: d["comparisons"][3].update(name="hover"),
            ("name: hover", -1),
            r"comparisons\.3\.name: comparison name 'hover' used twice",
        ),
        (
            lambda d: d["estimation"].update(models=["identified", "calibrated"]),
            "models:",
            r"estimation\.models: the 'calibrated' model needs a calibration",
        ),
        (
            lambda d: d["instruments"]["sr-sodar"].update(stamp="middle"),
            "stamp: middle",
            r"instruments\.sr-sodar\.stamp",
        ),
        (
            lambda d: d["outputs"].update(figure_format="gif"),
            "figure_format: gif",
            r"outputs\.figure_format",
        ),
        (
            lambda d: d["identification"].update(segments=[_seg(flight="ident-0.0-9")]),
            "flight: ident-0.0-9",
            r"identification\.segments\.0\.flight: 'ident-0.0-9' is none of the identification",
        ),
        (
            lambda d: d["identification"].update(segments=[_seg(), _seg(start=50.0, end=40.0)]),
            "end: 40.0",
            r"identification\.segments\.1\.end: 40 s is not after the start",
        ),
        (
            lambda d: d["identification"].update(segments=[_seg(axis="rol")]),
            "axis: rol",
            r"identification\.segments\.0\.axis: Input should be 'plunge'",
        ),
        (
            lambda d: d["identification"].update(segments=[_seg(start=-1.0)]),
            "start: -1.0",
            r"identification\.segments\.0\.start: Input should be greater than or equal to 0",
        ),
        (
            lambda d: d["identification"].update(segments=[_seg(stop=3.0)]),
            "stop: 3.0",
            r"identification\.segments\.0\.stop: Extra inputs",
        ),
    ],
)
def test_runner_sections_errors_name_line_and_field(tmp_path, edit, needle, message):
    path = _broken(tmp_path, edit)
    with pytest.raises(ConfigError, match=message) as err:
        load_campaign(path)
    text, which = needle if isinstance(needle, tuple) else (needle, 0)
    lines = [i for i, line in enumerate(path.read_text().splitlines(), 1) if text in line]
    assert err.value.line == lines[which]
    assert err.value.path == str(path)


def test_identification_segments_are_read_with_their_lines(tmp_path):
    segs = [_seg(), _seg(flight="ident-1.5-2.bin", axis="pitch", start=5.5, end=60.0)]
    path = _broken(tmp_path, lambda d: d["identification"].update(segments=segs))
    ident = load_campaign(path).identification
    assert [(s.stem, s.axis, s.start, s.end) for s in ident.segments] == [
        ("ident-0.0-1", "yaw", 200.0, 260.0),
        ("ident-1.5-2", "pitch", 5.5, 60.0),
    ]
    lines = [i for i, line in enumerate(path.read_text().splitlines(), 1) if "- flight:" in line]
    assert [ident.segment_line(0), ident.segment_line(1)] == lines
    assert load_campaign(CAMPAIGN).identification.segments == []  # optional


def test_older_campaign_files_stay_valid(tmp_path):
    def strip(d):
        for key in ("comparisons", "estimation", "interference", "outputs"):
            d.pop(key)
        for inst in d["instruments"].values():
            inst.pop("stamp", None)

    c = load_campaign(_broken(tmp_path, strip))
    assert c.comparisons == [] and c.estimation.models == ["identified", "published"]
    assert c.outputs.report and c.instruments["sr-sodar"].stamp == "unknown"


def test_a_sodar_with_its_own_files_needs_a_descriptor(tmp_path):
    path = _broken(tmp_path, lambda d: d["instruments"]["lr-sodar"].pop("descriptor"))
    with pytest.raises(ConfigError, match=r"instruments\.lr-sodar: .*needs descriptor"):
        load_campaign(path)


# --------------------------------------------------------------------------- hostile files


def _rename_instrument(d, new):
    d["instruments"] = {new if k == "sonic" else k: v for k, v in d["instruments"].items()}


#: Every name field of a campaign that becomes a file or folder name of the output, with how
#: to set it and the text of its line in the written file.
NAME_FIELDS = {
    "campaign": (lambda d, v: d.update(name=v), "name: "),
    "instrument": (_rename_instrument, None),
    "flight": (lambda d, v: d["flights"][0].update(name=v), "name: "),
    "comparison": (lambda d, v: d["comparisons"][0].update(name=v), "name: "),
}


@pytest.mark.parametrize("bad", ["../x", "/abs", "a/b"])
@pytest.mark.parametrize("field", sorted(NAME_FIELDS))
def test_every_name_that_becomes_a_path_must_be_safe(tmp_path, field, bad):
    set_name, _ = NAME_FIELDS[field]
    path = _broken(tmp_path, lambda d: set_name(d, bad))
    with pytest.raises(ConfigError, match="is not a safe name") as err:
        load_campaign(path)
    assert f"{field} name {bad!r}" in err.value.message
    # the oracle: the line of the written file that holds the bad name
    lines = path.read_text().splitlines()
    quoted = {repr(bad)[1:-1], bad}
    assert any(q in lines[err.value.line - 1] for q in quoted), lines[err.value.line - 1]


def test_an_instrument_name_error_names_the_section(tmp_path):
    path = _broken(tmp_path, lambda d: _rename_instrument(d, "../../../../../../x/escaped"))
    with pytest.raises(ConfigError, match=r"^.*:\d+: instruments: key '\.\./\.\./") as err:
        load_campaign(path)
    assert err.value.line == _line_of(path, "../../../../../../x/escaped")


@pytest.mark.parametrize(
    ("edit", "field", "message"),
    [
        (lambda d: d["flights"][0].update(log="/etc/hover.bin"), "flights.0.log", "absolute"),
        (lambda d: d["flights"][0].update(log="../../x.bin"), "flights.0.log", "'..'"),
        (lambda d: d["flights"][0].update(log="flights/../../x.bin"), "flights.0.log", "'..'"),
        (lambda d: d["instruments"]["sonic"].update(files="/*/*.txt"), "sonic.files", "absolute"),
        (lambda d: d["instruments"]["sonic"].update(files="../*.txt"), "sonic.files", "'..'"),
        (lambda d: d["identification"].update(folder="/tmp"), "identification.folder", "absolute"),
        (lambda d: d["identification"].update(folder=".."), "identification.folder", "'..'"),
    ],
)
def test_data_paths_stay_inside_the_data_folder(tmp_path, edit, field, message):
    path = _broken(tmp_path, edit)
    with pytest.raises(ConfigError, match=rf"{field}: .*{message}.*stay inside it"):
        load_campaign(path)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda d: d["comparisons"][0].update(period="0.000000001s"), "comparisons.0.period"),
        (lambda d: d["comparisons"][0].update(period="0.5s"), "comparisons.0.period"),
        (lambda d: d["comparisons"][0].update(period="48h"), "comparisons.0.period"),
        (lambda d: d["comparisons"][3].update(before="0.001s"), "comparisons.3.before"),
        (lambda d: d["outputs"].update(fuse_period="0.000000001s"), "outputs.fuse_period"),
    ],
)
def test_a_comparison_period_is_from_one_second_to_a_day(tmp_path, edit, field):
    # the reviewer's 1 ns period asked for 22.7 TiB; refused at its line
    path = _broken(tmp_path, edit)
    with pytest.raises(ConfigError, match=rf"{field}: .*from 1 s to 24 h") as err:
        load_campaign(path)
    assert err.value.line is not None


def test_a_duplicate_key_in_a_campaign_names_both_lines(tmp_path):
    text = CAMPAIGN.read_text()
    path = tmp_path / "dup.yaml"
    # a second 'data:' right after the first: last-wins would silently take it
    first = _line_of(CAMPAIGN, "data: ")
    lines = text.splitlines()
    lines.insert(first, "data: /somewhere/else")
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match=rf"duplicate key 'data' \(lines {first} and "):
        load_campaign(path)


def test_a_shipped_name_is_the_shipped_campaign_beside_its_output_folder(tmp_path, monkeypatch):
    # ./kentland-2018/ is the campaign's own default output folder
    monkeypatch.chdir(tmp_path)
    (tmp_path / "kentland-2018").mkdir()
    assert load_campaign("kentland-2018").path == CAMPAIGN


def test_a_campaign_that_is_a_folder_is_a_clean_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read YAML file: a folder"):
        load_campaign(tmp_path)
