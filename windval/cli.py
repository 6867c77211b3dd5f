"""The ``windval`` command: parses arguments and calls the Python API, nothing more.

Behaviour (documented for users in ``docs/cli.md``):

* Exit status 0 on success; 2 with one line ``windval: error: <file>:<line>: <message>`` for
  bad data, options or outputs (a traceback only with ``--debug``); 1 for an internal error
  (a bug); 130 after Ctrl-C (SIGINT), 143 after SIGTERM (the output's temporary file is
  removed either way); 141 when the reader of the output pipe goes away (as ``cat``).
* ``--debug``, ``-q/--quiet`` and ``-v/--verbose`` may be given anywhere on the line.
* Summaries go to stdout, notes and progress to stderr; the progress bar is shown only on a
  terminal and never with ``--quiet``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import sys
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import click
import numpy as np
import yaml

from windval._version import __version__
from windval.errors import ConfigError, WindvalError

__all__ = ["main", "cli"]

#: Flags that may stand anywhere on the line (set while parsing; reset by :func:`main`).
_STATE = {"debug": False, "quiet": False, "verbose": False}

#: Exit statuses beside 0, 1 and 2 (128 + the signal number, as a shell reports them).
EXIT_SIGINT, EXIT_SIGPIPE, EXIT_SIGTERM = 130, 141, 143

#: Reader options whose values stay text (YAML would read ``+05:30`` as 330, a time as a date).
_TEXT_OPTIONS = {"utc_offset", "start_time"}


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that ``finally`` blocks (temporary files) run."""


class _PipeClosed(BaseException):
    """The reader of stdout went away (EPIPE); not an error of the command."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise _Terminated


def _remember(name: str) -> Callable[[click.Context, click.Parameter, bool], None]:
    def remember(ctx: click.Context, param: click.Parameter, value: bool) -> None:
        if value:
            _STATE[name] = True

    return remember


#: The flags every command (and the group) accepts: (state key, option names, help).
_GLOBAL_FLAGS = (
    ("debug", ("--debug",), "Show the full traceback of an error."),
    ("quiet", ("-q", "--quiet"), "Print nothing but errors (and what info shows)."),
    ("verbose", ("-v", "--verbose"), "Also print each input's read report and notes."),
)


def _add_global_flags(command: click.Command) -> None:
    """Give ``command`` the flags that may stand anywhere on the line (once)."""
    have = {p.name for p in command.params}
    for name, decls, text in _GLOBAL_FLAGS:
        if name not in have:
            command.params.append(
                click.Option(
                    decls,
                    is_flag=True,
                    expose_value=False,
                    is_eager=True,
                    callback=_remember(name),
                    help=text,
                )
            )


def _out(text: str = "") -> None:
    """A line of the command's result on stdout."""
    try:
        click.echo(text)
    except BrokenPipeError:
        raise _PipeClosed from None


def _summary(text: str) -> None:
    """The one-line summary of a command that writes a file (silenced by --quiet)."""
    if not _STATE["quiet"]:
        _out(text)


def _note(text: str) -> None:
    """A note on stderr (silenced by --quiet)."""
    if not _STATE["quiet"]:
        click.echo(f"note: {text}", err=True)


