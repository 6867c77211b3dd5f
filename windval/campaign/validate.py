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
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from windval import contract
from windval.api import open_dataset
from windval.campaign.figures import figure_bytes, hover_figure, truth_figure
from windval.campaign.plan import FlightPlan, Plan, local_time
from windval.campaign.products import clean_json, config_hash
from windval.campaign.schema import ComparisonEntry
from windval.campaign.tasks import Job, Layout
from windval.errors import DataError
from windval.io.atomic import write_bytes, write_text
from windval.io.netcdf import to_netcdf
from windval.validation.averages import block_average, profile_average, track_variable
from windval.validation.compare import compare, point_height
from windval.validation.figures import comparison_figure, profile_figure, snr_noise_figure
from windval.validation.fuse import fuse
from windval.validation.metrics import (
    ROW_KEYS,
    Comparison,
    absolute_value_average,
    summary,
    wrap_direction,
)
from windval.validation.windows import comparison_windows, profile_comparison, window_means

__all__ = [
    "validation_jobs",
    "speed_only",
    "profile_differences",
]

#: Heights of the reliability tables and figures when the comparisons give none [m].
RELIABILITY_HEIGHTS = (30.0, 70.0, 110.0)


_clean = clean_json


def _open(path: str | os.PathLike[str]) -> xr.Dataset:
    return open_dataset(path).load()


def _between(ds: xr.Dataset, start: Any, end: Any) -> xr.Dataset:
    t = ds["time"].values
    keep = np.flatnonzero((t >= np.datetime64(start, "ns")) & (t < np.datetime64(end, "ns")))
    return ds.isel(time=keep)


def _span_of(ds: xr.Dataset, prefix: str) -> tuple[np.datetime64, np.datetime64]:
    return (
        np.datetime64(str(ds.attrs[f"{prefix}_start"]).rstrip("Z"), "ns"),
        np.datetime64(str(ds.attrs[f"{prefix}_end"]).rstrip("Z"), "ns"),
    )


def speed_only(ds: xr.Dataset) -> xr.Dataset:
    """A speed-only wind dataset for comparisons whose candidate has no direction.

    The tilt method without a heading gives speed but no direction; the paper's metrics need
    the vector mean. With the direction set to one constant (0 degree, and every component
    dropped), the vector mean's speed *is* the scalar mean of the speeds, so
    :func:`~windval.validation.compare.compare` then compares block means of speed; both
    sides must be made speed-only, and the direction results are meaningless (left out).

    Examples
    --------
    >>> t = np.array(["2020-01-01T00:00", "2020-01-01T00:00:01"], "datetime64[ns]")
    >>> ds = xr.Dataset({"wind_speed": ("time", [1.0, 3.0])}, coords={"time": t})
    >>> ds["wind_speed"].attrs["standard_name"] = "wind_speed"
    >>> speed_only(ds)["wind_from_direction"].values.tolist()
    [0.0, 0.0]
    """
    out = ds.drop_vars(
        [v for v in ("eastward_wind", "northward_wind", "qc_eastward_wind", "qc_northward_wind")]
        + [v for v in ds.data_vars if str(v).startswith(("eastward_wind_", "northward_wind_"))],
        errors="ignore",
    )
    speed = contract.by_standard_name(out, "wind_speed")
    direction = xr.zeros_like(speed).assign_attrs(contract.cf_attrs("wind_from_direction"))
    for name in list(out.data_vars):
        if out[name].attrs.get("standard_name") == "wind_from_direction":
            out = out.drop_vars(name)
    out = out.drop_vars("qc_wind_from_direction", errors="ignore")
    out["wind_from_direction"] = direction
    return out


def _has_direction(ds: xr.Dataset) -> bool:
    if "eastward_wind" in ds and bool(np.isfinite(ds["eastward_wind"].values).any()):
        return True
    d = ds.get("wind_from_direction")
    return d is not None and bool(np.isfinite(d.values).any())


def _row(c: Comparison, **extra: Any) -> dict[str, Any]:
    name = extra.pop("name")
    return {"name": name, **_clean(c.to_dict()), **_clean(extra)}


def _num(x: Any, digits: int) -> Any:
    x = _clean(x)
    return None if x is None else round(float(x), digits)


