"""The paper's comparison metrics: block differences, MBE, RMSE and the absolute value average.

For each block present in both series (finite vector-mean speed in both, and neither flagged
``insufficient_coverage``):

* speed difference ``dS = |V_cand| - |V_ref|``, with ``|V|`` the speed of the block's
  vector-mean wind;
* direction difference ``dD = ((D_cand - D_ref + 180) mod 360) - 180``, in [-180, 180);
* ``MBE = mean(d)``, ``RMSE = sqrt(mean(d**2))`` and ``n`` = the number of blocks.

The paper's hover table ends with an "absolute value average": the mean of the absolute
values of the per-block biases of the flights (:func:`absolute_value_average`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.errors import DataError
from windval.validation.agreement import agreement
from windval.validation.averages import COVERAGE_FLAG

__all__ = [
    "ROW_KEYS",
    "Comparison",
    "absolute_value_average",
    "block_differences",
    "compare_blocks",
    "circular_mean",
    "summary",
    "window_biases",
    "wrap_direction",
]

#: The figures every summary row has (``summary.json``: ``comparisons`` and ``truth``, beside
#: the row's ``name``): the first keys of :meth:`Comparison.to_dict`, whatever the kind of
#: comparison, and all of a row that has no figures (each None).
ROW_KEYS = (
    "reference",
    "candidate",
    "height_m",
    "period_s",
    "n",
    "speed_mbe",
    "speed_rmse",
    "direction_mbe",
    "direction_rmse",
)


def wrap_direction(difference: Any) -> Any:
    """Wrap angle differences [degree] to [-180, 180).

    Parameters
    ----------
    difference : array_like or xarray.DataArray

    Returns
    -------
    Same type as the input.

    Examples
    --------
    >>> wrap_direction(np.array([350.0 - 10.0, 10.0 - 350.0, 180.0, -180.0])).tolist()
    [-20.0, 20.0, -180.0, -180.0]
    """
    return (difference + 180.0) % 360.0 - 180.0


def circular_mean(directions: Any) -> float:
    """Unit-vector mean of directions [degree, 0..360); NaN values are ignored.

    Examples
    --------
    >>> round(circular_mean([350.0, 10.0]), 6) % 360
    0.0
    """
    d = np.asarray(directions, dtype=np.float64)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return math.nan
    # mean of the "towards" unit vectors, whose from-direction is the mean direction
    north, east = contract.wind_components(np.ones_like(d), d)
    _, mean = contract.wind_speed_direction(np.mean(north), np.mean(east))
    return float(mean)


def _present(blocks: xr.Dataset) -> xr.DataArray:
    ok = np.isfinite(blocks["wind_speed"])
    if "qc_wind_speed" in blocks:
        ok = ok & ~contract.qc_mask(blocks, "wind_speed", [COVERAGE_FLAG])
    return ok


def block_differences(
    reference: xr.Dataset, candidate: xr.Dataset, *, min_speed: float | None = None
) -> xr.Dataset:
    """Per-block speed and direction differences of two block-averaged series.

    Parameters
    ----------
    reference, candidate : xarray.Dataset
        Outputs of :func:`~windval.validation.averages.block_average` (or one ``source`` of
        :func:`~windval.validation.fuse.fuse`) on the same block grid; they are aligned on
        their common coordinates (inner join).
    min_speed : float, optional
        Direction differences only where both vector-mean speeds are at least this [m/s]
        (direction is ill-defined in light wind); default: wherever both have a direction.

    Returns
    -------
    xarray.Dataset
        ``wind_speed_reference``, ``wind_speed_candidate``, ``wind_from_direction_reference``,
        ``wind_from_direction_candidate``, ``wind_speed_difference`` and
        ``wind_from_direction_difference`` (NaN where a block is not present in both), and the
        boolean ``present``.
    """
    ref, cand = xr.align(reference, candidate, join="inner")
    if ref.sizes.get("time", 0) == 0:
        raise DataError("the reference and candidate blocks do not overlap in time")
    present = _present(ref) & _present(cand)
    s_ref = ref["wind_speed"].where(present)
    s_cand = cand["wind_speed"].where(present)
    d_ok = (
        present & np.isfinite(ref["wind_from_direction"]) & np.isfinite(cand["wind_from_direction"])
    )
    if min_speed is not None:
        d_ok = d_ok & (ref["wind_speed"] >= min_speed) & (cand["wind_speed"] >= min_speed)
    d_ref = ref["wind_from_direction"].where(d_ok)
    d_cand = cand["wind_from_direction"].where(d_ok)
    out = xr.Dataset(
        {
            "wind_speed_reference": s_ref.assign_attrs(contract.cf_attrs("wind_speed")),
            "wind_speed_candidate": s_cand.assign_attrs(contract.cf_attrs("wind_speed")),
            "wind_from_direction_reference": d_ref.assign_attrs(
                contract.cf_attrs("wind_from_direction")
            ),
            "wind_from_direction_candidate": d_cand.assign_attrs(
                contract.cf_attrs("wind_from_direction")
            ),
            "wind_speed_difference": (s_cand - s_ref).assign_attrs(
                contract.cf_attrs("wind_speed_difference")
            ),
            "wind_from_direction_difference": wrap_direction(d_cand - d_ref).assign_attrs(
                contract.cf_attrs("wind_from_direction_difference")
            ),
            "present": present,
        }
    )
    drop = [c for c in out.coords if c not in out.dims and c not in ("time", "height")]
    return out.drop_vars(drop)


def summary(differences: Any) -> tuple[int, float, float]:
    """``(n, MBE, RMSE)`` of differences, NaN ignored (NaN statistics when n = 0).

    Examples
    --------
    >>> summary([1.0, -1.0, 2.0, float("nan")])
    (3, 0.6666666666666666, 1.4142135623730951)
    """
    d = np.asarray(differences, dtype=np.float64).ravel()
    d = d[np.isfinite(d)]
    if d.size == 0:
        return 0, math.nan, math.nan
    return int(d.size), float(np.mean(d)), float(np.sqrt(np.mean(d**2)))


def absolute_value_average(biases: Any) -> float:
    """The paper's "absolute value average": the mean of the absolute values of biases.

    Parameters
    ----------
    biases : array_like
        Per-block (or per-flight) biases; NaN ignored.

    Returns
    -------
    float

    Examples
    --------
    The SA wind-speed column of the paper's hover table (m/s):

    >>> round(absolute_value_average([0.0, 0.5, -0.5, -0.1]), 3)
    0.275
    """
    b = np.abs(np.asarray(biases, dtype=np.float64).ravel())
    b = b[np.isfinite(b)]
    return float(np.mean(b)) if b.size else math.nan


@dataclass
class Comparison:
    """The result of comparing a candidate wind series with a reference.

    Attributes
    ----------
    n : int
        Blocks present in both series.
    speed_mbe, speed_rmse : float
        m/s.
    direction_mbe, direction_rmse : float
        Degrees (differences wrapped to [-180, 180)).
    n_direction : int
        Blocks with a direction in both (fewer than ``n`` with calms or ``min_speed``).
    reference_mean_speed, candidate_mean_speed : float
        Mean of the compared blocks' vector-mean speeds [m/s].
    reference_mean_direction, candidate_mean_direction : float
        Unit-vector mean of the compared blocks' directions [degree].
    blocks : xarray.Dataset
        The per-block values and differences (:func:`block_differences`).
    reference, candidate : str
        Names of the two series.
    period_s : float
        Block length [s].
    height_m : float or None
        Comparison height [m].
    notes : list of str
        How the series were selected (gates, height windows).
    mean_abs_bias : float
        Mean of the blocks' absolute speed differences [m/s] (the paper's absolute value
        average).
    agreement : dict
        The IEC-style statistics of the blocks' speeds
        (:func:`~windval.validation.agreement.agreement`):
        ``slope``, ``offset``, ``slope_origin``, ``r2``, ``speed_bins``, ``direction_sectors``.
    """

    n: int
    speed_mbe: float
    speed_rmse: float
    direction_mbe: float
    direction_rmse: float
    n_direction: int
    reference_mean_speed: float
    candidate_mean_speed: float
    reference_mean_direction: float
    candidate_mean_direction: float
    blocks: xr.Dataset
    reference: str = "reference"
    candidate: str = "candidate"
    period_s: float = math.nan
    height_m: float | None = None
    notes: list[str] = field(default_factory=list)
    mean_abs_bias: float = math.nan
    agreement: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The figures as plain JSON-ready values (NaN becomes None)."""

        def clean(x: Any) -> Any:
            if isinstance(x, float) and not math.isfinite(x):
                return None
            return x

        keys = (
            *ROW_KEYS,
            "n_direction",
            "reference_mean_speed",
            "candidate_mean_speed",
            "reference_mean_direction",
            "candidate_mean_direction",
        )
        out = {k: clean(getattr(self, k)) for k in keys}
        out["mean_abs_bias"] = clean(self.mean_abs_bias)
        for k in ("slope", "offset", "slope_origin", "r2"):
            out[k] = clean(self.agreement.get(k, math.nan))
        for k in ("speed_bins", "direction_sectors"):
            out[k] = [{f: clean(v) for f, v in row.items()} for row in self.agreement.get(k, [])]
        out["notes"] = list(self.notes)
        return out


