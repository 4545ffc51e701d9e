"""`maglevctl compile`: compile a program to its 5 kHz setpoint stream (.npz or .csv)."""

from __future__ import annotations

import sys

import click
from click.core import ParameterSource

from maglevctl.cli.common import (PLOT_FORMATS, check_outputs, echo_warnings, fail_with_diagnostics,
                                  load_plant_or_exit, load_stage_or_exit, loop_options, messages_to_stderr,
                                  plot_preview_to, readable_file_or_exit, settle_warnings, stage_option)


@click.command("compile")
@click.argument("program", type=click.Path(), metavar="PROGRAM")  # checked by readable_file_or_exit
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False), metavar="FILE.npz|FILE.csv",
              help="Output stream: .npz (arrays t, pos, vel, acc, jerk, line, stmt, iteration, site) or .csv.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.png",
              help="Also draw the planned path and its speed, acceleration and jerk against the limits "
                   "(.png, .svg or .pdf; drawn when the limits are broken too, though nothing is compiled then).")
@stage_option
@loop_options
def compile(program, output, plot_path, stage_path, feedforward, commutation, settle_m, plant_path):  # noqa: A001
    """Compile PROGRAM to its 5 kHz setpoint stream and write it to FILE.

    The program is checked first; when the check fails nothing is written. The .npz holds
    t (N,), pos, vel, acc, jerk (N, 6; SI, axes x y z theta psi phi), line (N,) and also
    stmt, iteration, site (N,). The .csv has one header row naming each column with its
    unit. The file is written atomically. The .npz also carries the exposure table (where
    each site waits for in-position and exposes), so `maglevctl run FILE.npz` runs the sites
    as the program does; the printed duration is the one the linear closed loop predicts
    (as `maglevctl check`, with --feedforward and --settle as run would use them).

    Exit status: 0 written, 1 program error or limit violation, 2 usage error (also a
    PROGRAM path that is missing, a directory or unreadable).

    \b
    Examples:
      maglevctl compile programs/circle.prog -o circle.npz
      maglevctl compile programs/wafer.prog -o wafer.csv --stage examples/heavy.toml
    """
    from maglevctl.diagnostics import DiagnosticError, render_all
    from maglevctl.io import writing
    from maglevctl.pipeline import build
    from maglevctl.plan.export import write_stream
    from maglevctl.text import escape

    check_outputs([("-o", output, (".npz", ".csv")), ("--plot", plot_path, PLOT_FORMATS)],
                  inputs=(program, stage_path, plant_path))
    readable_file_or_exit(program, "program")
    stage = load_stage_or_exit(stage_path)
    plant = load_plant_or_exit(plant_path, stage)
    try:
        b = build(program, stage, predict=True, feedforward=bool(feedforward), settle_m=settle_m, plant=plant)
    except DiagnosticError as err:
        fail_with_diagnostics(err, getattr(err, "sources", None))
    if plot_path:
        plot_preview_to(plot_path, b, program, stage)
    if not b.check.ok:
        click.echo(render_all(b.check.diagnostics, b.sources), err=True)
        n = sum(d.severity == "error" for d in b.check.diagnostics)
        click.echo(f"{n} error{'s' if n != 1 else ''}; nothing written", err=True)
        sys.exit(1)
    given = click.get_current_context().get_parameter_source("settle_m") is not ParameterSource.DEFAULT
    echo_warnings([*b.check.diagnostics, *(settle_warnings(b.stream, settle_m) if given else [])], b.sources)
    check_outputs([("-o", output, None)], inputs=list(b.sources))  # the site files it read, too
    with writing(output):  # the scratch folder's writes too: a full disk is one line, exit 1
        write_stream(b.stream, output)  # block by block: a long program is never whole in memory
    waits = "" if b.check.prediction is None or not b.check.prediction.waited else (
        f"; predicted {b.check.predicted_duration_s:.4f} s with the waits for in-position")
    click.echo(f"{escape(output)}: {len(b.stream)} samples, {b.check.duration_s:.4f} s{waits}",
               err=messages_to_stderr(output))
