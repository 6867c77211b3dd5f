"""In-flight trim from a flight's own heading turn (windval.uas.trim).

Known answer built by hand: a hover at 10 m in a steady wind, yawing once around at 6 deg/s;
its measured attitude is the steady tilt the wind gives in the heading frame,
``theta = theta_0 + W_x / k_x`` and ``phi = phi_0 + W_y / k_y`` (the gains from the
descriptor's derivatives, ``k = X_theta / X_u``), plus a body-fixed offset ``(phi_0,
theta_0)`` that turns with the aircraft. The trim found must be that offset.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from windval.config.aircraft import load_aircraft
from windval.errors import DataError
from windval.uas.trim import TrimSettings, flight_trim, pooled_trim, turning_span

PHI0, THETA0 = np.radians(0.3), np.radians(-0.2)


def _hover(turn_dps: float = 6.0, climb: float = 0.0, seed: int = 0) -> xr.Dataset:
    ac = load_aircraft("3dr-solo-2018")
    p = {k: q.si() for k, q in ac.parameters(0.0).items()}
    kx, ky = p["X_theta"] / p["X_u"], p["Y_phi"] / p["Y_v"]
    rate = 10.0
    t = np.arange(0, 200, 1 / rate)
    yaw = np.where(t < 40, 0.0, np.where(t < 100, (t - 40) * turn_dps, 60 * turn_dps))
    yaw = np.radians(yaw + 300.0)
    wn, we = 2.0, -1.5
    rng = np.random.default_rng(seed)
    c, s = np.cos(yaw), np.sin(yaw)
    wx, wy = c * wn + s * we, -s * wn + c * we
    theta = THETA0 + wx / kx + rng.normal(0, 1e-4, t.size)
    phi = PHI0 + wy / ky + rng.normal(0, 1e-4, t.size)
    time = pd.Timestamp("2018-06-05T22:00").to_datetime64() + (t * 1e9).astype("timedelta64[ns]")
    zeros = np.zeros(t.size)
    return xr.Dataset(
        {
            "platform_roll": ("time", np.degrees(phi)),
            "platform_pitch": ("time", np.degrees(theta)),
            "platform_yaw": ("time", np.degrees(yaw) % 360.0),
            "velocity_north": ("time", zeros),
            "velocity_east": ("time", zeros),
            "velocity_down": ("time", zeros - climb),
            "height": ("time", 10.0 + climb * t),
        },
        coords={"time": time},
    )


def test_trim_of_a_turning_hover_is_the_body_fixed_offset():
    ac = load_aircraft("3dr-solo-2018")
    new, note = flight_trim(_hover(), ac)
    trim = new.conventions.attitude_trim
    assert trim["phi"].value == pytest.approx(np.degrees(PHI0), abs=0.01)
    assert trim["theta"].value == pytest.approx(np.degrees(THETA0), abs=0.01)
    assert trim["phi"].se < 0.01 and trim["theta"].se < 0.01
    assert "heading turn" in note and "roll +0.30" in note
    assert "over 1 block(s)" in note  # one circle: less than the two a block holds


def test_turn_is_found_where_it_is():
    ds = _hover()
    first, last, span = turning_span(ds)
    t = (ds.time.values - ds.time.values[0]) / np.timedelta64(1, "s")
    assert span == pytest.approx(360.0, abs=6.0)
    assert t[first] == pytest.approx(40.0 - 5.0, abs=1.5)  # padded by 5 s
    assert t[last] == pytest.approx(100.0 + 5.0, abs=1.5)


def test_no_turn_keeps_the_descriptor_and_says_so():
    ac = load_aircraft("3dr-solo-2018")
    new, note = flight_trim(_hover(turn_dps=0.0), ac)
    assert new is ac
    assert "no heading turn" in note
    # half a circle is not enough
    new, note = flight_trim(_hover(turn_dps=3.0), ac)
    assert new is ac and "no heading turn" in note


def test_a_turn_while_climbing_is_not_a_trim_sweep():
    ac = load_aircraft("3dr-solo-2018")
    new, note = flight_trim(_hover(climb=1.0), ac)
    assert new is ac and "no heading turn" in note
    assert turning_span(_hover(climb=1.0), TrimSettings(max_climb=2.0)) is not None


def test_six_circles_are_three_blocks_and_give_the_offset():
    # six circles in the 60-s turn (36 deg/s): three blocks of two circles each
    ac = load_aircraft("3dr-solo-2018")
    new, note = flight_trim(_hover(turn_dps=36.0), ac)
    assert "over 3 block(s) of 24 s" in note  # the 71 s found (turn and pads) / 3
    trim = new.conventions.attitude_trim
    assert trim["phi"].value == pytest.approx(np.degrees(PHI0), abs=0.01)
    assert trim["theta"].value == pytest.approx(np.degrees(THETA0), abs=0.01)


def test_a_descriptor_without_a_hover_model_keeps_its_trim_and_says_why():
    ac = load_aircraft("3dr-solo-2018")
    climbing_only = ac.model_copy(update={"rates": [r for r in ac.rates if r.ascent_rate.si() > 0]})
    new, note = flight_trim(_hover(), climbing_only)
    assert new is climbing_only
    assert "could not give a trim" in note and "no model for ascent rate 0" in note


def test_yaw_dropouts_do_not_hide_the_turn():
    # a log's yaw drops out for single samples (telemetry): the turn and the trim are the
    # same; before, one missing yaw sample anywhere in the log meant "no heading turn"
    ds = _hover()
    yaw = ds["platform_yaw"].values.copy()
    yaw[[5, 450, 620, 777, 901, 1500]] = np.nan  # before, inside and after the 40-100 s turn
    ds["platform_yaw"] = ("time", yaw)
    first, last, span = turning_span(ds)
    t = (ds.time.values - ds.time.values[0]) / np.timedelta64(1, "s")
    assert span == pytest.approx(360.0, abs=6.0)
    assert t[first] == pytest.approx(35.0, abs=1.5) and t[last] == pytest.approx(105.0, abs=1.5)
    new, note = flight_trim(ds, load_aircraft("3dr-solo-2018"))
    assert "heading turn" in note and "no heading turn" not in note
    trim = new.conventions.attitude_trim
    assert trim["phi"].value == pytest.approx(np.degrees(PHI0), abs=0.01)
    assert trim["theta"].value == pytest.approx(np.degrees(THETA0), abs=0.01)


def test_a_long_yaw_gap_ends_the_turn():
    # 15 s without yaw in a four-circle turn (40-100 s at 24 deg/s): its halves are
    # 40-60 s (480 deg) and 75-100 s (600 deg); the longer is the turn, padded by 5 s
    ds = _hover(turn_dps=24.0)
    t = (ds.time.values - ds.time.values[0]) / np.timedelta64(1, "s")
    yaw = ds["platform_yaw"].values.copy()
    yaw[(t >= 60.0) & (t < 75.0)] = np.nan
    ds["platform_yaw"] = ("time", yaw)
    first, last, span = turning_span(ds)
    assert span == pytest.approx(600.0, abs=30.0)
    assert t[first] == pytest.approx(70.0, abs=1.5) and t[last] == pytest.approx(105.0, abs=1.5)
    assert turning_span(ds.assign(platform_yaw=ds["platform_yaw"] * np.nan)) is None


def _offset(ds: xr.Dataset, roll_deg: float) -> xr.Dataset:
    """The same hover flown with ``roll_deg`` more of body-fixed roll offset."""
    return ds.assign(platform_roll=ds["platform_roll"] + roll_deg)


def test_flights_pool_to_the_mean_offset_with_their_scatter():
    # two hovers with roll offsets 0.3 and 0.1 deg (the second 0.2 deg less) and the same
    # pitch offset: equal weights, so the pool is 0.2 deg; their own SEs are far below
    # their difference, so the SE is the scatter's: sqrt(chi2 / 1) x s / sqrt(2) = d / 2
    ac = load_aircraft("3dr-solo-2018")
    a = _hover(seed=1)
    b = _offset(a, -0.2)  # the same noise: the same SEs
    new, notes = pooled_trim([a, b, _hover(turn_dps=0.0)], ac, names=["a", "b", "still"])
    trim = new.conventions.attitude_trim
    assert trim["phi"].value == pytest.approx(0.2, abs=0.005)
    assert trim["phi"].se == pytest.approx(0.1, abs=0.005)
    assert trim["theta"].value == pytest.approx(np.degrees(THETA0), abs=0.01)
    assert trim["theta"].se < 0.01  # the pitch offsets agree: their own SE
    assert notes[2].startswith("still: no heading turn")
    assert "pooled over 2 of 3 flights" in notes[-1]
    with pytest.raises(DataError, match="no flight has a heading turn"):
        pooled_trim([_hover(turn_dps=0.0)], ac)
