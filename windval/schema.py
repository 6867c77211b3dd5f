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
  ``flag_descriptions``; the data variable names its QC variable in
  ``ancillary_variables``. Raw values are kept; flags say what is wrong.
* Uncertainty as ``<var>_standard_error``.
"""

from __future__ import annotations

import datetime as _dt
import re
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import xarray as xr

from windval._version import __version__

__all__ = [
    "VARIABLES",
    "CONVENTIONS",
    "REFERENCES",
    "cf_attrs",
    "time_coord",
    "height_coord",
    "add_qc",
    "qc_mask",
    "by_standard_name",
    "global_attrs",
    "append_history",
    "validate",
    "to_utc_datetime64",
    "wind_speed_direction",
    "wind_components",
]

#: The value of the ``Conventions`` global attribute windval writes.
CONVENTIONS = "CF-1.10"

#: The paper the method and the validation come from.
REFERENCES = (
    "Gonzalez-Rocha, J., De Wekker, S. F. J., Ross, S. D., Woolsey, C. A.: Wind profiling "
    "in the lower atmosphere from wind-induced perturbations to multirotor UAS. "
    "Sensors 20(5), 1341 (2020), doi:10.3390/s20051341"
)

#: Catalogue of the variables windval produces: name -> CF attributes.
VARIABLES: dict[str, dict[str, str]] = {
    "eastward_wind": {
        "standard_name": "eastward_wind",
        "units": "m s-1",
        "long_name": "eastward wind component (air moving towards east)",
    },
    "northward_wind": {
        "standard_name": "northward_wind",
        "units": "m s-1",
        "long_name": "northward wind component (air moving towards north)",
    },
    "upward_air_velocity": {
        "standard_name": "upward_air_velocity",
        "units": "m s-1",
        "long_name": "vertical wind component (positive up)",
    },
    "wind_speed": {
        "standard_name": "wind_speed",
        "units": "m s-1",
        "long_name": "horizontal wind speed",
    },
    "wind_from_direction": {
        "standard_name": "wind_from_direction",
        "units": "degree",
        "long_name": "direction the wind comes from, clockwise from true north",
    },
    "wind_speed_of_gust": {
        "standard_name": "wind_speed_of_gust",
        "units": "m s-1",
        "long_name": "wind gust speed",
    },
    "air_temperature": {
        "standard_name": "air_temperature",
        "units": "degC",
        "long_name": "air temperature",
    },
    "air_pressure": {
        "standard_name": "air_pressure",
        "units": "hPa",
        "long_name": "air pressure",
    },
    "relative_humidity": {
        "standard_name": "relative_humidity",
        "units": "percent",
        "long_name": "relative humidity",
    },
    "latitude": {
        "standard_name": "latitude",
        "units": "degrees_north",
        "long_name": "latitude",
    },
    "longitude": {
        "standard_name": "longitude",
        "units": "degrees_east",
        "long_name": "longitude",
    },
    "platform_roll": {
        "standard_name": "platform_roll",
        "units": "degree",
        "long_name": "roll angle of the aircraft (right wing down positive)",
    },
    "platform_pitch": {
        "standard_name": "platform_pitch",
        "units": "degree",
        "long_name": "pitch angle of the aircraft (nose up positive)",
    },
    "platform_yaw": {
        "standard_name": "platform_yaw",
        "units": "degree",
        "long_name": "heading of the aircraft, clockwise from true north",
    },
}

_QC_DTYPE = np.int32
_TOKEN = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def wind_speed_direction(
    northward: np.ndarray, eastward: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Speed and from-direction of a wind vector (the one place this convention lives).

    Parameters
    ----------
    northward, eastward : array_like
        Wind components [m/s], air moving towards north / east (CF ``northward_wind``,
        ``eastward_wind``).

    Returns
    -------
    speed : numpy.ndarray
        [m/s].
    from_direction : numpy.ndarray
        Where the wind comes from, degrees clockwise from true north, ``atan2(−E, −N)``
        in [0, 360); NaN where the speed is zero (calm has no direction).
    """
    wn = np.asarray(northward, dtype=np.float64)
    we = np.asarray(eastward, dtype=np.float64)
    speed = np.hypot(wn, we)
    with np.errstate(invalid="ignore"):
        direction = np.where(speed > 0, np.mod(np.degrees(np.arctan2(-we, -wn)), 360.0), np.nan)
    return speed, direction


