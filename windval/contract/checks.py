"""Lookups and checks against the data contract."""

from __future__ import annotations

import numpy as np
import xarray as xr

from windval.config.units import conversion_factor, is_angle, is_convertible
from windval.contract.catalogue import VARIABLES
from windval.errors import DataError

#: What a target unit measures, for the errors of :func:`in_units`.
_KIND = {"m s-1": "a speed", "degree": "an angle", "rad": "an angle", "s": "a time"}


def by_standard_name(ds: xr.Dataset, standard_name: str) -> xr.DataArray:
    """Find the primary variable with a given CF ``standard_name``.

    The variable named exactly ``standard_name`` wins; otherwise the single
    variable carrying that standard name.

    Parameters
    ----------
    ds : xarray.Dataset
    standard_name : str

    Returns
    -------
    xarray.DataArray

    Raises
    ------
    KeyError
        If no variable, or several without one named after the standard name,
        carry it.
    """
    if standard_name in ds.variables and (
        ds[standard_name].attrs.get("standard_name") == standard_name
    ):
        return ds[standard_name]
    found = [
        name for name, v in ds.variables.items() if v.attrs.get("standard_name") == standard_name
    ]
    if len(found) == 1:
        return ds[found[0]]
    if not found:
        raise KeyError(f"no variable with standard_name {standard_name!r}")
    raise KeyError(f"several variables with standard_name {standard_name!r}: {found}")


def in_units(da: xr.DataArray, to: str, *, source: str | None = None) -> xr.DataArray:
    """A variable converted by its ``units`` attribute to ``to`` (checked where data enter).

    A foreign CF NetCDF may hold wind in ``cm s-1``, ``knot`` or a direction in ``rad``;
    this converts it with pint (:mod:`windval.config.units`). A variable already in ``to``
    comes back unchanged (the same object), as every reader's output and windval's own files
    do. An angle (``to = "degree"`` or ``"rad"``) must be in an angle unit, not merely
    dimensionless.

    Parameters
    ----------
    da : xarray.DataArray
        A named variable; numpy- or dask-backed.
    to : str
        The units wanted (``"m s-1"``, ``"degree"``, ``"s"`` ...).
    source : str, optional
        The file the variable came from, for the error.

    Returns
    -------
    xarray.DataArray
        In ``to``, with ``units = to`` and its other attributes kept.

    Raises
    ------
    DataError
        When the variable has no ``units``, units pint does not know, or units of another
        kind (e.g. ``K`` for a wind component); the message names the variable and its units.

    Examples
    --------
    >>> u = xr.DataArray([150.0, -20.0], dims="time", name="u", attrs={"units": "cm s-1"})
    >>> in_units(u, "m s-1").values.tolist()
    [1.5, -0.2]
    """
    units = da.attrs.get("units")
    standard_name = da.attrs.get("standard_name")
    what = f"variable {da.name!r}" + (f" ({standard_name})" if standard_name else "")
    kind = _KIND.get(to, f"in units convertible to {to!r}")
    if units is None or not str(units).strip():
        raise DataError(
            f"{what} has no units attribute; windval needs {kind} (e.g. units = {to!r})",
            path=source,
        )
    units = str(units)
    if not (is_angle(units) if to in ("degree", "rad") else is_convertible(units, to)):
        raise DataError(
            f"{what} has units {units!r}, which are not {kind} (convertible to {to!r})",
            path=source,
        )
    factor = conversion_factor(units, to)
    if factor == 1.0:
        return da
    return da.copy(data=da.data * factor).assign_attrs(units=to)


def validate(ds: xr.Dataset) -> list[str]:
    """Check a dataset against the data contract.

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    list of str
        Problems found; empty when the dataset follows the contract.
    """
    problems: list[str] = []
    for key in ("Conventions", "title", "source", "history", "references", "raw_files"):
        if key not in ds.attrs:
            problems.append(f"global attribute {key!r} missing")
    if "time" in ds.coords:
        t = ds["time"].values
        if not np.issubdtype(t.dtype, np.datetime64):
            problems.append("time is not datetime64")
        elif t.size > 1 and not bool(np.all(np.diff(t) > np.timedelta64(0, "ns"))):
            problems.append("time is not strictly increasing")
        elif np.isnat(t).any():
            problems.append("time contains NaT")
    if "height" in ds.coords:
        h = ds["height"]
        if h.attrs.get("units") != "m" or h.attrs.get("positive") != "up":
            problems.append("height must have units 'm' and positive 'up'")
    for name, var in ds.data_vars.items():
        if name.startswith("qc_"):
            problems.extend(_check_qc(name, var))
            continue
        if np.issubdtype(var.dtype, np.floating) and "units" not in var.attrs:
            problems.append(f"{name}: units missing")
        expected = VARIABLES.get(name, {}).get("standard_name")
        if expected is not None and var.attrs.get("standard_name") != expected:
            problems.append(f"{name}: standard_name must be {expected!r}")
        for anc in var.attrs.get("ancillary_variables", "").split():
            if anc not in ds:
                problems.append(f"{name}: ancillary variable {anc!r} missing")
    return problems


def _check_qc(name: str, var: xr.DataArray) -> list[str]:
    problems = []
    if not np.issubdtype(var.dtype, np.integer):
        problems.append(f"{name}: QC variable must be integer")
    masks = var.attrs.get("flag_masks")
    meanings = var.attrs.get("flag_meanings", "")
    if masks is None:
        problems.append(f"{name}: flag_masks missing")
    else:
        masks = np.atleast_1d(masks)
        if masks.dtype != var.dtype:
            problems.append(f"{name}: flag_masks dtype {masks.dtype} differs from {var.dtype}")
        if len(masks) != len(meanings.split()):
            problems.append(f"{name}: flag_masks and flag_meanings differ in length")
    return problems
