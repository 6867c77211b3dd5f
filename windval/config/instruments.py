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

__all__ = ["InstrumentDescriptor", "Site", "load_descriptor"]


class Site(BaseModel):
    """Where an instrument stands (all optional): station id and position."""

    model_config = ConfigDict(extra="forbid")

    id: str | None = None
    latitude: float | None = Field(default=None, ge=-90.0, le=90.0)
    longitude: float | None = Field(default=None, ge=-180.0, le=360.0)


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
