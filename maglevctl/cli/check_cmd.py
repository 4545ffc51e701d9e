"""`maglevctl check`: parse, compile and check a program against every limit."""

from __future__ import annotations

import sys

import click
from click.core import ParameterSource

from maglevctl.cli.common import (JSON_INDENT, PLOT_FORMATS, SHOWN_DIAGNOSTICS, check_outputs, fail_with_diagnostics,
                                  load_plant_or_exit, load_stage_or_exit, loop_options, plot_preview_to,
                                  readable_file_or_exit, settle_warnings, stage_option)


@click.command("check")
@click.argument("program", type=click.Path(), metavar="PROGRAM|STREAM.npz")  # checked by readable_file_or_exit
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON (SI units).")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.png",
              help="Draw the planned path and its speed, acceleration and jerk against the limits, without "
                   "simulating (.png, .svg or .pdf; drawn when the limits are broken too).")
@stage_option
@loop_options
def check(program, as_json, plot_path, stage_path, feedforward, commutation, settle_m, plant_path):
    """Parse, compile and check PROGRAM (or a compiled STREAM.npz) against every limit of the stage.

    Travel, vertical range and every vertical sensor reading, angles, planar speed, per-axis
    speed, acceleration and jerk, and the phase currents for the planned accelerations plus
    gravity are checked at their exact extrema (a stream: at every sample). Prints
    compiler-style diagnostics and the peaks, each with its line and time, against the limit
    in force there. A program that passes is then run on the linear closed loop
    (controllers, delay, ZOH plant, no noise; --feedforward, --plant as run takes them), its
    sites waiting for in-position as run does: where the predicted true pose leaves the soft
    range by more than the stage's noise margin, or its phase current passes the amplifier
    limit, is an error (past the hard range: run would fault); the predicted settle per
    site, duration (duration_s in --json) and throughput. Sites predicted to time out are
    warnings (W-timeout).

    Exit status: 0 clean, 1 program error or limit violation, 2 usage error (also a
    PROGRAM path that is missing, a directory or unreadable).

    \b
    Examples:
      maglevctl check programs/wafer.prog
      maglevctl check programs/circle.prog --json
      maglevctl check programs/star.prog --stage examples/heavy.toml
      maglevctl check programs/star.prog --plot star-plan.png
      maglevctl check circle.npz
    """
    from maglevctl import strictjson
    from maglevctl.check.report import diagnostic_json
    from maglevctl.diagnostics import DiagnosticError, render_all
    from maglevctl.pipeline import build
    from maglevctl.text import escape

    check_outputs([("--plot", plot_path, PLOT_FORMATS)], inputs=(program, stage_path, plant_path))
    is_stream = program.lower().endswith(".npz")
    readable_file_or_exit(program, "stream" if is_stream else "program")
    stage = load_stage_or_exit(stage_path)
    plant = load_plant_or_exit(plant_path, stage)
    try:
        b = (check_stream(program, stage, bool(feedforward), settle_m, plant) if is_stream else
             build(program, stage, predict=True, feedforward=bool(feedforward), settle_m=settle_m, plant=plant,
                   lazy=True))
    except DiagnosticError as err:
        if as_json:
            from maglevctl.check.report import stage_limits_json

            click.echo(strictjson.dumps({"ok": False, "duration_s": None, "samples": 0,
                                         "diagnostics": [diagnostic_json(d) for d in err.diagnostics],
                                         "limits": stage_limits_json(stage), "program_limits": None,
                                         "peaks": None, "peak_at": None, "limit_at_peak": None,
                                         "predicted": None}, indent=JSON_INDENT))
            sys.exit(1)
        fail_with_diagnostics(err, getattr(err, "sources", None))
    rep = b.check
    given = click.get_current_context().get_parameter_source("settle_m") is not ParameterSource.DEFAULT
    extra = settle_warnings(b.stream, settle_m) if given and getattr(b, "stream", None) is not None else []
    if plot_path:
        plot_preview_to(plot_path, b, program, stage)
    if as_json:
        out = rep.to_json()
        out["diagnostics"] = [*out["diagnostics"], *(diagnostic_json(d) for d in extra)]
        click.echo(strictjson.dumps(out, indent=JSON_INDENT))
    else:
        if rep.diagnostics or extra:
            click.echo(render_all([*rep.diagnostics, *extra], b.sources, limit=SHOWN_DIAGNOSTICS), err=True)
        click.echo(f"{escape(program)}: " + rep.summary())
    sys.exit(0 if rep.ok else 1)


class _Checked:
    """A checked stream in the shape of pipeline.Build, for the output above."""

    def __init__(self, check, stream=None):
        self.check = check
        self.sources: dict = {}
        self.trajectory = None  # a stream has no plan: its preview is drawn against the stage's limits
        self.stream = stream


def check_stream(path, stage, feedforward: bool, settle_m, plant):
    """A compiled stream checked against every limit of ``stage`` at each sample, then, if it
    passes, predicted on the linear loop as a program is."""
    from maglevctl.check.limits import check_setpoints
    from maglevctl.pipeline import load_stream, with_prediction

    sp = load_stream(path, stage)
    rep = check_setpoints(sp, stage)
    if rep.ok:
        rep = with_prediction(rep, stage, sp, feedforward, settle_m, plant)
    return _Checked(rep, sp)
