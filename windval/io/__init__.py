"""Readers and writers of file formats; nothing here knows estimation or validation.

Importing this package registers every reader with :mod:`windval.io.registry`.
"""

# Each import registers its reader(s).
from windval.io import (  # noqa: F401
    asc_sodar,
    dataflash_streams,
    gill_windsonic,
    netcdf,
    remtech_sodar,
    tlog,
    uas_csv,
    ulog,
)
from windval.io.netcdf import to_netcdf
from windval.io.registry import READERS, open_dataset, sniff_format

__all__ = ["open_dataset", "sniff_format", "to_netcdf", "READERS"]
