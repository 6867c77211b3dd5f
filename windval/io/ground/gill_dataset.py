"""Gill WindSonic records -> the CF dataset, shared by the message and TOA5 paths.

:class:`GillWind` holds decoded wind records in m s-1 and degrees;
:func:`build_gill_dataset` turns them into earth-frame components (UV polarity, North
offset), QC flags, the read report and the global attributes.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.io.common import (
    sort_and_dedupe_time,
)
from windval.io.ground.gill_settings import UV_POLARITIES, GillConfig
from windval.io.report import ReadReport

__all__ = ["GillWind", "build_gill_dataset", "drop_masked", "wrap360"]


def drop_masked(report: ReadReport, reason: str, mask: np.ndarray, lines: np.ndarray) -> None:
    """Count the records under ``mask`` as dropped for ``reason`` (first line kept)."""
    if mask.any():
        report.drop(reason, line=int(lines[mask].min()), count=int(mask.sum()))


@dataclass
class GillWind:
    """Decoded wind records ready for the dataset."""

    line: np.ndarray
    time_ns: np.ndarray
    speed: np.ndarray  # m/s
    dir_instr: np.ndarray  # deg from, relative to the North marker (polar/NMEA)
    u_gill: np.ndarray  # m/s (UV records; NaN otherwise)
    v_gill: np.ndarray
    uv: np.ndarray  # bool
    status: np.ndarray | None  # object array of str
    status_bad: np.ndarray
    void: np.ndarray
    padded: np.ndarray
    dir_missing: np.ndarray
    dir_held: np.ndarray
    time_comment: str


def wrap360(deg: np.ndarray) -> np.ndarray:
    """Angles in [0, 360) (NaN kept)."""
    out = deg - 360.0 * np.floor(deg / 360.0)
    return np.where(out >= 360.0, out - 360.0, out)


def _instrument_frame(
    w: GillWind, cfg: GillConfig, mask: np.ndarray | None, uv: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Northward, eastward components and direction (deg) relative to the North marker."""

    def sel(a: np.ndarray) -> np.ndarray:
        return a if mask is None else a[mask]

    speed = sel(w.speed)
    if uv:
        s_u, s_v = UV_POLARITIES[cfg.uv_polarity]
        north, east = -s_u * sel(w.u_gill), -s_v * sel(w.v_gill)
        direction = np.where(speed > 0, np.degrees(np.arctan2(-east, -north)), np.nan)
        return north, east, direction
    direction = sel(w.dir_instr)
    north, east = contract.wind_components(speed, direction)
    return north, east, direction


def _components(w: GillWind, cfg: GillConfig) -> dict[str, np.ndarray]:
    """Earth-frame components, speed and direction (met convention, [0, 360))."""
    n = w.speed.size
    with np.errstate(invalid="ignore"):
        if w.uv.all() or not w.uv.any():
            north, east, direction = _instrument_frame(w, cfg, None, bool(w.uv.any()))
        else:
            north, east, direction = np.empty(n), np.empty(n), np.empty(n)
            for flag in (True, False):
                mask = w.uv == flag
                north[mask], east[mask], direction[mask] = _instrument_frame(w, cfg, mask, flag)
        direction = wrap360(direction + cfg.north_offset_deg)
        if cfg.north_offset_deg:
            off = math.radians(cfg.north_offset_deg)
            east, north = (
                east * math.cos(off) + north * math.sin(off),
                -east * math.sin(off) + north * math.cos(off),
            )
        calm = w.uv & (w.speed == 0)
    return {
        "eastward_wind": east + 0.0,
        "northward_wind": north + 0.0,
        "wind_speed": w.speed,
        "wind_from_direction": direction,
        "calm": calm,
    }


_QC_TEXT = {
    "sensor_status_not_ok": "status code other than the OK codes (00, A): axis failure (01, 02, "
    "04), memory checksum (08, 09), maximum gain (10) or NMEA void",
    "nmea_void": "NMEA status V (data void)",
    "error_padding": "value padded with 9s by the sensor on error (fixed-field mode); set to NaN",
    "direction_missing_low_wind": "direction field empty while a speed is given (CSV mode below "
    "the minimum direction velocity K); direction and components NaN",
    "direction_held_low_wind": "direction given with a speed below the minimum direction velocity: "
    "the sensor repeats the last valid direction (fixed-field mode)",
    "direction_undefined_calm": "UV components both zero: direction undefined (NaN)",
}


def _qc_tests(
    names: Sequence[str], masks: Mapping[str, np.ndarray]
) -> dict[str, tuple[np.ndarray, str]]:
    """``contract.add_qc`` tests for the given meanings."""
    return {name: (masks[name], _QC_TEXT[name]) for name in names}


