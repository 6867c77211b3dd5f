"""windval: wind from multirotor drone motion, validated against ground sensors.

The notebook-facing API:

* :func:`open_dataset` - read any supported raw file into a CF dataset.
* :func:`to_netcdf` - write a dataset as CF NetCDF, atomically.
* :func:`sniff_format` - tell which reader a file needs.
"""

from windval._version import __version__
from windval.errors import ConfigError, DataError, FormatError, ModelError, WindvalError
from windval.io import open_dataset, sniff_format, to_netcdf

__all__ = [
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
