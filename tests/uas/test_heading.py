"""The flight's compass error from its heading check (issue 18, ``windval.uas.heading``).

Oracles, all by hand and none from the code under test:

* the pulses' kinematics: a ground velocity written as smooth bumps in four directions, its
  acceleration differentiated analytically, the thrust acceleration that flies it from
  ``dv/dt = f - D (v - W)`` (with gusts: ``W`` plus first-order Gauss-Markov noise, which
  the thrust then flies against too), and the attitude of that thrust from the two-line
  relations of a multirotor holding its height, ``f_fwd = -g tan(theta)``, ``f_right = g
  tan(phi) / cos(theta)`` (the logged heading is the true one plus the offset);
* a logged yaw turned by ``delta`` turns a wind estimate's direction by ``delta``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy.signal import lfilter

from windval.config.aircraft import load_aircraft
from windval.uas.heading import (
    HeadingSettings,
    check_spans,
    fit_heading_offset,
    flight_heading,
)
from windval.uas.inflight import flight_corrections
from windval.uas.result import trimmed_heading
from windval.uas.uncertainty import systematic_components
from windval.uas.wind import estimate_winds

G = 9.80665
PSI = math.radians(300.0)
DRAG = 0.2
WIND = (1.0, -2.0)  # north, east [m/s]


def _bump(t: np.ndarray, begin: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """sin^2 bump of unit height on [begin, begin + length] and its time derivative."""
    x = np.clip((t - begin) / length, 0.0, 1.0)
    inside = (t > begin) & (t < begin + length)
    y = np.where(inside, np.sin(np.pi * x) ** 2, 0.0)
    dy = np.where(inside, np.pi / length * np.sin(2 * np.pi * x), 0.0)
    return y, dy


def _check_state(
    offset_deg: float,
    *,
    speed: float = 5.0,
    directions_deg: tuple[float, ...] = (0.0, 180.0, 90.0, 270.0),
    gust: float = 0.0,
    seed: int = 0,
    quiet_s: float = 20.0,
    nose_first: bool = False,
    roll_error_deg: float = 0.0,
) -> xr.Dataset:
    """A hover with four pulses (heading frame directions) at 10 Hz, logged ``offset`` off.

    ``nose_first``: the aircraft turns (in 4 s, from 0.5 s after each pulse) to fly each
    pulse nose first, as a pilot flying a box does; ``roll_error_deg``: the logged roll's
    level error.
    """
    rng = np.random.default_rng(seed)
    dt = 0.1
    n_pulse = len(directions_deg)
    t = np.arange(0.0, 2 * quiet_s + 13.0 * n_pulse, dt)
    vn = np.zeros_like(t)
    ve = np.zeros_like(t)
    an = np.zeros_like(t)
    ae = np.zeros_like(t)
    yaw = np.full(t.size, PSI + (math.radians(directions_deg[0]) if nose_first else 0.0))
    for i, d in enumerate(directions_deg):
        y, dy = _bump(t, quiet_s + 13.0 * i, 8.0)
        az = PSI + math.radians(d)
        if nose_first and i + 1 < len(directions_deg):
            turn = math.radians(directions_deg[i + 1] - d)
            frac = np.clip((t - (quiet_s + 13.0 * i + 8.5)) / 4.0, 0.0, 1.0)
            yaw = np.where(frac > 0.0, az + turn * frac, yaw)
        vn += speed * math.cos(az) * y
        ve += speed * math.sin(az) * y
        an += speed * math.cos(az) * dy
        ae += speed * math.sin(az) * dy
    a = math.exp(-dt / 3.0)  # gusts: 3-s Gauss-Markov, stationary, ``gust`` m/s one-sigma
    gn, ge = (
        lfilter([gust * math.sqrt(1 - a * a)], [1.0, -a], rng.standard_normal(t.size))
        for _ in range(2)
    )
    fn = an + DRAG * (vn - WIND[0] - gn)
    fe = ae + DRAG * (ve - WIND[1] - ge)
    c, s = np.cos(yaw), np.sin(yaw)
    f_fwd, f_right = c * fn + s * fe, -s * fn + c * fe
    pitch = -np.arctan(f_fwd / G)
    roll = np.arctan(f_right * np.cos(pitch) / G) + math.radians(roll_error_deg)
    time = np.datetime64("2018-06-05T22:00:00", "ns") + (t * 1e9).astype("timedelta64[ns]")
    deg = {"units": "degree"}
    ms = {"units": "m s-1"}
    return xr.Dataset(
        {
            "platform_roll": ("time", np.degrees(roll), deg),
            "platform_pitch": ("time", np.degrees(pitch), deg),
            "platform_yaw": ("time", np.degrees(yaw) + offset_deg, deg),
            "velocity_north": ("time", vn, ms),
            "velocity_east": ("time", ve, ms),
            "velocity_down": ("time", np.zeros(t.size), ms),
            "height": ("time", np.full(t.size, 10.0), {"units": "m"}),
        },
        coords={"time": time},
    )


def test_check_spans_finds_the_four_pulses_and_nothing_in_a_hover():
    ds = _check_state(3.0)
    first, last, pulses = check_spans(ds)
    assert pulses == 4
    t = (ds["time"].values - ds["time"].values[0]) / np.timedelta64(1, "s")
    # the pulses run from 20 s to 20 + 3 * 13 + 8 = 67 s; speed >= 1.5 m/s from a little
    # after each start, and the pad is 5 s
    assert 15.0 <= t[first] <= 22.0
    assert 65.0 <= t[last] <= 72.0
    hover = _check_state(3.0, speed=0.8)
    assert check_spans(hover) is None
    one_way = _check_state(3.0, directions_deg=(0.0, 10.0))
    assert check_spans(one_way) is None  # two runs the same way: a transit, not a check
    assert check_spans(one_way, HeadingSettings(min_spread_deg=0.0))[2] == 2


def _blank(ds: xr.Dataset, seconds: list[tuple[float, float]], names=None) -> xr.Dataset:
    """``ds`` with NaN in ``names`` (all variables) over each ``(begin, end)`` [s]."""
    t = (ds["time"].values - ds["time"].values[0]) / np.timedelta64(1, "s")
    gap = np.zeros(t.size, bool)
    for a, b in seconds:
        gap |= (t >= a) & (t < b)
    out = ds.copy(deep=True)
    for name in names or list(ds.data_vars):
        out[name] = out[name].where(~gap)
    return out


def test_telemetry_dropouts_inside_the_pulses_do_not_hide_the_check():
    # a tlog loses the link for 0.7-2 s at a time (13 such gaps in the 867 s of the real
    # 2018-09-17 sample): a 1-s dropout of every variable in the middle of each pulse (the
    # pulses are 8-s bumps from 20 + 13 i s) leaves the same four pulses and the same span
    # (its ends are seconds away from the gaps), and the fit the same offset
    ds = _check_state(3.0)
    clean = check_spans(ds)
    gappy = _blank(ds, [(20.0 + 13.0 * i + 3.5, 20.0 + 13.0 * i + 4.5) for i in range(4)])
    assert check_spans(gappy) == clean
    first, last, _ = clean
    fit = fit_heading_offset(gappy.isel(time=slice(first, last + 1)))
    assert math.degrees(fit.offset) == pytest.approx(3.0, abs=0.03)


def test_a_missing_yaw_sample_near_300_deg_is_no_yaw_rate():
    # the logged heading is 303 deg: one missing yaw sample in every 30 (3 s) is a gap of
    # 0.1 s, not a turn through north and back; the check is the clean one
    ds = _check_state(3.0)
    t = (ds["time"].values - ds["time"].values[0]) / np.timedelta64(1, "s")
    lost = [(x - 0.01, x + 0.01) for x in t[5::30]]
    assert check_spans(_blank(ds, lost, ["platform_yaw"])) == check_spans(ds)


def test_a_level_error_goes_into_the_constant_only_while_the_heading_holds():
    # a 1-deg roll level error (the logged roll reads 1 deg right of the true one) is a
    # constant acceleration g tan(1 deg) = 0.17 m/s2 in the earth frame while the heading
    # holds: the fit's constant takes it and the offset comes back
    held = _check_state(3.0, roll_error_deg=1.0)
    first, last, _ = check_spans(held)
    fit = fit_heading_offset(held.isel(time=slice(first, last + 1)))
    assert math.degrees(fit.offset) == pytest.approx(3.0, abs=0.03)
    # a box flown nose first (the heading turns 90 deg between the legs): the same error
    # turns with the nose and is at right angles to each leg's thrust, as a heading error
    # is (about 0.17 / (D v) rad); no heading check there (the check needs one heading)
    box = _check_state(0.0, nose_first=True, roll_error_deg=1.0)
    assert check_spans(box) is None
    assert check_spans(_check_state(0.0, nose_first=True, directions_deg=(0.0, 180.0))) is None


@pytest.mark.parametrize("offset", [-4.0, 0.0, 3.0])
def test_the_offset_and_the_drag_come_back_from_noise_free_pulses(offset):
    ds = _check_state(offset)
    first, last, _ = check_spans(ds)
    fit = fit_heading_offset(ds.isel(time=slice(first, last + 1)))
    # within the integration of the 10-Hz samples
    assert math.degrees(fit.offset) == pytest.approx(offset, abs=0.02 + 0.002 * abs(offset))
    assert fit.drag_rate == pytest.approx(DRAG, rel=0.02)


@pytest.mark.parametrize("offset", [20.0, -30.0, 45.0])
def test_a_large_compass_error_comes_back_whole(offset):
    # magnetic interference can put a compass tens of degrees off: the logged thrust is the
    # true one turned by the offset (not f + offset J f), and the fit must give it back
    # from noise-free pulses as it does a small one (a linear fit gave 29.45 for 30 and
    # 42.4 for 45)
    ds = _check_state(offset)
    first, last, _ = check_spans(ds)
    fit = fit_heading_offset(ds.isel(time=slice(first, last + 1)))
    assert math.degrees(fit.offset) == pytest.approx(offset, abs=0.01)
    assert fit.drag_rate == pytest.approx(DRAG, rel=0.01)


def test_its_standard_error_covers_the_errors_of_noisy_checks():
    z = []
    for seed in range(40):
        ds = _check_state(2.0, gust=0.8, seed=seed)
        first, last, _ = check_spans(ds)
        fit = fit_heading_offset(ds.isel(time=slice(first, last + 1)))
        z.append((math.degrees(fit.offset) - 2.0) / math.degrees(fit.offset_se))
    z = np.abs(np.array(z))
    assert 0.55 <= np.mean(z < 1.0) <= 0.85
    assert np.mean(z < 2.0) >= 0.85


def test_flight_heading_sets_the_offset_and_without_a_check_keeps_the_descriptor():
    base = load_aircraft("3dr-solo-2018")
    ac, note = flight_heading(_check_state(3.0), base)
    psi = ac.conventions.attitude_trim["psi"]
    assert psi.value == pytest.approx(3.0, abs=0.05)
    assert psi.units == "deg" and psi.se is not None and psi.se < 0.5
    assert "4 pulses" in note and "+3.0" in note
    # the roll and pitch trims the descriptor had are kept beside it
    assert set(base.conventions.attitude_trim) <= set(ac.conventions.attitude_trim)
    same, why = flight_heading(_check_state(3.0, speed=0.8), base)
    assert same is base
    assert "no heading check" in why


def test_a_check_no_better_than_the_assumed_heading_bias_is_not_used():
    # pulses of 2 m/s in 0.8 m/s gusts: a fit whose standard error (4.0 deg here) is larger
    # than the heading bias assumed without a check (2 deg, HEADING_BIAS_DEG) would turn
    # the winds by more error than it takes away; the logged heading is kept, and the note
    # gives the fit
    base = load_aircraft("3dr-solo-2018")
    ds = _check_state(3.0, speed=2.0, gust=0.8, seed=1)
    first, last, _ = check_spans(ds)
    fit = fit_heading_offset(ds.isel(time=slice(first, last + 1)))
    assert math.degrees(fit.offset_se) > 2.0
    same, why = flight_heading(ds, base)
    assert same is base
    assert "no better than" in why and f"{math.degrees(fit.offset_se):.2f}" in why


def test_a_trim_fitted_after_the_heading_keeps_the_heading_offset():
    # the trim and the heading offset are separate entries of attitude_trim: setting the
    # trim (a trim sweep, a calibration) after the heading must not drop the offset
    from windval.uas.calibration.gains import with_attitude_trim

    ac, _ = flight_heading(_check_state(3.0), load_aircraft("3dr-solo-2018"))
    both = with_attitude_trim(ac, math.radians(0.4), math.radians(-0.3), 0.001, 0.001, "t")
    trim = both.conventions.attitude_trim
    assert trim["psi"] == ac.conventions.attitude_trim["psi"]
    assert trim["theta"].value == pytest.approx(0.4) and trim["phi"].value == pytest.approx(-0.3)


def test_the_estimators_take_the_offset_off_the_heading():
    base = load_aircraft("3dr-solo-2018")
    ac, _ = flight_heading(_check_state(3.0), base)
    yaw = np.radians([300.0, 10.0])
    off = trimmed_heading(ac, yaw)
    psi = ac.conventions.attitude_trim["psi"].value
    assert np.degrees(yaw - off) == pytest.approx([psi, psi])
    assert psi == pytest.approx(3.0, abs=0.05)
    assert trimmed_heading(base, yaw) is yaw


@pytest.mark.parametrize("method", ["drbwindpro", "steady", "tilt"])
def test_every_method_takes_the_offset_off_the_logged_yaw(method):
    # the estimate of the corrected aircraft on the log is the plain aircraft's on the log
    # whose yaw is lowered by the offset by hand (all of each method's use of the heading);
    # the tilt method's direction is the yaw plus the lean's azimuth, so it turns by exactly
    # the offset
    from windval.config.aircraft import TiltCalibration
    from windval.uas.wind import estimate_wind

    tilt = TiltCalibration(
        curve="sqrt_tan", a={"value": 30.0, "units": "m s-1"}, b={"value": -4.1, "units": "m s-1"}
    )
    base = load_aircraft("3dr-solo-2018").model_copy(update={"tilt_calibration": tilt})
    ds = _check_state(3.0)
    ac, _ = flight_heading(ds, base)
    psi = ac.conventions.attitude_trim["psi"].value
    by_hand = ds.assign(platform_yaw=ds["platform_yaw"] - psi)
    fixed, ref = estimate_wind(ds, ac, method), estimate_wind(by_hand, base, method)
    for name in ("northward_wind", "eastward_wind"):
        assert np.isfinite(fixed[name].values).sum() > 100
        np.testing.assert_allclose(fixed[name].values, ref[name].values, atol=1e-9)
    if method == "tilt":
        plain = estimate_wind(ds, base, method)["wind_from_direction"].values
        turned = (plain - fixed["wind_from_direction"].values) % 360.0
        ok = np.isfinite(turned)
        assert turned[ok] == pytest.approx(np.full(ok.sum(), psi), abs=1e-9)


def test_in_flight_corrections_do_not_claim_the_autopilots_wind():
    # the ekf method is the autopilot's own wind, which takes neither the trim nor the
    # heading offset: the logged values come out, and no note says an offset was taken off
    ds = _check_state(3.0)
    n = ds.sizes["time"]
    ekf = {"eastward_wind_ekf": -2.0, "northward_wind_ekf": 1.0, "wind_speed_ekf": 5**0.5}
    ds = ds.assign({k: ("time", np.full(n, v), {"units": "m s-1"}) for k, v in ekf.items()})
    ds["wind_from_direction_ekf"] = ("time", np.full(n, 360.0 - 63.43494882), {"units": "degree"})
    out = estimate_winds([ds], "3dr-solo-2018", "ekf", corrections=flight_corrections)
    assert out["eastward_wind"].values == pytest.approx(np.full(n, -2.0))
    for name in ("heading_offset_source", "attitude_trim_source"):
        assert "not applied" in out.attrs[name]


def test_the_systematic_error_uses_the_fitted_standard_error():
    base = load_aircraft("3dr-solo-2018")
    ac, _ = flight_heading(_check_state(3.0, gust=0.5), base)
    se = math.radians(ac.conventions.attitude_trim["psi"].se)
    n = 3
    zeros = np.zeros(n)
    wind = (np.full(n, 4.0), np.full(n, -3.0))  # north, east
    for aircraft, bias in ((base, math.radians(2.0)), (ac, se)):
        sources, comps, _ = systematic_components(
            aircraft, np.array([0.0]), np.zeros(n, int), zeros, zeros, zeros, wind=wind
        )
        k = sources.index("psi_bias")
        # a heading error b turns (N, E) by b: (-E b, N b)
        assert comps[:, k, 0] == pytest.approx(3.0 * bias)
        assert comps[:, k, 1] == pytest.approx(4.0 * bias)


def test_estimate_winds_in_flight_turns_the_wind_back_by_the_offset():
    ds = _check_state(3.0)
    plain = estimate_winds([ds], "3dr-solo-2018", "steady")
    fixed = estimate_winds([ds], "3dr-solo-2018", "steady", corrections=flight_corrections)
    assert "heading_offset_source" in fixed.attrs and "+3.0" in fixed.attrs["heading_offset_source"]
    assert "no heading turn" in fixed.attrs["attitude_trim_source"]  # no trim sweep here
    assert "heading_offset_source" not in plain.attrs
    # the logged heading is 3 deg clockwise of the true one: the air-relative part of every
    # wind (the wind less the GPS velocity, which is the earth's) turns 3 deg anticlockwise
    # (within the fit's 0.02 deg)
    vn, ve = ds["velocity_north"].values, ds["velocity_east"].values
    an = plain["northward_wind"].values - vn
    ae = plain["eastward_wind"].values - ve
    c, s = math.cos(math.radians(3.0)), math.sin(math.radians(3.0))
    ok = np.isfinite(an)
    assert ok.sum() > 100
    assert fixed["northward_wind"].values[ok] == pytest.approx((c * an + s * ae + vn)[ok], abs=2e-3)
    assert fixed["eastward_wind"].values[ok] == pytest.approx((-s * an + c * ae + ve)[ok], abs=2e-3)
