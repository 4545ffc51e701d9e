"""Options and error handling shared by the commands."""

from __future__ import annotations

import sys

import click

from maglevctl.diagnostics import DiagnosticError, render_all


def stage_option(f):
    return click.option(
        "--stage", "stage_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.toml",
        help="Stage description: keys set here override the built-in paper stage.",
    )(f)


def load_stage_or_exit(path):
    """The effective stage; a bad stage file is a usage error (exit 2) naming key and file."""
    from maglevctl.stage import StageError, load_stage

    try:
        return load_stage(path)
    except StageError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)


def readable_file_or_exit(path, what: str) -> None:
    """Exit 2 with one ``error:`` line naming ``path`` unless it is a file we can open.

    A missing path, a directory or an unreadable file is a usage error (exit 2), as click
    treats a bad path argument; a file that opens but is not a valid ``what`` is a program
    error reported later (exit 1). The test opens the file, so permissions, ACLs and
    read-only mounts all count as they will for the real read.
    """
    import errno
    import os

    try:
        if os.path.isdir(path):
            raise IsADirectoryError(errno.EISDIR, "is a directory")
        with open(path, "rb"):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc)
        click.echo(f"error: cannot read {what} '{path}': {reason[:1].lower() + reason[1:]}", err=True)
        sys.exit(2)


def fail_with_diagnostics(err: DiagnosticError, sources: dict[str, str] | None = None) -> None:
    """Print every diagnostic to stderr and exit 1 (program errors)."""
    click.echo(render_all(err.diagnostics, sources), err=True)
    n = sum(d.severity == "error" for d in err.diagnostics)
    click.echo(f"{n} error{'s' if n != 1 else ''}", err=True)
    sys.exit(1)


def echo_warnings(diagnostics, sources: dict[str, str] | None = None) -> None:
    """Print the warnings among ``diagnostics`` to stderr; they never change the exit code."""
    warns = [d for d in diagnostics if d.severity == "warning"]
    if warns:
        click.echo(render_all(warns, sources), err=True)
