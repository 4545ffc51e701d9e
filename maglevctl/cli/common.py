"""Options and error handling shared by the commands."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import click

from maglevctl.diagnostics import DiagnosticError, render_all

PLOT_FORMATS = (".png", ".svg", ".pdf")
"""Suffixes a --plot may end in; the plot is written in the format its suffix names."""

JSON_INDENT = 2
"""Every command's --json is indented by this much."""

_BARE_NUMBER = re.compile(r"[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?")
_TRAILING_UNIT = re.compile(r"[A-Za-zµμ]+$")


class LengthParam(click.ParamType):
    """A length with its unit ("50nm", "2.5mm", "1e-3m") -> metres (float).

    ``positive`` rejects zero and negative lengths ("must be positive, got 0nm"); without it
    the sign is left to the library, whose messages name the quantity. :meth:`parse` and
    :meth:`parse_pair` serve option callbacks that accept a length among other forms, e.g.
    ``--field 10x12mm``, where a bare first number takes the unit of the second.
    """

    name = "LENGTH"

    def __init__(self, positive: bool = False):
        self.positive = positive

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        return self.parse(value, param, ctx)

    def parse(self, text: str, param=None, ctx=None, unit_hint: str | None = None) -> float:
        """``text`` in metres; a bare number takes ``unit_hint`` when one is given."""
        from maglevctl.units import LENGTH, UnitError, parse_quantity

        t = text.strip()
        if unit_hint and _BARE_NUMBER.fullmatch(t):
            t += unit_hint  # "10x12mm": the first number takes the second's unit
        try:
            v = parse_quantity(t, LENGTH)
        except UnitError as exc:
            self.fail(str(exc), param, ctx)
        if not math.isfinite(v):
            self.fail(f"{text.strip()} is not a finite length", param, ctx)
        if self.positive and not v > 0:
            self.fail(f"must be positive, got {text}", param, ctx)
        return v

    def parse_pair(self, text: str, sep: str, what: str, param=None, ctx=None) -> tuple[float, float]:
        """Two lengths joined by ``sep`` ("10mmx12mm", "10x12mm", "2.5mm,0mm") in metres."""
        parts = text.split(sep)
        if len(parts) != 2:
            self.fail(f"{what} must be two lengths separated by '{sep}', e.g. 10mm{sep}12mm; got '{text}'", param, ctx)
        m = _TRAILING_UNIT.search(parts[1].strip())
        hint = m.group(0) if m else None
        return self.parse(parts[0], param, ctx, hint), self.parse(parts[1], param, ctx, hint)


def loop_options(f):
    """--feedforward, --commutation, --settle and --plant: how the loop runs (run, sweep) or is
    predicted (check, compile)."""
    f = click.option("--plant", "plant_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.toml",
                     help="The true plant the simulator integrates: keys set here override the stage "
                          "(--stage) for the plant only; the controller and the feedforward keep the stage's.")(f)
    f = click.option("--settle", "settle_m", type=LengthParam(positive=True), default="50nm", show_default=True,
                     help="In-position window on x and y for the sites whose program gives no settle=.")(f)
    f = click.option("--commutation", type=click.Choice(["measured", "predicted"]), default=None,
                     help="Commutate at the measured pose (the paper's loop) or at the pose predicted for "
                          "when the force acts (default: the stage's controllers.commutation).")(f)
    return click.option("--feedforward", type=click.Choice(["full", "ma"]), is_flag=False, flag_value="full",
                        default=None,
                        help="Add feedforward to the paper's feedback loop: m*a and J*alpha with the term that "
                             "cancels the commutation lag (--feedforward), or m*a and J*alpha alone "
                             "(--feedforward=ma).")(f)


def load_plant_or_exit(path, stage):
    """The true plant: the keys of ``path`` on top of the nominal ``stage``; None without a
    path. A bad plant file is a usage error (exit 2), as a bad stage file is."""
    if path is None:
        return None
    from maglevctl.physics.loopcheck import load_checked_stage
    from maglevctl.stage import StageError

    try:
        return load_checked_stage(path, base=stage)
    except StageError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)


def stage_option(f):
    return click.option(
        "--stage", "stage_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.toml",
        help="Stage description: keys set here override the built-in paper stage.",
    )(f)


def load_stage_or_exit(path):
    """The effective stage; a bad stage file is a usage error (exit 2) naming key and file."""
    from maglevctl.physics.loopcheck import load_checked_stage
    from maglevctl.stage import StageError
    from maglevctl.text import escape

    try:
        return load_checked_stage(path)
    except StageError as exc:
        click.echo(f"error: {escape(str(exc))}", err=True)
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
        from maglevctl.text import escape

        reason = exc.strerror or str(exc)
        click.echo(f"error: cannot read {what} '{escape(str(path))}': {reason[:1].lower() + reason[1:]}", err=True)
        sys.exit(2)


