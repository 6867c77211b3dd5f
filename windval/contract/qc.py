"""Bit-packed quality flags: one ``qc_<var>`` integer variable per data variable.

Every QC test windval runs is declared once, in ``contract/qc_tests.yaml`` (:data:`QC_TESTS`,
ACT's pattern): its meaning (the ``flag_meanings`` token), its assessment (``Bad`` or
``Suspect``), what it checks, and the attributes that hold the thresholds it used
(``fail_min``/``fail_max`` for a test on the variable itself, ``fail_<quantity>_min`` for a
test on another quantity). :func:`add_qc` writes, beside the CF ``flag_masks``,
``flag_meanings`` and ``flag_descriptions``, ACT's ``flag_assessments`` (one word per test,
in the order of ``flag_meanings``) and the thresholds a run reports, so that a ``qc_<var>``
variable says what each bit means, how bad it is and with which limit it was set.
"""

from __future__ import annotations

import re
from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
import yaml

from windval.contract.catalogue import cf_attrs

__all__ = [
    "ASSESSMENTS",
    "QC_TESTS",
    "QcTest",
    "add_qc",
    "assessment_of",
    "qc_mask",
    "qc_tests",
    "unify_qc",
]

_QC_DTYPE = np.int32

#: The assessments a test may have (ACT's words): ``Bad`` do not use, ``Suspect`` use with care.
ASSESSMENTS = ("Bad", "Suspect")

#: The assessment of a meaning not declared in the table (a test of one's own).
UNDECLARED_ASSESSMENT = "Suspect"

#: The declarations (``contract/qc_tests.yaml``).
QC_TESTS_FILE = Path(__file__).with_name("qc_tests.yaml")


@dataclass(frozen=True)
class QcTest:
    """One declared QC test (an entry of ``contract/qc_tests.yaml``).

    Attributes
    ----------
    meaning : str
        The ``flag_meanings`` token.
    assessment : str
        ``Bad`` or ``Suspect``.
    description : str
        What the test checks.
    thresholds : mapping
        Attribute of ``qc_<var>`` -> what it holds (the limits the test used).
    """

    meaning: str
    assessment: str
    description: str
    thresholds: Mapping[str, str]


def _load(path: Path = QC_TESTS_FILE) -> dict[str, QcTest]:
    table = yaml.safe_load(path.read_text(encoding="utf-8"))
    out: dict[str, QcTest] = {}
    owner: dict[str, str] = {}
    for meaning, entry in table.items():
        if entry["assessment"] not in ASSESSMENTS:
            raise ValueError(f"{path.name}: {meaning}: assessment must be one of {ASSESSMENTS}")
        thresholds = dict(entry.get("thresholds") or {})
        for name in thresholds:
            if name in owner:
                raise ValueError(f"{path.name}: threshold {name!r} of {meaning} and {owner[name]}")
            owner[name] = meaning
        out[meaning] = QcTest(meaning, entry["assessment"], entry["description"], thresholds)
    return out


#: Every QC test windval runs, by meaning.
QC_TESTS: dict[str, QcTest] = _load()


def assessment_of(meaning: str) -> str:
    """The declared assessment of a test (``Suspect`` for a meaning not declared)."""
    test = QC_TESTS.get(meaning)
    return test.assessment if test is not None else UNDECLARED_ASSESSMENT


