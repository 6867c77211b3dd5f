"""Indicators: computations whose input units and output attributes are declared once.

xclim's pattern: a computation is decorated with :func:`indicator`, and its declaration in
``contract/indicators.yaml`` says which units its inputs must have and which ``cell_methods``
and ``history`` its output gets. The decorator

1. checks the units of every declared input present in the dataset (by name, or by CF
   standard name) with pint (:func:`windval.contract.in_units`, the one registry of
   :mod:`windval.config.units`): units of another kind, or units pint does not know, are a
   one-line :class:`~windval.errors.DataError` before anything is computed (a declared input
   without ``units`` is left to the computation, which refuses it if it uses it);
2. runs the computation, which returns the output dataset and the values it worked out
   (e.g. the sampling interval) as template fields;
3. writes on the output the ``units`` of every variable and coordinate from the CF
   catalogue (:func:`windval.contract.cf_attrs`), the declared ``cell_methods`` on the
   declared variables, and appends the declared ``history`` line; templates are filled from
   the call's arguments and the computation's fields.

So no computation writes ``units``, ``cell_methods`` or ``history`` by hand.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import xarray as xr
import yaml

from windval.contract.attrs import append_history
from windval.contract.catalogue import cf_attrs, in_catalogue
from windval.contract.checks import by_standard_name, in_units

__all__ = ["INDICATORS", "Indicator", "indicator", "check_input_units"]

#: The declarations (``contract/indicators.yaml``).
INDICATORS_FILE = Path(__file__).with_name("indicators.yaml")

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class Indicator:
    """One declared computation (an entry of ``contract/indicators.yaml``)."""

    name: str
    inputs: Mapping[str, str]
    cell_methods_variables: tuple[str, ...]
    cell_methods: str | None
    history: str

    def finish(self, out: xr.Dataset, fields: Mapping[str, Any]) -> xr.Dataset:
        """Write the catalogue's units, the cell methods and the history on ``out``."""
        for name in out.variables:
            units = _catalogue_units(str(name))
            if units is not None and out[name].dtype.kind not in "mM":  # times: encoding's
                out[name].attrs["units"] = units
        if self.cell_methods is not None:
            text = self.cell_methods.format(**fields)
            for name in self.cell_methods_variables:
                if name in out:
                    out[name].attrs["cell_methods"] = text
        return append_history(out, self.history.format(**fields))


def _catalogue_units(name: str) -> str | None:
    """The catalogue's ``units`` of a variable (None: not in it, or a template with fields)."""
    if not in_catalogue(name):
        return None
    try:
        return cf_attrs(name).get("units")
    except KeyError:
        return None


def _load(path: Path = INDICATORS_FILE) -> dict[str, Indicator]:
    table = yaml.safe_load(path.read_text(encoding="utf-8"))
    out = {}
    for name, entry in table.items():
        cell = entry.get("cell_methods") or {}
        out[name] = Indicator(
            name=name,
            inputs=dict(entry.get("inputs") or {}),
            cell_methods_variables=tuple(cell.get("variables", ())),
            cell_methods=cell.get("value"),
            history=entry["history"],
        )
    return out


#: Every declared computation, by name.
INDICATORS: dict[str, Indicator] = _load()


def check_input_units(ds: xr.Dataset, inputs: Mapping[str, str]) -> None:
    """Refuse declared inputs whose ``units`` are not convertible to the declared ones.

    Parameters
    ----------
    ds : xarray.Dataset
    inputs : mapping
        Variable or CF standard name -> units (UDUNITS) it must be convertible to.

    Raises
    ------
    DataError
        One line naming the variable, its units and what they should be.
    """
    source = ds.attrs.get("raw_files") or ds.encoding.get("source")
    for name, units in inputs.items():
        try:
            da = ds[name] if name in ds.variables else by_standard_name(ds, name)
        except KeyError:
            continue
        if da.attrs.get("units") is not None:
            in_units(da, units, source=None if source is None else str(source))


def indicator(name: str) -> Callable[[F], F]:
    """Make a computation the indicator ``name`` of ``contract/indicators.yaml``.

    The computation takes the dataset first and returns ``(output, fields)``; the decorated
    function returns the output only (see the module docstring).

    Parameters
    ----------
    name : str
        An entry of :data:`INDICATORS`.

    Returns
    -------
    callable
        The decorator.
    """
    spec = INDICATORS[name]

    def decorate(compute: F) -> F:
        signature = inspect.signature(compute)

        @functools.wraps(compute)
        def wrapper(*args: Any, **kwargs: Any) -> xr.Dataset:
            bound = signature.bind(*args, **kwargs)
            bound.apply_defaults()
            ds = next(iter(bound.arguments.values()))
            check_input_units(ds, spec.inputs)
            out, fields = compute(*args, **kwargs)
            return spec.finish(out, {**bound.arguments, **fields})

        wrapper.indicator = spec  # type: ignore[attr-defined]
        return wrapper  # type: ignore[return-value]

    return decorate
