"""Source text -> :class:`maglevctl.lang.ast.Program`, with a Span on every node.

The language is line-oriented, so recovery is too: each physical line is parsed on its own
by one LALR parser (``grammar.lark``; its tables are built once and cached, see ``tables``). A bad line
yields one diagnostic and is skipped, and parsing goes on, so every bad line is reported in
one pass. Blocks (``repeat N {`` ... ``}``) are rebuilt from the lines with a stack, which is
where unterminated blocks, stray braces and absurd nesting are caught.

Units are converted here (``10mm`` -> 0.01 with dimension LENGTH); an unknown unit is a
parse error. Whether the dimension fits the argument is the lowering's job.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache

from maglevctl.diagnostics import Diagnostic, DiagnosticError, Span
from maglevctl.lang import ast
from maglevctl.lang.tables import line_parser
from maglevctl.text import split_lines
from maglevctl.units import DIMENSIONLESS, UnitError, parse_unit, scale

MAX_DEPTH = 8
"""Deepest allowed nesting of ``repeat`` blocks."""

MAX_TUPLE_DEPTH = 8
"""Deepest allowed nesting of parentheses in a value (the language needs one level)."""

MAX_LINE_CHARS = 10_000
"""A longer line is refused rather than parsed (it is not a hand-written program)."""

MAX_WORDS = 64
"""A statement of more blank-separated words is refused before it is parsed. The longest
statement (``wafer`` with every argument) has about 20; ``move 1 1 1 ...`` with 4900
arguments cost 9 us a byte to parse and one diagnostic per argument (2 MB: a million)."""

_NUM_RE = re.compile(r"^([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)(.*)$")
_LET_RE = re.compile(r"^\s*let\s+([A-Za-z_][A-Za-z0-9_]*)")

_FRIENDLY = {
    "QUANTITY": "a number",
    "NAME": "a name",
    "STRING": 'a "string"',
    "MINUS": "'-'",
    "LPAR": "'('",
    "RPAR": "')'",
    "COMMA": "','",
    "EQ": "'='",
    "LBRACE": "'{'",
    "RBRACE": "'}'",
    "LET": "'let'",
    "REPEAT": "'repeat'",
    "$END": "the end of the line",
    "<END-OF-FILE>": "the end of the line",
}
_NOUN = {"QUANTITY": "number", "NAME": "name", "STRING": "string"}
_VALUE_START = {"QUANTITY", "NAME", "MINUS", "STRING", "LPAR"}


@dataclass
class _Block:
    header: "ast.Repeat | None"  # None for the top level
    body: list = field(default_factory=list)


def parse_partial(text: str, file: str) -> tuple[ast.Program, list[Diagnostic]]:
    """Parse what can be parsed; return the program of the good lines and all syntax errors."""
    diags: list[Diagnostic] = []
    broken: set[str] = set()
    stack: list[_Block] = [_Block(None)]
    for lineno, line in enumerate(split_lines(text), start=1):
        code = _strip_comment(line)
        if not code.strip():
            continue
        if len(line) > MAX_LINE_CHARS:
            diags.append(Diagnostic("error", "E-too-large",
                                    f"line is {len(line)} characters long; the limit is {MAX_LINE_CHARS}",
                                    Span(file, lineno, 1, lineno, 2)))
            continue
        words = len(code.split())
        if words > MAX_WORDS:
            diags.append(Diagnostic("error", "E-too-large",
                                    f"statement of {words} words; the limit is {MAX_WORDS}",
                                    _line_span(file, lineno, line)))
            continue
        node = _parse_line(line, code, lineno, file, diags)
        if node is None:  # a syntax error: keep the block structure if it was a header
            m = _LET_RE.match(line)
            if m:
                broken.add(m.group(1))
            # a broken 'repeat' header still opens its block, so its '}' matches; a '{' on any
            # other line opens nothing (it would leave a phantom block and iteration notes)
            if code.rstrip().endswith("{") and re.match(r"\s*repeat\b", code):
                node = ast.Repeat(None, (), _line_span(file, lineno, line), text=line.strip())
            elif code.strip() == "}":
                node = "close"
            else:
                continue
        if node == "close":
            if len(stack) == 1:
                col = line.index("}") + 1
                diags.append(Diagnostic("error", "E-syntax", "'}' without an open 'repeat' block",
                                        Span(file, lineno, col, lineno, col + 1)))
            else:
                blk = stack.pop()
                col = line.index("}") + 1
                rep = ast.Repeat(blk.header.count, tuple(blk.body), blk.header.span,
                                 Span(file, lineno, col, lineno, col + 1), blk.header.text)
                stack[-1].body.append(rep)
            continue
        if isinstance(node, ast.Repeat):
            if len(stack) == MAX_DEPTH + 1:  # report only where the cap is first crossed
                diags.append(Diagnostic("error", "E-nesting",
                                        f"'repeat' blocks nested {MAX_DEPTH + 1} deep; at most {MAX_DEPTH} levels are allowed",
                                        node.span))
            stack.append(_Block(node))
            continue
        stack[-1].body.append(node)
    while len(stack) > 1:  # close unterminated blocks at end of file, so lowering can still see them
        blk = stack.pop()
        diags.append(Diagnostic("error", "E-unterminated",
                                "this 'repeat' block is never closed with '}'", blk.header.span,
                                ("every '{' needs a '}' on a line of its own",)))
        stack[-1].body.append(ast.Repeat(blk.header.count, tuple(blk.body), blk.header.span, None, blk.header.text))
    prog = ast.Program(file, text, tuple(stack[0].body), frozenset(broken))
    return prog, diags


def parse(text: str, file: str) -> ast.Program:
    """Parse a whole program; raises DiagnosticError with every syntax error found."""
    prog, diags = parse_partial(text, file)
    if any(d.severity == "error" for d in diags):
        err = DiagnosticError(diags)
        err.sources = {file: text}  # type: ignore[attr-defined]
        raise err
    return prog


# ---------------------------------------------------------------------------------------


def _strip_comment(line: str) -> str:
    """The line without its ``#`` comment (a ``#`` inside a string does not start one)."""
    if "#" not in line:
        return line
    in_str = False
    for i, ch in enumerate(line):
        if ch == '"':
            in_str = not in_str
        elif ch == "#" and not in_str:
            return line[:i]
    return line


