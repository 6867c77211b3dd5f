"""Compare two wind datasets at one height: the API behind ``windval compare``.

Both series are cut to the comparison height, block-averaged on the same UTC-aligned grid
(:func:`~windval.validation.averages.block_average`) and compared block by block
(:func:`~windval.validation.metrics.compare_blocks`).

How each kind of dataset is cut to a height ``H``:

* a profiler (``height`` dimension): the nearest gate, if within ``height_tolerance``
  (default: half the median gate spacing);
* a UAS track (``height`` variable on ``time``): the samples within ``height_tolerance``
  of ``H`` (default 5 m, half the paper's 10-m bins);
* a point sensor (no height, or a scalar one, or the ``measurement_height_agl_m``
  attribute): used as it is; when its height is known and differs from ``H`` by more than
  the tolerance (default 5 m) that is an error.

A series with speed but no direction (the tilt method without a heading: components NaN
where the speed is valid; a file with ``wind_speed`` alone) is compared by its scalar speed:
both series are made :func:`~windval.validation.averages.speed_only`, the block means of
speed are compared, the direction results are NaN and a note says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr

from windval.errors import ConfigError, DataError
from windval.validation.averages import (
    DEFAULT_MIN_COVERAGE,
    block_average,
    has_direction,
    speed_only,
    track_variable,
)
from windval.validation.metrics import Comparison, compare_blocks

__all__ = ["compare", "compare_each", "averaged", "compare_averaged", "at_height", "point_height"]

#: Default tolerance for UAS tracks and point sensors [m].
POINT_TOLERANCE_M = 5.0

#: Coordinates of where each series was measured, dropped before the block comparison (two
#: stations' ``station`` names or positions differ, and would conflict).
_SITE_COORDS = ("height", "latitude", "longitude", "beam_zenith", "station", "trajectory")


def point_height(ds: xr.Dataset) -> float | None:
    """The measurement height of a point sensor [m], if the dataset says it."""
    if "height" in ds.coords and ds["height"].ndim == 0:
        return float(ds["height"].values)
    value = ds.attrs.get("measurement_height_agl_m")
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None


def at_height(
    ds: xr.Dataset, height: float | None, *, tolerance: float | None = None
) -> tuple[xr.Dataset, str]:
    """Cut a wind dataset to one height (see the module docstring).

    Parameters
    ----------
    ds : xarray.Dataset
    height : float or None
        Metres above ground; may be None only for point sensors and single-gate profilers.
    tolerance : float, optional
        Metres; defaults as in the module docstring.

    Returns
    -------
    dataset : xarray.Dataset
        Without a ``height`` dimension.
    note : str
        What was selected, for reports.
    """
    for name, value in (("height", height), ("height tolerance", tolerance)):
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise ConfigError(f"the comparison {name} must be a finite number >= 0, not {value!r}")
    if "height" in ds.dims:
        gates = np.asarray(ds["height"].values, dtype=np.float64)
        if height is None:
            if gates.size != 1:
                raise ConfigError(
                    f"the dataset is a profile ({gates.size} gates, {gates.min():g}-"
                    f"{gates.max():g} m): give the comparison height (--height)"
                )
            height = float(gates[0])
        if tolerance is None:
            steps = np.diff(np.sort(gates))
            tolerance = float(np.median(steps)) / 2 if steps.size else POINT_TOLERANCE_M
        i = int(np.argmin(np.abs(gates - height)))
        if abs(gates[i] - height) > tolerance + 1e-9:
            raise DataError(
                f"no gate within {tolerance:g} m of {height:g} m (nearest: {gates[i]:g} m)"
            )
        return ds.isel(height=i), f"gate {gates[i]:g} m"
    if track_variable(ds, "height") is not None:
        if height is None:
            return ds, "all samples of the track"
        tol = POINT_TOLERANCE_M if tolerance is None else tolerance
        h = np.asarray(ds["height"].values, dtype=np.float64)
        keep = np.flatnonzero(np.abs(h - height) <= tol)
        if keep.size == 0:
            raise DataError(f"no sample of the track within {tol:g} m of {height:g} m")
        return ds.isel(time=keep), f"{keep.size} track samples within {tol:g} m of {height:g} m"
    known = point_height(ds)
    if height is not None and known is not None:
        tol = POINT_TOLERANCE_M if tolerance is None else tolerance
        if abs(known - height) > tol:
            raise DataError(
                f"the point sensor measures at {known:g} m, not within {tol:g} m of {height:g} m"
            )
    where = f"point sensor at {known:g} m" if known is not None else "point sensor"
    return ds, where


def compare(
    reference: xr.Dataset,
    candidate: xr.Dataset,
    period: str | float = "300s",
    height: float | None = None,
    *,
    min_coverage: float = DEFAULT_MIN_COVERAGE,
    height_tolerance: float | None = None,
    min_speed: float | None = None,
    names: tuple[str, str] = ("reference", "candidate"),
) -> Comparison:
    """Compare a candidate wind series with a reference at one height.

    Parameters
    ----------
    reference, candidate : xarray.Dataset
        Any wind datasets windval reads (sonic, SoDAR, UAS estimate, CF NetCDF with the wind
        standard names, converted by their ``units``); dask-backed data work.
    period : str or float
        Block length (``"300s"``; must divide 24 h).
    height : float, optional
        Comparison height [m above ground]; needed for profilers.
    min_coverage : float
        Minimum block coverage (see :func:`~windval.validation.averages.block_average`).
    height_tolerance : float, optional
        See :func:`at_height`.
    min_speed : float, optional
        Direction differences only where both block speeds reach it [m/s].
    names : tuple of str
        Labels of the two series.

    Returns
    -------
    Comparison
        ``n``, ``speed_mbe``, ``speed_rmse``, ``direction_mbe``, ``direction_rmse`` and the
        per-block values (``blocks``).

    Raises
    ------
    DataError
        When a dataset has no wind, or a wind variable has no units or units that are not a
        speed (an angle for a direction), see :func:`~windval.validation.averages.wind_vector`.

    Examples
    --------
    >>> import windval
    >>> sonic = windval.open_dataset("sonic.txt")  # doctest: +SKIP
    >>> sodar = windval.open_dataset("20180605.dat", utc_offset=-4)  # doctest: +SKIP
    >>> result = compare(sonic, sodar, "300s", height=10)  # doctest: +SKIP
    >>> result.speed_mbe, result.direction_rmse  # doctest: +SKIP
    """
    return compare_each(
        reference,
        {names[1]: candidate},
        period,
        height,
        min_coverage=min_coverage,
        height_tolerance=height_tolerance,
        min_speed=min_speed,
        reference_name=names[0],
    )[names[1]]


def averaged(
    ds: xr.Dataset,
    period: str | float = "300s",
    height: float | None = None,
    *,
    min_coverage: float = DEFAULT_MIN_COVERAGE,
    height_tolerance: float | None = None,
    scalar: bool = False,
) -> tuple[xr.Dataset, str]:
    """One series of a comparison: cut to the height and block-averaged.

    What :func:`compare` does to each of its inputs; a series compared with several others
    (a reference against every model's estimate) is averaged once with this and compared
    with :func:`compare_averaged`.

    Parameters
    ----------
    ds : xarray.Dataset
    period, height, min_coverage, height_tolerance
        As in :func:`compare`.
    scalar : bool
        Make the series :func:`~windval.validation.averages.speed_only` first.

    Returns
    -------
    blocks : xarray.Dataset
        :func:`~windval.validation.averages.block_average` of the series at the height.
    note : str
        What :func:`at_height` selected.
    """
    cut, note = at_height(speed_only(ds) if scalar else ds, height, tolerance=height_tolerance)
    return block_average(cut, period, min_coverage=min_coverage), note


def compare_averaged(
    reference: tuple[xr.Dataset, str],
    candidate: tuple[xr.Dataset, str],
    *,
    height: float | None = None,
    min_speed: float | None = None,
    names: tuple[str, str] = ("reference", "candidate"),
    without_direction: Sequence[str] = (),
) -> Comparison:
    """Compare two series already averaged by :func:`averaged` (the second half of
    :func:`compare`).

    Parameters
    ----------
    reference, candidate : tuple
        ``(blocks, note)`` as :func:`averaged` returns them, on the same period.
    height, min_speed, names
        As in :func:`compare`.
    without_direction : sequence of str
        The names of the series that have no direction, when both were averaged
        ``scalar``: the direction results are NaN and a note says so.

    Returns
    -------
    Comparison
    """
    (ref_blocks, ref_note), (cand_blocks, cand_note) = reference, candidate
    ref_blocks, cand_blocks = (
        b.drop_vars([c for c in _SITE_COORDS if c in b.coords]) for b in (ref_blocks, cand_blocks)
    )
    result = compare_blocks(ref_blocks, cand_blocks, min_speed=min_speed, names=names)
    result.height_m = None if height is None else float(height)
    result.notes = [f"{names[0]}: {ref_note}", f"{names[1]}: {cand_note}"]
    if without_direction:
        result.direction_mbe = result.direction_rmse = math.nan
        result.reference_mean_direction = result.candidate_mean_direction = math.nan
        result.n_direction = 0
        verb = "has" if len(without_direction) == 1 else "have"
        result.notes.append(
            "speed only: block means of scalar speed "
            f"({' and '.join(without_direction)} {verb} no direction)"
        )
    if result.n == 0:
        result.notes.append("no block is present in both series")
    if not math.isfinite(result.period_s):
        result.period_s = float(ref_blocks.attrs["averaging_period_s"])
    return result


def compare_each(
    reference: xr.Dataset,
    candidates: Mapping[str, xr.Dataset],
    period: str | float = "300s",
    height: float | None = None,
    *,
    min_coverage: float = DEFAULT_MIN_COVERAGE,
    height_tolerance: float | None = None,
    min_speed: float | None = None,
    reference_name: str = "reference",
) -> dict[str, Comparison]:
    """Compare several candidates with one reference, averaging the reference once.

    Each result is what :func:`compare` gives for that pair (the reference is averaged
    once for the candidates with direction and once, speed only, for those without).

    Parameters
    ----------
    reference : xarray.Dataset
    candidates : mapping
        Candidate name -> wind dataset.
    period, height, min_coverage, height_tolerance, min_speed
        As in :func:`compare`.
    reference_name : str
        The reference's label.

    Returns
    -------
    dict
        Candidate name -> :class:`~windval.validation.metrics.Comparison`.
    """
    options = {"min_coverage": min_coverage, "height_tolerance": height_tolerance}
    ref_direction = has_direction(reference)
    ref_sides: dict[bool, tuple[xr.Dataset, str]] = {}
    out = {}
    for name, candidate in candidates.items():
        directions = [(reference_name, ref_direction), (name, has_direction(candidate))]
        scalar = not all(d for _, d in directions)
        if scalar not in ref_sides:
            ref_sides[scalar] = averaged(reference, period, height, **options, scalar=scalar)
        out[name] = compare_averaged(
            ref_sides[scalar],
            averaged(candidate, period, height, **options, scalar=scalar),
            height=height,
            min_speed=min_speed,
            names=(reference_name, name),
            without_direction=[n for n, d in directions if scalar and not d],
        )
    return out
