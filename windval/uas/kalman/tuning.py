"""Observer noise, the estimation system of an augmented model, and the wind-estimate
time constant (t63) and its inverse (the wind random-walk PSD for a wanted t63).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from windval.config.aircraft import Aircraft
from windval.errors import ModelError
from windval.uas.kalman.discretise import ContinuousSystem, DiscreteSystem
from windval.uas.kalman.filter import periodic_prefix
from windval.uas.kalman.linalg import channel_components
from windval.uas.kalman.steady import steady_state

__all__ = [
    "ObserverNoise",
    "estimation_system",
    "wind_step_response",
    "wind_t63",
    "wind_time_constants",
    "q_w_for_time_constant",
]


_T63 = 1.0 - np.exp(-1.0)


@dataclass(frozen=True)
class ObserverNoise:
    """Noise model of the observer (SI units: rad, m, s).

    Attributes
    ----------
    measurement_sigma : Mapping of str to float
        One-sigma noise per output name (``phi``, ``Vx``, ``p``, ...).
    process_psd : Mapping of str to float
        Process-noise PSD per state group: ``position`` (m^2/s), ``attitude`` (rad^2/s),
        ``velocity`` ((m/s^2)^2/s), ``rates`` ((rad/s^2)^2/s).
    wind_vertical_ratio : float
        Vertical wind random-walk PSD as a fraction of the horizontal ``q_W``.
    """

    measurement_sigma: Mapping[str, float]
    process_psd: Mapping[str, float]
    wind_vertical_ratio: float = 0.1

    @classmethod
    def default(cls) -> ObserverNoise:
        """Pixhawk-class defaults (research notes, section 3)."""
        deg = np.pi / 180.0
        return cls(
            measurement_sigma={
                "x": 0.5,
                "y": 0.5,
                "z": 0.3,
                "phi": 0.5 * deg,
                "theta": 0.5 * deg,
                "psi": 1.0 * deg,
                "Vx": 0.10,
                "Vy": 0.10,
                "Vz": 0.15,
                "p": 1.0 * deg,
                "q": 1.0 * deg,
                "r": 1.0 * deg,
            },
            process_psd={"position": 1e-6, "attitude": 1e-6, "velocity": 0.05, "rates": 0.05},
        )

    @classmethod
    def from_aircraft(cls, aircraft: object) -> ObserverNoise:
        """Noise model from an :class:`~windval.uas.aircraft.Aircraft` descriptor."""
        if not isinstance(aircraft, Aircraft):
            raise TypeError("expected an Aircraft descriptor")
        obs = aircraft.observer
        return cls(
            measurement_sigma=obs.measurement_sigma_si(),
            process_psd=obs.process_psd_si(),
            wind_vertical_ratio=obs.wind_vertical_ratio,
        )


def estimation_system(aug: object, noise: ObserverNoise, q_w: float) -> ContinuousSystem:
    """The observer's continuous model for a wind-augmented aircraft model.

    Parameters
    ----------
    aug : windval.uas.models.AugmentedModel
        Wind-augmented model (``paper`` or ``reduced`` form).
    noise : ObserverNoise
        Measurement sigmas and process PSDs.
    q_w : float
        Horizontal wind random-walk PSD ((m/s)^2/s); vertical is
        ``q_w * noise.wind_vertical_ratio``.

    Returns
    -------
    ContinuousSystem
    """
    if not q_w > 0:
        raise ModelError(f"wind random-walk PSD q_W must be positive, got {q_w}")
    psd = {"position": 1e-6, **dict(noise.process_psd)}
    qc = []
    for group in aug.noise_groups:  # type: ignore[attr-defined]
        if group == "wind_h":
            qc.append(q_w)
        elif group == "wind_v":
            qc.append(q_w * noise.wind_vertical_ratio)
        else:
            qc.append(psd[group])
    g = aug.G  # type: ignore[attr-defined]
    q = g @ np.diag(qc) @ g.T
    missing = [o for o in aug.output_names if o not in noise.measurement_sigma]  # type: ignore[attr-defined]
    if missing:
        raise ModelError(f"no measurement sigma for outputs {missing}")
    r = np.diag([noise.measurement_sigma[o] ** 2 for o in aug.output_names])  # type: ignore[attr-defined]
    return ContinuousSystem(
        A=aug.A,  # type: ignore[attr-defined]
        B=aug.B,  # type: ignore[attr-defined]
        C=aug.C,  # type: ignore[attr-defined]
        Q=q,
        R=r,
        state_names=aug.state_names,  # type: ignore[attr-defined]
        output_names=aug.output_names,  # type: ignore[attr-defined]
        input_names=aug.input_names,  # type: ignore[attr-defined]
    )


def wind_step_response(
    system: DiscreteSystem,
    aug: object,
    axis: str = "x",
    duration: float | None = None,
    *,
    stop_at: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Response of the steady-state filter's wind estimate to a unit step of true wind.

    The true wind along ``axis`` jumps by 1 m/s just before sample 0; the air-relative
    velocity jumps by -1 m/s (the inertial velocity is continuous).  With the model
    exact and the input known the estimation error obeys the filter's error dynamics
    only, so the response does not depend on the flight controller.

    Parameters
    ----------
    system : DiscreteSystem
        Discretised observer model (from :func:`estimation_system`).
    aug : windval.uas.models.AugmentedModel
        The augmented model the system was built from (for the state indices).
    axis : {"x", "y", "z"}
    duration : float, optional
        Length of the response (s); default 200 s.
    stop_at : float, optional
        Stop as soon as the response reaches this level.

    Returns
    -------
    t : ndarray
        Time after the step (s), ``k * dt``.
    response : ndarray
        Estimated wind step (m/s) after the measurement update of each sample.
    """
    names = aug.state_names  # type: ignore[attr-defined]
    wi = names.index("W" + axis)
    vi = names.index({"x": "u", "y": "v", "z": "w"}[axis])
    comp = next(
        c
        for c in channel_components([system.F, system.Q], [system.H], [system.R], len(names))
        if wi in c[0]
    )
    si, oi = comp
    ix = np.ix_(si, si)
    sub = DiscreteSystem(
        system.F[ix],
        system.B[si],
        system.H[np.ix_(oi, si)],
        system.Q[ix],
        system.R[np.ix_(oi, oi)],
        system.dt,
    )
    ss = steady_state(sub, method="doubling")
    a_post = np.eye(len(si)) - ss.K @ sub.H
    e0 = np.zeros(len(si))
    e0[list(si).index(wi)] = 1.0
    e0[list(si).index(vi)] = -1.0
    w_local = list(si).index(wi)
    n = int(round((duration or 200.0) / system.dt)) + 1
    # error after the update of sample k: a_post (F a_post)^k e0, evaluated in chunks
    m = (sub.F @ a_post)[None]
    pieces = []
    done = 0
    chunk = 256
    start_pow = np.eye(len(si))
    while done < n:
        cnt = min(chunk, n - done)
        pw = periodic_prefix(m, cnt - 1, 0) @ start_pow  # (F a_post)^(done + j)
        e = (a_post @ pw @ e0)[:, w_local]
        pieces.append(1.0 - e)
        start_pow = m[0] @ pw[-1]
        done += cnt
        if stop_at is not None and pieces[-1].max() >= stop_at:
            out = np.concatenate(pieces)
            k = int(np.argmax(out >= stop_at))
            out = out[: k + 1]
            return np.arange(len(out)) * system.dt, out
        chunk *= 2
    out = np.concatenate(pieces)[:n]
    return np.arange(len(out)) * system.dt, out


