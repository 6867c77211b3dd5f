"""Validation: block averages on common grids, fusion, the paper's metrics, QC, interference.

Pure functions of datasets (numpy- or dask-backed); nothing here reads or writes files.

* :mod:`~windval.validation.averages`: UTC-aligned block averages (vector and scalar means,
  circular statistics, coverage) and UAS profiles in height bins.
* :mod:`~windval.validation.fuse`: every instrument and flight on one time and height grid.
* :mod:`~windval.validation.metrics`: block differences, MBE, RMSE, the absolute value average.
* :mod:`~windval.validation.compare`: two datasets compared at one height (``windval compare``).
* :mod:`~windval.validation.qc`: bit-flag tests (SNR, fill, range, Gill status).
* :mod:`~windval.validation.interference`: the drone inside a SoDAR beam; SNR and noise jumps.
* :mod:`~windval.validation.windows`: SoDAR windows before and after flights, stationarity.
* :mod:`~windval.validation.reference`: a reference anemometer's wind found in a dataset and put
  in CF form (``windval.open_reference`` opens the file).
* :mod:`~windval.validation.figures`: matplotlib figures (no pyplot state).
"""

from windval.validation.averages import block_average, profile_average
from windval.validation.compare import compare
from windval.validation.fuse import fuse
from windval.validation.metrics import Comparison, absolute_value_average, compare_blocks

__all__ = [
    "block_average",
    "profile_average",
    "fuse",
    "compare",
    "compare_blocks",
    "Comparison",
    "absolute_value_average",
]
