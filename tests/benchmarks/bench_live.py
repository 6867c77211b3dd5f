"""Benchmark: live wind on a replayed real tlog (in-process, no sockets).

Run on demand (not part of the test suite)::

    python tests/benchmarks/bench_live.py [--minutes 5] [--start 300] [--update 1] [--no-loss]
        [--log FILE.tlog|FILE.bin] [--aircraft NAME_OR_FILE] [--rate HZ] [--seeds 3]

A stretch of a log (default: the real 2018-09-25 ArduCopter tlog in ``../shared/samples``,
whose ATTITUDE arrives at 1.1-3.1 Hz; a DataFlash ``.bin``, such as a twin flight of
``windval simulate``, is converted to MAVLink frames at its own rates) is decoded with
pymavlink and fed to :class:`windval.live.LiveSession` message by message; the same
stretch, written as a tlog, is estimated by the batch path (``open_dataset`` +
``estimate_wind``, no smoother). Printed:

* per grid sample: the processing time of the live path (windowed state + filter) and of
  the filter step alone (:class:`windval.live.StepFilter`), ms (target <= 5 ms);
* live against batch, sample by sample: the share of samples within 0.05 m/s and 1 deg
  (direction where the speed exceeds 0.5 m/s), NaN against a value counted as a miss;
* 10 % of the frames dropped at random (``--seeds`` seeds, 3 by default): the largest
  difference of the 60-s mean speeds from the lossless live run (target 0.1 m/s), three
  ways: each run's own estimated samples, the samples both estimate, and the 60-s means of
  :func:`windval.uas.uncertainty.average_uncertainty` (flagged samples left out, what a
  user averages); with more than three seeds, the median and largest of the seeds' own.

``--rate HZ`` first thins the log's telemetry streams (:data:`windval.live.streams.STREAMS`
at the requested rate, and ``SERVO_OUTPUT_RAW``) to at most ``HZ`` each, as a vehicle
streaming at that rate sends them (a real 10-Hz log made a 4-, 3- or 2-Hz link): how the
loss target depends on the telemetry rate.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.live.conftest import TLOG, write_tlog  # noqa: E402
from tests.live.test_session import _messages  # noqa: E402
from windval.live import LiveSession, Perturb  # noqa: E402
from windval.live.replay import log_frames  # noqa: E402
from windval.uas.uncertainty import average_uncertainty  # noqa: E402

SAMPLES = ROOT.parent / "shared" / "samples"


UPDATE_S = [1.0]
AIRCRAFT = ["3dr-solo-2018"]


def thinned(frames: list[tuple[float, bytes]], hz: float) -> list[tuple[float, bytes]]:
    """The frames with each telemetry stream thinned to at most ``hz`` (the first frame of
    each message kept, then the first at least ``0.9 / hz`` s after the last kept)."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    from windval.live.streams import STREAMS

    names = [n for n, fixed in STREAMS.items() if fixed is None] + ["SERVO_OUTPUT_RAW"]
    ids = {getattr(mav, f"MAVLINK_MSG_ID_{n}") for n in names}
    last: dict[int, float] = {}
    out = []
    for t, frame in frames:
        # the message id: bytes 7-9 of a MAVLink 2 frame, byte 5 of a MAVLink 1 frame
        msgid = int.from_bytes(frame[7:10], "little") if frame[0] == 0xFD else frame[5]
        if msgid in ids:
            if t - last.get(msgid, -np.inf) < 0.9 / hz:
                continue
            last[msgid] = t
        out.append((t, frame))
    return out


def _run(frames) -> tuple[LiveSession, float]:
    s = LiveSession(AIRCRAFT[0], update_s=UPDATE_S[0])
    msgs = _messages(frames)
    t0 = time.perf_counter()
    for m, t in msgs:
        s.feed(m, t)
    s.finish()
    return s, time.perf_counter() - t0


