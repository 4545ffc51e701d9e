"""Compiler-style diagnostics shared by every layer.

A :class:`Diagnostic` has a severity, a stable ``code`` (e.g. ``E-range``), a message that
names the offending value and the limit, and a :class:`Span` into the program text when
one exists. :func:`render` prints it like a compiler::

    wafer.prog:12:7: error[E-range]: x = 70 mm is outside the travel [-60 mm, 60 mm]
       12 | move x=70mm
          |      ^^^^^^

Layers collect diagnostics into a list and raise :class:`DiagnosticError` once, so a user
sees every problem in one pass.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Literal

Severity = Literal["error", "warning", "note"]


@dataclass(frozen=True, slots=True)
class Span:
    """A region of one source file; line and column are 1-based, end_col exclusive."""

    file: str
    line: int
    col: int
    end_line: int | None = None
    end_col: int | None = None


@dataclass(frozen=True, slots=True)
class Diagnostic:
    severity: Severity
    code: str
    message: str
    span: Span | None = None
    notes: tuple[str, ...] = ()

    def to_json(self) -> dict:
        s = self.span
        return {
            "severity": self.severity,
            "file": s.file if s else None,
            "line": s.line if s else None,
            "column": s.col if s else None,
            "code": self.code,
            "message": self.message,
            "notes": list(self.notes),
        }


class DiagnosticError(Exception):
    """One or more error diagnostics; ``diagnostics`` holds all of them, warnings too."""

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        first = next((d for d in self.diagnostics if d.severity == "error"), None)
        super().__init__(first.message if first else "error")


@dataclass
class Sink:
    """A collector that layers append to; ``raise_if_errors`` raises them all at once."""

    items: list[Diagnostic] = field(default_factory=list)

    def error(self, code: str, message: str, span: Span | None = None, *notes: str) -> None:
        self.items.append(Diagnostic("error", code, message, span, tuple(notes)))

    def warning(self, code: str, message: str, span: Span | None = None, *notes: str) -> None:
        self.items.append(Diagnostic("warning", code, message, span, tuple(notes)))

    @property
    def has_errors(self) -> bool:
        return any(d.severity == "error" for d in self.items)

    def raise_if_errors(self) -> None:
        if self.has_errors:
            raise DiagnosticError(self.items)


def render(diag: Diagnostic, sources: dict[str, str] | None = None) -> str:
    """Text of one diagnostic; ``sources`` maps file name to its text for the caret line."""
    s = diag.span
    head = f"{s.file}:{s.line}:{s.col}: " if s else ""
    out = [f"{head}{diag.severity}[{diag.code}]: {diag.message}"]
    text = sources.get(s.file) if (s and sources) else None
    if s and text is not None:
        lines = text.splitlines()
        if 1 <= s.line <= len(lines):
            src = lines[s.line - 1].expandtabs(1)
            gutter = f"{s.line:>5} | "
            out.append(gutter + src)
            end = s.end_col if (s.end_col and (s.end_line in (None, s.line))) else None
            width = max(1, (end - s.col) if end else 1)
            width = min(width, max(1, len(src) - s.col + 1))
            out.append(" " * (len(gutter) - 2) + "| " + " " * (s.col - 1) + "^" * width)
    for n in diag.notes:
        out.append(f"  = note: {n}")
    return "\n".join(out)


def render_all(diags: Iterable[Diagnostic], sources: dict[str, str] | None = None) -> str:
    return "\n".join(render(d, sources) for d in diags)