def compare_blocks(
    reference: xr.Dataset,
    candidate: xr.Dataset,
    *,
    min_speed: float | None = None,
    names: tuple[str, str] = ("reference", "candidate"),
) -> Comparison:
    """MBE, RMSE and n of two block-averaged series (see the module docstring).

    Parameters
    ----------
    reference, candidate : xarray.Dataset
        Block averages on one grid (:func:`~windval.validation.averages.block_average`).
    min_speed : float, optional
        See :func:`block_differences`.
    names : tuple of str
        Names of the reference and candidate, for tables.

    Returns
    -------
    Comparison
    """
    # one computation of both series' blocks (lazy inputs): the figures below read them 6 times
    blocks = block_differences(reference, candidate, min_speed=min_speed).compute()
    n, s_mbe, s_rmse = summary(blocks["wind_speed_difference"].values)
    n_dir, d_mbe, d_rmse = summary(blocks["wind_from_direction_difference"].values)
    period = reference.attrs.get("averaging_period_s", math.nan)
    return Comparison(
        n=n,
        speed_mbe=s_mbe,
        speed_rmse=s_rmse,
        direction_mbe=d_mbe,
        direction_rmse=d_rmse,
        n_direction=n_dir,
        reference_mean_speed=_nanmean(blocks["wind_speed_reference"].values),
        candidate_mean_speed=_nanmean(blocks["wind_speed_candidate"].values),
        reference_mean_direction=circular_mean(blocks["wind_from_direction_reference"].values),
        candidate_mean_direction=circular_mean(blocks["wind_from_direction_candidate"].values),
        blocks=blocks,
        reference=names[0],
        candidate=names[1],
        period_s=float(period),
        mean_abs_bias=_nanmean(np.abs(blocks["wind_speed_difference"].values)),
        agreement=agreement(
            blocks["wind_speed_reference"].values,
            blocks["wind_speed_candidate"].values,
            blocks["wind_from_direction_reference"].values,
        ),
    )


