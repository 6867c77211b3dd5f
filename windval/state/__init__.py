"""The UAS state: one flight's motion on a uniform UTC grid, and its segmentation.

Names are imported on first use, so that the estimator's use of :mod:`windval.state.segments`
does not load the state builder and with it the flight-log readers.
"""

from __future__ import annotations

from windval._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "STATE_OPTIONS": "windval.state.build",
    "build_state": "windval.state.build",
    "native_dataset": "windval.state.build",
    "normalise_stick": "windval.state.build",
    "SegmentSettings": "windval.state.segments",
    "segment_flight": "windval.state.segments",
    "segments_on_time": "windval.state.segments",
    "segments_to_dataset": "windval.state.segments",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
