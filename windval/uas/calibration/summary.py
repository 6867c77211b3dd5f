"""The JSON summary of a multi-flight calibration's report."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["calibration_summary"]


def _clean(value: object) -> object:
    """JSON-ready: floats rounded to 4 significant digits, NaN and inf as None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, float | np.floating):
        v = float(value)
        return float(f"{v:.4g}") if np.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def calibration_summary(report: Mapping[str, object]) -> dict[str, object]:
    """The JSON summary of :func:`calibrate_flights`' report: the fit, what is calibrated
    and assumed, the bins, and per method and segment kind the ``n``, ``speed_rmse``,
    ``speed_mbe``, ``r``, ``direction_rmse`` of the leave-one-flight-out validation and of
    the check flights (NaN written as null)."""
    fit = report["tilt"]
    return _clean(
        {
            "tilt": {
                "curve": fit.curve, "a": fit.a, "a_se": fit.a_se, "b": fit.b, "b_se": fit.b_se,
                "n": fit.n, "average_s": fit.average_s, "rmse": fit.rmse, "r": fit.r,
            },
            "calibrated": list(report.get("calibrated", [])),
            "assumed": list(report.get("assumed", [])),
            "steady_state_agreement": report.get("steady_state_agreement", {}),
            "flights": report.get("flights", {}),
            "bins": report.get("bins", []),
            "leave_one_flight_out": report.get("leave_one_flight_out", {}),
            "check": report.get("check", {}),
            "notes": list(report.get("notes", [])),
        }
    )  # fmt: skip
