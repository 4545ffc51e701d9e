"""The motion language front end: source text -> AST with spans -> motion IR.

Public API (see docs/language.md for the language itself)::

    parse(text, file) -> ast.Program                  # raises DiagnosticError: all syntax errors
    lower(program, stage, *, base_dir=None, order_sites=None) -> ir.MotionProgram   # all semantic errors
    load_program(path, stage, *, order_sites=None) -> ir.MotionProgram   # reads the file; a missing file too
    compile_text(text, file, stage, base_dir=None, *, order_sites=None) -> ir.MotionProgram

``order_sites`` is the ordering pass for the sites that an order by move time is to visit
(``wafer order=fastest``): ``order_sites(order, sites) -> list[int]``. The front end knows no
move times; ``maglevctl.pipeline.site_orderer(stage)`` is the pass on the planner's, and
without one those sites keep the serpentine order (see ``lower.lower_partial``).

Every DiagnosticError raised here also carries ``.sources`` (file name -> text, the program
and any site CSV it read) so that ``render_all(err.diagnostics, err.sources)`` shows the
caret lines.
"""

from __future__ import annotations

from pathlib import Path

from maglevctl.diagnostics import Diagnostic, DiagnosticError, Span
from maglevctl.io import InputTooLarge, read_capped
from maglevctl.lang.lower import lower, lower_partial
from maglevctl.lang.parser import parse, parse_partial
from maglevctl.text import line_col

__all__ = ["parse", "lower", "load_program", "compile_text"]


def compile_text(text: str, file: str, stage, base_dir: Path | None = None, *, order_sites=None):
    """Parse and lower ``text`` in one pass: syntax and semantic errors are reported together.

    Lines with syntax errors are left out of the lowering (and names they would have defined
    are not reported as undefined), so one run shows every problem.
    """
    program, syntax = parse_partial(text, file)
    return lower_partial(program, stage, base_dir=base_dir, prior=syntax, order_sites=order_sites)


MAX_PROGRAM_BYTES = 2_000_000
"""Longest program file read (docs/language.md, caps); /dev/zero stops here too. The parser
takes up to 7 us a byte on dense input, so a program at the cap parses within 15 s."""


def load_program(path, stage, *, order_sites=None):
    """Read and compile the program file at ``path``; CSV paths in it are relative to it."""
    path = Path(path)
    name = str(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(21, "is a directory")
        not_program = _not_a_program(path)
        if not_program:
            _fail(name, f"'{name}' {not_program}")
        data = read_capped(path, MAX_PROGRAM_BYTES, "program")
        text = data.decode("utf-8").removeprefix("\ufeff")  # a BOM from Windows editors
    except InputTooLarge as exc:
        _fail(name, str(exc), code="E-too-large")
    except UnicodeDecodeError as exc:
        # the line and column of the bad byte, lines ended as the parser ends them
        head = exc.object[:exc.start].decode("utf-8")
        line, col = line_col(head, len(head))
        _fail(name, f"cannot read program '{name}': not UTF-8 text (byte {exc.start})", line, col)
    except OSError as exc:
        _fail(name, f"cannot read program '{name}': {exc.strerror or exc}")
    return compile_text(text, name, stage, base_dir=path.parent, order_sites=order_sites)


STREAM_CSV_HEAD = b"t_s,x_m,"
"""How the .csv that `maglevctl compile` writes begins (plan/export.py)."""


def _not_a_program(path: Path) -> str | None:
    """What ``path`` is when it is a stream `maglevctl compile` wrote (or another zip
    archive) instead of a program, with what to do about it; None for anything else."""
    with open(path, "rb") as fh:
        head = fh.read(len(STREAM_CSV_HEAD))
    if head.startswith(b"PK\x03\x04"):
        if path.suffix.lower() != ".npz":
            return "is a zip archive, not a program (a motion program is a text file)"
        return (f"is a compiled setpoint stream (.npz), not a program: `maglevctl check {path}` checks it and "
                f"`maglevctl run {path}` runs it; compile reads the program it was compiled from")
    if head == STREAM_CSV_HEAD:
        return ("is a compiled setpoint stream (.csv), not a program: `maglevctl check` and `run` read the .npz "
                "form (maglevctl compile PROGRAM -o FILE.npz); compile reads the program it was compiled from")
    return None


def _fail(name: str, message: str, line: int = 1, col: int = 1, code: str = "E-file"):
    err = DiagnosticError([Diagnostic("error", code, message, Span(name, line, col))])
    err.sources = {}  # type: ignore[attr-defined]
    raise err
