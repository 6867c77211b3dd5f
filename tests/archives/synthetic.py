"""Synthetic archives written through windval's ground-format writers.

A smooth wind field (a diurnal cycle in speed, a slow turn of direction, shear with height)
plus per-record noise is written as daily Remtech ``.DAT`` files (the SR-SoDAR, 300-s
blocks, gates 10-200 m), daily ASC ``.sdr`` files (the LR-SoDAR, ``step_s`` records, gates
every 5 m from 30 m) and hourly Gill WindSonic captures (4 Hz). Each writer is given values
already rounded the way its format prints them, and the generator returns those values, so
that tests compute what the files hold without reading them (the oracle).

Day files follow the instruments' local clock (``utc_offset`` hours, local = UTC + offset).
``duplicate_first`` repeats the previous day's last record at the top of each next file
(a SoDAR restarted mid-block rewrites it): duplicates across files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from windval.io.writers.asc_sdr import write_asc_sdr
from windval.io.writers.gill_windsonic import write_gill_windsonic
from windval.io.writers.remtech_dat import RemtechBlock, write_remtech_dat

__all__ = ["Written", "truth_wind", "write_sr_days", "write_lr_days", "write_sonic_hours"]

_S = np.timedelta64(1, "s")


@dataclass
class Written:
    """What the files hold, as numbers (UTC times, metres, m/s, degrees)."""

    paths: list[Path] = field(default_factory=list)
    time: np.ndarray | None = None  # datetime64[ns] UTC, one per written record (duplicates too)
    height: np.ndarray | None = None  # gate heights [m] (none for the sonic)
    east: np.ndarray | None = None  # (time, height) or (time,) [m s-1]; NaN = missing
    north: np.ndarray | None = None
    snr: np.ndarray | None = None  # (time, height) SNR of every beam [dB] (the LR-SoDAR)


def truth_wind(t: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Speed [m s-1] and from-direction [degree] of the synthetic field at UTC ``t``, ``z``."""
    sec = (t - np.datetime64("2018-01-01", "ns")) / _S
    sec = np.asarray(sec, float)[:, None]
    z = np.asarray(z, float)[None, :]
    speed = 4.0 + 2.0 * np.sin(2 * np.pi * sec / 86_400.0) + 0.01 * z
    direction = 250.0 + 40.0 * np.sin(2 * np.pi * sec / (3 * 86_400.0)) + 0.1 * z
    return speed, np.mod(direction, 360.0)


