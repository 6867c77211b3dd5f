"""The twin's trim sweep: a steady yaw turn before each measurement (issue 18).

Oracles: the stick by hand (3 turns in 90 s = 12 deg/s, over ArduCopter's full-stick yaw
rate of 200 deg/s: 0.06; the campaign's 12 turns in 180 s, 24 deg/s: 0.12); the flown heading
from the flight record, which must turn through the commanded circles within the sweep's
window and hold still outside it, while the flight stays at its height (the position hold
keeps it in place).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from windval.campaign.schema import load_campaign
from windval.campaign.twin import scenario_from_campaign
from windval.simulate.twin.missions import TrimSweep, hover_mission, profile_mission
from windval.simulate.twin.run import _atmosphere, simulate_flight_task
from windval.simulate.twin.spec import TRIM_SWEEP_RATES_DPS, TrimSweepSpec, parse_clock
from windval.uas.trim import TrimSettings

KENTLAND = Path(__file__).resolve().parents[3] / "campaigns" / "kentland-2018.yaml"


def test_sweep_stick_and_window_by_hand():
    start, end = parse_clock("18:05"), parse_clock("18:15")
    plain = hover_mission(start, end)
    swept = hover_mission(start, end, trim_sweep=TrimSweep(90.0, 3.0, 10.0))
    assert plain.start - swept.start == pytest.approx(100.0)  # takes off 100 s earlier
    begin, stop = swept.windows["trim_sweep"]
    assert (begin, stop) == (start - 100.0, start - 10.0)
    yaw = swept.excitation[:, 3]
    t = swept.start + np.arange(yaw.size) / 50.0
    inside = (t >= begin + 0.02) & (t < stop - 0.02)
    assert np.allclose(yaw[inside], 0.06)
    assert not yaw[~((t >= begin - 0.02) & (t < stop + 0.02))].any()
    assert swept.windows["hover"] == (start, end)
    prof = profile_mission(parse_clock("16:10"), 1.0, trim_sweep=TrimSweep())
    assert prof.windows["trim_sweep"][1] == parse_clock("16:10") - 10.0
    with pytest.raises(ValueError, match="beyond the stick"):
        TrimSweep(20.0, 20.0).fly(np.zeros((10000, 4)), 0.0, 150.0)


def test_the_campaign_flies_it_by_default_and_a_key_turns_it_off():
    c = load_campaign(KENTLAND)
    on = {f.name: f for f in scenario_from_campaign(c, 0).flights}
    assert "trim_sweep" in on["hover-1805"].mission.windows
    assert "trim_sweep" in on["profile-1532"].mission.windows
    sweep = c.twin.trim_sweep.model_copy(update={"enabled": False})
    off = c.model_copy(update={"twin": c.twin.model_copy(update={"trim_sweep": sweep})})
    flights = {f.name: f for f in scenario_from_campaign(off, 0).flights}
    assert "trim_sweep" not in flights["hover-1805"].mission.windows
    assert flights["hover-1805"].mission.start - on["hover-1805"].mission.start == 190.0


def test_the_flown_heading_turns_twelve_times_in_the_window():
    c = load_campaign(KENTLAND)
    scenario = scenario_from_campaign(c, 0)
    (task,) = [f for f in scenario.flights if f.name == "hover-1805"]
    begin, stop = task.mission.windows["trim_sweep"]
    stick = task.mission.excitation[:, 3]
    assert np.max(stick) == pytest.approx(0.12)  # 24 deg/s of 200
    until = stop + 10.0
    record, _, _ = simulate_flight_task(
        task, scenario, _atmosphere(scenario, False, 0), 0, until - task.mission.start
    )
    t = record.time
    yaw = np.unwrap(record["yaw"])
    turned = math.degrees(np.interp(stop, t, yaw) - np.interp(begin, t, yaw))
    assert turned == pytest.approx(12 * 360.0, abs=15.0)  # the yaw loop's lag at each end
    still = (t > stop + 3.0) & (t <= until)
    assert np.ptp(np.degrees(yaw[still])) < 2.0
    during = (t > begin) & (t < stop)
    assert np.all(np.abs(record.height[during] - 10.0) < 1.0)


def test_a_sweep_the_runner_cannot_find_is_refused():
    # the twin's limits are the trim fit's (the twin imports nothing of windval.uas)
    limits = TrimSettings()
    assert (limits.min_rate_dps, limits.max_rate_dps) == TRIM_SWEEP_RATES_DPS
    with pytest.raises(ValueError, match=r"180\.0 deg/s"):
        TrimSweepSpec(turns=10, duration_s=20)
    assert TrimSweepSpec(turns=10, duration_s=20, enabled=False).turns == 10