@contextlib.contextmanager
def _progress(total: int, verb: str) -> Iterator[Callable[[str], None]]:
    """A progress bar on stderr when it is a terminal (never with --quiet).

    Yields ``step(item)``, to be called before each item is worked on.
    """
    if _STATE["quiet"] or not sys.stderr.isatty():
        yield lambda item: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    columns = (SpinnerColumn(), TextColumn("{task.description}"), BarColumn())
    more = (MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, *more, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(verb, total=total)
        started: list[str] = []

        def step(item: str) -> None:
            if started:
                bar.advance(task)
            started.append(item)
            bar.update(task, description=f"{verb} {Path(item).name}")

        yield step


#: ``--progress`` of the long commands (campaign, simulate).
PROGRESS_MODES = ("auto", "bar", "lines", "none")


def _progress_option(fn: Callable[..., Any]) -> Callable[..., Any]:
    return click.option(
        "--progress",
        "progress_mode",
        type=click.Choice(PROGRESS_MODES),
        default="auto",
        show_default=True,
        help="How progress is shown on stderr: a bar on a terminal and one line per finished "
        "task otherwise (auto), always a bar, always lines, or nothing (as -q).",
    )(fn)


def _progress_mode(mode: str) -> str:
    """``bar``, ``lines`` or ``none``: what ``--progress MODE`` means here and now."""
    if _STATE["quiet"] or mode == "none":
        return "none"
    if mode == "auto":  # a notebook's stderr is no terminal: lines, never a widget
        return "bar" if sys.stderr.isatty() else "lines"
    return mode


@contextlib.contextmanager
def _task_progress(mode: str, title: str, width: int) -> Iterator[Callable[[str, int, int], None]]:
    """Progress of a task runner on stderr, as ``--progress`` says.

    Yields ``progress(what, done, total)``, called after each finished task (and once with
    ``done = 0`` when the work starts): a rich bar (``bar``), a first line and then one
    flushed line per task with the time since the start (``lines``), or nothing (``none``).
    """
    import time

    mode = _progress_mode(mode)
    if mode == "none":
        yield lambda what, done, total: None
        return
    started = time.perf_counter()
    if mode == "lines":
        said = False

        def line(what: str, done: int, total: int) -> None:
            # the first line comes when the runner has checked its inputs and starts (done 0):
            # bad input stays one line on stderr
            nonlocal said
            if done == 0:
                if not said:
                    click.echo(f"{title}: started (a line as each task finishes)", err=True)
                    said = True
                return
            elapsed = time.perf_counter() - started
            click.echo(f"{title}: [{done}/{total}] {what}, {elapsed:.0f} s elapsed", err=True)

        yield line
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (
        TextColumn(f"{{task.description:<{width}}}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
    )
    console = Console(stderr=True, force_terminal=True)
    with Progress(*columns, console=console) as bar:
        task = bar.add_task(title, total=None)

        def update(what: str, done: int, total: int) -> None:
            bar.update(task, description=what[:width], completed=done, total=total)

        yield update


def _tracked(items: Sequence[str], verb: str) -> Iterator[str]:
    """Yield ``items`` with a progress bar (see :func:`_progress`)."""
    with _progress(len(items), verb) as step:
        for item in items:
            step(item)
            yield item


def _parse_option(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise click.BadParameter(f"{text!r} is not KEY=VALUE", param_hint="--option")
    key, value = text.split("=", 1)
    key = key.strip()
    if key in _TEXT_OPTIONS:
        return key, value
    try:
        parsed = yaml.safe_load(value) if value else ""
    except yaml.YAMLError:
        parsed = value
    return key, parsed


def _reader_options(
    utc_offset: str | None, instrument: str | None, option: Sequence[str]
) -> dict[str, Any]:
    options: dict[str, Any] = dict(_parse_option(o) for o in option)
    if utc_offset is not None:
        options["utc_offset"] = utc_offset
    if instrument is not None:
        options["descriptor"] = instrument
    return options


def _output(output: str, inputs: Iterable[str], option: str = "-o") -> None:
    """Refuse an output that is an input or cannot be written, before any work is done."""
    from windval.io.atomic import check_output

    out = os.path.realpath(output)  # realpath, not resolve: a symlink loop is no RuntimeError
    for path in inputs:
        if path and os.path.realpath(path) == out:
            raise ConfigError(
                f"the output would overwrite an input file; choose another {option}", path
            )
    check_output(output)


def _not_applied(ds: Any) -> None:
    from windval.io.common import OPTIONS_NOT_APPLIED

    for note in filter(None, str(ds.attrs.get(OPTIONS_NOT_APPLIED, "")).split("; ")):
        _note(f"{ds.encoding.get('source', '?')}: {note}")


def _report(ds: Any) -> None:
    """With --verbose: what was read from one input (stderr)."""
    _not_applied(ds)
    if not _STATE["verbose"]:
        return
    from windval.api import describe

    d = describe(ds)
    rec = d["records"]
    steps = f"{(d['time'] or {}).get('steps', 0)} time steps"
    report = (
        f"{rec['read']} records ({rec['flagged']} flagged, {rec['dropped']} dropped: "
        f"{rec['drop_reasons']})"
        if rec
        else ""
    )
    if d["format"] == "netcdf":  # the read report is its raw files', when they were counted
        counts = steps + (f" (read from raw files: {report})" if rec and rec["read"] else "")
    else:
        counts = report or steps
    click.echo(f"read {d['file']}: {d['format']}, {counts}", err=True)
    for note in d["notes"]:
        click.echo(f"  {note}", err=True)


_output_opt = click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(dir_okay=False),
    help="File to write (replaced atomically if it exists; a read-only file is refused).",
)
_format_opt = click.option(
    "--format", "fmt", metavar="NAME", help="Reader to use (default: recognised from content)."
)
_utc_opt = click.option(
    "--utc-offset",
    metavar="OFFSET",
    help="UTC offset of the instrument clock, local = UTC + OFFSET: hours or ±hh:mm "
    "(e.g. -4 for EDT, +05:30 for IST).",
)
_instr_opt = click.option(
    "--instrument",
    metavar="DESCRIPTOR",
    help="Instrument descriptor name (see instruments/) or path to a YAML file.",
)
_option_opt = click.option(
    "--option",
    "option",
    multiple=True,
    metavar="KEY=VALUE",
    help="Further reader option (repeatable), e.g. start_time=2018-06-05T13:00:00Z.",
)


class _Finite(click.ParamType):
    """A finite number (``nan`` and ``inf`` are refused) in a range."""

    name = "float"

    def __init__(self, low: float = -math.inf, high: float = math.inf, *, open_low: bool = False):
        self.low, self.high, self.open_low = low, high, open_low

    def convert(
        self, value: Any, param: click.Parameter | None, ctx: click.Context | None
    ) -> float:
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        below = x <= self.low if self.open_low else x < self.low
        if not math.isfinite(x) or below or x > self.high:
            what = f"greater than {self.low:g}" if self.open_low else f"at least {self.low:g}"
            upto = f" and at most {self.high:g}" if math.isfinite(self.high) else ""
            self.fail(f"{value!r} is not a finite number {what}{upto}", param, ctx)
        return x


_positive = _Finite(0.0, open_low=True)
_compress_opt = click.option(
    "--no-compress",
    "no_compress",
    is_flag=True,
    help="Write the NetCDF without zlib compression (larger, faster to write and read).",
)


class _Group(click.Group):
    """Bare ``windval`` prints a short usage on stdout (exit 0); the group and every command
    added to it accept the global flags (:data:`_GLOBAL_FLAGS`), so no command can miss them."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _add_global_flags(self)

    def add_command(self, cmd: click.Command, name: str | None = None) -> None:
        _add_global_flags(cmd)
        super().add_command(cmd, name)

    def format_short_usage(self, ctx: click.Context) -> str:
        formatter = ctx.make_formatter()
        self.format_usage(ctx, formatter)
        rows = [(name, self.commands[name].get_short_help_str(60)) for name in self.commands]
        with formatter.section("Commands"):
            formatter.write_dl(rows)
        formatter.write_paragraph()
        formatter.write_text(
            "Run 'windval --help' for the options, 'windval COMMAND --help' for a command."
        )
        return formatter.getvalue().rstrip("\n")


@click.group(
    cls=_Group,
    context_settings={"help_option_names": ["-h", "--help"]},
    invoke_without_command=True,
    no_args_is_help=False,
)
@click.version_option(__version__, "--version", prog_name="windval")
@click.pass_context
def cli(ctx: click.Context) -> None:
    """windval: wind from multirotor drone motion, validated against ground sensors.

    Read SoDAR, sonic anemometer and UAS flight-log files into CF NetCDF,
    estimate wind with the DRBWindPro method and validate it.

    Exit status: 0 success, 2 bad input or output (one line on stderr), 1 a bug in
    windval, 130 interrupted (Ctrl-C), 141 stdout's reader went away (SIGPIPE), 143
    terminated (SIGTERM). Outputs are replaced atomically; see docs/cli.md.
    """
    if ctx.invoked_subcommand is None:
        _out(ctx.command.format_short_usage(ctx))  # type: ignore[attr-defined]


@cli.command()
@click.argument("inputs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@_output_opt
@_format_opt
@_utc_opt
@_instr_opt
@_option_opt
@_compress_opt
@click.option(
    "--allow-empty",
    is_flag=True,
    help="Write the output even when no valid value is left of a variable the instrument "
    "must give (e.g. wind_speed); without it that is an error (exit 2).",
)
def convert(
    inputs: tuple[str, ...],
    output: str,
    fmt: str | None,
    utc_offset: str | None,
    instrument: str | None,
    option: tuple[str, ...],
    no_compress: bool,
    allow_empty: bool,
) -> None:
    """Convert raw files of one instrument into one CF NetCDF file.

    Several INPUTS of one instrument are concatenated along time. The output is
    written atomically and never over an input file; an existing output is replaced.
    """
    from windval.api import open_datasets
    from windval.io import to_netcdf

    _output(output, inputs)
    options = _reader_options(utc_offset, instrument, option)
    if allow_empty:
        options["allow_empty"] = True
    with _progress(len(inputs), "reading") as step:
        ds = open_datasets(list(inputs), format=fmt, progress=step, **options)
    _report(ds)
    to_netcdf(ds, output, compress=not no_compress)
    _summary(
        f"wrote {output}: {ds.attrs.get('windval_format', '?')}, "
        f"{ds.attrs.get('windval_records_read', '?')} records, "
        f"{ds.attrs.get('windval_records_dropped', 0)} dropped"
    )


def _info_text(d: dict[str, Any]) -> Iterator[str]:
    """``windval info`` as text, from :func:`windval.api.describe`."""
    yield f"file:        {d['file']}"
    described = f" ({d['format_description']})" if d["format_description"] else ""
    yield f"format:      {d['format']}{described}"
    if d["content"]:
        yield f"content:     {d['content']}"
    yield f"instrument:  {d['instrument']}"
    t = d["time"]
    span = "no time axis"
    if t:
        start, end = (t[k][:19].replace("T", " ") for k in ("start", "end"))
        span = f"{start} .. {end} UTC ({t['steps']} time steps)"
    yield f"time span:   {span}"
    h = d["heights"]
    heights = "none"
    if h and h.get("aircraft"):
        heights = f"{h['min_m']:.1f} .. {h['max_m']:.1f} m above ground (aircraft)"
    elif h:
        step = f", step {h['step_m']:g} m" if h["step_m"] is not None else ""
        heights = f"{h['min_m']:g} .. {h['max_m']:g} m ({h['levels']} levels{step})"
    yield f"heights:     {heights}"
    r = d["records"]
    if r:
        yield f"records:     {r['read']} read, {r['flagged']} flagged, {r['dropped']} dropped"
        yield f"dropped:     {r['drop_reasons']}"
    if d["notes"]:
        yield f"notes:       {' | '.join(d['notes'])}"
    for note in d["options_not_applied"]:
        yield f"not applied: {note}"
    if d["time_reference"]:
        yield f"time:        {d['time_reference']}"
        fit = d["time_fit"]
        if fit:
            nan = float("nan")
            drift = fit["drift_ppm"] if fit["drift_ppm"] is not None else nan
            std = fit["residual_std_s"] if fit["residual_std_s"] is not None else nan
            yield (
                f"time fit:    {fit['fixes_used']} fixes ({fit['fixes_rejected']} rejected), "
                f"clock drift {drift:.1f} ppm, residual std {1e3 * std:.1f} ms"
            )
    if d["segments"]:
        yield "segments:"
        head = ("kind", "start (UTC)", "duration", "ascent", "height")
        yield "  {:<18} {:<21} {:>9} {:>8} {:>7}  mode".format(*head)
        for s in d["segments"]:
            num = {k: float("nan") if v is None else v for k, v in s.items()}
            yield (
                f"  {s['kind']:<18} {s['start'][:19].replace('T', ' '):<21} "
                f"{num['duration_s']:>8.1f}s {num['mean_ascent_rate_m_s']:>6.2f}m/s "
                f"{num['mean_height_m']:>6.1f}m  {s['flight_mode']}"
            )
    yield "variables:"
    for v in d["variables"]:
        yield (
            f"  {v['name']:<36} {v['standard_name'] or '':<36} {v['units'] or '':<10} "
            f"{'x'.join(map(str, v['shape']))}"
        )


@cli.command()
@click.argument("input_", metavar="INPUT", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the description as JSON.")
@_format_opt
@_utc_opt
@_instr_opt
@_option_opt
def info(
    input_: str,
    as_json: bool,
    fmt: str | None,
    utc_offset: str | None,
    instrument: str | None,
    option: tuple[str, ...],
) -> None:
    """Describe a file: format, instrument, time span, heights, variables, counts."""
    from windval.api import describe, open_dataset

    ds = open_dataset(input_, format=fmt, **_reader_options(utc_offset, instrument, option))
    d = describe(ds)
    if as_json:
        _out(json.dumps(d, indent=2, allow_nan=False))
        return
    for line in _info_text(d):
        _out(line)


@cli.command()
@click.argument("logs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@_output_opt
@click.option(
    "--aircraft",
    default="3dr-solo-2018",
    show_default=True,
    metavar="NAME_OR_FILE",
    help="Aircraft descriptor (instruments/) or YAML file.",
)
@click.option(
    "--method",
    type=click.Choice(["drbwindpro", "steady", "tilt", "ekf", "all"]),
    default="drbwindpro",
    show_default=True,
    help="Estimator; 'all' adds every available baseline beside DRBWindPro.",
)
@click.option("--smooth", is_flag=True, help="Forward-backward (RTS) smoothed estimate.")
@click.option("--vertical", is_flag=True, help="Also write the (poorly determined) vertical wind.")
@click.option(
    "--in-flight",
    is_flag=True,
    help="Correct each log by its own manoeuvres: the attitude trim from a trim sweep, the "
    "compass error from a heading check (docs/estimator.md).",
)
@click.option(
    "--force-vehicle",
    is_flag=True,
    help="Estimate a VTOL or fixed-wing log with the multirotor methods (forward flight flagged).",
)
@click.option(
    "--rate-hz",
    type=_positive,
    default=None,
    help="Grid rate of raw logs [Hz] (default 10; a state NetCDF keeps its grid).",
)
@click.option(
    "--wind-time-constant",
    type=_positive,
    default=None,
    metavar="SECONDS",
    help="t63 of the wind estimate (default from the aircraft descriptor).",
)
@_format_opt
@_utc_opt
@_option_opt
@_compress_opt
def estimate(
    logs: tuple[str, ...],
    output: str,
    aircraft: str,
    method: str,
    smooth: bool,
    vertical: bool,
    in_flight: bool,
    force_vehicle: bool,
    rate_hz: float | None,
    wind_time_constant: float | None,
    fmt: str | None,
    utc_offset: str | None,
    option: tuple[str, ...],
    no_compress: bool,
) -> None:
    """Estimate the wind from UAS flight logs with the DRBWindPro method.

    Each LOG (a flight log, or a UAS state NetCDF written by 'windval convert') is
    estimated on its own and the results are concatenated along time.
    """
    from windval.api import open_state
    from windval.io import to_netcdf
    from windval.uas.inflight import flight_corrections
    from windval.uas.wind import estimate_winds, summarise_estimate

    _output(output, logs)
    options = _reader_options(utc_offset, None, option)
    if rate_hz is not None:
        options["rate_hz"] = rate_hz

    def states() -> Iterator[Any]:
        for log in _tracked(logs, "estimating"):
            state = open_state(log, format=fmt, **options)
            _report(state)
            yield state

    ds = estimate_winds(
        states(),
        aircraft=aircraft,
        method=method,  # type: ignore[arg-type]
        smooth=smooth,
        wind_time_constant=wind_time_constant,
        include_vertical=vertical,
        force_vehicle=force_vehicle,
        corrections=flight_corrections if in_flight else None,
    )
    to_netcdf(ds, output, compress=not no_compress)
    s = summarise_estimate(ds)
    median = f"{s['median']:.2f} m/s" if np.isfinite(s["median"]) else "n/a"
    flags = ", ".join(f"{k} {v}" for k, v in s["flag_counts"].items())
    flagged = (
        f"{s['flagged']} ({100 * s['flagged_fraction']:.0f} %) flagged ({flags})"
        if s["flagged"]
        else "none flagged"
    )
    _summary(
        f"wrote {output}: {ds.attrs['method']} with {ds.attrs['aircraft']}, "
        f"{s['samples']} samples, {s['estimated']} with an estimate, {flagged}; "
        f"median speed of the {s['estimated'] - s['flagged']} unflagged: {median}"
    )
    unchecked = [
        n for n in str(ds.attrs.get("windval_notes", "")).split(" | ") if "translation not" in n
    ]
    if unchecked:
        _note("; ".join(unchecked) + " (in the output's windval_notes)")
    if "aircraft_warning" in ds.attrs and ds.attrs["method"] == "tilt":
        _note(
            f"the tilt calibration of {ds.attrs['aircraft']} is not significant, so its "
            "tilt-method speeds are not calibrated (details in the output's aircraft_warning "
            "attribute)"
        )
    elif "aircraft_warning" in ds.attrs:
        from windval.uas.wind import plausibility_note

        _note(plausibility_note(ds.attrs["aircraft"]))


def _calibrate_trim(
    logs: tuple[str, ...],
    output: str,
    aircraft: str,
    name: str | None,
    unused: tuple[tuple[str, ...], tuple[str, ...], str | None],
    fmt: str | None,
    options: dict[str, Any],
) -> None:
    """``windval calibrate --trim``: the flights' pooled attitude trim into a descriptor."""
    from windval.api import open_state
    from windval.config.aircraft import load_aircraft, save_aircraft
    from windval.uas.trim import pooled_trim

    if any(unused):
        raise ConfigError(
            "--trim fits the trim from the logs' own heading turns: it takes no --reference, "
            "--check or --json"
        )
    _output(output, logs)
    base = load_aircraft(aircraft)
    states = []
    for path in logs:
        states.append(open_state(path, format=fmt, **options))
        _report(states[-1])
    new, notes = pooled_trim(states, base, names=[Path(p).name for p in logs])
    new = new.model_copy(update={"name": name or f"{base.name}-trimmed"})
    save_aircraft(new, output)
    for note in notes:
        _summary(note)
    _summary(f"wrote {output}")


@cli.command()
@click.argument("logs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@_output_opt
@click.option(
    "--reference",
    "references",
    multiple=True,
    metavar="FILE",
    help="Reference anemometer file: one covering every flight, or one per log in order "
    "(default: each log's own reference columns).",
)
@click.option("--aircraft", default="3dr-solo-2018", show_default=True, metavar="NAME_OR_FILE")
@click.option(
    "--curve", type=click.Choice(["sqrt_tan", "linear"]), default="linear", show_default=True
)
@click.option(
    "--average", type=_positive, default=10.0, show_default=True, help="Averaging window [s]."
)
@click.option("--name", default=None, help="Name of the new aircraft descriptor.")
@click.option(
    "--force",
    is_flag=True,
    help="Write a tilt fit that is not significant (with a warning in the descriptor).",
)
@click.option(
    "--check",
    "checks",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="Other log(s) with reference columns to report the calibration's error on.",
)
@click.option(
    "--json",
    "json_out",
    default=None,
    type=click.Path(dir_okay=False),
    help="Write the validation metrics (per method and segment kind) as JSON.",
)
@click.option(
    "--trim",
    is_flag=True,
    help="Fit only the attitude trim, from each log's own heading turn (a trim sweep; no "
    "reference needed): the flights' trims pooled into the descriptor.",
)
@_format_opt
@_utc_opt
@_option_opt
def calibrate(
    logs: tuple[str, ...],
    output: str,
    references: tuple[str, ...],
    aircraft: str,
    curve: str,
    average: float,
    name: str | None,
    force: bool,
    checks: tuple[str, ...],
    json_out: str | None,
    trim: bool,
    fmt: str | None,
    utc_offset: str | None,
    option: tuple[str, ...],
) -> None:
    """Calibrate an aircraft from flights beside a reference anemometer.

    Every LOG is a flight on its own clock (reader options apply to each) with its own
    reference: the log's reference columns, one --reference file covering every flight,
    or one --reference per log. The hover, climb and descent segments of all flights are
    fitted together (the tilt-to-speed curve and, when heading and velocity are logged,
    the per-axis gains); the models of the new descriptor get the same steady gains, so
    that every method agrees with the calibration at steady state. Leave-one-flight-out
    validation is reported, and with --check the same metrics on other flights. Every
    input is read and checked before anything is written. A fit that is not significant
    is refused unless --force.

    With --trim, no reference: each log's attitude trim (the autopilot's level error) is
    fitted on its own heading turn, and the flights' trims are pooled into the descriptor.
    """
    if trim:
        _calibrate_trim(logs, output, aircraft, name, (references, checks, json_out), fmt,
                        _reader_options(utc_offset, None, option))  # fmt: skip
        return
    import json

    from windval.api import open_reference, open_state
    from windval.config.aircraft import load_aircraft, save_aircraft
    from windval.io.atomic import write_text
    from windval.uas.calibration import Flight, calibrate_flights, calibration_summary

    if len(references) > 1 and len(references) != len(logs):
        raise ConfigError(
            f"{len(references)} --reference files for {len(logs)} logs: give one covering "
            "every flight, or one per log in the same order"
        )
    _output(output, (*logs, *references, *checks))
    if json_out:
        _output(json_out, (*logs, *references, *checks, output), option="--json")
    options = _reader_options(utc_offset, None, option)
    base = load_aircraft(aircraft)
    offset = {"utc_offset": options["utc_offset"]} if "utc_offset" in options else {}
    shared = [open_reference(r, source="anemometer", **offset) for r in references]

    def flight(path: str, k: int | None) -> Flight:
        # the fit's windows on the 1-s grid (a --option rate_hz is the estimates' read, below)
        state = open_state(path, format=fmt, **{**options, "rate_hz": 1.0})
        _report(state)
        if k is None or not shared:
            ref = open_reference(path, format=fmt, source="log", **options)
        else:
            ref = shared[k if len(shared) > 1 else 0]
        # DRBWindPro's error scale is measured on the state as windval estimate reads it,
        # read again when it is needed (one flight's at a time)
        native = partial(open_state, path, format=fmt, **options) if k is not None else None
        return Flight(path, state, ref, estimate_state=native)

    flights = [flight(p, k) for k, p in enumerate(logs)]
    others = [flight(p, None) for p in checks]
    new, report = calibrate_flights(
        flights,
        base,
        checks=others,
        curve=curve,  # type: ignore[arg-type]
        average_s=average,
        name=name,
        force=force,
    )
    fit = report["tilt"]
    save_aircraft(new, output)
    summary = calibration_summary(report)
    if json_out:
        write_text(json_out, json.dumps(summary, indent=2) + "\n")
    _summary(
        f"tilt calibration ({fit.curve}): a = {fit.a:.3f} ± {fit.a_se:.3f}, "
        f"b = {fit.b:.3f} ± {fit.b_se:.3f} m/s; {fit.n} windows of {fit.average_s:g} s from "
        f"{len(flights)} flight(s), RMSE {fit.rmse:.2f} m/s, r {fit.r:.2f}; "
        f"{fit.degrees_per_ms:.2f} deg of tilt per m/s"
    )
    if report.get("axis_gains") is not None:
        g = report["axis_gains"]
        _summary(
            f"axis gains: k_x = {g.k_x:.2f} ± {g.k_x_se:.2f}, "
            f"k_y = {g.k_y:.2f} ± {g.k_y_se:.2f} m/s/rad; their offsets as a trim "
            f"theta {np.degrees(g.theta_trim):+.2f} ± {np.degrees(g.theta_trim_se):.2f} deg, "
            f"phi {np.degrees(g.phi_trim):+.2f} ± {np.degrees(g.phi_trim_se):.2f} deg "
            "(not written: the tilt curve's offset b holds them)"
        )
    for what in ("calibrated", "assumed"):
        for item in report[what]:
            _summary(f"{what}: {item}")
    agree = report["steady_state_agreement"]
    _summary(
        "steady state: the models' speed differs from the tilt curve's by "
        f"{100 * agree['median']:.1f} % (median; largest {100 * agree['largest']:.1f} %) on "
        "the calibration windows"
    )
    for b in report["bins"]:
        if "a" in b:
            _summary(
                f"climb {b['climb_min']:+g} to {b['climb_max']:+g} m/s: {b['n']} windows, "
                f"a = {b['a']:.3f} ± {b['a_se']:.3f}, b = {b['b']:.3f} ± {b['b_se']:.3f}"
            )
    for title, block in (("leave one flight out", "leave_one_flight_out"), ("check", "check")):
        for method, kinds in summary[block].items():
            for kind, m in kinds.items():
                _summary(
                    f"{title}, {method}, {kind}: {m['n']} windows, RMSE {m['speed_rmse']} m/s, "
                    f"bias {m['speed_mbe']} m/s, r {m['r']}, direction RMSE "
                    f"{m['direction_rmse']} deg"
                )
    _summary(f"wrote {output}" + (f" and {json_out}" if json_out else ""))
    for note in report.get("notes", []):
        _note(note)
    if report.get("tilt_weakness"):
        _note(
            f"WARNING: the tilt fit is not significant ({report['tilt_weakness']}); written "
            f"because of --force, and every tilt estimate with {new.name} will say so"
        )
    if report.get("axis_gains") is None and report.get("axis_gains_skipped"):
        _note(
            f"{report['axis_gains_skipped']}: the models of {new.name} get the tilt curve's "
            "slope on both axes (isotropic)"
        )


# -- windval sysid ------------------------------------------------------------------------


@cli.command()
@click.argument("logs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "--ascent-rate",
    type=float,
    required=True,
    metavar="M/S",
    help="Equilibrium climb rate of the manoeuvres (0 = hover).",
)
@click.option(
    "-o", "--output", required=True, type=click.Path(dir_okay=False), help="Aircraft YAML to write."
)
@click.option(
    "--report",
    "report_dir",
    default=None,
    type=click.Path(file_okay=False),
    help="Folder for report.md and the figures.",
)
@click.option(
    "--validate",
    "validation",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="Held-out flight for the validation RMSE (repeatable; default leave-one-out).",
)
@click.option(
    "--merge",
    "merge_into",
    default=None,
    type=click.Path(dir_okay=False),
    help="Descriptor of other rates to add this one to (multi-rate descriptor).",
)
@click.option("--axes", default=None, help="Sub-models, e.g. roll,pitch (default: see docs).")
@click.option(
    "--base",
    default="3dr-solo-2018",
    show_default=True,
    metavar="NAME_OR_FILE",
    help="Descriptor whose conventions, observer and envelope the result starts from.",
)
@click.option("--name", default=None, help="Name of the new aircraft descriptor.")
@click.option("--f-in", type=float, default=4.0, show_default=True, help="Partial F to enter.")
@click.option("--f-out", type=float, default=4.0, show_default=True, help="Partial F to stay.")
@click.option(
    "--structure",
    type=click.Choice(["stepwise", "paper"]),
    default="stepwise",
    show_default=True,
    help="Output error on the structure found or on the paper's.",
)
@click.option("--coupled", is_flag=True, help="Coupled output error instead of two steps.")
@click.option(
    "--allow-undetermined-drag",
    is_flag=True,
    help="Write a drag derivative the flights do not determine, marked as such (default: "
    "stop and say what to fly).",
)
@click.option(
    "--segments",
    "segments",
    default=None,
    type=click.Path(dir_okay=False),
    metavar="FILE",
    help="Manoeuvres to use instead of the detected ones: CSV flight,axis,start,end "
    "(seconds from the log's start; docs/sysid.md).",
)
@click.option(
    "--drag",
    "drag_logs",
    multiple=True,
    type=click.Path(dir_okay=False),
    metavar="LOG",
    help="Drag flight (steady translations at 3-5 m/s in calm air) to fit the drag curve "
    "from (repeatable; docs/sysid.md 'The drag curve').",
)
@_format_opt
@_option_opt
def sysid(
    logs: tuple[str, ...],
    ascent_rate: float,
    output: str,
    report_dir: str | None,
    validation: tuple[str, ...],
    merge_into: str | None,
    axes: str | None,
    base: str,
    name: str | None,
    f_in: float,
    f_out: float,
    structure: str,
    coupled: bool,
    allow_undetermined_drag: bool,
    segments: str | None,
    drag_logs: tuple[str, ...],
    fmt: str | None,
    option: tuple[str, ...],
) -> None:
    """Identify your aircraft's closed-loop models from excitation flights.

    Stepwise regression finds each sub-model's structure, output error its parameters
    (per flight, then combined with their spread); the validation RMSE is computed on
    held-out flights. Writes an aircraft descriptor for 'windval estimate --aircraft'.
    """
    from windval.api import open_dataset
    from windval.config.aircraft import load_aircraft, save_aircraft
    from windval.uas.sysid import SysidSettings, identify, merge_descriptors, write_report
    from windval.uas.sysid.ascent import check_rates

    _output(output, (*logs, *validation, *drag_logs, *([segments] if segments else [])))
    options = dict(_parse_option(o) for o in option)
    flights, held, drags = [], [], []
    for paths, opened in ((logs, flights), (validation, held), (drag_logs, drags)):
        for path in _tracked(paths, "reading"):
            ds = open_dataset(path, format=fmt, **options)
            _report(ds)
            opened.append(ds)
    settings = SysidSettings(
        f_in=f_in,
        f_out=f_out,
        structure=structure,
        two_step=not coupled,
        undetermined_drag="mark" if allow_undetermined_drag else "error",
    )
    chosen = tuple(a.strip() for a in axes.split(",")) if axes else None
    result = identify(
        flights,
        ascent_rate,
        validation=held or None,
        axes=chosen,
        base=base,
        name=name,
        settings=settings,
        segments=segments,
    )
    descriptor = result.aircraft
    if merge_into:
        descriptor = merge_descriptors([load_aircraft(merge_into), descriptor], name=name)
        flags = check_rates(descriptor) if len(descriptor.rates) >= 3 else []
        descriptor = descriptor.model_copy(
            update={"history": [*descriptor.history, *(f"check: {f.reason}" for f in flags)]}
        )
        for f in flags:
            _summary(f"FLAGGED {f.reason} (not replaced; see docs/sysid.md)")
    if drags:
        from windval.uas.sysid.drag import with_drag_curve

        descriptor, fit = with_drag_curve(descriptor, drags)
        _summary(
            f"drag curve: k2 = {fit.k2:.4g} ± {fit.k2_se:.2g} m-1, k1 = {fit.k1:.4g} ± "
            f"{fit.k1_se:.2g} s-1, up to {fit.max_airspeed:.1f} m/s"
            + ("" if fit.significant else "  (not significant: not written)")
        )
    save_aircraft(descriptor, output)
    for axis, r in result.axes.items():
        _summary(f"{axis}: {len(r.segments)} manoeuvre(s), identified in {r.seconds:.1f} s")
        for label in r.segments:
            _summary(f"  {label}")
        _summary(
            "  structure: "
            + "; ".join(f"d{eq}/dt ~ {', '.join(v)}" for eq, v in r.structure.items())
            + ("" if r.matches_paper else "  (differs from the paper's)")
        )
        for p in r.parameters.values():
            _summary(f"  {p.name:<10} {p.value:>10.4g} ± {p.standard_error:<9.3g} {p.units}")
        _summary(
            f"  validation RMSE ({r.validation_kind}): "
            + ", ".join(f"{o} {v:.3g}" for o, v in r.validation_rmse.items())
        )
    for c in result.tilt.values():
        _summary(
            f"tilt per wind ({c.axis}): {c.deg_per_mps:.2f} deg per m/s (k = {c.gain:.3g} "
            f"± {c.gain_se:.2g} m/s/rad){'' if c.plausible else '  OUTSIDE the plausible range'}"
        )
    for note in result.notes:
        _note(note)
    if report_dir:
        files = write_report(result, report_dir)
        _summary(f"report: {files[0]} and {len(files) - 1} figure(s)")
    _summary(f"wrote {output}")


# --------------------------------------------------------------------------- simulate


def _window_option(window: str | None) -> tuple[str, str] | None:
    if window is None:
        return None
    parts = window.split("-")
    if len(parts) != 2:
        raise click.BadParameter(f"{window!r} is not HH:MM-HH:MM", param_hint="--window")
    return parts[0].strip(), parts[1].strip()


@cli.command()
@click.argument("campaign", metavar="CAMPAIGN.yaml")
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(file_okay=False),
    help="Output folder: raw files in the campaign's layout, truth in truth/.",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Same seed, same files (a whole number, 0 or more).",
)
@click.option(
    "--only",
    "only",
    multiple=True,
    metavar="WHAT",
    help="flights, identification, instruments, or a flight or instrument name "
    "(repeatable, or comma-separated).",
)
@click.option(
    "--window",
    metavar="HH:MM-HH:MM",
    default=None,
    help="A reduced day: instruments and flights inside this local-time window only.",
)
@click.option(
    "--days",
    type=int,
    default=None,
    metavar="N",
    help="N consecutive days from the campaign's date, each with its own weather "
    "(default: the campaign's dates:, else its one day).",
)
@_progress_option
def simulate(
    campaign: str,
    out: str,
    seed: int,
    only: tuple[str, ...],
    window: str | None,
    days: int | None,
    progress_mode: str,
) -> None:
    """Simulate a campaign's days with its digital twin: raw files plus truth.

    Writes every flight log (ArduCopter DataFlash), every instrument's raw file (Gill,
    Remtech, ASC) where CAMPAIGN.yaml looks for them, relative to --out instead of its
    data: folder, and DIR/truth/ (one CF NetCDF per flight and per instrument; over
    several days one per instrument and day).
    """
    import time

    from windval.campaign.schema import load_campaign, with_days
    from windval.campaign.twin import check_days_selection, day_scenarios, simulate_campaign

    camp = with_days(load_campaign(campaign), days)
    target = Path(out).resolve()
    if target == camp.data_dir:
        raise ConfigError(
            "--out is the campaign's real-data folder; the twin never writes over raw data, "
            "choose another folder",
            camp.path,
        )
    selection = [s.strip() for item in only for s in item.split(",") if s.strip()] or None
    span = _window_option(window)
    if selection is not None:
        check_days_selection(day_scenarios(camp, seed), selection, camp)
    started = time.perf_counter()
    with _task_progress(progress_mode, f"simulating {camp.name}", 40) as progress:
        result = simulate_campaign(
            camp, target, seed=seed, only=selection, window=span, progress=progress
        )
    if window is not None and not result.raw and not result.truth:
        raise ConfigError(
            f"nothing to simulate in --window {window}: no flight and no instrument record of "
            "the campaign falls inside it (local time of the campaign's site); choose a "
            "window inside the campaign's day",
            camp.path,
        )
    _summary(
        f"wrote {len(result.raw)} raw files and {len(result.truth)} truth files to {out} "
        f"(seed {seed}, {time.perf_counter() - started:.0f} s)"
    )


# --- windval campaign (the campaign runner) ------------------------------------------------


@cli.command()
@click.argument("campaign_file", metavar="CAMPAIGN.yaml")
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False),
    default=None,
    help="Output folder (default: ./<campaign name>).",
)
@click.option(
    "--data",
    "data",
    type=click.Path(file_okay=False),
    default=None,
    help="The real-data folder (default: the campaign's data:; when absent, its twin).",
)
@click.option(
    "--window",
    metavar="HH:MM-HH:MM",
    default=None,
    help="A reduced day: flights and instrument records inside this local-time window.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="The twin's seed.")
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    default=None,
    help="Run the tasks on this dask.distributed scheduler (tcp://host:8786).",
)
@click.option(
    "--workers",
    type=int,
    default=None,
    metavar="N",
    help="Run the tasks on a local dask cluster of N worker processes.",
)
@click.option(
    "--days",
    type=int,
    default=None,
    metavar="N",
    help="Run over N consecutive days from the campaign's date (on the twin: an N-day twin; "
    "default: the campaign's dates:, else its one day).",
)
@click.option("--force", is_flag=True, help="Make every product again, up to date or not.")
@_progress_option
def campaign(
    campaign_file: str,
    out: str | None,
    data: str | None,
    window: str | None,
    seed: int,
    scheduler: str | None,
    workers: int | None,
    days: int | None,
    force: bool,
    progress_mode: str,
) -> None:
    """Run a campaign: read, identify, estimate, validate and write the paper's tables.

    On the real data (the campaign's data: folder or --data), or, when that is absent, on
    the campaign's digital twin (simulated once into OUT/twin/ and reused). Writes
    OUT/netcdf/, OUT/tables/, OUT/figures/, OUT/report.html and OUT/summary.json; products
    that are up to date are skipped.
    """
    import time

    from windval.campaign.schema import load_campaign, with_days

    if scheduler is not None and workers is not None:
        raise click.UsageError("give --scheduler or --workers, not both")
    span = _window_option(window)
    # the campaign file is checked before the runner (dask, the twin) is imported
    loaded = with_days(load_campaign(campaign_file), days)

    from windval.campaign import run

    started = time.perf_counter()
    with _task_progress(progress_mode, "campaign", 48) as progress:
        result = run(
            loaded,
            out,
            data=data,
            window=span,
            seed=seed,
            scheduler=scheduler,
            workers=workers,
            force=force,
            progress=progress,
        )
    where = "the twin" if result.plan.twin else str(result.plan.data)
    _summary(
        f"wrote {result.out} on {where}: {len(result.made)} products made, "
        f"{len(result.skipped)} up to date ({time.perf_counter() - started:.0f} s); "
        f"see {result.report.name} and {result.summary.name}"
    )


