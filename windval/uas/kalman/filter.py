"""Discrete Kalman filter and RTS smoother on a uniform grid, built for speed.

The continuous model ``dx/dt = A x + B u + G n``, ``y = C x + v`` is discretised with a
zero-order hold on the inputs (``scipy.linalg.expm`` of the block matrix) and the process
noise with Van Loan's method.  The filter is the a-posteriori (measurement-update) form::

    x-_k = F x+_{k-1} + B u_{k-1}          P-_k = F P+_{k-1} F' + Q
    K_k  = P-_k H' (H P-_k H' + R)^-1       (rows of missing measurements removed)
    x+_k = x-_k + K_k (z_k - H x-_k)        P+_k = P-_k - K_k S_k K_k'

with missing measurements given as NaN, and the Rauch-Tung-Striebel smoother::

    C_k  = P+_k F' (P-_{k+1})^-1
    xs_k = x+_k + C_k (xs_{k+1} - x-_{k+1})  Ps_k = P+_k + C_k (Ps_{k+1} - P-_{k+1}) C_k'

How it is fast
--------------
* The system is split exactly into independent channels (connected components of the
  coupling of ``F``, ``Q``, ``H``, ``R``); the DRBWindPro model splits into
  longitudinal, lateral, vertical and yaw channels of 2-4 states.
* The gain sequence depends only on the pattern of available measurements (and the model
  index), not on the data.  The pattern is cut into stretches that are periodic (e.g. 5 Hz
  GPS on a 50 Hz grid: period 10).  For each periodic pattern the periodic steady state
  is solved once (a DARE of the period-lifted system, cached), the transient from the
  current covariance to it is evaluated in closed form (the difference of two Riccati
  solutions, ``dP_k = Psi_k dP_0 (I + O_k dP_0)^-1 Psi_k'``, vectorised), and after
  convergence the periodic gains are reused.  Only irregular or undetectable stretches
  (e.g. a GPS gap) run a per-sample Riccati loop.
* On constant-gain stretches the state recursion ``x_{k+1} = M x_k + d_k`` (lifted over
  one period) runs in C through ``scipy.signal.lfilter``: the lifted matrix is brought to
  complex Schur form ``M = Z T Z^H`` and each mode is a first-order complex recursion
  (solved from the last mode to the first).  The RTS backward pass is done the same way;
  the time-varying stretches use a log-depth parallel prefix scan.

BLAS threads
------------
The filter's matrices are tiny, and its few large products (the whole series times a small
matrix) gain nothing from BLAS threads; on a loaded two-core machine threaded OpenBLAS made
the filter 3-6x slower (``python tests/benchmarks/bench_observer.py --threads default``
prints the comparison). :func:`kalman_filter` therefore runs with one BLAS thread when it is
called from the main thread, through :func:`one_blas_thread`: the BLAS libraries are looked
up once per process (not on every call, which cost 0.9 ms), nested calls share one limit,
and the previous setting is restored when the outermost call returns. OpenBLAS has one
process-wide setting: while a filter runs in the main thread, BLAS calls of other threads
also use one thread. Calls from other threads leave the setting alone (setting and restoring
it from several threads races, and can leave the process at one thread); set
``OPENBLAS_NUM_THREADS=1`` for a threaded pool of estimates. ``LIMIT_BLAS = False`` in this
module turns the limit off.

The plain per-sample loop the fast filter is tested against is ``tests/uas/kalman/reference.py``.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from math import gcd
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal
from threadpoolctl import ThreadpoolController

from windval.errors import ModelError
from windval.uas.kalman.discretise import DiscreteSystem
from windval.uas.kalman.linalg import channel_components, riccati_doubling, symmetrize
from windval.uas.kalman.steady import steady_state

__all__ = [
    "KalmanResult",
    "initial_covariance",
    "kalman_filter",
    "one_blas_thread",
    "periodic_prefix",
]

#: Run :func:`kalman_filter` with one BLAS thread (see the module documentation).
LIMIT_BLAS = True

_BLAS: dict[str, Any] = {"controller": None, "depth": 0, "limit": None}


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """One BLAS thread while the block runs, in the main thread; cheap and reentrant.

    The thread pools are found once per process (threadpoolctl's controller is cached), so
    entering costs microseconds. Only the main thread sets and restores the limit: OpenBLAS
    keeps one process-wide setting, and limits set and restored from several threads race
    (a restore can then leave the whole process at one thread); in other threads the block
    runs with the BLAS threads as they are.

    Examples
    --------
    >>> from windval.uas.kalman.filter import one_blas_thread
    >>> with one_blas_thread():
    ...     pass  # many small filters here
    """
    if not LIMIT_BLAS or threading.current_thread() is not threading.main_thread():
        yield
        return
    if _BLAS["depth"] == 0:
        if _BLAS["controller"] is None:
            _BLAS["controller"] = ThreadpoolController()
        _BLAS["limit"] = _BLAS["controller"].limit(limits=1, user_api="blas")
    _BLAS["depth"] += 1
    try:
        yield
    finally:
        _BLAS["depth"] -= 1
        if _BLAS["depth"] == 0:
            _BLAS["limit"].restore_original_limits()
            _BLAS["limit"] = None


def _in_one_blas_thread(func: Callable[..., Any]) -> Callable[..., Any]:
    """Run ``func`` inside :func:`one_blas_thread`."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with one_blas_thread():
            return func(*args, **kwargs)

    return wrapper


@dataclass
class KalmanResult:
    """Output of :func:`kalman_filter` / :func:`reference_filter`.

    Attributes
    ----------
    x : ndarray, shape (N, n)
        Filtered (a-posteriori) states.
    var : ndarray, shape (N, n)
        Diagonal of the filtered covariance.
    cov : ndarray, shape (N, k, k) or None
        Filtered covariance of the states ``cov_states``.
    x_smooth, var_smooth, cov_smooth : ndarray or None
        The same for the RTS smoother (if requested).
    cov_states : tuple of int
    state_names : tuple of str
    info : dict
        Diagnostics (number of channels, samples with time-varying gain, ...).
    """

    x: np.ndarray
    var: np.ndarray
    cov: np.ndarray | None = None
    x_smooth: np.ndarray | None = None
    var_smooth: np.ndarray | None = None
    cov_smooth: np.ndarray | None = None
    cov_states: tuple[int, ...] = ()
    state_names: tuple[str, ...] = ()
    info: dict = field(default_factory=dict)


def _prepare(
    systems: DiscreteSystem | Sequence[DiscreteSystem],
    z: np.ndarray,
    u: np.ndarray | None,
    model_index: np.ndarray | None,
    x0: np.ndarray | None,
) -> tuple[list[DiscreteSystem], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    syslist = [systems] if isinstance(systems, DiscreteSystem) else list(systems)
    if not syslist:
        raise ModelError("no system given")
    n, p = syslist[0].F.shape[0], syslist[0].H.shape[0]
    m = syslist[0].B.shape[1]
    for s in syslist:
        if s.F.shape != (n, n) or s.H.shape != (p, n) or s.B.shape != (n, m):
            raise ModelError("all systems must have the same dimensions")
    z = np.asarray(z, float)
    if z.ndim != 2 or z.shape[1] != p:
        raise ModelError(f"z must have shape (N, {p}), got {z.shape}")
    big_n = z.shape[0]
    if u is None:
        u = np.zeros((big_n, m))
    u = np.asarray(u, float)
    if u.shape != (big_n, m):
        raise ModelError(f"u must have shape ({big_n}, {m}), got {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ModelError("inputs u must be finite (use 0 where unknown)")
    if model_index is None:
        model_index = np.zeros(big_n, dtype=np.int64)
    model_index = np.asarray(model_index, dtype=np.int64)
    if model_index.shape != (big_n,):
        raise ModelError("model_index must have one entry per sample")
    if big_n and (model_index.min() < 0 or model_index.max() >= len(syslist)):
        raise ModelError("model_index out of range")
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, float)
    if x0.shape != (n,):
        raise ModelError(f"x0 must have shape ({n},)")
    return syslist, z, u, model_index, x0


def _lti_recursion(a: np.ndarray, d: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """``Y_t = A Y_{t-1} + d_t`` (t = 0..T-1, ``Y_{-1} = y0``) via Schur form + lfilter.

    ``A = Z T Z^H`` (complex Schur); each mode of the triangular system is a first-order
    complex recursion run by ``scipy.signal.lfilter``, from the last mode to the first.
    Complex products are split into real ones (real BLAS is much faster for these
    skinny shapes than complex BLAS).
    """
    t_len, n = d.shape
    if t_len == 0:
        return np.zeros((0, n))
    if t_len <= 16:
        out = np.empty((t_len, n))
        y = y0
        for t in range(t_len):
            y = a @ y + d[t]
            out[t] = y
        return out
    tri, z = scipy.linalg.schur(a.astype(complex), output="complex")
    zr, zi = np.ascontiguousarray(z.real), np.ascontiguousarray(z.imag)
    e = d @ zr - 1j * (d @ zi)  # rows: Z^H d_t
    xi0 = z.conj().T @ y0
    xr = np.empty((t_len, n))
    xim = np.empty((t_len, n))
    one = np.array([1.0 + 0j])
    for i in range(n - 1, -1, -1):
        g = e[:, i]
        if i < n - 1:
            k = n - i - 1
            pr = np.empty((t_len, k))
            pi = np.empty((t_len, k))
            pr[0], pi[0] = xi0[i + 1 :].real, xi0[i + 1 :].imag
            pr[1:], pi[1:] = xr[:-1, i + 1 :], xim[:-1, i + 1 :]
            tr, ti = tri[i, i + 1 :].real, tri[i, i + 1 :].imag
            g = g + ((pr @ tr - pi @ ti) + 1j * (pr @ ti + pi @ tr))
        lam = tri[i, i]
        out = scipy.signal.lfilter(one, np.array([1.0 + 0j, -lam]), g, zi=np.array([lam * xi0[i]]))[
            0
        ]
        xr[:, i], xim[:, i] = out.real, out.imag
    return xr @ zr.T - xim @ zi.T


def _apply(tab: np.ndarray, v: np.ndarray, phase0: int) -> np.ndarray:
    """Row-wise ``tab[(phase0 + t) % L] @ v_t`` for a periodic table of L rows."""
    big_l = tab.shape[0]
    t_len = v.shape[0]
    if big_l == 1:
        return v @ tab[0].T
    out = np.empty((t_len, tab.shape[1]))
    head = min((-phase0) % big_l, t_len)  # rows before the first full period
    for t in range(head):
        out[t] = tab[(phase0 + t) % big_l] @ v[t]
    nper = (t_len - head) // big_l
    body = slice(head, head + nper * big_l)
    if nper:
        vr = v[body].reshape(nper, big_l, -1).transpose(1, 0, 2)
        np.matmul(
            vr, tab.transpose(0, 2, 1), out=out[body].reshape(nper, big_l, -1).transpose(1, 0, 2)
        )
    for t in range(head + nper * big_l, t_len):
        out[t] = tab[(phase0 + t) % big_l] @ v[t]
    return out


def _periodic_take(table: np.ndarray, phase0: int, t_len: int) -> np.ndarray:
    """``out[t] = table[(phase0 + t) % L]`` for t < t_len (a view of a broadcast fill)."""
    big_l = table.shape[0]
    nper = -(-(phase0 + t_len) // big_l)
    out = np.empty((nper, *table.shape))
    out[:] = table
    return out.reshape((nper * big_l, *table.shape[1:]))[phase0 : phase0 + t_len]


def _affine_periodic(m: np.ndarray, inp: np.ndarray, x_init: np.ndarray, phase0: int) -> np.ndarray:
    """``W_r = M_{(phase0+r) % L} W_{r-1} + inp_r`` with ``W_{-1} = x_init``.

    Lifted over one period the recursion is time-invariant,
    ``y_{i+1} = (M_{L-1}...M_0) y_i + sum_j (M_{L-1}...M_{j+1}) inp_{iL+j}``, which runs
    through :func:`_lti_recursion`; the phases in between follow by L-1 vectorised steps.
    """
    big_l, n, _ = m.shape
    t_len = inp.shape[0]
    if t_len == 0:
        return np.zeros((0, n))
    if big_l == 1:
        return _lti_recursion(m[0], inp, x_init)
    mr = np.roll(m, -phase0, axis=0)
    nfull = t_len // big_l
    w = np.empty((t_len, n))
    last = x_init
    if nfull:
        suffix = np.empty((big_l, n, n))  # suffix[j] = M_{L-1} ... M_{j+1}
        suffix[-1] = np.eye(n)
        for j in range(big_l - 2, -1, -1):
            suffix[j] = suffix[j + 1] @ mr[j + 1]
        ip3 = inp[: nfull * big_l].reshape(nfull, big_l, n)
        d = ip3.reshape(nfull, big_l * n) @ suffix.transpose(0, 2, 1).reshape(big_l * n, n)
        y = _lti_recursion(suffix[0] @ mr[0], d, x_init)  # W at the end of each period
        w3 = w[: nfull * big_l].reshape(nfull, big_l, n)
        cur = np.empty((nfull, n))
        cur[0] = x_init
        cur[1:] = y[:-1]
        for j in range(big_l - 1):
            cur = cur @ mr[j].T
            cur += ip3[:, j]
            w3[:, j] = cur
        w3[:, -1] = y
        last = y[-1]
    for t in range(nfull * big_l, t_len):
        last = mr[t % big_l] @ last + inp[t]
        w[t] = last
    return w


def _affine_varying(m: np.ndarray, inp: np.ndarray, x_init: np.ndarray) -> np.ndarray:
    """``W_r = M_r W_{r-1} + inp_r`` with time-varying ``M_r`` (parallel prefix scan)."""
    t_len, n = inp.shape
    if t_len <= 48:
        out = np.empty((t_len, n))
        w = x_init
        for r in range(t_len):
            w = m[r] @ w + inp[r]
            out[r] = w
        return out
    a = m.copy()
    b = inp.copy()
    s = 1
    while s < t_len:
        a_new = a.copy()
        b_new = b.copy()
        a_new[s:] = a[s:] @ a[:-s]
        b_new[s:] = np.einsum("tab,tb->ta", a[s:], b[:-s]) + b[s:]
        a, b = a_new, b_new
        s *= 2
    return a @ x_init + b


def _cov_varying(c: np.ndarray, d: np.ndarray, p_init: np.ndarray) -> np.ndarray:
    """``P_r = C_r P_{r-1} C_r' + D_r`` with ``P_{-1} = p_init`` (prefix scan)."""
    t_len = c.shape[0]
    if t_len <= 48:
        out = np.empty_like(d)
        p = p_init
        for r in range(t_len):
            p = c[r] @ p @ c[r].T + d[r]
            out[r] = p
        return symmetrize(out)
    a = c.copy()
    b = d.copy()
    s = 1
    while s < t_len:
        a_new = a.copy()
        b_new = b.copy()
        a_new[s:] = a[s:] @ a[:-s]
        b_new[s:] = a[s:] @ b[:-s] @ a[s:].transpose(0, 2, 1) + b[s:]
        a, b = a_new, b_new
        s *= 2
    return symmetrize(a @ p_init @ a.transpose(0, 2, 1) + b)


def periodic_prefix(m: np.ndarray, t_len: int, phase0: int) -> np.ndarray:
    """``out[r] = M_{(phase0+r-1)%L} ... M_{phase0}`` for r = 0..t_len (out[0] = I)."""
    big_l, n, _ = m.shape
    mr = np.roll(m, -phase0, axis=0)
    pre = np.empty((big_l + 1, n, n))
    pre[0] = np.eye(n)
    for j in range(big_l):
        pre[j + 1] = mr[j] @ pre[j]
    nper = t_len // big_l + 1
    pows = np.empty((nper, n, n))
    pows[0] = np.eye(n)
    if nper > 1:
        pows[1] = pre[big_l]
    filled = min(2, nper)
    while filled < nper:
        step = pows[filled - 1] @ pre[big_l]  # Pi^filled
        cnt = min(filled, nper - filled)
        pows[filled : filled + cnt] = pows[:cnt] @ step
        filled += cnt
    out = np.matmul(pre[None, :big_l], pows[:, None]).reshape(nper * big_l, n, n)
    return out[: t_len + 1]


@dataclass
class _Periodic:
    """Periodic steady state of one measurement pattern (tables per phase)."""

    keys: tuple[int, ...]
    pm: np.ndarray  # (L, n, n) a-priori
    pp: np.ndarray  # (L, n, n) a-posteriori
    k: np.ndarray  # (L, n, p) gains, zero columns for missing outputs
    phibar: np.ndarray  # (L, n, n) F_j (I - K_j H_j)
    minfo: np.ndarray  # (L, n, n) H_j' S_j^-1 H_j
    rho: float  # spectral radius of the closed-loop period map


@dataclass
class _Block:
    """Gains of a run of samples: per sample (L == 0) or per phase (periodic)."""

    start: int
    end: int
    big_l: int
    phase0: int
    k: np.ndarray  # (rows, n, p)
    pp: np.ndarray  # (rows, n, n)
    model: np.ndarray  # (rows,)

    def rows(self) -> np.ndarray:
        t = np.arange(self.end - self.start)
        return t if self.big_l == 0 else (self.phase0 + t) % self.big_l


class _Channel:
    """One independent channel of the filter."""

    def __init__(
        self, systems: Sequence[DiscreteSystem], si: np.ndarray, oi: np.ndarray, tol: float
    ) -> None:
        self.si, self.oi = si, oi
        self.n, self.p = len(si), len(oi)
        ix = np.ix_(si, si)
        self.F = np.stack([s.F[ix] for s in systems])
        self.B = np.stack([s.B[si] for s in systems])
        self.H = np.stack([s.H[np.ix_(oi, si)] for s in systems])
        self.Q = np.stack([s.Q[ix] for s in systems])
        self.R = np.stack([s.R[np.ix_(oi, oi)] for s in systems])
        self.tol = tol
        # F^-T per model (to recover x+ from x- of the next sample), None if ill-conditioned
        self.f_inv_t = [np.linalg.inv(f).T if np.linalg.cond(f) < 1e8 else None for f in self.F]
        self._diag_r = [not np.any(r - np.diag(np.diag(r))) for r in self.R]
        self._meas: dict[int, tuple[int, np.ndarray, np.ndarray, np.ndarray]] = {}
        self._periodic: dict[tuple[int, ...], _Periodic | None] = {}
        self._lifted: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.n_varying = 0
        self.n_loop = 0

    # -- measurement pattern ------------------------------------------------------------
    def keys(self, avail: np.ndarray, model_index: np.ndarray) -> np.ndarray:
        code = np.zeros(len(model_index), dtype=np.int64)
        for j, o in enumerate(self.oi):
            code |= avail[:, o].astype(np.int64) << j
        return model_index * (1 << self.p) + code

    def meas(self, key: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        got = self._meas.get(key)
        if got is None:
            model, code = key >> self.p, key & ((1 << self.p) - 1)
            rows = np.array([j for j in range(self.p) if code >> j & 1], dtype=int)
            got = (model, rows, self.H[model][rows], self.R[model][np.ix_(rows, rows)])
            self._meas[key] = got
        return got

    def update(self, pm: np.ndarray, key: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Measurement update: (K full, P+, model).

        With a diagonal R the rows are processed one at a time (no matrix inverse;
        identical to the batch update in exact arithmetic) and the batch gain is
        recovered as ``K = P+ H' R^-1``.
        """
        model, rows, h, r = self.meas(key)
        k = np.zeros((self.n, self.p))
        if rows.size == 0:
            return k, pm, model
        if self._diag_r[model]:
            pp = pm
            rd = np.diag(r)
            for j in range(rows.size):
                ph = pp @ h[j]
                pp = pp - np.outer(ph, ph / (h[j] @ ph + rd[j]))
            pp = 0.5 * (pp + pp.T)
            k[:, rows] = (pp @ h.T) / rd
            return k, pp, model
        pht = pm @ h.T
        kt = np.linalg.solve(h @ pht + r, pht.T)
        k[:, rows] = kt.T
        pp = pm - pht @ kt
        return k, 0.5 * (pp + pp.T), model

    def predict(self, pp: np.ndarray, model: int) -> np.ndarray:
        f = self.F[model]
        pm = f @ pp @ f.T + self.Q[model]
        return 0.5 * (pm + pm.T)

    # -- periodic steady state ----------------------------------------------------------
    def periodic(self, keys: tuple[int, ...]) -> tuple[_Periodic | None, int]:
        """Periodic steady state of a pattern, cached under its canonical rotation.

        Returns the tables (None if the pattern has no stabilising steady state) and
        the phase (in the tables) of ``keys[0]``.
        """
        big_l = len(keys)
        rot = min(range(big_l), key=lambda c: keys[c:] + keys[:c])
        canon = keys[rot:] + keys[:rot]
        if canon not in self._periodic:
            self._periodic[canon] = self._solve_periodic(canon)
        return self._periodic[canon], (-rot) % big_l

    def lifted(self, keys: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One period of the Riccati recursion as a single map (cached).

        The a-priori covariance at the start of the next period is
        ``P' = Qp + Ap P (I + Mp P)^-1 Ap'`` with the lifted, decorrelated system
        ``Ap = T_L - S R^-1 H``, ``Qp = V_L - S R^-1 S'`` and information
        ``Mp = H' R^-1 H`` of the stacked measurements of the period.  Returned in the
        doubling convention ``(A0, G0, H0) = (Ap', Mp, Qp)``.
        """
        got = self._lifted.get(keys)
        if got is not None:
            return got
        n = self.n
        big_l = len(keys)
        meas = [self.meas(k) for k in keys]
        fs = [self.F[m[0]] for m in meas]
        qs = [self.Q[m[0]] for m in meas]
        trans = [np.eye(n)]
        v = [np.zeros((n, n))]
        for j in range(big_l):
            trans.append(fs[j] @ trans[j])
            v.append(symmetrize(fs[j] @ v[j] @ fs[j].T + qs[j]))
        blocks = [(j, m[2], m[3]) for j, m in enumerate(meas) if m[1].size]
        if not blocks:
            got = (trans[big_l].T.copy(), np.zeros((n, n)), v[big_l])
            self._lifted[keys] = got
            return got
        # phi_to[j][d] = transition from phase j to phase j + d
        phi_to: list[list[np.ndarray]] = []
        for j in range(big_l + 1):
            row = [np.eye(n)]
            for l_ in range(j, big_l):
                row.append(fs[l_] @ row[-1])
            phi_to.append(row)
        hl = np.vstack([h @ trans[j] for j, h, _ in blocks])
        sizes = [h.shape[0] for _, h, _ in blocks]
        offs = np.concatenate([[0], np.cumsum(sizes)])
        rl = np.zeros((offs[-1], offs[-1]))
        sl = np.zeros((n, offs[-1]))
        for a, (j, hj, rj) in enumerate(blocks):
            hv = hj @ v[j]
            sl[:, offs[a] : offs[a + 1]] = phi_to[j][big_l - j] @ hv.T
            for b in range(a, len(blocks)):
                lb, hb, _ = blocks[b]
                blk = hv @ phi_to[j][lb - j].T @ hb.T
                if a == b:
                    blk = blk + rj
                rl[offs[a] : offs[a + 1], offs[b] : offs[b + 1]] = blk
                rl[offs[b] : offs[b + 1], offs[a] : offs[a + 1]] = blk.T
        chol = np.linalg.cholesky(rl)
        w = np.linalg.solve(chol, hl)  # numpy, not a threaded trsm, for these tiny systems
        uu = np.linalg.solve(chol, sl.T)
        got = (
            (trans[big_l] - uu.T @ w).T.copy(),
            symmetrize(w.T @ w),
            symmetrize(v[big_l] - uu.T @ uu),
        )
        self._lifted[keys] = got
        return got

    def _solve_periodic(self, keys: tuple[int, ...]) -> _Periodic | None:
        n = self.n
        big_l = len(keys)
        try:
            x = riccati_doubling(*self.lifted(keys))
        except np.linalg.LinAlgError:
            return None
        if x is None:
            return None
        # polish: iterate the period map (the fixed point the plain loop converges to)
        for _ in range(20):
            pm_tab, pp_tab, k_tab = self._period_map(x, keys)
            d = _normdiff(pm_tab[big_l], x)
            x = pm_tab[big_l]
            if d <= 1e-15:
                break
        if d > 1e-10:
            return None
        pm_tab, pp_tab, k_tab = self._period_map(x, keys)
        phibar = np.empty((big_l, n, n))
        minfo = np.empty((big_l, n, n))
        for j, key in enumerate(keys):
            model, rows, h, r = self.meas(key)
            hf = np.zeros((self.p, n))
            hf[rows] = h
            phibar[j] = self.F[model] @ (np.eye(n) - k_tab[j] @ hf)
            if rows.size:
                minfo[j] = h.T @ np.linalg.solve(h @ pm_tab[j] @ h.T + r, h)
            else:
                minfo[j] = 0.0
        rho = float(np.max(np.abs(np.linalg.eigvals(_prod(phibar)))))
        if rho >= 1.0 - 1e-12:
            return None
        return _Periodic(keys, pm_tab[:big_l].copy(), pp_tab, k_tab, phibar, minfo, rho)

    def _period_map(
        self, pm0: np.ndarray, keys: Sequence[int]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        big_l = len(keys)
        pm = np.empty((big_l + 1, self.n, self.n))
        pp = np.empty((big_l, self.n, self.n))
        k = np.empty((big_l, self.n, self.p))
        pm[0] = pm0
        for j, key in enumerate(keys):
            k[j], pp[j], model = self.update(pm[j], key)
            pm[j + 1] = self.predict(pp[j], model)
        return pm, pp, k

    # -- gain schedule ------------------------------------------------------------------
    def schedule(self, key: np.ndarray, p0: np.ndarray | None) -> list[_Block]:
        """Gains for every sample, as blocks."""
        blocks: list[_Block] = []
        pm: np.ndarray | None = None if p0 is None else np.array(p0, float)
        for start, end, big_l in _segments(key):
            if big_l == 0:
                if pm is None:
                    pm = self._default_p0(int(key[start]))
                pm = self._loop(key, start, end, pm, blocks)
                continue
            keys = tuple(int(k) for k in key[start : start + big_l])
            per, off = self.periodic(keys) if end - start >= 32 else (None, 0)
            if per is None:
                if pm is None:
                    pm = self._default_p0(keys[0])
                pm = self._doubling_run(keys, start, end, pm, blocks)
                continue
            if pm is None:
                pm = per.pm[off].copy()
            pm = self._periodic_run(per, off, start, end, pm, blocks)
        return blocks

    def _default_p0(self, key: int) -> np.ndarray:
        model = key >> self.p
        sub = DiscreteSystem(
            self.F[model], self.B[model], self.H[model], self.Q[model], self.R[model], 1.0
        )
        return steady_state(sub, method="doubling").P_prior

    def _loop(
        self, key: np.ndarray, start: int, end: int, pm: np.ndarray, blocks: list[_Block]
    ) -> np.ndarray:
        t_len = end - start
        ks = np.empty((t_len, self.n, self.p))
        pps = np.empty((t_len, self.n, self.n))
        models = np.empty(t_len, dtype=np.int64)
        for t in range(t_len):
            ks[t], pps[t], models[t] = self.update(pm, int(key[start + t]))
            pm = self.predict(pps[t], int(models[t]))
        blocks.append(_Block(start, end, 0, 0, ks, pps, models))
        self.n_loop += t_len
        self.n_varying += t_len
        return pm

    def _doubling_run(
        self, keys: tuple[int, ...], start: int, end: int, pm: np.ndarray, blocks: list[_Block]
    ) -> np.ndarray:
        """Exact Riccati over a periodic stretch without a steady state (e.g. a GPS gap).

        The a-priori covariance at every period start is obtained by doubling the
        one-period map (``P_{i+c} = map_c(P_i)`` for c = 1, 2, 4, ...), the phases in
        between by batched one-step updates.
        """
        n = self.n
        big_l = len(keys)
        t_len = end - start
        nfull, rem = divmod(t_len, big_l)
        npst = nfull + 1  # period starts 0..nfull
        a, g, h = self.lifted(keys)
        pst = np.empty((npst, n, n))
        pst[0] = pm
        filled = 1
        eye = np.eye(n)
        while filled < npst:
            cnt = min(filled, npst - filled)
            x = pst[:cnt]
            y = np.linalg.solve(eye + x @ g, x)  # P (I + G P)^-1, symmetric
            pst[filled : filled + cnt] = symmetrize(h + a.T @ y @ a)
            filled += cnt
            if filled < npst:
                wi = np.linalg.solve(eye + g @ h, np.hstack([a, g]))
                a, g, h = (
                    a @ wi[:, :n],
                    symmetrize(g + a @ wi[:, n:] @ a.T),
                    symmetrize(h + a.T @ h @ wi[:, :n]),
                )
        nper = nfull + (1 if rem else 0)
        ks = np.zeros((nper * big_l, n, self.p))
        pps = np.empty((nper * big_l, n, n))
        models = np.empty(nper * big_l, dtype=np.int64)
        cur = pst[:nper]
        exit_pm = pst[nfull]
        for j, key in enumerate(keys):
            kj, ppj, model = self._batch_update(cur, key)
            ks[j::big_l], pps[j::big_l], models[j::big_l] = kj, ppj, model
            cur = symmetrize(self.F[model] @ ppj @ self.F[model].T + self.Q[model])
            if rem and j == rem - 1:
                exit_pm = cur[-1]
        blocks.append(_Block(start, end, 0, 0, ks[:t_len], pps[:t_len], models[:t_len]))
        self.n_varying += t_len
        return exit_pm.copy()

    def _batch_update(self, pm: np.ndarray, key: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Measurement update of a batch of a-priori covariances with one pattern."""
        model, rows, h, r = self.meas(key)
        ks = np.zeros((pm.shape[0], self.n, self.p))
        if rows.size == 0:
            return ks, pm.copy(), model
        pht = pm @ h.T
        kt = np.linalg.solve(h @ pht + r, pht.transpose(0, 2, 1))  # (t, rows, n)
        ks[:, :, rows] = kt.transpose(0, 2, 1)
        return ks, symmetrize(pm - pht @ kt), model

    def _periodic_run(
        self, per: _Periodic, off: int, start: int, end: int, pm: np.ndarray, blocks: list[_Block]
    ) -> np.ndarray:
        big_l = len(per.keys)
        models = np.array([self.meas(k)[0] for k in per.keys])
        delta = pm - per.pm[off]
        k = start
        # first chunk: the predicted length of the transient (deviations decay like rho^2
        # per period), so that one chunk usually suffices
        dev = max(_normdiff(pm, per.pm[off]), self.tol)
        periods = np.log(self.tol / dev) / (2.0 * np.log(max(per.rho, 1e-300))) + 2.0
        chunk = int(min(max(4 * big_l, big_l * np.ceil(1.1 * periods)), 1 << 20))
        while k < end:
            phase = (k - start + off) % big_l
            if _normdiff(per.pm[phase] + delta, per.pm[phase]) <= self.tol:
                blocks.append(_Block(k, end, big_l, phase, per.k, per.pp, models))
                return per.pm[(end - start + off) % big_l].copy()
            t_len = min(end - k, chunk)
            dl = self._transient(per, phase, delta, t_len)  # (t_len + 1, n, n)
            rows = (phase + np.arange(t_len + 1)) % big_l
            err = _normdiff_batch(per.pm[rows] + dl, per.pm[rows])
            bad = np.flatnonzero(err > self.tol)
            conv = 0 if bad.size == 0 else int(bad[-1]) + 1  # first index of the good tail
            done = conv <= t_len - 1 or k + t_len == end
            n_var = min(conv, t_len) if done else t_len
            if n_var:
                self._varying_from_prior(
                    per, rows[:n_var], per.pm[rows[:n_var]] + dl[:n_var], k, blocks
                )
            if done:
                if k + n_var < end:
                    blocks.append(
                        _Block(
                            k + n_var, end, big_l, (phase + n_var) % big_l, per.k, per.pp, models
                        )
                    )
                    return per.pm[(end - start + off) % big_l].copy()
                return per.pm[rows[t_len]] + dl[t_len]
            delta = dl[t_len]
            k += t_len
            chunk *= 2
        return per.pm[(end - start + off) % big_l] + delta

    def _transient(self, per: _Periodic, phase: int, delta0: np.ndarray, t_len: int) -> np.ndarray:
        """Closed-form deviation from the periodic Riccati solution for t_len+1 samples.

        ``dP_k = Psi_k dP_0 (I + O_k dP_0)^-1 Psi_k'`` with ``Psi_k`` the product of the
        periodic closed-loop matrices ``F (I - K H)`` and
        ``O_k = sum_{i<k} Psi_i' H_i' S_i^-1 H_i Psi_i``.
        """
        n = self.n
        psi = periodic_prefix(per.phibar, t_len, phase)  # (t_len+1, n, n)
        big_l = len(per.keys)
        mi = per.minfo[(phase + np.arange(t_len)) % big_l]
        terms = psi[:-1].transpose(0, 2, 1) @ mi @ psi[:-1]
        obs = np.zeros((t_len + 1, n, n))
        np.cumsum(terms, axis=0, out=obs[1:])
        xm = np.eye(n) + obs @ delta0
        ym = psi @ delta0
        sol = np.linalg.solve(xm.transpose(0, 2, 1), ym.transpose(0, 2, 1)).transpose(0, 2, 1)
        return symmetrize(sol @ psi.transpose(0, 2, 1))

    def _varying_from_prior(
        self, per: _Periodic, rows: np.ndarray, pm: np.ndarray, k0: int, blocks: list[_Block]
    ) -> None:
        """Gains and P+ for samples whose a-priori covariance is known (vectorised)."""
        t_len = len(rows)
        ks = np.zeros((t_len, self.n, self.p))
        pps = np.empty((t_len, self.n, self.n))
        models = np.empty(t_len, dtype=np.int64)
        keys = np.asarray(per.keys)[rows]
        for key in np.unique(keys):
            sel = np.flatnonzero(keys == key)
            ks[sel], pps[sel], models[sel] = self._batch_update(pm[sel], int(key))
        blocks.append(_Block(k0, k0 + t_len, 0, 0, ks, pps, models))
        self.n_varying += t_len

    # -- state passes -------------------------------------------------------------------
    def forward(
        self, blocks: list[_Block], z0: np.ndarray, u: np.ndarray, x0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Filtered states x+ (N, n) and priors x- (N+1, n)."""
        big_n = z0.shape[0]
        xf = np.empty((big_n, self.n))
        xp = np.empty((big_n + 1, self.n))
        xp[0] = x0
        eye = np.eye(self.n)
        for b in blocks:
            sl = slice(b.start, b.end)
            f, bm, h = self.F[b.model], self.B[b.model], self.H[b.model]
            m = f @ (eye - b.k @ h)
            fk = f @ b.k
            zz, uu = z0[sl], u[sl]
            if b.big_l:
                finv = self.f_inv_t[b.model[0]]
                if finv is not None and bool(np.all(b.model == b.model[0])):
                    bu = uu @ bm[0].T  # one model: the input term is phase-free
                    inp = _apply(fk, zz, b.phase0)
                    inp += bu
                    nxt = _affine_periodic(m, inp, xp[b.start], b.phase0)
                    xp[b.start + 1 : b.end + 1] = nxt
                    # x+_k = F^-1 (x-_{k+1} - B u_k): one product instead of the update
                    nxt -= bu
                    xf[sl] = nxt @ finv
                else:
                    inp = _apply(np.concatenate([fk, bm], axis=2), np.hstack([zz, uu]), b.phase0)
                    xp[b.start + 1 : b.end + 1] = _affine_periodic(m, inp, xp[b.start], b.phase0)
                    xm = xp[sl]
                    xf[sl] = xm + _apply(b.k, zz - _apply(h, xm, b.phase0), b.phase0)
            else:
                inp = np.einsum("tab,tb->ta", fk, zz) + np.einsum("tab,tb->ta", bm, uu)
                xp[b.start + 1 : b.end + 1] = _affine_varying(m, inp, xp[b.start])
                xm = xp[sl]
                innov = zz - np.einsum("tab,tb->ta", h, xm)
                xf[sl] = xm + np.einsum("tab,tb->ta", b.k, innov)
        return xf, xp

    def smoother_gains(self, b: _Block) -> tuple[np.ndarray, np.ndarray]:
        """RTS gains C and covariance offsets D = P+ - C F P+ per table row."""
        f, q = self.F[b.model], self.Q[b.model]
        fp = f @ b.pp
        pm_next = symmetrize(fp @ f.transpose(0, 2, 1) + q)
        c = np.linalg.solve(pm_next, fp).transpose(0, 2, 1)
        d = symmetrize(b.pp - c @ fp)
        return c, d

    def backward(
        self, blocks: list[_Block], xf: np.ndarray, xp: np.ndarray, want_cov: bool
    ) -> tuple[np.ndarray, list[tuple[int, int, np.ndarray, np.ndarray | None]]]:
        """RTS smoothed states (N, n) and smoothed-covariance segments.

        Segments are ``(k0, k1, table, rows)``: the covariance of sample k in
        ``[k0, k1)`` is ``table[rows[k - k0]]`` (``table[k - k0]`` if rows is None).
        """
        big_n = xf.shape[0]
        xs = np.empty_like(xf)
        xs[-1] = xf[-1]
        last_pp = _block_pp(blocks[-1], big_n - 1)
        ps_next = last_pp
        segs: list[tuple[int, int, np.ndarray, int | None]] = [
            (big_n - 1, big_n, last_pp[None], None)
        ]
        for b in reversed(blocks):
            end = min(b.end, big_n - 1)  # the last sample is its own smoothed value
            t_len = end - b.start
            if t_len <= 0:
                continue
            c, d = self.smoother_gains(b)
            sl = slice(b.start, end)
            nxt = slice(b.start + 1, end + 1)
            if b.big_l:
                e = xf[sl] - _apply(c, xp[nxt], b.phase0)
                c0 = (b.phase0 + t_len - 1) % b.big_l
                crev = c[(-np.arange(b.big_l)) % b.big_l]
                w = _affine_periodic(crev, e[::-1], xs[end], (-c0) % b.big_l)
            else:
                cb = c[:t_len]
                e = xf[sl] - np.einsum("tab,tb->ta", cb, xp[nxt])
                w = _affine_varying(cb[::-1], e[::-1], xs[end])
            xs[sl] = w[::-1]
            if want_cov:
                new = self._smooth_cov(b, c, d, end, ps_next)
                segs.extend(new)
                _, _, tab, phase = new[-1]
                ps_next = tab[0] if phase is None else tab[phase]
        return xs, segs[::-1]

    def _smooth_cov(
        self, b: _Block, c: np.ndarray, d: np.ndarray, end: int, ps_next: np.ndarray
    ) -> list[tuple[int, int, np.ndarray, np.ndarray | None]]:
        """Smoothed covariances of samples [b.start, end) as segments, last segment first."""
        t_len = end - b.start
        if not b.big_l:
            out = _cov_varying(c[:t_len][::-1], d[:t_len][::-1], ps_next)
            return [(b.start, end, out[::-1], None)]
        big_l = b.big_l
        c0 = (b.phase0 + t_len - 1) % big_l
        rev = (c0 - np.arange(big_l)) % big_l  # phase of reversed position r (mod L)
        crev, drev = c[rev], d[rev]
        # steady periodic solution at the input of reversed position 0
        comp = np.eye(self.n)
        dd = np.zeros((self.n, self.n))
        for j in range(big_l):
            comp = crev[j] @ comp
            dd = crev[j] @ dd @ crev[j].T + drev[j]
        y0 = symmetrize(scipy.linalg.solve_discrete_lyapunov(comp, dd))
        steady = np.empty((big_l, self.n, self.n))
        cur = y0
        for j in range(big_l):
            cur = crev[j] @ cur @ crev[j].T + drev[j]
            steady[j] = cur
        steady = symmetrize(steady)
        delta = ps_next - y0
        parts = []
        r = 0
        chunk = max(256, 4 * big_l)
        while r < t_len:
            if _normdiff(steady[r % big_l] + delta, steady[r % big_l]) <= self.tol:
                break
            n_c = min(chunk, t_len - r)
            pre = periodic_prefix(crev, n_c, r % big_l)  # pre[i] = maps r..r+i-1
            dl = symmetrize(pre[1:] @ delta @ pre[1:].transpose(0, 2, 1))
            parts.append(steady[(r + np.arange(n_c)) % big_l] + dl)
            delta = dl[-1]
            r += n_c
            chunk *= 2
        segs: list[tuple[int, int, np.ndarray, int | None]] = []
        if parts:
            trans = np.concatenate(parts)[::-1]
            segs.append((end - r, end, trans, None))
        if r < t_len:
            rev_tab = steady[(-np.arange(big_l)) % big_l]
            segs.append((b.start, end - r, rev_tab, (b.start - end + 1) % big_l))
        return segs


def _prod(maps: np.ndarray) -> np.ndarray:
    out = np.eye(maps.shape[1])
    for m in maps:
        out = m @ out
    return out


def _normdiff(a: np.ndarray, ref: np.ndarray) -> float:
    d = np.sqrt(np.abs(np.diag(ref)))
    d[d == 0] = 1.0
    return float(np.max(np.abs(a - ref) / np.outer(d, d)))


def _normdiff_batch(a: np.ndarray, ref: np.ndarray) -> np.ndarray:
    d = np.sqrt(np.abs(np.einsum("tii->ti", ref)))
    d[d == 0] = 1.0
    return np.max(np.abs(a - ref) / (d[:, :, None] * d[:, None, :]), axis=(1, 2))


def _block_pp(b: _Block, k: int) -> np.ndarray:
    return b.pp[b.rows()[k - b.start]]


def _segments(
    key: np.ndarray, max_period: int = 64, min_len: int = 32
) -> list[tuple[int, int, int]]:
    """Cut the pattern into (start, end, period) stretches; period 0 = irregular."""
    big_n = len(key)
    if big_n == 0:
        return []
    cands = {1}
    counts_all = np.bincount(key)
    for value in np.flatnonzero(counts_all >= 3):
        pos = np.flatnonzero(key == value)
        gaps, counts = np.unique(np.diff(pos), return_counts=True)
        order = np.argsort(-counts)
        d1 = int(gaps[order[0]])
        cands.add(d1)
        if len(order) > 1 and counts[order[1]] >= 0.2 * counts[order[0]]:
            d2 = int(gaps[order[1]])
            cands.update({d2, d1 + d2, d1 * d2 // gcd(d1, d2)})
    cands_l = sorted(c for c in cands if 1 <= c <= max_period)
    breaks = {c: np.flatnonzero(key[c:] != key[:-c]) + c for c in cands_l}
    out: list[tuple[int, int, int]] = []
    s = 0
    irr_start = -1
    while s < big_n:
        best_l, best_end = 0, s
        for c in cands_l:
            if s + c >= big_n:
                e = big_n
            else:
                br = breaks[c]
                i = np.searchsorted(br, s + c)
                e = int(br[i]) if i < len(br) else big_n
            if e > best_end:
                best_l, best_end = c, e
        if best_end - s >= max(min_len, 3 * best_l) or (
            best_end == big_n and irr_start < 0 and best_end - s >= 2 * best_l
        ):
            if irr_start >= 0:
                out.append((irr_start, s, 0))
                irr_start = -1
            out.append((s, best_end, best_l))
            s = best_end
        else:
            if irr_start < 0:
                irr_start = s
            s += 1
    if irr_start >= 0:
        out.append((irr_start, big_n, 0))
    return out


def _channels(
    syslist: Sequence[DiscreteSystem], p0: np.ndarray | None, tol: float
) -> list[_Channel]:
    n = syslist[0].F.shape[0]
    mats = [m for s in syslist for m in (s.F, s.Q)]
    if p0 is not None:
        mats.append(np.asarray(p0))
    comps = channel_components(mats, [s.H for s in syslist], [s.R for s in syslist], n)
    return [_Channel(syslist, si, oi, tol) for si, oi in comps]


def initial_covariance(
    systems: DiscreteSystem | Sequence[DiscreteSystem],
    z: np.ndarray,
    model_index: np.ndarray | None = None,
) -> np.ndarray:
    """Default initial a-priori covariance: the steady state of the first pattern.

    For each channel, the periodic steady-state a-priori covariance of the first
    measurement-availability pattern (or, if that pattern cannot be solved, the steady
    state with all outputs present).

    Returns
    -------
    ndarray, shape (n, n)
    """
    syslist, z, _, model_index, _ = _prepare(systems, z, None, model_index, None)
    n = syslist[0].F.shape[0]
    out = np.zeros((n, n))
    avail = np.isfinite(z)
    for ch in _channels(syslist, None, 1e-12):
        key = ch.keys(avail, model_index)
        segs = _segments(key)
        p = None
        if segs and segs[0][2] and segs[0][1] - segs[0][0] >= 32:
            per, off = ch.periodic(tuple(int(k) for k in key[: segs[0][2]]))
            if per is not None:
                p = per.pm[off]
        if p is None:
            p = ch._default_p0(int(key[0]) if len(key) else 0)
        out[np.ix_(ch.si, ch.si)] = p
    return out


def _emit(
    var: np.ndarray,
    cov: np.ndarray | None,
    si: np.ndarray,
    gi: list[int],
    li: list[int],
    segs: Sequence[tuple[int, int, np.ndarray, int | None]],
    big_n: int,
) -> None:
    """Write a channel's per-sample variances and covariance block from its segments."""
    for k0, k1, tab, phase in segs:
        dg = np.einsum("tii->ti", tab)
        if phase is None:
            var[k0:k1, si] = dg
        else:
            var[k0:k1, si] = _periodic_take(dg, phase, k1 - k0)
        if cov is None:
            continue
        for a, ga in enumerate(gi):
            for b, gb in enumerate(gi):
                col = tab[:, li[a], li[b]]
                cov[k0:k1, ga, gb] = col if phase is None else _periodic_take(col, phase, k1 - k0)


@_in_one_blas_thread
def kalman_filter(
    systems: DiscreteSystem | Sequence[DiscreteSystem],
    z: np.ndarray,
    u: np.ndarray | None = None,
    *,
    model_index: np.ndarray | None = None,
    x0: np.ndarray | None = None,
    P0: np.ndarray | None = None,  # noqa: N803
    smooth: bool = False,
    cov_states: Sequence[int] | None = None,
    tol: float = 1e-11,
) -> KalmanResult:
    """Time-varying Kalman filter (and RTS smoother) with missing measurements.

    Parameters
    ----------
    systems : DiscreteSystem or sequence of DiscreteSystem
        One system, or several of the same dimensions selected per sample by
        ``model_index`` (model switching: the state and covariance carry across).
        Sample ``k`` uses the measurement model and the dynamics to ``k+1`` of
        ``systems[model_index[k]]``.
    z : ndarray, shape (N, p)
        Measurements on the uniform grid; NaN where missing.
    u : ndarray, shape (N, m), optional
        Known inputs (zero if omitted); ``u_k`` acts from sample k to k+1.
    model_index : ndarray of int, shape (N,), optional
    x0 : ndarray, shape (n,), optional
        A-priori state at sample 0 (zeros if omitted).
    P0 : ndarray, shape (n, n), optional
        A-priori covariance at sample 0; default :func:`initial_covariance`.
    smooth : bool, default False
        Also run the RTS smoother (states and covariances).
    cov_states : sequence of int, optional
        States whose full covariance block is returned per sample (e.g. the wind).
    tol : float, default 1e-11
        Normalised covariance difference below which the gains are taken as converged
        to the periodic steady state (the results then agree with the plain loop to
        about this relative precision).

    Returns
    -------
    KalmanResult

    Notes
    -----
    Runs with one BLAS thread (:func:`one_blas_thread`; see the module documentation).
    """
    syslist, z, u, model_index, x0 = _prepare(systems, z, u, model_index, x0)
    n = syslist[0].F.shape[0]
    big_n = z.shape[0]
    avail = np.isfinite(z)
    z0 = np.where(avail, z, 0.0)
    cs = tuple(int(i) for i in cov_states) if cov_states is not None else ()
    res = KalmanResult(
        x=np.empty((big_n, n)),
        var=np.empty((big_n, n)),
        cov=np.zeros((big_n, len(cs), len(cs))) if cs else None,
        cov_states=cs,
        state_names=syslist[0].state_names,
    )
    if smooth:
        res.x_smooth = np.empty((big_n, n))
        res.var_smooth = np.empty((big_n, n))
        res.cov_smooth = np.zeros((big_n, len(cs), len(cs))) if cs else None
    if big_n == 0:
        return res
    p0 = None if P0 is None else np.asarray(P0, float)
    chans = _channels(syslist, p0, tol)
    n_blocks = 0
    for ch in chans:
        key = ch.keys(avail, model_index)
        p0c = None if p0 is None else p0[np.ix_(ch.si, ch.si)]
        blocks = ch.schedule(key, p0c)
        n_blocks += len(blocks)
        zc = z0[:, ch.oi]
        xf, xp = ch.forward(blocks, zc, u, x0[ch.si])
        res.x[:, ch.si] = xf
        local = [(g, int(np.flatnonzero(ch.si == s)[0])) for g, s in enumerate(cs) if s in ch.si]
        gi = [g for g, _ in local]
        li = [i for _, i in local]
        segs = [(b.start, b.end, b.pp, b.phase0 if b.big_l else None) for b in blocks]
        _emit(res.var, res.cov, ch.si, gi, li, segs, big_n)
        if smooth:
            xs, ssegs = ch.backward(blocks, xf, xp, True)
            res.x_smooth[:, ch.si] = xs  # type: ignore[index]
            _emit(res.var_smooth, res.cov_smooth, ch.si, gi, li, ssegs, big_n)  # type: ignore[arg-type]
    res.info = {
        "channels": [tuple(ch.si.tolist()) for ch in chans],
        "blocks": n_blocks,
        "varying_samples": sum(ch.n_varying for ch in chans),
        "loop_samples": sum(ch.n_loop for ch in chans),
    }
    return res