def _components(speed: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rad = np.radians(direction)
    return -speed * np.sin(rad), -speed * np.cos(rad)


def _stamps(day: np.datetime64, step_s: int, utc_offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Local record stamps of one local day (end-stamped: first at 00:00 + step) and UTC."""
    local = np.datetime64(day, "s") + np.arange(1, 86_400 // step_s + 1) * step_s * _S
    utc = local - np.timedelta64(int(round(utc_offset * 3600)), "s")
    return local, utc.astype("datetime64[ns]")


def _days(first: str, n: int) -> list[np.datetime64]:
    return [np.datetime64(first, "D") + np.timedelta64(i, "D") for i in range(n)]


def write_sr_days(
    folder: Path,
    first_day: str,
    n_days: int,
    *,
    utc_offset: float = -4.0,
    heights: np.ndarray | None = None,
    missing: float = 0.02,
    duplicate_first: bool = True,
    seed: int = 1,
) -> Written:
    """Daily Remtech ``.DAT`` files ``YYYYMMDD.dat`` (300-s blocks)."""
    rng = np.random.default_rng(seed)
    heights = np.sort(np.arange(10.0, 201.0, 10.0) if heights is None else heights).astype(float)
    gps = (37.197, -80.578, 0.0, 0.0, 0.0, 31.0, 943.0, 28.0, 55.0)
    folder.mkdir(parents=True, exist_ok=True)
    out = Written(height=heights)
    times, easts, norths = [], [], []
    carry = None
    for day in _days(first_day, n_days):
        local, utc = _stamps(day, 300, utc_offset)
        speed, direction = truth_wind(utc, heights)
        speed = np.round(100.0 * (speed + rng.normal(0.0, 0.3, speed.shape)))  # cm/s as written
        direction = np.mod(np.round(direction + rng.normal(0.0, 3.0, speed.shape)), 360.0)
        speed[rng.random(speed.shape) < missing] = np.nan
        direction[np.isnan(speed)] = np.nan
        records = [(local[i], utc[i], speed[i], direction[i]) for i in range(local.size)]
        if carry is not None and duplicate_first:
            records.insert(0, carry)
        carry = records[-1]
        blocks = []
        for k, (lt, _, sp, dr) in enumerate(records):
            body = {
                "ALT": heights[::-1],  # top-down, as the instrument writes
                "CT": np.full(heights.size, 120.0),
                "SPEED": sp[::-1],
                "DIR": dr[::-1],
                "W": np.where(np.isnan(sp), np.nan, -3.0)[::-1],
                "SW": np.full(heights.size, 20.0),
                "SU": np.full(heights.size, 40.0),
                "SV": np.full(heights.size, 45.0),
                "ETAM": np.zeros(heights.size),
            }
            header = {"VAL1": 80, "VAL2": 82, "VAL3": 90, "SNR1": 139, "SNR2": 140, "SOFTW": 9065}
            blocks.append(RemtechBlock(lt, k + 1, header, body, gps))
            times.append(records[k][1])
            e, n = _components(sp / 100.0, dr)
            easts.append(e)
            norths.append(n)
        name = str(day).replace("-", "") + ".dat"
        out.paths.append(write_remtech_dat(folder / name, blocks))
    out.time = np.array(times, dtype="datetime64[ns]")
    out.east, out.north = np.array(easts), np.array(norths)
    return out


def write_lr_days(
    folder: Path,
    first_day: str,
    n_days: int,
    *,
    step_s: int = 30,
    utc_offset: int = -4,
    heights: np.ndarray | None = None,
    missing: float = 0.02,
    duplicate_first: bool = True,
    full_rows: bool = True,
    seed: int = 2,
) -> Written:
    """Daily ASC ``.sdr`` files ``MMDD.sdr`` (``step_s`` records, 2 noise gates).

    ``full_rows`` writes the rows a real file has (powers, raw and cleaned radials, raw and
    cleaned components, speed and direction, SNR and error codes of each beam), else only
    the cleaned components, speed, direction and the SNR rows.
    """
    rng = np.random.default_rng(seed)
    heights = np.arange(30.0, 411.0, 5.0) if heights is None else np.asarray(heights, float)
    step = float(np.median(np.diff(heights))) if heights.size > 1 else 5.0
    noi = float(heights[-1] + 2 * step)
    all_heights = np.concatenate([heights, [noi + step, noi + 3 * step]])
    header = {
        "AVE": [step_s],
        "MIN": [float(heights[0])],
        "MAX": [float(heights[-1])],
        "NOI": [noi],
        "STP": [step],
        "AZI": [317, 47, 0],
        "ZEN": [15.52, 15.52, 0],
        "SCL": [-10],
    }
    folder.mkdir(parents=True, exist_ok=True)
    out = Written(height=heights)
    times, easts, norths, snrs = [], [], [], []
    carry = None
    for day in _days(first_day, n_days):
        local, utc = _stamps(day, step_s, utc_offset)
        speed, direction = truth_wind(utc, heights)
        east, north = _components(speed, direction)
        east = np.round(east + rng.normal(0.0, 0.4, east.shape), 2)
        north = np.round(north + rng.normal(0.0, 0.4, north.shape), 2)
        gone = rng.random(east.shape) < missing
        east[gone] = north[gone] = np.nan
        snr = np.round(20.0 - 0.03 * heights[None, :] + rng.normal(0, 2, east.shape))
        if carry is not None and duplicate_first:
            local = np.concatenate([[carry[0]], local])
            utc = np.concatenate([[carry[1]], utc])
            east = np.concatenate([carry[2][None], east])
            north = np.concatenate([carry[3][None], north])
            snr = np.concatenate([carry[4][None], snr])
        carry = (local[-1], utc[-1], east[-1], north[-1], snr[-1])
        n = local.size
        pad = np.full((n, 2), np.nan)
        sp = np.round(np.hypot(east, north), 1)
        dr = np.round(np.mod(np.degrees(np.arctan2(-east, -north)), 360.0))
        rows = {
            "VCU": np.hstack([east, pad]),
            "VCV": np.hstack([north, pad]),
            "VCW": np.hstack([np.where(np.isnan(east), np.nan, 0.05), pad]),
            "VCL": np.hstack([sp, pad]),
            "DCL": np.hstack([dr, pad]),
        }
        for b in (1, 2, 3):
            rows[f"SN{b}"] = np.hstack([snr, np.full((n, 2), -3.0)])
        if full_rows:
            for b in (1, 2, 3):
                rows[f"P {b}"] = np.round(np.hstack([snr + 60.0, np.full((n, 2), 57.0)]))
                rows[f"R {b}"] = np.hstack([np.round(snr + 55.0), pad])
                radial = np.round(-0.27 * np.where(b == 1, east, north), 2)
                rows[f"VR{b}"] = np.hstack([np.nan_to_num(radial), pad])
                rows[f"VC{b}"] = np.hstack([radial, pad])
            for key, comp in (("VVU", east), ("VVV", north)):
                rows[key] = np.hstack([np.nan_to_num(comp), pad])
            rows["VVW"] = np.hstack([np.full(east.shape, 0.05), pad])
            rows["V  "] = np.hstack([np.nan_to_num(sp), pad])
            rows["D  "] = np.hstack([np.nan_to_num(dr), pad])
            for b in (1, 2, 3):
                code = np.where(np.isnan(east), "04024", "0")
                rows[f"ER{b}"] = np.hstack([code, np.full((n, 2), "")])
        name = str(day)[5:7] + str(day)[8:10] + ".sdr"
        out.paths.append(
            write_asc_sdr(folder / name, list(local), utc_offset, header, all_heights, rows)
        )
        times.append(utc)
        easts.append(east)
        norths.append(north)
        snrs.append(snr)
    out.time = np.concatenate(times).astype("datetime64[ns]")
    out.east, out.north = np.concatenate(easts), np.concatenate(norths)
    out.snr = np.concatenate(snrs)
    return out


def write_sonic_hours(
    folder: Path,
    first_hour: str,
    n_hours: int,
    *,
    rate_hz: int = 4,
    failures: float = 0.001,
    seed: int = 3,
) -> Written:
    """Hourly host-stamped Gill WindSonic captures ``sonic_YYYYMMDDTHH.txt`` (UTC stamps)."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    out = Written()
    times, easts, norths = [], [], []
    step = np.timedelta64(1_000_000 // rate_hz, "us")
    for h in range(n_hours):
        start = np.datetime64(first_hour, "us") + np.timedelta64(h, "h")
        t = start + np.arange(3600 * rate_hz) * step + np.timedelta64(13_000, "us")
        speed, direction = truth_wind(t.astype("datetime64[ns]"), np.array([10.0]))
        speed = np.round(speed[:, 0] + rng.normal(0, 0.5, t.size), 2).clip(0.1)
        direction = np.mod(np.round(direction[:, 0] + rng.normal(0, 5, t.size)), 360.0)
        status = np.where(rng.random(t.size) < failures, "04", "00")
        bad = status != "00"
        speed[bad] = direction[bad] = np.nan
        stamp = np.datetime_as_string(start, unit="h").replace("-", "")
        out.paths.append(
            write_gill_windsonic(folder / f"sonic_{stamp}.txt", t, direction, speed, status)
        )
        e, n = _components(speed, direction)
        times.append(t.astype("datetime64[ns]"))
        easts.append(e)
        norths.append(n)
    out.time = np.concatenate(times)
    out.east, out.north = np.concatenate(easts), np.concatenate(norths)
    return out
