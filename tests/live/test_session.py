"""Live sessions on a replayed real tlog: the batch estimate, link faults, snapshots."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from pymavlink import mavutil

import windval
from tests.live.conftest import write_tlog
from windval.live import LiveSession, Perturb
from windval.uas.wind import estimate_wind

AIRCRAFT = "3dr-solo-2018"


def _messages(frames):
    """Decode frames with pymavlink's own parser (the oracle of the wire format)."""
    mavutil.set_dialect("ardupilotmega")
    mav = mavutil.mavlink.MAVLink(None)
    mav.robust_parsing = True
    out = []
    for t, frame in frames:
        for msg in mav.parse_buffer(frame) or []:
            out.append((msg, t))
    return out


def _run(frames, **options) -> LiveSession:
    s = LiveSession(AIRCRAFT, **options)
    for msg, t in _messages(frames):
        s.feed(msg, t)
    s.finish()
    return s


@pytest.fixture(scope="module")
def batch(excerpt):
    return estimate_wind(windval.open_dataset(excerpt), aircraft=AIRCRAFT, smooth=False)


@pytest.fixture(scope="module")
def lossless(excerpt_frames) -> LiveSession:
    return _run(excerpt_frames)


def _diffs(live, ref):
    r = ref.sel(time=live.time)
    both_nan = np.isnan(live.wind_speed.values) & np.isnan(r.wind_speed.values)
    ds = np.abs(live.wind_speed.values - r.wind_speed.values)
    dd = np.abs((live.wind_from_direction.values - r.wind_from_direction.values + 180) % 360 - 180)
    ds[both_nan] = dd[both_nan] = 0.0
    return ds, dd, r


def test_replayed_tlog_gives_the_batch_estimate(lossless, batch) -> None:
    live = lossless.dataset()
    assert live.sizes["time"] >= batch.sizes["time"] - 2
    ds, dd, r = _diffs(live, batch)
    # sample by sample: the filter equals the batch one on equal samples (test_estimator),
    # and the windowed state equals the whole log's: the gap rule is causal (3 x the median
    # interval of the past 10 s, state.build.long_gaps), and a 20-s window holds those 10 s
    # before every sample it gives the filter
    assert np.array_equal(np.isnan(live.wind_speed.values), np.isnan(r.wind_speed.values))
    assert np.all(ds <= 0.05)  # every sample (the target)
    strong = np.isfinite(dd) & (r.wind_speed.values > 0.5)
    assert np.all(dd[strong] <= 1.0)
    assert abs(np.nanmean(live.wind_speed.values) - np.nanmean(r.wind_speed.values)) < 0.01
    assert set(batch.data_vars) <= set(live.data_vars)


def test_duplicates_and_late_frames_are_dropped_and_counted(excerpt_frames, lossless) -> None:
    perturbed = Perturb(duplicate=0.05, seed=1).apply(excerpt_frames)
    added = len(perturbed) - len(excerpt_frames)
    s = _run(perturbed)
    assert s.log.stats.duplicates == lossless.log.stats.duplicates + added
    np.testing.assert_allclose(
        s.dataset().wind_speed.values, lossless.dataset().wind_speed.values, atol=1e-12
    )
    swapped = _run(Perturb(swap=0.05, seed=2).apply(excerpt_frames))
    assert swapped.log.stats.late > 0
    d = np.abs(swapped.dataset().wind_speed.values - lossless.dataset().wind_speed.values)
    assert np.nanmax(d) < 0.1


def test_lost_packets_keep_the_minute_mean(excerpt_frames, lossless) -> None:
    s = _run(Perturb(drop=0.10, seed=3).apply(excerpt_frames))
    assert s.log.stats.lost > 0.05 * len(excerpt_frames)
    a, b = s.dataset(), lossless.dataset()
    mean = float(np.nanmean(a.wind_speed.values))
    assert abs(mean - float(np.nanmean(b.wind_speed.values))) < 0.1


def test_a_stream_that_stops_and_restarts(excerpt_frames) -> None:
    s = _run(Perturb(pause=(20.0, 10.0)).apply(excerpt_frames))
    ds = s.dataset()
    gap = ds.qc_wind_speed.values & 16  # velocity_gap
    assert s.summary.gap_samples >= 80  # ten seconds without attitude
    assert gap.astype(bool).sum() >= 80
    assert np.isfinite(ds.wind_speed.values[-100:]).all()  # the filter resumed


