"""`maglevctl stage`: print the effective stage description."""

from __future__ import annotations

import click

from maglevctl.cli.common import load_stage_or_exit, stage_option


@click.command("stage")
@stage_option
def stage(stage_path):
    """Print the effective stage description as TOML.

    Keys from --stage FILE.toml are laid over the built-in paper stage; the output keeps
    the built-in file's citations and marks every overridden key.

    \b
    Examples:
      maglevctl stage
      maglevctl stage --stage examples/heavy.toml > effective.toml
    """
    from maglevctl.stage import to_toml

    click.echo(to_toml(load_stage_or_exit(stage_path)), nl=False)
