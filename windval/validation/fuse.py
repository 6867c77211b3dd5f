"""Every instrument and flight on one time grid and one height grid (``windval.fuse``).

Each source is block-averaged on the UTC-aligned grid of
:func:`~windval.validation.averages.block_average`, then put on the common heights:

* a profiler (``height`` dimension) by **nearest gate**: a grid height takes the values of the
  source's nearest gate when that gate is closer than half the source's median gate spacing
  (or within ``height_tolerance`` when given); otherwise it is empty. No interpolation
  between gates: every value on the grid is one the instrument measured (averaged in time).
* a point sensor (sonic) at its measurement height (``measurement_height_agl_m`` or a scalar
  ``height``), and a UAS track block by block at the block's mean height, each on the
  nearest grid height within ``height_tolerance`` (default 5 m).

The result has dimensions ``(source, time, height)``; ``source_height`` says which gate or
mean height each value came from. QC is carried through: ``flagged_sample_count`` counts the
samples each input test flagged in every block, and the ``qc_*`` variables have one bit per
input test (set when the block had flagged samples) plus ``insufficient_coverage``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr

from windval import contract
from windval.errors import ConfigError, DataError
from windval.validation.averages import (
    COVERAGE_FLAG,
    DEFAULT_MIN_COVERAGE,
    WIND_VARIABLES,
    block_average,
    parse_period,
    track_variable,
)
from windval.validation.compare import POINT_TOLERANCE_M, point_height

__all__ = ["fuse"]

#: Variables of a block average carried onto the fused grid.
_CARRIED = (
    *WIND_VARIABLES,
    "eastward_wind_standard_error",
    "northward_wind_standard_error",
    "n_samples",
    "sample_coverage",
)


#: Largest fused grid (source x time x height cells) before fuse refuses (a dating mistake).
_MAX_CELLS = 50_000_000


def _name_of(ds: xr.Dataset, i: int) -> str:
    for key in ("instrument", "windval_instrument", "aircraft"):
        if ds.attrs.get(key):
            return str(ds.attrs[key])
    return f"source{i + 1}"


def _named(
    datasets: Mapping[str, xr.Dataset] | Sequence[xr.Dataset],
) -> dict[str, xr.Dataset]:
    if isinstance(datasets, Mapping):
        return {str(k): v for k, v in datasets.items()}
    out: dict[str, xr.Dataset] = {}
    for i, ds in enumerate(datasets):
        name = _name_of(ds, i)
        if name in out:
            name = f"{name}-{i + 1}"
        out[name] = ds
    return out


def _default_heights(sources: Mapping[str, xr.Dataset]) -> np.ndarray:
    found: list[float] = []
    for ds in sources.values():
        if "height" in ds.dims:
            found.extend(np.asarray(ds["height"].values, dtype=np.float64).tolist())
        else:
            h = point_height(ds)
            if h is not None:
                found.append(h)
    if not found:
        raise ConfigError(
            "no source has a known height (no profiler gates, no measurement height): "
            "give the grid heights"
        )
    return np.unique(np.round(np.asarray(found), 3))


def _gate_index(
    gates: np.ndarray, grid: np.ndarray, tolerance: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest gate for each grid height, and whether it counts."""
    nearest = np.argmin(np.abs(gates[None, :] - grid[:, None]), axis=1)
    distance = np.abs(gates[nearest] - grid)
    if tolerance is None:
        steps = np.diff(np.sort(gates))
        half = float(np.median(steps)) / 2 if steps.size else POINT_TOLERANCE_M
        ok = distance < half - 1e-9
    else:
        ok = distance <= tolerance + 1e-9
    return nearest, ok


