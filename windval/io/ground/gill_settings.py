"""Gill WindSonic reader settings: the format's constants, its options and their resolution.

One read's settings (:class:`GillConfig`) come from the options over the instrument
descriptor over the documented defaults (:func:`gill_config`); both reading paths
(serial messages, :mod:`~windval.io.ground.gill_windsonic`, and Campbell TOA5 tables,
:mod:`~windval.io.ground.gill_toa5`) use them.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from windval.config.instruments import InstrumentDescriptor, load_descriptor
from windval.config.units import conversion_factor
from windval.errors import ConfigError
from windval.io.common import (
    check_options,
)

__all__ = [
    "DEFAULT_UV_POLARITY",
    "FORMAT",
    "OPTIONS",
    "UNIT_TO_M_S",
    "UV_POLARITIES",
    "GillConfig",
    "gill_config",
]


#: Registered format name.
FORMAT = "gill_windsonic"


#: UV sign conventions: name -> (s_u, s_v); ``s_u = +1`` means +U is wind *from* North,
#: ``s_v = +1`` means +V is wind *from* East (then northward = -U, eastward = -V).
UV_POLARITIES: dict[str, tuple[float, float]] = {
    "u_from_north_v_from_east": (1.0, 1.0),
    "u_from_south_v_from_west": (-1.0, -1.0),
    "u_from_north_v_from_west": (1.0, -1.0),
    "u_from_south_v_from_east": (-1.0, 1.0),
}


#: Default UV polarity: +U = wind from North, +V = wind from East (evidence: the CVAO
#: day's NE trades; see the module documentation).
DEFAULT_UV_POLARITY = "u_from_north_v_from_east"


#: Speed unit code in the message -> factor to m s-1 (``S``: NMEA statute mph).
UNIT_TO_M_S: dict[str, float] = {
    code: conversion_factor(units, "m s-1")
    for code, units in {
        "M": "m s-1",
        "N": "knot",
        "P": "mile h-1",
        "K": "km h-1",
        "F": "ft min-1",
        "S": "mile h-1",
    }.items()
}


#: Reader options (name -> help text).
OPTIONS: dict[str, str] = {
    "utc_offset": "hours, local = UTC + offset, of a host or logger clock with no zone",
    "start_time": "ISO 8601 time of the first message of an untimed capture (with a zone, "
    "or plus utc_offset)",
    "output_rate_hz": "message rate of an untimed capture: the sensor's P setting "
    "(P1 1, P2 2, P3 4, P20 0.25, P21 0.5 Hz)",
    "time_source": "auto (default), host (host time prefix) or rate (start_time + i / rate)",
    "uv_polarity": "UV sign convention: " + ", ".join(UV_POLARITIES),
    "north_offset_deg": "true bearing of the sensor's North marker, added to directions [deg]",
    "node_address": "node address letter to keep when several sensors share the file",
    "speed_column": "TOA5 column holding the wind speed",
    "direction_column": "TOA5 column holding the wind direction (from, deg)",
    "u_column": "TOA5 column holding the Gill U component",
    "v_column": "TOA5 column holding the Gill V component",
    "status_column": "TOA5 column holding the WindSonic status/diagnostic",
    "time_column": "TOA5 time stamp column (default TIMESTAMP)",
    "speed_units": "speed units of a TOA5 table when the header has none (M, N, P, K, F)",
}


#: The TOA5 column options (a table's column names for the WindSonic's roles).
_COLUMN_ROLES = tuple(key for key in OPTIONS if key.endswith("_column"))


_READER_KEYS = {
    "uv_polarity",
    "north_offset_deg",
    "output_rate_hz",
    "utc_offset_h",
    "padding_values",
    "toa5_missing_values",
    "node_address",
    *_COLUMN_ROLES,
    "speed_units",
}


_QC_KEYS = {"ok_statuses", "low_wind_threshold_m_s"}


_DEFAULT_PADDING = (999.0, 999.9, 999.99)


_DEFAULT_TOA5_MISSING = ("NAN", "-99999", "INF", "-INF", "")


_DEFAULT_OK = ("00", "A")


_DEFAULT_LOW_WIND = 0.05  # K50, the factory minimum direction velocity [m/s]


@dataclass(frozen=True)
class GillConfig:
    """Resolved reader settings: options over descriptor over documented defaults."""

    reader: dict[str, Any]
    descriptor_id: str | None
    descriptor_height: float | None
    site: Any
    uv_polarity: str
    north_offset_deg: float
    output_rate_hz: float | None
    utc_offset: Any
    start_time: Any
    time_source: str
    node_address: str | None
    padding: np.ndarray
    toa5_missing: tuple[str, ...]
    ok_statuses: tuple[str, ...]
    low_wind_m_s: float
    columns: dict[str, str | None]
    speed_units: str | None


def _load_descriptor(descriptor: Any) -> Any:
    """Return an InstrumentDescriptor (or None) from an object, a name or a path."""
    if descriptor is None or isinstance(descriptor, InstrumentDescriptor):
        return descriptor
    if isinstance(descriptor, str | os.PathLike):
        return load_descriptor(descriptor)
    raise ConfigError(
        f"descriptor must be a name, a path or an InstrumentDescriptor, not "
        f"{type(descriptor).__name__}"
    )


def _as_float(value: Any, name: str) -> float:
    """``value`` as a finite float, or :class:`ConfigError` naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, not {value!r}") from None
    if not math.isfinite(out):
        raise ConfigError(f"{name} must be finite, not {value!r}")
    return out


