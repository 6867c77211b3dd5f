"""Reader of the ASC MiniSoDAR real-time ASCII record.

The record (``STATION MM/DD/YYYY hh:mm:ss TO ...``, a ``HT SPD DIR ...`` column header,
one row per gate, fills 99.99/9999) is read by :func:`read_asc_minisodar` into an
:class:`xarray.Dataset` on ``(time, height)`` following the windval data contract.
"""

from __future__ import annotations

import datetime as _dt
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.config.instruments import InstrumentDescriptor
from windval.errors import ConfigError
from windval.io.common import (
    NS_YEARS,
    check_options,
    from_direction,
    nothing_left,
    read_bytes,
    resolve_utc_offset,
    sort_and_dedupe_time,
    text_lines,
)
from windval.io.ground.asc_common import (
    PRIMARY_WINDS,
    constant,
    descriptor_reader,
    flag_option,
    flagged_records,
    instrument_text,
    interval_text,
    load,
    offset_text,
    printable,
    qc_number,
    strict_number,
    to_utc,
    union_heights,
)
from windval.io.reader import Reader
from windval.io.report import ReadReport

__all__ = ["READER", "MINISODAR_FORMAT", "read_asc_minisodar", "sniff_asc_minisodar"]


MINISODAR_FORMAT = "asc_minisodar"


_MINI_OPTIONS = {"utc_offset", "include_raw"}


_MINI_DESC_READER = {"utc_offset_h", "include_raw", "fill_values"}


_DEFAULT_FILLS = (99.99, 9999.0)


_MINI_PERIOD = re.compile(
    r"^\s*(?:(?P<station>\S+)\s+)?"
    r"(?P<d0>\d{2}/\d{2}/\d{4})\s+(?P<t0>\d{2}:\d{2}:\d{2})\s+TO\s+"
    r"(?P<d1>\d{2}/\d{2}/\d{4})\s+(?P<t1>\d{2}:\d{2}:\d{2})(?P<rest>.*)$"
)


_MINI_CONFIG: dict[str, re.Pattern[str]] = {
    "components": re.compile(r"(\d+)\s+COMPONENT"),
    "n_heights": re.compile(r"(\d+)\s*HTS"),
    "zenith": re.compile(r"ZENITH\s+(\d+(?:\.\d+)?)-(\d+(?:\.\d+)?)"),
    "ara": re.compile(r"ARA\s+(-?\d+(?:\.\d+)?)"),
    "sepang": re.compile(r"SEPANG\s+(-?\d+(?:\.\d+)?)"),
    "mxht": re.compile(r"MXHT\s+(-?\d+(?:\.\d+)?)"),
    "unoise": re.compile(r"UNOISE\s+(-?\d+(?:\.\d+)?)"),
    "vnoise": re.compile(r"VNOISE\s+(-?\d+(?:\.\d+)?)"),
    "wnoise": re.compile(r"WNOISE\s+(-?\d+(?:\.\d+)?)"),
    "battv": re.compile(r"BATTV:\s*(-?\d+(?:\.\d+)?)"),
    "tempc": re.compile(r"TEMPC:\s*(-?\d+(?:\.\d+)?)"),
    "antenna": re.compile(r"ANTENNA STATUS:\s*(\S+)"),
    "ac": re.compile(r"AC STATUS:\s*(\S+)"),
}


# Column name -> variable (CF attributes in contract/variables/ground.yaml; an unknown column
# C becomes column_<c> of the catalogue family "column_{token}").
_MINI_COLUMNS: dict[str, str] = {
    "SPD": "wind_speed",
    "DIR": "wind_from_direction",
    "W": "upward_air_velocity",
    "SDW": "sigma_w",
    "IW": "intensity_w",
    "GSPD": "wind_speed_of_gust",
    "GDIR": "wind_gust_from_direction",
    "U": "u_antenna",
    "SDU": "sigma_u_antenna",
    "NU": "n_accepted_u",
    "IU": "intensity_u",
    "SNRU": "snr_u",
    "V": "v_antenna",
    "SDV": "sigma_v_antenna",
    "NV": "n_accepted_v",
    "IV": "intensity_v",
    "SNRV": "snr_v",
    "NW": "n_accepted_w",
    "SNRW": "snr_w",
    "SDW5": "sigma_w_5min",
    "SDW10": "sigma_w_10min",
}
#: Catalogue fields of the columns whose long name names the file's label.
_MINI_FIELDS: dict[str, dict[str, str]] = {
    "SDW": {"tag": "SDW"},
}


