"""IEC-style agreement statistics against scipy, numpy and pandas (independent oracles)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

from windval.validation.agreement import agreement, binned_errors, linear_agreement, pooled


def test_line_matches_scipy_linregress_and_lstsq():
    rng = np.random.default_rng(3)
    x = rng.uniform(1, 12, 200)
    y = 0.97 * x + 0.2 + rng.normal(0, 0.3, x.size)
    x[5], y[9] = np.nan, np.nan  # pairs with a NaN are left out
    keep = np.isfinite(x) & np.isfinite(y)
    ref = scipy.stats.linregress(x[keep], y[keep])
    through = np.linalg.lstsq(x[keep, None], y[keep], rcond=None)[0][0]
    got = linear_agreement(x, y)
    assert got["n"] == 198
    assert got["slope"] == pytest.approx(ref.slope, rel=1e-12)
    assert got["offset"] == pytest.approx(ref.intercept, rel=1e-10)
    assert got["r2"] == pytest.approx(ref.rvalue**2, rel=1e-12)
    assert got["slope_origin"] == pytest.approx(through, rel=1e-12)


def test_line_by_hand():
    # x = 1, 2, 3; y = 2, 2, 5: slope 1.5, offset 0, SSE 1.5 of SST 6 -> R² 0.75;
    # through the origin 21/14 = 1.5
    got = linear_agreement([1, 2, 3], [2, 2, 5])
    assert (got["slope"], got["offset"], got["r2"]) == pytest.approx((1.5, 0.0, 0.75))
    assert got["slope_origin"] == pytest.approx(1.5)


def test_line_undefined_cases_are_nan():
    one = linear_agreement([2.0], [3.0])
    assert one["n"] == 1 and math.isnan(one["slope"]) and one["slope_origin"] == 1.5
    flat = linear_agreement([2.0, 2.0], [1.0, 3.0])
    assert math.isnan(flat["slope"]) and math.isnan(flat["r2"])
    none = linear_agreement([np.nan], [1.0])
    assert none["n"] == 0 and math.isnan(none["slope_origin"])


def test_speed_bins_match_pandas_cut():
    rng = np.random.default_rng(8)
    x = rng.uniform(0, 9, 500)
    y = x + rng.normal(0.1, 0.4, x.size)
    rows = binned_errors(x, x, y, width=1.0)
    frame = pd.DataFrame({"bin": pd.cut(x, np.arange(0, 10), right=False), "d": y - x})
    grouped = frame.groupby("bin", observed=True)["d"]
    expected_mbe = grouped.mean().to_numpy()
    expected_rmse = grouped.apply(lambda d: np.sqrt(np.mean(d**2))).to_numpy()
    assert [r["low"] for r in rows] == list(np.arange(0.0, 9.0))
    assert [r["n"] for r in rows] == list(grouped.size())
    np.testing.assert_allclose([r["speed_mbe"] for r in rows], expected_mbe, rtol=1e-12)
    np.testing.assert_allclose([r["speed_rmse"] for r in rows], expected_rmse, rtol=1e-12)


def test_direction_sectors_wrap_and_edges():
    # 359.9 and -5 (= 355) fall in [330, 360); 360 wraps to 0; 30 starts the second sector
    a = agreement(
        [4.0, 4.0, 4.0, 4.0, 4.0], [4.5, 3.5, 4.2, 4.0, 5.0], [359.9, -5.0, 360.0, 30.0, 29.99]
    )
    sectors = {(s["low"], s["high"]): s for s in a["direction_sectors"]}
    assert set(sectors) == {(0.0, 30.0), (30.0, 60.0), (330.0, 360.0)}
    assert sectors[(330.0, 360.0)]["n"] == 2
    assert sectors[(330.0, 360.0)]["speed_mbe"] == pytest.approx(0.0)
    assert sectors[(330.0, 360.0)]["speed_rmse"] == pytest.approx(0.5)
    assert sectors[(0.0, 30.0)]["n"] == 2  # 360 -> 0 and 29.99
    assert sectors[(0.0, 30.0)]["speed_mbe"] == pytest.approx((0.2 + 1.0) / 2)
    assert agreement([1.0], [1.0])["direction_sectors"] == []


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0, 30, allow_nan=False), st.floats(-5, 5, allow_nan=False)),
        min_size=1,
        max_size=40,
    )
)
def test_bins_partition_the_pairs(pairs):
    x = np.array([p[0] for p in pairs])
    y = x + np.array([p[1] for p in pairs])
    rows = binned_errors(x, x, y, width=1.0)
    assert sum(r["n"] for r in rows) == x.size
    for r in rows:
        inside = (x >= r["low"]) & (x < r["high"])
        assert inside.sum() == r["n"]
    # the pooled MBE is the n-weighted mean of the bins' MBE
    pooled = sum(r["n"] * r["speed_mbe"] for r in rows) / x.size
    assert pooled == pytest.approx(float(np.mean(y - x)), abs=1e-9)


def test_pooled_equals_the_statistics_of_all_blocks_together():
    rng = np.random.default_rng(11)
    flights = [rng.normal(0.2, 0.3, k) for k in (1, 2, 5, 3)]
    dirs = [rng.normal(-3, 4, k) for k in (1, 2, 5, 3)]
    rows = []
    for d, a in zip(flights, dirs, strict=True):
        rows.append(
            {
                "n": d.size,
                "speed_mbe": d.mean(),
                "speed_rmse": np.sqrt(np.mean(d**2)),
                "mean_abs_bias": np.mean(np.abs(d)),
                "n_direction": a.size,
                "direction_mbe": a.mean(),
                "direction_rmse": np.sqrt(np.mean(a**2)),
            }
        )
    rows.append({"n": 0, "speed_mbe": None, "speed_rmse": None})  # an empty comparison
    every, every_dir = np.concatenate(flights), np.concatenate(dirs)
    p = pooled(rows)
    assert p["rows"] == 5 and p["n"] == every.size
    assert p["speed_mbe"] == pytest.approx(every.mean())
    assert p["speed_rmse"] == pytest.approx(np.sqrt(np.mean(every**2)))
    assert p["mean_abs_bias"] == pytest.approx(np.mean(np.abs(every)))
    assert p["direction_rmse"] == pytest.approx(np.sqrt(np.mean(every_dir**2)))
    assert math.isnan(pooled([])["speed_rmse"])
