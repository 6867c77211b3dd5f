"""Agreement statistics the way wind-energy validation reports them (IEC 61400-12-1 Annex L).

Remote sensors are verified against a mast with a regression of the candidate's block means
on the reference's, per height, and with the errors binned by the reference's speed and
direction (IEC 61400-12-1:2017 Annex L; the Carbon Trust OWA roadmap's acceptance KPIs for
10-min means are a slope of 0.98-1.02 and R² > 0.98). For paired block means ``x``
(reference) and ``y`` (candidate), finite in both:

* ``slope``, ``offset``: ordinary least squares ``y = slope·x + offset``;
* ``slope_origin``: least squares through the origin, ``Σxy / Σx²``;
* ``r2``: the coefficient of determination of the least-squares line, ``1 − SSE/SST``
  (equal to the squared Pearson correlation);
* ``n``: the concurrent blocks;
* ``speed_bins``: per bin ``[low, high)`` of the reference's speed (1 m/s wide by default),
  ``n``, ``speed_mbe = mean(y − x)`` and ``speed_rmse = sqrt(mean((y − x)²))``;
* ``direction_sectors``: the same per sector ``[low, high)`` of the reference's direction
  (30° wide by default, the first starting at 0°; directions wrapped to [0, 360)).

Empty bins are left out. A statistic that needs more points than there are (a line through
fewer than two distinct reference values) is NaN. The functions take numpy arrays and are
pure; :class:`~windval.validation.metrics.Comparison` carries their result.

:func:`pooled` combines several comparisons (flights, height bins) into one figure from their
rows alone: with ``n_i`` blocks, ``MBE_i`` and ``RMSE_i`` per row, the pooled
``MBE = Σ n_i MBE_i / Σ n_i`` and ``RMSE = sqrt(Σ n_i RMSE_i² / Σ n_i)`` are exactly the MBE
and RMSE of all the blocks together; directions likewise with ``n_direction``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["agreement", "binned_errors", "linear_agreement", "pooled"]


def _pairs(reference: Any, candidate: Any) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(reference, dtype=float).ravel()
    y = np.asarray(candidate, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"reference and candidate differ in length ({x.size} and {y.size})")
    keep = np.isfinite(x) & np.isfinite(y)
    return x[keep], y[keep]


def linear_agreement(reference: Any, candidate: Any) -> dict[str, float | int]:
    """Least-squares line, line through the origin and R² of candidate on reference.

    Parameters
    ----------
    reference, candidate : array_like
        Paired block means (e.g. wind speed in m/s); pairs with a NaN are left out.

    Returns
    -------
    dict
        ``n``, ``slope``, ``offset``, ``slope_origin``, ``r2`` (NaN where undefined).

    Examples
    --------
    >>> d = linear_agreement([1.0, 2.0, 3.0], [1.1, 2.1, 3.1])
    >>> round(d["slope"], 6), round(d["offset"], 6), d["n"]
    (1.0, 0.1, 3)
    """
    x, y = _pairs(reference, candidate)
    n = int(x.size)
    out: dict[str, float | int] = {
        "n": n,
        "slope": math.nan,
        "offset": math.nan,
        "slope_origin": math.nan,
        "r2": math.nan,
    }
    sxx0 = float(np.dot(x, x)) if n else 0.0
    if sxx0 > 0.0:  # (values so small that their squares underflow to 0 count as 0)
        out["slope_origin"] = float(np.dot(x, y) / sxx0)
    if n < 2:
        return out
    dx = x - x.mean()
    sxx = float(np.dot(dx, dx))
    if sxx == 0.0:
        return out
    slope = float(np.dot(dx, y - y.mean()) / sxx)
    offset = float(y.mean() - slope * x.mean())
    out["slope"], out["offset"] = slope, offset
    sst = float(np.sum((y - y.mean()) ** 2))
    if sst > 0.0:
        sse = float(np.sum((y - (slope * x + offset)) ** 2))
        out["r2"] = 1.0 - sse / sst
    return out


def binned_errors(
    by: Any,
    reference: Any,
    candidate: Any,
    *,
    width: float,
    start: float = 0.0,
    period: float | None = None,
) -> list[dict[str, float | int]]:
    """Speed MBE and RMSE of the candidate per bin of ``by`` (the reference's speed or direction).

    Parameters
    ----------
    by : array_like
        The binning variable, one per pair.
    reference, candidate : array_like
        Paired values whose difference ``candidate − reference`` is summarised.
    width : float
        Bin width; bins are ``[start + k·width, start + (k+1)·width)``.
    start : float
        Lower edge of bin 0.
    period : float, optional
        Wrap ``by`` into ``[start, start + period)`` first (360 for directions).

    Returns
    -------
    list of dict
        ``low``, ``high``, ``n``, ``speed_mbe``, ``speed_rmse`` for each bin holding a pair, in
        increasing order.

    Examples
    --------
    >>> rows = binned_errors([0.5, 1.5, 1.7], [0.5, 1.5, 1.7], [0.6, 1.3, 1.9], width=1.0)
    >>> [(r["low"], r["n"], round(r["speed_mbe"], 6)) for r in rows]
    [(0.0, 1, 0.1), (1.0, 2, 0.0)]
    """
    if not width > 0:
        raise ValueError(f"bin width must be positive, not {width}")
    b = np.asarray(by, dtype=float).ravel()
    x = np.asarray(reference, dtype=float).ravel()
    y = np.asarray(candidate, dtype=float).ravel()
    if not b.shape == x.shape == y.shape:
        raise ValueError("the binning variable, reference and candidate differ in length")
    keep = np.isfinite(b) & np.isfinite(x) & np.isfinite(y)
    b, d = b[keep], (y - x)[keep]
    if period is not None:
        b = start + np.mod(b - start, period)
    index = np.floor((b - start) / width).astype(np.int64)
    rows = []
    for k in np.unique(index):
        e = d[index == k]
        low = start + float(k) * width
        rows.append(
            {
                "low": low,
                "high": low + width,
                "n": int(e.size),
                "speed_mbe": float(e.mean()),
                "speed_rmse": float(np.sqrt(np.mean(e**2))),
            }
        )
    return rows


def agreement(
    reference_speed: Any,
    candidate_speed: Any,
    reference_direction: Any | None = None,
    *,
    speed_bin: float = 1.0,
    sector: float = 30.0,
) -> dict[str, Any]:
    """The IEC-style statistics of one pair of block-mean series (see the module docstring).

    Parameters
    ----------
    reference_speed, candidate_speed : array_like
        Paired block-mean speeds [m/s].
    reference_direction : array_like, optional
        The reference's block-mean direction [degree], for ``direction_sectors`` (empty
        without it).
    speed_bin, sector : float
        Widths of the speed bins [m/s] and direction sectors [degree].

    Returns
    -------
    dict
        ``n``, ``slope``, ``offset``, ``slope_origin``, ``r2``, ``speed_bins``,
        ``direction_sectors``.

    Examples
    --------
    >>> a = agreement([2.0, 4.0], [2.2, 4.4], [10.0, 200.0])
    >>> round(a["slope_origin"], 6), [s["low"] for s in a["direction_sectors"]]
    (1.1, [0.0, 180.0])
    """
    out: dict[str, Any] = linear_agreement(reference_speed, candidate_speed)
    out["speed_bins"] = binned_errors(
        reference_speed, reference_speed, candidate_speed, width=speed_bin
    )
    out["direction_sectors"] = (
        []
        if reference_direction is None
        else binned_errors(
            reference_direction, reference_speed, candidate_speed, width=sector, period=360.0
        )
    )
    return out


def pooled(rows: Any) -> dict[str, Any]:
    """Pooled n, MBE, RMSE, mean absolute bias and direction RMSE of several comparison rows.

    Parameters
    ----------
    rows : iterable of mapping
        Comparison rows (:meth:`~windval.validation.metrics.Comparison.to_dict`, or a profile's
        row) with ``n``, ``speed_mbe``, ``speed_rmse`` and, where present, ``n_direction``,
        ``direction_mbe``, ``direction_rmse`` and ``mean_abs_bias``. Rows with ``n = 0`` or a
        missing figure add nothing to that figure.

    Returns
    -------
    dict
        ``rows`` (how many were pooled), ``n``, ``speed_mbe``, ``speed_rmse``,
        ``mean_abs_bias`` (the block-weighted mean of the rows' mean absolute block bias;
        where a row lacks it, its ``|speed_mbe|``, which is exact for one-block rows),
        ``n_direction``, ``direction_mbe``, ``direction_rmse`` (NaN where nothing was pooled).

    Examples
    --------
    >>> rows = [{"n": 1, "speed_mbe": 0.2, "speed_rmse": 0.2},
    ...         {"n": 3, "speed_mbe": -0.2, "speed_rmse": 0.4}]
    >>> p = pooled(rows)
    >>> p["n"], round(p["speed_mbe"], 6), round(p["speed_rmse"], 6)
    (4, -0.1, 0.360555)
    """
    rows = list(rows)

    def finite(v: Any) -> bool:
        return v is not None and math.isfinite(float(v))

    def pool(count: str, mbe: str, rmse: str) -> tuple[int, float, float]:
        use = [r for r in rows if r.get(count) and finite(r.get(mbe)) and finite(r.get(rmse))]
        n = sum(int(r[count]) for r in use)
        if n == 0:
            return 0, math.nan, math.nan
        m = sum(int(r[count]) * float(r[mbe]) for r in use) / n
        q = sum(int(r[count]) * float(r[rmse]) ** 2 for r in use) / n
        return n, m, math.sqrt(q)

    n, s_mbe, s_rmse = pool("n", "speed_mbe", "speed_rmse")
    n_dir, d_mbe, d_rmse = pool("n_direction", "direction_mbe", "direction_rmse")
    weights = [
        (
            int(r["n"]),
            float(r["mean_abs_bias"] if finite(r.get("mean_abs_bias")) else abs(r["speed_mbe"])),
        )
        for r in rows
        if r.get("n") and finite(r.get("speed_mbe"))
    ]
    total = sum(w for w, _ in weights)
    mab = sum(w * v for w, v in weights) / total if total else math.nan
    return {
        "rows": len(rows),
        "n": n,
        "speed_mbe": s_mbe,
        "speed_rmse": s_rmse,
        "mean_abs_bias": mab,
        "n_direction": n_dir,
        "direction_mbe": d_mbe,
        "direction_rmse": d_rmse,
    }
