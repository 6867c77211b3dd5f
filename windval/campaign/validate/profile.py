"""A ``profile`` comparison per flight: height bins against the SoDAR's before/after windows,
with the stationarity verdict."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from windval.campaign.tasks import Job
from windval.campaign.validate.rows import (
    Part,
    difference_row,
    figures_row,
    job_spans,
    model_names,
    open_estimate,
    open_product,
    rounded,
    span_of,
    time_between,
)
from windval.errors import DataError
from windval.validation.averages import block_average, profile_average, wind_only
from windval.validation.figures import profile_figure
from windval.validation.metrics import (
    wrap_direction,
)
from windval.validation.windows import comparison_windows, profile_comparison, window_means

__all__ = ["profile_differences", "profile_job"]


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
    return time_between(est, *span_of(est, "climb"))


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


def profile_job(job: Job) -> tuple[list[str], dict[str, Any]]:
    """A ``profile`` comparison job of one flight against the SoDAR's before/after windows."""
    plan, layout = job.plan, job.layout
    comp = plan.campaign.comparison(job.params["comparison"])
    f = plan.flight(job.params["flight"])
    part = Part(job, "profile")
    spans = job_spans(job)
    models = model_names(plan)
    ests = {m: open_estimate(layout, f.name, m) for m in models}
    span = span_of(ests[models[0]], "flight")
    profiles = {m: profile_average(_climb(e), comp.bin_m) for m, e in ests.items()}
    thresholds = comp.stationarity.model_dump()
    by_height: list[list[Any]] = []
    table: list[list[Any]] = []
    bottom, top = f.heights_m
    one_second_means: list[xr.Dataset] = []

    def one_second() -> xr.Dataset:
        """The first model's 1-s means of the climb, for every reference's figure: made once."""
        if not one_second_means:
            climb = _climb(ests[models[0]])
            one_second_means.append(block_average(wind_only(climb), "1s", min_coverage=0.0))
        return one_second_means[0]

    for ref_name in comp.references:
        sodar = wind_only(open_product(layout.instrument(ref_name)))
        # the SoDAR at the profile's heights: the stationarity test and the figure there only
        sodar = sodar.sel(height=slice(bottom - comp.bin_m / 2, top + comp.bin_m / 2))
        windows = comparison_windows(
            sodar, span, before=comp.before, after=comp.after, flights=spans
        )
        # averaged once: for the comparison, its stationarity test and the figure
        means = window_means(windows) if windows.sizes["time"] else None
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
                        windows=windows,
                        means=means,
                        **thresholds,
                    )
                assert verdict is not None
                diff = _against_sodar_means(prof, first_diff)
            except DataError as exc:
                part.data["notes"].append(f"{f.name} vs {ref_name}: {exc.message}")
                part.data["comparisons"].append(
                    figures_row(
                        f"{comp.name}/{f.name}/{ref_name}/{model}",
                        {"reference": ref_name, "candidate": f"{f.name}.{model}", "n": 0},
                        comparison=comp.name,
                        kind="profile",
                        flight=f.name,
                        model=model,
                        ascent_rate=f.ascent_rate,
                        stationarity="inconclusive",
                        stationarity_reasons=[exc.message],
                    )
                )
                continue
            row = difference_row(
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
                    rounded(row["speed_mbe"], 2),
                    rounded(row["speed_rmse"], 2),
                    rounded(row["direction_mbe"], 1),
                    rounded(row["direction_rmse"], 1),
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
                            rounded(float(prof["wind_speed"].sel(height=h)), 2),
                            rounded(ss, 2),
                            rounded(ds_, 2),
                            rounded(float(prof["wind_from_direction"].sel(height=h)), 1),
                            rounded(sd, 1),
                            rounded(dd, 1),
                        ]
                    )
        if means is not None:
            first = models[0]
            fig = profile_figure(
                profiles,
                means,
                one_second=one_second(),
                verdict=verdict,
                title=f"{f.name} ({f.ascent_rate:g} m/s) against {ref_name}",
                reference=ref_name,
            )
            part.figure(
                fig,
                f"{comp.name}_{f.name}_{ref_name}",
                f"{f.name} ({f.ascent_rate:g} m/s): the UAS profiles of every model "
                f"({', '.join(models)}; {comp.bin_m:g}-m bins with ±1 SE bars, and the "
                f"{first} model's 1-s points) between {ref_name}'s before and after means "
                "(the profiles bracketing the flight); "
                + (verdict.label if verdict else "no verdict"),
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
