"""DRBWindPro run causally, one grid sample at a time.

:class:`LiveEstimator` does what :func:`windval.uas.drbwindpro.drbwindpro` does with
``smooth=False``, but incrementally: the models, their discretisation, the observer noise,
the wind PSD, the static-inversion start and the initial covariance are the estimator's own
functions; the Kalman recursion is :class:`windval.live.filter.StepFilter` (proven equal to
the batch engine), whose state and covariance are carried from sample to sample.

What differs from the batch estimator, and why (all of it causal necessity):

* a sample is filtered ``lag`` samples after it arrives, ``lag`` being half the centred
  climb-rate smoothing window (1.5 s by default): the smoothed climb rate that schedules
  the model is then the batch one (the same centred NaN-aware average);
* the first samples are held until the static inversion of the first valid second and the
  periodic steady-state covariance of the first measurement pattern can be computed (the
  batch estimator looks ahead for both);
* the throttle trim is the running median of the current model segment so far (the batch
  one is the median of the whole segment); it only affects the internal vertical wind;
* the standard errors and the flags that look at both sides of a sample (the 120-s centred
  window of the wind variability, the translation and heading-change margins) are those of
  the batch estimator evaluated over the samples so far: :meth:`LiveEstimator.result`
  computes them with the estimator's own functions, so the newest samples' values are
  provisional and settle once the later data have arrived.
"""

from __future__ import annotations

import math

import numpy as np

from windval.config.aircraft import Aircraft
from windval.contract import wind_speed_direction
from windval.errors import DataError
from windval.live.filter import StepFilter
from windval.uas.drag import wind_from_states
from windval.uas.drbwindpro import (
    STRUCTURE_LAG,
    YAW_RATE_LIMIT,
    initial_state,
    unknown_input_flags,
    wind_process_noise,
)
from windval.uas.kalman import (
    ObserverNoise,
    estimation_system,
    initial_covariance,
    wind_t63,
)
from windval.uas.models import augmented_model, linear_model, observability
from windval.uas.result import (
    QC_FLAGS,
    WindEstimate,
    resolve_aircraft,
    rotate_to_heading,
    trimmed_attitude,
    trimmed_heading,
)
from windval.uas.schedule import (
    dilate,
    envelope_flags,
    moving_average,
    switch_transients,
    translation_flags,
    velocity_gaps,
)
from windval.uas.uncertainty import (
    adaptive_random_error,
    error_model,
    estimate_error_fields,
    velocity_period,
    wind_errors,
)

__all__ = ["LiveEstimator", "SAMPLE_FIELDS"]

#: The per-sample inputs, in the units of :func:`windval.uas.wind.state_arrays`.
SAMPLE_FIELDS = (
    "roll", "pitch", "yaw", "p", "q", "r", "vn", "ve", "vd",
    "d_roll", "d_pitch", "throttle", "d_yaw",
)  # fmt: skip

#: Samples held before the filter starts (the initial covariance needs a first
#: measurement pattern of at least 32 samples, the batch engine's rule).
_START_SAMPLES = 64

#: Command dead-time parameter of each input column (as in drbwindpro).
_LAGS = ("tau_roll", "tau_pitch", "tau_plunge", "tau_yaw")

#: Samples of the current model segment over which the running throttle trim is taken.
_TRIM_SAMPLES = 600


class _History:
    """Growing per-sample arrays (amortised appends)."""

    def __init__(self, width: int) -> None:
        self.data = np.empty((1024, width))
        self.n = 0

    def append(self, row: np.ndarray) -> None:
        if self.n == self.data.shape[0]:
            self.data = np.concatenate([self.data, np.empty_like(self.data)])
        self.data[self.n] = row
        self.n += 1

    def view(self) -> np.ndarray:
        return self.data[: self.n]


