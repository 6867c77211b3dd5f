"""Drone interference with SoDARs: the paper's two-part reliability study.

**(a) Geometry.** A SoDAR beam is a cone from the antenna along the beam axis (azimuth
clockwise from true north, zenith angle from the vertical) with a full width ``beam_width``.
The UAS position (latitude, longitude, height above the site's ground) is put in local east,
north, up metres about the antenna (azimuthal equidistant projection, :mod:`pyproj`). With
``b`` the beam's unit vector and ``p`` the drone's offset from the antenna, the along-beam
distance is ``s = p . b`` and the distance from the axis ``d = |p - s b|``. The drone is in the
beam volume when ``s > 0``, ``s <= max_range`` (if given) and
``d <= s tan(beam_width / 2) + margin`` (``margin``: the aircraft's size and a safety distance).
A SoDAR record is flagged ``drone_in_beam_volume`` (the whole profile: a drone in the beam
corrupts the echo at its range and its noise reaches every gate) when any track sample inside
the record's averaging interval was in any beam volume. The interval is ``time_bounds``;
without bounds the stamp may mark the start or the end, so ``[t - T, t + T]`` is used, ``T``
the record's averaging period.

**(b) SNR and noise.** For each indicator (SNR, noise; per beam and gate where the data
have them), the values of records during flight operations are compared with those outside:

* statistic ``z = (median_during - median_outside) / (1.4826 * MAD_outside)``, the shift of
  the median in robust standard deviations of the undisturbed data;
* the two-sided Mann-Whitney U test of the two samples (:func:`scipy.stats.mannwhitneyu`).

Interference is detected where the shift is adverse (SNR down, noise up), ``|z| >= 1``
(:data:`STUDY_Z_THRESHOLD`: a large shift of the median) and ``p < 0.01``. Record by record,
:func:`flag_noise_jumps` flags records during flights whose own robust z (against the
outside median and MAD) is adverse beyond 3 (:data:`Z_THRESHOLD`, an outlier rule;
``snr_noise_jump_during_flight``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyproj
import xarray as xr
from scipy import stats

from windval import contract
from windval.errors import ConfigError, DataError
from windval.validation.averages import sample_period
from windval.validation.qc import HORIZONTAL_WIND, flag

__all__ = [
    "ALPHA",
    "DEFAULT_INDICATORS",
    "STUDY_Z_THRESHOLD",
    "SodarGeometry",
    "Z_THRESHOLD",
    "beam_volume_test",
    "flag_noise_jumps",
    "flight_periods",
    "during_flights",
    "in_beam_volume",
    "local_offsets",
    "noise_snr_jumps",
    "record_intervals",
]

#: The reliability study (:func:`noise_snr_jumps`): least adverse shift of the median during
#: flights, in robust standard deviations of the values outside them (1 = a large effect:
#: the typical record during flights sits one undisturbed standard deviation away), and the
#: significance level of the U test.
STUDY_Z_THRESHOLD = 1.0
ALPHA = 0.01
#: One record (:func:`flag_noise_jumps`): least adverse robust z of the record itself (an
#: outlier rule: 3 robust standard deviations).
Z_THRESHOLD = 3.0

#: Interference indicators per variable: the adverse direction of a change.
DEFAULT_INDICATORS: dict[str, str] = {
    "signal_to_noise_ratio": "decrease",  # ASC .sdr, per beam and gate (dB)
    "beam_snr": "decrease",  # Remtech, per beam and profile
    "beam_noise": "increase",
    "snr_u": "decrease",  # ASC MiniSoDAR, per gate
    "snr_v": "decrease",
    "snr_w": "decrease",
    "noise_u": "increase",  # ASC MiniSoDAR, per profile (mV)
    "noise_v": "increase",
    "noise_w": "increase",
}

_WIND = (*HORIZONTAL_WIND, "upward_air_velocity")


@dataclass(frozen=True)
class SodarGeometry:
    """Where a SoDAR is and where its beams point.

    Attributes
    ----------
    latitude, longitude : float
        Antenna position [degrees north, east].
    beam_azimuth, beam_zenith : sequence of float
        Per beam [degree]: azimuth clockwise from true north, zenith angle from the vertical.
    beam_width : float
        Full width of a beam [degree].
    antenna_height : float
        Antenna above the site's ground [m] (the UAS height is above the site's ground).
    max_range : float, optional
        Farthest along-beam distance that matters [m] (the top gate).
    margin : float
        Extra distance from the cone [m]: the aircraft's half size and a safety distance.
    """

    latitude: float
    longitude: float
    beam_azimuth: Sequence[float]
    beam_zenith: Sequence[float]
    beam_width: float
    antenna_height: float = 0.0
    max_range: float | None = None
    margin: float = 0.0

    def __post_init__(self) -> None:
        if len(self.beam_azimuth) != len(self.beam_zenith) or not len(self.beam_azimuth):
            raise ConfigError("a SoDAR geometry needs one azimuth and one zenith per beam")
        if not 0 < self.beam_width < 180:
            raise ConfigError(f"beam_width must be in (0, 180) degrees, not {self.beam_width}")

    @classmethod
    def from_dataset(
        cls,
        ds: xr.Dataset,
        latitude: float | None = None,
        longitude: float | None = None,
        *,
        beam_width: float,
        **kwargs: Any,
    ) -> SodarGeometry:
        """Beam azimuths and zeniths from a SoDAR dataset (ASC ``.sdr``: ``beam_azimuth``,
        ``beam_zenith``). The position defaults to the dataset's station coordinates (from
        the descriptor's ``site``); the beam width is not in the files and must be given."""
        if "beam_azimuth" not in ds or "beam_zenith" not in ds:
            raise DataError("the dataset has no beam_azimuth/beam_zenith: give the geometry")
        position = []
        for name, given in (("latitude", latitude), ("longitude", longitude)):
            if given is None and name in ds.coords and ds[name].ndim == 0:
                given = float(ds[name].values)
            if given is None or not np.isfinite(given):
                raise ConfigError(
                    f"the SoDAR's {name} is not known: give it (or the descriptor's site)"
                )
            position.append(float(given))
        latitude, longitude = position
        zen = ds["beam_zenith"]
        if "time" in zen.dims:
            zen = zen.median("time")
        if "max_range" not in kwargs and "height" in ds.coords:
            kwargs["max_range"] = float(ds["height"].max()) / max(
                float(np.cos(np.radians(float(zen.max())))), 1e-6
            )
        return cls(
            latitude=float(latitude),
            longitude=float(longitude),
            beam_azimuth=[float(a) for a in ds["beam_azimuth"].values],
            beam_zenith=[float(z) for z in zen.values],
            beam_width=float(beam_width),
            **kwargs,
        )