# --- windval compare (validation) ------------------------------------------------------------


def _compare_table(result: Any, ref: str, cand: str) -> list[str]:
    """The comparison as a table in the layout of the paper's comparison tables."""

    def num(x: Any, fmt: str) -> str:
        return "-" if x is None or not np.isfinite(x) else format(x, fmt)

    height = "-" if result.height_m is None else f"{result.height_m:g} m"
    head = (
        f"{'series':<28} {'height':>7} {'speed':>7} {'MBE':>6} {'RMSE':>6}   "
        f"{'direction':>9} {'MBE':>6} {'RMSE':>6}"
    )
    rows = [
        head,
        f"{'':<28} {'':>7} {'[m/s]':>7} {'[m/s]':>6} {'[m/s]':>6}   {'[deg]':>9} "
        f"{'[deg]':>6} {'[deg]':>6}",
        f"{Path(ref).name[:28]:<28} {height:>7} {num(result.reference_mean_speed, '.1f'):>7} "
        f"{num(result.speed_mbe, '+.2f'):>6} {num(result.speed_rmse, '.2f'):>6}   "
        f"{num(result.reference_mean_direction, '.1f'):>9} "
        f"{num(result.direction_mbe, '+.1f'):>6} {num(result.direction_rmse, '.1f'):>6}",
        f"{Path(cand).name[:28]:<28} {height:>7} {num(result.candidate_mean_speed, '.1f'):>7} "
        f"{'':>6} {'':>6}   {num(result.candidate_mean_direction, '.1f'):>9}",
        f"n = {result.n} blocks of {result.period_s:g} s present in both "
        f"({result.n_direction} with a direction); " + "; ".join(result.notes),
    ]
    a = result.agreement
    rows.append(
        f"line (IEC 61400-12-1 Annex L): candidate = {num(a.get('slope'), '.3f')} x reference "
        f"{num(a.get('offset'), '+.2f')} m/s, R² {num(a.get('r2'), '.3f')}; through the origin "
        f"{num(a.get('slope_origin'), '.3f')}; mean |bias| {num(result.mean_abs_bias, '.2f')} m/s"
    )
    for key, title, unit in (
        ("speed_bins", "by reference speed", "m/s"),
        ("direction_sectors", "by reference direction", "deg"),
    ):
        bins = a.get(key) or []
        if bins:
            rows.append(f"{title} [{unit}]: " + ", ".join(
                f"{b['low']:g}-{b['high']:g}: n {b['n']} MBE {b['speed_mbe']:+.2f} RMSE "
                f"{b['speed_rmse']:.2f}" for b in bins
            ))  # fmt: skip
    return rows