class LiveEstimator:
    """Causal DRBWindPro on a uniform grid, fed one sample at a time.

    Parameters
    ----------
    aircraft : Aircraft or str
        Descriptor or descriptor name.
    dt : float
        Grid interval (s).
    wind_time_constant, q_w : float, optional
        As for :func:`windval.uas.drbwindpro.drbwindpro`.
    uncertainty_window : float
        Window (s) of the wind-variability estimate of the random error.

    Attributes
    ----------
    n_in : int
        Samples pushed.
    n_filtered : int
        Samples filtered.
    """

    def __init__(
        self,
        aircraft: Aircraft | str,
        dt: float,
        *,
        wind_time_constant: float | None = None,
        q_w: float | None = None,
        uncertainty_window: float = 120.0,
    ) -> None:
        self.aircraft = ac = resolve_aircraft(aircraft)
        self.dt = float(dt)
        self.noise = ObserverNoise.from_aircraft(ac)
        self.rates = np.array(sorted(ac.ascent_rates))
        self.q_w = wind_process_noise(ac, self.noise, self.dt, q_w, wind_time_constant, None)
        self.uncertainty_window = float(uncertainty_window)
        self.systems, self.augs, self.t63 = [], [], {}
        for rate in self.rates:
            aug = augmented_model(linear_model(ac, float(rate)), "reduced")
            observability(aug, require=True)
            sysd = estimation_system(aug, self.noise, self.q_w).discretize(self.dt)
            self.systems.append(sysd)
            self.augs.append(aug)
            self.t63[float(rate)] = (wind_t63(sysd, aug, "x"), wind_t63(sysd, aug, "y"))
        self.taus = np.array(
            [[float(a.base.parameters.get(n, 0.0)) for n in _LAGS] for a in self.augs]
        )
        # a negative dead time (identification can find the attitude leading the logged
        # command) delays by a fraction of a sample the other way: the batch engine then
        # reads the next input(s), so a sample is filtered only once they have arrived
        self.lead = int(math.ceil(max(0.0, -float(self.taus.min())) / self.dt - 1e-9))
        obs = ac.observer
        n_smooth = max(1, int(round(obs.climb_rate_smoothing.si() / self.dt))) | 1
        self.half = n_smooth // 2
        self.n_smooth = n_smooth
        self.hysteresis = obs.schedule_hysteresis.si()
        self.mids = 0.5 * (self.rates[1:] + self.rates[:-1])
        self.wind_idx = list(self.augs[0].wind_states)
        zero = np.zeros(1)
        phi_t, theta_t = trimmed_attitude(ac, zero, zero)
        self._trim = (-float(phi_t[0]), -float(theta_t[0]))  # the descriptor's attitude trim
        self._errors: dict[tuple[int, int, int], object] = {}
        # per-sample inputs as pushed, and the filter's products
        self.inp = _History(len(SAMPLE_FIELDS))
        self.z = _History(9)
        self.u = _History(4)
        self.x = _History(12)
        self.var = _History(12)
        self.model = np.zeros(0, dtype=np.int64)
        self.climb_s = np.zeros(0)
        self._models: list[int] = []
        self._climbs: list[float] = []
        self._unknown: list[bool] = []
        self.filter: StepFilter | None = None
        self._level: int | None = None
        self._psi_ref: float | None = None
        self._psi_last: tuple[float, float] | None = None  # (raw, unwrapped)
        self._seg_start = 0
        self.n_in = 0
        self.n_filtered = 0

    # -- input ----------------------------------------------------------------------------

    def push(self, sample: dict[str, float]) -> int:
        """Add the next grid sample; filter what has become causal.

        Parameters
        ----------
        sample : dict
            Values of :data:`SAMPLE_FIELDS` (rad, rad/s, m/s, -1..1); a missing key or NaN
            is a missing value (a sample of a gap is all NaN). The yaw is the logged one:
            the descriptor's heading offset (``attitude_trim["psi"]``,
            :func:`windval.uas.result.trimmed_heading`) is taken off it here, as the batch
            estimator does.

        Returns
        -------
        int
            Number of samples filtered by this call.
        """
        row = np.array([float(sample.get(k, np.nan)) for k in SAMPLE_FIELDS])
        row[2] = trimmed_heading(self.aircraft, row[2])  # the flight's compass error (batch too)
        self.inp.append(row)
        self.n_in += 1
        return self._advance(final=False)

    def flush(self) -> int:
        """Filter the samples still held (end of the stream: the window shrinks at the end,
        as the batch average does). Returns the number filtered."""
        return self._advance(final=True)

    # -- the causal pipeline ----------------------------------------------------------------

    def _smoothed_climb(self, k: int) -> float:
        """The centred average of :func:`~windval.uas.schedule.smooth_climb_rate` at ``k``
        (gaps bridged linearly between the known climb rates so far)."""
        a = self.inp.view()
        lo, hi = max(0, k - self.half), min(a.shape[0], k + self.half + 1)
        base = max(0, lo - 600)
        climb = -a[base:hi, 8]
        valid = np.isfinite(climb)
        if not valid.any():
            known = np.flatnonzero(np.isfinite(a[:base, 8]))
            return float(-a[known[-1], 8]) if known.size else 0.0
        if not valid.all():
            i = np.arange(climb.size)
            climb = np.interp(i, i[valid], climb[valid])
        return float(np.mean(climb[lo - base :]))

    def _schedule(self, c: float) -> int:
        if len(self.rates) == 1:
            return 0
        lo = int(np.searchsorted(self.mids + self.hysteresis, c, side="left"))
        hi = int(np.searchsorted(self.mids - self.hysteresis, c, side="right"))
        if self._level is None:
            self._level = int(np.searchsorted(self.mids, c))
        elif lo > self._level or hi < self._level:
            self._level = int(np.clip(self._level, lo, hi))
        return self._level

    def _measurement(self, k: int, model: int) -> tuple[np.ndarray, bool]:
        a = self.inp.view()[k]
        roll, pitch, yaw, p, q, r, vn, ve, vd = a[:9]
        if np.isfinite(yaw):
            if self._psi_last is None:
                unwrapped = yaw
                self._psi_ref = yaw
            else:
                raw, last = self._psi_last
                unwrapped = last + math.remainder(yaw - raw, 2 * math.pi)
            self._psi_last = (yaw, unwrapped)
            psi_rel = unwrapped - self._psi_ref
        else:
            psi_rel = np.nan
        c, s = math.cos(yaw), math.sin(yaw)  # rotate_to_heading, one sample
        vx, vy = c * vn + s * ve, -s * vn + c * ve
        z = np.array([
            roll - self._trim[0], pitch - self._trim[1], psi_rel, vx, vy,
            vd + self.rates[model], p, q, r,
        ])  # fmt: skip
        return z, not (np.isfinite(a[9]) and np.isfinite(a[10]))

    def _inputs(self, k: int, model: int) -> np.ndarray:
        a = self.inp.view()
        u = np.zeros(4)
        for col in (9, 10):
            # the commands carry the attitude's level error too: trimmed alike (batch too);
            # an unknown command is the measured attitude (the autopilot tracks it; batch too)
            value = a[k, col] if np.isfinite(a[k, col]) else a[k, col - 9]
            u[col - 9] = value - self._trim[col - 9] if np.isfinite(value) else 0.0
        if self._models and self._models[-1] != model:
            self._seg_start = k
        thr = a[max(self._seg_start, k - _TRIM_SAMPLES) : k + 1, 11]
        if np.isfinite(a[k, 11]):
            u[2] = a[k, 11] - float(np.nanmedian(thr))
        if np.isfinite(a[k, 12]):
            u[3] = a[k, 12]
        return u

    def _advance(self, *, final: bool) -> int:
        ready = self.n_in if final else self.n_in - self.half
        done = 0
        while len(self._models) < ready:
            k = len(self._models)
            c = self._smoothed_climb(k)
            model = self._schedule(c)
            z, unknown = self._measurement(k, model)
            u = self._inputs(k, model)
            self._models.append(model)
            self._climbs.append(c)
            self.z.append(z)
            self.u.append(u)
            self._unknown_append(unknown)
        if self.filter is None and not self._start(final):
            return 0
        assert self.filter is not None
        zs, us = self.z.view(), self.u.view()
        limit = len(self._models) if final else len(self._models) - self.lead
        while self.n_filtered < limit:
            k = self.n_filtered
            m = self._models[k]
            # the batch engine delays every input column of the sample's model
            x, p = self.filter.step(zs[k], self._delayed_at(k, m, us), m)
            self.x.append(x)
            self.var.append(np.diag(p).copy())
            self.n_filtered += 1
            done += 1
        return done

    def _delayed_at(self, k: int, model: int, us: np.ndarray) -> np.ndarray:
        """Sample ``k``'s inputs delayed by the model's dead times: the batch engine's
        ``np.interp`` on the uniform grid, from the two neighbouring samples only (held at
        the ends, as ``np.interp`` holds)."""
        taus = self.taus[model]
        if not np.any(taus):
            return us[k]
        out = us[k].copy()
        last = us.shape[0] - 1
        for col, tau in enumerate(taus):
            if tau:
                x = k - tau / self.dt  # position on the grid, in samples
                if x <= 0.0 or x >= last:
                    out[col] = us[0 if x <= 0.0 else last, col]
                    continue
                i = int(math.floor(x))
                f = x - i
                out[col] = us[i, col] + f * (us[i + 1, col] - us[i, col])
        return out

    def _unknown_append(self, unknown: bool) -> None:
        self._unknown.append(unknown)

    def _start(self, final: bool) -> bool:
        n = len(self._models)
        if n == 0 or (n < _START_SAMPLES and not final):
            return False
        z, u = self.z.view(), self.u.view()
        mi = np.asarray(self._models)
        ok = np.all(np.isfinite(z[:, [0, 1, 2, 6, 7, 8]]), axis=1) & np.all(
            np.isfinite(z[:, 3:6]), axis=1
        )
        valid = np.flatnonzero(ok)
        window = max(1, int(round(1.0 / self.dt)))  # initial_state's first valid second
        if not final and (valid.size == 0 or valid[0] + window + self.lead > n):
            return False  # the first valid second (and the inputs it reads) not complete yet
        # its inputs delayed as the batch engine delays them (only those rows are read)
        delayed = u.copy()
        if valid.size:
            for k in range(int(valid[0]), min(int(valid[0]) + window, n)):
                delayed[k] = self._delayed_at(k, int(mi[k]), u)
        try:
            x0 = initial_state(self.augs[mi[0]], z, delayed, self.dt, 1.0)
        except DataError:
            if final:
                raise
            return False
        p0 = initial_covariance(self.systems, z, mi)
        sigma0 = self.aircraft.observer.initial_wind_sigma
        if sigma0 is not None:
            for w in self.wind_idx:
                p0[w, w] = max(p0[w, w], sigma0.si() ** 2)
        self.filter = StepFilter(self.systems, x0, p0)
        return True

    # -- output ---------------------------------------------------------------------------

    def latest(self) -> dict[str, float] | None:
        """The newest filtered wind (m/s, deg) without the error model, or None."""
        if self.n_filtered == 0:
            return None
        k = self.n_filtered - 1
        x = self.x.view()[k : k + 1]
        yaw = self.inp.view()[k : k + 1, 2]
        model = np.asarray(self._models[k : k + 1])
        wn, we, _ = wind_from_states(
            self.aircraft, self.rates, model, x, self.augs[0].state_names, yaw
        )
        speed, direction = wind_speed_direction(wn, we)
        return {
            "northward_wind": float(wn[0]),
            "eastward_wind": float(we[0]),
            "wind_speed": float(speed[0]),
            "wind_from_direction": float(direction[0]),
        }

    def _error_model(self, model: int, period: int, lag: int) -> object:
        key = (model, period, lag)
        if key not in self._errors:
            self._errors[key] = error_model(
                self.systems[model], self.augs[model], self.noise, period, lag=lag
            )
        return self._errors[key]

    def result(self) -> WindEstimate | None:
        """The estimate of every filtered sample, with the standard errors, systematic
        errors and flags of the batch estimator computed over the samples so far.

        Returns
        -------
        WindEstimate or None
            None before the filter has started.
        """
        n = self.n_filtered
        if n == 0:
            return None
        ac, dt = self.aircraft, self.dt
        a = self.inp.view()[:n]
        roll, pitch, psi, r, vn, ve = a[:, 0], a[:, 1], a[:, 2], a[:, 5], a[:, 6], a[:, 7]
        # [:n]: an interruption (Ctrl-C) may land between a step's appends and its count
        xs, var = self.x.view()[:n], self.var.view()[:n]
        idx = np.asarray(self._models[:n])
        climb_s = np.asarray(self._climbs[:n])
        used = np.unique(idx)
        local = np.empty(len(self.rates), dtype=np.int64)
        local[used] = np.arange(used.size)
        mi = local[idx]
        v_zeq = self.rates[idx]
        t63 = {float(self.rates[i]): self.t63[float(self.rates[i])] for i in used}
        wi = self.wind_idx
        wn, we, drag = wind_from_states(ac, self.rates, idx, xs, self.augs[0].state_names, psi)
        speed, direction = wind_speed_direction(wn, we)
        vx, vy = rotate_to_heading(vn, ve, psi)
        have_v = np.isfinite(vx) & np.isfinite(vy)
        period = velocity_period(have_v)
        t63_max = max(max(v) for v in t63.values())
        lag = int(np.ceil(STRUCTURE_LAG * t63_max / dt))
        models = [self._error_model(int(i), period, lag) for i in used]
        last = np.maximum.accumulate(np.where(have_v, np.arange(n), -1))
        phase = np.where(last >= 0, np.arange(n) - last, 0)
        wind_xy = {"x": xs[:, wi[0]], "y": xs[:, wi[1]]}
        rnd = adaptive_random_error(models, mi, wind_xy, phase, dt, window=self.uncertainty_window)
        var_xy = np.stack([rnd["var"]["x"], rnd["var"]["y"]], axis=-1)
        model_var = np.stack([var[:, wi[0]], var[:, wi[1]]], axis=-1)
        gap_now = (np.arange(n) - last) > period
        var_xy[gap_now] = np.maximum(var_xy[gap_now], model_var[gap_now])
        err = wind_errors(
            ac, wn=wn, we=we, psi=psi, var_xy=var_xy,
            tau_xy=(rnd["tau"]["x"] * dt, rnd["tau"]["y"] * dt),
            sigma_psi=self.noise.measurement_sigma["psi"], dt=dt,
            rates=self.rates[used], model_index=mi, theta=xs[:, 1], phi=xs[:, 0], drag=drag,
        )  # fmt: skip
        qc = envelope_flags(ac, climb_s, roll, pitch)
        factor = ac.observer.switch_transient
        trans = switch_transients(idx, self.rates, t63, factor, dt)
        qc[trans] |= QC_FLAGS["model_switch_transient"]
        unknown, input_note = unknown_input_flags(np.asarray(self._unknown[:n]))
        qc[unknown] |= QC_FLAGS["input_unknown"]
        qc[velocity_gaps(have_v, dt)] |= QC_FLAGS["velocity_gap"]
        yaw_rate = np.abs(moving_average(r, max(1, int(round(1.0 / dt))) | 1))
        span = int(np.ceil(factor * t63_max / dt))
        qc[dilate(np.nan_to_num(yaw_rate) > YAW_RATE_LIMIT, span)] |= QC_FLAGS["heading_change"]
        qc[translation_flags(ac, vn, ve, span, dt)] |= QC_FLAGS["translation"]
        bad = ~np.isfinite(psi)
        wn, we = wn.copy(), we.copy()
        wn[bad] = we[bad] = np.nan
        return WindEstimate(
            time=np.arange(n) * dt,
            eastward_wind=we,
            northward_wind=wn,
            wind_speed=speed,
            wind_from_direction=direction,
            ascent_rate_model=v_zeq.astype(float),
            climb_rate=climb_s,
            qc=qc,
            method="drbwindpro",
            **estimate_error_fields(err),
            wind_random_walk_psd_estimate=0.5 * (rnd["q"]["x"] + rnd["q"]["y"]),
            q_w=self.q_w,
            wind_time_constant=t63,
            states=xs.copy(),
            state_names=self.augs[0].state_names,
            info={
                "switches": int(np.count_nonzero(np.diff(idx))),
                "systematic_notes": err["notes"],
                "input_note": input_note,
            },
        )
