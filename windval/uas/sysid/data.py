"""Identification data from UAS state datasets: signals, excitation segments, derivatives.

:func:`flight_signals` turns a state dataset (:func:`windval.open_dataset` of any flight
log) into the sub-models' signals; :func:`axis_segments` picks the excitation manoeuvres of
one axis from the dataset's segment table (``state.segments`` marks ``excitation_<axis>``
segments) or from a table the caller gives (e.g. a campaign file), and checks that there
is enough of them; :func:`read_manoeuvres` reads such a table from a small CSV file and
:func:`manoeuvre_tables` places its manoeuvres on the flights' clocks;
:func:`equation_error_data` gives the smoothed derivatives and regressors of the stepwise
regression.

The manoeuvre file (``windval sysid --segments FILE``) is CSV with the header
``flight,axis,start,end`` and one manoeuvre a line: the flight log's file name (with or
without its suffix), the sub-model (``roll``, ``pitch``, ``yaw`` or ``plunge``) and the
start and end in seconds from the log's start (its first sample: the start of the time
span ``windval info LOG`` prints).  Blank lines and lines starting with ``#`` are skipped::

    # the yaw sweeps, marked by hand
    flight,axis,start,end
    ident-0.0-1.bin,yaw,201.1,258.9
    ident-0.0-2,yaw,201.2,258.9
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.signal
import xarray as xr

from windval.errors import ConfigError, DataError
from windval.uas.result import unwrap_finite
from windval.uas.sysid.estimation import Segment

__all__ = [
    "FlightSignals",
    "flight_signals",
    "axis_segments",
    "equation_error_data",
    "contiguous_runs",
    "frequency_domain_data",
    "INPUT_SOURCES",
    "Manoeuvre",
    "MANOEUVRE_AXES",
    "read_manoeuvres",
    "manoeuvre_tables",
]

#: Shortest manoeuvre used (samples of the flight's grid).
MIN_SEGMENT_SAMPLES = 40

#: Where each input comes from, in order of preference: (variable, scale to the input).
INPUT_SOURCES: dict[str, tuple[str, ...]] = {
    "d_roll": ("commanded_roll", "stick_roll"),
    "d_pitch": ("commanded_pitch", "stick_pitch"),
    "d_plunge": ("stick_throttle",),
    "d_yaw": ("stick_yaw",),
}
_STICK_AXIS = {"d_roll": "roll", "d_pitch": "pitch", "d_plunge": "throttle", "d_yaw": "yaw"}


@dataclass
class FlightSignals:
    """The sub-models' signals of one flight on its uniform grid.

    Attributes
    ----------
    label : str
        The flight (its raw file names).
    time : ndarray
        UTC time of the samples (datetime64[ns]).
    seconds : ndarray
        Seconds from the first sample.
    signals : dict of str to ndarray
        ``phi theta psi u v w p q r`` and the inputs present (see
        :mod:`windval.uas.sysid.submodels`); ``psi`` is the unwrapped heading (rad).
    sources : dict of str to str
        Variable each input was taken from.
    segments : pandas.DataFrame
        The dataset's segment table (``kind``, ``start``, ``end``, ``mean_ascent_rate``).
    ground_speed : ndarray
        Horizontal speed over ground (m/s).
    """

    label: str
    time: np.ndarray
    seconds: np.ndarray
    signals: dict[str, np.ndarray]
    sources: dict[str, str]
    segments: pd.DataFrame
    ground_speed: np.ndarray


def flight_signals(ds: xr.Dataset, ascent_rate: float) -> FlightSignals:
    """Extract the identification signals from a UAS state dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        UAS state (``platform_roll/pitch/yaw`` [deg], ``platform_*_rate`` [deg/s],
        ``velocity_north/east/down`` [m/s], ``commanded_roll/pitch`` [deg] or
        ``stick_*`` [-1..1]).
    ascent_rate : float
        Equilibrium climb rate of the manoeuvres (m/s, positive up): the vertical
        perturbation is ``velocity_down + ascent_rate``.

    Returns
    -------
    FlightSignals

    Raises
    ------
    DataError
        When attitude, body rates or velocity are missing.
    """
    label = str(ds.attrs.get("raw_files", "flight"))
    need = {
        "platform_roll": "roll angle",
        "platform_pitch": "pitch angle",
        "platform_yaw": "heading",
        "platform_roll_rate": "roll rate",
        "platform_pitch_rate": "pitch rate",
        "platform_yaw_rate": "yaw rate",
        "velocity_north": "northward velocity",
        "velocity_east": "eastward velocity",
        "velocity_down": "downward velocity",
    }
    missing = [f"{k} ({v})" for k, v in need.items() if k not in ds]
    if missing:
        raise DataError(
            f"{label}: system identification needs attitude, body rates and velocity; "
            f"the log lacks {', '.join(missing)}"
        )
    t = ds["time"].values
    seconds = (t - t[0]).astype("timedelta64[ns]").astype(np.int64) * 1e-9

    def val(name: str) -> np.ndarray:
        return ds[name].values.astype(np.float64)

    yaw = np.radians(val("platform_yaw"))
    psi = unwrap_finite(yaw)
    vn, ve, vd = val("velocity_north"), val("velocity_east"), val("velocity_down")
    c, s = np.cos(yaw), np.sin(yaw)
    sig = {
        "phi": np.radians(val("platform_roll")),
        "theta": np.radians(val("platform_pitch")),
        "psi": psi,
        "p": np.radians(val("platform_roll_rate")),
        "q": np.radians(val("platform_pitch_rate")),
        "r": np.radians(val("platform_yaw_rate")),
        "u": c * vn + s * ve,
        "v": -s * vn + c * ve,
        "w": vd + float(ascent_rate),
    }
    sources: dict[str, str] = {}
    angle_max = float(ds.attrs.get("angle_max_deg", np.nan))
    for inp, names in INPUT_SOURCES.items():
        for name in names:
            if name not in ds:
                continue
            v = val(name)
            if name.startswith("commanded_"):
                sig[inp] = np.radians(v)
                sources[inp] = f"{name} (deg -> rad)"
            elif inp in ("d_roll", "d_pitch"):
                if not np.isfinite(angle_max):
                    continue
                sig[inp] = v * np.radians(angle_max)
                sources[inp] = f"{name} x ANGLE_MAX {angle_max:g} deg (valid in STABILIZE/ALT_HOLD)"
            else:
                sig[inp] = v
                sources[inp] = name
            break
    table = pd.DataFrame(
        {
            k: ds[f"segment_{k}"].values
            for k in ("kind", "start", "end", "mean_ascent_rate")
            if f"segment_{k}" in ds
        }
    )
    return FlightSignals(
        label=label,
        time=t,
        seconds=seconds,
        signals=sig,
        sources=sources,
        segments=table,
        ground_speed=np.hypot(vn, ve),
    )


#: Sub-models a manoeuvre can belong to.
MANOEUVRE_AXES = ("plunge", "yaw", "roll", "pitch")
_MANOEUVRE_HEADER = ("flight", "axis", "start", "end")


@dataclass(frozen=True)
class Manoeuvre:
    """One excitation manoeuvre given by the user (a row of a manoeuvre file).

    Attributes
    ----------
    flight : str
        The flight log's file name, with or without its suffix (``ident-0.0-1.bin`` or
        ``ident-0.0-1``).
    axis : {"plunge", "yaw", "roll", "pitch"}
    start, end : float
        Seconds from the log's start (its first sample).
    source : str, optional
        The file it was read from, for errors.
    line : int, optional
        Its line in that file.
    field : str
        Prefix of the field names in errors (``identification.segments.2.`` for a campaign
        file; empty for a manoeuvre file).
    """

    flight: str
    axis: str
    start: float
    end: float
    source: str | None = None
    line: int | None = None
    field: str = ""

    def error(self, key: str, message: str) -> ConfigError:
        """A :class:`ConfigError` at this manoeuvre's file and line naming ``key``."""
        return ConfigError(f"{self.field}{key}: {message}", path=self.source, line=self.line)


