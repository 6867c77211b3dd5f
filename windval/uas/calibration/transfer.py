"""How a tilt calibration transfers between data sets, both ways, per averaging window."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import pandas as pd
import xarray as xr

from windval.errors import DataError
from windval.uas.calibration.align import aligned_tilt_and_reference
from windval.uas.calibration.tilt import Curve, evaluate_tilt, fit_tilt_curve

__all__ = ["calibration_transfer"]


def calibration_transfer(
    sets: Mapping[str, tuple[xr.Dataset, xr.Dataset]],
    *,
    windows: Sequence[float] = (10.0, 30.0, 60.0, 300.0),
    curve: Curve = "linear",
) -> pd.DataFrame:
    """How a tilt calibration transfers between data sets, per averaging window.

    Every data set is fitted and checked against every data set (itself included:
    the in-sample error), so that both transfer directions are reported, and bias and
    RMSE are kept apart (a calibration can be unbiased and noisy, or the reverse).

    Parameters
    ----------
    sets : mapping of str to (Dataset, Dataset)
        Name -> (UAS state, reference wind with ``wind_speed`` on its own ``time``).
    windows : sequence of float
        Averaging windows [s].
    curve : {"linear", "sqrt_tan"}

    Returns
    -------
    pandas.DataFrame
        One row per (fit set, check set, window): ``a``, ``a_se`` (autocorrelation-
        corrected), ``a_se_white``, ``b``, ``b_se``, ``n_fit``, ``n_effective``,
        ``deg_per_mps``, and on the check set ``bias`` (estimate - reference), ``rmse``,
        ``r``, ``n_check``, ``mean_reference`` [m/s].
    """
    aligned = {name: aligned_tilt_and_reference(u, r) for name, (u, r) in sets.items()}
    rows = []
    for window in windows:
        fits = {}
        for name, (ts, _, ref, tilt) in aligned.items():
            try:
                fits[name] = fit_tilt_curve(ts, tilt, ref, curve=curve, average_s=window)
            except DataError:
                continue
        for fit_name, fit in fits.items():
            for check_name, (ts, _, ref, tilt) in aligned.items():
                ev = evaluate_tilt(fit, ts, tilt, ref)
                rows.append(
                    {
                        "fit": fit_name,
                        "check": check_name,
                        "window_s": float(window),
                        "a": fit.a,
                        "a_se": fit.a_se,
                        "a_se_white": fit.a_se_white,
                        "b": fit.b,
                        "b_se": fit.b_se,
                        "n_fit": fit.n,
                        "n_effective": fit.n_effective,
                        "deg_per_mps": fit.degrees_per_ms,
                        "bias": ev["bias"],
                        "rmse": ev["rmse"],
                        "r": ev["r"],
                        "n_check": ev["n"],
                        "mean_reference": ev["mean_reference"],
                    }
                )
    return pd.DataFrame(rows)
