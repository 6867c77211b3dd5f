"""Replay onto loopback UDP, live on the other end, WIND_COV back: pymavlink both ways.

Sockets bind and send on 127.0.0.1 only, a few seconds at most, always closed.
"""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest
from pymavlink import mavutil

import windval
from windval.cli import main
from windval.live import Perturb, replay, run_live


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_replay_onto_udp_with_loss_and_wind_cov_forwarded(excerpt, tmp_path) -> None:
    port, back = _free_port(), _free_port()
    listener = mavutil.mavlink_connection(f"udpin:127.0.0.1:{back}")
    got = []

    def listen() -> None:
        end = time.monotonic() + 12.0
        while time.monotonic() < end:
            m = listener.recv_match(type="WIND_COV", blocking=True, timeout=0.2)
            if m is not None:
                got.append(m)
            elif got and done.is_set():
                break

    done = threading.Event()
    th = threading.Thread(target=listen, daemon=True)
    th.start()

    def send() -> None:
        time.sleep(0.5)  # the receiver binds first
        replay(excerpt, f"udpout:127.0.0.1:{port}", speed=40.0, perturb=Perturb(drop=0.1))

    tx = threading.Thread(target=send, daemon=True)
    tx.start()
    out = tmp_path / "live.nc"
    try:
        summary = run_live(
            f"udpin:127.0.0.1:{port}",
            "3dr-solo-2018",
            output=out,
            duration=10.0,
            forward=f"udpout:127.0.0.1:{back}",
            echo=None,
            idle_timeout=1.0,
        )
    finally:
        tx.join(timeout=5)
        done.set()
        th.join(timeout=5)
        listener.close()
    assert summary.stats.lost > 0 and summary.samples > 400
    ds = windval.open_dataset(out)
    assert ds.sizes["time"] == summary.samples or ds.sizes["time"] > 400
    assert got, "no WIND_COV received"
    last = got[-1]
    # WIND_COV carries the air's velocity (towards), as the file's northward/eastward wind
    t = np.datetime64(int(last.time_usec), "us").astype("datetime64[ns]")
    row = ds.sel(time=t)
    # (both NaN alike where the sample's heading was lost: a heavily loaded machine drops
    # more packets, and the last sample can be such a one)
    np.testing.assert_allclose(last.wind_x, float(row.northward_wind), atol=1e-4)
    np.testing.assert_allclose(last.wind_y, float(row.eastward_wind), atol=1e-4)
    assert any(np.isfinite(m.wind_x) for m in got)


