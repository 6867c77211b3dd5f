"""The paper's metrics: hand-worked differences, the hover table's arithmetic, properties."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.validation.helpers import rotated, wind_dataset
from windval.validation.averages import block_average
from windval.validation.metrics import (
    ROW_KEYS,
    absolute_value_average,
    block_differences,
    circular_mean,
    compare_blocks,
    summary,
    window_biases,
    wrap_direction,
)


def test_hover_table_absolute_value_averages():
    """The rows of the paper's hover table give its "absolute value average" row.

    Speed: SA (0.0, 0.5, -0.5, -0.1) -> 0.275, printed 0.3; SR-SoDAR (1.2, 0.7, -0.8, -1.2)
    -> 0.975, printed 1.0. Direction: SR-SoDAR (-4.0, -6.0, 12.7, -17.0) -> 9.925, printed
    9.9; SA (7.0, 4.0, 4.7, -23.6) -> 9.825, printed 9.9: within the rounding of the rows
    (each printed to 0.1 deg, so the mean of the unrounded rows is 9.825 +- 0.05).
    """
    assert absolute_value_average([0.0, 0.5, -0.5, -0.1]) == pytest.approx(0.275)
    assert round(absolute_value_average([0.0, 0.5, -0.5, -0.1]), 1) == 0.3
    assert absolute_value_average([1.2, 0.7, -0.8, -1.2]) == pytest.approx(0.975)
    assert round(absolute_value_average([1.2, 0.7, -0.8, -1.2]), 1) == 1.0
    assert round(absolute_value_average([-4.0, -6.0, 12.7, -17.0]), 1) == 9.9
    sa = absolute_value_average([7.0, 4.0, 4.7, -23.6])
    assert sa == pytest.approx(9.825)
    assert abs(sa - 9.9) <= 0.05 + 0.05 + 1e-12
    assert math.isnan(absolute_value_average([np.nan]))


def test_wrap_by_hand():
    d = wrap_direction(np.array([350.0 - 10.0, 10.0 - 350.0, 180.0, -180.0, 540.0, 0.0]))
    assert d.tolist() == [-20.0, 20.0, -180.0, -180.0, -180.0, 0.0]


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False), st.floats(-1e4, 1e4, allow_nan=False))
def test_direction_differences_always_in_range(a, b):
    d = float(wrap_direction(a - b))
    assert -180.0 <= d < 180.0
    # and it is the same angle
    assert math.isclose(math.cos(math.radians(d)), math.cos(math.radians(a - b)), abs_tol=1e-6)


def test_summary_by_hand():
    n, mbe, rmse = summary([1.0, -1.0, 2.0, np.nan])
    assert n == 3
    assert mbe == pytest.approx(2 / 3)
    assert rmse == pytest.approx(np.sqrt(6 / 3))
    assert summary([])[0] == 0


def _blocks(east, north, start="2018-06-05 18:00"):
    t = pd.date_range(start, periods=len(east), freq="300s")
    return block_average(wind_dataset(t, east, north), "300s")


def test_block_differences_by_hand():
    # reference: (E 0, N -3) = wind from north at 3 m/s; candidate from 350 deg at 4 m/s
    ref = _blocks([0.0, 0.0, np.nan], [-3.0, -3.0, -1.0])
    north, east = -4 * np.cos(np.radians(350)), -4 * np.sin(np.radians(350))
    cand = _blocks([east, east, 1.0], [north, north, 1.0])
    diff = block_differences(ref, cand)
    assert diff["present"].values.tolist() == [True, True, False]
    assert diff["wind_speed_difference"].values[:2] == pytest.approx([1.0, 1.0])
    assert diff["wind_from_direction_difference"].values[:2] == pytest.approx([-10.0, -10.0])
    result = compare_blocks(ref, cand)
    assert result.n == 2
    assert (result.speed_mbe, result.speed_rmse) == pytest.approx((1.0, 1.0))
    assert (result.direction_mbe, result.direction_rmse) == pytest.approx((-10.0, 10.0))
    assert result.reference_mean_direction % 360 == pytest.approx(0.0, abs=1e-9)
    d = result.to_dict()
    assert d["n"] == 2 and d["period_s"] == 300.0
    assert list(d)[: len(ROW_KEYS)] == list(ROW_KEYS)  # a summary row's figures come first


def test_min_speed_limits_direction_only():
    ref = _blocks([0.0, 0.0], [-3.0, -0.5])
    cand = rotated(
        wind_dataset(
            pd.date_range("2018-06-05 18:00", periods=2, freq="300s"), [0.0, 0.0], [-3.0, -0.5]
        ),
        20.0,
    )
    result = compare_blocks(ref, block_average(cand, "300s"), min_speed=2.0)
    assert result.n == 2 and result.n_direction == 1
    assert result.direction_mbe == pytest.approx(20.0)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-15, 15, allow_nan=False), st.floats(-15, 15, allow_nan=False)),
        min_size=1,
        max_size=12,
    )
)
def test_series_against_itself_has_zero_bias(pairs):
    east, north = np.array(pairs).T
    blocks = _blocks(east, north)
    result = compare_blocks(blocks, blocks)
    assert result.n == len(pairs)
    assert result.speed_mbe == 0.0 and result.speed_rmse == 0.0
    if result.n_direction:
        assert result.direction_mbe == 0.0 and result.direction_rmse == 0.0


def test_circular_mean_by_hand():
    assert circular_mean([350.0, 10.0]) % 360 == pytest.approx(0.0, abs=1e-9)
    assert circular_mean([90.0, 180.0]) == pytest.approx(135.0)
    assert math.isnan(circular_mean([np.nan]))


def test_window_biases_rows():
    t = pd.date_range("2018-06-05 22:00", periods=6, freq="300s")
    ref = block_average(wind_dataset(t, np.zeros(6), -np.full(6, 2.0)), "300s")
    cand = block_average(wind_dataset(t, np.zeros(6), -np.array([2, 2.5, 3, 2, 1, 2.0])), "300s")
    rows = window_biases(
        ref,
        cand,
        {
            "hover-1805": ("2018-06-05 22:05", "2018-06-05 22:15"),
            "late": ("2018-06-05 22:20", "2018-06-05 22:25"),
        },
    )
    assert rows["window"].values.tolist() == ["hover-1805", "hover-1805", "late"]
    assert rows["wind_speed_difference"].values == pytest.approx([0.5, 1.0, -1.0])
    assert absolute_value_average(rows["wind_speed_difference"]) == pytest.approx(2.5 / 3)
