"""YAML configuration files with line numbers, and where descriptors are found.

Every windval configuration file (instrument and aircraft descriptors, campaign files) is
loaded with :func:`load_yaml`, so that :func:`validation_error` can name the file, line and
field of a problem.
"""

from __future__ import annotations

import importlib.resources
import os
import stat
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


#: Limits of :func:`load_yaml`, checked while the file is parsed (before any validation), so
#: that no file can make windval hang or run out of memory. A campaign file or a descriptor
#: is about 10 KiB and 1,000 nodes; the limits are far above that.
MAX_BYTES = 1 << 20
#: Nodes of the document, every alias counted as the nodes it stands for (an alias bomb).
MAX_NODES = 20_000
#: Nesting of mappings and sequences.
MAX_DEPTH = 64
#: Characters of one scalar (a string or a key).
MAX_SCALAR = 65_536
#: Characters of one number (an int or a float written in the file).
MAX_NUMBER = 100

_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")
#: The fast libyaml parser when PyYAML has it (events only; the checks below are ours).
_PARSER: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(yaml.SafeLoader):
    """The safe constructor, with a value the constructor refuses reported at its line."""

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, OverflowError, TypeError) as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f"invalid value: {exc}", node.start_mark
            ) from None

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        # merge keys (``<<: *base``) are flattened into the node; flatten a copy, so that the
        # tree returned for line numbers keeps the file's own keys where they are
        if isinstance(node, yaml.MappingNode):
            node = _merge_copy(node)
        return super().construct_mapping(node, deep=deep)


_MERGE = "tag:yaml.org,2002:merge"


def _merge_copy(node: yaml.MappingNode) -> yaml.MappingNode:
    """``node`` itself, or a copy of it and of the mappings it merges, if it has ``<<``."""
    if not any(k.tag == _MERGE for k, _ in node.value):
        return node
    pairs = []
    for key, value in node.value:
        if key.tag == _MERGE and isinstance(value, yaml.MappingNode):
            value = _merge_copy(value)
        elif key.tag == _MERGE and isinstance(value, yaml.SequenceNode):
            items = [_merge_copy(v) if isinstance(v, yaml.MappingNode) else v for v in value.value]
            value = yaml.SequenceNode(value.tag, items, value.start_mark, value.end_mark)
        pairs.append((key, value))
    return yaml.MappingNode(node.tag, pairs, node.start_mark, node.end_mark, node.flow_style)


