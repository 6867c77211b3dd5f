"""Bit-packed quality flags: one ``qc_<var>`` integer variable per data variable."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import xarray as xr

from windval.contract.catalogue import cf_attrs

_QC_DTYPE = np.int32


_TOKEN = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def add_qc(
    ds: xr.Dataset,
    var: str,
    tests: Mapping[str, tuple[np.ndarray | xr.DataArray, str]],
) -> xr.Dataset:
    """Add bit-packed quality tests to ``qc_<var>`` (created if absent).

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset holding ``var``; modified in place and returned.
    var : str
        Name of the data variable the tests describe.
    tests : mapping
        ``meaning -> (mask, description)``; ``meaning`` is a token
        (letters, digits, underscores), ``mask`` a boolean array broadcastable
        to ``ds[var]`` that is True where the test *fails* (value suspect or bad).
        Tests already present with the same meaning are OR-ed together. Lazy (dask)
        masks or data give a lazy ``qc_<var>``; nothing is computed here.

    Returns
    -------
    xarray.Dataset
        ``ds``, with ``qc_<var>`` holding one bit per test (``flag_masks`` of
        the same integer type as the variable, ``flag_meanings``,
        ``flag_descriptions``) and ``ancillary_variables`` set on ``var``.
    """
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
    for meaning, (mask, description) in tests.items():
        if not _TOKEN.match(meaning):
            raise ValueError(f"QC meaning {meaning!r} must be a token")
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
    attrs = dict(ds[qc_name].attrs) if qc_name in ds else {}
    attrs.update(cf_attrs(qc_name))
    attrs.update(
        flag_masks=np.array(masks, dtype=_QC_DTYPE),
        flag_meanings=" ".join(meanings),
        flag_descriptions=" | ".join(descriptions),
    )
    ds[qc_name] = xr.Variable(data.dims, values.transpose(*data.dims).data, attrs=attrs)
    ancillary = data.attrs.get("ancillary_variables", "").split()
    if qc_name not in ancillary:
        ancillary.append(qc_name)
    ds[var].attrs["ancillary_variables"] = " ".join(ancillary)
    return ds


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


def qc_mask(ds: xr.Dataset, var: str, meanings: Iterable[str] | None = None) -> xr.DataArray:
    """Return True where any (or any of the given) QC tests of ``var`` failed.

    Parameters
    ----------
    ds : xarray.Dataset
    var : str
        Data variable name.
    meanings : iterable of str, optional
        Test meanings to consider; all tests when omitted. Unknown meanings
        are ignored (the test was not run, so it cannot have failed).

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
    bits = 0
    for name, mask in zip(names, masks, strict=True):
        if name in wanted:
            bits |= int(mask)
    return (qc & bits) != 0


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
