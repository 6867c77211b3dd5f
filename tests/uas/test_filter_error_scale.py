"""Issue 17: DRBWindPro's random error measured on the calibration flights.

``calibrate_flights`` writes ``tilt_calibration.filter_error_scale``: the half-width about
zero holding 68.27 % of DRBWindPro's 10-s errors against the reference, in units of its
filter's own random error. The oracle recomputes it with pandas (10-s windows from each
flight's start, the reference's scalar mean over the estimate's airborne samples) and the
one-sigma share of scipy's normal distribution; and the scale multiplies the filter's random
error sample by sample.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from scipy.stats import norm

import windval
from windval import contract
from windval.config.aircraft import load_aircraft
from windval.errors import DataError
from windval.simulate import write_dataflash_log
from windval.simulate.linear import FlightPlan, simulate_flight
from windval.uas.calibration import Flight, calibrate_flights
from windval.uas.uncertainty import average_uncertainty
from windval.uas.wind import estimate_wind

WINDOW = 10.0
ONE_SIGMA = norm.cdf(1.0) - norm.cdf(-1.0)  # the share +-1 SE claims


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    solo = load_aircraft("3dr-solo-2018")
    out = tmp_path_factory.mktemp("scale")
    rng = np.random.default_rng(7)
    made = []
    for k in range(6):
        speed, frm = 2.0 + 0.6 * k, rng.uniform(0, 360)
        wn, we = -speed * np.cos(np.radians(frm)), -speed * np.sin(np.radians(frm))

        def wind(h, wn=wn, we=we):
            return np.full_like(h, wn), np.full_like(h, we)

        sim = simulate_flight(
            solo, FlightPlan(hover_time=240.0), wind=wind, seed=20 + k, heading_deg=60.0 * k
        )
        state = windval.open_dataset(write_dataflash_log(sim, out / f"f{k}.bin"))
        t = state["time"].values[0] + (sim.time * 1e9).astype("timedelta64[ns]")
        ref = xr.Dataset(
            {
                "wind_speed": ("time", np.hypot(sim.wind_north, sim.wind_east)),
                "wind_from_direction": (
                    "time", np.degrees(np.arctan2(-sim.wind_east, -sim.wind_north)) % 360,
                ),
            },
            coords={"time": t},
        )  # fmt: skip
        made.append(Flight(f"f{k}", state, ref))
    return solo, made


def _oracle_scale(aircraft, flights):
    tc = aircraft.tilt_calibration
    bare = aircraft.model_copy(
        update={
            "tilt_calibration": tc.model_copy(
                update={"residual_sigma": None, "filter_error_scale": None}
            )
        }
    )
    z_err, z_sig = [], []
    for f in flights:
        est = estimate_wind(f.state, bare, "drbwindpro")
        avg = average_uncertainty(est, WINDOW, exclude=("not_airborne",))
        airborne = ~contract.qc_mask(est, "eastward_wind", ["not_airborne"]).values.astype(bool)
        ref = f.reference["wind_speed"].to_series()
        ref = ref.reindex(ref.index.union(est["time"].values)).interpolate("time")
        ref = ref.reindex(est["time"].values)
        ok = airborne & np.isfinite(est["wind_speed"].values) & np.isfinite(ref.to_numpy())
        means = ref[ok].resample(f"{WINDOW:g}s", origin=est["time"].values[0]).agg(["mean", "size"])
        n = min(len(means), avg.sizes["time"])
        full = means["size"].to_numpy()[:n] >= 0.5 * avg["n_samples"].values[:n]
        e = avg["wind_speed"].values[:n] - np.where(full, means["mean"].to_numpy()[:n], np.nan)
        z_err.append(e)
        z_sig.append(avg["wind_speed_random_error"].values[:n])
    e, s = np.concatenate(z_err), np.concatenate(z_sig)
    ok = np.isfinite(e) & np.isfinite(s)
    return float(np.quantile(np.abs(e[ok] / s[ok]), ONE_SIGMA))


@pytest.fixture(scope="module")
def calibrated(flights):
    solo, fl = flights
    return calibrate_flights(fl, solo, average_s=WINDOW)


def test_the_scale_makes_one_se_hold_68_percent_of_the_standardised_window_errors(
    flights, calibrated
):
    _, fl = flights
    new, report = calibrated
    scale = new.tilt_calibration.filter_error_scale
    assert scale is not None and report["filter_error_scale"] == scale
    assert scale == pytest.approx(_oracle_scale(new, fl), rel=1e-6)
    assert any("DRBWindPro's random error scaled" in c for c in new.tilt_calibration.calibrated)
    tuning = [a for a in new.tilt_calibration.assumed if a.startswith("the observer tuning")]
    assert tuning and "measured: filter_error_scale" in tuning[0]
    assert report["assumed"] == new.tilt_calibration.assumed


def test_the_scale_multiplies_the_filters_random_error(flights, calibrated):
    _, fl = flights
    new, _ = calibrated
    tc = new.tilt_calibration
    plain = new.model_copy(
        update={"tilt_calibration": tc.model_copy(
            update={"residual_sigma": None, "filter_error_scale": None})}
    )  # fmt: skip
    scaled = new.model_copy(
        update={"tilt_calibration": tc.model_copy(
            update={"residual_sigma": None, "filter_error_scale": 0.5})}
    )  # fmt: skip
    a = estimate_wind(fl[0].state, plain, "drbwindpro")
    b = estimate_wind(fl[0].state, scaled, "drbwindpro")
    for v in ("eastward_wind_standard_error", "northward_wind_standard_error"):
        np.testing.assert_allclose(b[v].values, 0.5 * a[v].values, rtol=1e-9)
    np.testing.assert_array_equal(a["eastward_wind"].values, b["eastward_wind"].values)


def test_no_scale_without_a_filter_to_run(flights):
    """Flights without heading or velocity (a hover log such as the Crowe exports): the
    filter cannot run, and nothing is written."""
    solo, fl = flights
    bare = [
        Flight(f.name, f.state[["platform_roll", "platform_pitch"]], f.reference[["wind_speed"]])
        for f in fl
    ]
    new, report = calibrate_flights(bare, solo, average_s=WINDOW)
    assert new.tilt_calibration.filter_error_scale is None
    assert report.get("filter_error_scale") is None


def test_the_estimates_state_is_read_when_needed_and_a_failed_read_is_noted(flights):
    """``estimate_state`` may be a reader (one flight's state in memory at a time); a
    flight whose second read fails is left out of the scale with a note, the others kept."""
    solo, fl = flights
    calls = []

    def reader(f):
        def read():
            calls.append(f.name)
            if f.name == "f0":
                raise DataError("the log went away")
            return f.state

        return read

    lazy = [Flight(f.name, f.state, f.reference, estimate_state=reader(f)) for f in fl]
    new, report = calibrate_flights(lazy, solo, average_s=WINDOW)
    assert calls == [f.name for f in fl]
    assert any(
        n.startswith("f0: not in the estimates' random errors (the log went away")
        for n in report["notes"]
    )
    # the scale of the other five flights, as the oracle computes it on them
    assert new.tilt_calibration.filter_error_scale == pytest.approx(
        _oracle_scale(new, fl[1:]), rel=1e-6
    )


def test_the_tilt_methods_random_error_is_the_scatter_of_its_airborne_window_errors(
    flights, calibrated
):
    """The tilt method's ``residual_sigma``: the half-width holding 68.27 % of the |errors|
    of its 10-s window means against the reference's, over every airborne window of the
    calibration flights (by hand: the curve on the logged attitude, pandas windows from each
    flight's start, at least half a window of samples); and its growth with the wind makes
    ±1 SE, a window's root-mean-square sample SE, hold 68.27 % of them too."""
    from windval.state.segments import airborne_mask

    _, fl = flights
    new, report = calibrated
    tc = new.tilt_calibration
    errs = []
    for f in fl:
        st = f.state
        tilt = np.arccos(
            np.cos(np.radians(st["platform_roll"].values))
            * np.cos(np.radians(st["platform_pitch"].values))
        )
        x = np.sqrt(np.tan(tilt)) if tc.curve == "sqrt_tan" else tilt
        speed = np.maximum(tc.a.value * x + tc.b.value, 0.0)
        ref = f.reference["wind_speed"].to_series()
        ref = ref.reindex(ref.index.union(st["time"].values)).interpolate("time")
        ref = ref.reindex(st["time"].values).to_numpy()
        ok = airborne_mask(st, unknown_height=True) & np.isfinite(speed) & np.isfinite(ref)
        t = st["time"].values
        frame = pd.DataFrame({"e": speed, "r": ref, "ok": ok}, index=t)
        n_full = frame["ok"].resample(f"{WINDOW:g}s", origin=t[0]).size()
        kept = frame[frame["ok"]].resample(f"{WINDOW:g}s", origin=t[0])
        m = kept.mean()
        m = m[kept.size().reindex(m.index) >= 0.5 * n_full.reindex(m.index)]
        frame["e2"] = frame["e"] ** 2
        m2 = frame[frame["ok"]].resample(f"{WINDOW:g}s", origin=t[0])["e2"].mean()
        d = pd.DataFrame({"err": m["e"] - m["r"], "u": m["e"], "u2": m2.reindex(m.index)})
        errs.append(d.dropna().to_numpy())
    e, u, u2 = np.concatenate(errs).T
    assert report["tilt_window_scatter"]["n"] == e.size
    assert tc.residual_sigma.value == pytest.approx(np.quantile(np.abs(e), ONE_SIGMA), rel=1e-6)
    # the growth's shape by hand: the windows split at their median speed, each half's
    # 1.4826 x median |error| at the half's median speed through sigma² = floor² + (rel U)²
    order = np.argsort(u, kind="stable")
    halves = order[: u.size // 2], order[u.size // 2 :]
    (u1, s1), (u2_, s2) = ((np.median(u[h]), 1.4826 * np.median(np.abs(e[h]))) for h in halves)
    assert s2 > s1
    rel2 = (s2**2 - s1**2) / (u2_**2 - u1**2)
    floor2 = max(s1**2 - rel2 * u1**2, 0.25 * s1**2)
    assert tc.residual_floor.value / tc.residual_relative == pytest.approx(
        np.sqrt(floor2 / rel2), rel=1e-6
    )
    # and its size: +-1 SE, a window's root-mean-square sample SE, holds 68.27 % of them
    se = np.hypot(tc.residual_floor.value, tc.residual_relative * np.sqrt(u2))
    assert np.mean(np.abs(e) <= se * (1 + 1e-9)) == pytest.approx(ONE_SIGMA, abs=1.0 / e.size)
    assert any("the tilt method's random error" in c for c in tc.calibrated)


def test_a_tilt_estimates_block_means_carry_its_standard_error(flights, calibrated):
    """The tilt method's random error is on its wind components, correlated over the
    calibration's window, so ``block_average`` carries it. By hand, from the documented rule
    ``sqrt(min(mean(se²), sum(se² tau/dt) / n²))`` with tau = ``average_s`` = 10 s and the same
    se on both components (so the speed's SE is it too): a 10-s block's SE is the root mean
    square of its samples' SEs, a 20-s block's that over sqrt 2; the systematic error of each
    component is ``|u_c| / U`` of the speed's (an error along the wind)."""
    from windval.validation.averages import block_average

    _, fl = flights
    new, _ = calibrated
    est = estimate_wind(fl[0].state, new, "tilt")
    assert est.attrs.get("windval_method", "tilt") == "tilt"
    se = est["wind_speed_standard_error"].to_series()
    sys_ = est["wind_speed_systematic_error"].to_series()
    share = (est["eastward_wind"] / est["wind_speed"]).to_series().abs()
    np.testing.assert_allclose(
        est["eastward_wind_systematic_error"].values, (sys_ * share).values, rtol=1e-9
    )
    t0 = est["time"].values[0]
    for length, factor in ((10, 1.0), (20, np.sqrt(0.5))):
        b = block_average(est, f"{length}s", exclude_flagged=False, min_coverage=0.99)
        by_hand = (se**2).resample(f"{length}s", origin="epoch").mean() ** 0.5 * factor
        full = b["wind_speed_standard_error"].where(b["sample_coverage"] >= 0.999)
        full = full.to_series().dropna()
        full = full[full.index > t0]  # the first block may start before the log
        assert len(full) > 5
        np.testing.assert_allclose(full.values, by_hand.reindex(full.index).values, rtol=1e-6)
