"""UAS models and estimators.

The public names below are re-exported lazily (PEP 562): importing
``windval.uas`` imports nothing heavy; a submodule is imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    # aircraft descriptors
    "Aircraft": "aircraft",
    "load_aircraft": "aircraft",
    "save_aircraft": "aircraft",
    "available_aircraft": "aircraft",
    # models
    "LinearModel": "models",
    "AugmentedModel": "models",
    "linear_model": "models",
    "model_from_parameters": "models",
    "augmented_model": "models",
    "observability": "models",
    "steady_tilt_gains": "models",
    "static_inversion": "models",
    # observer
    "ContinuousSystem": "observer",
    "DiscreteSystem": "observer",
    "ObserverNoise": "observer",
    "KalmanResult": "observer",
    "estimation_system": "observer",
    "steady_state": "observer",
    "kalman_filter": "observer",
    "reference_filter": "observer",
    "initial_covariance": "observer",
    "wind_t63": "observer",
    "wind_time_constants": "observer",
    "q_w_for_time_constant": "observer",
    # estimator and baselines
    "QC_FLAGS": "estimator",
    "CF_ATTRIBUTES": "estimator",
    "WindEstimate": "estimator",
    "estimate_wind": "estimator",
    "steady_inversion": "estimator",
    "tilt_method": "estimator",
    "ekf_wind": "estimator",
    "wind_speed_direction": "estimator",
    "schedule_models": "estimator",
    "smooth_climb_rate": "estimator",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
