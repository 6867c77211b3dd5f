"""The drag curve fitted from steady translations (issue 18).

Oracles: a translational equation integrated here with scipy (``solve_ivp``) from a drag law
written in this file, and the twin's airframe (RotorPy's aerodynamics, ``windval.simulate``,
which imports nothing of ``windval.uas``): its parasitic drag ``c_D / m`` and its
small-perturbation ``X_u`` (:func:`windval.simulate.twin.dynamics.linearisation`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from scipy.integrate import solve_ivp

import windval
from windval.campaign.twin import identification_flights
from windval.errors import ModelError
from windval.simulate.twin.airframe import SOLO
from windval.simulate.twin.dynamics import linearisation
from windval.uas.sysid.drag import fit_drag_curve

G = 9.80665


def _lean(t: np.ndarray, leans: list[float], hold: float = 25.0) -> np.ndarray:
    """Smooth holds of each lean [rad], one after the other, with rests between."""
    out = np.zeros_like(t)
    for i, lean in enumerate(leans):
        b = 20.0 + i * (hold + 30.0)
        edge = np.clip(np.minimum(t - b, b + hold - t) / 4.0, 0.0, 1.0)
        out += lean * np.sin(0.5 * np.pi * edge) ** 2
    return out


def _state(k1: float, k2: float, seconds: float = 500.0, wind=(0.3, -0.2)) -> xr.Dataset:
    dt = 0.1
    t = np.arange(0.0, seconds, dt)
    leans = np.radians([3.0, -3.0, 5.0, -5.0])
    theta = _lean(t, list(leans))
    phi = _lean(t - 250.0, list(-leans))

    def rhs(tt, y):
        th = np.interp(tt, t, theta)
        ph = np.interp(tt, t, phi)
        ua, va = y[0] - wind[0], y[1] - wind[1]
        speed = np.hypot(ua, va)
        return [-G * np.tan(th) - (k1 + k2 * speed) * ua, G * np.tan(ph) - (k1 + k2 * speed) * va]

    sol = solve_ivp(rhs, (0, t[-1]), [wind[0], wind[1]], t_eval=t, max_step=0.05, rtol=1e-8)
    rng = np.random.default_rng(3)
    vn = sol.y[0] + rng.normal(0, 0.03, t.size)
    ve = sol.y[1] + rng.normal(0, 0.03, t.size)
    time = pd.Timestamp("2018-06-04T11:00").to_datetime64() + (t * 1e9).astype("timedelta64[ns]")
    zero = np.zeros(t.size)
    deg = np.degrees
    return xr.Dataset(
        {
            "platform_roll": ("time", deg(phi) + rng.normal(0, 0.05, t.size)),
            "platform_pitch": ("time", deg(theta) + rng.normal(0, 0.05, t.size)),
            "platform_yaw": ("time", zero),
            "platform_roll_rate": ("time", zero),
            "platform_pitch_rate": ("time", zero),
            "platform_yaw_rate": ("time", zero),
            "velocity_north": ("time", vn),
            "velocity_east": ("time", ve),
            "velocity_down": ("time", zero),
            "height": ("time", zero + 10.0),
        },
        coords={"time": time},
        attrs={"raw_files": "synthetic.bin"},
    )


def test_the_fit_recovers_a_known_drag_law():
    fit = fit_drag_curve([_state(0.15, 0.01)])
    assert fit.significant
    assert fit.k2 == pytest.approx(0.01, rel=0.05)
    assert fit.k1 == pytest.approx(0.15, rel=0.03)
    assert fit.per_axis["x"]["gravity"] == pytest.approx(-G, rel=0.03)
    assert fit.per_axis["y"]["gravity"] == pytest.approx(G, rel=0.03)
    assert abs(fit.k2 - 0.01) < 3 * fit.k2_se
    assert fit.max_airspeed > 3.0


def test_the_fit_finds_the_wind_each_run_flew_in():
    # _state flies every run in a wind of (0.3, -0.2) m/s (north, east; heading north): the
    # two equations' wind steps, combined by their inverse variances, converge on it
    fit = fit_drag_curve([_state(0.15, 0.01)])
    assert fit.winds.shape[1] == 2 and fit.winds.shape[0] >= 1
    np.testing.assert_allclose(fit.winds, np.broadcast_to([0.3, -0.2], fit.winds.shape), atol=0.03)


def test_the_hover_derivatives_of_a_fit_by_hand():
    fit = fit_drag_curve([_state(0.15, 0.01)])
    d = fit.hover_derivatives(0.8)
    x = fit.per_axis["x"]
    assert d["X_u"][0] == 0.0
    # the axis's own k1 and k2, and the variance of k1 + 0.8 k2 with their covariance
    assert d["X_u"][1] == pytest.approx(-(x["k1"] + 0.8 * x["k2"]))
    var = x["k1_se"] ** 2 + 0.8**2 * x["k2_se"] ** 2 + 2 * 0.8 * x["k1_k2_cov"]
    assert d["X_u"][2] == pytest.approx(np.sqrt(var))
    assert x["k1_k2_cov"] < 0  # a steeper curve needs less linear drag for the same data
    # the drag law's hover secant over 0.8 m/s: k1 + k2 * 0.8 = 0.158
    assert -d["Y_v"][1] == pytest.approx(0.158, rel=0.03)


def test_a_linear_drag_is_not_taken_for_a_curve():
    fit = fit_drag_curve([_state(0.17, 0.0)])
    assert not fit.significant
    assert abs(fit.k2) < 3 * fit.k2_se
    assert "taken as linear" in fit.notes[0]


def test_slow_flights_are_refused_with_the_manoeuvre_to_fly():
    ds = _state(0.15, 0.01)
    slow = ds.assign(velocity_north=ds.velocity_north * 0.1, velocity_east=ds.velocity_east * 0.1)
    with pytest.raises(ModelError, match="steady translations"):
        fit_drag_curve([slow])


@pytest.fixture(scope="module")
def drag_flight(tmp_path_factory):
    logs = identification_flights(
        out=tmp_path_factory.mktemp("twin-drag"), ascent_rates=[], drag=True, seed=5
    )
    assert [p.name for p in logs] == ["ident-drag-1.bin"]
    return windval.open_dataset(logs[0])


def test_the_twins_drag_flight_gives_its_airframes_drag(drag_flight):
    fit = fit_drag_curve([drag_flight])
    assert fit.significant
    # the twin's parasitic drag c_D |V| V over its mass (RotorPy's model, SOLO's numbers)
    assert fit.k2 == pytest.approx(SOLO.drag[0] / SOLO.mass, rel=0.15)
    assert abs(fit.k2 - SOLO.drag[0] / SOLO.mass) < 3 * fit.k2_se
    # and the low-speed drag its small-perturbation derivative (rotor drag at hover)
    assert fit.k1 == pytest.approx(-linearisation(SOLO, 0.0)["X_u"], rel=0.05)
    assert 4.0 < fit.max_airspeed < 9.0
