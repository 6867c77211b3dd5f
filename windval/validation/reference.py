"""A reference anemometer's wind as one time series: found in a dataset, put in CF form.

Pure functions of datasets and arrays; opening the file (a point anemometer's, or a flight
log's time-matched reference columns) is :func:`windval.api.open_reference`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.errors import ConfigError

__all__ = ["point_wind", "reference_dataset"]


def _point_series(ds: xr.Dataset, standard_name: str, source: str) -> xr.DataArray | None:
    """The variable of a standard name on ``time`` alone, None if there is none."""
    found = [
        n
        for n, v in ds.data_vars.items()
        if v.attrs.get("standard_name") == standard_name and v.dims == ("time",)
    ]
    if not found:
        return None
    if len(found) > 1 and standard_name not in found:
        raise ConfigError(
            f"holds several {standard_name} variables ({', '.join(map(str, found))}); keep the "
            "reference's in a file of its own",
            source,
        )
    return ds[standard_name if standard_name in found else found[0]]


def point_wind(ds: xr.Dataset, source: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Speed and from-direction of a point anemometer's dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        A point anemometer's wind on ``time``: ``wind_speed`` (and ``wind_from_direction``)
        or ``eastward_wind`` and ``northward_wind``, found by standard name and converted by
        their ``units``.
    source : str
        The file it came from, for errors.

    Returns
    -------
    speed : numpy.ndarray
        [m s-1].
    direction : numpy.ndarray or None
        [degree, from, in [0, 360)]; None when the dataset has a speed but no direction.

    Raises
    ------
    ConfigError
        When the dataset holds no wind of one point over time (a SoDAR's profile), or
        several variables of one standard name.
    """
    spd, dirn, east, north = (
        _point_series(ds, n, source)
        for n in ("wind_speed", "wind_from_direction", "eastward_wind", "northward_wind")
    )
    if spd is None and east is not None and north is not None:
        return contract.wind_speed_direction(
            contract.in_units(north, "m s-1", source=source).values,
            contract.in_units(east, "m s-1", source=source).values,
        )
    if spd is None:
        profile = [
            f"{name.replace('_', ' ')} on ({', '.join(map(str, v.dims))})"
            for name in ("wind_speed", "eastward_wind")
            for v in ds.data_vars.values()
            if v.attrs.get("standard_name") == name
        ]
        held = profile[0] if profile else "no wind"
        raise ConfigError(
            f"holds {held}, not the wind of one point anemometer over time; give a sonic "
            "anemometer file",
            source,
        )
    speed = contract.in_units(spd, "m s-1", source=source).values.astype(np.float64)
    if dirn is None:
        return speed, None
    direction = contract.in_units(dirn, "degree", source=source).values.astype(np.float64)
    return speed, np.mod(direction, 360.0)


def reference_dataset(
    time: np.ndarray,
    speed: np.ndarray,
    direction: np.ndarray | None,
    *,
    what: str,
    attrs: Mapping[str, Any],
    raw_file: str,
) -> xr.Dataset:
    """The reference wind as a CF dataset on ``time``.

    Parameters
    ----------
    time : numpy.ndarray
        datetime64 UTC.
    speed : numpy.ndarray
        [m s-1].
    direction : numpy.ndarray or None
        [degree, from]; with it the dataset also has the components.
    what : str
        What the reference is (``reference anemometer sonic.txt``), for the title and history.
    attrs : mapping
        The source dataset's global attributes (``source`` and ``raw_files`` are kept).
    raw_file : str
        The file's name, when ``attrs`` names none.

    Returns
    -------
    xarray.Dataset
        ``wind_speed`` and, with a direction, ``wind_from_direction``, ``eastward_wind`` and
        ``northward_wind``; CF attributes.
    """
    data = {"wind_speed": ("time", speed, contract.cf_attrs("wind_speed"))}
    if direction is not None:
        north, east = contract.wind_components(speed, direction)
        data["wind_from_direction"] = ("time", direction, contract.cf_attrs("wind_from_direction"))
        data["eastward_wind"] = ("time", east, contract.cf_attrs("eastward_wind"))
        data["northward_wind"] = ("time", north, contract.cf_attrs("northward_wind"))
    out = xr.Dataset(data, coords={"time": ("time", time, contract.cf_attrs("time"))})
    out.attrs = contract.global_attrs(
        title=f"Reference wind: {what}",
        source=str(attrs.get("source", "unknown")),
        raw_files=[str(attrs.get("raw_files", raw_file))],
        history=f"windval.open_reference ({what})",
    )
    return out
