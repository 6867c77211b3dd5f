"""Gill WindSonic data in a Campbell Scientific TOA5 table (the logger path).

The TOA5 container is :mod:`~windval.io.ground.campbell_toa5`; this module maps its
columns to the WindSonic's roles (options or descriptor, else one unambiguous guess),
converts speed units and builds the dataset with
:func:`~windval.io.ground.gill_dataset.build_gill_dataset`. Logger time stamps have no
zone (``utc_offset`` required) and mark the end of the logger's interval.
"""

from __future__ import annotations

import os
import re
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from windval.errors import ConfigError, DataError
from windval.io.common import (
    nothing_left,
    resolve_utc_offset,
)
from windval.io.ground.campbell_toa5 import (
    toa5_header,
    toa5_numbers,
    toa5_rows,
    toa5_status,
    toa5_times,
)
from windval.io.ground.gill_dataset import GillWind, build_gill_dataset, drop_masked, wrap360
from windval.io.ground.gill_settings import UNIT_TO_M_S, GillConfig
from windval.io.report import ReadReport

__all__ = ["read_gill_toa5"]


_UNIT_WORDS: dict[str, str] = {
    "m/s": "M",
    "ms-1": "M",
    "m s-1": "M",
    "m/sec": "M",
    "meters/second": "M",
    "metres/second": "M",
    "mps": "M",
    "knots": "N",
    "knot": "N",
    "kts": "N",
    "kn": "N",
    "mph": "P",
    "miles/hour": "P",
    "km/h": "K",
    "kph": "K",
    "kmh": "K",
    "km/hr": "K",
    "ft/min": "F",
    "fpm": "F",
    "feet/minute": "F",
}


def _toa5_columns(names: Sequence[str], cfg: GillConfig) -> dict[str, str | None]:
    """Resolve the TOA5 column roles (options/descriptor, else one unambiguous guess)."""
    cols = dict(cfg.columns)
    cols["time_column"] = cols["time_column"] or "TIMESTAMP"
    if (cols["u_column"] is None) != (cols["v_column"] is None):
        raise ConfigError("give both u_column and v_column, or neither")
    if cols["u_column"] and (cols["speed_column"] or cols["direction_column"]):
        raise ConfigError("give either speed_column and direction_column, or u_column and v_column")
    if not cols["u_column"] and not (cols["speed_column"] and cols["direction_column"]):
        guesses = {
            "speed_column": [n for n in names if re.search(r"(?i)speed|spd|^ws", n)],
            "direction_column": [n for n in names if re.search(r"(?i)dir|^wd", n)],
        }
        for key, found in guesses.items():
            if cols[key] is None:
                if len(found) != 1:
                    raise ConfigError(
                        f"TOA5 table: cannot tell which column is the wind {key.split('_')[0]}; "
                        f"give speed_column and direction_column (or u_column and v_column); "
                        f"columns: {', '.join(names)}"
                    )
                cols[key] = found[0]
    for key, name in cols.items():
        if name is not None and name not in names:
            raise ConfigError(
                f"{key} {name!r} is not a column of this TOA5 table; columns: {', '.join(names)}"
            )
    return cols


def _unit_code(text: str | None) -> str | None:
    """Gill unit code (M, N, P, K, F, S) of a code or a units text like ``m/s``."""
    if text is None:
        return None
    t = text.strip()
    if t.upper() in UNIT_TO_M_S:
        return t.upper()
    return _UNIT_WORDS.get(t.lower())


def _toa5_factor(
    cfg: GillConfig, units: str, column: str, report: ReadReport, path: str | os.PathLike[str]
) -> float:
    """Factor to m s-1 of a TOA5 speed column (option, else the units row, else m/s)."""
    code = _unit_code(cfg.speed_units) or _unit_code(units)
    if code is None:
        if units.strip() or cfg.speed_units:
            raise DataError(
                f"unknown speed units {cfg.speed_units or units.strip()!r} of column "
                f"{column!r}; give speed_units (M, N, P, K or F)",
                path=path,
                line=3,
            )
        report.notes.append(f"no units for column {column}: m s-1 assumed (option speed_units)")
        code = "M"
    return UNIT_TO_M_S[code]


