"""Live wind: DRBWindPro on a MAVLink stream, and replay of flight logs onto a link.

``session`` (:class:`LiveSession`, :func:`run_live`), ``estimator`` (the causal estimator,
:class:`LiveEstimator`), ``filter`` (:class:`StepFilter`, the step-wise Kalman filter equal to
the batch engine), ``link`` (what arrives: duplicates, late frames, losses, reboots) and
``replay`` (a ``.tlog`` or DataFlash ``.bin`` onto a pymavlink connection). See
``docs/live.md``.
"""

from windval.live.estimator import LiveEstimator
from windval.live.filter import StepFilter
from windval.live.link import LinkStats, MessageLog
from windval.live.replay import Perturb, replay
from windval.live.session import LiveSession, LiveSummary, run_live, wind_cov_message

__all__ = [
    "LiveEstimator",
    "LiveSession",
    "LiveSummary",
    "LinkStats",
    "MessageLog",
    "Perturb",
    "StepFilter",
    "replay",
    "run_live",
    "wind_cov_message",
]