def main() -> None:
    import windval
    from windval.uas.wind import estimate_wind

    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--start", type=float, default=300.0)
    ap.add_argument("--update", type=float, default=1.0, help="state update interval [s]")
    ap.add_argument("--no-loss", action="store_true", help="skip the 10 %% loss runs")
    ap.add_argument("--log", default=str(SAMPLES / TLOG), help="a .tlog or DataFlash .bin")
    ap.add_argument("--aircraft", default="3dr-solo-2018")
    ap.add_argument("--rate", type=float, default=None, help="thin the streams to HZ")
    ap.add_argument("--seeds", type=int, default=3, help="loss runs (seeds 0..N-1)")
    args = ap.parse_args()
    if args.rate is not None and not args.rate > 0:
        ap.error("--rate must be positive")
    UPDATE_S[0] = args.update
    AIRCRAFT[0] = args.aircraft
    frames = log_frames(args.log)
    t0 = frames[0][0]
    part = [f for f in frames if args.start <= f[0] - t0 < args.start + 60 * args.minutes]
    if args.rate is not None:
        part = thinned(part, args.rate)
        print(f"streams thinned to at most {args.rate:g} Hz")
    with tempfile.TemporaryDirectory() as tmp:
        path = write_tlog(Path(tmp) / "part.tlog", part)
        ref = estimate_wind(windval.open_dataset(path), aircraft=args.aircraft, smooth=False)
    live, wall = _run(part)
    est = live.estimator
    n = est.n_filtered
    # the filter step alone, on the same samples
    z, u = est.z.view()[:n], est.u.view()[:n]
    from windval.live.filter import StepFilter

    f = StepFilter(est.systems, est.x.view()[0], np.eye(12) * 1e-2)
    t1 = time.perf_counter()
    for k in range(n):
        f.step(z[k], u[k], est._models[k])
    step_ms = 1e3 * (time.perf_counter() - t1) / n
    ds = live.dataset()
    r = ref.sel(time=ds.time)
    a, b = ds.wind_speed.values, r.wind_speed.values
    both = np.isnan(a) & np.isnan(b)
    d = np.where(both, 0.0, np.abs(a - b))
    dd = np.abs((ds.wind_from_direction.values - r.wind_from_direction.values + 180) % 360 - 180)
    strong = np.isfinite(dd) & (b > 0.5)
    print(f"{n} grid samples ({args.minutes:g} min from {args.start:g} s)")
    print(f"live path: {1e3 * wall / n:.2f} ms per sample (state windows, filter, outputs)")
    print(f"  of which state + filter updates: {live.summary.state_update_ms:.2f} ms per sample")
    print(f"filter step alone: {step_ms:.3f} ms per sample")
    print(
        f"live vs batch: {100 * np.mean(d <= 0.05):.1f} % of samples within 0.05 m/s "
        f"(max {np.nanmax(d):.3f}); direction within 1 deg on "
        f"{100 * np.mean(dd[strong] <= 1.0):.1f} % of samples above 0.5 m/s"
    )
    worst_own, worst_common, worst_user = 0.0, 0.0, 0.0
    if args.no_loss:
        return
    own_by_seed = []
    for seed in range(args.seeds):
        lossy = _run(Perturb(drop=0.1, seed=seed).apply(part))[0].dataset()
        t = np.intersect1d(lossy.time.values, ds.time.values)
        b = ds.wind_speed.sel(time=t).values
        a = lossy.wind_speed.sel(time=t).values
        both = np.isfinite(a) & np.isfinite(b)
        seed_own = 0.0
        for i in range(a.size // 600):
            sl = slice(i * 600, (i + 1) * 600)
            own = abs(np.nanmean(a[sl]) - np.nanmean(b[sl]))
            common = abs(np.mean(a[sl][both[sl]]) - np.mean(b[sl][both[sl]]))
            worst_own, worst_common = max(worst_own, own), max(worst_common, common)
            seed_own = max(seed_own, own)
        own_by_seed.append(seed_own)
        # on the common times, so that both runs' windows start at the same sample
        user = average_uncertainty(ds.sel(time=t), 60.0).wind_speed.values
        lossy_user = average_uncertainty(lossy.sel(time=t), 60.0).wind_speed.values
        d_user = np.abs(user - lossy_user)
        n_user = int(np.isfinite(d_user).sum())
        if n_user:
            worst_user = max(worst_user, float(np.nanmax(d_user)))
        print(
            f"  seed {seed}: {np.mean(np.isfinite(a)):.3f} of the samples estimated "
            f"(lossless {np.mean(np.isfinite(b)):.3f}); {n_user} 60-s means with unflagged "
            f"samples in both; largest own 60-s difference {seed_own:.3f} m/s"
        )
    print(
        f"10 % loss: largest 60-s mean difference {worst_own:.3f} m/s (each run's own "
        f"estimated samples), {worst_common:.3f} m/s (the samples both estimate), "
        f"{worst_user:.3f} m/s (average_uncertainty's means, flags honoured); "
        f"{args.seeds} seeds"
    )
    if args.seeds > 3:
        own = np.array(own_by_seed)
        print(
            f"  over the seeds, each's largest own 60-s difference: median {np.median(own):.3f}, "
            f"largest {own.max():.3f} m/s, {np.mean(own <= 0.1):.0%} of the seeds within 0.1"
        )


if __name__ == "__main__":
    main()