def _toa5_wind(
    column: Any, factor: Any, report: ReadReport, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Speed, direction, U, V (m s-1, deg) and the UV mask of a TOA5 table.

    ``column(role)`` gives a column's numbers (None when unmapped), ``factor(role)`` its
    factor to m s-1.
    """
    u = column("u_column")
    if u is not None:
        fu = factor("u_column")
        u_gill, v_gill = u * fu, column("v_column") * fu
        return np.hypot(u_gill, v_gill), np.full(n, np.nan), u_gill, v_gill, np.ones(n, bool)
    speed = column("speed_column") * factor("speed_column")
    direction = column("direction_column")
    with np.errstate(invalid="ignore"):
        outside = (direction < 0) | (direction > 360)
    if outside.any():
        report.notes.append(f"{int(outside.sum())} directions outside 0-360 deg set to NaN")
    direction = np.where(outside, np.nan, wrap360(direction))
    return speed, direction, np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, bool)


def read_gill_toa5(
    data: bytes, cfg: GillConfig, report: ReadReport, path: str | os.PathLike[str]
) -> xr.Dataset:
    """Read a Campbell TOA5 table holding WindSonic data."""
    lines = data.decode("latin-1").lstrip("\ufeff\xef\xbb\xbf").splitlines()
    _info, names, units, processing = toa5_header(lines, path)
    cols = _toa5_columns(names, cfg)
    offset = resolve_utc_offset(
        cfg.utc_offset, cfg.reader, path, required=True, what="Campbell TOA5 logger time stamps"
    )
    columns, line = toa5_rows(lines, len(names), report)
    if not columns:
        raise nothing_left(path, report, "TOA5 records")
    where = {role: names.index(name) for role, name in cols.items() if name is not None}
    time_ns, keep = toa5_times(columns[where["time_column"]], float(offset))  # type: ignore[arg-type]
    drop_masked(report, "invalid logger time stamp", ~keep, line)
    if not keep.any():
        raise nothing_left(path, report, "TOA5 records")
    missing = {m.upper() for m in cfg.toa5_missing}
    unparsed = Counter[str]()

    def column(role: str) -> np.ndarray | None:
        if role not in where:
            return None
        values, bad = toa5_numbers(columns[where[role]], missing)
        unparsed[role] += bad
        return values

    def factor(role: str) -> float:
        return _toa5_factor(cfg, units[where[role]], str(cols[role]), report, path)

    n = line.size
    speed, dir_instr, u_gill, v_gill, uv = _toa5_wind(column, factor, report, n)
    if sum(unparsed.values()):
        report.notes.append(f"{sum(unparsed.values())} TOA5 values not numeric: set to NaN")
    status, status_bad = None, np.zeros(n, bool)
    if "status_column" in where:
        status = np.array(
            [toa5_status(v, missing) for v in columns[where["status_column"]]], object
        )
        status_bad = np.array([v not in cfg.ok_statuses and v != "" for v in status], bool)
    with np.errstate(invalid="ignore"):
        dir_missing = ~uv & np.isnan(dir_instr) & np.isfinite(speed) & (speed < cfg.low_wind_m_s)
    mapped = ", ".join(
        f"{role} {names[i]} ({processing[i] or 'no processing'})" for role, i in where.items()
    )
    report.notes.extend(
        [f"TOA5 columns: {mapped}", "time stamps mark the end of the logger interval"]
    )
    k = int(keep.sum())
    w = GillWind(
        line=line[keep],
        time_ns=time_ns[keep],
        speed=speed[keep],
        dir_instr=dir_instr[keep],
        u_gill=u_gill[keep],
        v_gill=v_gill[keep],
        uv=uv[keep],
        status=None if status is None else status[keep],
        status_bad=status_bad[keep],
        void=np.zeros(k, bool),
        padded=np.zeros(k, bool),
        dir_missing=dir_missing[keep],
        dir_held=np.zeros(k, bool),
        time_comment="Campbell logger time stamp converted to UTC: end of the logger's interval",
    )
    return build_gill_dataset(w, cfg, report, path, f"Campbell TOA5 logger clock UTC{offset:+g} h")
