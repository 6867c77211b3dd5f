"""windval: wind from multirotor drone motion, validated against ground sensors.

The notebook-facing API (imported on first use, so ``import windval`` is quick):

* :func:`open_dataset` - read any supported file (SoDAR, sonic, flight log, NetCDF) into a
  CF dataset; flight logs become the UAS state on a uniform UTC grid.
* :func:`open_datasets` - several files of one instrument, concatenated along time.
* :func:`open_mfdataset` - the same, lazily (dask): archives of months of files in bounded
  memory.
* :func:`open_state` - a flight log, or a windval UAS state NetCDF, as the UAS state.
* :func:`open_reference` - a reference anemometer's wind (a sonic file, or a flight log's
  time-matched reference columns) as one time series.
* :func:`to_netcdf` - write a dataset as CF NetCDF, atomically.
* :func:`sniff_format` - tell which reader a file needs.
* :func:`estimate_wind` - wind from a UAS state dataset (DRBWindPro and baselines).
* :func:`estimate_winds` - several flights, each estimated on its own, as one dataset.
* :func:`load_aircraft` - an aircraft descriptor (published or your own identified model).
* :func:`fuse` - every instrument and flight on one time and height grid (block averages).
"""

from __future__ import annotations

from windval._lazy import lazy_exports
from windval._version import __version__
from windval.errors import (
    ConfigError,
    DataError,
    FormatError,
    ModelError,
    OutputError,
    WindvalError,
)

#: Public name -> module that defines it (imported when the name is first used).
_LAZY: dict[str, str] = {
    "open_dataset": "windval.api",
    "open_datasets": "windval.api",
    "open_mfdataset": "windval.api",
    "open_state": "windval.api",
    "open_reference": "windval.api",
    "to_netcdf": "windval.io.netcdf",
    "sniff_format": "windval.io.registry",
    "estimate_wind": "windval.uas.wind",
    "estimate_winds": "windval.uas.wind",
    "load_aircraft": "windval.config.aircraft",
    "fuse": "windval.validation.fuse",
}

__all__ = [
    "__version__",
    *_LAZY,
    "WindvalError",
    "FormatError",
    "ConfigError",
    "DataError",
    "ModelError",
    "OutputError",
]

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
