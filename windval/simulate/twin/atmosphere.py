"""The twin's atmospheric surface layer: mean profile, mesoscale variation, 3-D turbulence.

Mean wind
    Monin-Obukhov similarity: ``U(z) = u*/k [ln(z/z0) - psi_m(z/L) + psi_m(z0/L)]`` with the
    Businger-Dyer / Paulson (1970) stability function for unstable and Beljaars & Holtslag
    (1991) for stable stratification; ``u*`` is set by the scheduled 10-m speed; the direction
    turns clockwise with height (veer) up to a top height.  The schedule (10-m speed and
    direction, Obukhov length, variability) is interpolated in time (``1/L`` linearly).
Mesoscale variation
    A speed factor and a direction offset common to all heights, each a sum of sinusoids with
    random phases and periods between the scheduled bounds (a red spectrum), scaled by the
    scheduled ``variability``: near 0 the day is stationary, near 1 it is not.
Turbulence
    Random Fourier modes of a von Karman spectrum (isotropic, unit variance per component),
    evaluated in coordinates stretched by the local length scale ``L(z)`` (MIL-HDBK-1797
    low-altitude model: ``L_u = h / (0.177 + 0.000823 h)^1.2``, h in ft) and frozen in the mean
    flow (Taylor): the field at height z moves with ``U(z, t)``.  Standard deviations follow
    surface-layer similarity, ``sigma_w = 1.25 u* (1 - 3 z/L)^(1/3)`` (unstable) or
    ``1.25 u*`` (Panofsky & Dutton 1984), with ``sigma_u = sigma_v = sigma_w / (0.177 +
    0.000823 h)^0.4`` (MIL-HDBK-1797), scaled along and across the mean wind.  A set of modes
    lives for one block (``turbulence.block_s``) and is cross-faded with the next over the
    block's last third (cosine weights, so the variance is constant): this bounds the shear
    distortion of the frozen field and gives the turbulence a finite memory.  Because the
    field is a continuous function of position and time, instruments tens of metres apart see
    related but different winds, and the drone sees the same field as the sonic anemometer
    and the SoDAR beams.

Time is seconds after local midnight of the day; positions are metres east and north of the
campaign origin and height above ground.  The whole field is compiled (numba): one evaluation
costs a few microseconds.
"""

from __future__ import annotations

import math

import numpy as np

from windval._numba import njit, prange
from windval.contract import wind_components
from windval.simulate.twin.spec import AtmosphereSpec

__all__ = ["Atmosphere", "psi_m", "mil_length_scale", "mil_sigma_ratio", "KARMAN"]

#: von Karman constant.
KARMAN = 0.4
_FT = 0.3048
_GRID_DZ = 5.0
_GRID_DT = 10.0


def psi_m(zeta: np.ndarray) -> np.ndarray:
    """Integrated stability function for momentum, psi_m(z/L).

    Paulson (1970) with the Businger-Dyer form for ``zeta < 0``; Beljaars & Holtslag (1991)
    for ``zeta >= 0`` (a = 1, b = 2/3, c = 5, d = 0.35), which stays bounded in strong
    stability.

    Examples
    --------
    Neutral (zero, here as -0.0), and the unstable value at zeta = -1 by hand (x = 17^0.25):

    >>> float(psi_m(np.array(0.0))) == 0.0
    True
    >>> x = 17**0.25
    >>> bool(np.isclose(psi_m(np.array(-1.0)), 2 * np.log((1 + x) / 2)
    ...      + np.log((1 + x * x) / 2) - 2 * np.arctan(x) + np.pi / 2))
    True
    """
    zeta = np.asarray(zeta, dtype=float)
    out = np.zeros_like(zeta)
    neg = zeta < 0
    x = (1.0 - 16.0 * zeta[neg]) ** 0.25
    out[neg] = (
        2.0 * np.log((1.0 + x) / 2.0) + np.log((1.0 + x * x) / 2.0) - 2.0 * np.arctan(x) + np.pi / 2
    )
    z = zeta[~neg]
    a, b, c, d = 1.0, 2.0 / 3.0, 5.0, 0.35
    out[~neg] = -(a * z + b * (z - c / d) * np.exp(-d * z) + b * c / d)
    return out


