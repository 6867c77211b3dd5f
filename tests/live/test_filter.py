"""The step-wise filter equals the batch engine (kalman_filter) on the same sequences."""

from __future__ import annotations

import numpy as np
import pytest

from windval.config.aircraft import load_aircraft
from windval.live.filter import StepFilter
from windval.uas.kalman import (
    DiscreteSystem,
    ObserverNoise,
    estimation_system,
    initial_covariance,
    kalman_filter,
)
from windval.uas.models import augmented_model, linear_model


@pytest.fixture(scope="module")
def systems() -> list[DiscreteSystem]:
    solo = load_aircraft("3dr-solo-2018")
    noise = ObserverNoise.from_aircraft(solo)
    return [
        estimation_system(
            augmented_model(linear_model(solo, r), "reduced"), noise, 0.08
        ).discretize(0.1)
        for r in (0.0, 1.0, 2.0)
    ]


def _sequence(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n, 9)) * 0.1
    u = rng.normal(size=(n, 4)) * 0.05
    vel = np.zeros(n, bool)
    vel[::2] = True  # 5 Hz GPS on the 10 Hz grid
    vel[n // 3 : n // 3 + 40] = False  # a 4-s gap
    z[~vel, 3:6] = np.nan
    z[2 * n // 3 : 2 * n // 3 + 15, :] = np.nan  # nothing at all (lost packets)
    z[rng.random(n) < 0.01, 6] = np.nan
    mi = np.zeros(n, int)
    mi[n // 2 :] = 1
    mi[3 * n // 4 :] = 2
    return z, u, mi


@pytest.mark.parametrize("seed", [0, 1])
def test_step_filter_equals_batch_filter(systems, seed) -> None:
    n = 1500
    z, u, mi = _sequence(n, seed)
    x0 = np.random.default_rng(seed + 10).normal(size=12) * 0.1
    p0 = initial_covariance(systems, z, mi) * 2.0
    batch = kalman_filter(systems, z, u, model_index=mi, x0=x0, P0=p0)
    step = StepFilter(systems, x0, p0)
    xs = np.empty((n, 12))
    var = np.empty((n, 12))
    for k in range(n):
        x, p = step.step(z[k], u[k], int(mi[k]))
        xs[k], var[k] = x, np.diag(p)
    np.testing.assert_allclose(xs, batch.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(var, batch.var, rtol=0, atol=1e-9)
    assert step.steps == n


def test_state_and_covariance_are_carried_between_calls(systems) -> None:
    """Two filters fed the same sequence in different call groupings agree exactly."""
    z, u, mi = _sequence(300, 3)
    p0 = initial_covariance(systems, z, mi)
    a, b = StepFilter(systems, np.zeros(12), p0), StepFilter(systems, np.zeros(12), p0)
    for k in range(300):
        a.step(z[k], u[k], int(mi[k]))
    for k in range(150):
        b.step(z[k], u[k], int(mi[k]))
    for k in range(150, 300):
        b.step(z[k], u[k], int(mi[k]))
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.P, b.P)
