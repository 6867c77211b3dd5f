"""The campaign's hover figure: its shading named (issue 18: an unlabelled pink panel), the
references' own short-period series beside their block means."""

from __future__ import annotations

import numpy as np
import pandas as pd

from tests.validation.helpers import wind_dataset
from windval.campaign.figures import hover_figure


def test_hover_figure_names_its_shading_and_draws_the_blocks():
    t = pd.date_range("2018-06-05T22:05", periods=600, freq="1s", tz="UTC")
    est = wind_dataset(t.strftime("%Y-%m-%dT%H:%M:%SZ"), np.full(600, 2.0), np.zeros(600))
    blocks = wind_dataset(["2018-06-05T22:05:00Z"], [2.1], [0.0])
    blocks.attrs["averaging_period_s"] = 300.0
    span = (np.datetime64("2018-06-05T22:05"), np.datetime64("2018-06-05T22:15"))
    fig = hover_figure({"identified": est}, {"sonic": blocks}, span, title="hover")
    speed_axis = fig.get_axes()[0]
    labels = speed_axis.get_legend_handles_labels()[1]
    assert "the hover's planned measurement period" in labels
    assert "sonic (300-s means)" in labels and "UAS identified (10 s)" in labels
    (sonic,) = [ln for ln in speed_axis.get_lines() if ln.get_label() == "sonic (300-s means)"]
    assert sonic.get_ydata()[0] == 2.1  # the block's speed, at its centre
    assert sonic.get_xdata()[0] == np.datetime64("2018-06-05T22:07:30")


def test_hover_figure_draws_the_references_own_short_period_series():
    t = pd.date_range("2018-06-05T22:05", periods=600, freq="1s", tz="UTC")
    stamps = t.strftime("%Y-%m-%dT%H:%M:%SZ")
    est = wind_dataset(stamps, np.full(600, 2.0), np.zeros(600))
    east = np.tile(np.repeat([1.0, 3.0], 5), 60)  # 1 Hz: each 10-s mean is 2 m/s, from 270
    sonic = wind_dataset(stamps, east, np.zeros(600))
    ends = pd.date_range("2018-06-05T22:05", periods=3, freq="300s", tz="UTC")
    sodar = wind_dataset(ends.strftime("%Y-%m-%dT%H:%M:%SZ"), [2.5, 2.6, 2.7], [0.0, 0.0, 0.0])
    bounds = np.stack([sodar["time"].values - np.timedelta64(300, "s"), sodar["time"].values], 1)
    sodar["time_bounds"] = (("time", "nv"), bounds)
    sodar["time"].attrs["bounds"] = "time_bounds"
    span = (np.datetime64("2018-06-05T22:05"), np.datetime64("2018-06-05T22:15"))
    fig = hover_figure(
        {"identified": est}, {}, span, series={"sonic": sonic, "sr-sodar": sodar}, title="hover"
    )
    ax_s, ax_d = fig.get_axes()
    lines = {ln.get_label(): ln for ln in ax_s.get_lines()}
    assert np.allclose(lines["sonic (10 s)"].get_ydata(), 2.0)
    assert lines["sonic (10 s)"].get_xdata()[0] == np.datetime64("2018-06-05T22:05:05")
    sodar_line = lines["sr-sodar (300 s)"]
    assert np.allclose(sodar_line.get_ydata(), [2.5, 2.6, 2.7])
    assert sodar_line.get_xdata()[0] == np.datetime64("2018-06-05T22:02:30")  # mid-interval
    assert np.allclose(ax_d.get_lines()[1].get_ydata(), 270.0)  # the sonic's direction
    assert "the hover's planned measurement period" in ax_s.get_legend_handles_labels()[1]