_TOKEN = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def add_qc(
    ds: xr.Dataset,
    var: str | Sequence[str],
    tests: Mapping[str, tuple[Any, ...]],
) -> xr.Dataset:
    """Add bit-packed quality tests to ``qc_<var>`` (created if absent).

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset holding ``var``; modified in place and returned.
    var : str or sequence of str
        Name of the data variable the tests describe, or several names: each gets the same
        tests (the bits of variables on the same dimensions without a ``qc_`` variable yet
        are worked out once and copied: a block average's seven wind variables share them).
    tests : mapping
        ``meaning -> (mask, description)`` or ``(mask, description, thresholds)``;
        ``meaning`` is a token (letters, digits, underscores), ``mask`` a boolean array
        broadcastable to ``ds[var]`` that is True where the test *fails* (value suspect or
        bad), ``thresholds`` a mapping of the test's declared threshold attributes
        (:data:`QC_TESTS`) to the values used (None: not used, e.g. an open side).
        Tests already present with the same meaning are OR-ed together (a threshold given
        again replaces the earlier value). Lazy (dask) masks or data give a lazy
        ``qc_<var>``; nothing is computed here.

    Returns
    -------
    xarray.Dataset
        ``ds``, with ``qc_<var>`` holding one bit per test (``flag_masks`` of
        the same integer type as the variable, ``flag_meanings``,
        ``flag_descriptions``, ``flag_assessments``, the thresholds) and
        ``ancillary_variables`` set on ``var``.

    Raises
    ------
    ValueError
        For a meaning that is not a token, a threshold the test does not declare, or more
        than 31 tests.
    """
    names = [var] if isinstance(var, str) else list(var)
    fresh: dict[tuple[Hashable, ...], tuple[xr.Variable, dict[str, Any]]] = {}
    for name in names:
        data = ds[name]
        qc_name = f"qc_{name}"
        if qc_name in ds:
            values, flags = _bits(ds, name, tests)
        elif data.dims in fresh:
            values, flags = fresh[data.dims]
            values = values.copy(deep=True)
            flags = {**flags, "flag_masks": flags["flag_masks"].copy()}
        else:
            values, flags = _bits(ds, name, tests)
            fresh[data.dims] = values, flags
        attrs = dict(ds[qc_name].attrs) if qc_name in ds else {}
        attrs.update(cf_attrs(qc_name))
        attrs.update(flags)
        ds[qc_name] = xr.Variable(data.dims, values.transpose(*data.dims).data, attrs=attrs)
        ancillary = data.attrs.get("ancillary_variables", "").split()
        if qc_name not in ancillary:
            ancillary.append(qc_name)
        ds[name].attrs["ancillary_variables"] = " ".join(ancillary)
    return ds


def _bits(
    ds: xr.Dataset, var: str, tests: Mapping[str, tuple[Any, ...]]
) -> tuple[xr.Variable, dict[str, Any]]:
    """``qc_<var>``'s values with ``tests`` added, and its flag attributes (:func:`add_qc`)."""
    data = ds[var]
    qc_name = f"qc_{var}"
    if qc_name in ds:
        qc = ds[qc_name]
        values = qc.variable.astype(_QC_DTYPE)
        meanings = qc.attrs["flag_meanings"].split()
        masks = [int(m) for m in np.atleast_1d(qc.attrs["flag_masks"])]
        descriptions = _split_descriptions(qc.attrs.get("flag_descriptions", ""), len(meanings))
    else:
        values = xr.zeros_like(data.variable, dtype=_QC_DTYPE)
        meanings, masks, descriptions = [], [], []
    limits: dict[str, Any] = {}
    for meaning, (mask, description, *rest) in tests.items():
        if not _TOKEN.match(meaning):
            raise ValueError(f"QC meaning {meaning!r} must be a token")
        limits.update(_thresholds(qc_name, meaning, rest[0] if rest else None))
        if meaning in meanings:
            bit = masks[meanings.index(meaning)]
        else:
            if len(masks) >= 31:
                raise ValueError(f"{qc_name}: more than 31 QC tests")
            bit = 1 << len(masks)
            meanings.append(meaning)
            masks.append(bit)
            descriptions.append(description.replace("|", "/"))
        values = values | _on_dims(mask, data) * _QC_DTYPE(bit)
    flags = dict(
        flag_masks=np.array(masks, dtype=_QC_DTYPE),
        flag_meanings=" ".join(meanings),
        flag_descriptions=" | ".join(descriptions),
        flag_assessments=" ".join(assessment_of(m) for m in meanings),
        **limits,
    )
    return values, flags


