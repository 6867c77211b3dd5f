"""A step-wise Kalman filter: one sample at a time, state and covariance carried.

:func:`windval.uas.kalman.kalman_filter` is a batch engine (it schedules whole stretches of
constant measurement pattern and evaluates them in closed form). Live estimation needs the
same filter one sample at a time; :class:`StepFilter` is the plain a-posteriori recursion
of that engine's documentation, with the same conventions:

* sample ``k`` is updated with the outputs present in ``z_k`` (NaN = missing) through the
  measurement model of ``systems[model_index[k]]``, then predicted to ``k+1`` with that
  system's dynamics and ``u_k``;
* ``x0``/``P0`` are the a-priori state and covariance at the first sample.

The tests run both on the same sequences and require agreement to 1e-9.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from windval.uas.kalman import DiscreteSystem

__all__ = ["StepFilter"]


class StepFilter:
    """Time-varying Kalman filter with missing measurements, advanced one sample per call.

    Parameters
    ----------
    systems : sequence of DiscreteSystem
        Systems of equal dimensions; :meth:`step` chooses one by index.
    x0 : ndarray, shape (n,)
        A-priori state at the first sample.
    P0 : ndarray, shape (n, n)
        A-priori covariance at the first sample.

    Attributes
    ----------
    x, P : ndarray
        The a-priori state and covariance of the next sample.
    steps : int
        Samples processed.
    """

    def __init__(
        self,
        systems: Sequence[DiscreteSystem],
        x0: np.ndarray,
        P0: np.ndarray,  # noqa: N803
    ) -> None:
        self.systems = list(systems)
        self.x = np.array(x0, dtype=float)
        self.P = np.array(P0, dtype=float)
        self.steps = 0
        self._meas: dict[tuple[int, bytes], tuple[np.ndarray, np.ndarray]] = {}

    def step(
        self, z: np.ndarray, u: np.ndarray | None = None, model: int = 0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Update with one sample's measurements, then predict to the next sample.

        Parameters
        ----------
        z : ndarray, shape (p,)
            Measurements; NaN where missing (all NaN: prediction only).
        u : ndarray, shape (m,), optional
            Inputs acting from this sample to the next (zero if omitted).
        model : int
            Index of the system of this sample.

        Returns
        -------
        x : ndarray, shape (n,)
            Filtered (a-posteriori) state of this sample.
        P : ndarray, shape (n, n)
            Its covariance.
        """
        sys = self.systems[model]
        z = np.asarray(z, dtype=float)
        ok = np.isfinite(z)
        x, p = self.x, self.P
        if ok.any():
            key = (model, ok.tobytes())
            if key not in self._meas:
                self._meas[key] = (sys.H[ok], sys.R[np.ix_(ok, ok)])
            h, r = self._meas[key]
            ph = p @ h.T
            s = h @ ph + r
            k = np.linalg.solve(s, ph.T).T
            x = x + k @ (z[ok] - h @ x)
            p = p - k @ s @ k.T
            p = 0.5 * (p + p.T)
        uu = np.zeros(sys.B.shape[1]) if u is None else np.asarray(u, dtype=float)
        self.x = sys.F @ x + sys.B @ uu
        self.P = sys.F @ p @ sys.F.T + sys.Q
        self.steps += 1
        return x, p
