"""Commanded attitude from MAVLink telemetry logs (NAV_CONTROLLER_OUTPUT, ATTITUDE_TARGET)."""

from __future__ import annotations

import numpy as np
import pytest

import windval
from windval import contract
from windval.io.logs.tlog import tlog_streams
from windval.uas.wind import estimate_wind

AUTO = "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-25.tlog"


def _pymavlink_nav(path):
    """NAV_CONTROLLER_OUTPUT values in file order, read by pymavlink itself (the oracle)."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    out = []
    while True:
        msg = log.recv_match(type="NAV_CONTROLLER_OUTPUT")
        if msg is None:
            break
        out.append((msg.nav_roll, msg.nav_pitch))
    return np.array(out)


def test_nav_controller_output_becomes_the_commanded_attitude(samples):
    path = samples / AUTO
    streams = tlog_streams(path)
    att = streams.stream("attitude")
    assert {"des_roll", "des_pitch"} <= set(att.columns)
    assert any("NAV_CONTROLLER_OUTPUT" in n for n in streams.report.notes)
    ref = _pymavlink_nav(path)
    cmd = att["des_roll"].to_numpy()
    ok = np.isfinite(cmd)
    assert ok.mean() > 0.9
    # interpolated onto the ATTITUDE times: inside the range of the logged values
    assert np.nanmin(cmd) >= ref[:, 0].min() - 1e-6 and np.nanmax(cmd) <= ref[:, 0].max() + 1e-6
    # the attitude follows its command
    roll = att["roll"].to_numpy()
    assert np.corrcoef(cmd[ok], roll[ok])[0, 1] > 0.95


def test_the_estimator_flags_only_samples_without_a_command(samples):
    ds = windval.open_dataset(samples / AUTO)
    assert "commanded_roll" in ds
    w = estimate_wind(ds)
    unknown = contract.qc_mask(w, "eastward_wind", ["input_unknown"]).values.astype(bool)
    assert unknown.mean() < 0.1
    np.testing.assert_array_equal(unknown, ~np.isfinite(ds.commanded_roll.values))


def test_attitude_target_quaternion_is_preferred(samples, monkeypatch):
    """A log with ATTITUDE_TARGET uses its quaternion (roll 10 deg, pitch -5 deg here)."""
    import windval.io.logs.mavlink as mavlink
    import windval.io.logs.tlog as tlog

    real = tlog._read_messages

    def with_target(path, report):
        msgs = real(path, report)
        att = msgs["ATTITUDE"]
        n = len(att)
        r, p = np.radians(10.0) / 2, np.radians(-5.0) / 2
        w = np.cos(r) * np.cos(p)
        x = np.sin(r) * np.cos(p)
        y = np.cos(r) * np.sin(p)
        z = -np.sin(r) * np.sin(p)
        fields = {
            "time_boot_ms": att.fields["time_boot_ms"],
            "q_0": np.full(n, w),
            "q_1": np.full(n, x),
            "q_2": np.full(n, y),
            "q_3": np.full(n, z),
            "type_mask": np.zeros(n),
        }
        msgs["ATTITUDE_TARGET"] = mavlink.Messages(att.order, att.gcs_s, att.sys, att.comp, fields)
        return msgs

    monkeypatch.setattr(tlog, "_read_messages", with_target)
    att = tlog_streams(samples / AUTO).stream("attitude")
    np.testing.assert_allclose(att["des_roll"].dropna(), 10.0, atol=1e-9)
    np.testing.assert_allclose(att["des_pitch"].dropna(), -5.0, atol=1e-9)


@pytest.mark.parametrize(
    "name",
    ["copter-3.5.7_pixhawk_auto_2018-09-17.tlog", "quadplane-3.10dev_sitl_vtol_2018-08-08.tlog"],
)
def test_other_tlogs_carry_commands(samples, name):
    att = tlog_streams(samples / "uas/mavlink_tlog" / name).stream("attitude")
    ok = np.isfinite(att["des_roll"].to_numpy())
    assert ok.mean() > 0.7
