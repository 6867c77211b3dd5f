"""The drag curve (issue 18): from a linear model's airspeed to the true one.

Oracles: the quadratic formula (hover), scipy's ``brentq`` on the defining equation (climb),
numerical derivatives, and the steady state of a vehicle whose tilt follows a quadratic drag
law written here from its physics (``g tan(theta) = (k_1 + k_2 |V|) V``).
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.optimize import brentq

from windval.config.aircraft import Aircraft, DragCurve, Quantity, TiltCalibration, load_aircraft
from windval.errors import ModelError
from windval.uas.baselines import steady_inversion
from windval.uas.drag import (
    airspeed_from_linear,
    curve_airspeed,
    curve_speed,
    drag_correction,
    reference_airspeed,
)
from windval.uas.drbwindpro import drbwindpro
from windval.uas.models import linear_model, steady_tilt_gains

K2 = 0.01


def _with_drag(base: Aircraft, k2: float = K2, se: float | None = 0.001) -> Aircraft:
    curve = DragCurve(quadratic=Quantity(value=k2, se=se, units="m-1"))
    return base.model_copy(update={"drag": curve})


def test_hover_airspeed_is_the_root_of_the_quadratic():
    x_u = -0.15
    for u_lin in (0.5, 2.0, 3.0, 6.0):
        ax, ay, _ = airspeed_from_linear(
            np.array([u_lin]), np.array([0.0]), np.array([x_u]), np.array([x_u]), K2,
            np.array([0.0]), np.array([0.0]),
        )  # fmt: skip
        k1 = 0.15
        want = (-k1 + np.sqrt(k1**2 + 4 * K2 * 0.15 * u_lin)) / (2 * K2)
        assert ax[0] == pytest.approx(want, rel=1e-9)
        assert ay[0] == 0.0


def test_climb_airspeed_solves_the_drag_balance_in_both_axes():
    x_u, y_v, ref, vz = -0.16, -0.17, 1.3, 1.0
    ux, uy = 2.0, -3.0
    ax, ay, _ = airspeed_from_linear(
        np.array([ux]), np.array([uy]), np.array([x_u]), np.array([y_v]), K2,
        np.array([ref]), np.array([vz]),
    )  # fmt: skip
    k1x, k1y = 0.16 - K2 * ref, 0.17 - K2 * ref
    # the same speed along both axes: solve the x balance for a given |V| by brentq
    va = np.sqrt(ax[0] ** 2 + ay[0] ** 2 + vz**2)
    bx = brentq(lambda a: (k1x + K2 * va) * a - 0.16 * ux, 0, 10)
    by = brentq(lambda a: (k1y + K2 * va) * a - 0.17 * uy, -10, 0)
    assert ax[0] == pytest.approx(bx, rel=1e-9)
    assert ay[0] == pytest.approx(by, rel=1e-9)
    assert abs(ax[0]) < abs(ux) and abs(ay[0]) < abs(uy)


def test_jacobian_is_the_derivative_of_the_map_along_and_across():
    x_u = np.array([-0.15])
    y_v = np.array([-0.16])
    h = 1e-6
    ref, vz = np.array([1.0]), np.array([0.5])

    def air(ux, uy):
        ax, ay, _ = airspeed_from_linear(np.array([ux]), np.array([uy]), x_u, y_v, K2, ref, vz)
        return np.array([ax[0], ay[0]])

    u = (3.0, 1.0)
    _, _, jac = airspeed_from_linear(np.array([u[0]]), np.array([u[1]]), x_u, y_v, K2, ref, vz)
    numeric = np.column_stack([
        (air(u[0] + h, u[1]) - air(u[0] - h, u[1])) / (2 * h),
        (air(u[0], u[1] + h) - air(u[0], u[1] - h)) / (2 * h),
    ])  # fmt: skip
    np.testing.assert_allclose(jac[0], numeric, rtol=1e-5, atol=1e-8)
    # across the airspeed the map is steeper than along it (|V_a| does not change there)
    along = np.array(u) / np.hypot(*u)
    across = np.array([-along[1], along[0]])
    assert across @ jac[0] @ across > along @ jac[0] @ along


def test_reference_airspeed_by_hand():
    x = np.array([0.5, -0.5, 1.0, np.nan])
    a = np.array([1.0, 1.0, 2.0, 5.0])
    # (1 * 0.25 + 1 * 0.25 + 2 * 1) / (0.25 + 0.25 + 1) = 2.5 / 1.5
    assert reference_airspeed(x, a) == pytest.approx(2.5 / 1.5)
    assert np.isnan(reference_airspeed(np.zeros(3), np.ones(3)))


def test_a_curve_that_leaves_no_linear_drag_is_refused():
    with pytest.raises(ModelError, match="no linear drag"):
        airspeed_from_linear(
            np.array([1.0]), np.array([0.0]), np.array([-0.01]), np.array([-0.01]), K2,
            np.array([2.0]), np.array([0.0]),
        )  # fmt: skip


def test_no_curve_no_correction():
    base = load_aircraft("3dr-solo-2018")
    z = np.zeros(3)
    assert drag_correction(base, np.array([0.0]), np.zeros(3, int), z, z, z, z) is None


def test_descriptor_checks_the_curve_units_and_sign():
    base = load_aircraft("3dr-solo-2018")
    data = base.model_dump(mode="json")
    data["drag"] = {"quadratic": {"value": 0.01, "units": "m/s"}}
    with pytest.raises(ValidationError, match="dimension"):
        Aircraft.model_validate(data)
    data["drag"] = {"quadratic": {"value": -0.01, "units": "m-1"}}
    with pytest.raises(ValidationError, match="positive"):
        Aircraft.model_validate(data)


def _hover_in_quadratic_drag(ac: Aircraft, wind: float, n: int = 900):
    """A noise-free hover heading north in a wind from the south (blowing north at
    ``wind``), its tilt from the quadratic drag law: the linear model's tilt relation
    ``theta = -W_lin / k_x`` holds for the linear airspeed ``W_lin`` whose linear drag
    ``|X_u| W_lin`` equals ``(k_1 + k_2 W) W``."""
    m = linear_model(ac, 0.0)
    p = m.parameters
    gx = abs(p["X_u"])
    k1 = gx  # reference airspeed 0 for the published descriptor (V_z = 0)
    w_lin = (k1 + K2 * wind) * wind / gx
    theta = w_lin / steady_tilt_gains(m).k_x
    one = np.ones(n)
    return dict(
        time=np.arange(n) * 0.1, roll=0 * one, pitch=theta * one, yaw=0 * one,
        p=0 * one, q=0 * one, r=0 * one, vn=0 * one, ve=0 * one, vd=0 * one,
        d_roll=0 * one, d_pitch=-p["M_theta"] * theta / p["M_delta"] * one,
    )  # fmt: skip


@pytest.mark.parametrize("wind", [1.0, 3.0, 6.0])
def test_both_models_read_the_true_wind_of_a_quadratic_drag_hover(wind):
    base = load_aircraft("3dr-solo-2018")
    ac = _with_drag(base)
    a = _hover_in_quadratic_drag(ac, wind)
    keys = ("roll", "pitch", "yaw", "p", "q", "r", "vn", "ve", "vd")
    est = drbwindpro(ac, a["time"], *(a[k] for k in keys), d_roll=a["d_roll"],
                     d_pitch=a["d_pitch"])  # fmt: skip
    inv = steady_inversion(ac, a["time"], a["roll"], a["pitch"], a["yaw"], a["vn"], a["ve"],
                           a["vd"])  # fmt: skip
    np.testing.assert_allclose(inv.northward_wind, wind, rtol=1e-9)
    np.testing.assert_allclose(est.northward_wind, wind, rtol=1e-6)
    np.testing.assert_allclose(est.eastward_wind, 0.0, atol=1e-6)
    # without the curve both read the linear airspeed, high by k_2 W / k_1
    lin = steady_inversion(base, a["time"], a["roll"], a["pitch"], a["yaw"], a["vn"],
                           a["ve"], a["vd"])  # fmt: skip
    gx = abs(linear_model(base, 0.0).parameters["X_u"])
    np.testing.assert_allclose(lin.northward_wind, wind * (1 + K2 * wind / gx), rtol=1e-9)
    # the curve's standard error is a systematic source of both
    assert "drag_curve" in est.systematic_sources and "drag_curve" in inv.systematic_sources
    assert "drag assumed linear" not in " ".join(est.info["systematic_notes"])


def test_calibrated_gains_drop_the_curve():
    from windval.uas.calibration import set_model_gains

    ac = set_model_gains(_with_drag(load_aircraft("3dr-solo-2018")), 50.0, -50.0, k_x_se=None,
                         k_y_se=None, note="test")  # fmt: skip
    assert ac.drag is None
    assert "drag curve is dropped" in ac.history[-1]


def test_the_solve_converges_far_beyond_a_hovers_airspeed():
    # a draggy airframe at 15 m/s of linear airspeed: the fixed point contracts slowly there
    x_u, k2 = np.array([-0.15]), 0.05
    ax, ay, _ = airspeed_from_linear(
        np.array([15.0]), np.array([0.0]), x_u, x_u, k2, np.array([0.0]), np.array([0.0])
    )
    want = (-0.15 + np.sqrt(0.15**2 + 4 * k2 * 0.15 * 15.0)) / (2 * k2)
    assert ax[0] == pytest.approx(want, rel=1e-10) and ay[0] == 0.0


def _curve(curve="linear", a=44.0, b=0.3, a_se=0.5, b_se=0.04, rho=-0.8):
    units = "m/s/rad" if curve == "linear" else "m/s"
    return TiltCalibration(
        curve=curve, a=Quantity(value=a, se=a_se, units=units),
        b=Quantity(value=b, se=b_se, units="m/s"), ab_correlation=rho, models_follow=True,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("curve", "a", "b", "u"),
    [
        ("linear", 44.0, 0.3, (-3.0, 1.2)),  # on the curve
        ("linear", 44.0, 0.3, (-0.1, 0.05)),  # below tau_c: linear to zero
        ("sqrt_tan", 13.0, -0.5, (2.0, -4.0)),
        ("linear", 44.0, -0.5, (-1.5, 0.5)),
    ],
)
def test_curve_airspeed_is_the_curve_speed_along_the_linear_direction(curve, a, b, u):
    """Oracle: the tilt method's curve worked out by hand, ``a x(tau) + b`` with the
    lean ``tau = |(u_x/k_x, u_y/k_y)|``, and numerical derivatives for the Jacobian."""
    tc = _curve(curve, a, b)
    k_x, k_y = np.array([47.5]), np.array([-51.0])
    ax, ay, jac, err = curve_airspeed(np.array([u[0]]), np.array([u[1]]), k_x, k_y, tc)
    tau = np.hypot(u[0] / 47.5, u[1] / 51.0)
    x = np.sqrt(np.tan(tau)) if curve == "sqrt_tan" else tau
    tau_c = max(b / a if b > 0 else 0.0, 1e-3)
    speed = max(a * x + b, 0.0) if tau >= tau_c else (a * tau_c + b) * tau / tau_c
    assert np.hypot(ax[0], ay[0]) == pytest.approx(speed, rel=1e-12)
    if speed > 0:  # the linear model's direction
        assert np.arctan2(ay[0], ax[0]) == pytest.approx(np.arctan2(u[1], u[0]), abs=1e-12)
    h = 1e-7

    def air(vx, vy):
        bx, by, _, _ = curve_airspeed(np.array([vx]), np.array([vy]), k_x, k_y, tc)
        return np.array([bx[0], by[0]])

    numeric = np.column_stack([
        (air(u[0] + h, u[1]) - air(u[0] - h, u[1])) / (2 * h),
        (air(u[0], u[1] + h) - air(u[0], u[1] - h)) / (2 * h),
    ])  # fmt: skip
    np.testing.assert_allclose(jac[0], numeric, rtol=1e-5, atol=1e-7)
    if tau >= tau_c and speed > 0:  # the tilt method's parameter error, by hand
        sa, sb, rho = 0.5, 0.04, -0.8
        assert err[0] == pytest.approx(np.sqrt(x**2 * sa**2 + sb**2 + 2 * x * rho * sa * sb))


def test_curve_speed_is_zero_where_the_curve_is_negative():
    s, ds, err = curve_speed(_curve(b=-0.5), np.array([0.005, 0.02]))
    np.testing.assert_allclose(s, [0.0, 44.0 * 0.02 - 0.5])
    np.testing.assert_allclose(ds, [0.0, 44.0])
    assert err[0] == 0.0


def test_a_calibrated_descriptor_without_models_follow_keeps_its_linear_drag():
    base = load_aircraft("3dr-solo-2018")
    tc = _curve().model_copy(update={"models_follow": False})
    ac = base.model_copy(update={"tilt_calibration": tc, "drag": None})
    z = np.zeros(3)
    assert drag_correction(ac, np.array([0.0]), np.zeros(3, int), z, z, z, z) is None
    follow = ac.model_copy(update={"tilt_calibration": _curve()})
    ux = np.array([-2.0, -4.0, 1.0])
    out = drag_correction(follow, np.array([0.0]), np.zeros(3, int), ux, z, -ux, z)
    k = abs(steady_tilt_gains(linear_model(follow, 0.0)).k_x)
    np.testing.assert_allclose(out["wx"], 44.0 * np.abs(ux) / k * np.sign(-ux) + 0.3 * np.sign(-ux))
    assert out["source"] == "tilt_curve"


def test_the_curve_map_at_zero_airspeed_has_its_limit_slope():
    """At exactly zero linear airspeed (a calm sample, an attitude logged as 0) the map is
    ``a = u S(tau_c)/(tau_c |u|) tau``: along each axis ``S(tau_c)/(tau_c |k|)``, by hand
    ``tau_c = 0.3/44``, ``S(tau_c) = 0.6``, so 88/47.5 and 88/51 (it was 0, which zeroed
    the random and systematic errors that go through it)."""
    tc = _curve()
    z = np.zeros(1)
    ax, ay, jac, _ = curve_airspeed(z, z, np.array([47.5]), np.array([-51.0]), tc)
    assert ax[0] == 0.0 and ay[0] == 0.0
    np.testing.assert_allclose(jac[0], np.diag([88.0 / 47.5, 88.0 / 51.0]), rtol=1e-12)
    flat = _curve(b=-0.5)  # the curve is zero near calm: so is its slope
    _, _, jac, _ = curve_airspeed(z, z, np.array([47.5]), np.array([-51.0]), flat)
    np.testing.assert_array_equal(jac[0], np.zeros((2, 2)))