def _thresholds(qc_name: str, meaning: str, given: Mapping[str, Any] | None) -> dict[str, Any]:
    """A test's thresholds as attributes (float64), checked against its declaration."""
    if not given:
        return {}
    declared = QC_TESTS[meaning].thresholds if meaning in QC_TESTS else {}
    out = {}
    for name, value in given.items():
        if name not in declared:
            raise ValueError(
                f"{qc_name}: {meaning} declares no threshold {name!r} in contract/qc_tests.yaml"
                f" (it declares {sorted(declared) or 'none'})"
            )
        if value is not None:
            out[name] = np.float64(value)
    return out


def _on_dims(mask: np.ndarray | xr.DataArray, data: xr.DataArray) -> xr.Variable:
    """A test's mask as a boolean variable on ``data``'s dimensions, lazy if it is lazy.

    A DataArray whose dimensions are among ``data``'s (same sizes) is broadcast by name;
    anything else (a NumPy array) by position, as NumPy broadcasts it.
    """
    if isinstance(mask, xr.DataArray) and all(
        data.sizes.get(d) == n for d, n in mask.sizes.items()
    ):
        order = [d for d in data.dims if d in mask.dims]
        var = mask.variable.transpose(*order).astype(bool)
        return var.set_dims({d: data.sizes[d] for d in data.dims})
    arr = mask.values if isinstance(mask, xr.DataArray) else np.asarray(mask)
    return xr.Variable(data.dims, np.broadcast_to(arr.astype(bool), data.shape))


def _split_descriptions(text: str, n: int) -> list[str]:
    parts = [p.strip() for p in text.split("|")] if text else []
    return (parts + [""] * n)[:n]


def qc_mask(
    ds: xr.Dataset,
    var: str,
    meanings: Iterable[str] | None = None,
    *,
    assessments: Iterable[str] | None = None,
) -> xr.DataArray:
    """Return True where any (or any of the given) QC tests of ``var`` failed.

    Parameters
    ----------
    ds : xarray.Dataset
    var : str
        Data variable name.
    meanings : iterable of str, optional
        Test meanings to consider; all tests when omitted. Unknown meanings
        are ignored (the test was not run, so it cannot have failed).
    assessments : iterable of str, optional
        Only tests of these assessments (``["Bad"]``: leave the merely suspect values in),
        as ``flag_assessments`` gives them (the declared ones where a file has none).

    Returns
    -------
    xarray.DataArray
        Boolean mask shaped like ``ds[var]``.
    """
    qc_name = f"qc_{var}"
    if qc_name not in ds:
        return xr.zeros_like(ds[var], dtype=bool)
    qc = ds[qc_name]
    names = qc.attrs["flag_meanings"].split()
    masks = np.atleast_1d(qc.attrs["flag_masks"])
    wanted = set(names if meanings is None else meanings)
    if assessments is not None:
        kinds = set(assessments)
        wanted = {n for n, a in zip(names, _assessments(qc), strict=True) if a in kinds} & wanted
    bits = 0
    for name, mask in zip(names, masks, strict=True):
        if name in wanted:
            bits |= int(mask)
    return (qc & bits) != 0


def _assessments(qc: xr.DataArray) -> list[str]:
    """``flag_assessments`` of a QC variable (the declared ones where it has none)."""
    names = str(qc.attrs.get("flag_meanings", "")).split()
    given = str(qc.attrs.get("flag_assessments", "")).split()
    return given if len(given) == len(names) else [assessment_of(n) for n in names]


def qc_tests(ds: xr.Dataset, var: str) -> list[dict[str, Any]]:
    """The QC tests of ``var`` as its ``qc_<var>`` variable records them.

    Parameters
    ----------
    ds : xarray.Dataset
    var : str
        Data variable name.

    Returns
    -------
    list of dict
        One per bit, in bit order: ``bit``, ``meaning``, ``assessment``, ``description``
        (the run's ``flag_descriptions`` entry) and ``thresholds`` (the declared threshold
        attributes present on ``qc_<var>``); empty when ``var`` has no QC variable.
    """
    qc_name = f"qc_{var}"
    if qc_name not in ds:
        return []
    qc = ds[qc_name]
    meanings, masks, descriptions = _layout(qc)
    out = []
    for meaning, mask, text, assessment in zip(
        meanings, masks, descriptions, _assessments(qc), strict=True
    ):
        declared = QC_TESTS[meaning].thresholds if meaning in QC_TESTS else {}
        out.append(
            {
                "bit": mask,
                "meaning": meaning,
                "assessment": assessment,
                "description": text,
                "thresholds": {k: float(qc.attrs[k]) for k in declared if k in qc.attrs},
            }
        )
    return out