def build_gill_dataset(
    w: GillWind, cfg: GillConfig, report: ReadReport, path: str | os.PathLike[str], how: str
) -> xr.Dataset:
    """Assemble the dataset, its QC, the report and the global attributes."""
    comp = _components(w, cfg)
    polarity_note = (
        f"sign convention {cfg.uv_polarity} (+U = wind from "
        f"{'north' if UV_POLARITIES[cfg.uv_polarity][0] > 0 else 'south'}, +V = wind from "
        f"{'east' if UV_POLARITIES[cfg.uv_polarity][1] > 0 else 'west'})"
    )
    north = (
        "relative to the sensor's North marker plus north_offset_deg = "
        f"{cfg.north_offset_deg:g} deg"
    )
    data_vars: dict[str, Any] = {
        "eastward_wind": (
            "time",
            comp["eastward_wind"],
            contract.cf_attrs("eastward_wind", comment=north),
        ),
        "northward_wind": (
            "time",
            comp["northward_wind"],
            contract.cf_attrs("northward_wind", comment=north),
        ),
        "wind_speed": (
            "time",
            comp["wind_speed"],
            contract.cf_attrs(
                "wind_speed",
                comment="speed field (polar, NMEA) or hypot(U, V) (UV), converted to m s-1",
            ),
        ),
        "wind_from_direction": (
            "time",
            comp["wind_from_direction"],
            contract.cf_attrs(
                "wind_from_direction", comment=f"direction the wind comes from, {north}"
            ),
        ),
    }
    has_uv = bool(w.uv.any())
    if has_uv:
        for name, axis in (("u_gill", "U"), ("v_gill", "V")):
            values = w.u_gill if axis == "U" else w.v_gill
            data_vars[name] = (
                "time",
                values,
                contract.cf_attrs(
                    name, comment=f"raw Gill UV output converted to m s-1; {polarity_note}"
                ),
            )
    if w.status is not None:
        data_vars["sensor_status"] = (
            "time",
            w.status,
            contract.cf_attrs(
                "sensor_status",
                comment="00 OK; 01 axis 1 failed; 02 axis 2 failed; 04 both axes failed; 08 NVM "
                "checksum; 09 ROM checksum; 10 maximum gain; A/V NMEA acceptable/void; OK codes: "
                + " ".join(cfg.ok_statuses),
            ),
        )
    data_vars["source_line"] = (
        "time",
        w.line.astype(np.int32),
        contract.cf_attrs("source_line"),
    )
    times = w.time_ns.astype("datetime64[ns]")
    ds = xr.Dataset(data_vars, coords={"time": contract.time_coord(times, comment=w.time_comment)})
    masks = {
        "sensor_status_not_ok": w.status_bad,
        "nmea_void": w.void,
        "error_padding": w.padded,
        "direction_missing_low_wind": w.dir_missing,
        "direction_held_low_wind": w.dir_held,
        "direction_undefined_calm": comp["calm"],
    }
    common = ("sensor_status_not_ok", "nmea_void", "error_padding")
    directional = (
        *common,
        "direction_missing_low_wind",
        "direction_held_low_wind",
        "direction_undefined_calm",
    )
    for name in ("eastward_wind", "northward_wind", "wind_from_direction"):
        contract.add_qc(ds, name, _qc_tests(directional, masks))
    contract.add_qc(ds, "wind_speed", _qc_tests(common, masks))
    if has_uv:
        for name in ("u_gill", "v_gill"):
            contract.add_qc(ds, name, _qc_tests(common, masks))
    ds = sort_and_dedupe_time(ds, report)
    report.records_read = int(ds.sizes["time"])
    flagged = np.zeros(report.records_read, bool)
    for name in ds.data_vars:
        if str(name).startswith("qc_"):
            flagged |= ds[name].values != 0
    report.records_flagged = int(flagged.sum())
    report.notes.append(f"time: {how}")
    if has_uv:
        report.notes.append(f"UV polarity {cfg.uv_polarity}")
    extra: dict[str, Any] = {
        "instrument": cfg.descriptor_id or "Gill WindSonic",
        "uv_polarity": cfg.uv_polarity,
        "north_offset_deg": cfg.north_offset_deg,
        "time_source": how,
    }
    if cfg.descriptor_height is not None:
        extra["measurement_height_agl_m"] = cfg.descriptor_height
    ds.attrs = contract.global_attrs(
        title="Gill WindSonic 2-D sonic anemometer wind",
        source="Gill Instruments WindSonic 2-D ultrasonic anemometer",
        raw_files=[Path(path).name],
        history=f"read {Path(path).name} with windval.io.gill_windsonic ({how})",
        featureType="timeSeries",
        **extra,
    )
    ds = contract.station_layout(
        ds, "timeSeries", station_id=cfg.descriptor_id or "gill-windsonic", site=cfg.site
    )
    return report.apply(ds)
