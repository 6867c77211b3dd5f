"""Stepwise regression for model structure determination (Klein & Morelli 2006, ch. 5).

The equation-error model of one state derivative is ``z(k) = a0 + sum_i a_i chi_i(k)``
with candidate regressors ``chi``.  Regressors enter one at a time (the candidate with
the largest partial F ratio, if it exceeds ``f_in`` and raises R^2 by at least
``min_r2_gain``) and leave when their partial F ratio falls below ``f_out``; every step is
recorded with R^2, the predicted squared error

    PSE = SSE/N + sigma_max^2 * p/N,    sigma_max^2 = sum (z - mean z)^2 / N,

(``p`` terms including the bias) and the partial F ratio of every regressor.  Forced
regressors (``force``; the identification forces each sub-model's command into its
attitude-rate equation) are in the model from step 0 and never leave it.

The partial F ratio of a regressor in the model is ``a_j^2 / Var(a_j)``.  With
``colour_correction=False`` the variance is the textbook one, ``s^2 (X'X)^-1`` (then the
ratio equals ``(SSE_without - SSE_with) / s^2``).  Flight-data residuals are coloured (the
smoothed derivatives, turbulence, model error), which makes the textbook ratio of a useless
regressor grow with the sample rate; the default therefore uses the residual-colour
correction of the covariance, ``(X'X)^-1 X' T X (X'X)^-1`` with ``T`` the Toeplitz matrix of
the residual autocovariance (Bartlett-weighted up to the lag where it has died out), the
equation-error counterpart of the correction Morelli & Klein give for output error.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from windval.errors import DataError

__all__ = [
    "StepwiseStep",
    "StepwiseResult",
    "stepwise_regression",
    "residual_autocovariance",
    "coloured_information",
    "least_squares",
]


@dataclass(frozen=True)
class StepwiseStep:
    """One step of the stepwise regression.

    Attributes
    ----------
    number : int
        Step number (0 = the bias and the forced regressors only).
    action : {"start", "enter", "remove"}
    regressor : str or None
        Regressor that entered or left.
    f_ratio : float
        Partial F ratio of that regressor at the decision (NaN at the start).
    selected : tuple of str
        Regressors in the model after the step.
    coefficients : dict
        Estimates of the regressors in the model (the bias under ``"bias"``).
    partial_f : dict
        Partial F ratio of every regressor in the model.
    candidate_f : dict
        Partial F ratio each regressor out of the model would have if it entered.
    r2 : float
        Coefficient of determination (0..1).
    pse : float
        Predicted squared error (units of ``z`` squared).
    fit_error : float
        Standard deviation of the residuals (units of ``z``).
    """

    number: int
    action: str
    regressor: str | None
    f_ratio: float
    selected: tuple[str, ...]
    coefficients: dict[str, float]
    partial_f: dict[str, float]
    candidate_f: dict[str, float]
    r2: float
    pse: float
    fit_error: float


@dataclass(frozen=True)
class StepwiseResult:
    """Outcome of :func:`stepwise_regression`.

    Attributes
    ----------
    response : str
        Name of the modelled quantity (e.g. ``"qdot"``).
    selected : tuple of str
        Regressors of the final model, in the order of the candidates.
    coefficients, standard_errors : dict
        Final estimates and their standard errors (with the colour correction when on);
        the bias under ``"bias"``.
    r2, pse : float
        Of the final model.
    steps : list of StepwiseStep
    f_in, f_out, min_r2_gain : float
        The criteria used.
    colour_correction : bool
    n : int
        Number of samples.
    """

    response: str
    selected: tuple[str, ...]
    coefficients: dict[str, float]
    standard_errors: dict[str, float]
    r2: float
    pse: float
    steps: list[StepwiseStep] = field(default_factory=list)
    f_in: float = 4.0
    f_out: float = 4.0
    min_r2_gain: float = 0.005
    colour_correction: bool = True
    n: int = 0

    def table(self) -> str:
        """The steps as a plain-text table (Markdown)."""
        lines = [
            f"stepwise regression of {self.response} (F_in {self.f_in:g}, F_out "
            f"{self.f_out:g}, min R^2 gain {100 * self.min_r2_gain:g} %, colour correction "
            f"{'on' if self.colour_correction else 'off'}, N = {self.n})",
            "",
            "| step | action | regressor | F | R^2 (%) | PSE | fit error | model |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for s in self.steps:
            f = "" if not np.isfinite(s.f_ratio) else f"{s.f_ratio:.4g}"
            model = ", ".join(f"{k} {v:.4g}" for k, v in s.coefficients.items())
            lines.append(
                f"| {s.number} | {s.action} | {s.regressor or ''} | {f} | {100 * s.r2:.2f} | "
                f"{s.pse:.4g} | {s.fit_error:.4g} | {model} |"
            )
        return "\n".join(lines)


def residual_autocovariance(
    v: np.ndarray, w: np.ndarray | None = None, *, max_lag: int | None = None
) -> tuple[np.ndarray, int]:
    """Biased (cross-)autocovariance of residuals, Bartlett-weighted, up to a cut-off lag.

    Parameters
    ----------
    v, w : ndarray, shape (N,)
        Residual sequences (``w`` defaults to ``v``).
    max_lag : int, optional
        Largest lag; default: twice the first lag at which the autocorrelation of ``v``
        falls below 0.05 (at least 1, at most N/4).

    Returns
    -------
    c : ndarray, shape (2 L + 1,)
        Weighted ``R_vw(k) = (1/N) sum_i v_i w_{i+k}`` for ``k = -L..L``.
    lag : int
        The cut-off ``L``.
    """
    v = np.asarray(v, float)
    w = v if w is None else np.asarray(w, float)
    n = v.size
    full = scipy.signal.correlate(w, v, mode="full", method="fft") / n  # index n-1 = lag 0
    if max_lag is None:
        auto = scipy.signal.correlate(v, v, mode="full", method="fft")[n - 1 :]
        rho = auto / auto[0] if auto[0] > 0 else np.zeros(1)
        below = np.flatnonzero(rho < 0.05)
        first = int(below[0]) if below.size else n
        max_lag = 2 * max(first, 1)
    lag = int(min(max(max_lag, 1), max(n // 4, 1)))
    k = np.arange(-lag, lag + 1)
    weights = 1.0 - np.abs(k) / (lag + 1.0)
    return full[n - 1 + k] * weights, lag


def coloured_information(x: np.ndarray, c: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
    """``X' T Y`` with ``T`` the Toeplitz matrix of the weighted autocovariance ``c``.

    Parameters
    ----------
    x : ndarray, shape (N, p)
    c : ndarray, shape (2 L + 1,)
        From :func:`residual_autocovariance` (``c[L]`` is lag 0).
    y : ndarray, shape (N, q), optional
        Defaults to ``x``.

    Returns
    -------
    ndarray, shape (p, q)
        ``sum_i sum_j x_i c(j - i) y_j'`` (lags beyond ``L`` are zero).
    """
    x = np.asarray(x, float)
    y = x if y is None else np.asarray(y, float)
    # (T y)_i = sum_j c(j - i) y_j: a convolution of y with the reversed c, by FFT.
    ty = scipy.signal.fftconvolve(y, c[::-1, None], mode="same", axes=0)
    return x.T @ ty


def least_squares(
    x: np.ndarray, z: np.ndarray, colour: bool, extra: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Least squares with covariance: (coef, cov, residual, sse).

    Parameters
    ----------
    x : ndarray, shape (N, p)
        Regressors.
    z : ndarray, shape (N,)
        Measured response.
    colour : bool
        Correct the covariance for coloured residuals (:func:`coloured_information`; never
        below the white-noise covariance).
    extra : int
        Parameters removed before the fit (biases removed by centring): they count against
        the degrees of freedom.
    """
    coef, *_ = np.linalg.lstsq(x, z, rcond=None)
    res = z - x @ coef
    sse = float(res @ res)
    n, p = x.shape
    p += extra
    xtx_inv = np.linalg.pinv(x.T @ x)
    if colour and n > p + 2:
        c, _ = residual_autocovariance(res)
        cov = xtx_inv @ coloured_information(x, c) @ xtx_inv * n / max(n - p, 1)
        # never report less than the white-noise variance (the correction is for colour)
        white = sse / max(n - p, 1) * xtx_inv
        diag = np.eye(white.shape[0], dtype=bool)
        cov = np.where(diag, np.maximum(np.diag(cov), np.diag(white)), cov)
    else:
        cov = sse / max(n - p, 1) * xtx_inv
    return coef, cov, res, sse


