"""Before/after windows and the stationarity test, worked by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tests.validation.helpers import wind_dataset
from windval.validation.averages import profile_average
from windval.validation.windows import (
    comparison_windows,
    profile_comparison,
    stationarity_test,
)

FLIGHT = ("2018-06-05 22:35", "2018-06-05 22:45")


def _sodar(east_after=3.0, north_after=0.0):
    """5-min records 22:00-23:20 at 30 and 70 m (no bounds: stamp meaning unknown)."""
    t = pd.date_range("2018-06-05 22:00", "2018-06-05 23:20", freq="300s")
    east = np.where(t < pd.Timestamp("2018-06-05 22:40"), 3.0, east_after)
    north = np.where(t < pd.Timestamp("2018-06-05 22:40"), 0.0, north_after)
    return wind_dataset(
        t, np.stack([east, east], 1), np.stack([north, north], 1), height=[30.0, 70.0]
    )


def test_windows_exclude_every_reading_of_the_stamp():
    w = comparison_windows(_sodar(), FLIGHT)
    # before [22:20, 22:35]: [t - 5 min, t + 5 min] inside -> 22:25, 22:30;
    # after [22:45, 23:00]: 22:50, 22:55
    assert np.array_equal(
        w["time"].values,
        np.array(
            ["2018-06-05T22:25", "2018-06-05T22:30", "2018-06-05T22:50", "2018-06-05T22:55"],
            "M8[ns]",
        ),
    )
    assert w["window"].values.tolist() == ["before", "before", "after", "after"]
    other = comparison_windows(
        _sodar(), FLIGHT, flights=[FLIGHT, ("2018-06-05 22:52", "2018-06-05 22:58")]
    )
    assert other["window"].values.tolist() == ["before", "before"]


def test_steady_wind_is_valid():
    verdict = stationarity_test(comparison_windows(_sodar(), FLIGHT))
    assert verdict.valid and verdict.reasons == []
    assert verdict.changes["wind_speed_change"].values == pytest.approx([0.0, 0.0])


def test_changes_make_it_inconclusive_with_reasons():
    # after the flight the wind is 4.5 m/s from 270 + 23.96 deg (speed +1.5, direction +24)
    speed, turn = 4.5, np.radians(23.96)
    east, north = 3.0 * 1.5 * np.cos(turn), -3.0 * 1.5 * np.sin(turn)
    verdict = stationarity_test(comparison_windows(_sodar(east, north), FLIGHT))
    assert verdict.label == "inconclusive"
    assert verdict.changes["wind_speed_change"].values == pytest.approx([speed - 3.0] * 2)
    assert verdict.changes["wind_from_direction_change"].values == pytest.approx([23.96] * 2)
    assert any("speed changed by +1.5 m/s at 30 m" in r for r in verdict.reasons)
    assert any("direction changed by +24 deg at 70 m" in r for r in verdict.reasons)


def test_no_data_after_the_flight():
    sodar = _sodar().sel(time=slice(None, "2018-06-05T22:40"))
    verdict = stationarity_test(comparison_windows(sodar, FLIGHT))
    assert verdict.label == "inconclusive"
    assert verdict.reasons[0] == "no SoDAR record in the window after the flight"


def test_profile_comparison_against_window_means():
    t = pd.date_range("2018-06-05 22:35", periods=120, freq="1s")
    uas = wind_dataset(t, np.full(120, 3.5), np.zeros(120))
    uas["height"] = ("time", np.linspace(25.0, 74.0, 120))
    profile = profile_average(uas, 10.0)
    diff, verdict = profile_comparison(profile, _sodar(), FLIGHT)
    assert verdict.valid
    at = diff.sel(height=[30.0, 70.0])
    assert at["wind_speed_difference"].values == pytest.approx([0.5, 0.5])
    assert np.isnan(diff["wind_speed_sodar"].sel(height=50.0))
    assert diff.attrs["stationarity"] == "valid"


def test_windows_and_profiles_work_on_dask():
    t = pd.date_range("2018-06-05 22:35", periods=120, freq="1s")
    uas = wind_dataset(t, np.full(120, 3.5), np.zeros(120))
    uas = uas.assign_coords(height=("time", np.linspace(25.0, 74.0, 120)))
    eager, verdict = profile_comparison(profile_average(uas), _sodar(), FLIGHT)
    lazy, lazy_verdict = profile_comparison(
        profile_average(uas.chunk({"time": 50})), _sodar().chunk({"time": 4}), FLIGHT
    )
    assert lazy_verdict.label == verdict.label
    assert np.array_equal(
        eager["wind_speed_difference"].values,
        lazy["wind_speed_difference"].values,
        equal_nan=True,
    )


def test_windows_and_means_made_once_give_the_same_comparison(monkeypatch):
    """The campaign's profile job hands profile_comparison its windows and their means (the
    figure draws them): the same result as profile_comparison making them, averaged once."""
    import importlib

    module = importlib.import_module("windval.validation.windows")
    t = pd.date_range("2018-06-05 22:35", periods=120, freq="1s")
    uas = wind_dataset(t, np.full(120, 3.5), np.zeros(120))
    uas["height"] = ("time", np.linspace(25.0, 74.0, 120))
    profile = profile_average(uas, 10.0)
    # after the flight 4.5 m/s, 24 deg turned: inconclusive, with reasons
    sodar = _sodar(3.0 * 1.5 * np.cos(np.radians(23.96)), -3.0 * 1.5 * np.sin(np.radians(23.96)))
    diff, verdict = profile_comparison(profile, sodar, FLIGHT)
    windows = comparison_windows(sodar, FLIGHT)
    means = module.window_means(windows)
    calls = []
    average = module.vector_mean
    monkeypatch.setattr(module, "vector_mean", lambda *a, **k: calls.append(1) or average(*a, **k))
    again, again_verdict = profile_comparison(profile, sodar, FLIGHT, windows=windows, means=means)
    assert calls == []  # nothing averaged again
    assert again.identical(diff)
    assert again_verdict.reasons == verdict.reasons and again_verdict.label == "inconclusive"
    assert again_verdict.changes.identical(verdict.changes)
    # another record count: the stationarity test averages the windows itself
    other = profile_comparison(profile, sodar, FLIGHT, windows=windows, means=means, min_records=3)
    # (two records in each window: too few for 3)
    assert len(calls) == 3
    assert other[1].reasons == ["no height has 3 valid records in both windows"]