def _line_span(file: str, lineno: int, line: str) -> Span:
    code = _strip_comment(line).rstrip()
    start = len(code) - len(code.lstrip()) + 1
    return Span(file, lineno, start, lineno, max(start + 1, len(code) + 1))


def _parse_line(line: str, code: str, lineno: int, file: str, diags: list[Diagnostic]):
    from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

    try:
        tree = line_parser().parse(line)
    except UnexpectedCharacters as exc:
        col = exc.column
        ch = line[col - 1] if 0 < col <= len(line) else ""
        if ch == '"':
            diags.append(Diagnostic("error", "E-unterminated", "unterminated string: add the closing '\"'",
                                    Span(file, lineno, col, lineno, len(code.rstrip()) + 1)))
        else:
            diags.append(Diagnostic("error", "E-syntax", f"unexpected character {ch!r}"
                                    + _expected(exc.allowed), Span(file, lineno, col, lineno, col + 1)))
        return None
    except UnexpectedToken as exc:
        tok = exc.token
        if tok.type == "$END":
            col = len(code.rstrip()) + 1
            span = Span(file, lineno, col, lineno, col + 1)
            what = "the line ends too early"
        else:
            span = Span(file, lineno, tok.column, lineno, tok.end_column or tok.column + 1)
            if tok.type in ("LET", "REPEAT"):
                what = f"'{tok}' is a keyword and cannot be used here"
            elif tok.type in ("QUANTITY", "NAME", "STRING"):
                what = f"unexpected {_NOUN[tok.type]} {str(tok)!r}"
            else:
                what = f"unexpected '{tok}'"
        notes = ()
        if code.count("{") + code.count("}") > 1 or ("{" in code and not code.rstrip().endswith("{")):
            notes = ("a '{' ends its line: put each statement of the block on a line of its own",)
        diags.append(Diagnostic("error", "E-syntax", what + _expected(exc.expected), span, notes))
        return None
    except UnexpectedInput as exc:  # pragma: no cover - other lark errors (none expected for LALR)
        diags.append(Diagnostic("error", "E-syntax", f"cannot parse this line: {exc}", _line_span(file, lineno, line)))
        return None
    if not tree.children:
        return None
    return _Builder(file, lineno, line.strip(), diags).stmt(tree.children[0])