_MINI_RAW = {"u_antenna", "v_antenna"}


_TOKEN_SAFE = re.compile(r"[^A-Za-z0-9_]")


@dataclass
class _MiniRecord:
    """One parsed MiniSoDAR record (times local, values per gate)."""

    line: int
    station: str
    start: np.datetime64
    end: np.datetime64
    rest: str
    config: str
    meta: dict[str, Any]
    heights: np.ndarray
    columns: dict[str, np.ndarray]
    damaged: np.ndarray  # bool per gate: the row was unreadable (values NaN)


def _mini_stamp(date: str, clock: str) -> np.datetime64 | None:
    try:
        month, day, year = (int(x) for x in date.split("/"))
        hh, mm, ss = (int(x) for x in clock.split(":"))
        if not NS_YEARS[0] <= year <= NS_YEARS[1]:  # e.g. 9999: would wrap in datetime64[ns]
            return None
        return np.datetime64(_dt.datetime(year, month, day, hh, mm, ss), "s")
    except ValueError:
        return None


def _mini_meta(text: str) -> dict[str, Any]:
    meta: dict[str, Any] = {}
    for key, pattern in _MINI_CONFIG.items():
        m = pattern.search(text)
        if m is None:
            continue
        if key in ("antenna", "ac"):
            meta[key] = printable(m.group(1))
        elif key == "zenith":
            meta[key] = (float(m.group(1)), float(m.group(2)))
        else:
            value = strict_number(m.group(1))
            if value is not None:
                meta[key] = value
    return meta


def _column_spans(header: str, names: list[str]) -> list[tuple[int, int]] | None:
    """Field spans from a right-aligned column header: field i ends where name i ends."""
    ends, pos = [], 0
    for name in names:
        start = header.find(name, pos)
        if start < 0:
            return None
        pos = start + len(name)
        ends.append(pos)
    return [(0 if i == 0 else ends[i - 1], ends[i]) for i in range(len(ends))]


def _mini_row(line: str, spans: list[tuple[int, int]] | None, n: int) -> list[float] | None:
    """Parse one gate row by the header's column spans, or by whitespace if that fails."""
    if spans is not None and len(line.rstrip()) <= spans[-1][1]:
        fields = [line[a:b] for a, b in spans]
        values = [strict_number(f) for f in fields]
        if all(v is not None for v in values):
            return [float(v) for v in values if v is not None]
    tokens = line.split()
    if len(tokens) != n:
        return None
    values = [strict_number(t) for t in tokens]
    if any(v is None for v in values):
        return None
    return [float(v) for v in values if v is not None]


def _parse_mini_record(
    lines: Sequence[str], start: int, stop: int, m: re.Match[str], report: ReadReport
) -> _MiniRecord | None:
    """Parse the lines ``[start, stop)`` of one record; None when unusable."""
    t0 = _mini_stamp(m.group("d0"), m.group("t0"))
    t1 = _mini_stamp(m.group("d1"), m.group("t1"))
    if t0 is None or t1 is None or t1 < t0:
        report.drop("record with an invalid averaging period", start + 1)
        return None
    head_at = None
    for i in range(start + 1, stop):
        tokens = lines[i].split()
        if tokens[:1] == ["HT"] and len(tokens) > 1:
            head_at = i
            break
    if head_at is None:
        report.drop("record without the HT column header line", start + 1)
        return None
    names = lines[head_at].split()
    if len(set(names)) != len(names):
        report.drop("record with repeated column names", head_at + 1)
        return None
    between = [lines[i] for i in range(start + 1, head_at)]
    meta = _mini_meta(" ".join(between))
    config = next((b.strip() for b in between if "COMPONENT" not in b and b.strip()), "")
    spans = _column_spans(lines[head_at], names)
    rows: list[list[float]] = []
    damaged: list[int] = []  # indexes into rows (the first entries hold the heights)
    unreadable: list[int] = []  # 0-based lines of rows whose height is unreadable too
    for i in range(head_at + 1, stop):
        line = lines[i]
        if not line.strip():
            continue
        row = _mini_row(line, spans, len(names))
        if row is None:
            height = _gate_height(line, spans)
            if height is not None and any(r[0] == height for r in rows):
                report.drop("repeated gate height in a record (first kept)", i + 1)
                continue
            if height is None:
                unreadable.append(i)
                rows.append([np.nan] * len(names))
            else:
                rows.append([height] + [np.nan] * (len(names) - 1))
            damaged.append(len(rows) - 1)
            continue
        if any(r[0] == row[0] for r in rows):
            report.drop("repeated gate height in a record (first kept)", i + 1)
            continue
        rows.append(row)
    _infer_heights(rows, damaged, unreadable, report)
    keep = [k for k, r in enumerate(rows) if np.isfinite(r[0])]
    bad = np.isin(keep, damaged)
    rows = [rows[k] for k in keep]
    if bad.any():
        report.notes.append(
            f"unreadable gate row(s) in the record at line {start + 1}: height kept, values NaN, "
            "flagged gate_row_unreadable"
        )
    declared = meta.get("n_heights")
    if declared is not None and len(rows) < declared:
        missing = int(declared) - len(rows)
        report.drop("gate rows missing (fewer than the record's nnHTS)", start + 1, count=missing)
    if not rows or bad.all():
        report.drop("record without readable gate rows", start + 1)
        return None
    table = np.array(rows, dtype=np.float64)
    order = np.argsort(table[:, 0])
    table, bad = table[order], bad[order]
    columns = {name: table[:, k] for k, name in enumerate(names) if name != "HT"}
    return _MiniRecord(
        line=start + 1,
        station=printable(m.group("station") or ""),
        start=t0,
        end=t1,
        rest=printable(m.group("rest").strip()),
        config=printable(config),
        meta=meta,
        heights=table[:, 0],
        columns=columns,
        damaged=bad,
    )


