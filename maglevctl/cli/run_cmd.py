"""`maglevctl run`: execute a program (or a compiled stream) on the simulated stage."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click
from click.core import ParameterSource

from maglevctl.cli.common import (
    JSON_INDENT,
    PLOT_FORMATS,
    check_outputs,
    echo_warnings,
    fail_with_diagnostics,
    load_plant_or_exit,
    load_stage_or_exit,
    loop_options,
    messages_to_stderr,
    readable_file_or_exit,
    settle_warnings,
    stage_option,
)

MAX_SAVE_EVERY = 20_000_000
"""--save-every past the longest stream (4000 s at 5 kHz) keeps only sample 0 anyway; a larger
number is a typo (10**23 was saved as a pickled object)."""


@click.command("run")
@click.argument("source", type=click.Path(), metavar="PROGRAM|STREAM.npz")  # checked by readable_file_or_exit
@stage_option
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=None,
              help="Noise seed, a non-negative integer (default: the stage's noise.seed).")
@click.option("--ideal", is_flag=True, help="No sensor noise, no sensor or DAC quantisation.")
@loop_options
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@click.option("--sites", "show_sites", is_flag=True, help="Add the per-site table to the text report.")
@click.option("-q", "--quiet", is_flag=True,
              help="Print the verdict line only (warnings and errors still go to stderr); the exit status is the same.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.png",
              help="Draw the program's experiments as the paper does: steps, paths with their contour error, "
                   "velocity profiles, the site map (.png, .svg or .pdf).")
@click.option("--html", "html_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.html",
              help="Write a self-contained interactive report (verdict, tables, zoomable plots, clickable site map).")
@click.option("--save", "save_path", type=click.Path(dir_okay=False), default=None, metavar="RESULT.npz",
              help="Write the time series: t, pos (the setpoint, named as in a compiled stream), measured, true, "
                   "control, phase_currents, power, line (N rows; poses N x 6 in SI).")
@click.option("--save-every", type=click.IntRange(1, MAX_SAVE_EVERY), default=None,
              help=f"Keep every N-th sample in --save (default 1: all; 1 to {MAX_SAVE_EVERY:,}).")
@click.option("--learn", "learn_n", type=click.IntRange(1, 20), default=None, metavar="N",
              help="Iterative learning control: run N + 1 times, learning a feedforward wrench from each "
                   "run's error (with --feedforward unless --feedforward=ma is given); report every trial.")
@click.option("--learned", "learned_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.npz",
              help="Start from (or, without --learn, run with) the feedforward --save-learned wrote.")
@click.option("--save-learned", "save_learned", type=click.Path(dir_okay=False), default=None, metavar="FILE.npz",
              help="Write the learned feedforward the last trial ran with.")
def run(source, stage_path, seed, ideal, feedforward, commutation, settle_m, plant_path, as_json, show_sites, quiet,
        plot_path, html_path, save_path, save_every, learn_n, learned_path, save_learned):
    """Run PROGRAM on the simulated stage and report tracking error and coil power.

    The program is compiled and checked first; on any violation nothing runs and the
    diagnostics of `maglevctl check` are printed. A stream written by `maglevctl compile`
    runs once it passes every limit check of the stage it runs on. The stage starts levitated at rest at the stream's first pose (the home
    pose for a program). Tracking error is the actual (true) pose minus the setpoint.

    Long programs run in 50,000-sample chunks (10 s of stage time), so memory stays bounded:
    a one-hour step-and-repeat program peaks at under 300 MB resident, most of it the
    imports (python benchmarks/bench_run.py --hour measures it). --save holds its series
    in memory: decimate it with --save-every for long programs.

    The report leads with its verdict: ok, FAULT (the fault, its time and line) or FAIL
    (sites that timed out or were exposed out of spec). Then tracking error, coil power, each
    statement, a summary of the sites (--sites: every site) and the noise at rest.

    --seed with --ideal is a usage error: an ideal run draws nothing at random. --settle is
    the window of the sites whose statement gives no settle=; a statement's own settle= wins,
    and a warning (W-settle) says so when --settle was given.

    Exit status: 0 ok, 1 program error, limit violation, fault, or a site that timed out or
    was exposed out of spec; 2 usage error (also a PROGRAM or STREAM path that is missing, a
    directory or unreadable).

    \b
    Examples:
      maglevctl run programs/wafer.prog
      maglevctl run programs/wafer.prog --sites
      maglevctl run programs/backforth.prog --feedforward --plot backforth.png
      maglevctl run programs/wafer.prog --html wafer.html
      maglevctl compile programs/circle.prog -o circle.npz && maglevctl run circle.npz --json --seed 3
    """
    from maglevctl.api import run_program
    from maglevctl.plots import TRACE_POINTS
    from maglevctl.text import escape

    outputs = dict(plot_path=plot_path, html_path=html_path, save_path=save_path, save_learned=save_learned)
    feedforward = _check_options(source, stage_path, plant_path, learned_path, feedforward, seed, ideal, as_json,
                                 show_sites, quiet, save_every, learn_n, **outputs)
    to_stderr = messages_to_stderr(*outputs.values())  # the report must not land inside an output
    readable_file_or_exit(source, "stream" if source.lower().endswith(".npz") else "program")
    stage = load_stage_or_exit(stage_path)
    plant = load_plant_or_exit(plant_path, stage)
    prog, warnings = _load_or_refuse(source, stage, as_json, settle_m)
    sp = prog.stream

    # on an interactive terminal, a progress bar once the run has taken a second
    progress = _progress_bar(len(sp)) if sys.stderr.isatty() and not quiet else None
    learned = _learned_or_exit(learned_path, sp) if learned_path else None
    if not quiet and not as_json:
        _say_if_compiling()
    try:  # warm_up: one sample first, so that the speed printed below is the simulation's own
        ran = run_program(prog, stage, seed=seed, ideal=ideal, feedforward=feedforward, commutation=commutation,
                          settle_m=settle_m, plant=plant, learned=learned, learn=learn_n, warm_up=True,
                          save_every=(save_every or 1) if save_path else None, progress=progress,
                          trace_points=TRACE_POINTS if plot_path or html_path else None)
    except ValueError as exc:
        if not learn_n:
            raise
        raise click.BadParameter(str(exc), param_hint="--learn") from None
    if progress:
        progress(len(sp), len(sp), finished=True)
    title = f"{escape(source)}: {'ideal' if ideal else f'seed {ran.result.seed}'}{', feedforward' if feedforward else ''}"
    _write_outputs(ran, sp, stage, source, title, save_every or 1, **outputs)
    ok = _report(ran, source, stage, warnings, as_json=as_json, quiet=quiet, show_sites=show_sites, err=to_stderr)
    if not ok:  # a fault, or a site that timed out or was exposed out of spec
        sys.exit(1)


def _check_options(source, stage_path, plant_path, learned_path, feedforward, seed, ideal, as_json, show_sites, quiet,
                   save_every, learn_n, plot_path, html_path, save_path, save_learned):
    """Usage errors before anything is read; the feedforward in force (--learn and --learned
    add to the model feedforward, so they switch it on)."""
    check_outputs([("--plot", plot_path, PLOT_FORMATS), ("--html", html_path, (".html",)), ("--save", save_path, (".npz",)),
                   ("--save-learned", save_learned, (".npz",))],
                  inputs=(source, stage_path, plant_path, learned_path))
    if save_learned and not learn_n:
        raise click.BadParameter("only applies with --learn N", param_hint="--save-learned")
    if source.lower().endswith(".csv"):
        raise click.BadParameter("streams run from .npz (maglevctl compile -o FILE.npz); .csv is for reading",
                                 param_hint="PROGRAM|STREAM.npz")
    if save_every is not None and save_path is None:
        raise click.BadParameter("only applies with --save", param_hint="--save-every")
    _refuse_conflicts(seed, ideal, as_json, show_sites, quiet)
    if (learn_n or learned_path) and feedforward is None:
        return "full"
    return feedforward


def _load_or_refuse(source, stage, as_json: bool, settle_m: float):
    """The Program of ``source`` and its warnings (shown here); on a program error or a
    refused stream the diagnostics (on stdout too with --json, as check --json gives them), exit 1."""
    from maglevctl import strictjson
    from maglevctl.api import load
    from maglevctl.diagnostics import DiagnosticError

    try:
        prog = load(source, stage)
    except DiagnosticError as err:
        if as_json:
            from maglevctl.check.report import diagnostic_json

            click.echo(strictjson.dumps({"ok": False, "program": source, "ran": False,
                                          "diagnostics": [diagnostic_json(d) for d in err.diagnostics]},
                                         indent=JSON_INDENT))
        fail_with_diagnostics(err, getattr(err, "sources", None))
    warnings = list(prog.warnings)
    if click.get_current_context().get_parameter_source("settle_m") is not ParameterSource.DEFAULT:
        warnings += settle_warnings(prog.stream, settle_m)
    echo_warnings(warnings, prog.sources)
    return prog, warnings


def _write_outputs(ran, sp, stage, source, title, save_every, plot_path, html_path, save_path, save_learned) -> None:
    """--save-learned, --save, --plot and --html, each written atomically."""
    from maglevctl.io import atomic_path
    from maglevctl.text import escape

    result = ran.result
    if save_learned:
        from maglevctl.run.learn import save

        save(save_learned, ran.trials.wrench, sp)
    if save_path:
        import numpy as np

        with atomic_path(save_path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, every=np.int64(save_every), **(result.series or {}))
    if plot_path:
        from maglevctl.plots.figure import plot_run

        with atomic_path(plot_path) as tmp:
            plot_run(result, tmp, fmt=Path(plot_path).suffix.lower()[1:], title=title, stage=stage)
    if html_path:
        from maglevctl.plots.html import write_html
        from maglevctl.run.text import to_text

        with atomic_path(html_path) as tmp:
            write_html(result, tmp, title, to_text(result, escape(source), escape(stage.source)))


def _report(ran, source, stage, warnings, *, as_json: bool, quiet: bool, show_sites: bool, err: bool) -> bool:
    """Print the report (JSON, the verdict line, or the text with the speed line); True when ok."""
    from maglevctl import strictjson
    from maglevctl.run.report import to_json
    from maglevctl.run.text import to_text, verdict_line
    from maglevctl.text import escape

    result, trials, load, wall = ran.result, ran.trials, ran.load_s, ran.wall_s
    out = to_json(result, source, stage.source)
    if trials is not None:
        from maglevctl.run.report import learning_json

        out["learning"] = learning_json(trials)
    if as_json:
        from maglevctl.check.report import diagnostic_json

        out["wall_s"] = wall
        out["load_s"] = load
        out["warnings"] = [diagnostic_json(d) for d in warnings]  # as in check --json
        click.echo(strictjson.dumps(out, indent=JSON_INDENT), err=err)
    elif quiet:
        click.echo(verdict_line(escape(source), out), err=err)
    else:
        if trials is not None:
            from maglevctl.run.text import learning_text

            click.echo(learning_text(trials), err=err)
        click.echo(to_text(result, escape(source), escape(stage.source), sites=show_sites), nl=False, err=err)
        speed = result.n_run * result.period_s / max(wall, 1e-9)
        click.echo(f"  simulated {result.n_run * result.period_s:.3f} s in {wall:.3f} s wall"
                   + (f" ({speed:.0f}x real time)" if speed >= 1 else "")
                   + f", after {load:.2f} s loading the compiled loop", err=err)
    return bool(out["ok"])


def _refuse_conflicts(seed, ideal, as_json, show_sites, quiet) -> None:
    """Options that cannot all hold are usage errors (exit 2), never dropped without a word."""
    if ideal and seed is not None:
        raise click.UsageError("--seed has no effect with --ideal: an ideal run draws no noise; give one or the other")
    if quiet and (as_json or show_sites):
        raise click.UsageError(f"--quiet prints the verdict line only; it does not go with "
                               f"{'--json' if as_json else '--sites'}")
    if show_sites and as_json:
        raise click.UsageError("--sites adds the per-site table to the text report; --json always lists the sites")


RUN_REDUCTIONS = (("maglevctl.run.fused", "_reduce"), ("maglevctl.run.sites", "_site_pass"),
                  ("maglevctl.run.sites", "_finish"))
"""The compiled reductions a run calls besides the simulator (sim/jit.py)."""


def _say_if_compiling() -> None:
    """One line before the first run after an install, which compiles the loop for seconds."""
    from maglevctl.sim.jit import COMPILING, LOOP_FUNCTIONS, is_cold

    if is_cold(LOOP_FUNCTIONS + RUN_REDUCTIONS):
        click.echo(COMPILING, err=True)


def _learned_or_exit(path, sp):
    """The learned feedforward at ``path`` for the stream ``sp``; a usage error if it is not one."""
    from maglevctl.run.learn import load

    readable_file_or_exit(path, "learned feedforward")
    try:
        return load(path, sp)
    except ValueError as exc:
        raise click.BadParameter(f"'{path}': {exc}", param_hint="--learned") from None


PROGRESS_AFTER_S = 1.0
"""The progress bar appears once a run has taken this long (short runs print no bar at all)."""


def _progress_bar(total: int):
    start = time.perf_counter()
    shown = False

    def show(done: int, n: int, finished: bool = False):
        nonlocal shown
        el = time.perf_counter() - start
        if not shown and el < PROGRESS_AFTER_S:
            return  # nothing drawn yet: a run done within a second leaves no trace
        shown = True
        frac = done / max(n, 1)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r  [{bar:<30}] {100 * frac:5.1f} %  {el:5.1f} s")
        if finished:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show