@lru_cache(maxsize=256)
def _unit(text: str):
    """(parse_unit's result, None) or (None, the error), memoised: a program repeats a handful
    of units many times, and a bad one's "did you mean" search (difflib) cost 0.2 ms a time."""
    try:
        return parse_unit(text), None
    except (UnitError, OverflowError, ValueError) as exc:
        return None, exc


def _expected(names) -> str:
    names = set(names or ())
    if not names:
        return ""
    parts = []
    if _VALUE_START <= names:
        parts.append("a value")
        names -= _VALUE_START
    parts += sorted(_FRIENDLY.get(n, n) for n in names)
    if len(parts) == 1:
        return f"; expected {parts[0]}"
    return "; expected " + ", ".join(parts[:-1]) + " or " + parts[-1]


class _Builder:
    """Lark tree of one line -> AST node; line numbers offset to the file's line."""

    def __init__(self, file: str, lineno: int, text: str, diags: list[Diagnostic]):
        self.file, self.lineno, self.text, self.diags = file, lineno, text, diags
        self.ok = True

    def span(self, first, last=None) -> Span:
        last = last if last is not None else first
        a = first if not hasattr(first, "span") else first.span
        b = last if not hasattr(last, "span") else last.span
        col = a.col if isinstance(a, Span) else a.column
        end = b.end_col if isinstance(b, Span) else b.end_column
        return Span(self.file, self.lineno, col, self.lineno, end)

    def stmt(self, t):
        kind = t.data
        ch = t.children
        if kind == "block_close":
            return "close"
        if kind == "let":
            value = self.value(ch[3])
            node = ast.Let(str(ch[1]), value, self.span(ch[0], value), self.span(ch[1]), self.text)
        elif kind == "repeat_open":
            node = ast.Repeat(self.value(ch[1]), (), self.span(ch[0], ch[2]), text=self.text)
        else:  # command
            args = tuple(self.arg(a) for a in ch[1:])
            node = ast.Command(str(ch[0]), args, self.span(ch[0], args[-1] if args else ch[0]), self.span(ch[0]), self.text)
        return node if self.ok else None

    def arg(self, t) -> ast.Arg:
        if t.data == "kwarg":
            value = self.value(t.children[2])
            return ast.Arg(str(t.children[0]), value, self.span(t.children[0], value), self.span(t.children[0]))
        value = self.value(t.children[0])
        return ast.Arg(None, value, value.span)

    def value(self, t, depth: int = 0) -> ast.Value:
        kind, ch = t.data, t.children
        if kind == "quantity":
            return self.quantity(ch[0])
        if kind == "ref":
            return ast.Ref(str(ch[0]), self.span(ch[0]))
        if kind == "neg_ref":
            return ast.Ref(str(ch[1]), self.span(ch[0], ch[1]), negate=True)
        if kind == "string":
            return ast.Str(str(ch[0])[1:-1], self.span(ch[0]))
        if depth >= MAX_TUPLE_DEPTH:  # refused before the recursion below can exhaust the stack
            if self.ok:
                self.diags.append(Diagnostic("error", "E-nesting", f"tuples nest deeper than {MAX_TUPLE_DEPTH} levels",
                                             self.span(ch[0], ch[-1])))
            self.ok = False
            return ast.Tuple((), self.span(ch[0], ch[-1]))
        items = tuple(self.value(c, depth + 1) for c in ch if hasattr(c, "data"))
        return ast.Tuple(items, self.span(ch[0], ch[-1]))

    def quantity(self, tok) -> ast.Quantity:
        text = str(tok)
        m = _NUM_RE.match(text)
        span = self.span(tok)
        number, unit = m.group(1), m.group(2)
        unit_dim, exc = _unit(unit)
        if exc is not None:
            if not isinstance(exc, UnitError):
                exc = "unit exponent out of range"
            ucol = tok.column + len(number)
            self.diags.append(Diagnostic("error", "E-unit", f"{exc} in '{text}'",
                                         Span(self.file, self.lineno, ucol, self.lineno, tok.end_column),
                                         ("units: m mm um nm, rad mrad urad deg, s ms us, Hz, and quotients such as mm/s, m/s^2",)))
            self.ok = False
            return ast.Quantity(float("nan"), DIMENSIONLESS, text, span)
        factor, dim = unit_dim
        return ast.Quantity(scale(float(number), factor), dim, text, span)
