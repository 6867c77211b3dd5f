"""Simulation: the closed-loop linear simulator, flight logs from simulated flights, the twin.

Public names are imported on first use (PEP 562): importing the twin does not import the
flight-log writer (io.logs, pandas, xarray) until it is needed.
"""

from __future__ import annotations

from windval._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "KENTLAND": "windval.simulate.flight_log",
    "write_dataflash_log": "windval.simulate.flight_log",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
