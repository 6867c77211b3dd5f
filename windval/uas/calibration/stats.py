"""Statistics of the calibration fits: window means on seconds, the straight-line fit
with standard errors corrected for autocorrelated windows (slope significance:
:mod:`windval.uas.significance`).

Standard errors account for autocorrelated windows: consecutive window means of a
hover are not independent (the wind and the aircraft's response have memories of tens
of seconds), so the textbook least-squares errors are inflated by the effective sample
size (Bartlett's factor ``1 + 2 sum_k rho_x(k) rho_e(k)`` for a slope, ``1 + 2 sum_k
rho_e(k)`` for an offset, summed while both autocorrelations are positive).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "complete_window_means",
    "effective_sample_factor",
    "fit_line",
    "interval_sigma",
    "scatter_about_fit",
    "scatter_by_speed",
    "window_scatter",
    "MIN_SCATTER_WINDOWS",
]


def complete_window_means(
    time_s: np.ndarray, *columns: np.ndarray, window: float
) -> list[np.ndarray]:
    """Means of each column over consecutive windows; windows with any NaN are dropped.

    Arrays on seconds from the first sample, for the calibration fits (the UTC-aligned block
    averages of datasets are :func:`windval.validation.averages.block_average`).

    Parameters
    ----------
    time_s : array_like
        Time [s].
    *columns : array_like
        Series on ``time_s``.
    window : float
        Window length [s].

    Returns
    -------
    list of numpy.ndarray
        The window means, one array per column.
    """
    t = np.asarray(time_s, dtype=np.float64)
    idx = np.floor((t - t[0]) / window).astype(np.int64)
    out = []
    valid = np.ones(idx.max() + 1, dtype=bool)
    counts = np.bincount(idx, minlength=valid.size)
    for col in columns:
        c = np.asarray(col, dtype=np.float64)
        bad = np.bincount(idx, weights=~np.isfinite(c), minlength=valid.size) > 0
        valid &= ~bad
    valid &= counts > 0
    for col in columns:
        c = np.nan_to_num(np.asarray(col, dtype=np.float64))
        sums = np.bincount(idx, weights=c, minlength=valid.size)
        out.append((sums / np.maximum(counts, 1))[valid])
    return out


def _autocorrelation(v: np.ndarray, max_lag: int) -> np.ndarray:
    v = np.asarray(v, float) - np.mean(v)
    den = float(v @ v)
    if den <= 0 or v.size < 3:
        return np.zeros(0)
    return np.array([float(v[:-k] @ v[k:]) / den for k in range(1, min(max_lag, v.size - 1) + 1)])


def effective_sample_factor(x: np.ndarray | None, residual: np.ndarray) -> float:
    """Variance inflation of a least-squares slope (``x`` given) or mean (``x`` None)
    from autocorrelated residuals: ``1 + 2 sum_k rho_x(k) rho_e(k)`` (Bartlett), the sum
    truncated by Geyer's initial positive sequence (pairs of lags while their sum stays
    positive); at least 1.

    Examples
    --------
    >>> import numpy as np
    >>> e = np.repeat(np.random.default_rng(0).standard_normal(500), 4)  # blocks of 4
    >>> 3.0 < effective_sample_factor(None, e) < 5.0
    True
    """
    n = np.asarray(residual).size
    lag = max(2, n // 4)
    re = _autocorrelation(residual, lag)
    rx = np.ones_like(re) if x is None else _autocorrelation(x, lag)[: re.size]
    prod = np.concatenate([[1.0], rx[: re.size] * re[: rx.size]])  # lag 0 .. L
    total = -1.0  # sum over pairs (rho_2m + rho_2m+1) counts lag 0 once in 1 + 2 sum
    for m in range(0, prod.size - 1, 2):
        pair = prod[m] + prod[m + 1]
        if pair <= 0:
            break
        total += 2.0 * pair
    return float(max(1.0, total))


def fit_line(x: np.ndarray, y: np.ndarray) -> dict[str, object]:
    """``y = a x + b``: coefficients, white and autocorrelation-corrected covariance."""
    a_mat = np.column_stack([x, np.ones_like(x)])
    coef, *_ = np.linalg.lstsq(a_mat, y, rcond=None)
    res = y - a_mat @ coef
    dof = max(x.size - 2, 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(a_mat.T @ a_mat)
    f_a = effective_sample_factor(x, res)
    f_b = effective_sample_factor(None, res)
    scale = np.sqrt(np.array([f_a, f_b]))
    return {
        "a": float(coef[0]),
        "b": float(coef[1]),
        "cov_white": cov,
        "cov": cov * np.outer(scale, scale),
        "residual": res,
        "n_effective": float(x.size / f_a),
    }


#: Fewest windows from which the scatter's growth with the wind is fitted (10 per half).
MIN_SCATTER_WINDOWS = 20


def scatter_by_speed(speed: np.ndarray, residual: np.ndarray) -> tuple[float, float] | None:
    """How a fit's window scatter grows with the wind: ``sigma(U)² = floor² + (rel U)²``.

    The windows are split at their median speed; the robust scatter of each half about the
    fit (1.4826 times the median absolute residual), at the half's median speed, fixes the
    two parameters.  Turbulence grows with the wind (a near-constant turbulence
    intensity), so a window mean's error does too: one scatter for all winds is too wide
    in light wind and too narrow in strong wind.  The floor is at least half the slower
    half's scatter (no calm reads an error of zero); a faster half that scatters less
    gives ``rel = 0`` and the whole fit's scatter as floor.  The scatter is taken about
    the fit, not about each half's own median: where the curve's shape misses the
    aircraft's (a linear curve on a concave drag), a half's residuals sit off zero, and an
    estimate at that speed is off by as much (until ``e6a9383`` each half was centred on
    its own median, which hid it: on one held-out airframe the floor came out 0.088 m/s
    against a whole-fit scatter of 0.135).

    Parameters
    ----------
    speed : ndarray
        The fit's speed of each window (m/s).
    residual : ndarray
        The windows' residuals (m/s).

    Returns
    -------
    (floor, rel) or None
        ``floor`` in m/s, ``rel`` dimensionless; None with fewer than
        :data:`MIN_SCATTER_WINDOWS` finite windows or speeds that do not differ.

    Examples
    --------
    Slower half: speeds 2, scatter 0.06; faster half: speeds 5, scatter 0.12:
    ``rel² = (0.12² − 0.06²)/(5² − 2²)``, so ``rel = 0.02268``, ``floor = sqrt(0.06² −
    rel² 2²) = 0.03928``.

    >>> rng = np.random.default_rng(0)
    >>> z = rng.standard_normal(2000)
    >>> z = np.r_[z, -z] / (1.4826 * np.median(np.abs(z)))  # about 0, robust sigma exactly 1
    >>> speed = np.r_[np.full(4000, 2.0), np.full(4000, 5.0)]
    >>> floor, rel = scatter_by_speed(speed, np.r_[0.06 * z, 0.12 * z])
    >>> round(floor, 4), round(rel, 5)
    (0.0393, 0.02268)
    """
    u, r = np.asarray(speed, float), np.asarray(residual, float)
    ok = np.isfinite(u) & np.isfinite(r)
    u, r = u[ok], r[ok]
    if u.size < MIN_SCATTER_WINDOWS:
        return None
    order = np.argsort(u, kind="stable")
    slow, fast = order[: u.size // 2], order[u.size // 2 :]
    u1, u2 = float(np.median(u[slow])), float(np.median(u[fast]))
    if not u2 > u1:
        return None
    s1, s2 = (scatter_about_fit(r[half]) for half in (slow, fast))
    if s2 <= s1:
        return scatter_about_fit(r), 0.0
    rel2 = (s2**2 - s1**2) / (u2**2 - u1**2)
    floor2 = max(s1**2 - rel2 * u1**2, 0.25 * s1**2)
    return float(np.sqrt(floor2)), float(np.sqrt(rel2))


def scatter_about_fit(residual: np.ndarray) -> float:
    """1.4826 times the median absolute residual: a robust sigma about the fit (zero)."""
    return float(1.4826 * np.median(np.abs(residual)))


#: Share of a Gaussian within one sigma of its mean: what "+-1 standard error" claims.
ONE_SIGMA_SHARE = 0.6826894921370859


def interval_sigma(z: np.ndarray) -> float:
    """The half-width about zero that holds 68.27 % of ``z``: the standard error a "±1 SE"
    interval needs to cover what it claims.

    For Gaussian values it is their sigma, as is 1.4826 times their median absolute value
    (:func:`scatter_about_fit`); for others the two differ, and only this one makes ±1 SE
    cover 68 %.  The window errors of a calibrated aircraft are not Gaussian: each flight
    has its own offset, so within a wind they bunch about a few levels.  On the held-out
    airframe (``tests/benchmarks/bench_airframe.py``, seeds 2026-2041) the tilt method's
    SE from 1.4826 times its calibration flights' median absolute window error covered
    61-92 % (median 82 %) of the other flights' 10-s errors; this half-width, 59-82 % (median
    72 %).

    Parameters
    ----------
    z : ndarray
        Errors, or errors in units of a predicted scale; NaN ignored (±inf kept).

    Returns
    -------
    float
        The 68.27th percentile of ``|z|`` (linear interpolation); NaN without finite values.

    Examples
    --------
    >>> round(interval_sigma(np.array([-1.0, 0.5, 2.0, -0.2, 3.0, np.nan])), 4)
    1.7308
    """
    a = np.abs(np.asarray(z, dtype=float))
    a = a[~np.isnan(a)]  # an infinite error is an error (it widens the half-width)
    return float(np.quantile(a, ONE_SIGMA_SHARE)) if a.size else float("nan")


def window_scatter(
    residual: np.ndarray, speed: np.ndarray, speed_sq: np.ndarray | None = None
) -> tuple[float, float, float]:
    """The random error of a window mean: its size, and how it grows with the wind.

    ``sigma`` is :func:`interval_sigma` of the residuals.  The growth,
    ``sigma(U)² = floor² + (rel U)²``, has its shape from :func:`scatter_by_speed` and its
    size scaled so that ±1 ``sigma(U)`` holds 68.27 % of the residuals, each window's at its
    root-mean-square sample speed ``sqrt(speed_sq)`` (a block mean's SE is the root mean
    square of its samples' SEs; default: the window speed).

    Parameters
    ----------
    residual, speed : ndarray
        Each window's error and mean speed (m/s); non-finite windows are left out.
    speed_sq : ndarray, optional
        Each window's mean squared sample speed (m²/s²).

    Returns
    -------
    (sigma, floor, rel)
        m/s, m/s, dimensionless; ``floor`` and ``rel`` NaN where :func:`scatter_by_speed`
        finds no growth to fit or its floor is zero (the slower half without scatter: a
        window at no speed would get no error).

    Examples
    --------
    Windows at 2 m/s with errors of ±0.05 m/s, at 4 m/s with ±0.1: 68.27 % of the |errors|
    are within 0.1.  The halves' robust scatters (0.0741, 0.1483) give ``rel² =
    0.001374``, a floor at its minimum, half the slower half's (0.0371 = ``rel``); in those
    units the errors are 0.603 and 0.654, whose 68.27th percentile, 0.654, scales both:

    >>> r = np.array([0.05, -0.05, 0.1, -0.1] * 10)
    >>> u = np.array([2.0, 2.0, 4.0, 4.0] * 10)
    >>> sigma, floor, rel = window_scatter(r, u)
    >>> round(sigma, 4), round(floor, 4), round(rel, 4)
    (0.1, 0.0243, 0.0243)
    """
    r, u = np.asarray(residual, float), np.asarray(speed, float)
    u2 = u**2 if speed_sq is None else np.asarray(speed_sq, float)
    ok = np.isfinite(r) & np.isfinite(u) & np.isfinite(u2)
    r, u, u2 = r[ok], u[ok], u2[ok]
    sigma = interval_sigma(r)
    growth = scatter_by_speed(u, r)
    if growth is None or not growth[0] > 0:
        return sigma, float("nan"), float("nan")
    floor, rel = growth
    scale = interval_sigma(r / np.sqrt(floor**2 + rel**2 * u2))
    return sigma, scale * floor, scale * rel