class _Part:
    """What a validation job writes: rows, tables, figures (see the module documentation)."""

    def __init__(self, job: Job, section: str) -> None:
        self.job = job
        self.data: dict[str, Any] = {
            "key": job.key,
            "section": section,
            "comparisons": [],
            "truth": [],
            "tables": {},
            "figures": [],
            "notes": [],
        }
        self.outputs: list[str] = []

    def figure(self, fig: Any, stem: str, caption: str) -> None:
        out = self.job.plan.campaign.outputs
        if not out.figures:
            return
        path = self.job.layout.figures / f"{stem}.{out.figure_format}"
        write_bytes(path, figure_bytes(fig, out.figure_format, out.dpi))
        self.outputs.append(str(path))
        self.data["figures"].append({"file": path.name, "caption": caption})

    def table(self, name: str, title: str, columns: Sequence[str], rows: list[list[Any]]) -> None:
        self.data["tables"][name] = {"title": title, "columns": list(columns), "rows": rows}

    def write(self) -> tuple[list[str], dict[str, Any]]:
        self.data["notes"] = list(dict.fromkeys(self.data["notes"]))
        path = self.job.layout.parts / f"{self.job.key.replace('/', '_')}.json"
        write_text(path, json.dumps(self.data, indent=1, default=str) + "\n")
        return [str(path), *self.outputs], {"rows": len(self.data["comparisons"])}


# --------------------------------------------------------------------------- series


def _local_window(plan: Plan, comp: ComparisonEntry) -> tuple[np.datetime64, np.datetime64] | None:
    if comp.window is None:
        return None
    c = plan.campaign
    return local_time(c, c.date, comp.window.start), local_time(c, c.date, comp.window.end)


def _paper_row(sensor: str, height: Any, c: Comparison, which: str) -> list[Any]:
    first = which == "reference"
    mean_s = c.reference_mean_speed if first else c.candidate_mean_speed
    mean_d = c.reference_mean_direction if first else c.candidate_mean_direction
    return [
        sensor,
        height,
        _num(mean_s, 2),
        _num(c.speed_mbe, 2) if first else None,
        _num(c.speed_rmse, 2) if first else None,
        _num(mean_d, 1),
        _num(c.direction_mbe, 1) if first else None,
        _num(c.direction_rmse, 1) if first else None,
        c.n if first else None,
    ]


_PAPER_COLUMNS = (
    "sensor",
    "height_m",
    "speed_mean_m_s",
    "speed_mbe_m_s",
    "speed_rmse_m_s",
    "direction_mean_deg",
    "direction_mbe_deg",
    "direction_rmse_deg",
    "n_blocks",
)


