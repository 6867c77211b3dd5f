"""Products of a campaign run and when they are up to date.

Every product (the twin's files, an instrument's NetCDF, an identified aircraft, a flight's
wind estimate, the validation's tables and figures) is made by one task from input files and
a configuration. The run's manifest (``DIR/manifest.json``) records, per product, what it was
made from: each input file's size, modification time and SHA-256, the configuration's hash,
the windval version, and the files it wrote. Inputs are named by a portable path
(:func:`relative`): relative to the run folder, ``package:instruments/solo.yaml`` for a file
shipped with windval (the same name for an editable and a regular install), relative to the
campaign file's folder as ``campaign:data/x.csv``, and absolute only for anything else. A
product is **up to date** when

* the windval version is the same,
* the configuration hash is the same (the campaign entries it depends on, the options),
* every input has the same content: the same size and modification time, or, when the time
  changed (a copy, a ``touch``), the same SHA-256; an input whose name changed (data given
  by an absolute path that moved) counts as the same when its SHA-256 is one of the record's
  unmatched inputs,
* and every output it wrote still exists.

Then the task is skipped and its record kept. Anything else (an edited campaign entry, a
changed raw file, a deleted output, another windval version) makes it again.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from windval._version import __version__
from windval.errors import DataError
from windval.io.atomic import write_text

__all__ = [
    "FileStamp",
    "Record",
    "Manifest",
    "clean_json",
    "config_hash",
    "RESULTS_REVISION",
    "file_stamp",
    "up_to_date",
]

#: The manifest's file name inside the output folder.
MANIFEST = "manifest.json"

_CHUNK = 1 << 20


@dataclass(frozen=True)
class FileStamp:
    """What identifies a file's content: size, modification time, SHA-256."""

    size: int
    mtime_ns: int
    sha256: str


@dataclass
class Record:
    """How one product was made.

    Attributes
    ----------
    key : str
        The product's name (``estimate/hover-1805/identified``).
    config : str
        Hash of the configuration it was made with.
    inputs : dict
        Input path -> :class:`FileStamp` (as a dict).
    outputs : list of str
        Files it wrote.
    version : str
        windval version.
    status : str
        ``made`` or ``up to date`` (in this run).
    info : dict
        Small facts for the report (JSON values).
    seconds : float
        Wall time the task took when it last made the product [s].
    """

    key: str
    config: str
    inputs: dict[str, dict[str, Any]] = field(default_factory=dict)
    outputs: list[str] = field(default_factory=list)
    version: str = __version__
    status: str = "made"
    info: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The record without its run status (what the manifest stores)."""
        out = asdict(self)
        out.pop("status")
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Record:
        """A record read back from the manifest (status ``up to date``)."""
        return cls(
            key=str(data["key"]),
            config=str(data["config"]),
            inputs={str(k): dict(v) for k, v in dict(data.get("inputs", {})).items()},
            outputs=[str(o) for o in data.get("outputs", [])],
            version=str(data.get("version", "")),
            status="up to date",
            info=dict(data.get("info", {})),
            seconds=float(data.get("seconds", 0.0)),
        )


def clean_json(value: Any) -> Any:
    """``value`` with every non-finite float (NaN, inf) replaced by None, recursively.

    Examples
    --------
    >>> clean_json({"a": [1.0, float("nan")], "b": float("inf")})
    {'a': [1.0, None], 'b': None}
    """
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: clean_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean_json(v) for v in value]
    return value


#: Revision of what the campaign's steps compute, part of every product's fingerprint:
#: raised when a change of windval changes the results of unchanged inputs and settings (a
#: product made before is then made again, not reused). 2: the trim's blocks and the climb's
#: bias trend of issue 18, fourth round.
RESULTS_REVISION = 2


def config_hash(*parts: Any) -> str:
    """SHA-256 of JSON-serialisable parts (sorted keys) and :data:`RESULTS_REVISION`: the
    configuration's fingerprint.

    Examples
    --------
    >>> config_hash({"b": 1, "a": 2}) == config_hash({"a": 2, "b": 1})
    True
    """
    text = json.dumps(
        [RESULTS_REVISION, *parts], sort_keys=True, default=str, separators=(",", ":")
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def file_stamp(path: str | os.PathLike[str], known: Mapping[str, Any] | None = None) -> FileStamp:
    """The stamp of a file; the SHA-256 is reused from ``known`` when size and time match.

    Raises
    ------
    DataError
        When the file does not exist.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise DataError("input file not found", path=p) from None
    if known and known.get("size") == st.st_size and known.get("mtime_ns") == st.st_mtime_ns:
        return FileStamp(st.st_size, st.st_mtime_ns, str(known["sha256"]))
    return FileStamp(st.st_size, st.st_mtime_ns, _sha256(p))


#: Where windval's shipped files live: the package folder, and a source checkout's
#: ``instruments/`` and ``campaigns/`` beside it (``config.yamlfile.descriptor_dirs``).
PACKAGE = Path(__file__).resolve().parents[1]

_SHIPPED = ("instruments", "campaigns")


def _inside(p: Path, root: str | os.PathLike[str]) -> str | None:
    try:
        return p.relative_to(os.path.abspath(root)).as_posix()
    except ValueError:
        pass
    try:  # a root given through a symbolic link
        return p.resolve().relative_to(Path(root).resolve()).as_posix()
    except (ValueError, OSError):
        return None