def _nanmean(values: np.ndarray) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(np.mean(v)) if v.size else math.nan


def window_biases(
    reference: xr.Dataset,
    candidate: xr.Dataset,
    windows: Mapping[str, tuple[Any, Any]] | Sequence[tuple[Any, Any]],
    *,
    min_speed: float | None = None,
) -> xr.Dataset:
    """Per-block biases inside flight windows: the rows of the paper's hover table.

    Parameters
    ----------
    reference, candidate : xarray.Dataset
        Block averages on one grid.
    windows : mapping or sequence
        ``name -> (start, end)`` (or a list of ``(start, end)``, named by their start), UTC.
        A block belongs to a window when its start lies in ``[start, end)``.
    min_speed : float, optional
        See :func:`block_differences`.

    Returns
    -------
    xarray.Dataset
        On a ``row`` dimension (one per block present in both series inside a window):
        ``window`` (name), ``time`` (block start), ``wind_speed_difference``,
        ``wind_from_direction_difference``. Feed a column to :func:`absolute_value_average`.
    """
    if not isinstance(windows, Mapping):
        windows = {str(np.datetime64(start, "s")): (start, end) for start, end in windows}
    blocks = block_differences(reference, candidate, min_speed=min_speed)
    if "height" in blocks.dims:
        raise DataError("window biases need series at one height; select a height first")
    t = blocks["time"].values
    rows: dict[str, list[Any]] = {"window": [], "time": [], "speed": [], "direction": []}
    present = blocks["present"].values
    for name, (start, end) in windows.items():
        lo = np.datetime64(contract.to_utc_datetime64([start])[0])
        hi = np.datetime64(contract.to_utc_datetime64([end])[0])
        for i in np.flatnonzero((t >= lo) & (t < hi) & present):
            rows["window"].append(name)
            rows["time"].append(t[i])
            rows["speed"].append(float(blocks["wind_speed_difference"].values[i]))
            rows["direction"].append(float(blocks["wind_from_direction_difference"].values[i]))
    return xr.Dataset(
        {
            "window": ("row", np.array(rows["window"], dtype=object)),
            "time": ("row", np.array(rows["time"], dtype="datetime64[ns]")),
            "wind_speed_difference": (
                "row",
                np.array(rows["speed"], dtype=np.float64),
                contract.cf_attrs("wind_speed_difference"),
            ),
            "wind_from_direction_difference": (
                "row",
                np.array(rows["direction"], dtype=np.float64),
                contract.cf_attrs("wind_from_direction_difference"),
            ),
        }
    )
