"""The windval data contract: variable names, CF attributes, QC flags, checks.

Every reader returns, and every later layer consumes, an :class:`xarray.Dataset`
that follows the contract documented in ``docs/architecture.md``:

* ``time``: ``datetime64[ns]`` in UTC, strictly increasing, at microsecond
  resolution (so that it survives the NetCDF round trip exactly).
* ``height`` (profilers and UAS): metres above the site's ground, positive up.
* Physical variables carry CF ``standard_name``, UDUNITS ``units`` and
  ``long_name``; the primary variable of a quantity is *named* by its standard
  name (``eastward_wind``, ``wind_speed`` ...), so :func:`by_standard_name`
  always finds it.
* Quality: ``qc_<var>`` bit-packed integer variables with ``flag_masks`` (same
  integer type), ``flag_meanings`` (space separated tokens) and
  ``flag_descriptions``, with ACT's ``flag_assessments`` (``Bad``/``Suspect``) and the
  thresholds used, each test declared once in ``contract/qc_tests.yaml``; the data variable
  names its QC variable in ``ancillary_variables``. Raw values are kept; flags say what is
  wrong.
* Uncertainty as ``<var>_standard_error``.
"""

from windval.contract.attrs import append_history, global_attrs
from windval.contract.catalogue import (
    CONVENTIONS,
    REFERENCES,
    VARIABLES,
    catalogue_entry,
    cf_attrs,
    in_catalogue,
)
from windval.contract.checks import by_standard_name, in_units, validate
from windval.contract.coords import height_coord, time_coord, to_utc_datetime64
from windval.contract.dsg import station_layout, trajectory_layout
from windval.contract.qc import QC_TESTS, add_qc, qc_mask, qc_tests
from windval.contract.wind import wind_components, wind_speed_direction

__all__ = [
    "VARIABLES",
    "CONVENTIONS",
    "REFERENCES",
    "cf_attrs",
    "catalogue_entry",
    "in_catalogue",
    "station_layout",
    "trajectory_layout",
    "time_coord",
    "height_coord",
    "add_qc",
    "qc_mask",
    "qc_tests",
    "QC_TESTS",
    "by_standard_name",
    "in_units",
    "global_attrs",
    "append_history",
    "validate",
    "to_utc_datetime64",
    "wind_speed_direction",
    "wind_components",
]
