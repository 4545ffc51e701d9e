"""`maglevctl model`: the paper's figures beside the model's, computed from the stage."""

from __future__ import annotations

import sys

import click

from maglevctl.cli.common import (PLOT_FORMATS, check_outputs, load_plant_or_exit, load_stage_or_exit,
                                  messages_to_stderr, stage_option)



@click.command("model")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON instead of the table.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              metavar="FILE.png", help="Also draw Bode plots of the loops and the step responses (.png, .svg or .pdf).")
@click.option("--linear-only", is_flag=True,
              help="Skip the nonlinear step simulations; step figures come from the linear 5 kHz loop.")
@click.option("--noisy", is_flag=True, help="Also run the steps with noise on (the stage's seed).")
@stage_option
@click.option("--plant", "plant_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.toml",
              help="A true plant apart from the stage (keys on top of --stage): the margins of the stage's "
                   "controllers on it, beside the nominal loop's.")
def model(as_json, plot_path, linear_only, noisy, stage_path, plant_path):
    """Put every figure the paper states beside the model's own, computed at run time.

    Constants (force constant, force quantum), hover forces, phase currents, coil power
    and W/N, the six loops (phase margin, crossover, dominant closed-loop poles) for the
    continuous design and for the loop as implemented at 5 kHz (ZOH plant, computation
    delay), the discrete root mapping, and the paper's step responses (5 um in x, 20 um in
    y, 10 um in z from 1.5 um) on the full nonlinear model, with the linear loop beside.

    \b
    Examples:
      maglevctl model
      maglevctl model --json > model.json
      maglevctl model --plot loops.png
      maglevctl model --stage examples/heavy.toml --json
      maglevctl model --plant examples/heavy.toml --linear-only
    """
    from maglevctl import strictjson
    from maglevctl.physics.loops import LoopError
    from maglevctl.paper import compare as report
    from maglevctl.text import escape

    # before the model is computed: a folder that cannot be written is a usage error at once
    check_outputs([("--plot", plot_path, PLOT_FORMATS)], inputs=(stage_path,))
    stage = load_stage_or_exit(stage_path)
    plant = load_plant_or_exit(plant_path, stage)
    try:
        rep = report.build(stage, nonlinear=not linear_only, noisy=noisy, plant=plant)
    except (LoopError, ValueError) as exc:  # e.g. a loop without crossover: the stage cannot be analysed
        click.echo(f"error: stage {escape(stage.source)}: {escape(str(exc))}", err=True)
        sys.exit(1)
    if plot_path is not None:
        from maglevctl.paper.plots import plot

        plot(rep, plot_path)  # an OSError is one line, exit 1 (maglevctl.io.OutputError)
    to_stderr = messages_to_stderr(plot_path)
    if as_json:
        click.echo(strictjson.dumps(rep.to_json(), indent=1), err=to_stderr)
    else:
        click.echo(report.format_table(rep), nl=False, err=to_stderr)
        if plot_path is not None:
            click.echo(f"wrote {escape(plot_path)}", err=to_stderr)