def _on_grid(
    blocks: xr.Dataset, grid: np.ndarray, tolerance: float | None, fixed_height: float | None
) -> xr.Dataset:
    """Block averages of one source on the grid heights (numpy; blocks are small)."""
    names = [n for n in _CARRIED if n in blocks]
    nt, nz = blocks.sizes["time"], grid.size
    out: dict[str, np.ndarray] = {}
    source_height = np.full((nt, nz), np.nan)
    counts = blocks["flagged_sample_count"].values if "flagged_sample_count" in blocks else None
    if "height" in blocks.dims:
        gates = np.asarray(blocks["height"].values, dtype=np.float64)
        nearest, ok = _gate_index(gates, grid, tolerance)
        order = [d for d in ("time", "height") if d in blocks.dims]
        for name in names:
            values = blocks[name].transpose(*order).values[:, nearest].astype(np.float64)
            values[:, ~ok] = 0.0 if name in ("n_samples", "sample_coverage") else np.nan
            out[name] = values
        source_height[:, ok] = gates[nearest[ok]]
        if counts is not None:
            c = blocks["flagged_sample_count"].transpose("qc_test", "time", "height").values
            counts = c[:, :, nearest] * ok[None, None, :]
    else:
        tol = POINT_TOLERANCE_M if tolerance is None else tolerance
        if fixed_height is not None:
            heights = np.full(nt, fixed_height)
        elif track_variable(blocks, "height") is not None:
            heights = np.asarray(blocks["height"].values, dtype=np.float64)
        else:
            raise DataError("a source without gates has no known height: set its height")
        finite = np.isfinite(heights)
        idx = np.argmin(np.abs(np.where(finite, heights, np.inf)[:, None] - grid[None, :]), axis=1)
        hit = finite & (np.abs(grid[idx] - np.where(finite, heights, np.inf)) <= tol + 1e-9)
        rows = np.flatnonzero(hit)
        for name in names:
            values = np.full((nt, nz), 0.0 if name in ("n_samples", "sample_coverage") else np.nan)
            values[rows, idx[rows]] = blocks[name].values[rows]
            out[name] = values
        source_height[rows, idx[rows]] = heights[rows]
        if counts is not None:
            c = np.zeros((counts.shape[0], nt, nz))
            c[:, rows, idx[rows]] = counts[:, rows]
            counts = c
    data = {
        name: xr.Variable(("time", "height"), values, attrs=dict(blocks[name].attrs))
        for name, values in out.items()
    }
    for name in data:
        data[name].attrs.pop("ancillary_variables", None)
    data["source_height"] = xr.Variable(
        ("time", "height"), source_height, contract.cf_attrs("source_height")
    )
    coords = {"time": blocks["time"].values, "height": grid}
    if counts is not None:
        for meaning, c in zip(blocks["qc_test_meaning"].values, counts, strict=True):
            data[f"_count_{meaning}"] = xr.Variable(("time", "height"), c.astype(np.float64))
    return xr.Dataset(data, coords=coords)


def _position(ds: xr.Dataset, blocks: xr.Dataset) -> tuple[float, float]:
    """A source's position: the station's (scalar coordinates) or a track's median, else NaN."""
    out = []
    for name in ("latitude", "longitude"):
        value = np.nan
        if name in ds.coords and ds[name].ndim == 0:
            value = float(ds[name].values)
        elif name in blocks.coords and blocks[name].dims == ("time",):
            finite = blocks[name].values[np.isfinite(blocks[name].values)]
            value = float(np.median(finite)) if finite.size else np.nan
        out.append(value)
    return out[0], out[1]


def _descriptions(blocks: Mapping[str, xr.Dataset]) -> dict[str, str]:
    out: dict[str, str] = {}
    for b in blocks.values():
        if "qc_wind_speed" not in b:
            continue
        attrs = b["qc_wind_speed"].attrs
        texts = [p.strip() for p in str(attrs.get("flag_descriptions", "")).split("|")]
        for i, meaning in enumerate(str(attrs.get("flag_meanings", "")).split()):
            out.setdefault(meaning, texts[i] if i < len(texts) else meaning)
    return out