def test_a_vehicle_reboot(excerpt_frames) -> None:
    """The second half re-encoded (pymavlink) with the boot clock 100 s back."""
    mavutil.set_dialect("ardupilotmega")
    out = []
    t_mid = excerpt_frames[len(excerpt_frames) // 2][0]
    enc = {}
    for msg, t in _messages(excerpt_frames):
        if t >= t_mid:
            if hasattr(msg, "time_boot_ms"):
                msg.time_boot_ms = max(0, msg.time_boot_ms - 100_000)
            key = (msg.get_srcSystem(), msg.get_srcComponent())
            mav = enc.setdefault(key, mavutil.mavlink.MAVLink(None, *key))
            mav.seq = msg.get_seq()
            out.append((t, bytes(msg.pack(mav))))
        else:
            out.append((t, bytes(msg.get_msgbuf())))
    s = _run(out)
    assert s.log.stats.reboots == 1
    ds = s.dataset()
    assert np.isfinite(ds.wind_speed.values[-50:]).all()
    t = ds.time.values
    assert (np.diff(t) > np.timedelta64(0)).all()  # UTC goes on: SYSTEM_TIME ties the new boot


def test_snapshots_are_valid_files(excerpt_frames, tmp_path) -> None:
    out = tmp_path / "live.nc"
    s = LiveSession(AIRCRAFT, output=out, snapshot_s=10.0)
    sizes = []
    for msg, t in _messages(excerpt_frames):
        s.feed(msg, t)
        if out.exists() and s.summary.snapshots > len(sizes):
            sizes.append(windval.open_dataset(out).sizes["time"])
    s.finish()
    assert len(sizes) >= 3 and sizes == sorted(sizes)
    final = windval.open_dataset(out)
    assert final.sizes["time"] == s.estimator.n_filtered
    assert final.attrs["featureType"] == "trajectory"


def test_write_tlog_round_trip(excerpt_frames, tmp_path) -> None:
    from windval.live.replay import tlog_frames

    p = write_tlog(tmp_path / "a.tlog", excerpt_frames[:50])
    back = tlog_frames(p)
    assert [f for _, f in back] == [f for _, f in excerpt_frames[:50]]


def test_a_dataflash_log_replayed_as_mavlink(samples) -> None:
    """A .bin converted to MAVLink (pymavlink's encoder) gives the batch estimate of the .bin."""
    from windval.live.replay import dataflash_frames

    path = samples / "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"
    live = _run(dataflash_frames(path)).dataset()
    ref = estimate_wind(windval.open_dataset(path), aircraft=AIRCRAFT, smooth=False)
    common = np.intersect1d(live.time.values, ref.time.values)
    assert common.size > 0.9 * ref.sizes["time"]
    a = live.sel(time=common).wind_speed.values
    b = ref.sel(time=common).wind_speed.values
    d = np.abs(a - b)
    assert np.nanmedian(d) < 0.01
    assert abs(np.nanmean(a) - np.nanmean(b)) < 0.02


def test_a_converted_dataflash_log_numbers_its_frames(samples) -> None:
    """Consecutive sequence numbers (pymavlink decodes them), so no heartbeat is a duplicate."""
    from windval.live.replay import dataflash_frames

    path = samples / "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"
    frames = dataflash_frames(path)[:600]
    seqs = [m.get_seq() for m, _ in _messages(frames)]
    assert len(seqs) == 600
    assert all((b - a) % 256 == 1 for a, b in itertools.pairwise(seqs))
    s = _run(frames)
    assert s.summary.stats.duplicates == 0 and s.summary.stats.lost == 0


def test_a_slow_attitude_stream_is_said_once(excerpt_frames) -> None:
    """The real tlog's ATTITUDE arrives at 1-3 Hz: one note, and the rate by hand from
    pymavlink's decoding (one over the median interval of the distinct vehicle times in the
    last 10 s)."""
    notes: list[str] = []
    s = LiveSession(AIRCRAFT, note=notes.append)
    for msg, t in _messages(excerpt_frames):
        s.feed(msg, t)
    assert len(notes) == 1 and notes[0].startswith("ATTITUDE arrives at")
    boot = sorted(
        {m.time_boot_ms for m, _ in _messages(excerpt_frames) if m.get_type() == "ATTITUDE"}
    )
    last = [b for b in boot if b >= boot[-1] - 10_000]
    by_hand = 1e3 / float(np.median(np.diff(last)))
    assert 0.5 < by_hand < 3.0
    assert abs(s.summary.attitude_rate_hz - by_hand) < 0.05


def test_lost_frames_are_the_vehicles_sequence_jumps(excerpt_frames) -> None:
    """A tlog records the ground station's own frames too (system 255): their sequence
    jumps are not losses of the vehicle's link. A third of the ground station's frames are
    taken out; the losses, by hand from pymavlink's decoding and the documented duplicate
    rule, are the vehicle's alone."""
    decoded = _messages(excerpt_frames)
    assert len(decoded) == len(excerpt_frames)  # one message per frame
    gcs = [i for i, (m, _) in enumerate(decoded) if m.get_srcSystem() == 255]
    cut = set(gcs[::3])
    assert len(cut) > 10
    frames = [f for i, f in enumerate(excerpt_frames) if i not in cut]
    last: dict[tuple[int, int], int] = {}
    jumps: dict[tuple[int, int], int] = {}
    recent: dict[tuple[int, int], list[bytes]] = {}
    for msg, _ in _messages(frames):
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        # the documented duplicate rule first: a frame equal to one of the sender's last 256
        # is dropped (a constant message 256 frames on, its sequence number wrapped, too)
        seen = recent.setdefault(src, [])
        frame = bytes(msg.get_msgbuf())
        if frame in seen:
            continue
        seen[:] = [*seen[-255:], frame]
        seq = msg.get_seq()
        if src in last:
            jump = (seq - last[src] - 1) % 256
            if jump < 128:
                jumps[src] = jumps.get(src, 0) + jump
                last[src] = seq
        else:
            last[src] = seq
    assert sum(v for k, v in jumps.items() if k[0] == 255) >= len(cut) - 2  # not the ends
    s = _run(frames)
    assert s.summary.stats.lost == jumps.get((1, 1), 0)


def test_a_gap_on_the_ground_stays_on_the_ground(samples, tmp_path) -> None:
    """Before take-off the real tlog has gaps in its streams (from 22:40:31 for 3 s): the live
    estimate holds the disarmed state across them, as the batch state does, so a sample on
    the ground is never left unflagged (it was: 134 of the whole log's samples)."""
    from tests.live.conftest import TLOG
    from windval.live.replay import tlog_frames
    from windval.uas.result import QC_FLAGS

    frames = tlog_frames(samples / TLOG)
    t0 = frames[0][0]
    part = [f for f in frames if 180.0 <= f[0] - t0 < 270.0]
    ref = estimate_wind(
        windval.open_dataset(write_tlog(tmp_path / "ground.tlog", part)), aircraft=AIRCRAFT
    )
    live = _run(part).dataset()
    r = ref.sel(time=live.time)
    bit = QC_FLAGS["not_airborne"]
    ground = (r.qc_wind_speed.values & bit) != 0
    assert ground.mean() > 0.5  # the stretch is mostly on the ground
    live_ground = (live.qc_wind_speed.values & bit) != 0
    settled = live.time.values >= live.time.values[0] + np.timedelta64(20, "s")
    np.testing.assert_array_equal(live_ground[settled], ground[settled])


def test_the_live_file_says_what_estimate_says_of_the_aircraft_and_the_filter(
    excerpt_frames, batch
) -> None:
    """The published Solo's plausibility warning and the filter's wind time constants, as
    ``windval estimate`` writes them (the batch estimate of the same stretch)."""
    live = _run(excerpt_frames).dataset()
    for name in ("aircraft_warning", "wind_time_constant_s"):
        assert live.attrs[name] == batch.attrs[name], name
    assert live.attrs["wind_random_walk_psd"] == pytest.approx(batch.attrs["wind_random_walk_psd"])