def _gate_height(line: str, spans: list[tuple[int, int]] | None) -> float | None:
    """The height (HT, first field) of a gate row whose other fields are unreadable."""
    field = line[spans[0][0] : spans[0][1]] if spans is not None else ""
    tokens = line.split()
    for text in (field, tokens[0] if tokens else ""):
        value = strict_number(text.strip()) if text.strip() else None
        if value is not None and np.isfinite(value) and value > 0:
            return float(value)
    return None


def _infer_heights(
    rows: list[list[float]], damaged: list[int], unreadable: list[int], report: ReadReport
) -> None:
    """Give rows with an unreadable height the one between their neighbours (in place).

    Only on an evenly spaced gate table: the row's neighbours must be readable and their
    heights two steps apart; otherwise the row is dropped and counted.
    """
    heights = np.array([r[0] for r in rows])
    ok = np.isfinite(heights)
    steps = np.unique(np.abs(np.diff(heights[ok]))) if ok.sum() > 1 else np.zeros(0)
    step = float(steps.min()) if steps.size else np.nan
    for line, k in zip(
        unreadable, [d for d in damaged if not np.isfinite(rows[d][0])], strict=True
    ):
        prev = rows[k - 1][0] if k > 0 else np.nan
        nxt = rows[k + 1][0] if k + 1 < len(rows) else np.nan
        if np.isfinite(prev) and np.isfinite(nxt) and np.isclose(abs(prev - nxt), 2 * step):
            rows[k][0] = (prev + nxt) / 2.0
        else:
            report.drop("gate row with an unreadable height", line + 1)


def _scan_mini(lines: Sequence[str], report: ReadReport) -> list[_MiniRecord]:
    starts = []
    for i, line in enumerate(lines):
        if "TO" in line:
            m = _MINI_PERIOD.match(line)
            if m is not None:
                starts.append((i, m))
    if starts:
        stray = sum(1 for line in lines[: starts[0][0]] if line.strip())
        if stray:
            report.drop("line before the first record header", 1, count=stray)
    records = []
    for k, (i, m) in enumerate(starts):
        stop = starts[k + 1][0] if k + 1 < len(starts) else len(lines)
        rec = _parse_mini_record(lines, i, stop, m, report)
        if rec is not None:
            records.append(rec)
    return records


def _fill_values(dreader: Mapping[str, Any]) -> tuple[float, ...]:
    fills = dreader.get("fill_values", _DEFAULT_FILLS)
    if fills is None:
        return ()
    if isinstance(fills, int | float) and not isinstance(fills, bool):
        fills = [fills]
    if not isinstance(fills, list | tuple) or not all(
        isinstance(f, int | float) and not isinstance(f, bool) for f in fills
    ):
        raise ConfigError("reader.fill_values must be a number or a list of numbers")
    return tuple(float(f) for f in fills)


