"""YAML configuration files with line numbers, and where descriptors are found.

Every windval configuration file (instrument and aircraft descriptors, campaign files) is
loaded with :func:`load_yaml`, so that :func:`validation_error` can name the file, line and
field of a problem.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from windval.errors import ConfigError

__all__ = ["descriptor_dirs", "find_descriptor", "load_yaml", "validation_error", "line_of"]


def descriptor_dirs() -> list[Path]:
    """Folders searched for descriptors by name, in order.

    The source checkout's ``instruments/`` beside the package comes first,
    then the copy shipped inside the installed package.

    Returns
    -------
    list of pathlib.Path
    """
    dirs = []
    checkout = Path(__file__).resolve().parents[2] / "instruments"
    if checkout.is_dir():
        dirs.append(checkout)
    try:
        shipped = Path(str(importlib.resources.files("windval") / "instruments"))
        if shipped.is_dir() and shipped not in dirs:
            dirs.append(shipped)
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - unusual installs
        pass
    return dirs


def find_descriptor(name_or_path: str | os.PathLike[str]) -> Path:
    """Resolve a descriptor name (``asc-4000i``) or path to a file path.

    Parameters
    ----------
    name_or_path : str or path-like

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ConfigError
        When nothing matches.
    """
    candidate = Path(name_or_path)
    if candidate.suffix.lower() in (".yaml", ".yml") or candidate.exists():
        if not candidate.is_file():
            raise ConfigError("descriptor file not found", path=candidate)
        return candidate
    for folder in descriptor_dirs():
        for suffix in (".yaml", ".yml"):
            path = folder / f"{name_or_path}{suffix}"
            if path.is_file():
                return path
    known = sorted({p.stem for d in descriptor_dirs() for p in d.glob("*.yaml")})
    raise ConfigError(f"unknown descriptor {str(name_or_path)!r}; known: {', '.join(known)}")


def load_yaml(path: str | os.PathLike[str]) -> tuple[Any, yaml.Node | None]:
    """Read a YAML file, returning the data and its node tree (for line numbers).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    data : object
        The parsed document.
    node : yaml.Node or None
        The composed node tree.

    Raises
    ------
    ConfigError
        For unreadable files and YAML syntax errors (with the line).
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read YAML file: {exc}", path=path) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"invalid YAML: {problem}", path=path, line=line) from None
    return data, node


def line_of(node: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    line = node.start_mark.line + 1 if node is not None else None
    for key in loc:
        if isinstance(node, yaml.MappingNode):
            nxt = None
            for k, v in node.value:
                if getattr(k, "value", None) == str(key):
                    nxt = v
                    line = k.start_mark.line + 1
                    break
            node = nxt
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
            if key < len(node.value):
                node = node.value[key]
                line = node.start_mark.line + 1
            else:
                node = None
        else:
            break
        if node is None:
            break
    return line


def validation_error(
    exc: ValidationError, path: str | os.PathLike[str], node: yaml.Node | None
) -> ConfigError:
    """Turn a pydantic error into a :class:`ConfigError` at the right YAML line.

    Parameters
    ----------
    exc : pydantic.ValidationError
    path : path-like
        The YAML file.
    node : yaml.Node or None
        Its node tree from :func:`load_yaml`.

    Returns
    -------
    ConfigError
    """
    err = exc.errors()[0]
    loc = tuple(err.get("loc", ()))
    where = ".".join(str(p) for p in loc) or "(top level)"
    more = f" (and {len(exc.errors()) - 1} more problem(s))" if len(exc.errors()) > 1 else ""
    return ConfigError(
        f"{where}: {err.get('msg', 'invalid')}{more}", path=path, line=line_of(node, loc)
    )