@cli.command()
@click.argument("reference", type=click.Path(dir_okay=False))
@click.argument("candidate", type=click.Path(dir_okay=False))
@click.option(
    "--period", default="300s", show_default=True, help="Block length (must divide 24 h)."
)
@click.option(
    "--height", type=_Finite(0.0), default=None, help="Comparison height [m above ground]."
)
@click.option(
    "--json", "json_out", type=click.Path(dir_okay=False), default=None, help="Write JSON here."
)
@click.option(
    "--min-coverage",
    type=_Finite(0.0, 1.0),
    default=0.75,
    show_default=True,
    help="Minimum fraction of a block covered by valid samples.",
)
@_utc_opt
@click.option(
    "--ref-option",
    "ref_option",
    multiple=True,
    metavar="KEY=VALUE",
    help="Reader option for REFERENCE (repeatable), e.g. utc_offset=-4.",
)
@click.option(
    "--cand-option",
    "cand_option",
    multiple=True,
    metavar="KEY=VALUE",
    help="Reader option for CANDIDATE (repeatable).",
)
def compare(
    reference: str,
    candidate: str,
    period: str,
    height: float | None,
    json_out: str | None,
    min_coverage: float,
    utc_offset: str | None,
    ref_option: tuple[str, ...],
    cand_option: tuple[str, ...],
) -> None:
    """Compare CANDIDATE wind with REFERENCE wind: MBE and RMSE of block averages.

    REFERENCE and CANDIDATE are any files windval reads (raw formats, windval NetCDF, CF
    NetCDF with the wind standard names and units, converted to m/s and degrees). Blocks are
    aligned to 00:00 UTC; speed difference = |vector mean of candidate| - |vector mean of
    reference|, direction difference wrapped to [-180, 180). --utc-offset applies to both
    files (a --ref-option or --cand-option utc_offset=... overrides it for one).
    """
    import json

    from windval.api import open_dataset
    from windval.io.atomic import write_text
    from windval.validation.averages import has_direction
    from windval.validation.compare import compare as run_compare

    if json_out:
        _output(json_out, (reference, candidate), "--json")
    opened = []
    for path, extra in ((reference, ref_option), (candidate, cand_option)):
        options = dict(_parse_option(o) for o in extra)
        if utc_offset is not None:
            options.setdefault("utc_offset", utc_offset)
        ds = open_dataset(path, **options)
        _report(ds)
        try:
            has_direction(ds)  # wind there, in units of speed
        except WindvalError as exc:
            raise exc.with_path(path) from None
        opened.append(ds)
    ref, cand = opened
    result = run_compare(
        ref,
        cand,
        period=period,
        height=height,
        min_coverage=min_coverage,
        names=(Path(reference).name, Path(candidate).name),
    )
    for line in _compare_table(result, reference, candidate):
        _out(line)
    if json_out:
        write_text(json_out, json.dumps(result.to_dict(), indent=2) + "\n")
        _summary(f"wrote {json_out}")