def _partial_f(coef: np.ndarray, cov: np.ndarray, j: int) -> float:
    var = cov[j, j]
    return float(coef[j] ** 2 / var) if var > 0 else 0.0


def stepwise_regression(
    regressors: Mapping[str, np.ndarray],
    z: np.ndarray,
    *,
    response: str = "z",
    f_in: float = 4.0,
    f_out: float = 4.0,
    min_r2_gain: float = 0.005,
    colour_correction: bool = True,
    groups: np.ndarray | None = None,
    intercept: bool = True,
    force: Sequence[str] = (),
    max_steps: int = 50,
) -> StepwiseResult:
    """Forward-backward stepwise regression with partial F ratios.

    Parameters
    ----------
    regressors : mapping of str to ndarray, shape (N,)
        Candidate regressors by name.
    z : ndarray, shape (N,)
        The response (e.g. a smoothed state derivative).
    response : str
        Name of the response, for the tables.
    f_in, f_out : float, default 4
        Partial F ratio a candidate must exceed to enter, and below which a regressor
        in the model is removed.
    min_r2_gain : float, default 0.005
        A candidate enters only if it raises R^2 by at least this much (0.5 percentage
        points): with thousands of samples a regressor can be statistically significant
        and still explain nothing worth modelling.
    colour_correction : bool, default True
        Use the residual-colour-corrected covariance for the partial F ratios (see the
        module docstring); False gives the textbook ratios.
    groups : ndarray of int, shape (N,), optional
        Segment label of each sample: each segment gets its own bias (the regressors and
        the response are centred per segment), so that trims of different flights do
        not leak into the slopes.  Default: one bias.
    intercept : bool, default True
        Fit a bias (per group).  False for frequency-domain data (a constant has no
        transform on the natural frequencies of a record); R^2 and PSE are then about
        zero instead of the mean.
    force : sequence of str, optional
        Regressors that are in the model from the start and never leave it (e.g. the
        command of a sub-model's attitude-rate equation); the others are selected around
        them.
    max_steps : int
        Upper bound on the number of steps (a guard against cycling).

    Returns
    -------
    StepwiseResult

    Raises
    ------
    DataError
        With fewer samples than candidates + 3, non-finite data, or a forced regressor
        that is not a candidate or does not vary.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> a, b = rng.standard_normal((2, 500))
    >>> z = 2.0 * a + 0.1 * rng.standard_normal(500)
    >>> stepwise_regression({"a": a, "b": b}, z, colour_correction=False).selected
    ('a',)
    """
    names = list(regressors)
    z = np.asarray(z, float)
    n = z.size
    cols = [np.asarray(regressors[k], float) for k in names]
    if any(c.shape != z.shape for c in cols):
        raise DataError("every regressor must have the length of the response")
    if n < len(names) + 3:
        raise DataError(f"{n} samples are too few for {len(names)} candidate regressors")
    if not (np.all(np.isfinite(z)) and all(np.all(np.isfinite(c)) for c in cols)):
        raise DataError("the stepwise regression needs finite data (remove gaps first)")
    if groups is None:
        groups = np.zeros(n, dtype=np.int64)
    _, gidx = np.unique(np.asarray(groups), return_inverse=True)
    n_groups = int(gidx.max()) + 1

    def centred(v: np.ndarray) -> np.ndarray:
        if not intercept:
            return v
        means = np.bincount(gidx, weights=v, minlength=n_groups) / np.bincount(gidx)
        return v - means[gidx]

    zc = centred(z)
    xc = np.column_stack([centred(c) for c in cols]) if cols else np.zeros((n, 0))
    # a regressor without variation (within the segments) cannot be estimated
    usable = [
        j for j in range(len(names)) if np.std(xc[:, j]) > 1e-12 * (1 + np.abs(cols[j]).max())
    ]
    unknown = [f for f in force if f not in names]
    if unknown:
        raise DataError(f"forced regressor(s) {', '.join(unknown)} not among the candidates")
    forced = [names.index(f) for f in dict.fromkeys(force)]
    flat = [names[j] for j in forced if j not in usable]
    if flat:
        raise DataError(
            f"{', '.join(flat)} does not vary in the data, so it cannot stay in the model "
            f"of {response}"
        )
    sst = float(zc @ zc)
    sigma2_max = sst / n
    z_mean = float(z.mean())
    x_mean = [float(c.mean()) for c in cols]

    def evaluate(sel: list[int]) -> tuple[np.ndarray, np.ndarray, float]:
        if not sel:
            return np.zeros(0), np.zeros((0, 0)), sst
        coef, cov, _, sse = least_squares(
            xc[:, sel], zc, colour_correction, n_groups if intercept else 0
        )
        return coef, cov, sse

    def record(number: int, action: str, reg: str | None, f: float, sel: list[int]) -> StepwiseStep:
        coef, cov, sse = evaluate(sel)
        coefs = {names[j]: float(coef[i]) for i, j in enumerate(sel)}
        if intercept:
            coefs["bias"] = z_mean - sum(float(coef[i]) * x_mean[j] for i, j in enumerate(sel))
        pf = {names[j]: _partial_f(coef, cov, i) for i, j in enumerate(sel)}
        cand = {}
        for j in usable:
            if j not in sel:
                c2, v2, _ = evaluate([*sel, j])
                cand[names[j]] = _partial_f(c2, v2, len(sel))
        r2 = 1.0 - sse / sst if sst > 0 else 0.0
        p_terms = len(sel) + (n_groups if intercept else 0)
        return StepwiseStep(
            number=number,
            action=action,
            regressor=reg,
            f_ratio=f,
            selected=tuple(names[j] for j in sorted(sel)),
            coefficients=coefs,
            partial_f=pf,
            candidate_f=cand,
            r2=r2,
            pse=sse / n + sigma2_max * p_terms / n,
            fit_error=float(np.sqrt(sse / max(n - p_terms, 1))),
        )

    selected: list[int] = list(forced)
    steps = [record(0, "start", None, float("nan"), selected)]
    for number in range(1, max_steps + 1):
        last = steps[-1]
        # forward: the best candidate by partial F
        best, best_f = None, -np.inf
        for name, f in last.candidate_f.items():
            if f > best_f:
                best, best_f = name, f
        changed = False
        if best is not None and best_f > f_in:
            trial = [*selected, names.index(best)]
            _, _, sse_new = evaluate(trial)
            gain = (1.0 - sse_new / sst) - steps[-1].r2 if sst > 0 else 0.0
            if gain >= min_r2_gain:
                selected = trial
                steps.append(record(number, "enter", best, float(best_f), selected))
                changed = True
        # backward: remove the weakest regressor if it fell below F_out
        while selected:
            pf = {k: v for k, v in steps[-1].partial_f.items() if k not in force}
            if not pf:
                break
            weakest = min(pf, key=pf.get)
            if pf[weakest] >= f_out:
                break
            selected = [j for j in selected if names[j] != weakest]
            steps.append(record(len(steps), "remove", weakest, float(pf[weakest]), selected))
            changed = True
        if not changed:
            break
    final = steps[-1]
    _, cov, _ = evaluate(selected)
    ses = {names[j]: float(np.sqrt(cov[i, i])) for i, j in enumerate(selected)}
    order = sorted(selected)
    return StepwiseResult(
        response=response,
        selected=tuple(names[j] for j in order),
        coefficients=final.coefficients,
        standard_errors=ses,
        r2=final.r2,
        pse=final.pse,
        steps=steps,
        f_in=f_in,
        f_out=f_out,
        min_r2_gain=min_r2_gain,
        colour_correction=colour_correction,
        n=n,
    )
