"""The twin's heading check: stick pulses in LOITER before each measurement (issue 18).

Oracles: the sticks by hand (four pulses of 1 + 5 + 1 s and 6 s of rest, 0.45 of full stick,
ending 10 s before the measurement); ArduCopter's LOITER, which flies LOIT_SPEED (12.5 m/s)
at full stick, so 0.45 is 5.6 m/s, towards where the stick points in the *true* heading
frame (the flight record's truth, not the log's yaw, which carries the compass error the
twin draws); and that compass error itself (the navigation errors the flight was flown
with), which the log's pulses must give back within their standard error.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from windval.api import open_dataset
from windval.campaign.schema import load_campaign
from windval.campaign.twin import scenario_from_campaign
from windval.errors import ConfigError
from windval.simulate.twin.missions import HeadingCheck, TrimSweep, hover_mission
from windval.simulate.twin.run import _atmosphere, _write_flight, simulate_flight_task
from windval.simulate.twin.spec import parse_clock
from windval.uas.heading import check_spans, fit_heading_offset

KENTLAND = Path(__file__).resolve().parents[3] / "campaigns" / "kentland-2018.yaml"


def test_pulse_sticks_and_window_by_hand():
    start, end = parse_clock("18:05"), parse_clock("18:15")
    plain = hover_mission(start, end, trim_sweep=TrimSweep())
    both = hover_mission(start, end, trim_sweep=TrimSweep(), heading_check=HeadingCheck())
    assert plain.start - both.start == pytest.approx(4 * 13.0 + 10.0)
    begin, stop = both.windows["heading_check"]
    assert (begin, stop) == (start - 62.0, start - 10.0)
    assert both.windows["trim_sweep"] == (start - 162.0, start - 72.0)  # sweep, 10 s, check
    t = both.start + np.arange(both.excitation.shape[0]) / 50.0
    roll, pitch = both.excitation[:, 0], both.excitation[:, 1]
    # forward (pitch stick down), back, right (roll stick right), left
    for i, (r, p) in enumerate([(0.0, -0.45), (0.0, 0.45), (0.45, 0.0), (-0.45, 0.0)]):
        held = (t >= begin + 13.0 * i + 1.02) & (t <= begin + 13.0 * i + 5.98)
        assert np.allclose(roll[held], r) and np.allclose(pitch[held], p)
        rest = (t > begin + 13.0 * i + 7.02) & (t < begin + 13.0 * (i + 1) - 0.02)
        assert not roll[rest].any() and not pitch[rest].any()
    outside = (t < begin - 0.02) | (t > stop + 0.02)
    assert not roll[outside].any() and not pitch[outside].any()
    # 135 deg right of the nose: back and right at once, 0.45 x (sin, -cos) of it
    diag = hover_mission(start, end, heading_check=HeadingCheck(directions_deg=(135.0,)))
    b0, _ = diag.windows["heading_check"]
    t = diag.start + np.arange(diag.excitation.shape[0]) / 50.0
    k = np.searchsorted(t, b0 + 3.0)
    h = 0.45 / math.sqrt(2.0)
    assert diag.excitation[k, :2] == pytest.approx([h, h])
    k = np.searchsorted(t, b0 + 13.0 + 3.0)
    assert diag.excitation[k, :2] == pytest.approx([-h, -h])
    with pytest.raises(ValueError, match="outside"):
        HeadingCheck(stick=1.5).fly(np.zeros((10000, 5)), 0.0, 150.0)


def test_the_campaign_flies_it_by_default_and_a_key_turns_it_off():
    c = load_campaign(KENTLAND)
    on = {f.name: f for f in scenario_from_campaign(c, 0).flights}
    assert "heading_check" in on["hover-1805"].mission.windows
    assert "heading_check" in on["profile-1532"].mission.windows
    check = c.twin.heading_check.model_copy(update={"enabled": False})
    off = c.model_copy(update={"twin": c.twin.model_copy(update={"heading_check": check})})
    flights = {f.name: f for f in scenario_from_campaign(off, 0).flights}
    assert "heading_check" not in flights["hover-1805"].mission.windows
    assert flights["hover-1805"].mission.start - on["hover-1805"].mission.start == 62.0


def test_the_flown_pulses_go_where_the_true_heading_points_and_give_back_its_error(tmp_path):
    c = load_campaign(KENTLAND)
    sweep = c.twin.trim_sweep.model_copy(update={"enabled": False})  # a shorter flight
    check = c.twin.heading_check.model_copy(update={"directions_deg": [0.0, 90.0]})
    twin = c.twin.model_copy(update={"trim_sweep": sweep, "heading_check": check})
    c = c.model_copy(update={"twin": twin})
    seed = 3
    scenario = scenario_from_campaign(c, seed)
    (task,) = [f for f in scenario.flights if f.name == "hover-2008"]
    begin, stop = task.mission.windows["heading_check"]
    atm = _atmosphere(scenario, False, seed)
    record, nav, gyro = simulate_flight_task(
        task, scenario, atm, seed, stop + 5.0 - task.mission.start
    )
    t = record.time
    yaw = record["yaw"]
    # the first pulse (pitch forward) at the end of its hold: 0.45 x 12.5 m/s along the true heading
    k = np.searchsorted(t, begin + 5.8)
    fwd = math.cos(yaw[k]) * record["vn"][k] + math.sin(yaw[k]) * record["ve"][k]
    right = -math.sin(yaw[k]) * record["vn"][k] + math.cos(yaw[k]) * record["ve"][k]
    assert fwd == pytest.approx(0.45 * 12.5, abs=0.5)  # gusts and the position loop (5.77 here)
    assert abs(right) < 0.8
    # the third (roll right)
    k = np.searchsorted(t, begin + 26.0 + 5.8)
    right = -math.sin(yaw[k]) * record["vn"][k] + math.cos(yaw[k]) * record["ve"][k]
    assert right == pytest.approx(0.45 * 12.5, abs=0.5)
    # the log's pulses give back the compass error the flight was flown with
    log, _ = _write_flight(task, scenario, atm, record, nav, gyro, tmp_path, seed)
    state = open_dataset(log, rate_hz=10)
    first, last, pulses = check_spans(state)
    assert pulses == 4
    fit = fit_heading_offset(state.isel(time=slice(first, last + 1)))
    truth = float(np.median(nav[:, 8]))  # logged minus true heading [rad]
    assert abs(fit.offset - truth) < 3.0 * fit.offset_se
    assert math.degrees(fit.offset_se) < 1.5


def test_a_day_whose_flights_overlap_in_the_air_is_refused():
    # twelve circles in 180 s and the check, all before: hover-1819 (18:19) would take off
    # 4 min after hover-1805 ends, minus 10+25+20 s of climb and margins, 190 s of sweep and
    # 62 s of check, i.e. at 18:14:13, while hover-1805 hovers until 18:15:00 and lands at
    # 18:15:00 + 10 m / 1.5 m/s = 18:15:07
    c = load_campaign(KENTLAND)
    before = c.twin.trim_sweep.model_copy(update={"after": []})
    c = c.model_copy(update={"twin": c.twin.model_copy(update={"trim_sweep": before})})
    with pytest.raises(ConfigError, match="hover-1805 and hover-1819 overlap") as err:
        scenario_from_campaign(c, 0)
    assert "takes off at 18:14:13, 54 s before hover-1805 lands at 18:15:07" in err.value.message


def test_a_hover_that_turns_after_its_measurement_fits_the_day():
    # the shipped file: hover-1819 flies its check before (takes off at 18:19:00 - 62 - 55 +
    # 20 s = 18:17:23, 136 s after hover-1805 lands) and its sweep after: 18:27:00-18:30:00,
    # 10 s of hold, then 10 m at 1.5 m/s, down at 18:30:17, 56 s before profile-1836 takes off
    c = load_campaign(KENTLAND)
    assert c.twin.trim_sweep.after == ["hover-1819"]
    (task,) = [f for f in scenario_from_campaign(c, 0).flights if f.name == "hover-1819"]
    m = task.mission
    assert m.windows["hover"] == (parse_clock("18:19"), parse_clock("18:27"))
    assert m.windows["trim_sweep"] == (parse_clock("18:27"), parse_clock("18:30"))
    assert m.windows["heading_check"][1] == parse_clock("18:19") - 10.0
    assert m.airborne == pytest.approx((parse_clock("18:17:23"), parse_clock("18:30:10") + 20 / 3))
    assert m.legs[1].until == pytest.approx(parse_clock("18:30:10") - m.start)  # then descends


def test_only_a_hover_can_fly_a_manoeuvre_after_its_measurement():
    c = load_campaign(KENTLAND)
    check = c.twin.heading_check.model_copy(update={"after": ["profile-1836", "nowhere"]})
    c = c.model_copy(update={"twin": c.twin.model_copy(update={"heading_check": check})})
    with pytest.raises(ConfigError, match=r"heading_check\.after names profile-1836: only a"):
        scenario_from_campaign(c, 0)
    with pytest.raises(ValueError, match="no manoeuvre"):
        hover_mission(0.0, 100.0, after=["landing"])
    # a reduced copy without hover-1819 keeps the twin section: its name is left alone
    fewer = [f for f in load_campaign(KENTLAND).flights if f.name != "hover-1819"]
    c = load_campaign(KENTLAND)
    c = c.model_copy(update={"flights": fewer})
    assert "hover-1819" not in {f.name for f in scenario_from_campaign(c, 0).flights}
