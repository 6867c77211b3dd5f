"""windval: wind from multirotor drone motion, validated against ground sensors.

The notebook-facing API:

* :func:`open_dataset` - read any supported raw file into a CF dataset.
* :func:`to_netcdf` - write a dataset as CF NetCDF, atomically.
* :func:`sniff_format` - tell which reader a file needs.
* :func:`estimate_wind` - wind from a UAS state dataset (DRBWindPro and baselines).
"""

from windval._version import __version__
from windval.errors import ConfigError, DataError, FormatError, ModelError, WindvalError
from windval.io import open_dataset, sniff_format, to_netcdf

__all__ = [
    "estimate_wind",
    "__version__",
    "open_dataset",
    "to_netcdf",
    "sniff_format",
    "WindvalError",
    "FormatError",
    "ConfigError",
    "DataError",
    "ModelError",
]


def __getattr__(name: str) -> object:
    # The estimator pulls in scipy and the aircraft models: import it on first use only.
    if name == "estimate_wind":
        from windval.uas.wind import estimate_wind

        return estimate_wind
    raise AttributeError(f"module 'windval' has no attribute {name!r}")
