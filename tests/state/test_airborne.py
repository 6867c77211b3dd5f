"""A log that begins in the air: airborne from the log's evidence, not from its first sample.

The flight (hand-made truth, ArduCopter DataFlash through windval's own writer): on the
ground 0-20 s (armed at 10 s), take-off (not landed) at 20.3 s, climb at 2 m/s to 20 m
(20-30 s), hover to 250 s, descend at 2 m/s to the ground (250-260 s), land complete at
261 s, disarmed at 270 s. The height has no home reference (no POS): the navigation
filter's PD only. The cut log starts at 100 s, in the air, as when a DataFlash log or a
ground station starts after take-off. Above 0.5 m is in the air: the climb passes 0.5 m at
20.25 s, the descent at 259.75 s.
"""

from __future__ import annotations

import numpy as np
import pytest

import windval
from windval.simulate.flight_log import (
    boot_time_us,
    gps_week_ms,
    local_to_geodetic,
    write_messages,
)
from windval.state.segments import airborne_mask

START = np.datetime64("2018-06-05T18:00:00", "ns")
STEP_S = 0.1


def _height(t: np.ndarray) -> np.ndarray:
    return np.interp(t, [0, 20, 30, 250, 260, 300], [0, 0, 20, 20, 0, 0])


def _log(path, cut_s: float = 0.0, *, landed_flag: bool = True, events: bool = True):
    t_all = np.arange(0.0, 300.0, STEP_S)
    t = t_all[t_all >= cut_s]
    boot = boot_time_us(t, 60.0, 0.0)
    h = _height(t)
    flying = (t >= 20) & (t < 260)
    throttle = np.where(flying, 0.5, np.where((t >= 10) & (t < 270), 0.1, 0.0))
    utc = START + np.round(t * 1e9).astype("timedelta64[ns]")
    g = np.arange(0, t.size, 2)
    week, ms = gps_week_ms(utc[g])
    lat, lon = local_to_geodetic(np.zeros(t.size), np.zeros(t.size), (37.2, -80.58, 616.0))
    zero = np.zeros(t.size)
    messages = {
        "ATT": {
            "TimeUS": boot,
            "DesRoll": zero,
            "Roll": zero,
            "DesPitch": zero,
            "Pitch": zero,
            "DesYaw": zero,
            "Yaw": zero,
        },
        "RATE": {"TimeUS": boot, "R": zero, "P": zero, "Y": zero},
        "XKF1": {
            "TimeUS": boot,
            "Roll": zero,
            "Pitch": zero,
            "Yaw": zero,
            "VN": zero,
            "VE": zero,
            "VD": -np.gradient(h, t),
            "PN": zero,
            "PE": zero,
            "PD": -h,
        },
        "CTUN": {"TimeUS": boot, "ThO": throttle, "ThH": 0.5},
        "GPS": {
            "TimeUS": boot[g],
            "Status": 3,
            "GMS": ms,
            "GWk": week,
            "NSats": 14,
            "HDop": 0.7,
            "Lat": lat[g],
            "Lng": lon[g],
            "Alt": 616.0 + h[g],
            "Spd": 0.0,
            "GCrs": 0.0,
            "VZ": 0.0,
            "U": 1,
        },
    }
    ev = [(10.0, 10), (20.3, 28), (261.0, 18), (270.0, 11)]
    if not landed_flag:
        ev = [e for e in ev if e[1] not in (18, 28)]
    ev_us = [(int(boot_time_us(np.array([s]), 60.0, 0.0)[0]), i) for s, i in ev if s >= cut_s]
    return write_messages(
        path,
        messages,
        firmware="ArduCopter V3.6.4 (test)",
        board="fmuv3",
        params={},
        first_us=int(boot[0]),
        events=ev_us if events else [],
        table="copter36",
    )


def _span(path) -> tuple[float, float, object]:
    ds = windval.open_dataset(path)
    air = airborne_mask(ds)
    s = (ds["time"].values - START) / np.timedelta64(1, "s")
    return float(s[air].min()), float(s[air].max()), ds


@pytest.mark.parametrize("landed_flag", [True, False])
def test_a_log_that_begins_in_the_air_is_airborne_until_it_lands(tmp_path, landed_flag):
    first, last, ds = _span(_log(tmp_path / "late.bin", 100.0, landed_flag=landed_flag))
    assert first == pytest.approx(100.0, abs=1e-6)  # the log's first sample, in the air
    assert last == pytest.approx(259.7, abs=0.051)  # the last grid sample above 0.5 m
    hover = ds["height"].sel(time=START + np.timedelta64(150, "s"), method="nearest")
    assert float(hover) == pytest.approx(20.0, abs=0.01)
    said = ds.attrs["windval_airborne_evidence"]
    assert "relative to the log's end: the log starts in the air" in said
    why = "landed flag" if landed_flag else "throttle output 0.50"
    assert why in said
    assert any(n.startswith("airborne: ") for n in ds.attrs["windval_notes"].split(" | "))


def test_the_whole_log_from_the_ground_gives_the_same_span(tmp_path):
    first, last, ds = _span(_log(tmp_path / "whole.bin"))
    assert first == pytest.approx(20.3, abs=0.051) and last == pytest.approx(259.7, abs=0.051)
    assert (
        "relative to the log's start: the log starts on the ground"
        in (ds.attrs["windval_airborne_evidence"])
    )


def test_a_log_in_the_air_without_arming_events_goes_by_throttle(tmp_path):
    first, last, _ = _span(_log(tmp_path / "late.bin", 100.0, events=False))
    assert first == pytest.approx(100.0, abs=1e-6)
    assert last == pytest.approx(259.7, abs=0.051)
