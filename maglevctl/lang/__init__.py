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
from maglevctl.lang.lower import lower, lower_partial
from maglevctl.lang.parser import parse, parse_partial

__all__ = ["parse", "lower", "load_program", "compile_text"]


def compile_text(text: str, file: str, stage, base_dir: Path | None = None, *, order_sites=None):
    """Parse and lower ``text`` in one pass: syntax and semantic errors are reported together.

    Lines with syntax errors are left out of the lowering (and names they would have defined
    are not reported as undefined), so one run shows every problem.
    """
    program, syntax = parse_partial(text, file)
    return lower_partial(program, stage, base_dir=base_dir, prior=syntax, order_sites=order_sites)


def load_program(path, stage, *, order_sites=None):
    """Read and compile the program file at ``path``; CSV paths in it are relative to it."""
    path = Path(path)
    name = str(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(21, "is a directory")
        text = path.read_text(encoding="utf-8").removeprefix("\ufeff")  # a BOM from Windows editors
    except UnicodeDecodeError as exc:
        head = exc.object[:exc.start]  # the bytes before the bad one: its line and column
        line, col = head.count(b"\n") + 1, exc.start - (head.rfind(b"\n") + 1) + 1
        _fail(name, f"cannot read program '{name}': not UTF-8 text (byte {exc.start})", line, col)
    except OSError as exc:
        _fail(name, f"cannot read program '{name}': {exc.strerror or exc}")
    return compile_text(text, name, stage, base_dir=path.parent, order_sites=order_sites)


def _fail(name: str, message: str, line: int = 1, col: int = 1):
    err = DiagnosticError([Diagnostic("error", "E-file", message, Span(name, line, col))])
    err.sources = {}  # type: ignore[attr-defined]
    raise err
