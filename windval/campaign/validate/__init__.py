"""The validation stage of a campaign run: the paper's comparisons from the run's products.

Each job here reads NetCDF products of the earlier stages (instruments, estimates, the twin's
truth), composes :mod:`windval.validation` (``compare``, ``profile_average``,
``profile_comparison``, ``absolute_value_average``, the figures) and writes a *part*: a JSON
file with its summary rows, its tables in the paper's layout and the list of its figures
(written beside it). The report (:mod:`~windval.campaign.report`) assembles the parts.

Jobs: a ``series`` comparison (two instruments at heights, e.g. sonic vs SR-SoDAR at 10 m),
a ``hover`` comparison (each hover's five-minute biases against each reference, the absolute
value average), one ``profile`` comparison per flight (10-m bins against the SoDAR's
before/after windows, with the stationarity verdict), the SoDARs' reliability (SNR and noise
during and outside flights), the fused grid (``netcdf/blocks.nc``) and, on the twin, each
flight's estimates against the truth.

One module per kind of job (``series``, ``hover``, ``profile``, ``truth``, ``reliability``,
``fused``), the rows, parts and product readers they share in ``rows``, the list of jobs in
``jobs``.
"""

from __future__ import annotations

from windval.campaign.validate.jobs import validation_jobs
from windval.campaign.validate.profile import profile_differences

__all__ = ["validation_jobs", "profile_differences"]