def local_offsets(
    latitude: Any, longitude: Any, latitude0: float, longitude0: float
) -> tuple[np.ndarray, np.ndarray]:
    """East and north offsets [m] of points from a reference point (azimuthal equidistant).

    Examples
    --------
    >>> east, north = local_offsets(37.0009, -80.0, 37.0, -80.0)
    >>> round(float(north), 1), round(float(east), 3)
    (99.9, 0.0)
    """
    proj = pyproj.Proj(proj="aeqd", lat_0=latitude0, lon_0=longitude0, ellps="WGS84")
    east, north = proj(np.asarray(longitude, np.float64), np.asarray(latitude, np.float64))
    return np.asarray(east), np.asarray(north)


def in_beam_volume(track: xr.Dataset, geometry: SodarGeometry) -> xr.DataArray:
    """Whether each UAS sample is inside each beam volume (see the module docstring).

    Parameters
    ----------
    track : xarray.Dataset
        UAS state on ``time`` with ``latitude``, ``longitude`` [degrees] and ``height``
        [m above the site's ground].
    geometry : SodarGeometry

    Returns
    -------
    xarray.DataArray
        Boolean on ``(beam, time)``.
    """
    for name in ("latitude", "longitude", "height"):
        if name not in track:
            raise DataError(f"the UAS track has no {name}: the beam-volume test needs position")
    east, north = local_offsets(
        track["latitude"].values,
        track["longitude"].values,
        geometry.latitude,
        geometry.longitude,
    )
    up = np.asarray(track["height"].values, np.float64) - geometry.antenna_height
    p = np.stack([east, north, up])  # (3, time)
    az = np.radians(np.asarray(geometry.beam_azimuth, np.float64))
    zen = np.radians(np.asarray(geometry.beam_zenith, np.float64))
    b = np.stack([np.sin(zen) * np.sin(az), np.sin(zen) * np.cos(az), np.cos(zen)], axis=1)
    s = b @ p  # (beam, time)
    perp = np.linalg.norm(p[None, :, :] - s[:, None, :] * b[:, :, None], axis=1)
    radius = s * np.tan(np.radians(geometry.beam_width / 2)) + geometry.margin
    with np.errstate(invalid="ignore"):
        inside = (s > 0) & (perp <= radius)
        if geometry.max_range is not None:
            inside &= s <= geometry.max_range
    inside &= np.isfinite(p).all(axis=0)[None, :]
    return xr.DataArray(
        inside,
        dims=("beam", "time"),
        coords={"time": track["time"].values, "beam": np.arange(1, b.shape[0] + 1)},
    )


