"""Figures draw the data they are given (matplotlib objects, no pyplot state)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

import windval
from windval.validation import compare
from windval.validation.figures import comparison_figure, snr_noise_figure


def test_figures_draw_the_data(samples):
    sodar = windval.open_dataset(samples / "remtech_sodar" / "niwe_20231207.dat", utc_offset=5.5)
    t = sodar["time"].values
    fig = snr_noise_figure(sodar, [(t[40], t[50])])
    axes = fig.get_axes()
    assert len(axes) == 2  # beam_snr and beam_noise, per beam
    line = axes[0].get_lines()[0]
    assert np.array_equal(line.get_ydata(), sodar["beam_snr"].sel(beam=1).values, equal_nan=True)
    result = compare(sodar, sodar, "600s", height=30.0)
    fig = comparison_figure(result)
    assert len(fig.get_axes()) == 4
    speed = fig.get_axes()[0].get_lines()[0].get_ydata()
    assert np.array_equal(speed, result.blocks["wind_speed_reference"].values, equal_nan=True)
    assert (
        "matplotlib.pyplot" not in sys.modules or not sys.modules["matplotlib.pyplot"].get_fignums()
    )


def test_figures_do_not_use_pyplot():
    code = (
        "import sys, windval.validation.figures, windval.validation.interference; "
        "print('matplotlib.pyplot' in sys.modules)"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "False"


def test_profile_figure_draws_the_profile_and_windows():
    import pandas as pd

    from tests.validation.helpers import wind_dataset
    from windval.validation.averages import profile_average
    from windval.validation.figures import profile_figure
    from windval.validation.windows import comparison_windows, stationarity_test, window_means

    t = pd.date_range("2018-06-05 22:35", periods=120, freq="1s")
    uas = wind_dataset(t, np.full(120, 3.5), np.zeros(120))
    uas = uas.assign_coords(height=("time", np.linspace(25.0, 74.0, 120)))
    profile = profile_average(uas)
    ts = pd.date_range("2018-06-05 22:00", "2018-06-05 23:20", freq="300s")
    sodar = wind_dataset(ts, np.full((ts.size, 2), 3.0), np.zeros((ts.size, 2)), height=[30, 70])
    windows = comparison_windows(sodar, ("2018-06-05 22:35", "2018-06-05 22:37"))
    fig = profile_figure(profile, window_means(windows), verdict=stationarity_test(windows))
    speed_axis = fig.get_axes()[0]
    uas_line = speed_axis.get_lines()[0]
    assert np.array_equal(uas_line.get_ydata(), profile["height"].values)
    assert np.array_equal(uas_line.get_xdata(), profile["wind_speed"].values, equal_nan=True)
    assert speed_axis.get_lines()[1].get_xdata().tolist() == [3.0, 3.0]  # SoDAR before
    assert "valid" in fig._suptitle.get_text()


def test_scatter_figure_draws_the_blocks_and_the_lines(samples):
    import scipy.stats

    from windval.validation.figures import scatter_figure

    sodar = windval.open_dataset(samples / "remtech_sodar" / "niwe_20231207.dat", utc_offset=5.5)
    a = compare(sodar, sodar.sel(height=[40.0]).assign_coords(height=[30.0]), "600s", height=30.0)
    fig = scatter_figure(a)
    ax, bx = fig.get_axes()
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    x = a.blocks["wind_speed_reference"].values
    y = a.blocks["wind_speed_candidate"].values
    ok = np.isfinite(x) & np.isfinite(y)
    dots = lines["600-s blocks"]
    assert np.array_equal(dots.get_xdata(), x[ok]) and np.array_equal(dots.get_ydata(), y[ok])
    fit = scipy.stats.linregress(x[ok], y[ok])
    (label,) = [k for k in lines if k.startswith("y = ")]
    assert f"{fit.slope:.3f}" in label and f"R² {fit.rvalue**2:.3f}" in label
    xs, ys = lines["1:1"].get_data()
    assert np.array_equal(xs, ys)
    assert bx.get_xlabel().endswith("(count beside each)")


def test_profile_figure_draws_every_model_with_its_standard_error_bars():
    import pandas as pd

    from tests.validation.helpers import wind_dataset
    from windval.validation.figures import profile_figure
    from windval.validation.windows import comparison_windows, window_means

    heights = np.array([20.0, 30.0, 40.0])
    profiles = {}
    for model, speed in (("identified", 3.0), ("published", 4.0)):
        p = wind_dataset(["2018-06-05T22:35Z"] * 3, np.full(3, speed), np.zeros(3))
        p = p.isel(time=0, drop=True).expand_dims(height=heights).transpose("height")
        p["wind_speed_standard_error"] = ("height", np.array([0.1, 0.2, 0.3]))
        p["wind_from_direction_standard_error"] = ("height", np.array([2.0, 3.0, 4.0]))
        p["height_bounds"] = (("height", "nv"), np.stack([heights - 5, heights + 5], 1))
        profiles[model] = p
    ts = pd.date_range("2018-06-05 22:00", "2018-06-05 23:20", freq="300s")
    sodar = wind_dataset(ts, np.full((ts.size, 2), 3.0), np.zeros((ts.size, 2)), height=[20, 40])
    means = window_means(comparison_windows(sodar, ("2018-06-05 22:35", "2018-06-05 22:37")))
    fig = profile_figure(profiles, means, reference="sr-sodar")
    ax_s, ax_d = fig.get_axes()
    labels = ax_s.get_legend_handles_labels()[1]
    assert {"UAS identified 10-m bins ± 1 SE", "UAS published 10-m bins ± 1 SE"} <= set(labels)
    assert "sr-sodar before the flight" in labels and "sr-sodar after the flight" in labels
    bars = [c for c in ax_s.containers]
    assert len(bars) == 2
    for bar, speed in zip(bars, (3.0, 4.0), strict=True):
        x, y = bar.lines[0].get_data()
        assert np.allclose(x, speed) and np.array_equal(y, heights)
        # each bar spans the value ± its standard error (east wind: 270 deg)
        seg = bar.lines[2][0].get_segments()
        assert np.allclose([s[1, 0] - s[0, 0] for s in seg], [0.2, 0.4, 0.6])
    seg = ax_d.containers[0].lines[2][0].get_segments()
    assert np.allclose([s[:, 0] for s in seg], [[268, 272], [267, 273], [266, 274]])


def test_time_height_figure_colours_the_speed_and_points_the_arrows_downwind():
    import matplotlib.dates as mdates
    import pandas as pd
    import pytest

    from tests.validation.helpers import wind_dataset
    from windval.validation.figures import time_height_figure

    ts = pd.date_range("2018-06-05 22:00", periods=6, freq="300s")
    east = np.array([[3.0, 0.0]] * 6)  # 30 m: from the west; 40 m: from the north
    north = np.array([[0.0, -4.0]] * 6)
    sodar = wind_dataset(ts, east, north, height=[30.0, 40.0])
    flight = (np.datetime64("2018-06-05T22:10"), np.datetime64("2018-06-05T22:15"))
    fig = time_height_figure(sodar, [flight], title="sr-sodar")
    strip, ax, bar = fig.get_axes()
    mesh = ax.collections[0]
    assert np.allclose(np.asarray(mesh.get_array()).reshape(2, 6), [[3.0] * 6, [4.0] * 6])
    (quiver,) = [c for c in ax.collections if type(c).__name__ == "Quiver"]
    assert np.allclose(quiver.U.reshape(6, 2), [[1.0, 0.0]] * 6)  # blowing east ...
    assert np.allclose(quiver.V.reshape(6, 2), [[0.0, -1.0]] * 6)  # ... and south
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["direction (arrows point downwind)", "UAS flight (take-off to landing)"]
    (band,) = strip.patches  # the flight, above the view
    assert band.get_x() == pytest.approx(mdates.date2num(flight[0]))
    assert band.get_width() == pytest.approx(5 / 1440)
    assert bar.get_ylabel() == "wind speed [m/s]"  # the colour bar


def test_speed_bin_figure_draws_each_series_bins():
    from windval.validation.figures import speed_bin_figure

    bins = {  # worked by hand: blocks 1.2, 1.6 m/s (+0.1, +0.3) and 2.5 m/s (-0.2)
        "UAS identified − sonic": [
            {"low": 1.0, "high": 2.0, "n": 2, "speed_mbe": 0.2, "speed_rmse": 0.5**0.5 / 10**0.5},
            {"low": 2.0, "high": 3.0, "n": 1, "speed_mbe": -0.2, "speed_rmse": 0.2},
        ],
        "UAS published − sonic": [],
    }
    fig = speed_bin_figure(bins, reference="sonic")
    ax, cx = fig.get_axes()
    (bar,) = ax.containers
    x, y = bar.lines[0].get_data()
    assert np.allclose(y, [0.2, -0.2]) and np.allclose(x, [1.3, 2.3])  # shifted for 2 series
    assert [p.get_height() for p in cx.patches] == [2, 1]
    assert cx.get_xlabel() == "sonic speed bin [m/s]"
    assert ax.get_legend_handles_labels()[1] == ["UAS identified − sonic"]