def _bad(source: str, line: int, key: str, message: str) -> ConfigError:
    return ConfigError(f"{key}: {message}", path=source, line=line)


def _seconds(text: str, key: str, source: str, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None:
        message = f"{text!r} is not a number of seconds from the log's start"
    elif not np.isfinite(value) or value < 0:
        message = f"{text!r} is not a finite number of seconds of 0 or more"
    else:
        return value
    raise _bad(source, line, key, message)


def read_manoeuvres(path: str | os.PathLike[str]) -> list[Manoeuvre]:
    """Read a manoeuvre file (see the module documentation for the format).

    Parameters
    ----------
    path : path-like
        A CSV file with the header ``flight,axis,start,end``.

    Returns
    -------
    list of Manoeuvre

    Raises
    ------
    ConfigError
        With the file, the line and the field of the first problem.
    OSError
        When the file cannot be read.
    """
    source = os.fspath(path)
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError("a manoeuvre file is UTF-8 text (CSV)", path=source) from None
    header_seen = False
    out: list[Manoeuvre] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        fields = [f.strip() for f in next(csv.reader([raw]))]
        if not header_seen:
            if tuple(f.lower() for f in fields) != _MANOEUVRE_HEADER:
                raise ConfigError(
                    f"the first line of a manoeuvre file is the header "
                    f"{','.join(_MANOEUVRE_HEADER)}, not {raw.strip()!r}",
                    path=source,
                    line=number,
                )
            header_seen = True
            continue
        if len(fields) != len(_MANOEUVRE_HEADER):
            raise ConfigError(
                f"{len(fields)} fields; a manoeuvre is {','.join(_MANOEUVRE_HEADER)}",
                path=source,
                line=number,
            )
        flight, axis, start, end = fields
        if not flight:
            raise _bad(source, number, "flight", "empty; give the flight log's file name")
        if axis.lower() not in MANOEUVRE_AXES:
            choose = ", ".join(MANOEUVRE_AXES)
            raise _bad(source, number, "axis", f"{axis!r} is not a sub-model; choose from {choose}")
        a, b = (_seconds(v, k, source, number) for v, k in ((start, "start"), (end, "end")))
        if b <= a:
            raise _bad(source, number, "end", f"{end} s is not after the start ({start} s)")
        out.append(Manoeuvre(flight, axis.lower(), a, b, source=source, line=number))
    if not out:
        raise ConfigError(
            "no manoeuvre in the file (header flight,axis,start,end, then one a line)",
            path=source,
            line=1,
        )
    return out


def _names(label: str) -> set[str]:
    """The names a manoeuvre may call a flight by: its log's file name, with or without
    the suffix."""
    name = Path(label).name
    return {name, Path(name).stem}


def manoeuvre_tables(
    manoeuvres: Iterable[Manoeuvre], flights: Sequence[FlightSignals]
) -> dict[str, pd.DataFrame]:
    """Segment tables (as :func:`axis_segments` takes them) of the flights the manoeuvres
    name, on each flight's own clock.

    Parameters
    ----------
    manoeuvres : iterable of Manoeuvre
    flights : sequence of FlightSignals

    Returns
    -------
    dict of str to pandas.DataFrame
        Per flight label, the manoeuvres given for it (``kind`` = ``excitation_<axis>``,
        ``start``, ``end`` in UTC). Flights no manoeuvre names are absent.

    Raises
    ------
    ConfigError
        A manoeuvre of no sub-model, naming no flight (or several), or lying outside its
        flight's log.
    """
    rows: dict[str, list[dict[str, object]]] = {}
    for m in manoeuvres:
        if m.axis not in MANOEUVRE_AXES:
            choose = ", ".join(MANOEUVRE_AXES)
            raise m.error("axis", f"{m.axis!r} is not a sub-model; choose from {choose}")
        if not (np.isfinite(m.start) and np.isfinite(m.end) and 0 <= m.start < m.end):
            raise m.error("end", f"{m.start:g}-{m.end:g} s is not a span from the log's start")
        name = Path(m.flight).name
        match = [f for f in flights if name in _names(f.label)]
        if len(match) != 1:
            known = ", ".join(f.label for f in flights)
            what = "none" if not match else "more than one"
            raise m.error("flight", f"{m.flight!r} names {what} of the flights given ({known})")
        f = match[0]
        length = float(f.seconds[-1]) if f.seconds.size else 0.0
        if m.end > length:
            raise m.error(
                "end",
                f"{m.end:g} s is after the end of {f.label} ({length:.1f} s from its start)",
            )
        n = int(np.count_nonzero((f.seconds >= m.start) & (f.seconds <= m.end)))
        if n < MIN_SEGMENT_SAMPLES:
            raise m.error(
                "end",
                f"{m.start:g}-{m.end:g} s holds {n} samples of {f.label}; a manoeuvre needs "
                f"at least {MIN_SEGMENT_SAMPLES}",
            )
        t0 = f.time[0]
        rows.setdefault(f.label, []).append(
            {
                "kind": f"excitation_{m.axis}",
                "start": t0 + np.timedelta64(int(round(m.start * 1e9)), "ns"),
                "end": t0 + np.timedelta64(int(round(m.end * 1e9)), "ns"),
            }
        )
    return {label: pd.DataFrame(r) for label, r in rows.items()}


def contiguous_runs(ok: np.ndarray, a: int, b: int, min_len: int) -> list[tuple[int, int]]:
    """Runs of True in ``ok[a:b]`` at least ``min_len`` long, as ``(start, end)`` absolute
    indices (end exclusive)."""
    sub = ok[a:b]
    if not sub.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], sub.astype(np.int8), [0]])))
    return [
        (a + int(s), a + int(e))
        for s, e in zip(edges[::2], edges[1::2], strict=True)
        if e - s >= min_len
    ]