def _h_ft(z: np.ndarray) -> np.ndarray:
    return np.clip(np.asarray(z, float) / _FT, 10.0, 1000.0)


def mil_length_scale(z: np.ndarray) -> np.ndarray:
    """Longitudinal turbulence length scale of MIL-HDBK-1797 (low altitude) [m]."""
    h = _h_ft(z)
    return h / (0.177 + 0.000823 * h) ** 1.2 * _FT


def mil_sigma_ratio(z: np.ndarray) -> np.ndarray:
    """``sigma_u / sigma_w`` of MIL-HDBK-1797 (low altitude)."""
    h = _h_ft(z)
    return 1.0 / (0.177 + 0.000823 * h) ** 0.4


def _von_karman_modes(
    rng: np.random.Generator, n: int, k_range: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wavenumber vectors (in 1/L), amplitudes (unit variance per component) and phases."""
    edges = np.geomspace(k_range[0], k_range[1], n + 1)
    k = np.sqrt(edges[1:] * edges[:-1])
    dk = np.diff(edges)
    a = 1.339 * k
    energy = a**4 / (1.0 + a**2) ** (17.0 / 6.0)
    amp = np.sqrt(energy * dk)
    # isotropic directions; polarisation perpendicular to k
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), [[1.0, 0.0, 0.0]])
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(d, e1)
    ang = rng.uniform(0.0, 2 * np.pi, n)
    pol = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
    amps = amp[:, None] * pol
    amps /= np.sqrt(0.5 * np.sum(amps**2, axis=0, keepdims=True))  # unit variance each
    phase = rng.uniform(0.0, 2 * np.pi, n)
    return k[:, None] * d, amps, phase


def _mesoscale(
    rng: np.random.Generator, t: np.ndarray, periods_min: tuple[float, float]
) -> np.ndarray:
    """A unit-variance, red-spectrum random signal of time [s] (sum of 16 sinusoids)."""
    periods = np.geomspace(periods_min[0], periods_min[1], 16) * 60.0
    weights = np.sqrt(periods / periods.max())
    phases = rng.uniform(0.0, 2 * np.pi, periods.size)
    sig = np.sum(
        weights[:, None] * np.cos(2 * np.pi * t[None, :] / periods[:, None] + phases[:, None]),
        axis=0,
    )
    return sig / np.sqrt(0.5 * np.sum(weights**2))


@njit(cache=True)
def _lin(tab: np.ndarray, x: float, x0: float, dx: float) -> float:
    n = tab.shape[0]
    f = (x - x0) / dx
    if f <= 0.0:
        return tab[0]
    if f >= n - 1:
        return tab[n - 1]
    i = int(f)
    w = f - i
    return tab[i] * (1.0 - w) + tab[i + 1] * w


@njit(cache=True)
def _bilin(tab: np.ndarray, z: float, t: float, grid: np.ndarray) -> float:
    nz, nt = tab.shape
    fz = (z - grid[0]) / grid[1]
    ft = (t - grid[2]) / grid[3]
    if fz < 0.0:
        fz = 0.0
    if fz > nz - 1.000001:
        fz = nz - 1.000001
    if ft < 0.0:
        ft = 0.0
    if ft > nt - 1.000001:
        ft = nt - 1.000001
    i = int(fz)
    j = int(ft)
    wz = fz - i
    wt = ft - j
    return (tab[i, j] * (1 - wt) + tab[i, j + 1] * wt) * (1 - wz) + (
        tab[i + 1, j] * (1 - wt) + tab[i + 1, j + 1] * wt
    ) * wz


# No fastmath here (nor anywhere in the twin): numba links a copy of this function into every
# compiled caller (_fly, _wind_points) and the JIT resolves the symbol to whichever copy is
# loaded first, the standalone one on a cold compile, the caller's own from a warm cache.
# Under fastmath each copy is re-optimised in its caller's context (contraction, reassociation)
# and the copies differ in the last bits, so a seed's files depended on the cache state.
@njit(cache=True)
def wind_point(east: float, north: float, z: float, t: float, atm: tuple, out: np.ndarray) -> None:
    """Wind (north, east, down) [m s-1] at one point into ``out``.

    ``atm`` is :attr:`Atmosphere.packed`: (grid, mean, cum, sig, lz, zeta, kvec, amp, phase)
    with ``grid`` = (z0, dz, t0, dt, block_t0, block_s, z_max).
    """
    grid, mean, cum, sig, lz, zeta, kvec, amp, phase = atm
    zc = min(max(z, 1.0), grid[6])
    me = _bilin(mean[0], zc, t, grid)
    mn = _bilin(mean[1], zc, t, grid)
    spd = math.sqrt(me * me + mn * mn)
    if spd > 1e-6:
        de, dn = me / spd, mn / spd
    else:
        de, dn = 0.0, 1.0
    length = _lin(lz, zc, grid[0], grid[1])
    zz = _lin(zeta, zc, grid[0], grid[1])
    ce = _bilin(cum[0], zc, t, grid)
    cn = _bilin(cum[1], zc, t, grid)
    nb = kvec.shape[0]
    nm = kvec.shape[1]
    fb = (t - grid[4]) / grid[5]
    b0 = int(math.floor(fb))
    if b0 < 0:
        b0 = 0
    if b0 > nb - 2:
        b0 = nb - 2
    # each set of modes lives alone for the first two thirds of its block and cross-fades
    # into the next set over the last third
    s = min(max(3.0 * (fb - b0) - 2.0, 0.0), 1.0)
    ue = 0.0
    un = 0.0
    uz = 0.0
    for j in range(2):
        b = b0 + j
        w = math.cos(0.5 * math.pi * s) if j == 0 else math.sin(0.5 * math.pi * s)
        if w < 1e-12:
            continue
        tc = grid[4] + b * grid[5]
        xe = (east - (ce - _bilin(cum[0], zc, tc, grid))) / length
        xn = (north - (cn - _bilin(cum[1], zc, tc, grid))) / length
        for m in range(nm):
            c = w * math.cos(
                kvec[b, m, 0] * xe + kvec[b, m, 1] * xn + kvec[b, m, 2] * zz + phase[b, m]
            )
            ue += amp[b, m, 0] * c
            un += amp[b, m, 1] * c
            uz += amp[b, m, 2] * c
    along = (ue * de + un * dn) * _bilin(sig[0], zc, t, grid)
    cross = (-ue * dn + un * de) * _bilin(sig[1], zc, t, grid)
    up = uz * _bilin(sig[2], zc, t, grid)
    out[0] = mn + along * dn + cross * de
    out[1] = me + along * de - cross * dn
    out[2] = -up


@njit(parallel=True, cache=True)
def _wind_points(
    east: np.ndarray, north: np.ndarray, z: np.ndarray, t: np.ndarray, atm: tuple
) -> np.ndarray:
    n = east.shape[0]
    out = np.empty((n, 3))
    for i in prange(n):
        buf = np.empty(3)
        wind_point(east[i], north[i], z[i], t[i], atm, buf)
        out[i, 0] = buf[0]
        out[i, 1] = buf[1]
        out[i, 2] = buf[2]
    return out


class Atmosphere:
    """The wind field of one day between ``begin`` and ``end`` (seconds after local midnight).

    Parameters
    ----------
    spec : AtmosphereSpec
        The schedule and settings.
    begin, end : float
        Time span to cover [s after local midnight].
    seed : int
        Seeds the mesoscale signals and the Fourier modes (deterministic).
    z_max : float
        Highest height the field covers [m]; above it the field of ``z_max`` is returned.

    Examples
    --------
    >>> from windval.simulate.twin.spec import CALM_AIR
    >>> atm = Atmosphere(CALM_AIR, 7 * 3600, 8 * 3600, seed=1)
    >>> wn, we, wd = atm.wind(0.0, 0.0, 10.0, 7.5 * 3600)
    >>> bool(abs(wn) < 3 and abs(we) < 3)
    True
    """

    def __init__(
        self, spec: AtmosphereSpec, begin: float, end: float, seed: int, z_max: float = 500.0
    ) -> None:
        if end <= begin:
            raise ValueError("the atmosphere needs end > begin")
        self.spec = spec
        self.begin = float(begin)
        self.end = float(end)
        rng = np.random.default_rng([int(seed), 7031])
        t0 = self.begin - 60.0
        nt = int(math.ceil((self.end + 60.0 - t0) / _GRID_DT)) + 1
        self.t_grid = t0 + _GRID_DT * np.arange(nt)
        self.z_grid = np.arange(0.0, z_max + _GRID_DZ / 2, _GRID_DZ)
        self._schedule(rng)
        zc = np.maximum(self.z_grid, 1.0)
        self.length_scale = mil_length_scale(zc)
        dzeta = np.diff(self.z_grid) / (0.5 * (self.length_scale[1:] + self.length_scale[:-1]))
        self.zeta = np.concatenate([[0.0], np.cumsum(dzeta)])
        speed, direction, ustar, inv_l = self._profiles()
        mn, me = wind_components(speed, direction)
        self.mean = np.stack([me, mn])  # (2, nz, nt): eastward, northward
        cum = np.zeros_like(self.mean)
        cum[..., 1:] = np.cumsum(0.5 * (self.mean[..., 1:] + self.mean[..., :-1]) * _GRID_DT, -1)
        self.cum = cum
        zeta_l = zc[:, None] * inv_l[None, :]
        phi = np.where(zeta_l < 0, np.cbrt(np.maximum(1.0 - 3.0 * zeta_l, 1.0)), 1.0)
        factor = spec.turbulence.intensity_factor
        sigma_w = factor * 1.25 * ustar[None, :] * phi
        sigma_h = sigma_w * mil_sigma_ratio(zc)[:, None]
        self.sigma = np.stack([sigma_h, sigma_h, sigma_w])
        self.ustar = ustar
        self.inv_obukhov = inv_l
        turb = spec.turbulence
        nb = int(math.ceil((self.t_grid[-1] - t0) / turb.block_s)) + 2
        modes = [_von_karman_modes(rng, turb.modes, turb.wavenumber_range) for _ in range(nb)]
        self.kvec = np.ascontiguousarray(np.stack([m[0] for m in modes]))
        self.amp = np.ascontiguousarray(np.stack([m[1] for m in modes]))
        self.phase = np.ascontiguousarray(np.stack([m[2] for m in modes]))
        self.grid = np.array(
            [0.0, _GRID_DZ, t0, _GRID_DT, t0, turb.block_s, float(self.z_grid[-1])]
        )

    # ------------------------------------------------------------------ construction

    def _schedule(self, rng: np.random.Generator) -> None:
        sched = self.spec.schedule
        times = np.array([e.seconds for e in sched])
        t = self.t_grid

        def interp(values: list[float]) -> np.ndarray:
            return np.interp(t, times, np.asarray(values, float))

        self.speed_10m = interp([e.speed_10m for e in sched])
        # directions: interpolate unwrapped degrees
        self.direction_10m = interp(
            np.degrees(np.unwrap(np.radians([e.direction_10m for e in sched])))
        )
        self.inv_l_sched = interp([1.0 / e.obukhov_length for e in sched])
        self.variability = interp([e.variability for e in sched])
        self.meso_speed = _mesoscale(rng, t, self.spec.mesoscale_periods_min)
        self.meso_dir = _mesoscale(rng, t, self.spec.mesoscale_periods_min)

    def _profiles(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        spec = self.spec
        z0 = spec.roughness_length
        z = np.maximum(self.z_grid, max(2.0, 2 * z0))[:, None]
        factor = np.maximum(
            1.0 + spec.mesoscale_speed_fraction * self.variability * self.meso_speed, 0.05
        )
        u10 = self.speed_10m * factor
        inv_l = self.inv_l_sched
        norm = np.log(10.0 / z0) - psi_m(10.0 * inv_l) + psi_m(z0 * inv_l)
        ustar = KARMAN * u10 / norm
        shape = np.log(z / z0) - psi_m(z * inv_l[None, :]) + psi_m(z0 * inv_l[None, :])
        speed = np.maximum(ustar[None, :] / KARMAN * shape, 0.0)
        turn = spec.veer_deg_per_100m * (np.minimum(z, spec.veer_top_m) - 10.0) / 100.0
        direction = (
            self.direction_10m[None, :]
            + spec.mesoscale_direction_deg * self.variability[None, :] * self.meso_dir[None, :]
            + turn
        )
        return speed, np.mod(direction, 360.0), ustar, inv_l

    # ------------------------------------------------------------------ evaluation

    @property
    def packed(self) -> tuple[np.ndarray, ...]:
        """The arrays of the compiled field, in the order :func:`wind_point` takes them."""
        return (
            self.grid,
            self.mean,
            self.cum,
            self.sigma,
            self.length_scale,
            self.zeta,
            self.kvec,
            self.amp,
            self.phase,
        )

    def _table(self, tab: np.ndarray, z: np.ndarray, t: np.ndarray) -> np.ndarray:
        zi = np.clip(np.asarray(z, float), 0.0, self.z_grid[-1])
        ti = np.clip(np.asarray(t, float), self.t_grid[0], self.t_grid[-1])
        fz = zi / _GRID_DZ
        ft = (ti - self.t_grid[0]) / _GRID_DT
        i = np.minimum(fz.astype(int), self.z_grid.size - 2)
        j = np.minimum(ft.astype(int), self.t_grid.size - 2)
        wz, wt = fz - i, ft - j
        return (tab[i, j] * (1 - wt) + tab[i, j + 1] * wt) * (1 - wz) + (
            tab[i + 1, j] * (1 - wt) + tab[i + 1, j + 1] * wt
        ) * wz

    def mean_wind(self, z: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean (undisturbed by turbulence) wind [m s-1]: northward, eastward.

        Includes the mesoscale variation: this is what an ideal, point-like, time-averaging
        profiler would see.
        """
        z, t = np.broadcast_arrays(np.asarray(z, float), np.asarray(t, float))
        return self._table(self.mean[1], z, t), self._table(self.mean[0], z, t)

    def sigmas(self, z: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Turbulence standard deviations along, across the mean wind and vertical [m s-1]."""
        z, t = np.broadcast_arrays(np.asarray(z, float), np.asarray(t, float))
        return tuple(self._table(self.sigma[k], z, t) for k in range(3))  # type: ignore[return-value]

    def wind(
        self, east: np.ndarray, north: np.ndarray, z: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wind at points: northward, eastward, downward [m s-1] (air moving towards).

        Parameters
        ----------
        east, north : array_like
            Position relative to the campaign origin [m].
        z : array_like
            Height above ground [m].
        t : array_like
            Seconds after local midnight.
        """
        arrays = np.broadcast_arrays(*(np.asarray(a, float) for a in (east, north, z, t)))
        shape = arrays[0].shape
        flat = [np.ascontiguousarray(a.ravel()) for a in arrays]
        out = _wind_points(*flat, self.packed)
        return tuple(out[:, k].reshape(shape) for k in range(3))  # type: ignore[return-value]