def unify_qc(datasets: Sequence[xr.Dataset]) -> list[xr.Dataset]:
    """Give datasets to be concatenated the same QC bits: the union of their tests.

    Files of one instrument need not run the same tests (a test runs only where it can
    fail, e.g. ``row_missing``), so the same bit can mean different tests in two files.
    Each ``qc_<var>`` is rewritten on the union of the tests (in order of first appearance):
    the bit of a test is the same in every dataset, a dataset that did not run a test has
    it unset, and a dataset with ``<var>`` but no ``qc_<var>`` gets one with no bit set.
    Datasets whose tests are already the same are returned unchanged; lazy data stay lazy.

    Parameters
    ----------
    datasets : sequence of xarray.Dataset

    Returns
    -------
    list of xarray.Dataset
        Shallow copies where something changed.

    Raises
    ------
    ValueError
        If the union has more than 31 tests.
    """
    out = list(datasets)
    names = list(dict.fromkeys(n for ds in out for n in ds.data_vars if str(n).startswith("qc_")))
    for qc_name in names:
        var = str(qc_name)[len("qc_") :]
        layouts = [_layout(ds[qc_name]) if qc_name in ds else None for ds in out]
        present = [lay for lay in layouts if lay is not None]
        union: dict[str, str] = {}
        for meanings, _, descriptions in present:
            for meaning, text in zip(meanings, descriptions, strict=True):
                union.setdefault(meaning, text)
        if len(union) > 31:
            raise ValueError(f"{qc_name}: more than 31 QC tests in the union of the files")
        target = list(union)
        bits = {m: 1 << i for i, m in enumerate(target)}
        flags = {
            "flag_masks": np.array([bits[m] for m in target], dtype=_QC_DTYPE),
            "flag_meanings": " ".join(target),
            "flag_descriptions": " | ".join(union[m].replace("|", "/") for m in target),
            "flag_assessments": " ".join(assessment_of(m) for m in target),
        }
        wanted = (target, [bits[m] for m in target])
        if all(
            lay is not None and (lay[0], lay[1]) == wanted
            for lay, ds in zip(layouts, out, strict=True)
            if var in ds
        ):
            continue
        for i, (ds, lay) in enumerate(zip(out, layouts, strict=True)):
            if var not in ds:
                continue
            if lay is None:
                values = xr.zeros_like(ds[var].variable, dtype=_QC_DTYPE)
                own = {**cf_attrs(qc_name), **flags}
            else:
                old = ds[qc_name].variable
                values = xr.zeros_like(old, dtype=_QC_DTYPE)
                for meaning, mask in zip(lay[0], lay[1], strict=True):
                    values = values | ((old & mask) != 0) * _QC_DTYPE(bits[meaning])
                own = {**ds[qc_name].attrs, **flags}
            copy = ds.copy(deep=False)
            copy[qc_name] = xr.Variable(values.dims, values.data, attrs=own)
            ancillary = copy[var].attrs.get("ancillary_variables", "").split()
            if qc_name not in ancillary:
                copy[var].attrs["ancillary_variables"] = " ".join([*ancillary, qc_name])
            out[i] = copy
    return out


def _layout(qc: xr.DataArray) -> tuple[list[str], list[int], list[str]]:
    meanings = str(qc.attrs.get("flag_meanings", "")).split()
    masks = [int(m) for m in np.atleast_1d(qc.attrs.get("flag_masks", []))]
    return (
        meanings,
        masks,
        _split_descriptions(qc.attrs.get("flag_descriptions", ""), len(meanings)),
    )