def _package_name(p: Path) -> str | None:
    rel = _inside(p, PACKAGE)
    if rel is not None:
        return rel
    rel = _inside(p, PACKAGE.parent)
    if rel is not None and rel.split("/", 1)[0] in _SHIPPED:
        return rel
    return None


def relative(
    path: str | os.PathLike[str],
    root: str | os.PathLike[str] | None,
    campaign: str | os.PathLike[str] | None = None,
) -> str:
    """The portable name of ``path`` in the manifest.

    In this order: relative to the run folder ``root`` when inside it; ``package:<path>``
    for a file of the windval package (or a checkout's ``instruments/`` and ``campaigns/``
    beside it, which a regular install ships inside the package); ``campaign:<path>``
    relative to the ``campaign`` file's folder; else absolute. So a run folder moved or
    copied, a clone moved, or a switch between an editable and a regular install keeps
    the names, and the products stay up to date.

    Examples
    --------
    >>> relative("/runs/k/netcdf/sonic.nc", "/runs/k"), relative("/data/x.dat", "/runs/k")
    ('netcdf/sonic.nc', '/data/x.dat')
    >>> relative(PACKAGE / "instruments" / "3dr-solo-2018.yaml", "/runs/k")
    'package:instruments/3dr-solo-2018.yaml'
    >>> relative("/c/data/x.csv", "/runs/k", campaign="/c")
    'campaign:data/x.csv'
    """
    p = Path(os.path.abspath(path))
    if root is not None:
        rel = _inside(p, root)
        if rel is not None:
            return rel
    rel = _package_name(p)
    if rel is not None:
        return f"package:{rel}"
    if campaign is not None:
        rel = _inside(p, campaign)
        if rel is not None:
            return f"campaign:{rel}"
    return str(p)


def resolve(
    path: str,
    root: str | os.PathLike[str] | None,
    campaign: str | os.PathLike[str] | None = None,
) -> Path:
    """The file a manifest path names (the inverse of :func:`relative`)."""
    if path.startswith("package:"):
        rel = path.removeprefix("package:")
        inside = PACKAGE / rel
        return inside if inside.exists() else PACKAGE.parent / rel
    if path.startswith("campaign:") and campaign is not None:
        return Path(campaign) / path.removeprefix("campaign:")
    p = Path(path)
    return p if p.is_absolute() or root is None else Path(root) / p


def stamps(
    inputs: Iterable[str | os.PathLike[str]],
    previous: Record | None = None,
    root: str | os.PathLike[str] | None = None,
    campaign: str | os.PathLike[str] | None = None,
) -> dict[str, dict[str, Any]]:
    """Stamps of input files (as dicts, by :func:`relative` name), reusing the hashes of a
    previous record."""
    known = previous.inputs if previous is not None else {}
    out = {}
    for p in inputs:
        key = relative(p, root, campaign)
        out[key] = asdict(file_stamp(p, known.get(key)))
    return out


def up_to_date(
    previous: Record | None,
    config: str,
    inputs: Mapping[str, Mapping[str, Any]],
    root: str | os.PathLike[str] | None = None,
) -> bool:
    """Whether a product recorded as ``previous`` is up to date (module documentation).

    Parameters
    ----------
    previous : Record or None
    config : str
        The configuration hash now.
    inputs : mapping
        The inputs' stamps now (:func:`stamps`).
    root : path-like, optional
        The run folder the record's relative paths start from.
    """
    if previous is None or previous.version != __version__ or previous.config != config:
        return False
    if len(previous.inputs) != len(inputs):
        return False
    unmatched = []
    for path, now in inputs.items():
        before = previous.inputs.get(path)
        if before is None:
            unmatched.append(now.get("sha256"))
        elif before.get("sha256") != now.get("sha256"):
            return False
    if unmatched:  # renamed inputs (an absolute path moved): the same contents
        renamed = [v.get("sha256") for k, v in previous.inputs.items() if k not in inputs]
        if sorted(map(str, renamed)) != sorted(map(str, unmatched)):
            return False
    return all(resolve(o, root).exists() for o in previous.outputs)


class Manifest:
    """The records of a run folder (``DIR/manifest.json``), read at start, written as it goes."""

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.path = Path(folder) / MANIFEST
        self.records: dict[str, Record] = {}
        if self.path.is_file():
            try:
                data = json.loads(self.path.read_text(encoding="utf-8"))
                for item in data.get("products", []):
                    rec = Record.from_json(item)
                    self.records[rec.key] = rec
            except (ValueError, KeyError, TypeError, AttributeError):
                self.records = {}  # a damaged manifest: everything is made again

    def get(self, key: str) -> Record | None:
        """The previous record of a product."""
        return self.records.get(key)

    def put(self, record: Record) -> None:
        """Store a record and write the manifest."""
        self.records[record.key] = record
        self.save()

    def save(self) -> None:
        """Write the manifest atomically."""
        data = {
            "windval_version": __version__,
            "products": [self.records[k].to_json() for k in sorted(self.records)],
        }
        write_text(self.path, json.dumps(data, indent=1) + "\n")
