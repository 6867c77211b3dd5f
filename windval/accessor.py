"""``ds.windval``: the windval API as methods of a dataset, for notebooks.

Registered when :mod:`windval.api` is first imported (``windval.open_dataset`` and the other
openers import it) or when the ``engine="windval"`` backend, or a format's engine, opens a
file; ``import windval`` alone imports no xarray. Each method calls the function it names
and computes nothing of its own::

    ds = windval.open_dataset("sodar.sdr")
    blocks = ds.windval.block_average("300s")
    bad = ds.windval.qc_mask("wind_speed")
    speed, direction = ds.windval.speed_direction()
    result = ds.windval.compare(sonic, height=10)  # ds is the reference
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import xarray as xr

from windval import contract
from windval.validation.averages import block_average, profile_average, speed_direction
from windval.validation.compare import compare
from windval.validation.metrics import Comparison

__all__ = ["WindvalAccessor"]


@xr.register_dataset_accessor("windval")
class WindvalAccessor:
    """windval's functions on one dataset (``ds.windval.<method>``).

    Parameters
    ----------
    ds : xarray.Dataset
        Any windval (or CF) wind dataset.
    """

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds

    def block_average(self, period: str | float = "300s", **options: Any) -> xr.Dataset:
        """:func:`windval.validation.averages.block_average` of this dataset."""
        return block_average(self._ds, period, **options)

    def profile_average(self, bin_size: float = 10.0, **options: Any) -> xr.Dataset:
        """:func:`windval.validation.averages.profile_average` of this dataset (a UAS track)."""
        return profile_average(self._ds, bin_size, **options)

    def qc_mask(
        self,
        var: str,
        meanings: Iterable[str] | None = None,
        *,
        assessments: Iterable[str] | None = None,
    ) -> xr.DataArray:
        """:func:`windval.contract.qc_mask`: True where any (or the given) QC tests of ``var``
        failed (only tests of the given ``assessments``, e.g. ``["Bad"]``, when given)."""
        return contract.qc_mask(self._ds, var, meanings, assessments=assessments)

    def qc_tests(self, var: str) -> list[dict[str, Any]]:
        """:func:`windval.contract.qc_tests`: the QC tests of ``var`` as written on
        ``qc_<var>`` (bit, meaning, assessment, description, thresholds)."""
        return contract.qc_tests(self._ds, var)

    def speed_direction(self) -> tuple[xr.DataArray, xr.DataArray]:
        """:func:`windval.validation.averages.speed_direction` of this dataset's wind:
        (speed in m s-1, from-direction in degrees)."""
        return speed_direction(self._ds)

    def compare(self, candidate: xr.Dataset, **options: Any) -> Comparison:
        """:func:`windval.validation.compare.compare` with this dataset as the reference."""
        return compare(self._ds, candidate, **options)
