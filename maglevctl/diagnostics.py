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

from maglevctl.text import escape, split_lines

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


SHOWN_COLUMNS = 120
"""A longer source line is shown as this many characters around the caret, cut with '...':
every diagnostic prints in bounded space, however long its line."""


def render(diag: Diagnostic, sources: dict[str, str] | None = None) -> str:
    """Text of one diagnostic; ``sources`` maps file name to its text for the caret line.

    Everything that comes from the user (file name, message, source line) is escaped
    (maglevctl.text.escape), so no diagnostic spans more lines than it means to.
    """
    return _render(diag, _Lines(sources))


def render_all(diags: Iterable[Diagnostic], sources: dict[str, str] | None = None, limit: int | None = None) -> str:
    """Text of every diagnostic (at most ``limit``, then a line that counts the rest).

    Each source is split into lines once, so the cost is linear in the diagnostics and the
    source, not their product.
    """
    lines = _Lines(sources)
    diags = list(diags)
    shown = diags if limit is None else diags[:limit]
    out = [_render(d, lines) for d in shown]
    if len(diags) > len(shown):
        out.append(f"... and {len(diags) - len(shown)} more diagnostics, not shown")
    return "\n".join(out)


class _Lines:
    """file name -> its lines (text.split_lines), split on first use."""

    def __init__(self, sources: dict[str, str] | None):
        self.sources, self.split = sources or {}, {}

    def get(self, file: str, line: int) -> str | None:
        if file not in self.split:
            text = self.sources.get(file)
            self.split[file] = None if text is None else split_lines(text)
        lines = self.split[file]
        return lines[line - 1] if lines is not None and 1 <= line <= len(lines) else None


def _render(diag: Diagnostic, lines: _Lines) -> str:
    s = diag.span
    head = f"{escape(s.file)}:{s.line}:{s.col}: " if s else ""
    out = [f"{head}{diag.severity}[{diag.code}]: {escape(diag.message)}"]
    raw = lines.get(s.file, s.line) if s and s.line is not None else None
    if raw is not None:
        raw = raw.expandtabs(1)  # a tab is one column, as the parser counts it
        end = s.end_col if (s.end_col and (s.end_line in (None, s.line))) else None
        # columns in the escaped line: each character is as wide as its escape
        c0 = len(escape(raw[:s.col - 1]))
        c1 = len(escape(raw[:max(s.col, end or 0) - 1])) if end else c0 + 1
        src = escape(raw)
        width = min(max(1, c1 - c0), max(1, len(src) - c0))
        if len(src) > SHOWN_COLUMNS:
            a = max(0, min(c0 - SHOWN_COLUMNS // 3, len(src) - SHOWN_COLUMNS))
            cut = src[a:a + SHOWN_COLUMNS]
            src = ("..." if a else "") + cut + ("..." if a + SHOWN_COLUMNS < len(src) else "")
            c0 = c0 - a + (3 if a else 0)
            width = max(1, min(width, SHOWN_COLUMNS - (c0 - (3 if a else 0))))
        gutter = f"{s.line:>5} | "
        out.append(gutter + src)
        out.append(" " * (len(gutter) - 2) + "| " + " " * c0 + "^" * width)
    for n in diag.notes:
        out.append(f"  = note: {escape(n)}")
    return "\n".join(out)
