"""Block averages of wind on UTC-aligned time grids, and UAS profiles in height bins.

Definitions (``docs/validation.md`` gives them with their references):

* **Blocks** are ``[start, start + period)``: start inclusive, end exclusive, with
  ``start = 00:00 UTC + k * period``; the period must divide 24 h. A block is labelled by its
  start, and ``time_bounds`` holds ``[start, end)``. A sample falls in the block holding its
  time: the midpoint of its own ``time_bounds`` where the dataset has them (e.g. the
  MiniSoDAR's end-stamped averages), else its time stamp.
* **Vector mean**: the means of the eastward and northward components over the block's valid
  samples; ``wind_speed`` and ``wind_from_direction`` of the block are the speed and
  from-direction of that mean vector (:func:`windval.contract.wind_speed_direction`).
* **Scalar mean speed** (``wind_speed_scalar_mean``): the mean of the sample speeds; never
  smaller than the vector-mean speed.
* **Circular statistics** of the sample directions (calm samples have none): the unit-vector
  mean direction and the standard deviation of Yamartino (1984).
* **Valid sample**: both components finite and, with ``exclude_flagged`` (default), no QC bit
  set on either component.
* **Coverage**: ``n_samples * sample_period / period`` (at most 1). A block whose coverage is
  below ``min_coverage`` (default 0.75) keeps its values and gets the QC bit
  ``insufficient_coverage``; the metrics use only blocks without it.
* **QC carried through**: ``flagged_sample_count(qc_test, time, ...)`` counts the samples of a
  block that each input QC test flagged, and the block's ``qc_<var>`` has the input test's bit
  set when at least one of its samples was flagged (and, with ``exclude_flagged``, left out).

Everything here is a pure function of datasets and works unchanged on dask-backed data: a
lazy input gives a lazy result (QC variables included), computed in one pass when its values
are needed (``docs/archives.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from functools import reduce

import numpy as np
import pandas as pd
import xarray as xr

from windval import contract
from windval.contract.indicator import indicator
from windval.errors import ConfigError, DataError

__all__ = [
    "DEFAULT_MIN_COVERAGE",
    "block_average",
    "profile_average",
    "vector_mean",
    "parse_period",
    "parse_timespan",
    "sample_period",
    "speed_direction",
    "wind_vector",
    "wind_flags",
    "wind_only",
    "averaged_variables",
    "yamartino_std",
]

#: Default minimum coverage of a block (fraction of the block covered by valid samples).
DEFAULT_MIN_COVERAGE = 0.75

_DAY = np.timedelta64(86_400_000_000_000, "ns")

#: The QC bit a block gets when its valid samples cover less than the minimum.
COVERAGE_FLAG = "insufficient_coverage"

#: Position of a UAS track, averaged with the wind (coordinates of the result).
TRACK = ("height", "latitude", "longitude")

#: Wind variables of an averaged dataset (they share one set of QC bits).
WIND_VARIABLES = (
    "eastward_wind",
    "northward_wind",
    "wind_speed",
    "wind_from_direction",
    "wind_speed_scalar_mean",
    "wind_from_direction_unit_vector_mean",
    "wind_from_direction_standard_deviation",
)


@indicator("vector_mean")
def vector_mean(
    ds: xr.Dataset,
    dim: str = "time",
    *,
    min_samples: int = 1,
    exclude_flagged: bool = True,
    scalar_speed: bool = True,
) -> xr.Dataset:
    """Vector mean of the wind over one dimension (e.g. all records of a window).

    The same statistics as :func:`block_average` (means, speed and direction of the mean
    vector, circular statistics, counts, QC), over all of ``dim`` at once; entries with fewer
    than ``min_samples`` valid samples get the bit ``insufficient_coverage``.

    Parameters
    ----------
    ds : xarray.Dataset
    dim : str
    min_samples : int
    exclude_flagged, scalar_speed : bool
        As in :func:`block_average`.

    Returns
    -------
    xarray.Dataset
        Without ``dim``.
    """
    work, descriptions = _work(ds, exclude_flagged=exclude_flagged)
    sums = work.sum(dim)
    out = _finish(
        sums,
        descriptions,
        coverage=None,
        enough=sums["valid"] >= int(min_samples),
        limit={"fail_samples_min": int(min_samples)},
        scalar_speed=scalar_speed,
    )
    return out, {}


def parse_timespan(value: str | float | np.timedelta64 | pd.Timedelta) -> np.timedelta64:
    """A positive time span as ``timedelta64[ns]`` (need not divide a day)."""
    try:
        if isinstance(value, int | float) and not isinstance(value, bool):
            td = pd.Timedelta(seconds=float(value))
        else:
            td = pd.Timedelta(value)
    except (ValueError, TypeError):
        raise ConfigError(f"cannot read the time span {value!r} (e.g. '15min')") from None
    if td <= pd.Timedelta(0):
        raise ConfigError(f"the time span must be positive, not {value!r}")
    return td.to_timedelta64().astype("timedelta64[ns]")


def parse_period(period: str | float | int | np.timedelta64 | pd.Timedelta) -> np.timedelta64:
    """An averaging period as ``timedelta64[ns]``; it must be positive and divide 24 h.

    Parameters
    ----------
    period : str, number or timedelta
        ``"300s"``, ``"5min"``, a number of seconds, or a timedelta.

    Returns
    -------
    numpy.timedelta64

    Raises
    ------
    ConfigError
        If the period cannot be read, is not positive or does not divide a day.

    Examples
    --------
    >>> parse_period("5min")
    np.timedelta64(300000000000,'ns')
    """
    value = parse_timespan(period)
    if _DAY % value != np.timedelta64(0, "ns"):
        raise ConfigError(
            f"the averaging period {period!r} does not divide 24 h, so blocks cannot be aligned "
            "to 00:00 UTC; choose e.g. 60s, 300s, 600s or 1h"
        )
    return value


def _seconds(td: np.timedelta64) -> float:
    return float(td / np.timedelta64(1, "s"))


#: The units validation computes in: wind entering it is converted to these.
SPEED_UNITS = "m s-1"
DIRECTION_UNITS = "degree"


def _source(ds: xr.Dataset) -> str | None:
    """The file a dataset was read from (``open_dataset`` records it), for errors."""
    source = ds.encoding.get("source")
    return None if source is None else str(source)


def wind_vector(ds: xr.Dataset) -> tuple[xr.DataArray, xr.DataArray]:
    """The eastward and northward wind of a dataset [m s-1], found by CF standard name.

    This is where wind enters validation (block and profile averages, ``compare``, ``fuse``,
    the campaign's comparisons): the variables are converted by their ``units`` with
    :func:`windval.contract.in_units` (speeds and components to m s-1, directions to
    degrees), and a variable without units or with units of another kind is refused. Where a
    dataset has only speed and from-direction, the components are derived with
    :func:`windval.contract.wind_components` (named ``eastward_wind``/``northward_wind``,
    with the QC of speed and direction combined later by :func:`wind_flags`).

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    eastward, northward : xarray.DataArray
        In m s-1, named like the dataset's variables (so their QC variables can be found).

    Raises
    ------
    DataError
        If the dataset has neither the components nor speed and direction, or their units
        are missing or not a speed (an angle for the direction).
    """
    source = _source(ds)
    try:
        east = contract.by_standard_name(ds, "eastward_wind")
        north = contract.by_standard_name(ds, "northward_wind")
    except KeyError:
        pass
    else:
        return (
            contract.in_units(east, SPEED_UNITS, source=source),
            contract.in_units(north, SPEED_UNITS, source=source),
        )
    try:
        speed = contract.by_standard_name(ds, "wind_speed")
        direction = contract.by_standard_name(ds, "wind_from_direction")
    except KeyError:
        raise DataError(
            "the dataset has no wind: no variables with standard names eastward_wind and "
            "northward_wind, nor wind_speed and wind_from_direction (for a flight log, "
            "estimate its wind first: windval estimate)"
        ) from None
    speed = contract.in_units(speed, SPEED_UNITS, source=source)
    direction = contract.in_units(direction, DIRECTION_UNITS, source=source)
    north, east = xr.apply_ufunc(
        contract.wind_components,
        speed,
        direction,
        dask="parallelized",
        output_core_dims=[[], []],
        output_dtypes=[np.float64, np.float64],
    )
    return east.rename(speed.name), north.rename(direction.name)


def has_direction(ds: xr.Dataset) -> bool:
    """Whether a wind dataset carries any direction, or only speed.

    A tilt-method estimate without a heading has ``wind_speed`` but its components (and
    direction) are NaN everywhere; a file may carry ``wind_speed`` alone. Both are
    speed-only: :func:`wind_vector` would give NaN components, so comparisons use
    :func:`speed_only` instead.

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    bool
        True when some component (or direction) sample is finite.

    Raises
    ------
    DataError
        As :func:`wind_vector`, when the dataset has no wind at all (not even a speed) or
        units that are not a speed.

    Examples
    --------
    >>> t = np.array(["2020-01-01T00:00", "2020-01-01T00:00:01"], "datetime64[ns]")
    >>> ds = xr.Dataset({"wind_speed": ("time", [1.0, 3.0])}, coords={"time": t})
    >>> ds["wind_speed"].attrs.update(contract.cf_attrs("wind_speed"))
    >>> has_direction(ds)
    False
    """

    def found(*names: str) -> bool:
        try:
            for name in names:
                contract.by_standard_name(ds, name)
        except KeyError:
            return False
        return True

    if not found("eastward_wind", "northward_wind") and not found(
        "wind_speed", "wind_from_direction"
    ):
        if not found("wind_speed"):
            wind_vector(ds)  # the error that says what is missing
        speed = contract.by_standard_name(ds, "wind_speed")
        contract.in_units(speed, SPEED_UNITS, source=_source(ds))
        return False
    east, north = wind_vector(ds)
    return bool((np.isfinite(east) & np.isfinite(north)).any())


#: Suffixes of a wind variable's uncertainty variables that :func:`block_average` reads.
UNCERTAINTY_SUFFIXES = (
    "_standard_error",
    "_error_correlation_time",
    "_systematic_component",
    "_systematic_error",
)


def averaged_variables(ds: xr.Dataset, *, uncertainty: bool = True) -> list[str]:
    """The data variables of ``ds`` that its block, profile and window means are made of.

    The variables whose standard names are the wind's (components, speed, from-direction),
    their QC variables (``qc_<name>``), with ``uncertainty`` their standard and systematic
    errors (``<name>_standard_error``, ``_error_correlation_time``,
    ``_systematic_component``, ``_systematic_error``), ``time_bounds`` and a UAS track's
    ``height``, ``latitude`` and ``longitude``. ``ds`` may be opened without decoding (names
    and attributes are all that is read), so a file's reader can be told to read these alone:
    a SoDAR product's beam-resolved variables and per-gate text are none of them.

    Examples
    --------
    >>> t = np.array(["2020-01-01T00:00", "2020-01-01T00:00:01"], "datetime64[ns]")
    >>> ds = xr.Dataset({"u": ("time", [1.0, 3.0]), "u_standard_error": ("time", [0.1, 0.1]),
    ...                  "snr": ("time", [20.0, 21.0])}, coords={"time": t})
    >>> ds["u"].attrs.update(contract.cf_attrs("eastward_wind"))
    >>> averaged_variables(ds)
    ['u', 'u_standard_error']
    >>> averaged_variables(ds, uncertainty=False)
    ['u']
    """
    wind = [
        str(v)
        for v in ds.data_vars
        if ds[v].attrs.get("standard_name")
        in ("eastward_wind", "northward_wind", "wind_speed", "wind_from_direction")
    ]
    keep = wind + [f"qc_{v}" for v in wind if f"qc_{v}" in ds.data_vars]
    if uncertainty:
        keep += [f"{v}{s}" for v in wind for s in UNCERTAINTY_SUFFIXES if f"{v}{s}" in ds]
    bounds = ds["time"].attrs.get("bounds") if "time" in ds.variables else None
    keep += [v for v in (bounds, *TRACK) if v and v in ds.data_vars]
    return list(dict.fromkeys(keep))


def wind_only(ds: xr.Dataset) -> xr.Dataset:
    """The wind of ``ds`` and what its means are made of, without its uncertainty.

    :func:`averaged_variables` without the uncertainty; coordinates are kept. Block, profile
    and window means of the result have the same wind, counts, QC and track as those of
    ``ds``, without the standard and systematic errors. For means that need no uncertainty
    (the lines of a figure, a SoDAR's before/after windows): a UAS estimate's error
    variables (ten sources on ``wind_error_source``) make :func:`block_average` four times
    slower.

    Examples
    --------
    >>> t = np.array(["2020-01-01T00:00", "2020-01-01T00:00:01"], "datetime64[ns]")
    >>> ds = xr.Dataset({"u": ("time", [1.0, 3.0]), "u_standard_error": ("time", [0.1, 0.1])},
    ...                 coords={"time": t})
    >>> ds["u"].attrs.update(contract.cf_attrs("eastward_wind"))
    >>> list(wind_only(ds).data_vars)
    ['u']
    """
    return ds[averaged_variables(ds, uncertainty=False)]


def speed_only(ds: xr.Dataset) -> xr.Dataset:
    """A speed-only wind dataset: the speed with one constant direction (0 degrees).

    With every direction the same, the vector mean's speed *is* the scalar mean of the
    speeds, so block averages and :func:`~windval.validation.compare.compare` give block
    means of speed; components, directions and their QC are dropped (their results would be
    meaningless). Both series of a comparison must be made speed-only.

    Examples
    --------
    >>> t = np.array(["2020-01-01T00:00", "2020-01-01T00:00:01"], "datetime64[ns]")
    >>> ds = xr.Dataset({"wind_speed": ("time", [1.0, 3.0])}, coords={"time": t})
    >>> ds["wind_speed"].attrs.update(contract.cf_attrs("wind_speed"))
    >>> speed_only(ds)["wind_from_direction"].values.tolist()
    [0.0, 0.0]
    """
    speed = contract.by_standard_name(ds, "wind_speed")
    drop = [
        v
        for v in ds.data_vars
        if str(v) != speed.name
        and (
            ds[v].attrs.get("standard_name")
            in ("eastward_wind", "northward_wind", "wind_from_direction")
            or str(v).startswith(("eastward_wind", "northward_wind", "wind_from_direction"))
            or str(v) in ("qc_eastward_wind", "qc_northward_wind", "qc_wind_from_direction")
        )
    ]
    out = ds.drop_vars(drop)
    out["wind_from_direction"] = xr.zeros_like(speed).assign_attrs(
        contract.cf_attrs("wind_from_direction")
    )
    return out


def wind_flags(ds: xr.Dataset, names: tuple[str, ...]) -> tuple[dict[str, xr.DataArray], dict]:
    """The QC tests of the given variables, OR-ed by meaning.

    Parameters
    ----------
    ds : xarray.Dataset
    names : tuple of str
        Data variables whose ``qc_<name>`` variables to read.

    Returns
    -------
    masks : dict
        ``meaning -> boolean DataArray`` (True where the test failed on any of the variables).
    descriptions : dict
        ``meaning -> description``.
    """
    masks: dict[str, xr.DataArray] = {}
    descriptions: dict[str, str] = {}
    for name in names:
        qc_name = f"qc_{name}"
        if qc_name not in ds:
            continue
        attrs = ds[qc_name].attrs
        meanings = str(attrs.get("flag_meanings", "")).split()
        texts = [p.strip() for p in str(attrs.get("flag_descriptions", "")).split("|")]
        for i, meaning in enumerate(meanings):
            mask = contract.qc_mask(ds, name, [meaning])
            masks[meaning] = masks[meaning] | mask if meaning in masks else mask
            if meaning not in descriptions:
                descriptions[meaning] = texts[i] if i < len(texts) else meaning
    return masks, descriptions


def sample_times(ds: xr.Dataset) -> np.ndarray:
    """The time of each sample used to place it in a block (``datetime64[ns]``).

    The midpoint of the sample's ``time_bounds`` where the dataset has them (CF ``bounds`` on
    ``time``), else the time stamp.
    """
    t = ds["time"].values.astype("datetime64[ns]")
    bounds = ds["time"].attrs.get("bounds")
    if bounds and bounds in ds.variables:
        b = ds[bounds].values.astype("datetime64[ns]")
        mid = b[:, 0] + (b[:, 1] - b[:, 0]) / 2
        return np.where(np.isnat(mid), t, mid)
    return t


def sample_period(ds: xr.Dataset) -> np.timedelta64 | None:
    """The sampling (or native averaging) period of a dataset.

    The median length of ``time_bounds`` where the dataset has them, else the median time
    step; None for a single sample without bounds.
    """
    bounds = ds["time"].attrs.get("bounds")
    if bounds and bounds in ds.variables:
        b = ds[bounds].values.astype("datetime64[ns]")
        lengths = (b[:, 1] - b[:, 0]).astype(np.int64)
        lengths = lengths[lengths > 0]
        if lengths.size:
            return np.timedelta64(int(np.median(lengths)), "ns")
    t = ds["time"].values.astype("datetime64[ns]").astype(np.int64)
    if t.size < 2:
        return None
    return np.timedelta64(int(np.median(np.diff(t))), "ns")


def yamartino_std(mean_resultant_length: xr.DataArray) -> xr.DataArray:
    """Yamartino's (1984) standard deviation of wind direction [degree].

    ``eps = sqrt(1 - R**2)``, ``sigma = asin(eps) * (1 + (2/sqrt(3) - 1) * eps**3)``, with
    ``R`` the length of the mean of the unit direction vectors.

    Parameters
    ----------
    mean_resultant_length : xarray.DataArray
        ``R`` in [0, 1].

    Returns
    -------
    xarray.DataArray
        Degrees.

    Examples
    --------
    Two equal samples from 350 and 10 degrees: ``R = cos 10°`` and the deviation is just
    over 10 degrees.

    >>> float(yamartino_std(xr.DataArray(np.cos(np.radians(10.0)))).round(3))
    10.008
    """
    # the method, not numpy.clip: numpy.clip would compute a dask-backed array here
    eps = np.sqrt((1.0 - mean_resultant_length**2).clip(0.0, 1.0))
    return np.degrees(np.arcsin(eps) * (1.0 + (2.0 / np.sqrt(3.0) - 1.0) * eps**3))


@indicator("speed_direction")
def speed_direction(ds: xr.Dataset) -> xr.Dataset:
    """Speed and from-direction of each sample's wind vector.

    Parameters
    ----------
    ds : xarray.Dataset
        Any windval wind dataset (components, or speed and direction, by standard name).

    Returns
    -------
    xarray.Dataset
        ``wind_speed`` (m s-1) and ``wind_from_direction`` (degrees) on the wind's
        dimensions, with the catalogue's attributes and the input's global attributes.
    """
    east, north = wind_vector(ds)
    speed, direction = _speed_direction(north, east)
    out = xr.Dataset(
        {
            "wind_speed": _bare(speed, contract.cf_attrs("wind_speed")),
            "wind_from_direction": _bare(direction, contract.cf_attrs("wind_from_direction")),
        },
        attrs=dict(ds.attrs),
    )
    return out, {}


def _speed_direction(north: xr.DataArray, east: xr.DataArray) -> tuple[xr.DataArray, xr.DataArray]:
    return xr.apply_ufunc(
        contract.wind_speed_direction,
        north,
        east,
        dask="parallelized",
        output_core_dims=[[], []],
        output_dtypes=[np.float64, np.float64],
    )


def _work(ds: xr.Dataset, *, exclude_flagged: bool) -> tuple[xr.Dataset, dict[str, str]]:
    """Per-sample sums to reduce over blocks or bins (all float, NaN-free where invalid).

    The arithmetic is on :class:`xarray.Variable` (dimensions by name, no indexes): every
    input is a variable of ``ds`` on its own coordinates, so there is nothing to align, and
    aligning DataArrays made a UAS estimate's 300-s block average twice as slow (0.32 against
    0.17 s of CPU). The sums get the coordinates of ``ds`` on their dimensions.
    """
    east_da, north_da = wind_vector(ds)
    names = tuple(dict.fromkeys((str(east_da.name), str(north_da.name))))
    masks, descriptions = wind_flags(ds, names)
    east, north = east_da.variable, north_da.variable
    valid = np.isfinite(east) & np.isfinite(north)
    if exclude_flagged and masks:
        valid = valid & ~reduce(lambda a, b: a | b, (m.variable for m in masks.values()))
    speed = np.hypot(east, north)
    moving = valid & (speed > 0)
    work = {
        "valid": valid.astype(np.float64),
        "moving": moving.astype(np.float64),
        "east": east.where(valid, 0.0),
        "north": north.where(valid, 0.0),
        "speed": speed.where(valid, 0.0),
        "east_unit": (east / speed.where(moving)).fillna(0.0),
        "north_unit": (north / speed.where(moving)).fillna(0.0),
    }
    for meaning, mask in masks.items():
        work[f"flag_{meaning}"] = mask.variable.astype(np.float64)
    step = sample_period(ds) if "time" in ds.dims else None
    dt = step / np.timedelta64(1, "s") if step is not None else None
    source = _source(ds)

    def entering(name: str, to: str = SPEED_UNITS) -> xr.Variable | None:
        """An uncertainty variable of the wind, in the units validation works in."""
        da = ds.get(name)
        return None if da is None else contract.in_units(da, to, source=source).variable

    for key, name, standard_name in (
        ("east", east_da.name, "eastward_wind"),
        ("north", north_da.name, "northward_wind"),
    ):
        if ds[name].attrs.get("standard_name") != standard_name:
            continue  # components derived from speed and direction: no component errors
        se = entering(f"{name}_standard_error")
        if se is not None and se.dims == east.dims:
            work[f"{key}_var"] = (se**2).where(valid, 0.0)
            tau = entering(f"{name}_error_correlation_time", "s")
            if tau is not None and dt:
                work[f"{key}_var_tau"] = (se**2 * np.maximum(tau / dt, 1.0)).where(valid, 0.0)
        comp = entering(f"{name}_systematic_component")
        bias = entering(f"{name}_systematic_error")
        if comp is not None and set(east.dims) <= set(comp.dims):
            work[f"{key}_sys_comp"] = comp.where(valid, 0.0)
        elif bias is not None and bias.dims == east.dims:
            work[f"{key}_sys"] = bias.where(valid, 0.0)
    for name in TRACK:
        pos = track_variable(ds, name)
        if pos is not None:
            ok = valid & np.isfinite(pos.variable)
            work[f"{name}_sum"] = pos.variable.where(ok, 0.0)
            work[f"{name}_n"] = ok.astype(np.float64)
    out = xr.Dataset(
        {k: xr.Variable(v.dims, v.data) for k, v in work.items()},
        coords=_coords_on(ds, work.values()),
    )
    return out, descriptions


def _coords_on(ds: xr.Dataset, variables: Iterable[xr.Variable]) -> xr.Coordinates:
    """The coordinates of ``ds`` on the dimensions of ``variables``: in their order, with
    their indexes (as DataArrays would carry them; a dict of DataArrays given to
    ``xarray.Dataset`` reorders them and drops an index on a non-dimension coordinate)."""
    dims = {d for v in variables for d in v.dims}
    return ds[[k for k, c in ds.coords.items() if set(c.dims) <= dims]].coords


def track_variable(ds: xr.Dataset, name: str) -> xr.DataArray | None:
    """A UAS track's ``height``, ``latitude`` or ``longitude`` on ``time`` (coordinate or
    data variable), or None when the dataset has none (a fixed sensor or a profiler)."""
    if name in ds.variables and ds[name].dims == ("time",) and name not in ds.dims:
        return ds[name]
    return None


def _bare(da: xr.DataArray, attrs: Mapping[str, object] | None = None) -> xr.DataArray:
    """``da`` with exactly the given attributes (none by default)."""
    out = da.copy(deep=False)
    out.attrs = dict(attrs or {})
    return out


def _finish(
    sums: xr.Dataset,
    descriptions: Mapping[str, str],
    *,
    coverage: xr.DataArray | None,
    enough: xr.DataArray,
    limit: Mapping[str, float],
    scalar_speed: bool,
) -> xr.Dataset:
    """Means, speed and direction, circular statistics, counts and QC from block sums.

    ``limit`` is the threshold of ``insufficient_coverage`` (``contract/qc_tests.yaml``).
    As in :func:`_work`, the arithmetic is on variables; the result gets the coordinates of
    ``sums`` on its dimensions.
    """
    s = {str(k): sums[k].variable for k in sums.data_vars}
    n = s["valid"]
    per = n.where(n > 0)  # dividing by NaN (no samples) gives NaN without a warning
    east = s["east"] / per
    north = s["north"] / per
    speed, direction = _speed_direction(north, east)
    m = s["moving"].where(s["moving"] > 0)
    r, unit_dir = _speed_direction(s["north_unit"] / m, s["east_unit"] / m)
    out: dict[str, xr.Variable] = {}

    def put(name: str, values: xr.Variable, **extra: str) -> None:
        out[name] = xr.Variable(values.dims, values.data, contract.cf_attrs(name, **extra))

    # cell_methods, units and history: the indicator declarations (contract/indicators.yaml)
    put("eastward_wind", east)
    put("northward_wind", north)
    put("wind_speed", speed)  # speed of the vector mean
    put("wind_from_direction", direction)
    if scalar_speed:
        put("wind_speed_scalar_mean", s["speed"] / per)
    put("wind_from_direction_unit_vector_mean", unit_dir)
    put("wind_from_direction_standard_deviation", yamartino_std(r))
    _uncertainty(put, s, per, east, north)
    put("n_samples", n.fillna(0).astype(np.int32))
    if coverage is not None:
        put("sample_coverage", coverage.variable)
    meanings = [k[len("flag_") :] for k in s if k.startswith("flag_")]
    if meanings:
        counts = xr.Variable.concat(
            [s[f"flag_{m}"].fillna(0).astype(np.int32) for m in meanings], dim="qc_test"
        )
        put("flagged_sample_count", counts)
    # the coordinates first: the dimensions come in their order (that of the written file)
    result = xr.Dataset(coords=_coords_on(sums, out.values())).assign(out)
    for name in TRACK:
        if f"{name}_sum" in s:
            count = s[f"{name}_n"]
            mean = s[f"{name}_sum"] / count.where(count > 0)
            attrs = contract.cf_attrs(f"block_mean_{name}")
            result = result.assign_coords({name: xr.Variable(mean.dims, mean.data, attrs)})
    if meanings:
        result = result.assign_coords(
            qc_test_meaning=xr.Variable(
                "qc_test", np.array(meanings, dtype=object), contract.cf_attrs("qc_test_meaning")
            )
        ).set_xindex("qc_test_meaning")
    tests: dict[str, tuple] = {
        COVERAGE_FLAG: (
            xr.DataArray(~enough.variable),
            "valid samples cover less of the block than the minimum coverage; the block is "
            "not used by the metrics",
            limit,
        )
    }
    for i, meaning in enumerate(meanings):
        tests[meaning] = (
            xr.DataArray(out["flagged_sample_count"][{"qc_test": i}] > 0),
            f"at least one sample of the block was flagged: {descriptions.get(meaning, meaning)}",
        )
    contract.add_qc(result, [name for name in WIND_VARIABLES if name in result], tests)
    return result


def _uncertainty(
    put: Callable[..., None],
    sums: Mapping[str, xr.Variable],
    per: xr.Variable,
    east: xr.Variable,
    north: xr.Variable,
) -> None:
    """Random and systematic errors of the block means (``put`` each; see ``block_average``)."""
    sigma = {}
    for key, name in (("east", "eastward_wind"), ("north", "northward_wind")):
        if f"{key}_var" not in sums:
            continue
        var = sums[f"{key}_var"] / per  # fully correlated errors: the mean variance
        how = "fully correlated sample errors (no correlation time given): an upper bound"
        if f"{key}_var_tau" in sums:
            var = np.minimum(var, sums[f"{key}_var_tau"] / per**2)
            how = "sample variances times their correlation time in samples, over n squared"
        sigma[key] = np.sqrt(var)
        put(f"{name}_standard_error", sigma[key], comment=f"block mean: {how}")
        if f"{key}_sys_comp" in sums:
            mean = sums[f"{key}_sys_comp"] / per
            extra = [d for d in mean.dims if d not in east.dims]
            sys = np.sqrt((mean**2).sum(extra)) if extra else np.abs(mean)
            how = "per-source contributions averaged over the block, then in quadrature"
        elif f"{key}_sys" in sums:
            sys, how = sums[f"{key}_sys"] / per, "mean of the sample systematic errors"
        else:
            continue
        if contract.in_catalogue(f"{name}_systematic_error"):
            put(f"{name}_systematic_error", sys, comment=f"block mean: {how}")
    if len(sigma) == 2:
        # linearised: var_S = (e^2 s_e^2 + n^2 s_n^2) / S^2, var_D = (n^2 s_e^2 + e^2 s_n^2) / S^4
        s2 = east**2 + north**2
        s2 = s2.where(s2 > 0)
        var_s = (east**2 * sigma["east"] ** 2 + north**2 * sigma["north"] ** 2) / s2
        var_d = (north**2 * sigma["east"] ** 2 + east**2 * sigma["north"] ** 2) / s2**2
        put("wind_speed_standard_error", np.sqrt(var_s))
        put("wind_from_direction_standard_error", np.degrees(np.sqrt(var_d)))


@indicator("block_average")
def block_average(
    ds: xr.Dataset,
    period: str | float | np.timedelta64 = "300s",
    *,
    min_coverage: float = DEFAULT_MIN_COVERAGE,
    exclude_flagged: bool = True,
    scalar_speed: bool = True,
    sampling_period: str | float | np.timedelta64 | None = None,
) -> xr.Dataset:
    """Average wind over blocks aligned to multiples of ``period`` since 00:00 UTC.

    Parameters
    ----------
    ds : xarray.Dataset
        Any windval wind dataset (sonic, SoDAR, UAS estimate, fused source) with a ``time``
        dimension and the wind components (or speed and direction) by standard name; other
        dimensions (``height``) are kept. Optional ``<component>_standard_error`` variables
        are averaged too (see *Notes*). A UAS track's ``height``, ``latitude`` and
        ``longitude`` on ``time`` are averaged too (coordinates of the result).
    period : str, number or timedelta
        Block length (``"300s"``, ``"1s"``, ``"10min"``, seconds); must divide 24 h.
    min_coverage : float
        Minimum fraction of the block that valid samples must cover (0..1).
    exclude_flagged : bool
        Leave samples with any QC bit set on a component out of the means.
    scalar_speed : bool
        Also return the scalar mean speed ``wind_speed_scalar_mean``.
    sampling_period : optional
        The period of one sample, for the coverage; default from ``time_bounds`` or the
        median time step (a single sample without bounds counts as covering its block).

    Returns
    -------
    xarray.Dataset
        On ``time`` = block starts (every block from the first to the last sample's), with
        ``time_bounds``, ``eastward_wind``, ``northward_wind``, ``wind_speed``,
        ``wind_from_direction`` (vector mean), ``wind_speed_scalar_mean``,
        ``wind_from_direction_unit_vector_mean``, ``wind_from_direction_standard_deviation``,
        ``n_samples``, ``sample_coverage``, ``flagged_sample_count`` (when the input has QC)
        and ``qc_*`` variables.

    Notes
    -----
    Uncertainty variables of the input are propagated (``<c>`` = eastward or northward wind):

    * random error ``<c>_standard_error``: with ``<c>_error_correlation_time`` (tau),
      ``sqrt(min(mean(se**2), sum(se**2 * max(tau/dt, 1)) / n**2))`` (errors correlated over
      tau, at most fully correlated); without it ``sqrt(mean(se**2))``, the fully correlated
      bound. Speed and direction errors are linearised from the component errors.
    * systematic error ``<c>_systematic_error``: from ``<c>_systematic_component`` (signed
      per-source contributions) averaged over the block, then added in quadrature; or the mean
      of a per-sample ``<c>_systematic_error`` (a bias shared by the block). Written when the
      catalogue has the variable (system identification adds it).

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.date_range("2018-06-05 18:04:00", periods=4, freq="150s")
    >>> ds = xr.Dataset(
    ...     {"eastward_wind": ("time", [1.0, 3.0, 2.0, 2.0]),
    ...      "northward_wind": ("time", [0.0, 0.0, 2.0, 2.0])},
    ...     coords={"time": t})
    >>> for name in ("eastward_wind", "northward_wind"):
    ...     ds[name].attrs.update(contract.cf_attrs(name))  # standard_name, units m s-1
    >>> out = block_average(ds, "300s", min_coverage=0.5)
    >>> out["wind_speed"].values.round(3).tolist()
    [1.0, 2.693, 2.828]
    >>> out["sample_coverage"].values.tolist()
    [0.5, 1.0, 0.5]
    """
    if "time" not in ds.dims or ds.sizes["time"] == 0:
        raise DataError("block averages need a dataset with a non-empty time dimension")
    if not 0.0 <= float(min_coverage) <= 1.0:
        raise ConfigError(f"min_coverage must be between 0 and 1, not {min_coverage!r}")
    step = parse_period(period)
    native = parse_timespan(sampling_period) if sampling_period is not None else sample_period(ds)
    work, descriptions = _work(ds, exclude_flagged=exclude_flagged)
    work = work.assign_coords(time=sample_times(ds))
    if not bool(np.all(np.diff(work["time"].values) >= np.timedelta64(0, "ns"))):
        work = work.sortby("time")
    sums = work.resample(time=pd.Timedelta(step), closed="left", label="left", origin="epoch").sum()
    starts = contract.to_utc_datetime64(sums["time"].values)
    sums = sums.assign_coords(time=starts)
    if native is None:
        coverage = (sums["valid"] > 0).astype(np.float64)
    else:
        coverage = np.minimum(1.0, sums["valid"] * (_seconds(native) / _seconds(step)))
    enough = coverage >= float(min_coverage) - 1e-9
    native_text = f"{_seconds(native):g} s" if native is not None else "unknown"
    out = _finish(
        sums,
        descriptions,
        coverage=coverage,
        enough=enough,
        limit={"fail_coverage_min": float(min_coverage)},
        scalar_speed=scalar_speed,
    )
    out = out.assign_coords(
        time=contract.time_coord(
            starts,
            bounds="time_bounds",
            comment=f"start of the averaging block; blocks are [start, start + "
            f"{_seconds(step):g} s), aligned to multiples of the period since 00:00 UTC",
        )
    )
    out["time_bounds"] = xr.Variable(
        ("time", "nv"), np.stack([starts, starts + step], axis=1).astype("datetime64[ns]")
    )
    for name in ("latitude", "longitude"):
        if name in ds.coords and ds[name].ndim == 0:
            out = out.assign_coords({name: ds[name]})
    out.attrs = dict(ds.attrs)
    out.attrs["averaging_period_s"] = _seconds(step)
    out.attrs["minimum_coverage"] = float(min_coverage)
    return out, {"interval": native_text, "period_s": _seconds(step)}


@indicator("profile_average")
def profile_average(
    ds: xr.Dataset,
    bin_size: float = 10.0,
    *,
    origin: float = 0.0,
    edges: np.ndarray | None = None,
    min_samples: int = 1,
    exclude_flagged: bool = True,
    scalar_speed: bool = True,
) -> xr.Dataset:
    """Average a UAS wind estimate in height bins (the paper's 10-m profile averages).

    Bins are ``[c - bin_size/2, c + bin_size/2)`` centred on ``c = origin + k * bin_size``, so
    the default 10-m bins are centred on 10, 20, 30 ... m like the SoDARs' range gates.

    Parameters
    ----------
    ds : xarray.Dataset
        UAS wind on ``time`` with a ``height`` variable on ``time`` (metres above ground), e.g.
        :func:`windval.estimate_wind` cut to one ascent.
    bin_size : float
        Bin depth [m].
    origin : float
        A bin centre [m].
    edges : array, optional
        Explicit bin edges [m] (increasing), instead of ``bin_size``/``origin``.
    min_samples : int
        Bins with fewer valid samples get the QC bit ``insufficient_coverage``.
    exclude_flagged, scalar_speed : bool
        As in :func:`block_average`.

    Returns
    -------
    xarray.Dataset
        On ``height`` (bin centres, with ``height_bounds``): the variables of
        :func:`block_average`, and ``time`` (mean time of the bin's valid samples) with
        ``time_bounds`` (first and last valid sample) as coordinates on ``height``.
    """
    if track_variable(ds, "height") is None:
        raise DataError("profile averages need a height variable on time (a UAS track)")
    height = np.asarray(ds["height"].values, dtype=np.float64)
    finite = height[np.isfinite(height)]
    if finite.size == 0:
        raise DataError("the UAS height is missing (all NaN)")
    if edges is None:
        if bin_size <= 0:
            raise ConfigError(f"bin_size must be positive, not {bin_size!r}")
        k0 = np.floor((finite.min() - origin) / bin_size + 0.5)
        k1 = np.floor((finite.max() - origin) / bin_size + 0.5)
        centres = origin + bin_size * np.arange(k0, k1 + 1)
        edges = np.append(centres - bin_size / 2, centres[-1] + bin_size / 2)
    else:
        edges = np.asarray(edges, dtype=np.float64)
        if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
            raise ConfigError("profile bin edges must be an increasing list of at least 2 heights")
        centres = (edges[:-1] + edges[1:]) / 2
    index = np.searchsorted(edges, height, side="right") - 1
    inside = np.isfinite(height) & (index >= 0) & (index < centres.size)
    label = np.where(inside, index, -1)
    work, descriptions = _work(ds.drop_vars("height"), exclude_flagged=exclude_flagged)
    t_ns = ds["time"].values.astype("datetime64[ns]").astype(np.int64)
    valid = work["valid"].values.astype(bool) & inside
    work = work.assign(
        t_sum=("time", np.where(valid, (t_ns - t_ns[0]).astype(np.float64), 0.0)),
    )
    work = work.assign_coords(bin=("time", label))
    groups = work.isel(time=np.flatnonzero(inside))
    sums = groups.groupby("bin").sum().reindex(bin=np.arange(centres.size), fill_value=0.0)
    t_valid = np.where(valid, t_ns, np.iinfo(np.int64).max)
    first = np.full(centres.size, np.iinfo(np.int64).max)
    last = np.full(centres.size, np.iinfo(np.int64).min)
    np.minimum.at(first, label[valid], t_valid[valid])
    np.maximum.at(last, label[valid], t_ns[valid])
    sums = sums.rename(bin="height")
    enough = sums["valid"] >= int(min_samples)
    out = _finish(
        sums,
        descriptions,
        coverage=None,
        enough=enough,
        limit={"fail_samples_min": int(min_samples)},
        scalar_speed=scalar_speed,
    )
    n = sums["valid"].values
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_t = np.where(n > 0, sums["t_sum"].values / n, np.nan)
    nat = np.datetime64("NaT", "ns")
    mean_time = np.where(
        n > 0, (t_ns[0] + np.nan_to_num(mean_t)).astype(np.int64).astype("datetime64[ns]"), nat
    )
    have = n > 0
    bounds = np.full((centres.size, 2), nat)
    bounds[have, 0] = first[have].astype("datetime64[ns]")
    bounds[have, 1] = last[have].astype("datetime64[ns]")
    out = out.assign_coords(
        height=contract.height_coord(centres, bounds="height_bounds"),
        time=xr.Variable(
            "height",
            contract.to_utc_datetime64(mean_time),
            contract.cf_attrs("profile_bin_time", bounds="time_bounds"),
        ),
    )
    out["height_bounds"] = xr.Variable(("height", "nv"), np.stack([edges[:-1], edges[1:]], 1))
    out["time_bounds"] = xr.Variable(("height", "nv"), bounds)
    out.attrs = dict(ds.attrs)
    out.attrs["featureType"] = "profile"
    return out, {}
