"""The campaign's hover figure says what its shading is (issue 18: an unlabelled pink panel)."""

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
    assert "sonic" in labels and "UAS identified (10 s)" in labels
    (sonic,) = [ln for ln in speed_axis.get_lines() if ln.get_label() == "sonic"]
    assert sonic.get_ydata()[0] == 2.1  # the block's speed, at its centre
    assert sonic.get_xdata()[0] == np.datetime64("2018-06-05T22:07:30")