def read_asc_minisodar(
    path: str | os.PathLike[str],
    *,
    descriptor: InstrumentDescriptor | str | os.PathLike[str] | None = None,
    **options: Any,
) -> xr.Dataset:
    """Read an ASC MiniSoDAR real-time ASCII record file (one or more records).

    Parameters
    ----------
    path : path-like
        The file.
    descriptor : InstrumentDescriptor or str or path-like, optional
        Instrument descriptor (e.g. ``"asc-minisodar"``). Used:
        ``reader.utc_offset_h`` (hours), ``reader.fill_values`` (default
        ``[99.99, 9999]``), ``reader.include_raw`` and ``qc.snr_min`` (SNR as
        reported, no unit; no SNR test when null).
    **options
        ``utc_offset`` : float or str
            Hours, local = UTC + offset; required here or in the descriptor
            because the file carries no time zone.
        ``include_raw`` : bool, default True
            Keep the antenna-frame components ``u_antenna``, ``v_antenna``.

    Returns
    -------
    xarray.Dataset
        On ``(time, height)``; ``time`` is the end of the averaging period, with
        ``time_bounds``. Variables: ``wind_speed``, ``wind_from_direction``,
        ``eastward_wind``, ``northward_wind`` (rotated by ARA),
        ``upward_air_velocity``, gusts, sigmas, counts, intensities (mV), SNRs,
        noise levels (mV), enclosure temperature, battery voltage, status.

    Raises
    ------
    windval.errors.WindvalError
        ``DataError`` when no UTC offset is known or no record is usable.
    """
    check_options(options, _MINI_OPTIONS, MINISODAR_FORMAT)
    desc = load(descriptor)
    dreader = descriptor_reader(desc, _MINI_DESC_READER)
    include_raw = flag_option(
        options.get("include_raw", dreader.get("include_raw", True)), "include_raw"
    )
    fills = _fill_values(dreader)
    snr_min = qc_number(desc, "snr_min")
    report = ReadReport(path=os.fspath(path), format=MINISODAR_FORMAT)
    lines = text_lines(read_bytes(path))
    records = _scan_mini(lines, report)
    if not records:
        raise nothing_left(path, report, "ASC MiniSoDAR records")
    offset = resolve_utc_offset(
        options.get("utc_offset"),
        dreader,
        path,
        required=True,
        what="ASC MiniSoDAR real-time time stamps",
    )
    assert offset is not None  # required=True raises otherwise
    ds = _mini_dataset(records, offset, fills, include_raw, report)
    _mini_qc(ds, snr_min)
    _damaged_rows_qc(ds, records)
    ds = sort_and_dedupe_time(ds, report)
    report.records_read = int(ds.sizes["time"])
    report.records_flagged = flagged_records(ds)
    _mini_notes(records, fills, report)
    name = Path(path).name
    versions = sorted({r.rest.split()[0] for r in records if r.rest.split()})
    instrument = instrument_text(desc, "ASC MiniSoDAR")
    stations = sorted({r.station for r in records if r.station})
    ds.attrs = contract.global_attrs(
        title=f"{instrument} wind profiles from {name}",
        source=f"{instrument}, real-time ASCII record, software {', '.join(versions) or 'unknown'}",
        raw_files=[name],
        history=(
            f"read {name} as {MINISODAR_FORMAT} with windval.io.asc_sodar; local time stamps "
            f"converted to UTC with utc_offset {offset:g} h ({offset_text(offset)}); fills "
            f"{', '.join(f'{f:g}' for f in fills) or 'none'} -> NaN; antenna-frame U, V "
            "rotated by ARA to eastward/northward"
        ),
        featureType="timeSeriesProfile",
        instrument=desc.id if desc else "asc-minisodar",
        station=", ".join(stations) or "unknown",
    )
    ds = contract.station_layout(
        ds,
        "timeSeriesProfile",
        station_id=", ".join(stations) or (desc.id if desc else "asc-minisodar"),
        site=desc.site if desc else None,
    )
    report.apply(ds)
    return ds