def check_outputs(outputs, inputs=()) -> None:
    """Refuse bad output paths as usage errors (exit 2) before any work is done.

    ``outputs``: (option, path or None, allowed suffixes or None) per output option;
    ``inputs``: the paths the command reads (None ones are skipped). Refused: an empty path,
    a wrong suffix, a place that cannot be written (maglevctl.io.check_writable), an output
    that is one of the inputs, or two outputs that are one file; the same file is the same
    st_dev/st_ino, so symlinks and hard links count.
    """
    import os

    from maglevctl.io import check_writable, is_direct, same_regular_file
    from maglevctl.text import escape

    given = [(opt, path, kinds) for opt, path, kinds in outputs if path is not None]
    for opt, path, kinds in given:
        shown = escape(path)
        if not path.strip():
            raise click.BadParameter("the path is empty", param_hint=opt)
        if kinds and Path(path).suffix.lower() not in kinds:
            raise click.BadParameter(f"'{shown}' must end in {' or '.join(kinds)}", param_hint=opt)
        problem = check_writable(path)
        if problem:
            raise click.BadParameter(problem, param_hint=opt)
        for src in inputs:
            if src is not None and same_regular_file(path, src):
                raise click.BadParameter(f"'{shown}' is the input '{escape(str(src))}': writing it would destroy "
                                         "what is being read", param_hint=opt)
    for i, (opt, path, _) in enumerate(given):
        for opt2, path2, _ in given[i + 1:]:
            same = same_regular_file(path, path2) or (
                not is_direct(path) and os.path.realpath(path) == os.path.realpath(path2))
            if same:
                raise click.BadParameter(f"'{escape(path)}' is also the {opt2} output", param_hint=opt)


def check_output_paths(*outputs: tuple[str, str | None, tuple[str, ...]]) -> None:
    """check_outputs for commands that name no inputs: each (option, path or None, allowed
    suffixes)."""
    check_outputs(list(outputs))


def plot_preview_to(path: str, build, program: str, stage) -> None:
    """Write the preview of ``build``'s planned stream (plots/preview.py) to ``path``,
    atomically, in the format its suffix names (check --plot, compile --plot)."""
    from maglevctl.io import atomic_path
    from maglevctl.plots.preview import plot_preview
    from maglevctl.text import escape

    with atomic_path(path) as tmp:
        plot_preview(build.trajectory, build.stream, tmp, escape(program), fmt=Path(path).suffix.lower()[1:], stage=stage)


def messages_to_stderr(*outputs) -> bool:
    """True when one of ``outputs`` is this process's stdout (e.g. -o /dev/stdout): the
    command's own report then goes to stderr, so it never lands inside the output."""
    from maglevctl.io import is_stdout

    return any(p is not None and is_stdout(p) for p in outputs)


SHOWN_DIAGNOSTICS = 1000
"""At most this many diagnostics are printed, then a line counts the rest (check --json
lists them all): 200,000 bad lines would otherwise print 60 MB."""


def fail_with_diagnostics(err: DiagnosticError, sources: dict[str, str] | None = None) -> None:
    """Print the diagnostics to stderr (up to SHOWN_DIAGNOSTICS) and exit 1 (program errors)."""
    click.echo(render_all(err.diagnostics, sources, limit=SHOWN_DIAGNOSTICS), err=True)
    n = sum(d.severity == "error" for d in err.diagnostics)
    click.echo(f"{n} error{'s' if n != 1 else ''}", err=True)
    sys.exit(1)


def settle_warnings(sp, settle_m: float) -> list:
    """W-settle warnings for a --settle the user gave: one per statement whose own settle=
    sets the window of its sites instead (``sp``: the stream, whose exposures and statements
    say which)."""
    import math

    from maglevctl.diagnostics import Diagnostic, Span
    from maglevctl.units import fmt_length

    own: dict[int, list] = {}
    for e in sp.exposures:
        if not math.isnan(e.window_xy_m):
            own.setdefault(e.stmt, []).append(e.window_xy_m)
    out = []
    for stmt, windows in sorted(own.items()):
        st = sp.statements[stmt] if 0 <= stmt < len(sp.statements) else None
        span = None
        if st is not None and st.span.line >= 0:
            at = st.text.find("settle=")
            span = Span(st.span.file, st.span.line, st.span.col + max(at, 0),
                        end_col=st.span.col + at + len("settle=") if at >= 0 else None)
        shown = ", ".join(fmt_length(w) for w in sorted(set(windows)))
        n = len(windows)
        out.append(Diagnostic("warning", "W-settle", f"--settle {fmt_length(settle_m)} does not apply to the {n} "
                              f"site{'s' if n != 1 else ''} of this statement: its settle= ({shown}) sets "
                              f"{'their' if n != 1 else 'its'} in-position window", span))
    return out


def echo_warnings(diagnostics, sources: dict[str, str] | None = None) -> None:
    """Print the warnings among ``diagnostics`` to stderr; they never change the exit code."""
    warns = [d for d in diagnostics if d.severity == "warning"]
    if warns:
        click.echo(render_all(warns, sources, limit=SHOWN_DIAGNOSTICS), err=True)