def axis_segments(
    flight: FlightSignals,
    axis: str,
    signals: Sequence[str],
    *,
    ascent_rate: float,
    tolerance: float = 0.3,
    table: pd.DataFrame | None = None,
    min_samples: int = MIN_SEGMENT_SAMPLES,
) -> list[Segment]:
    """The excitation manoeuvres of one axis as :class:`Segment` objects.

    Parameters
    ----------
    flight : FlightSignals
    axis : {"roll", "pitch", "plunge", "yaw"}
    signals : sequence of str
        Signals the sub-model needs (all must be finite inside a segment; a segment is
        split at gaps).
    ascent_rate : float
        Segments whose mean climb rate is further than ``tolerance`` from this are not
        used (m/s).
    tolerance : float
    table : pandas.DataFrame, optional
        Segments to use instead of the dataset's (columns ``kind`` =
        ``excitation_<axis>``, ``start``, ``end`` as UTC; e.g. from a campaign file).
    min_samples : int
        Shortest segment kept (samples).

    Returns
    -------
    list of Segment
    """
    kind = f"excitation_{'throttle' if axis == 'plunge' else axis}"
    tab = flight.segments if table is None else table
    if tab is None or "kind" not in tab or not len(tab):
        return []
    rows = tab[tab["kind"].astype(str).isin([kind, f"excitation_{axis}"])]
    out = []
    t = flight.time
    ok = np.ones(t.size, dtype=bool)
    for name in signals:
        v = flight.signals.get(name)
        if v is None:
            return []
        ok &= np.isfinite(v)
    for _, row in rows.iterrows():
        rate = row.get("mean_ascent_rate", np.nan)
        if np.isfinite(rate) and abs(float(rate) - ascent_rate) > tolerance:
            continue
        a = int(np.searchsorted(t, np.datetime64(row["start"], "ns"), side="left"))
        b = int(np.searchsorted(t, np.datetime64(row["end"], "ns"), side="right"))
        for s, e in contiguous_runs(ok, a, b, min_samples):
            sl = slice(s, e)
            sig = {k: flight.signals[k][sl].copy() for k in signals}
            if "psi" in sig:
                sig["psi"] = sig["psi"] - sig["psi"][0]
            start = np.datetime_as_string(t[s], unit="s")
            span = flight.seconds[e - 1] - flight.seconds[s]
            out.append(
                Segment(
                    time=flight.seconds[sl].copy(),
                    signals=sig,
                    label=f"{flight.label} {start}Z +{span:.0f} s",
                )
            )
    return out


