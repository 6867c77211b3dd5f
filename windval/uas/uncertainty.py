"""Honest uncertainty of the wind estimate: random and systematic error, reported apart.

Random error
------------
The Kalman filter's covariance assumes the wind is a random walk of the intensity ``q_W``
that was chosen to set the filter's speed (the tuning knob), so it is one number on every
log.  The error the estimate actually makes depends on how fast the real wind changes.
With the filter's gains fixed, the actual a-priori error covariance is linear in the true
wind intensity ``q``:

    P_actual = P_R + q * P_U,

``P_R`` driven by the measurement noise alone and ``P_U`` by a unit wind random walk
(both Lyapunov recursions with the filter's gain sequence over one period of the
measurement pattern, :func:`error_model`).  The filter's own wind estimate tells ``q``: its
increments over a lag ``L`` a few error-correlation times long have the mean square
``q L dt + 2 P_R`` (the estimate's lag error cancels in the difference), so a centred
moving mean of them over ``window`` seconds estimates the local ``q`` (clipped at 0), and
the reported random standard error is ``sqrt(P_R + q P_U)`` of the a-posteriori
covariance (:func:`adaptive_random_error`).  (The velocity innovations carry the same
information but are dominated by the GPS noise; their variance cannot tell calm air from
moderate turbulence within minutes.)  Model error and heading changes move the
estimate as well and so raise the reported error: it errs towards caution.  The
random error of an average is smaller by the errors' correlation time, which follows from
the same recursion (``1 + 2 sum of the autocorrelation`` in samples).

The RTS smoother's random error is the exact error covariance of the smoother with the
filter's gains when the truth's wind is a random walk of the local intensity ``q``
(:func:`smoother_error_covariance`: a forward Lyapunov and a backward recursion over the
flight's own sequence of models and measurement patterns, so model switches, gaps and
the two ends of the record are exact), :func:`smoother_random_error`.

The estimate is rotated back to north/east with the measured heading, whose noise turns
it across the wind: :func:`heading_noise_covariance` adds that part (white, one sample
correlation time) to both the filter's and the smoother's random error.  It is small
beside the filter's error but about the size of the smoother's at 3 m/s.

Systematic error
----------------
Parameter uncertainty makes a bias shared by a whole segment, not noise.  In a steady
state the estimate is ``W_x = V_x + k_x (theta - theta_0)`` with ``k_x = X_theta/X_u``
(``W_y`` with ``k_y = Y_phi/Y_v``, ``phi_0``), so each uncertain quantity contributes a
signed error per sample: ``(theta - theta_0) SE(k_x)`` and ``-k_x SE(theta_0)`` (and
likewise for ``y``), with ``SE(k)`` from the descriptor's standard errors and, where it has
one, their correlation.  Each contribution is kept separately (one per parameter and
ascent rate, and per trim angle) so that an average can sum them with their signs before
squaring (:func:`average_uncertainty`): a systematic error does not average down.
First-order only: a ratio whose denominator has a large relative SE (the published
hover ``X_u``: 79 %) is far from Gaussian, and the first-order SE understates its upper
tail.

:func:`average_uncertainty` is the helper for window means (e.g. 300-s hover averages
against a sonic anemometer or a SoDAR): it returns the vector mean with its random,
systematic and total standard errors.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr

from windval import contract
from windval.config.aircraft import Aircraft
from windval.errors import DataError
from windval.uas.drag import LINEAR_DRAG_NOTE
from windval.uas.kalman import DiscreteSystem, ObserverNoise, estimation_system
from windval.uas.models import linear_model, steady_tilt_gains
from windval.uas.result import QC_FLAGS, rotate_to_heading, rotate_to_ned, speed_direction_se

__all__ = [
    "ErrorModel",
    "error_model",
    "adaptive_random_error",
    "smoother_error_covariance",
    "smoother_random_error",
    "heading_noise_covariance",
    "systematic_components",
    "wind_errors",
    "estimate_error_fields",
    "average_uncertainty",
    "DEFAULT_EXCLUDE",
    "MEASUREMENT_CORRELATION_S",
    "HEADING_BIAS_DEG",
    "correlated_noise_factor",
]

#: QC flags whose samples :func:`average_uncertainty` leaves out by default.
DEFAULT_EXCLUDE: tuple[str, ...] = (
    "outside_envelope",
    "tilt_beyond_linear_range",
    "model_switch_transient",
    "velocity_gap",
    "translation",
    "not_airborne",
    "forward_flight",
    "translation_unchecked",
)

#: Correlation time [s] of the measurement errors of attitude and velocity.  They are an
#: autopilot EKF's outputs, filtered estimates, not white noise: their errors persist for
#: about the EKF's own time constant (the digital twin draws them as 1-s Gauss-Markov
#: noise).  The filter assumes white noise, which leaves its per-sample error right but
#: makes the error of a long mean too small by ``sqrt((1 + a) / (1 - a))``,
#: ``a = exp(-dt / tau)``: 4.5 at 10 Hz and 1 s (docs/estimator.md, hover accuracy).
MEASUREMENT_CORRELATION_S = 1.0

#: One-sigma heading (yaw) bias of a flight [degree]: a magnetometer-aided EKF's heading is
#: off by a few degrees for a whole flight (declination, hard iron, mounting), which turns
#: the wind vector by as much; no heading turn reveals it, a heading check does
#: (:mod:`windval.uas.heading`, which replaces this by its standard error).  The twin draws
#: 2 deg.
HEADING_BIAS_DEG = 2.0

# channel of each horizontal axis in the reduced 12-state model:
# states [phi theta psi u v w p q r Wx Wy Wz], outputs [phi theta psi Vx Vy Vz p q r]
_CHANNELS = {
    "x": ([1, 3, 7, 9], [1, 3, 7], 3, 1),  # (states, outputs, wind index in channel, Vx row)
    "y": ([0, 4, 6, 10], [0, 4, 6], 3, 1),
}


@dataclass(frozen=True)
class ErrorModel:
    """Actual-error recursion of one model's filter on one measurement pattern.

    Per phase of the velocity pattern (phase 0 = a velocity fix) and horizontal axis:

    Attributes
    ----------
    period : int
        Samples per velocity fix.
    wind_r, wind_u : dict of str to ndarray, shape (period,)
        A-posteriori wind-error variance driven by the measurement noise, and per unit
        wind random-walk PSD ((m/s)^2 per (m/s)^2/s).
    tau_r, tau_u : dict of str to ndarray, shape (period,)
        Integrated autocorrelation (samples) of the two error parts.
    filter_var : dict of str to ndarray, shape (period,)
        The filter's own (random-walk model) wind variance.
    structure_r, structure_u : dict of str to float
        Mean square of the estimate's increments over ``lag`` samples: the part driven by
        the measurement noise, and the part per unit wind PSD (so that
        ``E[(W_{k+L} - W_k)^2] = structure_r + q structure_u``), phase-averaged.
    lag : int
        That lag (samples).
    """

    period: int
    wind_r: dict[str, np.ndarray]
    wind_u: dict[str, np.ndarray]
    tau_r: dict[str, np.ndarray]
    tau_u: dict[str, np.ndarray]
    filter_var: dict[str, np.ndarray]
    structure_r: dict[str, float]
    structure_u: dict[str, float]
    lag: int


def velocity_period(have_velocity: np.ndarray) -> int:
    """Most common number of samples between velocity fixes (1 when every sample has one)."""
    idx = np.flatnonzero(have_velocity)
    if idx.size < 3:
        return 1
    gaps = np.diff(idx)
    gaps = gaps[gaps <= 20]
    if gaps.size == 0:
        return 1
    return int(np.bincount(gaps).argmax())


def _close(a: np.ndarray, b: np.ndarray, rtol: float = 1e-8, atol: float = 1e-15) -> bool:
    """``numpy.allclose(a, b, rtol, atol)`` for finite arrays (its test, ``|a - b| <= atol +
    rtol |b|``, without its generality: called after every block of the recursion, allclose
    was a third of the error model's time). Never True where allclose is False: with an
    infinite ``b`` (a diverging recursion) it is False."""
    return bool((np.abs(a - b) <= atol + rtol * np.abs(b)).all() and np.isfinite(b).all())


def error_model(
    system: DiscreteSystem,
    aug: object,
    noise: ObserverNoise,
    period: int = 1,
    *,
    lag: int = 1,
    max_steps: int = 20000,
    measurement_correlation_s: float = MEASUREMENT_CORRELATION_S,
) -> ErrorModel:
    """The actual-error recursions of the filter of one model (see the module docstring).

    Parameters
    ----------
    system : DiscreteSystem
        The filter's discretised model (reduced form).
    aug : windval.uas.models.AugmentedModel
        Its augmented model (for the unit wind noise).
    noise : ObserverNoise
        Measurement noise (the actual one is assumed to be the descriptor's).
    period : int
        Samples per velocity fix.
    lag : int
        Lag of the structure function of :func:`adaptive_random_error` (samples).
    measurement_correlation_s : float
        Correlation time of the measurement errors [s] (first-order Gauss-Markov; 0:
        white).  It multiplies the integrated autocorrelation of the noise-driven error by
        :func:`correlated_noise_factor`: a linear filter's output has the zero-frequency
        power ``|G(1)|^2 S_v(0)``, and ``S_v(0)`` of Gauss-Markov noise is its variance
        times that factor, so the variance of a long mean grows by it.

    Returns
    -------
    ErrorModel
    """
    zero = ObserverNoise(
        measurement_sigma=noise.measurement_sigma,
        process_psd={"position": 0.0, "attitude": 0.0, "velocity": 0.0, "rates": 0.0},
        wind_vertical_ratio=noise.wind_vertical_ratio,
    )
    q_unit = estimation_system(aug, zero, 1.0).discretize(system.dt).Q
    out: dict[str, dict[str, object]] = {k: {} for k in ("wr", "wu", "tr", "tu", "fv", "sr", "su")}
    for axis, (si, oi, wi, vrow) in _CHANNELS.items():
        f = system.F[np.ix_(si, si)]
        h_all = system.H[np.ix_(oi, si)]
        r_all = system.R[np.ix_(oi, oi)]
        q = system.Q[np.ix_(si, si)]
        qu = q_unit[np.ix_(si, si)]
        n = len(si)
        eye = np.eye(n)
        keep_nov = [i for i in range(len(oi)) if i != vrow]
        pats = [list(range(len(oi))) if ph == 0 else keep_nov for ph in range(period)]
        p = q.copy() + eye * 1e-6
        pr = np.zeros((n, n))
        pu = np.zeros((n, n))
        rec: list[tuple[np.ndarray, ...]] = []
        prev: tuple[np.ndarray, ...] | None = None
        for block in range(max(1, max_steps // period)):
            rec = []
            for ph in range(period):
                rows = pats[ph]
                h, r = h_all[rows], r_all[np.ix_(rows, rows)]
                k = np.linalg.solve(h @ p @ h.T + r, h @ p).T
                a = eye - k @ h
                post = (a @ p, a @ pr @ a.T + k @ r @ k.T, a @ pu @ a.T, a)
                rec.append(post)
                p = f @ post[0] @ f.T + q
                pr = f @ post[1] @ f.T
                pu = f @ post[2] @ f.T + qu
            now = (p, pr, pu)
            if (
                prev is not None
                and block >= 20
                and all(_close(x, y) for x, y in zip(prev, now, strict=True))
            ):
                break
            prev = tuple(x.copy() for x in now)
        # integrated autocorrelation of the a-posteriori errors from each phase
        maps = [f_a[3] @ f for f_a in rec]  # e+_{k+1} = (I - K H)_{k+1} F e+_k
        tr, tu = np.zeros(period), np.zeros(period)
        s_r, s_u = np.zeros(period), np.zeros(period)
        for ph in range(period):
            lagged = {}
            for key, start, dest in (("r", rec[ph][1], tr), ("u", rec[ph][2], tu)):
                x = start.copy()
                var0 = start[wi, wi]
                acc = 0.0
                for step in range(1, 5000):
                    x = maps[(ph + step) % period] @ x
                    acc += x[wi, wi]
                    if step == lag:
                        lagged[key] = x[wi, wi]
                    if abs(x[wi, wi]) < 1e-7 * max(var0, 1e-30) and step > max(10, lag):
                        break
                lagged.setdefault(key, 0.0)
                dest[ph] = 1.0 + 2.0 * acc / var0 if var0 > 0 else 1.0
            # E[(W_{k+L} - W_k) e_{k+L}]: the wind increments' share of the later error
            # w_{k+i} enters e_{k+i+1} through a, then the maps to k+L:
            # T_{m+1} = maps_{m+1} T_m + a_{m+1} Q_U sums the shares
            cross = np.zeros((n, n))
            for m in range(1, lag + 1):
                nxt = (ph + m) % period
                cross = maps[nxt] @ cross + rec[nxt][3] @ qu
            s_r[ph] = 2.0 * (rec[ph][1][wi, wi] - lagged["r"])
            s_u[ph] = (
                lag * qu[wi, wi] + 2.0 * (rec[ph][2][wi, wi] - lagged["u"]) - 2.0 * cross[wi, wi]
            )
        out["wr"][axis] = np.array([rec[ph][1][wi, wi] for ph in range(period)])
        out["wu"][axis] = np.array([rec[ph][2][wi, wi] for ph in range(period)])
        out["fv"][axis] = np.array([rec[ph][0][wi, wi] for ph in range(period)])
        # the noise-driven error may be anticorrelated (tr < 1): clip after the factor
        out["tr"][axis] = np.maximum(
            tr * correlated_noise_factor(system.dt, measurement_correlation_s), 1.0
        )
        out["tu"][axis] = np.maximum(tu, 1.0)
        out["sr"][axis] = float(np.mean(s_r))
        out["su"][axis] = float(np.mean(s_u))
    return ErrorModel(
        period=period,
        wind_r=out["wr"],  # type: ignore[arg-type]
        wind_u=out["wu"],  # type: ignore[arg-type]
        tau_r=out["tr"],  # type: ignore[arg-type]
        tau_u=out["tu"],  # type: ignore[arg-type]
        filter_var=out["fv"],  # type: ignore[arg-type]
        structure_r=out["sr"],  # type: ignore[arg-type]
        structure_u=out["su"],  # type: ignore[arg-type]
        lag=int(lag),
    )


def correlated_noise_factor(dt: float, correlation_s: float) -> float:
    """Integrated autocorrelation (samples) of first-order Gauss-Markov noise.

    ``sum over all lags of a^|k| = (1 + a) / (1 - a)`` with ``a = exp(-dt / tau)``: the
    number of samples one independent sample is worth in a long mean (1 for white noise).

    Parameters
    ----------
    dt : float
        Sample interval [s].
    correlation_s : float
        Correlation time ``tau`` [s]; 0 or less: white noise.

    Returns
    -------
    float

    Examples
    --------
    >>> round(correlated_noise_factor(0.1, 1.0), 3)
    20.017
    >>> correlated_noise_factor(0.1, 0.0)
    1.0
    """
    if not correlation_s > 0:
        return 1.0
    a = float(np.exp(-dt / correlation_s))
    return (1.0 + a) / (1.0 - a)


def smoother_error_covariance(
    f: np.ndarray,
    h: np.ndarray,
    r: np.ndarray,
    q: np.ndarray,
    q_true: np.ndarray,
    avail: np.ndarray,
    p0: np.ndarray,
    p0_true: np.ndarray | None = None,
    *,
    states: Sequence[int] | None = None,
) -> np.ndarray:
    """Actual error covariance of the RTS smoother of a time-varying, mistuned model.

    The filter and smoother run with the model's own process noise ``q`` (their gains);
    the truth has the process noise ``q_true`` (and the same measurement noise ``r``).
    With the estimate minus the truth as the error, the filter's a-posteriori error obeys
    ``e_{k+1} = A_{k+1} (F_k e_k - w_k) + K_{k+1} v_{k+1}`` (``A = I - K h``) and the
    smoother's ``s_k = (I - C_k F_k) e_k + C_k w_k + C_k s_{k+1}`` (``C_k`` the RTS gain).
    Writing ``s_k = G_k e_k + eta_k`` with ``eta_k`` a function of the noise after ``k``
    only (so independent of ``e_k``) gives the exact backward recursions

        G_k = I - C_k (I - G_{k+1} A_{k+1}) F_k,
        N_k = C_k [M q_true,k M' + G_{k+1} K_{k+1} R_{k+1} K_{k+1}' G_{k+1}' + N_{k+1}] C_k',

    ``M = I - G_{k+1} A_{k+1}``, ``G_{N-1} = I``, ``N_{N-1} = 0``, and
    ``Cov(s_k) = G_k P_k G_k' + N_k`` with ``P_k`` the filter's actual a-posteriori error
    covariance (its forward Lyapunov recursion).  With ``q_true = q`` this is the
    smoother's own covariance.  Model switches, missing measurements and the first and
    last samples are exact: nothing is assumed stationary.

    Parameters
    ----------
    f : ndarray, shape (N, n, n) or (n, n)
        Transition from sample ``k`` to ``k + 1``.
    h : ndarray, shape (N, p, n) or (p, n)
    r : ndarray, shape (N, p, p) or (p, p)
    q : ndarray, shape (N, n, n) or (n, n)
        The filter's process noise of the transition ``k -> k + 1``.
    q_true : ndarray, shape (N, n, n) or (n, n)
        The truth's process noise.
    avail : ndarray of bool, shape (N, p)
        Which measurements sample ``k`` has.
    p0 : ndarray, shape (n, n)
        The filter's a-priori covariance of the first sample.
    p0_true : ndarray, optional
        The actual a-priori error covariance of the first sample (default ``p0``).
    states : sequence of int, optional
        Return only these states' block (default all).

    Returns
    -------
    ndarray, shape (N, m, m)
        The smoothed error covariance per sample.

    Examples
    --------
    A random walk seen with unit noise, the filter tuned for ``q = 0.1``, the truth at
    ``q = 0.4``:

    >>> import numpy as np
    >>> n = 50
    >>> cov = smoother_error_covariance(
    ...     np.eye(1), np.eye(1), np.eye(1), 0.1 * np.eye(1), 0.4 * np.eye(1),
    ...     np.ones((n, 1), bool), np.eye(1))
    >>> cov.shape
    (50, 1, 1)
    """
    avail = np.asarray(avail, bool)
    big_n, p = avail.shape
    n = np.asarray(p0).shape[0]

    def seq(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        a = np.asarray(a, float)
        return (np.broadcast_to(a, (big_n, *shape)) if a.ndim == len(shape) else a)[:, None]

    p0 = np.asarray(p0, float)
    cov = _smoother_error_batch(
        seq(f, (n, n)),
        seq(h, (p, n)),
        seq(r, (p, p)),
        seq(q, (n, n)),
        seq(q_true, (n, n)),
        avail[:, None],
        p0[None],
        (p0 if p0_true is None else np.asarray(p0_true, float))[None],
    )[:, 0]
    keep = np.arange(n) if states is None else np.asarray(states, int)
    return cov[:, keep][:, :, keep]


def _smoother_error_batch(
    f: np.ndarray,
    h: np.ndarray,
    r: np.ndarray,
    q: np.ndarray,
    qt: np.ndarray,
    avail: np.ndarray,
    p0: np.ndarray,
    p0t: np.ndarray,
) -> np.ndarray:
    """:func:`smoother_error_covariance` of ``B`` systems at once, shapes ``(N, B, ...)``.

    A missing measurement is a zero row of ``h`` with unit, uncorrelated noise: its gain
    column is then exactly zero, so every sample has the same shapes (no row selection).
    """
    big_n, nb, p, n = h.shape
    mask = avail[..., None].astype(float)
    h = h * mask
    both = mask * np.swapaxes(mask, -1, -2)
    r = r * both + (1.0 - both) * np.eye(p)
    tr = np.swapaxes
    eye = np.eye(n)
    a_seq = np.empty((big_n, nb, n, n))
    krk = np.empty((big_n, nb, n, n))
    pf = np.empty((big_n, nb, n, n))  # filter's own a-posteriori covariance
    pa = np.empty((big_n, nb, n, n))  # actual a-posteriori error covariance
    pm_next = np.empty((big_n, nb, n, n))
    pm, pam = p0, p0t
    for k in range(big_n):
        hk, ft = h[k], tr(f[k], -1, -2)
        hp = hk @ pm
        gain = tr(np.linalg.solve(hp @ tr(hk, -1, -2) + r[k], hp), -1, -2)
        a = eye - gain @ hk
        a_seq[k], krk[k] = a, gain @ r[k] @ tr(gain, -1, -2)
        pf[k] = a @ pm
        pa[k] = a @ pam @ tr(a, -1, -2) + krk[k]
        pm = pm_next[k] = f[k] @ pf[k] @ ft + q[k]
        pam = f[k] @ pa[k] @ ft + qt[k]
    # RTS gains C_k = P+_k F_k' (P-_{k+1})^-1, all at once
    fp = f @ pf
    c = tr(np.linalg.solve(pm_next, fp), -1, -2)
    out = np.empty((big_n, nb, n, n))
    out[-1] = pa[-1]
    g, acc = np.broadcast_to(eye, (nb, n, n)), np.zeros((nb, n, n))
    for k in range(big_n - 2, -1, -1):
        ck = c[k]
        m = eye - g @ a_seq[k + 1]
        acc = (
            ck @ (m @ qt[k] @ tr(m, -1, -2) + g @ krk[k + 1] @ tr(g, -1, -2) + acc) @ tr(ck, -1, -2)
        )
        g = eye - ck @ m @ f[k]
        out[k] = g @ pa[k] @ tr(g, -1, -2) + acc
    return out


def smoother_random_error(
    systems: Sequence[DiscreteSystem],
    augs: Sequence[object],
    noise: ObserverNoise,
    model_index: np.ndarray,
    avail: np.ndarray,
    q: dict[str, np.ndarray],
    p0: np.ndarray,
) -> dict[str, np.ndarray]:
    """Per-sample random-error variance of the RTS-smoothed heading-frame wind (x, y).

    :func:`smoother_error_covariance` on each horizontal channel of the scheduled models,
    with the filter's gains (its own ``Q``) and a truth whose wind is a random walk of the
    local intensity ``q`` of :func:`adaptive_random_error`, sample by sample.

    Parameters
    ----------
    systems : sequence of DiscreteSystem
        The filter's discretised models (reduced form), indexed by ``model_index``.
    augs : sequence of windval.uas.models.AugmentedModel
        Their augmented models (for the unit wind noise).
    noise : ObserverNoise
        Measurement noise (the actual one is assumed to be the descriptor's).
    model_index : ndarray of int, shape (N,)
    avail : ndarray of bool, shape (N, 9)
        Which outputs ``[phi theta psi Vx Vy Vz p q r]`` each sample has.
    q : dict
        ``"x"``, ``"y"``: local wind random-walk PSD per sample ((m/s)^2/s).
    p0 : ndarray, shape (12, 12)
        The filter's initial a-priori covariance
        (:func:`windval.uas.kalman.initial_covariance` unless the caller gave one).

    Returns
    -------
    dict
        ``"x"``, ``"y"``: variance per sample ((m/s)^2).
    """
    zero = ObserverNoise(
        measurement_sigma=noise.measurement_sigma,
        process_psd={"position": 0.0, "attitude": 0.0, "velocity": 0.0, "rates": 0.0},
        wind_vertical_ratio=noise.wind_vertical_ratio,
    )
    mi = np.asarray(model_index, np.int64)
    q_unit = np.stack(
        [
            estimation_system(aug, zero, 1.0).discretize(s.dt).Q
            for s, aug in zip(systems, augs, strict=True)
        ]
    )
    f_all = np.stack([s.F for s in systems])
    h_all = np.stack([s.H for s in systems])
    r_all = np.stack([s.R for s in systems])
    qf_all = np.stack([s.Q for s in systems])
    parts: list[tuple[np.ndarray, ...]] = []
    for axis, (si, oi, _, _) in _CHANNELS.items():
        parts.append(
            (
                f_all[:, si][:, :, si][mi],
                h_all[:, oi][:, :, si][mi],
                r_all[:, oi][:, :, oi][mi],
                qf_all[:, si][:, :, si][mi],
                np.asarray(q[axis], float)[:, None, None] * q_unit[:, si][:, :, si][mi],
                np.asarray(avail, bool)[:, oi],
                np.asarray(p0, float)[np.ix_(si, si)],
            )
        )
    cols = list(zip(*parts, strict=True))
    f, h, r, qf, qt, av = (np.stack(x, axis=1) for x in cols[:6])
    pm0 = np.stack(cols[6])
    cov = _smoother_error_batch(f, h, r, qf, qt, av, pm0, pm0)
    return {axis: cov[:, b, wi, wi] for b, (axis, (_, _, wi, _)) in enumerate(_CHANNELS.items())}


def heading_noise_covariance(
    northward: np.ndarray, eastward: np.ndarray, sigma_psi: float
) -> np.ndarray:
    """North/east covariance the heading noise adds when the wind is rotated to the Earth.

    The estimate is made in the heading frame and rotated back with the *measured*
    heading, ``W_N = cos(psi) W_x - sin(psi) W_y``, ``W_E = sin(psi) W_x + cos(psi) W_y``;
    a heading error ``d psi`` turns it by ``d(W_N, W_E)/d psi = (-W_E, W_N)``, so a white
    heading noise of ``sigma_psi`` adds ``sigma_psi^2 (-W_E, W_N)(-W_E, W_N)'`` to each
    sample's covariance: an error across the wind, sample to sample (3 m/s and 1 deg:
    0.05 m/s, the size of the smoothed estimate's own random error).

    Parameters
    ----------
    northward, eastward : ndarray
        The wind estimate (m/s).
    sigma_psi : float
        Heading measurement noise (rad; the descriptor's ``measurement_sigma.psi``).

    Returns
    -------
    ndarray, shape (N, 2, 2)
        Covariance, ``[north, east]`` order ((m/s)^2).

    Examples
    --------
    >>> cov = heading_noise_covariance(np.array([0.0]), np.array([3.0]), np.radians(1.0))
    >>> round(float(np.sqrt(cov[0, 0, 0])), 4)  # m/s across a 3 m/s eastward wind
    0.0524
    """
    d = np.stack([-np.asarray(eastward, float), np.asarray(northward, float)], axis=-1)
    d = np.where(np.isfinite(d), d, 0.0)
    return sigma_psi**2 * d[:, :, None] * d[:, None, :]


def _centred_mean(x: np.ndarray, n: int) -> np.ndarray:
    s = pd.Series(x)
    return s.rolling(n, center=True, min_periods=max(3, n // 10)).mean().to_numpy()


def adaptive_random_error(
    models: Sequence[ErrorModel],
    model_index: np.ndarray,
    wind: dict[str, np.ndarray],
    phase: np.ndarray,
    dt: float,
    *,
    window: float = 120.0,
) -> dict[str, dict[str, np.ndarray]]:
    """Per-sample random-error variance of the heading-frame wind (x, y).

    The local wind intensity ``q`` comes from the structure function of the filter's own
    wind estimate at the models' lag ``L`` (a few wind time constants): its mean square
    is linear in ``q``, ``E[(W_{k+L} - W_k)^2] = a + q b`` (``a`` from the measurement
    noise, ``b`` about ``L dt``: the estimate's lag error nearly cancels in the
    difference; both exact for a random-walk wind, :func:`error_model`), averaged over a
    centred ``window``.  Turbulence is not a random walk,
    but at the filter's time scale its increments are: this is the ``q`` that sets the
    filter's error.

    Parameters
    ----------
    models : sequence of ErrorModel
        One per filter model.
    model_index : ndarray of int
        Model of each sample.
    wind : dict
        ``"x"``, ``"y"``: the filter's heading-frame wind estimate (m/s).
    phase : ndarray of int
        Samples since the last velocity fix.
    dt : float
        Grid interval (s).
    window : float
        Centred averaging window of the structure function (s).

    Returns
    -------
    dict
        ``var`` (per axis: variance), ``tau`` (per axis: correlation time in samples),
        ``q`` (per axis: local wind random-walk PSD estimate, (m/s)^2/s; the input of
        :func:`smoother_random_error`).
    """
    n = model_index.size
    out: dict[str, dict[str, np.ndarray]] = {"var": {}, "tau": {}, "q": {}}
    w = max(3, int(round(window / dt)))
    lag = int(min(max(models[0].lag, 1), max(n - 1, 1)))
    for axis in ("x", "y"):
        var_r, var_u = np.empty(n), np.empty(n)
        tau_r, tau_u = np.empty(n), np.empty(n)
        s_r, s_u = np.empty(n), np.empty(n)
        for j, m in enumerate(models):
            sel = model_index == j
            ph = np.minimum(phase[sel], m.period - 1)
            var_r[sel], var_u[sel] = m.wind_r[axis][ph], m.wind_u[axis][ph]
            tau_r[sel], tau_u[sel] = m.tau_r[axis][ph], m.tau_u[axis][ph]
            s_r[sel], s_u[sel] = m.structure_r[axis], m.structure_u[axis]
        x = np.asarray(wind[axis], float)
        d2 = np.full(n, np.nan)
        if n > lag:
            d2[lag // 2 : lag // 2 + n - lag] = (x[lag:] - x[:-lag]) ** 2
        q = np.maximum((_centred_mean(d2, w) - _centred_mean(s_r, w)) / _centred_mean(s_u, w), 0.0)
        q = pd.Series(q).ffill().bfill().fillna(0.0).to_numpy()
        var = var_r + q * var_u
        out["var"][axis] = var
        with np.errstate(invalid="ignore", divide="ignore"):
            out["tau"][axis] = np.where(var > 0, (var_r * tau_r + q * var_u * tau_u) / var, 1.0)
        out["q"][axis] = q
    return out


def systematic_components(
    aircraft: Aircraft,
    rates: np.ndarray,
    model_index: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    psi: np.ndarray,
    *,
    frame: str | None = None,
    wind: tuple[np.ndarray, np.ndarray] | None = None,
    heading_bias_deg: float = HEADING_BIAS_DEG,
    drag: Mapping[str, np.ndarray] | None = None,
) -> tuple[list[str], np.ndarray, list[str]]:
    """Signed systematic error contributions per source and sample, north and east.

    Parameters
    ----------
    aircraft : Aircraft
    rates : ndarray
        Ascent rates of the model indices (m/s).
    model_index : ndarray of int
    theta, phi : ndarray
        The filter's trimmed attitude (rad).
    psi : ndarray
        Heading (rad).
    frame : str, optional
        Model frame (the gains' SEs do not depend on it).
    wind : tuple of ndarray, optional
        The estimate's (north, east) wind [m/s]: with it, a heading bias of
        ``heading_bias_deg`` turns it, source ``psi_bias`` (``(-east, north) * bias``).
    heading_bias_deg : float
        One-sigma heading bias of the flight [degree] (:data:`HEADING_BIAS_DEG`); a heading
        offset fitted on the flight (``attitude_trim["psi"]``, :mod:`windval.uas.heading`)
        replaces it with its standard error.
    drag : mapping, optional
        :func:`windval.uas.drag.drag_correction` of the estimate: the gains' and trims'
        contributions (linear-model wind) go through its ``jacobian``, and its ``dx``, ``dy``
        (one SE of ``k_2``, or of a tilt curve the models follow) are its ``source``
        (``drag_curve``, ``tilt_curve``).  On a tilt curve the gains move no steady wind
        (the map reads the lean ``u/k``), so they are no source there: the curve's error,
        the trim, the level and the heading bias are (the tilt method's, with the trim).
        Without it, a descriptor without
        a drag curve gets :data:`~windval.uas.drag.LINEAR_DRAG_NOTE` in the notes.

    Returns
    -------
    sources : list of str
        E.g. ``"k_x@0.5"``, ``"theta_trim"``, ``"theta_level"`` (the tilt calibration's
        ``level_sigma``, the day-to-day level error, along each axis), ``"psi_bias"``.
    components : ndarray, shape (N, n_sources, 2)
        North and east contribution of each source at one standard error (m/s).
    notes : list of str
        What could not be included and why.
    """
    del frame
    n = model_index.size
    c, s = np.cos(psi), np.sin(psi)
    sources: list[str] = []
    comps: list[np.ndarray] = []
    notes: list[str] = []
    gains = {}
    # models that follow a tilt curve read S(lean) at steady state whatever their gains
    # (u/k is the lean): the curve's parameter error (tilt_curve) replaces theirs
    follows = drag is not None and drag.get("source") == "tilt_curve"
    for j, rate in enumerate(rates):
        if not np.any(model_index == j):
            continue
        model = linear_model(aircraft, float(rate))
        g = steady_tilt_gains(model)
        gains[j] = g
        if follows:
            continue
        entry = aircraft.rate_entry(float(rate))
        corr = entry.correlation
        for axis, num, den, k, att in (
            ("x", "X_theta", "X_u", g.k_x, theta),
            ("y", "Y_phi", "Y_v", g.k_y, phi),
        ):
            a, b = model.parameters[num], model.parameters[den]
            sa, sb = model.standard_errors.get(num), model.standard_errors.get(den)
            if sa is None or sb is None:
                notes.append(
                    f"{num} or {den} at {rate:g} m/s has no standard error: k_{axis} not included"
                )
                continue
            rho = corr.value(num, den) if corr is not None else 0.0
            rel2 = (sa / a) ** 2 + (sb / b) ** 2 - 2 * rho * sa * sb / (a * b)
            k_se = abs(a / b) * float(np.sqrt(max(rel2, 0.0)))
            d = np.where(model_index == j, att * k_se, 0.0)
            comps.append(_to_ne(axis, d, c, s))
            sources.append(f"k_{axis}@{rate:g}")
            del k
    trim = aircraft.conventions.attitude_trim
    for axis, name in (("x", "theta"), ("y", "phi")):
        q = trim.get(name)
        if q is None or q.se is None:
            notes.append(
                f"attitude trim {name} has no standard error in the descriptor: not included"
            )
            continue
        se = q.se_si({})
        k_arr = np.zeros(n)
        for j, g in gains.items():
            k_arr[model_index == j] = g.k_x if axis == "x" else g.k_y
        comps.append(_to_ne(axis, -k_arr * se, c, s))
        sources.append(f"{name}_trim")
    level = aircraft.tilt_calibration.level_sigma if aircraft.tilt_calibration else None
    if level is not None:  # the calibration's level error (day to day): one per axis
        for axis, name in (("x", "theta"), ("y", "phi")):
            k_arr = np.zeros(n)
            for j, g in gains.items():
                k_arr[model_index == j] = g.k_x if axis == "x" else g.k_y
            comps.append(_to_ne(axis, k_arr * level.si({}), c, s))
            sources.append(f"{name}_level")
    if drag is not None:
        # the gains' and trims' contributions are to the linear model's airspeed: through the
        # drag curve's Jacobian (heading frame) into the true one
        comps = [_through(drag["jacobian"], v, psi) for v in comps]
        comps.append(np.stack(rotate_to_ned(drag["dx"], drag["dy"], psi), axis=-1))
        sources.append(drag["source"])
    elif aircraft.drag is None:
        notes.append(LINEAR_DRAG_NOTE)
    fitted = aircraft.conventions.attitude_trim.get("psi")  # the flight's heading check
    if fitted is not None and fitted.se is not None:
        heading_bias_deg = float(np.degrees(fitted.se_si({})))
    if wind is None:
        notes.append("heading bias not included (no wind given)")
    elif heading_bias_deg > 0:
        bias = np.radians(heading_bias_deg)
        wn, we = np.asarray(wind[0], float), np.asarray(wind[1], float)
        comps.append(np.stack([-we * bias, wn * bias], axis=-1))
        sources.append("psi_bias")
    arr = np.stack(comps, axis=1) if comps else np.zeros((n, 0, 2))
    return sources, arr, notes


def _through(jac: np.ndarray, ne: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """A north/east error vector (N, 2) through a heading-frame Jacobian (N, 2, 2)."""
    xy = np.stack(rotate_to_heading(ne[:, 0], ne[:, 1], psi), axis=-1)
    jxy = np.einsum("nij,nj->ni", jac, xy)
    return np.stack(rotate_to_ned(jxy[:, 0], jxy[:, 1], psi), axis=-1)


def wind_errors(
    aircraft: Aircraft,
    *,
    wn: np.ndarray,
    we: np.ndarray,
    psi: np.ndarray,
    var_xy: np.ndarray,
    tau_xy: tuple[np.ndarray, np.ndarray],
    sigma_psi: float,
    dt: float,
    rates: np.ndarray,
    model_index: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    drag: Mapping[str, np.ndarray] | None = None,
) -> dict[str, object]:
    """The wind estimate's random and systematic errors from the filter's body-axis ones.

    The one path of batch DRBWindPro and the live estimator: the body-axis random variances
    rotated to north/east, the heading noise, a calibrated descriptor's window scatter
    (``tilt_calibration.residual_sigma``, correlated over its ``average_s``), their
    correlation times, and the systematic components of :func:`systematic_components`.

    Parameters
    ----------
    aircraft : Aircraft
        The descriptor the estimate used.
    wn, we : ndarray, shape (N,)
        North and east wind (m/s).
    psi : ndarray, shape (N,)
        Heading (rad).
    var_xy : ndarray, shape (N, 2)
        Random-error variances of the body-axis wind states (m2 s-2).
    tau_xy : tuple of ndarray
        Their correlation times (s).
    sigma_psi : float
        Heading measurement noise (rad).
    dt : float
        Sample interval (s).
    rates, model_index, theta, phi : ndarray
        As for :func:`systematic_components`.
    drag : mapping, optional
        :func:`windval.uas.drag.drag_correction` of the estimate (``wn``, ``we`` are the
        corrected wind): the body-axis covariance goes through its ``jacobian``, and
        :func:`systematic_components` gets it.

    Returns
    -------
    dict
        ``cov_ne`` (N, 2, 2), ``se_speed``, ``se_dir``, ``tau_n``, ``tau_e``, ``sources``,
        ``components``, ``notes``, ``sys_n``, ``sys_e``, ``sys_speed``.
    """
    n = wn.size
    c, s = np.cos(psi), np.sin(psi)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (N, 2, 2): NE <- xy
    cov_xy = np.zeros((n, 2, 2))
    cov_xy[:, 0, 0], cov_xy[:, 1, 1] = var_xy[:, 0], var_xy[:, 1]
    if drag is not None:  # the linear model's airspeed errors through the drag curve
        jac = drag["jacobian"]
        cov_xy = jac @ cov_xy @ jac.transpose(0, 2, 1)
        var_xy = np.stack([cov_xy[:, 0, 0], cov_xy[:, 1, 1]], axis=-1)
    cov_ne = rot @ cov_xy @ rot.transpose(0, 2, 1)
    cov_psi = heading_noise_covariance(wn, we, sigma_psi)
    cov_ne = cov_ne + cov_psi
    tau_x, tau_y = tau_xy
    with np.errstate(invalid="ignore", divide="ignore"):
        # the heading noise is white: correlation time one sample
        tau_n = (
            c**2 * var_xy[:, 0] * tau_x + s**2 * var_xy[:, 1] * tau_y + cov_psi[:, 0, 0] * dt
        ) / cov_ne[:, 0, 0]
        tau_e = (
            s**2 * var_xy[:, 0] * tau_x + c**2 * var_xy[:, 1] * tau_y + cov_psi[:, 1, 1] * dt
        ) / cov_ne[:, 1, 1]
    tc = aircraft.tilt_calibration
    if tc is not None and tc.filter_error_scale is not None:
        # the filter's random error as the calibration flights measured it
        cov_ne = cov_ne * tc.filter_error_scale**2
    if tc is not None and tc.residual_sigma is not None and tc.average_s:
        # a calibrated descriptor: the scatter of the calibration's window means about its
        # steady relation (against the reference) is a random error of the model's wind
        # too, correlated over the calibration's window. It already holds the noise the
        # filter's own random error describes (both are the scatter of a window mean), so
        # the larger of the two at the calibration's window is taken, not their sum (the
        # sum made the held-out airframe's SE 1.9 times its median error)
        s2 = tc.window_sigma(np.hypot(wn, we)) ** 2  # at each sample's speed
        window = float(tc.average_s)
        finite = np.isfinite(wn) & np.isfinite(we)
        for k, tau in ((0, tau_n), (1, tau_e)):
            var = cov_ne[:, k, k]
            with np.errstate(invalid="ignore"):
                own = var * np.minimum(1.0, tau / window)  # its window mean's variance
                calibration = finite & (own < s2)
                new_var = np.maximum(var, s2)
            # where the calibration's is larger: its variance at the window, never less than
            # the filter's per sample (so a shorter mean keeps the filter's error)
            tau[calibration] = window * s2[calibration] / new_var[calibration]
            cov_ne[calibration, k, k] = new_var[calibration]
    se_speed, se_dir = speed_direction_se(wn, we, cov_ne)
    sources, comps, notes = systematic_components(
        aircraft, rates, model_index, theta, phi, psi, wind=(wn, we), drag=drag
    )
    speed = np.hypot(wn, we)
    with np.errstate(invalid="ignore", divide="ignore"):
        along = (wn[:, None] * comps[:, :, 0] + we[:, None] * comps[:, :, 1]) / speed[:, None]
    return {
        "cov_ne": cov_ne,
        "se_speed": se_speed,
        "se_dir": se_dir,
        "tau_n": tau_n,
        "tau_e": tau_e,
        "sources": sources,
        "components": comps,
        "notes": notes,
        "sys_n": np.sqrt(np.sum(comps[:, :, 0] ** 2, axis=1)),
        "sys_e": np.sqrt(np.sum(comps[:, :, 1] ** 2, axis=1)),
        "sys_speed": np.sqrt(np.sum(along**2, axis=1)),
    }


def estimate_error_fields(errors: dict[str, object]) -> dict[str, object]:
    """:func:`wind_errors` as the error fields of a :class:`~windval.uas.result.WindEstimate`."""
    cov = errors["cov_ne"]
    return {
        "eastward_wind_standard_error": np.sqrt(cov[:, 1, 1]),
        "northward_wind_standard_error": np.sqrt(cov[:, 0, 0]),
        "wind_speed_standard_error": errors["se_speed"],
        "wind_from_direction_standard_error": errors["se_dir"],
        "eastward_wind_systematic_error": errors["sys_e"],
        "northward_wind_systematic_error": errors["sys_n"],
        "wind_speed_systematic_error": errors["sys_speed"],
        "systematic_sources": tuple(errors["sources"]),
        "systematic_components": errors["components"],
        "eastward_wind_error_correlation_time": errors["tau_e"],
        "northward_wind_error_correlation_time": errors["tau_n"],
    }


def _to_ne(axis: str, d: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    if axis == "x":
        return np.stack([c * d, s * d], axis=-1)
    return np.stack([-s * d, c * d], axis=-1)


# ---------------------------------------------------------------------------------------
# averages


def average_uncertainty(
    estimate: xr.Dataset,
    window: float | str = 300.0,
    *,
    exclude: Sequence[str] = DEFAULT_EXCLUDE,
    min_coverage: float = 0.5,
) -> xr.Dataset:
    """Vector means over consecutive windows with their random, systematic and total error.

    Parameters
    ----------
    estimate : xarray.Dataset
        From :func:`windval.estimate_wind` (DRBWindPro: the random and systematic error
        variables must be present).
    window : float or str
        Window length in seconds, or a pandas frequency string (``"5min"``); windows
        start at the first sample.
    exclude : sequence of str
        QC flags (:data:`windval.uas.QC_FLAGS`) whose samples are left out.
    min_coverage : float
        Windows whose valid samples cover less than this fraction of the window are NaN
        (their ``n_samples`` is kept).

    Returns
    -------
    xarray.Dataset
        On ``time`` (window centres, with ``time_bnds``): ``eastward_wind``,
        ``northward_wind``, ``wind_speed``, ``wind_from_direction`` (of the vector mean)
        and for each ``*_random_error`` (the mean of correlated errors: per-sample random
        variance times its correlation time, summed), ``*_systematic_error`` (the signed
        per-source contributions averaged, then added in quadrature) and
        ``*_standard_error`` (both in quadrature); ``n_samples``.

    Raises
    ------
    DataError
        Without the uncertainty variables (a baseline estimate, or an old file).

    Examples
    --------
    >>> means = average_uncertainty(wind, 300.0)  # doctest: +SKIP
    >>> means["wind_speed"], means["wind_speed_standard_error"]  # doctest: +SKIP
    """
    need = [
        "eastward_wind",
        "northward_wind",
        "eastward_wind_standard_error",
        "northward_wind_standard_error",
        "eastward_wind_error_correlation_time",
        "northward_wind_error_correlation_time",
        "eastward_wind_systematic_component",
        "northward_wind_systematic_component",
    ]
    missing = [v for v in need if v not in estimate]
    if missing:
        raise DataError(
            "the estimate lacks " + ", ".join(missing) + "; average_uncertainty needs a "
            "DRBWindPro estimate of windval.estimate_wind"
        )
    t = estimate["time"].values
    if t.size < 2:
        raise DataError("the estimate has fewer than two samples")
    dt = float(np.median(np.diff(t)) / np.timedelta64(1, "s"))
    length = (
        float(pd.Timedelta(window).total_seconds()) if isinstance(window, str) else float(window)
    )
    if not length > 0:
        raise DataError(f"the averaging window must be positive, not {window!r}")
    secs = (t - t[0]) / np.timedelta64(1, "s")
    win = np.floor(secs / length).astype(np.int64)
    ok = np.isfinite(estimate["eastward_wind"].values) & np.isfinite(
        estimate["northward_wind"].values
    )
    bad = [f for f in exclude if f not in QC_FLAGS]
    if bad:
        raise DataError(f"unknown QC flags {bad}; known: {list(QC_FLAGS)}")
    if "qc_eastward_wind" in estimate and exclude:
        ok &= ~contract.qc_mask(estimate, "eastward_wind", list(exclude)).values.astype(bool)
    e = estimate["eastward_wind"].values
    nn = estimate["northward_wind"].values
    se_e = estimate["eastward_wind_standard_error"].values
    se_n = estimate["northward_wind_standard_error"].values
    tau_e = estimate["eastward_wind_error_correlation_time"].values / dt
    tau_n = estimate["northward_wind_error_correlation_time"].values / dt
    ce = estimate["eastward_wind_systematic_component"].transpose("time", ...).values
    cn = estimate["northward_wind_systematic_component"].transpose("time", ...).values
    n_win = int(win.max()) + 1
    rows = {k: np.full(n_win, np.nan) for k in (
        "e", "n", "re", "rn", "se", "sn", "ss", "cnt"
    )}  # fmt: skip
    speeds_sys = np.full(n_win, np.nan)
    dir_sys = np.full(n_win, np.nan)
    for w in range(n_win):
        sel = (win == w) & ok
        m = int(sel.sum())
        rows["cnt"][w] = m
        if m == 0 or m * dt < min_coverage * length:
            continue
        me, mn = float(e[sel].mean()), float(nn[sel].mean())
        rows["e"][w], rows["n"][w] = me, mn
        for key, se, tau in (("re", se_e, tau_e), ("rn", se_n, tau_n)):
            var = se[sel] ** 2
            rows[key][w] = float(
                np.sqrt(min(var.mean(), np.sum(var * np.maximum(tau[sel], 1.0)) / m**2))
            )
        de = ce[sel].mean(axis=0) if ce.ndim == 2 else np.zeros(0)
        dn = cn[sel].mean(axis=0) if cn.ndim == 2 else np.zeros(0)
        rows["se"][w] = float(np.sqrt(np.sum(de**2)))
        rows["sn"][w] = float(np.sqrt(np.sum(dn**2)))
        sp = np.hypot(me, mn)
        if sp > 0:
            ds = (mn * dn + me * de) / sp
            dd = (mn * de - me * dn) / sp**2
            speeds_sys[w] = float(np.sqrt(np.sum(ds**2)))
            dir_sys[w] = float(np.degrees(np.sqrt(np.sum(dd**2))))
    speed, direction = contract.wind_speed_direction(rows["n"], rows["e"])
    cov_r = np.zeros((n_win, 2, 2))
    cov_r[:, 0, 0], cov_r[:, 1, 1] = rows["rn"] ** 2, rows["re"] ** 2
    sp_r, dir_r = speed_direction_se(rows["n"], rows["e"], cov_r)
    start = t[0] + (np.arange(n_win) * length * 1e9).astype("timedelta64[ns]")
    end = start + np.timedelta64(int(round(length * 1e9)), "ns")
    centre = start + (end - start) // 2
    out = xr.Dataset(coords={"time": contract.time_coord(centre, bounds="time_bnds")})
    out["time_bnds"] = xr.Variable(("time", "nv"), np.stack([start, end], axis=1))

    def put(name: str, values: np.ndarray, base: str, kind: str) -> None:
        attrs = contract.cf_attrs(base) if kind == "" else contract.cf_attrs(f"{base}_{kind}")
        attrs["cell_methods"] = f"time: mean (interval: {length:g} s)"
        out[name] = xr.Variable("time", values, attrs=attrs)

    for base, mean, rnd, sysv in (
        ("eastward_wind", rows["e"], rows["re"], rows["se"]),
        ("northward_wind", rows["n"], rows["rn"], rows["sn"]),
        ("wind_speed", speed, sp_r, speeds_sys),
        ("wind_from_direction", direction, dir_r, dir_sys),
    ):
        put(base, mean, base, "")
        put(f"{base}_random_error", rnd, base, "random_error")
        put(f"{base}_systematic_error", sysv, base, "systematic_error")
        put(f"{base}_standard_error", np.hypot(rnd, sysv), base, "total_error")
    out["n_samples"] = xr.Variable(
        "time", rows["cnt"].astype(np.int64), attrs=contract.cf_attrs("n_samples")
    )
    out.attrs = dict(estimate.attrs)
    out.attrs["windval_average"] = (
        f"{length:g}-s vector means; samples with {', '.join(exclude) or 'no'} flags left out"
    )
    return out
