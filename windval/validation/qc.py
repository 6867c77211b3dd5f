"""Bit-flag QC tests on datasets (``windval.contract.add_qc``), one function per test.

The readers run these tests at read time with the descriptor they were given; the functions
here run them on any dataset (a windval NetCDF, another CF file, a dataset read with other
settings), with thresholds from an instrument descriptor (``instruments/*.yaml``) or given
directly, e.g. by a campaign file. They use the readers' meanings, so a test run twice sets
the same bit. Every function returns a new dataset (the input is not modified); a test that
cannot run (no threshold, no SNR variable) leaves the flags alone and says why in
``windval_notes``.

Each test (its meaning, its assessment ``Bad`` or ``Suspect``, the thresholds it records)
is declared once in ``windval/contract/qc_tests.yaml`` (:data:`windval.contract.QC_TESTS`);
``qc_<var>`` carries the assessments (``flag_assessments``) and the thresholds a run used
(``fail_min``/``fail_max`` of :func:`range_test`, ``fail_snr_min`` of :func:`snr_test` ...).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.config.instruments import InstrumentDescriptor, load_descriptor
from windval.errors import ConfigError
from windval.io.ground.remtech_dat import PROFILE_THRESHOLDS

__all__ = [
    "HORIZONTAL_WIND",
    "add_note",
    "descriptor_of",
    "fill_value_test",
    "flag",
    "gill_status_test",
    "range_test",
    "snr_test",
    "validations_test",
]

#: Variables of the horizontal wind (tested on the tilted beams).
HORIZONTAL_WIND = ("eastward_wind", "northward_wind", "wind_speed", "wind_from_direction")
_VERTICAL = ("upward_air_velocity",)

#: Physical limits used by :func:`range_test` when neither arguments nor attributes give any.
PHYSICAL_LIMITS = {"wind_speed": (0.0, None), "wind_from_direction": (0.0, 360.0)}


def add_note(ds: xr.Dataset, note: str) -> None:
    """Append a note to ``windval_notes`` (in place)."""
    old = str(ds.attrs.get("windval_notes", ""))
    ds.attrs["windval_notes"] = f"{old} | {note}" if old else note


def descriptor_of(
    ds: xr.Dataset, descriptor: str | InstrumentDescriptor | None
) -> InstrumentDescriptor | None:
    """The descriptor given, or the one the dataset names (``instrument`` attribute)."""
    if descriptor is not None:
        return load_descriptor(descriptor)
    for key in ("instrument", "windval_instrument"):
        name = ds.attrs.get(key)
        if name:
            try:
                return load_descriptor(str(name))
            except ConfigError:
                return None
    return None


def _qc_value(desc: InstrumentDescriptor | None, key: str) -> Any:
    return None if desc is None else desc.qc.get(key)


def flag(
    ds: xr.Dataset,
    variables: Iterable[str],
    meaning: str,
    mask: xr.DataArray | np.ndarray,
    description: str,
    thresholds: Mapping[str, float | None] | None = None,
) -> xr.Dataset:
    """Set one QC bit on several variables (a new dataset; broadcasting the mask).

    Parameters
    ----------
    ds : xarray.Dataset
    variables : iterable of str
        Data variables to flag (absent ones are skipped).
    meaning : str
        The test's token.
    mask : DataArray or array
        True where the test failed; broadcast against each variable by dimension name.
    description : str
    thresholds : mapping, optional
        The test's declared threshold attributes and the values used
        (``windval/contract/qc_tests.yaml``).

    Returns
    -------
    xarray.Dataset
    """
    out = ds.copy()
    for name in variables:
        if name not in out:
            continue
        target = out[name]
        m = mask if isinstance(mask, xr.DataArray) else xr.DataArray(mask, dims=target.dims)
        m = m.fillna(False).astype(bool) if m.dtype != bool else m
        m = m.broadcast_like(target).transpose(*target.dims)
        contract.add_qc(out, name, {meaning: (m, description, thresholds)})  # lazy as the data
    return out


def _beams(ds: xr.Dataset, wanted: Sequence[int] | None, source: str) -> list[int]:
    beams = [int(b) for b in ds["beam"].values]
    if wanted is not None:
        missing = [b for b in wanted if b not in beams]
        if missing:
            raise ConfigError(f"beam(s) {missing} not in the dataset (beams {beams})")
        return [int(b) for b in wanted]
    in_use = (ds[source].fillna(0) > 0).any([d for d in ds[source].dims if d != "beam"])
    return [b for b, used in zip(beams, in_use.values, strict=True) if used]


def snr_test(
    ds: xr.Dataset,
    descriptor: str | InstrumentDescriptor | None = None,
    *,
    threshold: float | None = None,
) -> xr.Dataset:
    """Flag winds whose SNR is below the instrument's threshold (``snr_below_threshold``).

    Parameters
    ----------
    ds : xarray.Dataset
        A SoDAR dataset: ASC ``.sdr`` (``signal_to_noise_ratio`` per beam and gate, in dB),
        MiniSoDAR (``snr_u``, ``snr_v``, ``snr_w``) or Remtech (``beam_snr`` per beam and
        profile, raw scale; meaning ``profile_snr_below_threshold``).
    descriptor : str or InstrumentDescriptor, optional
        Thresholds: ``qc.snr_min_db`` (ASC ``.sdr``), ``qc.snr_min`` (MiniSoDAR, Remtech),
        Remtech's ``qc.tilted_beams`` / ``qc.vertical_beam``. Default: the dataset's
        ``instrument`` attribute.
    threshold : float, optional
        Overrides the descriptor. ASC ``.sdr`` without either uses the header ``SCL`` of each
        record (``snr_threshold``).

    Returns
    -------
    xarray.Dataset
    """
    desc = descriptor_of(ds, descriptor)
    if "signal_to_noise_ratio" in ds and "beam" in ds["signal_to_noise_ratio"].dims:
        limit = threshold if threshold is not None else _qc_value(desc, "snr_min_db")
        used = {"fail_snr_min": None if limit is None else float(limit)}
        if limit is not None:
            level: xr.DataArray | float = float(limit)
            source = f"{float(limit):g} dB"
        elif "snr_threshold" in ds:
            level, source = ds["snr_threshold"], "the header SCL of each record"
        else:
            out = ds.copy()
            add_note(out, "snr_test not run: no threshold given and no header SCL")
            return out
        snr = ds["signal_to_noise_ratio"]
        below = snr < level
        zenith = ds["beam_zenith"] if "beam_zenith" in ds.coords else None
        tilted = zenith > 0 if zenith is not None else xr.DataArray(ds["beam"] != ds["beam"][-1])
        out = flag(
            ds,
            HORIZONTAL_WIND,
            "snr_below_threshold",
            (below & tilted).any("beam"),
            f"SNR (dB) of a tilted beam below {source}",
            used,
        )
        return flag(
            out,
            _VERTICAL,
            "snr_below_threshold",
            (below & ~tilted).any("beam"),
            f"SNR (dB) of the vertical beam below {source}",
            used,
        )
    if "snr_u" in ds or "snr_w" in ds:
        limit = threshold if threshold is not None else _qc_value(desc, "snr_min")
        if limit is None:
            out = ds.copy()
            add_note(out, "snr_test not run: no threshold given and no qc.snr_min")
            return out
        text = f"SNR as reported below {float(limit):g}"
        used = {"fail_snr_min": float(limit)}
        out = ds
        if "snr_u" in ds and "snr_v" in ds:
            low = (ds["snr_u"] < limit) | (ds["snr_v"] < limit)
            text_h = text + " (SNRU or SNRV)"
            out = flag(out, HORIZONTAL_WIND, "snr_below_threshold", low, text_h, used)
        if "snr_w" in ds:
            low = ds["snr_w"] < limit
            out = flag(out, _VERTICAL, "snr_below_threshold", low, text + " (SNRW)", used)
        return out
    if "beam_snr" in ds:
        return _profile_test(
            ds, desc, "beam_snr", "snr_min", "profile_snr_below_threshold", threshold
        )
    out = ds.copy()
    add_note(out, "snr_test not run: the dataset has no SNR variable")
    return out


def validations_test(
    ds: xr.Dataset,
    descriptor: str | InstrumentDescriptor | None = None,
    *,
    threshold: float | None = None,
) -> xr.Dataset:
    """Flag Remtech profiles with too few validations (``few_validations``, VALn).

    Parameters are as for :func:`snr_test` (descriptor key ``qc.val_min``).
    """
    desc = descriptor_of(ds, descriptor)
    if "validations" not in ds:
        out = ds.copy()
        add_note(out, "validations_test not run: the dataset has no validations variable")
        return out
    return _profile_test(ds, desc, "validations", "val_min", "few_validations", threshold)


def _profile_test(
    ds: xr.Dataset,
    desc: InstrumentDescriptor | None,
    source: str,
    key: str,
    meaning: str,
    threshold: float | None,
) -> xr.Dataset:
    limit = threshold if threshold is not None else _qc_value(desc, key)
    if limit is None:
        out = ds.copy()
        add_note(out, f"{meaning} test not run: no threshold given and no qc.{key}")
        return out
    vertical = _qc_value(desc, "vertical_beam")
    groups = (
        (HORIZONTAL_WIND, _qc_value(desc, "tilted_beams"), "tilted"),
        (_VERTICAL, [vertical] if vertical is not None else None, "vertical"),
    )
    out = ds
    for variables, wanted, role in groups:
        beams = _beams(ds, wanted, source)
        if not beams:
            continue
        low = (ds[source].sel(beam=beams) < float(limit)).any("beam")
        text = (
            f"{source} of beam(s) {' '.join(map(str, beams))} ({role}) below "
            f"{float(limit):g}; applies to the whole profile"
        )
        out = flag(out, variables, meaning, low, text, {PROFILE_THRESHOLDS[meaning]: float(limit)})
    return out


def fill_value_test(
    ds: xr.Dataset,
    variables: Iterable[str] | None = None,
    fill_values: Sequence[float] | None = None,
    descriptor: str | InstrumentDescriptor | None = None,
) -> xr.Dataset:
    """Flag values equal to a fill value (``fill_value``): fills a reader did not decode.

    Parameters
    ----------
    ds : xarray.Dataset
    variables : iterable of str, optional
        Default: the horizontal and vertical wind variables present.
    fill_values : sequence of float, optional
        Default: the descriptor's ``reader.fill_values`` / ``fill_value`` /
        ``padding_values``, plus each variable's ``_FillValue`` and ``missing_value``
        (attributes or encoding).
    descriptor : optional
        As for :func:`snr_test`.

    Returns
    -------
    xarray.Dataset
    """
    names = [v for v in (variables or (*HORIZONTAL_WIND, *_VERTICAL)) if v in ds]
    base: list[float] = list(fill_values or [])
    if fill_values is None:
        desc = descriptor_of(ds, descriptor)
        if desc is not None:
            for key in ("fill_values", "fill_value", "padding_values"):
                value = desc.reader.get(key)
                if value is not None:
                    base.extend(np.atleast_1d(np.asarray(value, dtype=np.float64)).tolist())
    out = ds
    for name in names:
        fills = list(base)
        for source in (ds[name].attrs, ds[name].encoding):
            for key in ("_FillValue", "missing_value"):
                if source.get(key) is not None:
                    fills.extend(np.atleast_1d(np.asarray(source[key], np.float64)).tolist())
        fills = [f for f in fills if np.isfinite(f)]
        if not fills:
            continue
        values = ds[name]
        # |x - f| <= atol is numpy.isclose(x, f, rtol=0, atol) for finite f, and stays lazy
        mask = reduce_or(abs(values - f) <= 1e-9 * max(1.0, abs(f)) for f in fills)
        text = "value equals a fill value (" + ", ".join(f"{f:g}" for f in sorted(set(fills))) + ")"
        out = flag(out, [name], "fill_value", mask, text)
    return out


def reduce_or(masks: Iterable[Any]) -> Any:
    """OR of boolean arrays."""
    result = None
    for m in masks:
        result = m if result is None else result | m
    return result


def range_test(
    ds: xr.Dataset,
    limits: Mapping[str, tuple[float | None, float | None]] | None = None,
) -> xr.Dataset:
    """Flag values outside their valid range (``outside_valid_range``).

    Parameters
    ----------
    ds : xarray.Dataset
    limits : mapping, optional
        ``variable -> (min, max)`` (None for an open side). Variables not given use their
        ``valid_range`` / ``valid_min`` / ``valid_max`` attributes, or the physical limits of
        :data:`PHYSICAL_LIMITS` (speed >= 0, direction in [0, 360]).

    Returns
    -------
    xarray.Dataset
    """
    chosen: dict[str, tuple[float | None, float | None]] = dict(limits or {})
    for name in (*HORIZONTAL_WIND, *_VERTICAL):
        if name in ds and name not in chosen:
            attrs = ds[name].attrs
            if "valid_range" in attrs:
                lo, hi = np.asarray(attrs["valid_range"], dtype=np.float64)[:2]
                chosen[name] = (float(lo), float(hi))
            elif "valid_min" in attrs or "valid_max" in attrs:
                chosen[name] = (attrs.get("valid_min"), attrs.get("valid_max"))
            elif name in PHYSICAL_LIMITS:
                chosen[name] = PHYSICAL_LIMITS[name]
    out = ds
    for name, (lo, hi) in chosen.items():
        if name not in ds:
            raise ConfigError(f"range_test: no variable {name!r} in the dataset")
        values = ds[name]
        mask = xr.zeros_like(values, dtype=bool)
        if lo is not None:
            mask = mask | (values < float(lo))
        if hi is not None:
            mask = mask | (values > float(hi))
        lo_text = "-inf" if lo is None else f"{float(lo):g}"
        hi_text = "inf" if hi is None else f"{float(hi):g}"
        limits = {"fail_min": lo, "fail_max": hi}
        text = f"outside [{lo_text}, {hi_text}]"
        out = flag(out, [name], "outside_valid_range", mask, text, limits)
    return out


def _status_not_ok(status: np.ndarray, ok: Sequence[str]) -> np.ndarray:
    text = np.asarray(status).astype(str)
    return ~np.isin(text, ok) & (text != "")


def gill_status_test(
    ds: xr.Dataset,
    ok_statuses: Sequence[str] | None = None,
    descriptor: str | InstrumentDescriptor | None = None,
) -> xr.Dataset:
    """Flag Gill WindSonic records whose status code is not OK (``sensor_status_not_ok``).

    Parameters
    ----------
    ds : xarray.Dataset
        With ``sensor_status`` (the code as transmitted, e.g. ``"00"``, ``"04"``, ``"A"``).
    ok_statuses : sequence of str, optional
        Default: the descriptor's ``qc.ok_statuses`` (``00`` and ``A`` in the shipped one).
        Codes (Gill manual 11.5): 01/02 axis failed, 04 both axes (too few samples), 08/09
        memory checksums, 10 maximum gain, NMEA ``V`` void.
    descriptor : optional
        As for :func:`snr_test`.

    Returns
    -------
    xarray.Dataset
    """
    if "sensor_status" not in ds:
        raise ConfigError("gill_status_test needs a sensor_status variable (a Gill dataset)")
    if ok_statuses is None:
        desc = descriptor_of(ds, descriptor)
        ok_statuses = (_qc_value(desc, "ok_statuses") if desc is not None else None) or [
            "00",
            "A",
        ]
    ok = [str(s) for s in ok_statuses]
    bad = xr.apply_ufunc(
        _status_not_ok,
        ds["sensor_status"],
        kwargs={"ok": ok},
        dask="parallelized",  # dask's astype(str) would cut codes to the first chunk's width
        output_dtypes=[bool],
    )
    text = f"status code other than the OK codes ({', '.join(ok)})"
    return flag(ds, [*HORIZONTAL_WIND, "u_gill", "v_gill"], "sensor_status_not_ok", bad, text)
