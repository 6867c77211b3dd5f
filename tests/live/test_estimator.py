"""The causal estimator on the same grid samples as the batch estimator gives its wind."""

from __future__ import annotations

import numpy as np
import pytest

import windval
from windval.live.estimator import SAMPLE_FIELDS, LiveEstimator
from windval.uas.drbwindpro import drbwindpro
from windval.uas.wind import state_arrays

TLOG = "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-25.tlog"


@pytest.fixture(scope="module")
def arrays(samples) -> dict[str, np.ndarray]:
    ds = windval.open_dataset(samples / TLOG)
    return state_arrays(ds.isel(time=slice(2000, 5000)))  # 5 minutes of the flight


def _trimmed() -> object:
    """The published Solo with a level error of 0.4 deg pitch and -0.3 deg roll."""
    from windval.config.aircraft import load_aircraft
    from windval.uas.calibration.gains import with_attitude_trim

    solo = load_aircraft("3dr-solo-2018")
    return with_attitude_trim(solo, np.radians(0.4), np.radians(-0.3), 0.001, 0.001, "test")


def _turned() -> object:
    """The trimmed Solo whose flight's compass reads 3 deg clockwise of the true heading."""
    from windval.uas.heading import with_heading_offset

    return with_heading_offset(_trimmed(), np.radians(3.0), np.radians(0.5), "test")


def _leading() -> object:
    """The Solo with command dead times of -0.077 s (roll), -0.15 s (pitch) and +0.13 s
    (plunge): identification of the twin found the attitude leading the logged command by
    about 0.077 s; a negative dead time makes the batch engine read the next samples."""
    from windval.config.aircraft import load_aircraft

    ac = load_aircraft("3dr-solo-2018")
    for name, value in (("tau_roll", -0.077), ("tau_pitch", -0.15), ("tau_plunge", 0.13)):
        ac = ac.with_parameter(None, name, value)
    return ac


@pytest.mark.parametrize("trim", ["none", "attitude", "heading", "lead"])
def test_live_estimator_equals_drbwindpro_on_the_same_samples(arrays, trim) -> None:
    """Also with an attitude trim (both remove it from the attitude and the commands), a
    heading offset (both take it off the yaw) and negative dead times (the live filter
    waits for the next inputs)."""
    a = arrays
    aircraft = {
        "none": "3dr-solo-2018",
        "attitude": _trimmed(),
        "heading": _turned(),
        "lead": _leading(),
    }[trim]
    batch = drbwindpro(
        aircraft, a["time"], a["roll"], a["pitch"], a["yaw"], a["p"], a["q"], a["r"],
        a["vn"], a["ve"], a["vd"], d_roll=a.get("d_roll"), d_pitch=a.get("d_pitch"),
        throttle=a.get("throttle"), d_yaw=a.get("d_yaw"), smooth=False,
    )  # fmt: skip
    est = LiveEstimator(aircraft, 0.1)
    keys = [k for k in SAMPLE_FIELDS if k in a]
    for i in range(a["time"].size):
        est.push({k: a[k][i] for k in keys})
    est.flush()
    live = est.result()
    assert live is not None and live.time.size == a["time"].size
    np.testing.assert_array_equal(live.ascent_rate_model, batch.ascent_rate_model)
    # the horizontal channels do not see the throttle trim (the only causal difference)
    np.testing.assert_allclose(live.northward_wind, batch.northward_wind, atol=1e-9)
    np.testing.assert_allclose(live.eastward_wind, batch.eastward_wind, atol=1e-9)
    np.testing.assert_allclose(live.wind_speed, batch.wind_speed, atol=1e-9)
    np.testing.assert_array_equal(live.qc, batch.qc)
    np.testing.assert_allclose(
        live.wind_speed_standard_error, batch.wind_speed_standard_error, rtol=1e-9
    )


def test_a_step_interrupted_between_its_appends_gives_a_whole_result(arrays) -> None:
    """Ctrl-C between a filter step's appends and its count: the result is the counted part."""
    a = arrays
    est = LiveEstimator("3dr-solo-2018", 0.1)
    keys = [k for k in SAMPLE_FIELDS if k in a]
    for i in range(600):
        est.push({k: a[k][i] for k in keys})
    n = est.n_filtered
    assert n > 0
    est.x.append(est.x.view()[-1])  # a step's first append landed, its count did not
    live = est.result()
    assert live is not None and live.time.size == n
    assert live.states.shape[0] == n and live.wind_speed_standard_error.shape == (n,)
