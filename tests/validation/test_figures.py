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