def wind_t63(system: DiscreteSystem, aug: object, axis: str = "x") -> float:
    """63 % time (s) of the wind estimate's step response (see :func:`wind_step_response`).

    Linear interpolation between samples; ``inf`` if not reached within 2000 s.
    """
    t, y = wind_step_response(system, aug, axis, duration=2000.0, stop_at=_T63)
    if y[-1] < _T63:
        return float("inf")
    k = len(y) - 1
    if k == 0:
        return 0.0
    return float(t[k - 1] + (_T63 - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def wind_time_constants(
    aug: object, noise: ObserverNoise, q_w: float, dt: float
) -> dict[str, float]:
    """t63 (s) of the wind estimate on each axis for a given ``q_W`` and grid.

    Returns
    -------
    dict
        ``{"x": t63_x, "y": t63_y, "z": t63_z}``.
    """
    system = estimation_system(aug, noise, q_w).discretize(dt)
    return {ax: wind_t63(system, aug, ax) for ax in ("x", "y", "z")}


def q_w_for_time_constant(
    aug: object, noise: ObserverNoise, t63: float, dt: float, *, axis: str = "x"
) -> float:
    """The wind random-walk PSD ``q_W`` that gives a wind-estimate t63 on ``axis``.

    Solves ``wind_t63(q_W) = t63`` (monotonically decreasing in ``q_W``) by Brent's
    method on ``log10(q_W)`` within 1e-9 .. 1e5 (m/s)^2/s.

    Parameters
    ----------
    aug : windval.uas.models.AugmentedModel
    noise : ObserverNoise
    t63 : float
        Target 63 % time (s).
    dt : float
        Grid interval (s).
    axis : {"x", "y", "z"}, default "x"

    Returns
    -------
    float
        ``q_W`` in (m/s)^2/s.

    Raises
    ------
    windval.errors.ModelError
        If the time constant cannot be reached in that range.
    """
    if not t63 > 0:
        raise ModelError(f"wind time constant must be positive, got {t63}")
    # Qd is linear in q_W: discretise twice, then combine (no expm per evaluation)
    base = estimation_system(aug, noise, 1.0).discretize(dt)
    q2 = estimation_system(aug, noise, 2.0).discretize(dt).Q
    dq = q2 - base.Q

    def t63_of(logq: float) -> float:
        sysq = replace(base, Q=base.Q + (10.0**logq - 1.0) * dq)
        return wind_t63(sysq, aug, axis)

    def f(logq: float) -> float:
        return np.log(max(t63_of(logq), 1e-12)) - np.log(t63)

    # t63 ~ q_W^(-1/2): start from that scaling, then bracket
    guess = -1.0 + 2.0 * np.log10(t63_of(-1.0) / t63)
    lo, hi = guess - 0.5, guess + 0.5
    flo, fhi = f(lo), f(hi)
    for _ in range(30):
        if flo >= 0 >= fhi:
            break
        if flo < 0:
            lo, hi, fhi = lo - 1.0, lo, flo
            flo = f(lo)
        else:
            lo, hi, flo = hi, hi + 1.0, fhi
            fhi = f(hi)
        if lo < -12 or hi > 8:
            raise ModelError(f"wind time constant {t63} s out of reach on this grid")
    logq = scipy.optimize.brentq(f, lo, hi, xtol=1e-7)
    return float(10.0**logq)