def record_intervals(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Start and end of each record's averaging interval (conservative without bounds)."""
    t = ds["time"].values.astype("datetime64[ns]")
    bounds = ds["time"].attrs.get("bounds")
    if bounds and bounds in ds.variables:
        b = ds[bounds].values.astype("datetime64[ns]")
        return b[:, 0], b[:, 1]
    period = sample_period(ds)
    if period is None:
        period = np.timedelta64(0, "ns")
    return t - period, t + period


def beam_volume_test(
    sodar: xr.Dataset,
    tracks: xr.Dataset | Iterable[xr.Dataset],
    geometry: SodarGeometry,
) -> xr.Dataset:
    """Flag SoDAR records during which a drone was inside a beam (``drone_in_beam_volume``).

    Parameters
    ----------
    sodar : xarray.Dataset
        The SoDAR's dataset.
    tracks : Dataset or iterable of Dataset
        UAS state datasets (one per flight) with ``latitude``, ``longitude``, ``height``.
    geometry : SodarGeometry

    Returns
    -------
    xarray.Dataset
        ``sodar`` with the bit on its wind variables (whole profiles), and
        ``drone_in_beam_volume_count`` (the number of track samples inside a beam during the
        record).
    """
    if isinstance(tracks, xr.Dataset):
        tracks = [tracks]
    hits = [
        track["time"].values[in_beam_volume(track, geometry).any("beam").values] for track in tracks
    ]
    events = np.concatenate(hits) if hits else np.array([], dtype="datetime64[ns]")
    starts, ends = record_intervals(sodar)
    ev = np.sort(events.astype("datetime64[ns]"))
    counts = np.searchsorted(ev, ends, side="right") - np.searchsorted(ev, starts, side="left")
    mask = xr.DataArray(counts > 0, dims="time", coords={"time": sodar["time"].values})
    text = (
        f"a drone was inside a beam volume (width {geometry.beam_width:g} deg, margin "
        f"{geometry.margin:g} m) during the record's averaging interval; whole profile"
    )
    out = flag(sodar, _WIND, "drone_in_beam_volume", mask, text)
    out["drone_in_beam_volume_count"] = xr.Variable(
        "time",
        counts.astype(np.int32),
        contract.cf_attrs("drone_in_beam_volume_count"),
    )
    return out


def flight_periods(
    flights: Iterable[xr.Dataset | tuple[Any, Any]],
) -> list[tuple[np.datetime64, np.datetime64]]:
    """Flight operations as ``(start, end)`` UTC pairs, from UAS datasets or given pairs."""
    out = []
    for item in flights:
        if isinstance(item, xr.Dataset):
            t = item["time"].values.astype("datetime64[ns]")
            if t.size == 0:
                continue
            out.append((t.min(), t.max()))
        else:
            start, end = contract.to_utc_datetime64(list(item))
            if end < start:
                raise ConfigError(f"flight ends before it starts: {start} .. {end}")
            out.append((start, end))
    return sorted(out)


def during_flights(ds: xr.Dataset, flights: Iterable[xr.Dataset | tuple[Any, Any]]) -> xr.DataArray:
    """True for records whose averaging interval overlaps a flight (conservative)."""
    periods = flight_periods(flights)
    starts, ends = record_intervals(ds)
    mask = np.zeros(starts.size, dtype=bool)
    for a, b in periods:
        mask |= (starts < b) & (ends > a)
    return xr.DataArray(mask, dims="time", coords={"time": ds["time"].values})


def _robust(outside: xr.DataArray) -> tuple[xr.DataArray, xr.DataArray]:
    """Median and robust sigma along ``time``, in xarray (lazy, dask-chunked datasets stay
    lazy): scipy's ``median_abs_deviation(scale="normal")``, written out."""
    median = outside.median("time", skipna=True)
    mad = np.abs(outside - median).median("time", skipna=True)
    return median, mad / stats.norm.ppf(0.75)


def _z(values: xr.DataArray, median: xr.DataArray, scale: xr.DataArray) -> xr.DataArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return (values - median) / scale


def _indicators(ds: xr.Dataset, indicators: Mapping[str, str] | None) -> dict[str, str]:
    chosen = (
        dict(indicators)
        if indicators is not None
        else {k: v for k, v in DEFAULT_INDICATORS.items() if k in ds}
    )
    if not chosen:
        raise DataError("the dataset has no SNR or noise variable to test for interference")
    for name, adverse in chosen.items():
        if adverse not in ("decrease", "increase"):
            raise ConfigError(f"indicator {name}: direction must be 'decrease' or 'increase'")
        if name not in ds:
            raise DataError(f"the dataset has no variable {name!r}")
    return chosen


def noise_snr_jumps(
    ds: xr.Dataset,
    flights: Iterable[xr.Dataset | tuple[Any, Any]],
    indicators: Mapping[str, str] | None = None,
    *,
    threshold: float = STUDY_Z_THRESHOLD,
    alpha: float = ALPHA,
    min_samples: int = 3,
) -> xr.Dataset:
    """The reliability study's test: SNR and noise during flights against outside them.

    Parameters
    ----------
    ds : xarray.Dataset
        A SoDAR dataset.
    flights : iterable
        UAS datasets (their time spans) or ``(start, end)`` pairs (UTC).
    indicators : mapping, optional
        ``variable -> "decrease" | "increase"`` (the adverse direction); default: those of
        :data:`DEFAULT_INDICATORS` the dataset has.
    threshold : float
        Minimum adverse robust shift ``|z|`` of the median (default 1: a large effect;
        the U test says whether it is significant).
    alpha : float
        Significance level of the Mann-Whitney U test.
    min_samples : int
        Fewer values on either side: no test (NaN, not detected).

    Returns
    -------
    xarray.Dataset
        Per indicator (``<var>_statistic``, ``<var>_p_value``, ``<var>_median_during``,
        ``<var>_median_outside``, ``<var>_n_during``, ``<var>_n_outside``,
        ``<var>_interference``), on the indicator's dimensions other than ``time``.
    """
    chosen = _indicators(ds, indicators)
    during = during_flights(ds, flights)
    if not bool(during.any()):
        raise DataError("no record of the dataset falls within a flight")
    out = xr.Dataset()
    for name, adverse in chosen.items():
        values = ds[name].astype(np.float64)
        inside = values.where(during)
        outside = values.where(~during)
        n_in = np.isfinite(inside).sum("time")
        n_out = np.isfinite(outside).sum("time")
        median_out, scale = _robust(outside)
        median_in = inside.median("time", skipna=True)
        z = _z(median_in, median_out, scale)
        sign = -1.0 if adverse == "decrease" else 1.0
        x = np.moveaxis(inside.transpose("time", ...).values, 0, -1)
        y = np.moveaxis(outside.transpose("time", ...).values, 0, -1)
        p = _mann_whitney(x, y, min_samples)
        enough = (n_in >= min_samples) & (n_out >= min_samples)
        dims = [d for d in values.dims if d != "time"]
        p_da = xr.DataArray(p, dims=dims, coords={d: values[d] for d in dims if d in values.coords})
        detected = enough & (sign * z >= threshold) & (p_da < alpha)
        units = ds[name].attrs.get("units", "1")
        out[f"{name}_statistic"] = z.where(enough).assign_attrs(
            contract.cf_attrs("interference_statistic", adverse_direction=adverse)
        )
        out[f"{name}_p_value"] = p_da.assign_attrs(contract.cf_attrs("interference_p_value"))
        out[f"{name}_median_during"] = median_in.assign_attrs(
            contract.cf_attrs("median_during_flights", units=units)
        )
        out[f"{name}_median_outside"] = median_out.assign_attrs(
            contract.cf_attrs("median_outside_flights", units=units)
        )
        out[f"{name}_n_during"] = n_in.astype(np.int32).assign_attrs(
            contract.cf_attrs("n_during_flights")
        )
        out[f"{name}_n_outside"] = n_out.astype(np.int32).assign_attrs(
            contract.cf_attrs("n_outside_flights")
        )
        out[f"{name}_interference"] = detected.astype(np.int8).assign_attrs(
            contract.cf_attrs("interference_detected")
        )
    out.attrs = {
        "interference_threshold": float(threshold),
        "interference_alpha": float(alpha),
        "comment": "z = (median during - median outside) / (1.4826 MAD outside); detected "
        "where the shift is adverse, |z| >= threshold and the Mann-Whitney p < alpha",
    }
    return out


def _mann_whitney(x: np.ndarray, y: np.ndarray, min_samples: int) -> np.ndarray:
    """Two-sided Mann-Whitney U p-values along the last axis, NaN-aware, per element."""
    shape = x.shape[:-1]
    x2 = x.reshape(-1, x.shape[-1])
    y2 = y.reshape(-1, y.shape[-1])
    p = np.full(x2.shape[0], np.nan)
    for i in range(x2.shape[0]):
        a = x2[i][np.isfinite(x2[i])]
        b = y2[i][np.isfinite(y2[i])]
        if a.size >= min_samples and b.size >= min_samples:
            p[i] = stats.mannwhitneyu(a, b, alternative="two-sided").pvalue
    return p.reshape(shape)


def flag_noise_jumps(
    ds: xr.Dataset,
    flights: Iterable[xr.Dataset | tuple[Any, Any]],
    indicators: Mapping[str, str] | None = None,
    *,
    threshold: float = Z_THRESHOLD,
) -> xr.Dataset:
    """Flag records during flights whose SNR or noise jumped (``snr_noise_jump_during_flight``).

    A record during a flight is flagged (whole profile) when, for any indicator and any of its
    beams or gates, its robust z against the outside median and MAD is adverse beyond
    ``threshold``.

    Returns
    -------
    xarray.Dataset
        ``ds`` with the bit on its wind variables.
    """
    flights = list(flights)
    chosen = _indicators(ds, indicators)
    during = during_flights(ds, flights)
    jump = xr.zeros_like(during)
    names = []
    for name, adverse in chosen.items():
        values = ds[name].astype(np.float64)
        median, scale = _robust(values.where(~during))
        sign = -1.0 if adverse == "decrease" else 1.0
        z = sign * _z(values, median, scale)
        extra = [d for d in z.dims if d != "time"]
        jump = jump | ((z >= threshold).any(extra) if extra else z >= threshold)
        names.append(name)
    mask = jump & during
    text = (
        f"during a flight, {' or '.join(names)} moved adversely by at least {threshold:g} "
        "robust standard deviations of the values outside flights; whole profile"
    )
    return flag(ds, _WIND, "snr_noise_jump_during_flight", mask, text)
