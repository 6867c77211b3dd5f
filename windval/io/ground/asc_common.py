"""Helpers shared by the two ASC SoDAR readers (:mod:`~windval.io.ground.asc_sdr`,
:mod:`~windval.io.ground.asc_minisodar`): numbers, descriptor options, time zones, text.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from windval.config.instruments import InstrumentDescriptor, load_descriptor
from windval.errors import ConfigError

__all__ = [
    "KIND_BLANK",
    "KIND_NOT_READ",
    "KIND_OTHER",
    "KIND_READ",
    "KIND_SDR",
    "KIND_SPECTRA",
    "PRIMARY_WINDS",
    "constant",
    "descriptor_reader",
    "flag_option",
    "flagged_records",
    "instrument_text",
    "interval_text",
    "load",
    "offset_text",
    "printable",
    "qc_number",
    "strict_number",
    "to_utc",
    "union_heights",
]

_NUMBER = re.compile(r"^[ \t]*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d{1,3})?[ \t]*\Z")


def strict_number(text: str) -> float | None:
    """Parse a plain decimal number strictly (no ``nan``, ``inf`` or ``1_0``).

    Parameters
    ----------
    text : str

    Returns
    -------
    float or None
        The value, or None when ``text`` is not a finite plain number.
    """
    if not _NUMBER.match(text):
        return None
    value = float(text)
    return value if np.isfinite(value) else None


def load(
    descriptor: InstrumentDescriptor | str | os.PathLike[str] | None,
) -> InstrumentDescriptor | None:
    if descriptor is None or isinstance(descriptor, InstrumentDescriptor):
        return descriptor
    return load_descriptor(descriptor)


def descriptor_reader(desc: InstrumentDescriptor | None, allowed: set[str]) -> dict[str, Any]:
    """Return the descriptor's ``reader`` options after checking their names."""
    if desc is None:
        return {}
    unknown = sorted(set(desc.reader) - allowed)
    if unknown:
        raise ConfigError(
            f"descriptor {desc.id!r}: unknown reader option(s) {', '.join(unknown)}; "
            f"known: {', '.join(sorted(allowed))}",
            path=desc.path,
        )
    return dict(desc.reader)


def flag_option(value: object, name: str) -> bool:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise ConfigError(f"option {name} must be true or false, not {value!r}")


def qc_number(desc: InstrumentDescriptor | None, key: str) -> float | None:
    if desc is None or desc.qc.get(key) is None:
        return None
    value = desc.qc[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"descriptor {desc.id!r}: qc.{key} must be a number or null", path=desc.path
        )
    return float(value)


def constant(values: np.ndarray) -> float | None:
    """The single finite value of an array, or None when it varies or is absent."""
    finite = values[np.isfinite(values)]
    if finite.size == 0 or not np.all(finite == finite[0]):
        return None
    return float(finite[0])


def interval_text(seconds: float | None) -> str:
    return f"time: mean (interval: {seconds:g} s)" if seconds else "time: mean"


def offset_text(offset: float) -> str:
    sign = "+" if offset >= 0 else "-"
    hours = abs(offset)
    whole = int(hours)
    minutes = round((hours - whole) * 60)
    return f"UTC{sign}{whole:02d}" + (f":{minutes:02d}" if minutes else "")


def to_utc(local: np.ndarray, offset_h: np.ndarray) -> np.ndarray:
    """Local ``datetime64[s]`` stamps minus their UTC offsets (hours) -> UTC."""
    shift = np.round(np.asarray(offset_h, dtype=np.float64) * 3600.0).astype(np.int64)
    return local.astype("datetime64[s]") - shift.astype("timedelta64[s]")


_UNPRINTABLE = re.compile(r"[^\x20-\x7e]")


def printable(text: str) -> str:
    """Replace control and non-ASCII characters (damaged files) by ``?``."""
    return _UNPRINTABLE.sub("?", text)


def instrument_text(desc: InstrumentDescriptor | None, default: str) -> str:
    """``make model (name)`` of a descriptor, for titles; ``default`` without one."""
    if desc is None:
        return default
    text = f"{desc.make} {desc.model}"
    return text if desc.name in text else f"{text} ({desc.name})"


def union_heights(groups: Sequence[np.ndarray]) -> np.ndarray:
    if not groups:
        return np.zeros(0)
    return np.unique(np.concatenate(groups))


KIND_OTHER, KIND_SDR, KIND_READ, KIND_NOT_READ, KIND_SPECTRA, KIND_BLANK = range(6)


PRIMARY_WINDS = (
    "eastward_wind",
    "northward_wind",
    "wind_speed",
    "wind_from_direction",
    "upward_air_velocity",
)


def flagged_records(ds: xr.Dataset) -> int:
    """Number of times with any QC bit set on a primary wind variable."""
    flagged = np.zeros(ds.sizes["time"], dtype=bool)
    for name in PRIMARY_WINDS:
        qc = f"qc_{name}"
        if qc in ds:
            flagged |= (ds[qc].values != 0).any(axis=1)
    return int(flagged.sum())