def _as_list(mapping: Mapping[str, Any], key: str, default: Sequence[Any]) -> list[Any]:
    """``mapping[key]`` as a list (``default`` when absent), or :class:`ConfigError`."""
    value = mapping.get(key)
    if value is None:
        return list(default)
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{key} must be a list, not {value!r}")
    return list(value)


def _descriptor_height(desc: Any) -> float | None:
    """Measurement height above ground [m] from ``specifications.measurement_height_agl_m``."""
    raw = desc.specifications.get("measurement_height_agl_m") if desc is not None else None
    return None if raw is None else _as_float(raw, "measurement_height_agl_m")


def _status_text(value: Any) -> str:
    """A status code from YAML as the sensor prints it (an unquoted ``00`` reads as 0)."""
    return f"{value:02d}" if isinstance(value, int) and not isinstance(value, bool) else str(value)


def gill_config(descriptor: Any, options: Mapping[str, Any]) -> GillConfig:
    """Resolve the settings of one read (options win over the descriptor)."""
    desc = _load_descriptor(descriptor)
    reader: dict[str, Any] = dict(desc.reader) if desc is not None else {}
    qc: dict[str, Any] = dict(desc.qc) if desc is not None else {}
    if desc is not None:
        if desc.format != FORMAT:
            raise ConfigError(
                f"descriptor {desc.id!r} is for format {desc.format!r}, not {FORMAT!r}"
            )
        check_options(reader, _READER_KEYS, f"{FORMAT} (descriptor {desc.id} reader)")
        check_options(qc, _QC_KEYS, f"{FORMAT} (descriptor {desc.id} qc)")

    def pick(name: str, default: Any = None) -> Any:
        if options.get(name) is not None:
            return options[name]
        if reader.get(name) is not None:
            return reader[name]
        return default

    polarity = str(pick("uv_polarity", DEFAULT_UV_POLARITY))
    if polarity not in UV_POLARITIES:
        raise ConfigError(f"uv_polarity {polarity!r} is not one of {', '.join(UV_POLARITIES)}")
    rate = pick("output_rate_hz")
    if rate is not None:
        rate = _as_float(rate, "output_rate_hz")
        if not 0.0 < rate <= 100.0:
            raise ConfigError(f"output_rate_hz {rate} must be in (0, 100] Hz")
    time_source = str(options.get("time_source") or "auto")
    if time_source not in ("auto", "host", "rate"):
        raise ConfigError(f"time_source {time_source!r} must be auto, host or rate")
    node = pick("node_address")
    if node is not None and not re.fullmatch(r"[A-Z]", str(node)):
        raise ConfigError(f"node_address {node!r} must be one letter A-Z")
    padding = [
        _as_float(v, "padding_values") for v in _as_list(reader, "padding_values", _DEFAULT_PADDING)
    ]
    missing = _as_list(reader, "toa5_missing_values", _DEFAULT_TOA5_MISSING)
    height = _descriptor_height(desc)
    columns = {key: None if pick(key) is None else str(pick(key)) for key in _COLUMN_ROLES}
    speed_units = pick("speed_units")
    return GillConfig(
        reader=reader,
        descriptor_id=desc.id if desc is not None else None,
        descriptor_height=height,
        site=desc.site if desc is not None else None,
        uv_polarity=polarity,
        north_offset_deg=_as_float(pick("north_offset_deg", 0.0), "north_offset_deg"),
        output_rate_hz=rate,
        utc_offset=options.get("utc_offset"),
        start_time=options.get("start_time"),
        time_source=time_source,
        node_address=None if node is None else str(node),
        padding=np.abs(np.asarray(padding, dtype=np.float64)),
        toa5_missing=tuple(str(v) for v in missing),
        ok_statuses=tuple(_status_text(v) for v in _as_list(qc, "ok_statuses", _DEFAULT_OK)),
        low_wind_m_s=_as_float(
            qc.get("low_wind_threshold_m_s", _DEFAULT_LOW_WIND), "low_wind_threshold_m_s"
        ),
        columns=columns,
        speed_units=None if speed_units is None else str(speed_units),
    )