def _series(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    comp = plan.campaign.comparison(job.params["comparison"])
    part = _Part(job, "series")
    assert comp.candidate is not None
    cand = _open(layout.instrument(comp.candidate))
    span = _local_window(plan, comp)
    if span is not None:
        cand = _between(cand, *span)
    rows: list[list[Any]] = []
    for ref_name in comp.references:
        ref = _open(layout.instrument(ref_name))
        if span is not None:
            ref = _between(ref, *span)
        scalar = not (_has_direction(ref) and _has_direction(cand))
        r, k = (speed_only(ref), speed_only(cand)) if scalar else (ref, cand)
        for h in comp.heights or [None]:
            c = compare(
                r,
                k,
                comp.period,
                height=h,
                min_coverage=comp.min_coverage,
                min_speed=comp.min_speed,
                names=(ref_name, comp.candidate),
            )
            at = f"@{h:g}m" if h is not None else ""
            if scalar:
                c.direction_mbe = c.direction_rmse = math.nan
                c.reference_mean_direction = c.candidate_mean_direction = math.nan
                c.notes.append("speed only: block means of speed (no direction in a series)")
            part.data["comparisons"].append(
                _row(
                    c,
                    name=f"{comp.name}/{ref_name}{at}",
                    comparison=comp.name,
                    kind="series",
                    speed_only=scalar,
                )
            )
            height = None if h is None else float(h)
            rows.append(_paper_row(ref_name, height, c, "reference"))
            rows.append(_paper_row(comp.candidate, height, c, "candidate"))
            if c.n:
                fig = comparison_figure(c)
                part.figure(
                    fig,
                    f"{comp.name}_{ref_name}{at.replace('@', '_')}",
                    f"{comp.title or comp.name}: {comp.candidate} against {ref_name}"
                    + (f" at {h:g} m" if h is not None else "")
                    + f", {c.period_s:g}-s blocks (time series and differences)",
                )
    part.table(comp.name, comp.title or comp.name, _PAPER_COLUMNS, rows)
    return part.write()


# --------------------------------------------------------------------------- hovers


def _flights(plan: Plan, comp: ComparisonEntry) -> list[FlightPlan]:
    wanted = comp.flights
    return [f for f in plan.flights if f.kind == comp.kind and (wanted is None or f.name in wanted)]


def _models(plan: Plan) -> list[str]:
    return list(plan.campaign.estimation.models)


def _estimate(layout: Layout, flight: str, model: str) -> xr.Dataset:
    return _open(layout.estimate(flight, model))


def _blocks_view(c: Comparison, which: str) -> xr.Dataset:
    b = c.blocks
    out = xr.Dataset(
        {
            "wind_speed": b[f"wind_speed_{which}"],
            "wind_from_direction": b[f"wind_from_direction_{which}"],
        }
    )
    out.attrs["averaging_period_s"] = c.period_s
    return out


def _hover(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    comp = plan.campaign.comparison(job.params["comparison"])
    part = _Part(job, "hover")
    refs = {name: _open(layout.instrument(name)) for name in comp.references}
    flights = _flights(plan, comp)
    table_rows: list[list[Any]] = []
    columns = ["model", "flight", "flight_time", "height_m", "block_start_utc"]
    columns += [f"speed_bias_{r}_m_s" for r in refs] + [f"direction_bias_{r}_deg" for r in refs]
    for model in _models(plan):
        biases: dict[str, dict[str, list[float]]] = {r: {"s": [], "d": []} for r in refs}
        pooled: dict[str, list[Comparison]] = {r: [] for r in refs}
        for f in flights:
            est = _between(_estimate(layout, f.name, model), f.start, f.end)
            height = comp.heights[0] if comp.heights else f.height_m
            per_block: dict[str, dict[np.datetime64, tuple[float, float]]] = {}
            blocks_fig: dict[str, xr.Dataset] = {}
            for ref_name, ref in refs.items():
                scalar = not (_has_direction(ref) and _has_direction(est))
                r, k = (speed_only(ref), speed_only(est)) if scalar else (ref, est)
                c = compare(
                    _between(r, f.start - np.timedelta64(1, "h"), f.end + np.timedelta64(1, "h")),
                    k,
                    comp.period,
                    height=height,
                    min_coverage=comp.min_coverage,
                    min_speed=comp.min_speed,
                    names=(ref_name, f"{f.name}.{model}"),
                )
                if scalar:
                    c.direction_mbe = c.direction_rmse = math.nan
                    c.reference_mean_direction = c.candidate_mean_direction = math.nan
                    c.notes.append("speed only: the estimate has no direction")
                pooled[ref_name].append(c)
                b = c.blocks
                present = b["present"].values
                per_block[ref_name] = {
                    t: (float(ds_), math.nan if scalar else float(dd))
                    for t, ds_, dd, ok in zip(
                        b["time"].values,
                        b["wind_speed_difference"].values,
                        b["wind_from_direction_difference"].values,
                        present,
                        strict=True,
                    )
                    if ok
                }
                biases[ref_name]["s"] += [v[0] for v in per_block[ref_name].values()]
                biases[ref_name]["d"] += [
                    v[1] for v in per_block[ref_name].values() if math.isfinite(v[1])
                ]
                part.data["comparisons"].append(
                    _row(
                        c,
                        name=f"{comp.name}/{f.name}/{ref_name}/{model}",
                        comparison=comp.name,
                        kind="hover",
                        flight=f.name,
                        model=model,
                        speed_only=scalar,
                    )
                )
                blocks_fig[ref_name] = _blocks_view(c, "reference")
                blocks_fig[f"UAS {model}"] = _blocks_view(c, "candidate")
            times = sorted({t for d in per_block.values() for t in d})
            shown = height if track_variable(est, "height") is not None else None
            for t in times:
                row = [model, f.name, _clock_span(plan, f), shown, _iso(t)]
                row += [_num(per_block[r].get(t, (math.nan,))[0], 2) for r in refs]
                row += [_num(per_block[r].get(t, (0, math.nan))[1], 1) for r in refs]
                table_rows.append(row)
            if model == _models(plan)[0]:
                ests = {
                    m: _between(_estimate(layout, f.name, m), f.start, f.end) for m in _models(plan)
                }
                fig = hover_figure(
                    ests,
                    blocks_fig,
                    (f.start, f.end),
                    title=f"{f.name}: UAS at {height:g} m against "
                    + ", ".join(refs)
                    + f" ({_clock_span(plan, f)} local)",
                )
                part.figure(fig, f"{comp.name}_{f.name}", f"{f.name}: hover comparison")
        avg = [model, "absolute value average", "", None, ""]
        avg += [_num(absolute_value_average(biases[r]["s"]), 2) for r in refs]
        avg += [_num(absolute_value_average(biases[r]["d"]), 1) for r in refs]
        table_rows.append(avg)
        for ref_name in refs:
            cs = pooled[ref_name]
            n, s_mbe, s_rmse = summary(biases[ref_name]["s"])
            _, d_mbe, d_rmse = summary(biases[ref_name]["d"])
            part.data["comparisons"].append(
                {
                    "name": f"{comp.name}/all/{ref_name}/{model}",
                    "reference": ref_name,
                    "candidate": f"hovers.{model}",
                    "height_m": _clean(cs[0].height_m) if cs else None,
                    "period_s": comp.period_s,
                    "n": n,
                    "speed_mbe": _clean(s_mbe),
                    "speed_rmse": _clean(s_rmse),
                    "direction_mbe": _clean(d_mbe),
                    "direction_rmse": _clean(d_rmse),
                    "n_direction": len(biases[ref_name]["d"]),
                    "speed_absolute_value_average": _clean(
                        absolute_value_average(biases[ref_name]["s"])
                    ),
                    "direction_absolute_value_average": _clean(
                        absolute_value_average(biases[ref_name]["d"])
                    ),
                    "comparison": comp.name,
                    "kind": "hover",
                    "flight": None,
                    "model": model,
                    "flights": [f.name for f in flights],
                    "notes": ["every hover's blocks pooled; the paper's last row"],
                }
            )
    part.table(comp.name, comp.title or comp.name, columns, table_rows)
    return part.write()


def _iso(t: Any) -> str:
    return str(np.datetime_as_string(np.datetime64(t, "s"), unit="s")) + "Z"


def _clock_span(plan: Plan, f: FlightPlan) -> str:
    entry = next(e for e in plan.campaign.flights if e.name == f.name)
    return f"{entry.start}-{entry.end}" if entry.end else entry.start


# --------------------------------------------------------------------------- profiles


def profile_differences(profile: xr.Dataset, other: xr.Dataset) -> xr.Dataset:
    """Bin-by-bin differences of two profiles on the same bins (``profile`` minus ``other``).

    Parameters
    ----------
    profile, other : xarray.Dataset
        :func:`~windval.validation.averages.profile_average` outputs with the same bin size
        and origin.

    Returns
    -------
    xarray.Dataset
        On the common heights: ``wind_speed_difference`` (|V| of the vector means) and
        ``wind_from_direction_difference`` wrapped to [-180, 180).
    """
    a, b = xr.align(
        profile[["wind_speed", "wind_from_direction"]].reset_coords(drop=True),
        other[["wind_speed", "wind_from_direction"]].reset_coords(drop=True),
        join="inner",
    )
    return xr.Dataset(
        {
            "wind_speed_difference": a["wind_speed"] - b["wind_speed"],
            "wind_from_direction_difference": wrap_direction(
                a["wind_from_direction"] - b["wind_from_direction"]
            ),
        }
    )


def _climb(est: xr.Dataset) -> xr.Dataset:
    return _between(est, *_span_of(est, "climb"))


def _flight_spans(plan: Plan, layout: Layout) -> list[tuple[np.datetime64, np.datetime64]]:
    """Every flight's span (take-off to landing) from its estimate's attributes."""
    model = _models(plan)[0]
    spans = []
    for f in plan.flights:
        with xr.open_dataset(layout.estimate(f.name, model)) as ds:
            spans.append(_span_of(ds, "flight"))
    return spans


def _spans(job: Job) -> list[tuple[np.datetime64, np.datetime64]]:
    return [(np.datetime64(a, "ns"), np.datetime64(b, "ns")) for a, b in job.params["spans"]]


#: What the comparisons use of a SoDAR dataset (the rest only slows xarray down).
_WIND = ("eastward_wind", "northward_wind", "wind_speed", "wind_from_direction")


def _wind_only(ds: xr.Dataset) -> xr.Dataset:
    keep = [v for v in _WIND if v in ds] + [f"qc_{v}" for v in _WIND if f"qc_{v}" in ds]
    keep += [v for v in ("time_bounds",) if v in ds]
    return ds[keep]


def _diff_row(
    diff: xr.Dataset, name: str, reference: str, candidate: str, **extra: Any
) -> dict[str, Any]:
    n, s_mbe, s_rmse = summary(diff["wind_speed_difference"].values)
    n_d, d_mbe, d_rmse = summary(diff["wind_from_direction_difference"].values)
    return {
        "name": name,
        "reference": reference,
        "candidate": candidate,
        "height_m": None,
        "period_s": None,
        "n": n,
        "speed_mbe": _clean(s_mbe),
        "speed_rmse": _clean(s_rmse),
        "direction_mbe": _clean(d_mbe),
        "direction_rmse": _clean(d_rmse),
        "n_direction": n_d,
        **{k: _clean(v) for k, v in extra.items()},
    }


def _against_sodar_means(profile: xr.Dataset, diff: xr.Dataset) -> xr.Dataset:
    """``profile`` against the SoDAR means of ``diff`` (another model's profile comparison).

    The SoDAR's before/after means and the stationarity verdict do not depend on the model:
    every model's profile of one flight has the same height bins (one track), so the
    SoDAR is averaged once (:func:`~windval.validation.windows.profile_comparison`) and the
    other models are differenced against the same means.
    """
    if not np.array_equal(profile["height"].values, diff["height"].values):
        raise DataError("the models' profiles of one flight have different height bins")
    out = diff.drop_vars([c for c in diff.coords]).assign_coords(height=profile["height"])
    out["wind_speed_difference"].values = (
        profile["wind_speed"].values - diff["wind_speed_sodar"].values
    )
    out["wind_from_direction_difference"].values = wrap_direction(
        profile["wind_from_direction"].values - diff["wind_from_direction_sodar"].values
    )
    return out


def _profile(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    comp = plan.campaign.comparison(job.params["comparison"])
    f = plan.flight(job.params["flight"])
    part = _Part(job, "profile")
    spans = _spans(job)
    models = _models(plan)
    ests = {m: _estimate(layout, f.name, m) for m in models}
    span = _span_of(ests[models[0]], "flight")
    profiles = {m: profile_average(_climb(e), comp.bin_m) for m, e in ests.items()}
    thresholds = comp.stationarity.model_dump()
    by_height: list[list[Any]] = []
    table: list[list[Any]] = []
    bottom, top = f.heights_m
    for ref_name in comp.references:
        sodar = _wind_only(_open(layout.instrument(ref_name)))
        # the SoDAR at the profile's heights: the stationarity test and the figure there only
        sodar = sodar.sel(height=slice(bottom - comp.bin_m / 2, top + comp.bin_m / 2))
        windows = comparison_windows(
            sodar, span, before=comp.before, after=comp.after, flights=spans
        )
        verdict = None
        first_diff: xr.Dataset | None = None
        for model, prof in profiles.items():
            try:
                if first_diff is None:
                    first_diff, verdict = profile_comparison(
                        profiles[models[0]],
                        sodar,
                        span,
                        before=comp.before,
                        after=comp.after,
                        flights=spans,
                        **thresholds,
                    )
                assert verdict is not None
                diff = _against_sodar_means(prof, first_diff)
            except DataError as exc:
                part.data["notes"].append(f"{f.name} vs {ref_name}: {exc.message}")
                part.data["comparisons"].append(
                    {
                        **{k: None for k in ("name", *ROW_KEYS)},
                        "name": f"{comp.name}/{f.name}/{ref_name}/{model}",
                        "reference": ref_name,
                        "candidate": f"{f.name}.{model}",
                        "n": 0,
                        "comparison": comp.name,
                        "kind": "profile",
                        "flight": f.name,
                        "model": model,
                        "ascent_rate": f.ascent_rate,
                        "stationarity": "inconclusive",
                        "stationarity_reasons": [exc.message],
                    }
                )
                continue
            row = _diff_row(
                diff,
                f"{comp.name}/{f.name}/{ref_name}/{model}",
                ref_name,
                f"{f.name}.{model}",
                comparison=comp.name,
                kind="profile",
                flight=f.name,
                model=model,
                ascent_rate=f.ascent_rate,
                bin_m=comp.bin_m,
                stationarity=verdict.label,
            )
            row["stationarity_reasons"] = list(verdict.reasons)
            part.data["comparisons"].append(row)
            table.append(
                [
                    f.name,
                    f.ascent_rate,
                    ref_name,
                    model,
                    verdict.label,
                    row["n"],
                    _num(row["speed_mbe"], 2),
                    _num(row["speed_rmse"], 2),
                    _num(row["direction_mbe"], 1),
                    _num(row["direction_rmse"], 1),
                    "; ".join(verdict.reasons),
                ]
            )
            for h, ds_, dd, ss, sd in zip(
                diff["height"].values,
                diff["wind_speed_difference"].values,
                diff["wind_from_direction_difference"].values,
                diff["wind_speed_sodar"].values,
                diff["wind_from_direction_sodar"].values,
                strict=True,
            ):
                if math.isfinite(ss):
                    by_height.append(
                        [
                            f.name,
                            ref_name,
                            model,
                            float(h),
                            _num(float(prof["wind_speed"].sel(height=h)), 2),
                            _num(ss, 2),
                            _num(ds_, 2),
                            _num(float(prof["wind_from_direction"].sel(height=h)), 1),
                            _num(sd, 1),
                            _num(dd, 1),
                        ]
                    )
        if windows.sizes["time"]:
            means = window_means(windows)
            first = models[0]
            fig = profile_figure(
                profiles[first],
                means,
                one_second=block_average(_climb(ests[first]), "1s", min_coverage=0.0),
                verdict=verdict,
                title=f"{f.name} ({f.ascent_rate:g} m/s) against {ref_name}, UAS {first}",
            )
            ax_s, ax_d = fig.axes[:2]
            for i, m in enumerate(models[1:]):
                p = profiles[m]
                style = {"ls": ":", "marker": "x", "color": f"C{i + 5}"}
                ax_s.plot(p["wind_speed"].values, p["height"].values, **style, label=f"UAS {m}")
                ax_d.plot(p["wind_from_direction"].values, p["height"].values, **style)
            ax_s.legend(fontsize=7)
            part.figure(
                fig,
                f"{comp.name}_{f.name}_{ref_name}",
                f"{f.name}: UAS profile ({comp.bin_m:g}-m bins, 1-s points) and {ref_name} "
                f"before/after means; {verdict.label if verdict else 'no verdict'}",
            )
    part.table(
        f"{comp.name}/{f.name}",
        comp.title or comp.name,
        (
            "flight",
            "ascent_rate_m_s",
            "sodar",
            "model",
            "stationarity",
            "n_heights",
            "speed_mbe_m_s",
            "speed_rmse_m_s",
            "direction_mbe_deg",
            "direction_rmse_deg",
            "reasons",
        ),
        table,
    )
    part.table(
        f"{comp.name}_by_height/{f.name}",
        f"{comp.title or comp.name}, per height",
        (
            "flight",
            "sodar",
            "model",
            "height_m",
            "uas_speed_m_s",
            "sodar_speed_m_s",
            "speed_difference_m_s",
            "uas_direction_deg",
            "sodar_direction_deg",
            "direction_difference_deg",
        ),
        by_height,
    )
    return part.write()


# --------------------------------------------------------------------------- truth (twin)


def _truth(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    f = plan.flight(job.params["flight"])
    part = _Part(job, "truth")
    truth = _open(plan.truth / f"{Path(f.log).stem}.nc")
    models = _models(plan)
    ests = {m: _estimate(layout, f.name, m) for m in models}
    period = job.params["period"]
    rows: list[list[Any]] = []
    if f.kind == "hover":
        t_win = _between(truth, f.start, f.end)
        e_win = {m: _between(e, f.start, f.end) for m, e in ests.items()}
        for m, e in e_win.items():
            c = compare(
                t_win,
                e,
                period,
                height=f.height_m,
                names=("truth", f"{f.name}.{m}"),
            )
            row = _row(c, name=f.name, kind="hover", flight=f.name, model=m)
            part.data["truth"].append(row)
            rows.append(_truth_table_row(row, f))
        fig = truth_figure(t_win, e_win, title=f"{f.name}: UAS estimates against the twin's truth")
    else:
        span = _span_of(ests[models[0]], "climb")
        t_win = _between(truth, *span)
        e_win = {m: _between(e, *span) for m, e in ests.items()}
        bins = job.params["bin_m"]
        truth_profile = profile_average(t_win, bins)
        for m, e in e_win.items():
            diff = profile_differences(profile_average(e, bins), truth_profile)
            row = _diff_row(
                diff,
                f.name,
                "truth",
                f"{f.name}.{m}",
                kind="profile",
                flight=f.name,
                model=m,
                ascent_rate=f.ascent_rate,
                bin_m=bins,
            )
            part.data["truth"].append(row)
            rows.append(_truth_table_row(row, f))
        fig = truth_figure(
            t_win,
            e_win,
            title=f"{f.name} ({f.ascent_rate:g} m/s): UAS estimates against the twin's truth",
            profile=True,
        )
    part.figure(fig, f"truth_{f.name}", f"{f.name}: estimates against the twin's truth")
    part.table(f"truth/{f.name}", "UAS estimates against the twin's truth", TRUTH_COLUMNS, rows)
    return part.write()


TRUTH_COLUMNS = (
    "flight",
    "kind",
    "ascent_rate_m_s",
    "model",
    "n",
    "speed_mbe_m_s",
    "speed_rmse_m_s",
    "direction_mbe_deg",
    "direction_rmse_deg",
)


def _truth_table_row(row: dict[str, Any], f: FlightPlan) -> list[Any]:
    return [
        f.name,
        f.kind,
        f.ascent_rate,
        row["model"],
        row["n"],
        _num(row["speed_mbe"], 2),
        _num(row["speed_rmse"], 2),
        _num(row["direction_mbe"], 1),
        _num(row["direction_rmse"], 1),
    ]


# --------------------------------------------------------------------------- reliability


def _reliability_heights(plan: Plan) -> list[float]:
    hs = sorted(
        {
            h
            for c in plan.campaign.comparisons
            if c.kind == "series"
            for h in (c.heights or [])
            if h >= 20
        }
    )
    return hs or list(RELIABILITY_HEIGHTS)


def _reliability(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    name = job.params["name"]
    part = _Part(job, "reliability")
    ds = _open(layout.instrument(name))
    spans = _spans(job)
    heights = _reliability_heights(plan)
    try:
        fig = snr_noise_figure(ds, spans, heights=heights)
    except DataError as exc:
        part.data["notes"].append(f"{name}: {exc.message}")
    else:
        part.figure(
            fig, f"reliability_{name}", f"{name}: SNR and noise during (shaded) and outside flights"
        )
    rows: list[list[Any]] = []
    path = layout.interference(name)
    if path.exists():
        jumps = _open(path)
        for var in [
            str(v)[: -len("_statistic")] for v in jumps.data_vars if str(v).endswith("_statistic")
        ]:
            z = jumps[f"{var}_statistic"]
            sel = z
            if "height" in z.dims:
                sel = z.sel(height=heights, method="nearest")
            for idx in np.ndindex(sel.shape):
                coords = {d: sel[d].values[i] for d, i in zip(sel.dims, idx, strict=True)}
                pick = {d: v for d, v in coords.items() if d in jumps[f"{var}_p_value"].dims}
                rows.append(
                    [
                        var,
                        _clean(coords.get("beam")),
                        _clean(coords.get("height")),
                        _num(float(jumps[f"{var}_median_outside"].sel(pick).values), 2),
                        _num(float(jumps[f"{var}_median_during"].sel(pick).values), 2),
                        _num(float(sel.values[idx]), 2),
                        _num(float(jumps[f"{var}_p_value"].sel(pick).values), 4),
                        bool(jumps[f"{var}_interference"].sel(pick).values),
                    ]
                )
    part.table(
        f"reliability_{name}",
        f"{name}: SNR and noise during flights against outside them",
        (
            "indicator",
            "beam",
            "height_m",
            "median_outside",
            "median_during",
            "robust_z",
            "p_value",
            "interference",
        ),
        rows,
    )
    return part.write()


# --------------------------------------------------------------------------- fused grid


def _fused(job: Job) -> tuple[list[str], dict[str, Any]]:
    plan, layout = job.plan, job.layout
    c = plan.campaign
    out = c.outputs
    part = _Part(job, "fused")
    instruments = {name: _open(layout.instrument(name)) for name in plan.instruments}
    model = _models(plan)[0]
    heights = out.fuse_heights_m
    if heights is None:
        heights = (
            sorted(
                {h for comp in c.comparisons for h in (comp.heights or [])}
                | {f.height_m for f in plan.flights if f.kind == "hover"}
            )
            or None
        )
    days = plan.days() or [c.date]
    for day in days:
        # one grid per local day: fuse refuses sources days apart (a dating mistake)
        lo = local_time(c, day, 0.0)
        hi = lo + np.timedelta64(24, "h")
        sources = {}
        for n, ds in instruments.items():
            ds = _between(ds, lo, hi)
            if not ds.sizes["time"]:
                continue
            if "height" not in ds.dims and point_height(ds) is None:
                part.data["notes"].append(f"{n} is not on the fused grid: its height is unknown")
                continue
            sources[n] = ds
        for f in plan.flights:
            if f.kind == "hover" and f.day == day:
                est = _between(_estimate(layout, f.name, model), f.start, f.end)
                if _has_direction(est):
                    sources[f"{f.name}.{model}"] = est
                else:
                    part.data["notes"].append(
                        f"{f.name}.{model} is not on the fused grid: no wind direction"
                    )
        if not sources:
            continue
        fused = fuse(sources, out.fuse_period, heights=heights)
        fused.attrs["campaign"] = c.name
        name = "blocks.nc" if len(days) == 1 else f"blocks-{day.isoformat()}.nc"
        path = to_netcdf(fused, layout.netcdf / name)
        part.outputs.append(str(path))
        part.data["notes"].append(
            f"netcdf/{name}: {len(sources)} sources on {fused.sizes['time']} blocks of "
            f"{out.fuse_period} and {fused.sizes['height']} heights"
        )
    return part.write()


# --------------------------------------------------------------------------- the jobs


def _products(plan: Plan, layout: Layout, *, estimates: bool = True) -> list[str]:
    files = [os.fspath(layout.instrument(n)) for n in plan.instruments]
    if estimates:
        files += [
            os.fspath(layout.estimate(f.name, m)) for f in plan.flights for m in _models(plan)
        ]
    return files


def _job(
    plan: Plan,
    layout: Layout,
    key: str,
    fn: Any,
    inputs: Iterable[str],
    label: str,
    *parts: Any,
    **params: Any,
) -> Job:
    return Job(
        key=key,
        fn=fn,
        plan=plan,
        layout=layout,
        inputs=tuple(dict.fromkeys(inputs)),
        config=config_hash(
            "validation", key, plan.campaign.outputs.model_dump(mode="json"), params, *parts
        ),
        params=params,
        label=label,
    )


def validation_jobs(
    plan: Plan, layout: Layout, *, spans: list[list[str]] | None = None
) -> list[Job]:
    """Every validation job of a run (after the instruments and estimates are made).

    ``spans`` (each flight's UTC start and end) default to those of the estimates; pass
    ``[]`` to list the jobs before the estimates exist (for counting).
    """
    jobs: list[Job] = []
    models = _models(plan)
    products = _products(plan, layout)
    if spans is None:
        spans = [[str(a), str(b)] for a, b in _flight_spans(plan, layout)] if plan.flights else []
    for comp in plan.campaign.comparisons:
        cfg = comp.model_dump(mode="json")
        if comp.kind == "series":
            assert comp.candidate is not None
            names = [*comp.references, comp.candidate]
            if not all(n in plan.instruments for n in names):
                continue
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"series/{comp.name}",
                    _series,
                    [os.fspath(layout.instrument(n)) for n in names],
                    f"compare {comp.name}",
                    cfg,
                    comparison=comp.name,
                )
            )
        elif comp.kind == "hover":
            flights = _flights(plan, comp)
            if not flights:
                continue
            inputs = [os.fspath(layout.instrument(n)) for n in comp.references]
            inputs += [os.fspath(layout.estimate(f.name, m)) for f in flights for m in models]
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"hover/{comp.name}",
                    _hover,
                    inputs,
                    f"compare {comp.name}",
                    cfg,
                    [f.name for f in flights],
                    comparison=comp.name,
                )
            )
        else:
            for f in _flights(plan, comp):
                inputs = [os.fspath(layout.instrument(n)) for n in comp.references]
                inputs += [
                    os.fspath(layout.estimate(g.name, m)) for g in plan.flights for m in models
                ]
                jobs.append(
                    _job(
                        plan,
                        layout,
                        f"profile/{comp.name}/{f.name}",
                        _profile,
                        inputs,
                        f"compare {f.name} ({comp.name})",
                        cfg,
                        [g.name for g in plan.flights],
                        comparison=comp.name,
                        flight=f.name,
                        spans=spans,
                    )
                )
    estimates = [os.fspath(layout.estimate(f.name, models[0])) for f in plan.flights]
    for name, inst in plan.instruments.items():
        if inst.kind == "sodar" and plan.flights:
            inputs = [os.fspath(layout.instrument(name)), *estimates]
            if layout.interference(name).exists():
                inputs.append(os.fspath(layout.interference(name)))
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"reliability/{name}",
                    _reliability,
                    inputs,
                    f"reliability {name}",
                    _reliability_heights(plan),
                    name=name,
                    spans=spans,
                )
            )
    if plan.campaign.outputs.netcdf and plan.instruments:
        jobs.append(
            _job(
                plan,
                layout,
                "fused",
                _fused,
                products,
                "fuse onto one grid",
            )
        )
    if plan.twin:
        hover_period = next(
            (c.period for c in plan.campaign.comparisons if c.kind == "hover"), "300s"
        )
        bins = next((c.bin_m for c in plan.campaign.comparisons if c.kind == "profile"), 10.0)
        for f in plan.flights:
            truth = os.fspath(plan.truth / f"{Path(f.log).stem}.nc")
            jobs.append(
                _job(
                    plan,
                    layout,
                    f"truth/{f.name}",
                    _truth,
                    [truth, *(os.fspath(layout.estimate(f.name, m)) for m in models)],
                    f"truth {f.name}",
                    period=hover_period,
                    bin_m=bins,
                    flight=f.name,
                )
            )
    return jobs