def wind_components(speed: np.ndarray, from_direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Northward and eastward wind [m/s] from speed [m/s] and from-direction [deg].

    ``northward = −speed·cos(dir)``, ``eastward = −speed·sin(dir)`` (MetPy's convention).
    """
    rad = np.radians(np.asarray(from_direction, dtype=np.float64))
    speed = np.asarray(speed, dtype=np.float64)
    return -speed * np.cos(rad), -speed * np.sin(rad)


def cf_attrs(name: str, **overrides: str) -> dict[str, str]:
    """Return the CF attributes of catalogue variable ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`VARIABLES`.
    **overrides : str
        Attributes to add or replace (e.g. a more specific ``long_name``).

    Returns
    -------
    dict
        A new dictionary of attributes.
    """
    attrs = dict(VARIABLES[name])
    attrs.update(overrides)
    return attrs


def to_utc_datetime64(values: Iterable[object]) -> np.ndarray:
    """Convert time values to ``datetime64[ns]`` rounded to whole microseconds.

    Parameters
    ----------
    values : iterable
        Anything :func:`numpy.asarray` can turn into ``datetime64`` (UTC assumed).

    Returns
    -------
    numpy.ndarray
        ``datetime64[ns]`` array.
    """
    arr = np.asarray(values, dtype="datetime64[ns]")
    return arr.astype("datetime64[us]").astype("datetime64[ns]")


def time_coord(values: Iterable[object], **attrs: str) -> xr.Variable:
    """Build the ``time`` coordinate variable (UTC) with CF attributes.

    Parameters
    ----------
    values : iterable
        Times in UTC (anything convertible to ``datetime64``).
    **attrs : str
        Extra attributes, e.g. ``comment`` on what the time stamp marks.

    Returns
    -------
    xarray.Variable
    """
    base = {"standard_name": "time", "long_name": "time (UTC)", "axis": "T"}
    base.update(attrs)
    return xr.Variable("time", to_utc_datetime64(values), attrs=base)


def height_coord(values: Sequence[float] | np.ndarray, **attrs: str) -> xr.Variable:
    """Build the ``height`` coordinate (m above ground level, positive up).

    Parameters
    ----------
    values : array_like
        Heights in metres above the site's ground.
    **attrs : str
        Extra attributes.

    Returns
    -------
    xarray.Variable
    """
    base = {
        "standard_name": "height",
        "long_name": "height above ground level",
        "units": "m",
        "positive": "up",
        "axis": "Z",
    }
    base.update(attrs)
    return xr.Variable("height", np.asarray(values, dtype="float64"), attrs=base)


def add_qc(
    ds: xr.Dataset,
    var: str,
    tests: Mapping[str, tuple[np.ndarray | xr.DataArray, str]],
) -> xr.Dataset:
    """Add bit-packed quality tests to ``qc_<var>`` (created if absent).

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset holding ``var``; modified in place and returned.
    var : str
        Name of the data variable the tests describe.
    tests : mapping
        ``meaning -> (mask, description)``; ``meaning`` is a token
        (letters, digits, underscores), ``mask`` a boolean array broadcastable
        to ``ds[var]`` that is True where the test *fails* (value suspect or bad).
        Tests already present with the same meaning are OR-ed together.

    Returns
    -------
    xarray.Dataset
        ``ds``, with ``qc_<var>`` holding one bit per test (``flag_masks`` of
        the same integer type as the variable, ``flag_meanings``,
        ``flag_descriptions``) and ``ancillary_variables`` set on ``var``.
    """
    data = ds[var]
    qc_name = f"qc_{var}"
    if qc_name in ds:
        qc = ds[qc_name]
        values = qc.values.astype(_QC_DTYPE, copy=True)
        meanings = qc.attrs["flag_meanings"].split()
        masks = [int(m) for m in np.atleast_1d(qc.attrs["flag_masks"])]
        descriptions = _split_descriptions(qc.attrs.get("flag_descriptions", ""), len(meanings))
    else:
        values = np.zeros(data.shape, dtype=_QC_DTYPE)
        meanings, masks, descriptions = [], [], []
    for meaning, (mask, description) in tests.items():
        if not _TOKEN.match(meaning):
            raise ValueError(f"QC meaning {meaning!r} must be a token")
        if meaning in meanings:
            bit = masks[meanings.index(meaning)]
        else:
            if len(masks) >= 31:
                raise ValueError(f"{qc_name}: more than 31 QC tests")
            bit = 1 << len(masks)
            meanings.append(meaning)
            masks.append(bit)
            descriptions.append(description.replace("|", "/"))
        mask_arr = mask.values if isinstance(mask, xr.DataArray) else np.asarray(mask)
        mask_arr = np.broadcast_to(mask_arr.astype(bool), data.shape)
        values[mask_arr] |= _QC_DTYPE(bit)
    attrs = dict(ds[qc_name].attrs) if qc_name in ds else {}
    attrs.update(
        {
            "long_name": f"quality flags for {var}",
            "standard_name": "quality_flag",
            "units": "1",
            "flag_masks": np.array(masks, dtype=_QC_DTYPE),
            "flag_meanings": " ".join(meanings),
            "flag_descriptions": " | ".join(descriptions),
            "comment": "bit set = test failed; 0 = all tests passed; raw values are kept",
        }
    )
    ds[qc_name] = xr.Variable(data.dims, values, attrs=attrs)
    ancillary = data.attrs.get("ancillary_variables", "").split()
    if qc_name not in ancillary:
        ancillary.append(qc_name)
    ds[var].attrs["ancillary_variables"] = " ".join(ancillary)
    return ds


def _split_descriptions(text: str, n: int) -> list[str]:
    parts = [p.strip() for p in text.split("|")] if text else []
    return (parts + [""] * n)[:n]


def qc_mask(ds: xr.Dataset, var: str, meanings: Iterable[str] | None = None) -> xr.DataArray:
    """Return True where any (or any of the given) QC tests of ``var`` failed.

    Parameters
    ----------
    ds : xarray.Dataset
    var : str
        Data variable name.
    meanings : iterable of str, optional
        Test meanings to consider; all tests when omitted. Unknown meanings
        are ignored (the test was not run, so it cannot have failed).

    Returns
    -------
    xarray.DataArray
        Boolean mask shaped like ``ds[var]``.
    """
    qc_name = f"qc_{var}"
    if qc_name not in ds:
        return xr.zeros_like(ds[var], dtype=bool)
    qc = ds[qc_name]
    names = qc.attrs["flag_meanings"].split()
    masks = np.atleast_1d(qc.attrs["flag_masks"])
    wanted = set(names if meanings is None else meanings)
    bits = 0
    for name, mask in zip(names, masks, strict=True):
        if name in wanted:
            bits |= int(mask)
    return (qc & bits) != 0


def by_standard_name(ds: xr.Dataset, standard_name: str) -> xr.DataArray:
    """Find the primary variable with a given CF ``standard_name``.

    The variable named exactly ``standard_name`` wins; otherwise the single
    variable carrying that standard name.

    Parameters
    ----------
    ds : xarray.Dataset
    standard_name : str

    Returns
    -------
    xarray.DataArray

    Raises
    ------
    KeyError
        If no variable, or several without one named after the standard name,
        carry it.
    """
    if standard_name in ds.variables and (
        ds[standard_name].attrs.get("standard_name") == standard_name
    ):
        return ds[standard_name]
    found = [
        name for name, v in ds.variables.items() if v.attrs.get("standard_name") == standard_name
    ]
    if len(found) == 1:
        return ds[found[0]]
    if not found:
        raise KeyError(f"no variable with standard_name {standard_name!r}")
    raise KeyError(f"several variables with standard_name {standard_name!r}: {found}")


def global_attrs(
    *,
    title: str,
    source: str,
    raw_files: Sequence[str],
    history: str,
    featureType: str | None = None,  # noqa: N803 (CF attribute name)
    institution: str = "unknown",
    **extra: object,
) -> dict[str, object]:
    """Build the global attributes every windval dataset carries.

    Parameters
    ----------
    title, source, institution : str
        CF/ACDD descriptive attributes (``source`` names instrument/firmware).
    raw_files : sequence of str
        Names of the raw files the data were read from.
    history : str
        What windval did (one line; a UTC time stamp and version are prepended).
    featureType : str, optional
        CF discrete sampling geometry (``timeSeries`` or ``timeSeriesProfile``).
    **extra
        Further attributes.

    Returns
    -------
    dict
    """
    attrs: dict[str, object] = {
        "Conventions": CONVENTIONS,
        "title": title,
        "institution": institution,
        "source": source,
        "history": _history_line(history),
        "references": REFERENCES,
        "raw_files": "; ".join(raw_files),
    }
    if featureType:
        attrs["featureType"] = featureType
    attrs.update(extra)
    return attrs


def _history_line(text: str) -> str:
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return f"{now} windval {__version__}: {text}"


def append_history(ds: xr.Dataset, text: str) -> xr.Dataset:
    """Append one time-stamped line to the ``history`` attribute (in place).

    Parameters
    ----------
    ds : xarray.Dataset
    text : str
        What was done.

    Returns
    -------
    xarray.Dataset
        ``ds``.
    """
    old = str(ds.attrs.get("history", ""))
    line = _history_line(text)
    ds.attrs["history"] = f"{old}\n{line}" if old else line
    return ds


def validate(ds: xr.Dataset) -> list[str]:
    """Check a dataset against the data contract.

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    list of str
        Problems found; empty when the dataset follows the contract.
    """
    problems: list[str] = []
    for key in ("Conventions", "title", "source", "history", "references", "raw_files"):
        if key not in ds.attrs:
            problems.append(f"global attribute {key!r} missing")
    if "time" in ds.coords:
        t = ds["time"].values
        if not np.issubdtype(t.dtype, np.datetime64):
            problems.append("time is not datetime64")
        elif t.size > 1 and not bool(np.all(np.diff(t) > np.timedelta64(0, "ns"))):
            problems.append("time is not strictly increasing")
        elif np.isnat(t).any():
            problems.append("time contains NaT")
    if "height" in ds.coords:
        h = ds["height"]
        if h.attrs.get("units") != "m" or h.attrs.get("positive") != "up":
            problems.append("height must have units 'm' and positive 'up'")
    for name, var in ds.data_vars.items():
        if name.startswith("qc_"):
            problems.extend(_check_qc(name, var))
            continue
        if np.issubdtype(var.dtype, np.floating) and "units" not in var.attrs:
            problems.append(f"{name}: units missing")
        if name in VARIABLES and var.attrs.get("standard_name") != name:
            problems.append(f"{name}: standard_name must be {name!r}")
        for anc in var.attrs.get("ancillary_variables", "").split():
            if anc not in ds:
                problems.append(f"{name}: ancillary variable {anc!r} missing")
    return problems


def _check_qc(name: str, var: xr.DataArray) -> list[str]:
    problems = []
    if not np.issubdtype(var.dtype, np.integer):
        problems.append(f"{name}: QC variable must be integer")
    masks = var.attrs.get("flag_masks")
    meanings = var.attrs.get("flag_meanings", "")
    if masks is None:
        problems.append(f"{name}: flag_masks missing")
    else:
        masks = np.atleast_1d(masks)
        if masks.dtype != var.dtype:
            problems.append(f"{name}: flag_masks dtype {masks.dtype} differs from {var.dtype}")
        if len(masks) != len(meanings.split()):
            problems.append(f"{name}: flag_masks and flag_meanings differ in length")
    return problems