# --- end of windval compare ----------------------------------------------------------------


@cli.command()
def formats() -> None:
    """List the file formats windval reads."""
    from windval.io import READERS

    for reader in sorted(READERS.values(), key=lambda r: r.name):
        ext = " ".join(reader.extensions)
        _out(f"{reader.name:<18} {reader.description}" + (f"  [{ext}]" if ext else ""))


# --- windval replay and windval live (docs/live.md) ---------------------------------------


@cli.command()
@click.argument("log", type=click.Path(dir_okay=False))
@click.option(
    "--to",
    "to",
    required=True,
    metavar="CONNECTION",
    help="pymavlink connection to send to (udpout:127.0.0.1:14550, tcp:HOST:PORT ...).",
)
@click.option(
    "--speed",
    type=_positive,
    default=1.0,
    show_default=True,
    help="Replay speed (2 = twice real time).",
)
def replay(log: str, to: str, speed: float) -> None:
    """Play a flight log (.tlog as recorded, DataFlash .bin converted) onto a MAVLink link."""
    from windval.io.report import ReadReport
    from windval.live import replay as play
    from windval.live.replay import log_frames

    report = ReadReport(path=log, format="tlog")
    frames = log_frames(log, report)  # what was found is said before the first frame goes
    if report.records_dropped:
        _note(f"damage in {log}, its frames not sent: {report.reasons_text()}")
    for text in report.notes:
        _note(text)
    sent = play(frames, to, speed=speed)
    _summary(f"sent {sent} MAVLink frames of {log} to {to}")