def fuse(
    datasets: Mapping[str, xr.Dataset] | Sequence[xr.Dataset],
    period: str | float = "300s",
    heights: Sequence[float] | np.ndarray | None = None,
    *,
    height_tolerance: float | None = None,
    min_coverage: float = DEFAULT_MIN_COVERAGE,
    exclude_flagged: bool = True,
    source_heights: Mapping[str, float] | None = None,
) -> xr.Dataset:
    """Put wind from several instruments and flights on one time and height grid.

    Parameters
    ----------
    datasets : mapping or sequence of xarray.Dataset
        ``name -> dataset`` (or a list, named by their ``instrument`` attribute): sonic,
        SoDAR, UAS wind estimates; numpy- or dask-backed.
    period : str or float
        Block length (``"300s"``); blocks are aligned to 00:00 UTC.
    heights : sequence of float, optional
        Grid heights [m above ground]; default: the union of all gates and point heights.
    height_tolerance : float, optional
        See the module docstring.
    min_coverage : float
        Minimum coverage of a block (see :func:`~windval.validation.averages.block_average`).
    exclude_flagged : bool
        Leave flagged samples out of the means.
    source_heights : mapping, optional
        ``name -> height`` for point sensors whose files do not say their height.

    Returns
    -------
    xarray.Dataset
        Dimensions ``(source, time, height)`` (and ``qc_test`` for ``flagged_sample_count``);
        ``featureType = timeSeriesProfile``; the wind variables of
        :func:`~windval.validation.averages.block_average`, ``n_samples``,
        ``sample_coverage``, ``source_height`` and ``qc_*``.

    Examples
    --------
    >>> import windval
    >>> fused = windval.fuse({"SA": sonic, "SR-SoDAR": sr, "LR-SoDAR": lr},  # doctest: +SKIP
    ...                      period="300s", heights=[10, 30, 70, 110])
    >>> fused["wind_speed"].sel(source="SR-SoDAR", height=30)  # doctest: +SKIP
    """
    sources = _named(datasets)
    if not sources:
        raise ConfigError("fuse needs at least one dataset")
    step = parse_period(period)
    grid = (
        _default_heights(sources)
        if heights is None
        else np.asarray(sorted(float(h) for h in heights), dtype=np.float64)
    )
    fixed = dict(source_heights or {})
    blocks = {
        name: block_average(ds, step, min_coverage=min_coverage, exclude_flagged=exclude_flagged)
        for name, ds in sources.items()
    }
    placed = []
    for name, b in blocks.items():
        b = b.compute()
        height = fixed.get(name, point_height(sources[name]) if "height" not in b.dims else None)
        placed.append(_on_grid(b, grid, height_tolerance, height))
    start = min(p["time"].values[0] for p in placed)
    end = max(p["time"].values[-1] for p in placed)
    n_times = int((end - start) // step) + 1
    if n_times * grid.size * len(placed) > _MAX_CELLS:
        raise DataError(
            f"the sources span {(end - start) / np.timedelta64(1, 'D'):.0f} days: "
            f"{n_times} blocks of {period} on {grid.size} heights is too large a grid; "
            "fuse sources of one campaign (check their dates and UTC offsets)"
        )
    times = np.arange(start, end + step, step).astype("datetime64[ns]")
    placed = [p.reindex(time=times) for p in placed]
    meanings = sorted(
        {
            str(k)[len("_count_") :]
            for p in placed
            for k in p.data_vars
            if str(k).startswith("_count_")
        }
    )
    for i, p in enumerate(placed):
        for name in ("n_samples", "sample_coverage"):
            if name in p:
                p[name] = p[name].fillna(0.0)
        counts = [
            p[f"_count_{m}"].fillna(0.0) if f"_count_{m}" in p else xr.zeros_like(p["n_samples"])
            for m in meanings
        ]
        p = p.drop_vars([k for k in p.data_vars if str(k).startswith("_count_")])
        if meanings:
            p["flagged_sample_count"] = xr.concat(counts, dim="qc_test")
        placed[i] = p
    fused = xr.concat(
        placed,
        dim="source",
        join="outer",
        data_vars="all",
        coords="minimal",
        compat="override",
        combine_attrs="override",
    )
    fused["n_samples"] = fused["n_samples"].fillna(0).astype(np.int32)
    if meanings:
        fused["flagged_sample_count"] = (
            fused["flagged_sample_count"].fillna(0).astype(np.int32)
        ).assign_attrs(contract.cf_attrs("flagged_sample_count"))
        fused = fused.transpose("source", "qc_test", "time", "height", ...)
    else:
        fused = fused.transpose("source", "time", "height", ...)
    descriptions = _descriptions(blocks)
    enough = fused["sample_coverage"] >= float(min_coverage) - 1e-9
    tests = {
        COVERAGE_FLAG: (
            (~enough).values,
            descriptions.get(
                COVERAGE_FLAG, "valid samples cover less of the block than the minimum coverage"
            ),
            {"fail_coverage_min": float(min_coverage)},
        )
    }
    if meanings:
        for i, meaning in enumerate(meanings):
            tests[meaning] = (
                (fused["flagged_sample_count"].isel(qc_test=i, drop=True) > 0)
                .transpose("source", "time", "height")
                .values,
                descriptions.get(str(meaning), str(meaning)),
            )
    for name in WIND_VARIABLES:
        if name in fused:
            fused[name] = fused[name].transpose("source", "time", "height")
            contract.add_qc(fused, name, tests)
    seconds = float(step / np.timedelta64(1, "s"))
    fused = fused.assign_coords(
        source_name=xr.Variable(
            "source", np.array(list(blocks), dtype=object), contract.cf_attrs("source_name")
        ),
        time=contract.time_coord(
            times,
            bounds="time_bounds",
            comment=f"start of the averaging block; blocks are [start, start + {seconds:g} s), "
            "aligned to multiples of the period since 00:00 UTC",
        ),
        height=contract.height_coord(grid),
    )
    fused["time_bounds"] = xr.Variable(
        ("time", "nv"), np.stack([times, times + step], axis=1).astype("datetime64[ns]")
    )
    fused = fused.set_xindex("source_name")
    if meanings:
        fused = fused.assign_coords(
            qc_test_meaning=xr.Variable(
                "qc_test", np.array(meanings, dtype=object), contract.cf_attrs("qc_test_meaning")
            )
        ).set_xindex("qc_test_meaning")
    lat, lon = zip(*(_position(sources[n], blocks[n]) for n in blocks), strict=True)
    fused = fused.assign_coords(
        latitude=xr.Variable("source", np.array(lat), contract.cf_attrs("latitude")),
        longitude=xr.Variable("source", np.array(lon), contract.cf_attrs("longitude")),
    )
    raw = [str(ds.attrs.get("raw_files", "")) for ds in sources.values()]
    fused.attrs = contract.global_attrs(
        title="wind of several instruments on one time and height grid (windval.fuse)",
        source="; ".join(f"{n}: {ds.attrs.get('source', 'unknown')}" for n, ds in sources.items()),
        raw_files=[r for r in raw if r],
        history=f"fuse(period={seconds:g} s, heights={len(grid)} levels, "
        f"min_coverage={float(min_coverage):g}, sources={', '.join(blocks)})",
        featureType="timeSeriesProfile",
        averaging_period_s=seconds,
        minimum_coverage=float(min_coverage),
        comment="profilers by nearest gate (closer than half their gate spacing), point "
        "sensors and UAS blocks at the nearest grid height; source_height gives the height "
        "each value came from",
    )
    return fused