def _mini_dataset(
    records: Sequence[_MiniRecord],
    offset: float,
    fills: Sequence[float],
    include_raw: bool,
    report: ReadReport,
) -> xr.Dataset:
    grid = union_heights([r.heights for r in records])
    n_t, n_h = len(records), grid.size
    names: list[str] = []
    for r in records:
        names.extend(c for c in r.columns if c not in names)
    arrays = {c: np.full((n_t, n_h), np.nan) for c in names}
    for i, r in enumerate(records):
        cols = np.searchsorted(grid, r.heights)
        for c, values in r.columns.items():
            arrays[c][i, cols] = values
    for arr in arrays.values():
        for f in fills:
            arr[np.isclose(arr, f, rtol=0.0, atol=1e-9)] = np.nan
    for c in ("DIR", "GDIR"):
        if c in arrays:
            arrays[c] = from_direction(arrays[c], report, f"column {c}")
    start = to_utc(np.array([r.start for r in records]), np.full(n_t, offset))
    end = to_utc(np.array([r.end for r in records]), np.full(n_t, offset))
    period = constant((end - start).astype("timedelta64[s]").astype(np.float64))
    cell = interval_text(period)
    th = ("time", "height")
    variables: dict[str, xr.Variable] = {}
    for c in names:
        name = _MINI_COLUMNS.get(c, f"column_{_TOKEN_SAFE.sub('_', c).lower()}")
        if name in _MINI_RAW and not include_raw:
            continue
        fields = _MINI_FIELDS.get(c, {"column": c} if c not in _MINI_COLUMNS else {})
        attrs = contract.cf_attrs(name, **fields)
        attrs["comment"] = f"column {c}; fill values in the file -> NaN"
        attrs["cell_methods"] = (
            cell.replace("mean", "standard_deviation") if name.startswith("sigma") else cell
        )
        if name in ("wind_speed_of_gust", "wind_gust_from_direction"):
            attrs["cell_methods"] = cell.replace("mean", "maximum")
        if name.startswith("n_accepted"):
            attrs["cell_methods"] = cell.replace("mean", "sum")
        variables[name] = xr.Variable(th, arrays[c], attrs=attrs)
    ara = np.array([r.meta.get("ara", np.nan) for r in records])
    if "U" in arrays and "V" in arrays:
        east, north = _rotate(arrays["U"], arrays["V"], ara)
        for name, values in (("eastward_wind", east), ("northward_wind", north)):
            attrs = contract.cf_attrs(name)
            attrs["comment"] = (
                "antenna-frame U, V rotated by the antenna rotation angle ARA: "
                "east = U cos(ARA) + V sin(ARA), north = V cos(ARA) - U sin(ARA)"
            )
            attrs["cell_methods"] = cell
            variables[name] = xr.Variable(th, values, attrs=attrs)
    variables.update(_mini_record_variables(records, ara))
    bounds = np.stack([start, end], axis=1).astype("datetime64[ns]")
    variables["time_bounds"] = xr.Variable(("time", "nv"), contract.to_utc_datetime64(bounds))
    coords = {
        "time": contract.time_coord(
            end,
            bounds="time_bounds",
            comment=(
                "end of the averaging period 'MM/DD/YYYY hh:mm:ss TO MM/DD/YYYY hh:mm:ss' "
                f"(local clock, converted to UTC with utc_offset {offset:g} h); "
                "time_bounds holds start and end"
            ),
        ),
        "height": contract.height_coord(grid, comment="gate heights from the HT column"),
    }
    return xr.Dataset(variables, coords=coords)