@cli.command()
@click.argument("connection")
@click.option(
    "--aircraft",
    default="3dr-solo-2018",
    show_default=True,
    metavar="NAME_OR_FILE",
    help="Aircraft descriptor (instruments/) or YAML file.",
)
@click.option("-o", "--output", default=None, help="NetCDF kept valid at every moment.")
@click.option("--duration", type=_positive, default=None, metavar="SECONDS", help="Stop after.")
@click.option(
    "--forward",
    default=None,
    metavar="CONNECTION",
    help="Send the estimate as MAVLink WIND_COV to this connection.",
)
@click.option("--baud", type=int, default=57600, show_default=True, help="Serial baud rate.")
@click.option(
    "--snapshot",
    type=_positive,
    default=10.0,
    show_default=True,
    metavar="SECONDS",
    help="Interval of the output file's snapshots [s of vehicle time].",
)
@click.option(
    "--every",
    type=_positive,
    default=5.0,
    show_default=True,
    metavar="SECONDS",
    help="Interval of the printed lines [s of vehicle time].",
)
@click.option(
    "--idle-timeout",
    type=_positive,
    default=None,
    metavar="SECONDS",
    help="Stop when nothing has arrived for this long.",
)
@click.option(
    "--request-rate",
    type=_Finite(1.0),
    default=None,
    metavar="HZ",
    help="Ask the vehicle for attitude, position, commands and RC at this rate (10 is "
    "what the estimator uses), at its first heartbeat and after a reboot; default: ask "
    "nothing.",
)
def live(
    connection: str,
    aircraft: str,
    output: str | None,
    duration: float | None,
    forward: str | None,
    baud: int,
    snapshot: float,
    every: float,
    idle_timeout: float | None,
    request_rate: float | None,
) -> None:
    """Estimate the wind live from a MAVLink CONNECTION (udpin:127.0.0.1:14550, tcp:...,
    /dev/ttyUSB0 with --baud): causal DRBWindPro, a line every few seconds."""
    from windval.live import run_live

    summary = run_live(
        connection,
        aircraft,
        output=output,
        duration=duration,
        forward=forward,
        baud=baud,
        echo=_out,
        note=_note,
        idle_timeout=idle_timeout,
        request_rate=request_rate,
        snapshot_s=snapshot,
        print_s=every,
    )
    wrote = f"wrote {output}: " if output and summary.snapshots else ""
    if output and not summary.snapshots:
        _note(
            f"{output} not written: nothing was estimated (no vehicle's messages arrived, "
            "or too few to start the filter)"
        )
    _summary(
        f"{wrote}{summary.samples} samples ({summary.gap_samples} without data); "
        f"{summary.stats.line()}"
    )
    if summary.interrupted:  # the output is written: not the "no output written" of _run
        _error_line("interrupted; the output holds the estimate up to the interruption")
        click.get_current_context().exit(EXIT_SIGINT)


