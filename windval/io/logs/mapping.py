"""Mappings of a tabular log's columns or a bag's topics: loaded from YAML, layered, validated.

The CSV reader (:mod:`~windval.io.logs.tabular`) and the ROS bag reader
(:mod:`~windval.io.logs.rosbag`) both take a mapping as a dict or a YAML file, on top of a
preset: :func:`load_mapping` reads and checks the file (errors at their line), and
:func:`merge_mappings` lays the layers over each other (the table of names merged key by key,
notes appended, anything else replaced) and validates the result.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from windval.config.yamlfile import load_yaml, validation_error
from windval.errors import ConfigError

__all__ = ["load_mapping", "merge_mappings"]

M = TypeVar("M", bound=BaseModel)


def load_mapping(mapping: object, model: type[BaseModel], what: str) -> dict[str, Any]:
    """A mapping given as None, a dict or a YAML file, as a plain dict (checked by ``model``).

    Parameters
    ----------
    mapping : None, mapping or path-like
    model : pydantic model class
        What a mapping file must validate as.
    what : str
        Its name in messages (``"CSV"``, ``"ROS topic"``).
    """
    if mapping is None:
        return {}
    if isinstance(mapping, Mapping):
        return dict(mapping)
    if isinstance(mapping, str | os.PathLike):
        path = Path(mapping)
        if not path.is_file():
            raise ConfigError(f"{what} mapping file not found", path=path)
        data, node = load_yaml(path)
        if not isinstance(data, dict):
            raise ConfigError(f"a {what} mapping must be a YAML mapping", path=path, line=1)
        try:
            model(**data)
        except ValidationError as exc:
            raise validation_error(exc, path, node) from None
        return data
    raise ConfigError(f"mapping must be a YAML file path or a dict, not {type(mapping).__name__}")


def merge_mappings(
    layers: tuple[Mapping[str, Any], ...], model: type[M], table: str, what: str, table_help: str
) -> M:
    """The layers merged in order (later wins) and validated as ``model``.

    Parameters
    ----------
    layers : tuple of mapping
        Preset first, then the user's file and options.
    model : pydantic model class
    table : str
        The key whose mapping is merged key by key (``"columns"``, ``"topics"``).
    what : str
        The mapping's name in messages.
    table_help : str
        What ``table`` must be, for the message when it is not a mapping.
    """
    merged: dict[str, Any] = {}
    for layer in layers:
        for key, value in layer.items():
            if value is None:
                continue
            if key == table:
                if not isinstance(value, Mapping):
                    raise ConfigError(f"{table} must map {table_help}")
                merged[table] = {**merged.get(table, {}), **value}
            elif key == "notes":
                merged["notes"] = [*merged.get("notes", []), *value]
            else:
                merged[key] = value
    try:
        return model(**merged)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err.get("loc", ())) or "mapping"
        raise ConfigError(f"invalid {what} mapping: {where}: {err.get('msg', 'invalid')}") from None
