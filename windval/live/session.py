"""Live wind: MAVLink messages in, a causal DRBWindPro estimate out.

:class:`LiveSession` is the machinery, independent of where messages come from (a socket,
a serial port, a telemetry log read in-process): :meth:`LiveSession.feed` takes decoded
pymavlink messages; every ``update_s`` seconds of vehicle time the last ``window_s``
seconds of messages are turned into the UAS state by the telemetry-log reader and
:func:`windval.state.build_state` (the grid is on absolute UTC multiples of the interval,
so successive windows give the same grid), and the grid samples older than ``latency_s``
(complete on both sides for the interpolation) go to the :class:`LiveEstimator`. Every
``snapshot_s`` seconds the estimate so far is written, atomically, as the CF NetCDF that
``windval estimate`` writes. :func:`run_live` connects it to a pymavlink connection.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import queue
import signal
import threading
import time as _time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from windval import contract
from windval.config.aircraft import Aircraft, load_aircraft
from windval.errors import ConfigError, DataError
from windval.io import to_netcdf
from windval.io.atomic import check_output
from windval.live.estimator import SAMPLE_FIELDS, LiveEstimator
from windval.live.link import LinkStats, MessageLog
from windval.live.state import window_state
from windval.live.streams import RateWatch, StreamRequest
from windval.state.segments import airborne_mask
from windval.uas.result import QC_FLAGS
from windval.uas.wind import (
    add_estimate_flags,
    aircraft_warning,
    estimate_variables,
    plausibility_note,
    result_attrs,
)

__all__ = ["LiveSession", "LiveSummary", "deferred_interrupt", "run_live", "wind_cov_message"]

#: State variables kept per sample besides the estimator's inputs.
_EXTRA = ("height", "latitude", "longitude", "armed")


@dataclasses.dataclass
class LiveSummary:
    """What a live run did.

    Attributes
    ----------
    samples : int
        Grid samples estimated.
    gap_samples : int
        Grid samples without attitude (stream stopped, lost packets): prediction only.
    snapshots : int
        Times the output file was written.
    interrupted : bool
        Ended by Ctrl-C.
    stats : LinkStats
        What the link delivered.
    output : str or None
    state_update_ms : float
        Mean processing time per grid sample (state building and filter) [ms].
    attitude_rate_hz : float or None
        The attitude's rate over the last 10 s of vehicle time (:class:`RateWatch`).
    """

    samples: int = 0
    gap_samples: int = 0
    snapshots: int = 0
    interrupted: bool = False
    stats: LinkStats = dataclasses.field(default_factory=LinkStats)
    output: str | None = None
    state_update_ms: float = float("nan")
    attitude_rate_hz: float | None = None


def _flag_names(bits: int) -> str:
    names = [name for name, bit in QC_FLAGS.items() if bits & bit]
    return ",".join(names) if names else "-"


def wind_cov_message(mav: Any, time_usec: int, row: dict[str, float]) -> Any:
    """A MAVLink WIND_COV message of one estimate (pymavlink's encoder).

    ``wind_x``/``wind_y`` are the north and east components of the air's velocity (the
    direction it moves *towards*, MAVLink's and CF's convention); ``wind_z`` is NaN (the
    vertical wind is not published); ``horiz_accuracy`` is the speed's standard error,
    ``var_horiz`` the sum of the component variances; altitude and the vertical terms NaN.
    """
    se_n = row.get("northward_wind_standard_error", math.nan)
    se_e = row.get("eastward_wind_standard_error", math.nan)
    return mav.wind_cov_encode(
        int(time_usec),
        float(row["northward_wind"]),
        float(row["eastward_wind"]),
        math.nan,
        float(se_n**2 + se_e**2),
        math.nan,
        math.nan,
        float(row.get("wind_speed_standard_error", math.nan)),
        math.nan,
    )


class LiveSession:
    """Estimate the wind from a stream of MAVLink messages.

    Parameters
    ----------
    aircraft : Aircraft or str
        Aircraft descriptor (object, name or file).
    name : str
        Name of the link (recorded in the output).
    output : path-like, optional
        NetCDF file written every ``snapshot_s`` and at the end.
    rate_hz : float
        Grid rate (that of ``windval estimate``: 10 Hz).
    window_s, update_s, latency_s, snapshot_s, print_s : float
        State window, update interval, delay before a grid sample is used, snapshot and
        console intervals [s of vehicle time].
    echo : callable, optional
        Where the console lines go (None: silent).
    note : callable, optional
        Where status lines go (a slow attitude stream, :class:`RateWatch`).
    forward : callable, optional
        Called with ``(time_usec, row)`` after each update (the WIND_COV sender).
    wind_time_constant : float, optional
    requested_rate : float, optional
        The rate ``run_live`` asked the vehicle for (the slow-stream note then says the
        request was not honoured).
    """

    def __init__(
        self,
        aircraft: Aircraft | str,
        *,
        name: str = "mavlink",
        output: str | Path | None = None,
        rate_hz: float = 10.0,
        window_s: float = 20.0,
        update_s: float = 1.0,
        latency_s: float = 3.0,
        snapshot_s: float = 10.0,
        print_s: float = 5.0,
        echo: Callable[[str], None] | None = None,
        note: Callable[[str], None] | None = None,
        forward: Callable[[int, dict[str, float]], None] | None = None,
        wind_time_constant: float | None = None,
        requested_rate: float | None = None,
    ) -> None:
        self.aircraft = aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)
        self.log = MessageLog(name)
        self.name = name
        self.output = None if output is None else Path(output)
        self.rate_hz = float(rate_hz)
        self.step_us = int(round(1e6 / rate_hz))
        self.window_us = window_s * 1e6
        self.update_us = update_s * 1e6
        self.latency = int(math.ceil(latency_s * rate_hz))
        self.snapshot_us = snapshot_s * 1e6
        self.print_us = print_s * 1e6
        self.echo = echo
        self.note = note
        self.forward = forward
        self._rates = RateWatch(requested_hz=requested_rate)
        self.estimator = LiveEstimator(
            self.aircraft, 1.0 / rate_hz, wind_time_constant=wind_time_constant
        )
        self.grid: list[int] = []  # grid index (UTC µs // step) of each pushed sample
        self.extra: dict[str, list[float]] = {k: [] for k in _EXTRA}
        self.summary = LiveSummary(stats=self.log.stats, output=str(output) if output else None)
        self._next_update: float | None = None
        self._next_snapshot: float | None = None
        self._next_print: float | None = None
        self._epoch = 0
        self._attrs: dict[str, object] = {}
        self._last_result: xr.Dataset | None = None
        self._busy_s = 0.0

    # -- feeding --------------------------------------------------------------------------

    def feed(self, msg: Any, received_s: float | None = None) -> None:
        """Take one decoded message; update, print and snapshot when their time has come."""
        if not self.log.add(msg, received_s):
            return
        now = self.log.newest_boot_us
        if now is None:
            return
        slow = self._rates.observe(msg.get_type(), now, int(msg.get_srcSystem()))
        self.summary.attitude_rate_hz = self._rates.rate_hz
        if slow is not None and self.note is not None:
            self.note(slow)
        if self.log.epoch != self._epoch:  # a reboot: the schedule restarts on the new clock
            self._epoch = self.log.epoch
            self._next_update = self._next_snapshot = self._next_print = None
        if self._next_update is None:
            self._next_update = now + self.update_us
            self._next_snapshot = now + self.snapshot_us
            self._next_print = now + self.print_us
            return
        if now >= self._next_update:
            self._next_update = now + self.update_us
            self.update()
        if self.output is not None and now >= self._next_snapshot:
            self._next_snapshot = now + self.snapshot_us
            self.snapshot()
        if now >= self._next_print:
            self._next_print = now + self.print_us
            self.report_line()

    def update(self, *, final: bool = False) -> int:
        """Build the state of the recent window and push the new grid samples.

        Returns
        -------
        int
            Grid samples pushed.
        """
        newest = self.log.newest_boot_us
        if newest is None:
            return 0
        t0 = _time.perf_counter()
        try:
            ws = window_state(self.log.window(newest - self.window_us), self.name, self.rate_hz)
        except DataError:
            return 0  # not enough yet (no UTC tie, less than two grid intervals ...)
        g = ws.grid // self.step_us
        last = self.grid[-1] if self.grid else None
        upto = g[-1] if final else g[-1] - self.latency
        new = (g <= upto) if last is None else (g > last) & (g <= upto)
        if not new.any():
            return 0
        pushed = 0
        first = int(g[new][0])
        if last is not None and first > last + 1:  # nothing arrived for these samples
            for k in range(last + 1, first):
                self._push(k, {}, {})
                pushed += 1
        keys = [k for k in SAMPLE_FIELDS if k in ws.arrays]
        for i in np.flatnonzero(new):
            sample = {k: float(ws.arrays[k][i]) for k in keys}
            extra = {k: float(v[i]) for k, v in ws.extra.items()}
            self._push(int(g[i]), sample, extra)
            pushed += 1
        self._attrs = dict(ws.time_attrs)
        self.log.forget_before(newest - 2 * self.window_us)
        self._busy_s += _time.perf_counter() - t0
        if self.forward is not None:
            self._forward()
        return pushed

    def _push(self, g: int, sample: dict[str, float], extra: dict[str, float]) -> None:
        if not math.isfinite(sample.get("roll", math.nan)):
            self.summary.gap_samples += 1  # no attitude: nothing arrived for this sample
        self.grid.append(g)
        for k in _EXTRA:
            self.extra[k].append(extra.get(k, math.nan))
        self.estimator.push(sample)
        self.summary.samples = len(self.grid)

    # -- output ---------------------------------------------------------------------------

    def dataset(self) -> xr.Dataset | None:
        """The estimate so far as the CF dataset of ``windval estimate`` (None before the
        filter has started)."""
        result = self.estimator.result()
        if result is None:
            return None
        n = result.time.size
        times = (
            (np.asarray(self.grid[:n], dtype=np.int64) * self.step_us)
            .astype("datetime64[us]")
            .astype("datetime64[ns]")
        )
        state = xr.Dataset(
            {k: ("time", np.asarray(v[:n], float)) for k, v in self.extra.items()},
            coords={"time": times},
        )
        state = state.drop_vars([k for k in _EXTRA if not np.isfinite(state[k].values).any()])
        if "armed" in state:
            # the armed state holds until a heartbeat says otherwise (the batch state's
            # rule): a window without a heartbeat event, or a gap, does not make it unknown
            known = pd.Series(state["armed"].values).where(lambda a: a >= 0)
            state["armed"] = ("time", known.ffill().fillna(-1.0).to_numpy())
        on_ground = ~airborne_mask(state, unknown_height=True)
        result.qc = result.qc.astype(np.uint16) | np.where(on_ground, QC_FLAGS["not_airborne"], 0)
        out = xr.Dataset(coords={"time": contract.time_coord(times)})
        out = out.assign(estimate_variables(result, ""))
        add_estimate_flags(out, result, "")
        for name in ("latitude", "longitude", "height"):
            if name in state:
                out = out.assign_coords({name: ("time", state[name].values,
                                                contract.cf_attrs(name))})  # fmt: skip
        stats = self.log.stats
        out.attrs = contract.global_attrs(
            title="UAS wind estimate (drbwindpro, live)",
            source=f"MAVLink link {self.name}",
            raw_files=[self.name],
            history=f"windval live {self.name} (aircraft={self.aircraft.name!r})",
            featureType="trajectory",
            aircraft=self.aircraft.name,
            method=result.method,
        )
        input_note = result.info.get("input_note") if result.info else None
        notes = [f"{result.method}: {input_note}"] if input_note else []
        out.attrs.update(result_attrs(self.aircraft, result, notes))
        out.attrs["windval_live"] = (
            f"causal filter (no smoother); {stats.line()}; "
            f"{self.summary.gap_samples} grid samples without data"
        )
        return contract.trajectory_layout(out, trajectory_id=f"live-{self.grid[0]}")

    def snapshot(self) -> bool:
        """Write the estimate so far (atomically). Returns True when a file was written."""
        if self.output is None:
            return False
        ds = self.dataset()
        if ds is None:
            return False
        with deferred_interrupt():
            to_netcdf(ds, self.output)
        self._last_result = ds
        self.summary.snapshots += 1
        return True

    def latest_row(self) -> dict[str, Any] | None:
        """The newest sample of the estimate with its standard errors and flags."""
        ds = self.dataset()
        if ds is None:
            return None
        self._last_result = ds
        i = ds.sizes["time"] - 1
        row: dict[str, Any] = {"time": ds["time"].values[i]}
        for name in (
            "northward_wind", "eastward_wind", "wind_speed", "wind_from_direction",
            "wind_speed_standard_error", "northward_wind_standard_error",
            "eastward_wind_standard_error", "wind_from_direction_standard_error",
        ):  # fmt: skip
            row[name] = float(ds[name].values[i])
        row["height"] = float(ds["height"].values[i]) if "height" in ds else math.nan
        bits = int(ds["qc_wind_speed"].values[i]) if "qc_wind_speed" in ds else 0
        row["qc"] = bits
        return row

    def report_line(self) -> str | None:
        """Print (through ``echo``) and return the console line of the newest estimate."""
        row = self.latest_row()
        if row is None:
            return None
        t = str(np.datetime_as_string(row["time"], unit="s"))
        line = (
            f"{t}Z  h {row['height']:6.1f} m  "
            f"speed {row['wind_speed']:5.2f} ± {row['wind_speed_standard_error']:.2f} m/s  "
            f"from {row['wind_from_direction']:5.1f}°  flags {_flag_names(row['qc'])}"
        )
        if self.echo is not None:
            self.echo(line)
        return line

    def _forward(self) -> None:
        est = self.estimator.latest()
        if est is None or self.forward is None:
            return
        row = dict(est)
        if self._last_result is not None:
            for name in ("wind_speed_standard_error", "northward_wind_standard_error",
                         "eastward_wind_standard_error"):  # fmt: skip
                row[name] = float(self._last_result[name].values[-1])
        k = self.estimator.n_filtered - 1
        self.forward(int(self.grid[k] * self.step_us), row)

    def finish(self) -> LiveSummary:
        """Take the last samples, filter what is held and write the final snapshot."""
        self.update(final=True)
        self.estimator.flush()
        self.snapshot()
        n = max(1, len(self.grid))
        self.summary.state_update_ms = 1e3 * self._busy_s / n
        return self.summary


def _reader(conn: Any, out: queue.Queue, stop: threading.Event) -> None:
    """Receive messages as fast as they come (so that the socket buffer never overflows
    while the main thread builds states); None marks the end."""
    try:
        while not stop.is_set():
            msg = conn.recv_match(blocking=True, timeout=0.2)
            if msg is not None:
                out.put((msg, _time.time()))
    except Exception as exc:  # a closed or broken link ends the session
        out.put(exc)
    finally:
        out.put(None)


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Let the block finish before a Ctrl-C (SIGINT) takes effect, then raise it.

    A snapshot interrupted inside xarray's NetCDF writer leaves its file open; closing it
    later from the garbage collector, inside the final snapshot's write, probably waits on
    the lock that write holds (seen on CI's loaded machine: after SIGINT the process hung
    with the final snapshot's temporary file nearly complete).  Outside the main thread, or
    when SIGINT is not Python's default handler, nothing changes.

    Examples
    --------
    >>> with deferred_interrupt():
    ...     x = 1
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    caught: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


def open_connection(connection: str, *, baud: int = 57600, source_system: int = 255) -> Any:
    """A pymavlink connection (``udpin:``, ``udpout:``, ``udp:``, ``tcp:``, ``tcpin:``, a
    serial device), refused with a one-line error when it cannot be opened."""
    from pymavlink import mavutil

    mavutil.set_dialect("ardupilotmega")
    if not connection or connection.endswith((".tlog", ".bin", ".log")):
        raise ConfigError(f"{connection!r} is not a MAVLink connection (a log? use replay)")
    if Path(connection).is_file():  # pymavlink would read it as a log (a device is no file)
        raise ConfigError(f"{connection!r} is a file, not a MAVLink connection (use replay)")
    try:
        return mavutil.mavlink_connection(
            connection, baud=baud, source_system=source_system, autoreconnect=True
        )
    except Exception as exc:  # pymavlink raises assorted exceptions
        raise ConfigError(f"cannot open MAVLink connection {connection!r}: {exc}") from None


def run_live(
    connection: str,
    aircraft: Aircraft | str,
    *,
    output: str | Path | None = None,
    duration: float | None = None,
    forward: str | None = None,
    baud: int = 57600,
    echo: Callable[[str], None] | None = print,
    idle_timeout: float | None = None,
    note: Callable[[str], None] | None = None,
    request_rate: float | None = None,
    **options: Any,
) -> LiveSummary:
    """Estimate the wind live from a MAVLink connection until ``duration`` or Ctrl-C.

    Parameters
    ----------
    connection : str
        pymavlink connection string.
    aircraft : Aircraft or str
        Descriptor, name or file.
    output : path-like, optional
        NetCDF file kept valid at every moment (atomic snapshots).
    duration : float, optional
        Seconds (wall clock) to run; None: until interrupted.
    forward : str, optional
        Connection the estimate is sent to as WIND_COV.
    baud : int
        Serial baud rate.
    echo : callable, optional
        Console output.
    idle_timeout : float, optional
        End when nothing has arrived for this many seconds (after something has).
    note : callable, optional
        Status lines (``listening on ...`` once the connection is open and the estimator
        built, so a sender knows it may start), the stream requests, a slow attitude.
    request_rate : float, optional
        Ask the vehicle for the messages live wind reads at this rate [Hz]
        (:class:`windval.live.streams.StreamRequest`): at its first heartbeat and after
        each reboot. None: ask nothing (the rates another ground station set stay).
    **options
        Passed to :class:`LiveSession`.

    Returns
    -------
    LiveSummary
        ``interrupted`` is True after Ctrl-C (the output has still been written).
    """
    if output is not None:
        check_output(output)
    conn = open_connection(connection, baud=baud)
    fwd = None
    send = None
    if forward is not None:
        fwd = open_connection(forward, source_system=int(options.pop("forward_system", 42)))

        def send(time_usec: int, row: dict[str, float]) -> None:
            with contextlib.suppress(OSError):
                fwd.mav.send(wind_cov_message(fwd.mav, time_usec, row))

    request = None if request_rate is None else StreamRequest(conn.mav, request_rate)
    session = LiveSession(
        aircraft,
        name=connection,
        output=output,
        echo=echo,
        note=note,
        forward=send,
        requested_rate=request_rate,
        **options,
    )
    inbox: queue.Queue = queue.Queue()
    stop = threading.Event()
    thread = threading.Thread(target=_reader, args=(conn, inbox, stop), daemon=True)
    thread.start()
    if note is not None:
        if aircraft_warning(session.aircraft, "drbwindpro"):
            note(plausibility_note(session.aircraft.name))
        note(f"listening on {connection}; Ctrl-C ends and keeps the output")
    end = None if duration is None else _time.monotonic() + duration
    last_msg = None
    try:
        while end is None or _time.monotonic() < end:
            try:
                item = inbox.get(timeout=0.1)
            except queue.Empty:
                if idle_timeout and last_msg and _time.monotonic() - last_msg > idle_timeout:
                    break
                continue
            if item is None or isinstance(item, Exception):
                break
            last_msg = _time.monotonic()
            session.feed(*item)
            if request is not None:
                with contextlib.suppress(OSError):  # a link that cannot send still receives
                    line = request.observe(item[0], reboots=session.log.stats.reboots)
                    if line is not None and note is not None:
                        note(line)
    except KeyboardInterrupt:
        session.summary.interrupted = True
    finally:
        stop.set()
        thread.join(timeout=1.0)
        with contextlib.suppress(Exception):
            conn.close()
    try:
        summary = session.finish()
    except KeyboardInterrupt:  # a second Ctrl-C: the last snapshot stays valid
        summary = session.summary
        summary.interrupted = True
    finally:
        if fwd is not None:
            with contextlib.suppress(Exception):
                fwd.close()
    return summary