# --- end of windval replay and windval live ------------------------------------------------


@contextlib.contextmanager
def _signals() -> Iterator[None]:
    """SIGTERM raises :class:`_Terminated` while a command runs (main thread only)."""
    try:
        old = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _error_line(text: str) -> None:
    with contextlib.suppress(OSError):
        click.echo(f"windval: {text}", err=True)


def _check_source_date_epoch() -> None:
    """A malformed SOURCE_DATE_EPOCH is a one-line error before any library reads it."""
    if os.environ.get("SOURCE_DATE_EPOCH", ""):
        from windval.contract.attrs import now_utc

        now_utc()


def _run(args: list[str]) -> int:
    try:
        with _signals():
            _check_source_date_epoch()
            status = cli.main(args=args, prog_name="windval", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code or 0)
    except _PipeClosed:
        with contextlib.suppress(OSError, ValueError):  # no "Exception ignored" at exit
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return EXIT_SIGPIPE
    except _Terminated:
        _error_line("terminated (SIGTERM); no output written")
        return EXIT_SIGTERM
    except (click.exceptions.Abort, KeyboardInterrupt) as exc:
        if isinstance(exc, KeyboardInterrupt) or isinstance(exc.__context__, KeyboardInterrupt):
            _error_line("interrupted; no output written")
            return EXIT_SIGINT
        _error_line("aborted")
        return 1
    except click.UsageError as exc:
        hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx else ""
        _error_line(f"error: {exc.format_message()}{hint}")
        return 2
    except WindvalError as exc:
        if _STATE["debug"]:
            traceback.print_exc()
        _error_line(f"error: {exc.format()}")
        return 2
    except (OSError, click.ClickException) as exc:
        if _STATE["debug"]:
            traceback.print_exc()
        where = f"{exc.filename}: " if isinstance(exc, OSError) and exc.filename else ""
        msg = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        _error_line(f"error: {where}{msg}")
        return 2
    except Exception as exc:  # last line of defence: never a raw traceback
        if _STATE["debug"]:
            traceback.print_exc()
        _error_line(
            f"internal error: {type(exc).__name__}: {exc} "
            "(this is a bug in windval; rerun with --debug and report it)"
        )
        return 1
    # under standalone_mode=False, click returns a ``ctx.exit(code)``'s code instead of raising
    return status if isinstance(status, int) and not isinstance(status, bool) else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for data, usage or output errors, 1 for internal errors,
        130 after SIGINT, 143 after SIGTERM, 141 when stdout's reader went away.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    _STATE.update(debug="--debug" in args, quiet=False, verbose=False)
    return _run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
