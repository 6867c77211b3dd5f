"""Instrument descriptors: YAML files in ``instruments/`` with hardware facts.

A descriptor holds what the code must not: make/model, range, gate spacing,
averaging period, accuracy, and the options its reader needs (time zone,
polarity, fill values) and QC thresholds. They ship with the package; a user
may also pass the path of their own file.
"""

from __future__ import annotations

import os
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from windval.config.yamlfile import find_descriptor, line_of, load_yaml, validation_error
from windval.errors import ConfigError

__all__ = ["Bounds", "InstrumentDescriptor", "Site", "load_descriptor"]


class Site(BaseModel):
    """Where an instrument stands (all optional): station id and position."""

    model_config = ConfigDict(extra="forbid")

    id: str | None = None
    latitude: float | None = Field(default=None, ge=-90.0, le=90.0)
    longitude: float | None = Field(default=None, ge=-180.0, le=360.0)


class Bounds(BaseModel):
    """Physical plausibility bounds of an instrument's records (the ``bounds:`` section).

    Applied to every dataset a reader returns, in one place
    (:func:`windval.io.bounds.apply_bounds`): a value outside its bound is set to NaN and
    flagged ``outside_physical_bounds``; a record whose time is outside the instrument's era
    or far outside the file's own span is dropped and counted.

    Attributes
    ----------
    wind_speed_m_s : (float, float)
        Horizontal wind speed range [m/s]; the horizontal components must lie within
        ``±max``. A value outside blanks the horizontal wind of that sample (speed,
        direction and components together).
    vertical_wind_m_s : (float, float)
        Vertical velocity range [m/s].
    direction_deg : (float, float)
        From-direction range [degree] (0-360 by definition).
    years : (int, int or None)
        First and last calendar year a record may carry (the instrument's era); ``None``
        as the last year means next year (a record cannot come from the future).
    span_margin_h : float
        A record more than this many hours outside the bulk (1st-99th percentile, plus
        10 %) of the file's own times is dropped as a damaged time stamp [h].
    required : list of str
        Variables a file of this instrument must give some valid value of: a read that
        leaves one absent or all-missing is an error unless ``allow_empty`` is given.
    """

    model_config = ConfigDict(extra="forbid")

    wind_speed_m_s: tuple[float, float] = (0.0, 75.0)
    vertical_wind_m_s: tuple[float, float] = (-20.0, 20.0)
    direction_deg: tuple[float, float] = (0.0, 360.0)
    years: tuple[int, int | None] = (1980, None)
    span_margin_h: float = Field(default=24.0, gt=0.0)
    required: list[str] = Field(default_factory=lambda: ["wind_speed"])


class InstrumentDescriptor(BaseModel):
    """Facts about one ground instrument (see ``instruments/*.yaml``).

    Attributes
    ----------
    id : str
        Short name, equal to the file stem.
    kind : str
        ``sodar`` or ``sonic_anemometer``.
    make, model, name : str
        Manufacturer, model, and the paper's descriptor (e.g. ``LR-SoDAR``).
    format : str
        Default reader format name.
    specifications : dict
        Range (m), gate spacing (m), averaging (s), accuracy ...
    reader : dict
        Options passed to the reader (``utc_offset_h`` ...).
    qc : dict
        QC thresholds used by the readers and by validation.
    site : dict
        Where the instrument stands, when known: ``id`` (station identifier),
        ``latitude`` [degrees_north], ``longitude`` [degrees_east]. Written as the CF
        station coordinates (:func:`windval.contract.station_layout`); an empty mapping
        leaves the position unknown (NaN).
    bounds : Bounds
        Physical plausibility bounds applied to every record read (see :class:`Bounds`).
    """

    model_config = ConfigDict(extra="forbid")

    id: str
    kind: Literal["sodar", "sonic_anemometer"]
    make: str
    model: str
    name: str
    format: str
    description: str = ""
    specifications: dict[str, Any] = Field(default_factory=dict)
    reader: dict[str, Any] = Field(default_factory=dict)
    qc: dict[str, Any] = Field(default_factory=dict)
    site: Site = Field(default_factory=Site)
    bounds: Bounds = Field(default_factory=Bounds)
    notes: str = ""
    path: str | None = None


def load_descriptor(
    descriptor: str | os.PathLike[str] | InstrumentDescriptor,
) -> InstrumentDescriptor:
    """Load an instrument descriptor by name, path, or pass one through.

    Parameters
    ----------
    descriptor : str, path-like or InstrumentDescriptor

    Returns
    -------
    InstrumentDescriptor
    """
    if isinstance(descriptor, InstrumentDescriptor):
        return descriptor
    path = find_descriptor(descriptor)
    data, node = load_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError("a descriptor must be a YAML mapping", path=path, line=1)
    if "kind" in data and data["kind"] not in ("sodar", "sonic_anemometer"):
        raise ConfigError(
            f"{path.name} describes a {data['kind']!r}, not a ground instrument",
            path=path,
            line=line_of(node, ("kind",)),
        )
    try:
        return InstrumentDescriptor(**data, path=str(path))
    except ValidationError as exc:
        raise validation_error(exc, path, node) from None