def _read_text(path: str | os.PathLike[str]) -> str:
    """The file's text: a regular file of at most :data:`MAX_BYTES`, never blocking."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise ConfigError(f"cannot read YAML file: {exc.strerror or exc}", path=path) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            what = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise ConfigError(f"cannot read YAML file: {what}", path=path)
        if info.st_size > MAX_BYTES:
            raise ConfigError(
                f"YAML file of {info.st_size} bytes; windval reads at most {MAX_BYTES}",
                path=path,
            )
        with os.fdopen(fd, "rb", closefd=True) as fh:
            fd = -1
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read YAML file: {exc.strerror or exc}", path=path) from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(raw) > MAX_BYTES:
        raise ConfigError(f"YAML file larger than {MAX_BYTES} bytes", path=path)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"cannot read YAML file: not UTF-8 text ({exc.reason})", path=path
        ) from None


def _compose(text: str, path: str | os.PathLike[str], loader: _Loader) -> yaml.Node | None:
    """The node tree of the one document in ``text``, composed without recursion.

    Checks, as the events arrive: nesting depth, scalar and number length, the nodes the
    document stands for (aliases counted as what they expand to), aliases to an anchor not
    yet complete (a recursive structure), duplicate anchors and duplicate mapping keys.
    """

    def fail(message: str, mark: Any) -> ConfigError:
        return ConfigError(message, path=path, line=mark.line + 1 if mark is not None else None)

    # each open collection: [node, anchor, nodes before it, keys seen (mappings), key node]
    stack: list[list[Any]] = []
    anchors: dict[str, tuple[yaml.Node, int]] = {}
    open_anchors: set[str] = set()
    nodes = 0
    root: yaml.Node | None = None
    documents = 0
    for event in yaml.parse(text, Loader=_PARSER):
        if isinstance(event, yaml.DocumentStartEvent):
            documents += 1
            if documents > 1:
                raise fail(
                    "invalid YAML: a windval file holds one document, not several", event.start_mark
                )
            continue
        if not isinstance(event, yaml.NodeEvent | yaml.CollectionEndEvent):
            continue
        if isinstance(event, yaml.CollectionEndEvent):
            node, anchor, before, _, _ = stack.pop()
            node.end_mark = event.end_mark
            if anchor is not None:
                anchors[anchor] = (node, nodes - before)
                open_anchors.discard(anchor)
            continue
        anchor = event.anchor
        if isinstance(event, yaml.AliasEvent):
            if anchor in open_anchors:
                raise fail(f"invalid YAML: alias *{anchor} inside its own anchor", event.start_mark)
            if anchor not in anchors:
                raise fail(f"invalid YAML: alias *{anchor} to no anchor", event.start_mark)
            node, size = anchors[anchor]
            nodes += size
            if nodes > MAX_NODES:
                raise fail(
                    f"YAML aliases expand to more than {MAX_NODES} nodes (an alias bomb?)",
                    event.start_mark,
                )
        else:
            if anchor is not None and (anchor in anchors or anchor in open_anchors):
                raise fail(f"invalid YAML: anchor &{anchor} defined twice", event.start_mark)
            nodes += 1
            if nodes > MAX_NODES:
                raise fail(f"YAML document of more than {MAX_NODES} nodes", event.start_mark)
            tag = event.tag
            if isinstance(event, yaml.ScalarEvent):
                value = event.value
                if len(value) > MAX_SCALAR:
                    raise fail(
                        f"YAML value of {len(value)} characters; at most {MAX_SCALAR}",
                        event.start_mark,
                    )
                if tag is None or tag == "!":
                    tag = loader.resolve(yaml.ScalarNode, value, event.implicit)
                if tag in _NUMBER_TAGS and len(value) > MAX_NUMBER:
                    raise fail(
                        f"a number of {len(value)} characters; at most {MAX_NUMBER}",
                        event.start_mark,
                    )
                node = yaml.ScalarNode(
                    tag, value, event.start_mark, event.end_mark, style=event.style
                )
                if anchor is not None:
                    anchors[anchor] = (node, 1)
            else:
                if len(stack) >= MAX_DEPTH:
                    raise fail(f"YAML nested deeper than {MAX_DEPTH} levels", event.start_mark)
                is_map = isinstance(event, yaml.MappingStartEvent)
                kind = yaml.MappingNode if is_map else yaml.SequenceNode
                if tag is None or tag == "!":
                    tag = loader.resolve(kind, None, event.implicit)
                node = kind(tag, [], event.start_mark, None, flow_style=event.flow_style)
        if stack:
            parent = stack[-1]
            if isinstance(parent[0], yaml.MappingNode):
                if parent[4] is None:
                    parent[4] = node
                    if isinstance(node, yaml.ScalarNode):
                        key = (node.tag, node.value)
                        line = node.start_mark.line + 1
                        if key in parent[3]:
                            raise fail(
                                f"duplicate key {node.value!r} (lines {parent[3][key]} and "
                                f"{line}); a key is given once",
                                node.start_mark,
                            )
                        parent[3][key] = line
                else:
                    parent[0].value.append((parent[4], node))
                    parent[4] = None
            else:
                parent[0].value.append(node)
        else:
            root = node
        if isinstance(node, yaml.CollectionNode) and not isinstance(event, yaml.AliasEvent):
            if anchor is not None:
                open_anchors.add(anchor)
            stack.append([node, anchor, nodes - 1, {}, None])
    return root


def load_yaml(path: str | os.PathLike[str]) -> tuple[Any, yaml.Node | None]:
    """Read a YAML file safely, returning the data and its node tree (for line numbers).

    Only plain YAML data are built (``yaml.SafeLoader``'s tags). The file is refused, with
    its line where there is one, before any validation, when it is not a regular file or
    breaks a limit: :data:`MAX_BYTES`, :data:`MAX_NODES` (aliases counted as what they stand
    for), :data:`MAX_DEPTH`, :data:`MAX_SCALAR`, :data:`MAX_NUMBER`; or when a mapping gives
    a key twice (both lines named), an alias points into its own anchor, or the file holds
    several documents.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    data : object
        The parsed document (None for an empty file).
    node : yaml.Node or None
        The composed node tree.

    Raises
    ------
    ConfigError
        For unreadable files, YAML syntax errors and the limits above (with the line).
    """
    text = _read_text(path)
    loader = _Loader("")
    try:
        node = _compose(text, path, loader)
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"invalid YAML: {problem}", path=path, line=line) from None
    finally:
        loader.dispose()
    return data, node


def _union_tags(node: yaml.Node | None, loc: tuple[Any, ...]) -> set[int]:
    """Positions in a pydantic error's ``loc`` that name a union's member, not a YAML key.

    Pydantic puts the member it tried (``list[date]``, ``DateRange``) into the location of an
    error inside a union; such a name is a string that the YAML lacks at that place and that
    is followed by more of the location, or any string where the YAML has no mapping.
    """
    tags = set()
    for i, key in enumerate(loc):
        if isinstance(node, yaml.MappingNode):
            nxt = next((v for k, v in node.value if getattr(k, "value", None) == str(key)), None)
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
            nxt = node.value[key] if key < len(node.value) else None
        else:
            nxt = None
        if isinstance(key, str) and (
            (nxt is None and i < len(loc) - 1) or not isinstance(node, yaml.MappingNode)
        ):
            tags.add(i)
            continue
        if nxt is None:
            break
        node = nxt
    return tags


def line_of(node: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    line = node.start_mark.line + 1 if node is not None else None
    skip = _union_tags(node, loc)
    for i, key in enumerate(loc):
        if i in skip:
            continue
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
    tags = _union_tags(node, loc)
    loc = tuple(k for i, k in enumerate(loc) if i not in tags)
    msg = err.get("msg", "invalid")
    if len(loc) >= 2 and loc[-1] == "[key]":
        # a mapping's key itself is invalid (an instrument's name): at the key's line
        loc = loc[:-1]
        msg = f"key {loc[-1]!r}: {msg}"
        where = ".".join(str(p) for p in loc[:-1]) or "(top level)"
    else:
        where = ".".join(str(p) for p in loc) or "(top level)"
    more = f" (and {len(exc.errors()) - 1} more problem(s))" if len(exc.errors()) > 1 else ""
    return ConfigError(f"{where}: {msg}{more}", path=path, line=line_of(node, loc))
