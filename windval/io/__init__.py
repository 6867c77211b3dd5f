"""Readers and writers of file formats; nothing here knows estimation or validation.

Importing this package registers every reader with :mod:`windval.io.registry`.
"""

from windval.io import netcdf  # noqa: F401  (registers the NetCDF reader)
from windval.io.netcdf import to_netcdf
from windval.io.registry import READERS, open_dataset, sniff_format

# Instrument readers register themselves on import; each is optional until written.
for _module in (
    "gill_windsonic",
    "asc_sodar",
    "remtech_sodar",
    "dataflash_streams",
    "tlog",
    "ulog",
    "uas_csv",
):
    try:
        __import__(f"windval.io.{_module}")
    except ModuleNotFoundError as _exc:  # pragma: no cover - during development only
        if _exc.name != f"windval.io.{_module}":
            raise

__all__ = ["open_dataset", "sniff_format", "to_netcdf", "READERS"]
