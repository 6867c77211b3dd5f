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


def test_live_estimator_equals_drbwindpro_on_the_same_samples(arrays) -> None:
    a = arrays
    batch = drbwindpro(
        "3dr-solo-2018", a["time"], a["roll"], a["pitch"], a["yaw"], a["p"], a["q"], a["r"],
        a["vn"], a["ve"], a["vd"], d_roll=a.get("d_roll"), d_pitch=a.get("d_pitch"),
        throttle=a.get("throttle"), d_yaw=a.get("d_yaw"), smooth=False,
    )  # fmt: skip
    est = LiveEstimator("3dr-solo-2018", 0.1)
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