def test_cli_replay_refuses_a_missing_log(tmp_path, capsys) -> None:
    code = main(["replay", str(tmp_path / "none.tlog"), "--to", "udpout:127.0.0.1:9"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such file" in err[0]


def test_cli_live_refuses_a_log_as_connection(excerpt, capsys) -> None:
    code = main(["live", str(excerpt), "--duration", "1"])
    assert code == 2
    assert "not a MAVLink connection" in capsys.readouterr().err


def test_cli_live_on_loopback_writes_the_file(excerpt, tmp_path, capsys) -> None:
    port = _free_port()
    tx = threading.Thread(
        target=lambda: (time.sleep(0.5), replay(excerpt, f"udpout:127.0.0.1:{port}", speed=40)),
        daemon=True,
    )
    tx.start()
    out = tmp_path / "cli.nc"
    code = main(
        ["live", f"udpin:127.0.0.1:{port}", "-o", str(out), "--duration", "8",
         "--idle-timeout", "1", "--every", "10"]
    )  # fmt: skip
    tx.join(timeout=5)
    assert code == 0
    text = capsys.readouterr().out
    assert "speed" in text and "m/s" in text and "wrote" in text
    assert windval.open_dataset(out).sizes["time"] > 400


def test_ctrl_c_exits_130_with_a_valid_file(excerpt, tmp_path) -> None:
    import signal
    import subprocess
    import sys

    port = _free_port()
    out = tmp_path / "int.nc"
    errlog = tmp_path / "stderr.txt"
    with errlog.open("w") as err_file:
        proc = subprocess.Popen(
            [sys.executable, "-c", "import sys; from windval.cli import main; sys.exit(main())",
             "live", f"udpin:127.0.0.1:{port}", "-o", str(out), "--snapshot", "2",
             "--duration", "600"],
            stdout=subprocess.PIPE, stderr=err_file, text=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )  # fmt: skip
    tx = None
    try:
        # one replay, sent once the receiver says it listens (a replay restarted from the
        # start would be a reboot of the vehicle); imports take long on a loaded machine
        deadline = time.monotonic() + 120.0
        while proc.poll() is None and time.monotonic() < deadline:
            if tx is None and "listening on" in errlog.read_text():
                tx = threading.Thread(
                    target=replay,
                    args=(excerpt, f"udpout:127.0.0.1:{port}"),
                    kwargs={"speed": 10.0},
                    daemon=True,
                )
                tx.start()
            if out.exists() and not tx.is_alive():  # the whole replay fed, a snapshot made
                break
            time.sleep(0.2)
        assert proc.poll() is None, errlog.read_text()
        assert out.exists(), f"no snapshot within 120 s: {errlog.read_text()}"
        time.sleep(0.5)  # the last datagrams read
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=20)
        tx.join(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    err = errlog.read_text()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    # the replay fed whole (a minute of log; a loaded machine loses datagrams at 10x)
    assert windval.open_dataset(out).sizes["time"] > 100


def test_a_ctrl_c_during_a_snapshot_waits_for_the_write():
    import os
    import signal

    import pytest

    from windval.live.session import deferred_interrupt

    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in `windval live`
    done = []
    try:
        with pytest.raises(KeyboardInterrupt), deferred_interrupt():
            os.kill(os.getpid(), signal.SIGINT)  # delivered now, to this (the main) thread
            time.sleep(0.05)
            done.append("the write finished")
        assert done == ["the write finished"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, before)


def test_live_asks_the_vehicle_for_its_rates_and_again_after_a_reboot() -> None:
    """--request-rate: REQUEST_DATA_STREAM, then SET_MESSAGE_INTERVAL, decoded by pymavlink
    on the vehicle's side of a loopback link; the values by hand (ATTITUDE is message 30, 2.5 Hz
    an interval of 400 000 us, its group EXTRA1 (10) at 3 Hz, whole hertz rounded up;
    SYSTEM_TIME, message 2, at 1 Hz)."""
    port = _free_port()
    notes: list[str] = []
    got: list = []

    def vehicle() -> None:
        time.sleep(0.5)  # the receiver binds first
        v = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=1, source_component=1
        )
        try:
            boot_ms = 20_000
            for i in range(40):
                if i == 20:
                    boot_ms = 1_000  # a reboot: the boot clock back by 20 s
                v.mav.heartbeat_send(2, 3, 0, 0, 4)  # a quadrotor, ArduPilot
                v.mav.attitude_send(boot_ms, 0.01, 0.02, 0.3, 0, 0, 0)
                v.mav.global_position_int_send(boot_ms, 0, 0, 10_000, 10_000, 0, 0, 0, 0)
                v.mav.system_time_send(1_537_900_000_000_000 + 100_000 * i, boot_ms)
                boot_ms += 100
                while (m := v.recv_match(blocking=False)) is not None:
                    got.append(m)
                time.sleep(0.05)
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                m = v.recv_match(blocking=True, timeout=0.1)
                if m is not None:
                    got.append(m)
        finally:
            v.close()

    tx = threading.Thread(target=vehicle, daemon=True)
    tx.start()
    try:
        summary = run_live(
            f"udpin:127.0.0.1:{port}",
            "3dr-solo-2018",
            duration=5.0,
            echo=None,
            note=notes.append,
            idle_timeout=1.5,
            request_rate=2.5,
        )
    finally:
        tx.join(timeout=10)
    assert summary.stats.reboots == 1
    intervals = [m for m in got if m.get_type() == "COMMAND_LONG" and m.command == 511]
    streams = [m for m in got if m.get_type() == "REQUEST_DATA_STREAM"]
    assert len(intervals) == 14 and len(streams) == 6  # twice: first heartbeat, reboot
    by_id = {int(m.param1): m.param2 for m in intervals}
    assert by_id[30] == 400_000 and by_id[33] == 400_000 and by_id[2] == 1_000_000
    assert all(m.target_system == 1 and m.target_component == 1 for m in intervals)
    extra1 = [m for m in streams if m.req_stream_id == 10]
    assert [m.req_message_rate for m in extra1] == [3, 3] and extra1[0].start_stop == 1
    # the groups before the intervals, which then set the exact rates
    kinds = [m.get_type() for m in got if m.get_type() in ("COMMAND_LONG", "REQUEST_DATA_STREAM")]
    assert kinds == (["REQUEST_DATA_STREAM"] * 3 + ["COMMAND_LONG"] * 7) * 2
    asked = [n for n in notes if n.startswith("asked system 1")]
    assert len(asked) == 2 and "again (reboot)" in asked[1] and "at 2.5 Hz" in asked[0]


def test_cli_live_refuses_a_file_as_connection(tmp_path, capsys) -> None:
    text = tmp_path / "notes.txt"
    text.write_text("not a link\n")
    assert main(["live", str(text), "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a file, not a MAVLink connection" in err[0]


def test_cli_replay_refuses_another_binary_format(tmp_path, capsys) -> None:
    import xarray as xr

    nc = tmp_path / "wind.nc"
    xr.Dataset({"u": ("t", np.arange(5000.0))}).to_netcdf(nc)
    assert main(["replay", str(nc), "--to", "udpout:127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ("not a telemetry log" in err[0] or "no MAVLink frame" in err[0])


def test_a_damaged_tlog_is_replayed_and_what_was_left_out_said(
    excerpt_frames, tmp_path, capsys
) -> None:
    """A bit flip in one frame and a last frame cut short: every other frame is sent, and
    both are counted (by hand: one bad checksum, one record cut by the end of the file)."""
    from tests.live.conftest import write_tlog
    from windval.io.report import ReadReport
    from windval.live.replay import tlog_frames

    frames = excerpt_frames[:200]
    data = bytearray(write_tlog(tmp_path / "a.tlog", frames).read_bytes())
    # the 11th frame: its record starts after ten records of 8 + len(frame) bytes
    at = sum(8 + len(f) for _, f in frames[:10]) + 8
    payload = at + (10 if frames[10][1][0] == 0xFD else 6)
    data[payload] ^= 0xFF  # one payload byte flipped: its checksum fails
    cut = len(frames[-1][1]) // 2
    damaged = tmp_path / "damaged.tlog"
    damaged.write_bytes(bytes(data[:-cut]))
    report = ReadReport(path=str(damaged), format="tlog")
    got = tlog_frames(damaged, report)
    assert [f for _, f in got] == [f for _, f in frames[:10] + frames[11:-1]]
    assert report.dropped == {
        "MAVLink frame with a bad checksum (skipped)": 1,
        "damaged tlog framing (frames lost up to the next record)": 1,
    }
    assert main(["replay", str(damaged), "--to", "udpout:127.0.0.1:9", "--speed", "1000"]) == 0
    captured = capsys.readouterr()
    notes = [line for line in captured.err.splitlines() if line.startswith("note:")]
    assert "damage in" in notes[0] and "bad checksum" in notes[0] and "framing" in notes[0]
    assert f"sent {len(got)} MAVLink frames" in captured.out


def test_a_damaged_reception_time_is_replaced_and_said(excerpt_frames, tmp_path) -> None:
    """A flipped byte in a record's 8-byte time: pymavlink decodes the frame with a time
    centuries off, which would pace a replay for ever; it gets its predecessor's time."""
    from tests.live.conftest import write_tlog
    from windval.io.report import ReadReport
    from windval.live.replay import tlog_frames

    frames = excerpt_frames[:50]
    data = bytearray(write_tlog(tmp_path / "a.tlog", frames).read_bytes())
    at = sum(8 + len(f) for _, f in frames[:20])
    data[at + 1] ^= 0xFF  # the second-highest byte of the 21st record's time
    damaged = tmp_path / "time.tlog"
    damaged.write_bytes(bytes(data))
    report = ReadReport(path=str(damaged), format="tlog")
    got = tlog_frames(damaged, report)
    assert [f for _, f in got] == [f for _, f in frames]  # every frame kept
    times = [t for t, _ in got]
    assert times[20] == pytest.approx(frames[19][0], abs=1e-6)
    assert times[:20] + times[21:] == pytest.approx([t for t, _ in frames[:20] + frames[21:]])
    assert any("1 frame(s) with a damaged reception time" in n for n in report.notes)
    # without a report nothing is said, and the frames are the same
    assert tlog_frames(damaged) == got
