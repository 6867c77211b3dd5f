"""Report of a system identification: tables (Markdown) and figures (PNG).

:func:`report_markdown` gives the segments used, the stepwise-regression table of every
equation, the structures chosen, the parameter table with standard errors, the
convergence diagnostics and correlation matrix of the output-error fits, the validation
RMSE (the paper's validation table) and the tilt-per-wind check.
:func:`plot_validation` draws model against measurement; :func:`write_report` writes it
all into a folder (atomically, normal permissions).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from windval.errors import ConfigError
from windval.io.atomic import write_bytes
from windval.uas.sysid.ascent import (
    ascent_rate_dependence,
    check_rates,
    plot_ascent_rate_dependence,
)
from windval.uas.sysid.identification import AxisResult, SysidResult

__all__ = ["report_markdown", "plot_validation", "write_report", "parameter_table"]

_UNIT_LABEL = {
    "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "phi": "rad", "theta": "rad", "psi": "rad",
}  # fmt: skip


def parameter_table(result: SysidResult) -> str:
    """Parameters with value, standard error, Cramer-Rao bound, scatter and range."""
    lines = [
        "| sub-model | parameter | value | SE | Cramer-Rao (colour-corrected) | scatter | "
        "per flight | units |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for axis, r in result.axes.items():
        for p in r.parameters.values():
            flights = ", ".join(f"{v:.4g}" for v in p.per_flight)
            sc = "" if p.scatter is None else f"{p.scatter:.3g}"
            lines.append(
                f"| {axis} | {p.name} | {p.value:.4g} | {p.standard_error:.3g} | "
                f"{p.cramer_rao:.3g} | {sc} | {flights} | {p.units} |"
            )
    return "\n".join(lines)


def _validation_table(result: SysidResult) -> str:
    lines = ["| sub-model | output | RMSE | units | kind |", "|---|---|---|---|---|"]
    for axis, r in result.axes.items():
        for o, v in r.validation_rmse.items():
            lines.append(
                f"| {axis} | {o} | {v:.4g} | {_UNIT_LABEL.get(o, '')} | {r.validation_kind} |"
            )
    return "\n".join(lines)


def _fits_table(r: AxisResult) -> str:
    lines = [
        "| flight | model | converged | relaxations | simulations | cost J | R (per output) "
        "| colour factor | stop |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for k, flight in enumerate(r.fits):
        for f in flight:
            rr = ", ".join(f"{o} {np.sqrt(v):.3g}" for o, v in f.r.items())
            cf = ", ".join(f"{n} {v:.2f}" for n, v in f.colour_factor.items())
            lines.append(
                f"| {k + 1} | {f.model.name} | {'yes' if f.converged else 'NO'} | {f.iterations} "
                f"| {f.evaluations} | {f.cost:.4g} | {rr} | {cf} | {f.message} |"
            )
    return "\n".join(lines)


def _correlation_table(r: AxisResult) -> str:
    names, c = r.correlation
    head = "| | " + " | ".join(names) + " |"
    lines = [head, "|" + "---|" * (len(names) + 1)]
    for i, n in enumerate(names):
        lines.append(f"| {n} | " + " | ".join(f"{c[i, j]:+.2f}" for j in range(len(names))) + " |")
    return "\n".join(lines)


def report_markdown(result: SysidResult) -> str:
    """The whole identification as a Markdown document."""
    out = [
        f"# System identification at {result.ascent_rate:g} m/s: {result.aircraft.name}",
        "",
        f"Estimation flights: {', '.join(result.flights)}",
        "Validation flights: "
        + (", ".join(result.validation_flights) or "none (see the kind of each RMSE)"),
        "",
    ]
    s = result.settings
    out.append(
        f"Settings: F_in {s.f_in:g}, F_out {s.f_out:g}, "
        f"minimum R^2 gain {100 * s.min_r2_gain:g} %, "
        f"{s.equation_error}-domain equation error (bands "
        + ", ".join(f"{a} {b[0]:g}-{b[1]:g} Hz" for a, b in s.bands.items())
        + "), "
        f"structure from {s.structure}, {'two-step' if s.two_step else 'coupled'} output error, "
        f"command dead time {'fitted' if s.command_lag else 'not fitted'}, {s.interpolation} "
        f"inputs x{s.upsample}, colour correction {'on' if s.colour_correction else 'off'}."
    )
    out += ["", "## Parameters", "", parameter_table(result), ""]
    out += ["## Validation RMSE", "", _validation_table(result), ""]
    if result.tilt:
        out += ["## Tilt per m/s of wind", ""]
        for c in result.tilt.values():
            out.append(
                f"* {c.axis}: k = {c.gain:.4g} ± {c.gain_se:.2g} m/s per rad -> "
                f"{c.deg_per_mps:.2f} deg per m/s (±1 SE: {c.deg_per_mps_range[0]:.2f}-"
                f"{c.deg_per_mps_range[1]:.2f}); attitude-to-acceleration gain "
                f"{c.drag_over_g:.2f} g; "
                + ("plausible" if c.plausible else "OUTSIDE the plausible range")
            )
        out.append("")
    if result.notes:
        out += ["## Notes", ""] + [f"* {n}" for n in result.notes] + [""]
    for axis, r in result.axes.items():
        out += [f"## {axis}", "", f"Manoeuvres ({len(r.segments)}):", ""]
        out += [f"* {label}" for label in r.segments]
        out += [
            "",
            "Structure used: "
            + "; ".join(f"d{eq}/dt ~ {', '.join(v)}" for eq, v in r.structure.items())
            + f" ({'the paper' if r.matches_paper else 'differs from the paper'}'s structure)",
            "",
        ]
        if r.bias_trend >= 0:
            out += [f"Bias trend of each manoeuvre: a polynomial of degree {r.bias_trend}.", ""]
        for res in r.stepwise.values():
            out += [res.table(), ""]
        out += [
            "Output-error fits:",
            "",
            _fits_table(r),
            "",
            "Correlation:",
            "",
            _correlation_table(r),
            "",
            f"Time: {r.seconds:.2f} s",
            "",
        ]
    return "\n".join(out)


def plot_validation(r: AxisResult, *, max_segments: int = 2) -> Figure:
    """Model (dashed) against measurement of each output on the validation manoeuvres."""
    traces = r.validation_traces[:max_segments]
    outputs = [o for o in traces[0] if o != "time" and not o.endswith("_model")] if traces else []
    fig = Figure(figsize=(10, 2.2 * max(len(outputs), 1)), layout="constrained")
    for i, o in enumerate(outputs):
        ax = fig.add_subplot(len(outputs), 1, i + 1)
        for k, tr in enumerate(traces):
            t = tr["time"] - tr["time"][0]
            ax.plot(t, tr[o], color="0.4", lw=0.8, label="measured" if k == 0 else None)
            ax.plot(t, tr[f"{o}_model"], "--", color="tab:red", lw=1.0,
                    label="model" if k == 0 else None)  # fmt: skip
        rmse = r.validation_rmse.get(o, float("nan"))
        ax.set_ylabel(f"{o} ({_UNIT_LABEL.get(o, '')})")
        ax.set_title(f"{r.axis}: {o}, {r.validation_kind} RMSE {rmse:.3g}", fontsize=9)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=8)
    if outputs:
        ax.set_xlabel("time in manoeuvre (s)")
    return fig


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_report(
    results: SysidResult | Sequence[SysidResult], directory: str | os.PathLike[str]
) -> list[Path]:
    """Write ``report.md`` and the figures of one or several identification runs.

    Parameters
    ----------
    results : SysidResult or sequence of SysidResult
        Several runs (different ascent rates) add the parameter-against-rate figure.
    directory : path-like
        Created if missing.

    Returns
    -------
    list of pathlib.Path
        Files written.
    """
    runs = [results] if isinstance(results, SysidResult) else list(results)
    folder = Path(directory)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the report folder: {exc}", path=folder) from None
    written = []
    text = "\n\n".join(report_markdown(r) for r in runs)
    for run in runs:
        for axis, r in run.axes.items():
            if not r.validation_traces:
                continue
            name = f"validation_{axis}_{run.ascent_rate:g}ms.png"
            written.append(write_bytes(folder / name, _png(plot_validation(r))))
            text += f"\n\n![{axis} validation at {run.ascent_rate:g} m/s]({name})"
    if len({r.ascent_rate for r in runs}) > 1:
        trends = ascent_rate_dependence(runs)
        written.append(write_bytes(folder / "parameters_vs_ascent_rate.png",
                              _png(plot_ascent_rate_dependence(trends))))  # fmt: skip
        lines = ["", "## Ascent-rate dependence", "",
                 "| parameter | mean ± SE | chi2/dof | slope ± SE (per m/s) | chi2/dof | trend |",
                 "|---|---|---|---|---|---|"]  # fmt: skip
        for t in trends:
            lines.append(
                f"| {t.parameter} | {t.mean:.4g} ± {t.mean_se:.2g} | {t.mean_chi2:.3g} | "
                f"{t.slope:.4g} ± {t.slope_se:.2g} | {t.line_chi2:.3g} | "
                f"{'yes' if t.trend_significant else 'no'} |"
            )
        text += "\n".join(lines) + "\n\n![parameters](parameters_vs_ascent_rate.png)"
        flags = check_rates(runs)
        text += "\n\n## Checks across rates\n\n" + (
            "\n".join(f"* FLAGGED {f.reason}" for f in flags)
            if flags
            else "Every rate's parameters agree with the other rates' fit within 3 SE and no "
            "velocity validation RMSE exceeds twice the other rates' median."
        )
    written.insert(0, write_bytes(folder / "report.md", text.encode("utf-8")))
    return written