def equation_error_data(
    segments: Sequence[Segment],
    equation: str,
    regressors: Sequence[str],
    *,
    window_s: float = 0.7,
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Smoothed derivative of one state and smoothed regressors, segments concatenated.

    Savitzky-Golay filters (quadratic, ``window_s`` long) give the derivative and smooth
    the regressors with the same window, so that both have the same frequency content.

    Returns
    -------
    z : ndarray
        The derivative of ``equation``.
    x : dict of str to ndarray
        The regressors.
    groups : ndarray of int
        Segment index of each sample (each segment gets its own bias).
    """
    zs, xs, gs, halves = [], {r: [] for r in regressors}, [], []
    for k, seg in enumerate(segments):
        dt = seg.dt
        win = max(5, int(round(window_s / dt)) | 1)
        if seg.time.size <= win:
            continue
        zs.append(scipy.signal.savgol_filter(seg.signals[equation], win, 2, deriv=1, delta=dt))
        for r in regressors:
            xs[r].append(scipy.signal.savgol_filter(seg.signals[r], win, 2))
        gs.append(np.full(seg.time.size, k))
        halves.append(win // 2)
    if not zs:
        raise DataError(f"no segment long enough for the equation of {equation}")
    # drop the filter's edges (half a window) of every segment
    z = np.concatenate(zs)
    x = {r: np.concatenate(v) for r, v in xs.items()}
    g = np.concatenate(gs)
    keep = np.ones(z.size, dtype=bool)
    start = 0
    for part, h in zip(zs, halves, strict=True):
        keep[start : start + h] = False
        keep[start + len(part) - h : start + len(part)] = False
        start += len(part)
    return z[keep], {r: v[keep] for r, v in x.items()}, g[keep]


def frequency_domain_data(
    segments: Sequence[Segment],
    equation: str,
    regressors: Sequence[str],
    *,
    band: tuple[float, float] = (0.05, 2.0),
) -> tuple[np.ndarray, dict[str, np.ndarray], int]:
    """Equation-error data in the frequency domain (Klein & Morelli 2006, ch. 7).

    On the natural frequencies ``f_k = k/T`` of each segment (record length ``T``) inside
    ``band`` the finite Fourier transform (trapezoidal rule) of the derivative is exact,
    ``FT[x'](w_k) = j w_k X(w_k) + x(T) - x(0)``: no numerical differentiation, no
    high-frequency noise outside the excitation band, no trim (a constant has no
    transform there), and residuals at different bins are nearly uncorrelated, so the
    textbook F ratios apply.  Real and imaginary parts are stacked as separate rows.

    Returns
    -------
    z : ndarray
        The transformed derivative of ``equation``, real then imaginary parts.
    x : dict of str to ndarray
        The transformed regressors, stacked the same way.
    n_bins : int
        Number of frequency bins used.
    """
    zs, xs = [], {r: [] for r in regressors}
    n_bins = 0
    for seg in segments:
        n = seg.time.size
        dt = seg.dt
        freq = np.fft.rfftfreq(n - 1, dt)  # natural frequencies of the record (N-1) dt
        sel = (freq >= band[0] * (1 - 1e-9)) & (freq <= band[1] * (1 + 1e-9))
        if n < 8 or not sel.any():
            continue
        w = 2 * np.pi * freq[sel]
        x_eq = np.asarray(seg.signals[equation], float)
        dz = 1j * w * _transform(x_eq, dt)[sel] + (x_eq[-1] - x_eq[0])
        zs.append(np.concatenate([dz.real, dz.imag]))
        for r in regressors:
            fr = _transform(np.asarray(seg.signals[r], float), dt)[sel]
            xs[r].append(np.concatenate([fr.real, fr.imag]))
        n_bins += int(sel.sum())
    if not zs:
        raise DataError(
            f"no segment is long enough to resolve the band {band[0]:g}-{band[1]:g} Hz "
            f"for the equation of {equation}"
        )
    return np.concatenate(zs), {r: np.concatenate(v) for r, v in xs.items()}, n_bins


def _transform(x: np.ndarray, dt: float) -> np.ndarray:
    """Trapezoidal finite Fourier transform over the record on its natural frequencies
    ``k / ((N - 1) dt)`` (where ``exp(-j w T) = 1``)."""
    return dt * (np.fft.rfft(x[:-1]) + 0.5 * (x[-1] - x[0]))
