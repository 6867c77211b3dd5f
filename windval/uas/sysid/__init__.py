"""System identification of the user's own aircraft (Klein & Morelli 2006; the paper's method).

Pure functions of UAS state datasets (:func:`windval.open_dataset` of any flight log):

* :func:`identify` - one call per flight set: excitation segments, stepwise regression
  per sub-model, output error per flight, flights combined with their spread, validation
  RMSE, an aircraft descriptor (``save_aircraft`` writes it, ``estimate_wind`` uses it).
* :func:`stepwise_regression`, :func:`output_error` - the two estimators on their own.
* :func:`ascent_rate_dependence`, :func:`merge_descriptors` - several rates.
* :func:`write_report` - tables and figures of a result.

Public names are imported on first use (PEP 562).
"""

from __future__ import annotations

from windval._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "identify": "windval.uas.sysid.identification",
    "SysidSettings": "windval.uas.sysid.identification",
    "SysidResult": "windval.uas.sysid.identification",
    "AxisResult": "windval.uas.sysid.identification",
    "ParameterEstimate": "windval.uas.sysid.identification",
    "TiltCheck": "windval.uas.sysid.identification",
    "stepwise_regression": "windval.uas.sysid.stepwise",
    "StepwiseResult": "windval.uas.sysid.stepwise",
    "output_error": "windval.uas.sysid.estimation",
    "simulate": "windval.uas.sysid.estimation",
    "LinearSubmodel": "windval.uas.sysid.estimation",
    "Segment": "windval.uas.sysid.estimation",
    "OutputErrorResult": "windval.uas.sysid.estimation",
    "AXES": "windval.uas.sysid.submodels",
    "flight_signals": "windval.uas.sysid.data",
    "axis_segments": "windval.uas.sysid.data",
    "Manoeuvre": "windval.uas.sysid.data",
    "read_manoeuvres": "windval.uas.sysid.data",
    "ascent_rate_dependence": "windval.uas.sysid.ascent",
    "merge_descriptors": "windval.uas.sysid.ascent",
    "write_report": "windval.uas.sysid.report",
    "report_markdown": "windval.uas.sysid.report",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