def _rotate(u: np.ndarray, v: np.ndarray, ara_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate antenna-frame (U, V) to (east, north) by ARA (degrees, clockwise).

    The record's direction is ``atan2(-U, -V) + ARA``, so the antenna V axis
    points ARA degrees clockwise from north.

    Parameters
    ----------
    u, v : numpy.ndarray
        Antenna-frame components (m s-1), ``(time, height)``.
    ara_deg : numpy.ndarray
        Antenna rotation angle per time (degree).

    Returns
    -------
    east, north : numpy.ndarray
        m s-1.
    """
    a = np.deg2rad(ara_deg)[:, None]
    east = u * np.cos(a) + v * np.sin(a)
    north = v * np.cos(a) - u * np.sin(a)
    return east, north


def _mini_record_variables(
    records: Sequence[_MiniRecord], ara: np.ndarray
) -> dict[str, xr.Variable]:
    def num(key: str) -> np.ndarray:
        return np.array([float(r.meta.get(key, np.nan)) for r in records])

    zen = np.array([r.meta.get("zenith", (np.nan, np.nan)) for r in records], dtype=np.float64)

    def var(
        name: str, dims: str | tuple[str, ...], values: np.ndarray, **fields: str
    ) -> xr.Variable:
        return xr.Variable(dims, values, contract.cf_attrs(name, **fields))

    def text(key: str) -> np.ndarray:
        return np.array([r.meta.get(key, "") for r in records], dtype=str)

    out = {
        "antenna_rotation_angle": var("antenna_rotation_angle", "time", ara),
        "beam_zenith": var(
            "beam_zenith", ("tilted_beam", "time"), zen.T, tag="ZENITH a-b, the two tilted beams"
        ),
        "beam_separation_angle": var("beam_separation_angle", "time", num("sepang")),
        "mixing_height": var("mixing_height", "time", num("mxht")),
        "noise_u": var("noise_u", "time", num("unoise")),
        "noise_v": var("noise_v", "time", num("vnoise")),
        "noise_w": var("noise_w", "time", num("wnoise")),
        "enclosure_temperature": var("enclosure_temperature", "time", num("tempc")),
        "battery_voltage": var("battery_voltage", "time", num("battv")),
        "antenna_status": var("antenna_status", "time", text("antenna")),
        "ac_status": var("ac_status", "time", text("ac")),
        "record_header": var("record_header", "time", np.array([r.rest for r in records], str)),
        "configuration": var("configuration", "time", np.array([r.config for r in records], str)),
    }
    return out


def _mini_qc(ds: xr.Dataset, snr_min: float | None) -> None:
    """Optional SNR test (descriptor ``qc.snr_min``, SNR as reported)."""
    if snr_min is None:
        return
    low_h = None
    if "snr_u" in ds and "snr_v" in ds:
        low_h = (ds["snr_u"].values < snr_min) | (ds["snr_v"].values < snr_min)
    low_v = ds["snr_w"].values < snr_min if "snr_w" in ds else None
    text = f"SNR as reported below the descriptor's qc.snr_min ({snr_min:g})"
    for name, low in (
        ("wind_speed", low_h),
        ("wind_from_direction", low_h),
        ("eastward_wind", low_h),
        ("northward_wind", low_h),
        ("upward_air_velocity", low_v),
    ):
        if name in ds and low is not None:
            used = {"fail_snr_min": snr_min}
            contract.add_qc(ds, name, {"snr_below_threshold": (low, text, used)})


def _damaged_rows_qc(ds: xr.Dataset, records: Sequence[_MiniRecord]) -> None:
    """Flag the gates whose row was unreadable (kept on the height axis, values NaN)."""
    if not any(r.damaged.any() for r in records):
        return
    grid = ds["height"].values
    mask = np.zeros((len(records), grid.size), bool)
    for i, r in enumerate(records):
        mask[i, np.searchsorted(grid, r.heights[r.damaged])] = True
    text = "the gate row of this record was unreadable in the file: values NaN"
    for name in PRIMARY_WINDS:
        if name in ds:
            contract.add_qc(ds, name, {"gate_row_unreadable": (mask, text)})


def _mini_notes(records: Sequence[_MiniRecord], fills: Sequence[float], report: ReadReport) -> None:
    if any("ara" not in r.meta for r in records):
        report.notes.append("ARA missing in some records: eastward/northward wind NaN there")
    report.notes.append("fill values " + (", ".join(f"{f:g}" for f in fills) or "none") + " -> NaN")
    report.notes.append("time is the end of the averaging period; time_bounds holds the period")


_SNIFF_MINI_PERIOD = re.compile(
    rb"(?m)^\s*\S*\s*\d{2}/\d{2}/\d{4} \d{2}:\d{2}:\d{2} TO \d{2}/\d{2}/\d{4} \d{2}:\d{2}:\d{2}"
)


_SNIFF_MINI_HEAD = re.compile(rb"(?m)^\s*HT\s+SPD\s+DIR\b")


def sniff_asc_minisodar(head: bytes, path: str) -> int:
    """Score the first bytes of a file as an ASC MiniSoDAR real-time record.

    Parameters
    ----------
    head : bytes
    path : str
        Unused.

    Returns
    -------
    int
        90 with both the ``MM/DD/YYYY hh:mm:ss TO ...`` line and the
        ``HT SPD DIR`` header, 40 with only one of them, 0 otherwise.
    """
    period = _SNIFF_MINI_PERIOD.search(head) is not None
    columns = _SNIFF_MINI_HEAD.search(head) is not None
    if period and columns:
        return 90
    return 40 if period or columns else 0


READER = Reader(
    name=MINISODAR_FORMAT,
    description="ASC MiniSoDAR real-time ASCII record (HT SPD DIR W ... columns)",
    sniff=sniff_asc_minisodar,
    read=read_asc_minisodar,
    instrument="asc-minisodar",
    extensions=(".txt", ".raw"),
    options={
        "utc_offset": "hours, local = UTC + offset (required: the file has no zone)",
        "include_raw": "keep the antenna-frame U, V components (default true)",
    },
)
