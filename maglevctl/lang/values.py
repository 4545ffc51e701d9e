"""One argument's value: names resolved, then checked to be what the argument expects, in SI.

Each converter returns the value (a float in SI, a pair of them, an int, a word) or None after
recording why not; an absent argument (``a`` None) gives its default without a word.
Variables are resolved at their use, and a value taken from one points its errors at the use
and names the variable (``x=p (= 70mm)``).
"""

from __future__ import annotations

import difflib
import math

from maglevctl.lang import ast
from maglevctl.lang.context import Lowering
from maglevctl.units import ACCEL, ANG_SPEED, ANGLE, DIMENSIONLESS, FREQUENCY, JERK, LENGTH, SPEED, TIME, Dim, \
    UnitError, parse_unit


def resolve(cx: Lowering, v: ast.Value):
    """``v`` with variable references replaced; None (reported) when a name is undefined."""
    if isinstance(v, ast.Tuple):
        items = [resolve(cx, i) for i in v.items]
        return None if any(i is None for i in items) else ast.Tuple(tuple(items), v.span)
    if not isinstance(v, ast.Ref):
        return v
    if v.name in cx.vars:
        val = cx.vars[v.name]
        if v.negate:
            val = _negate(val)
            if val is None:
                cx.err("E-dim", f"'-{v.name}': only numbers can be negated", v.span)
                return None
        return _at(val, v.span, v.name)
    _undefined(cx, v)
    return None


def _undefined(cx: Lowering, v: ast.Ref) -> None:
    low = v.name.lower()
    for lit in ("nan", "infinity", "inf"):
        if low.startswith(lit) and is_unit(v.name[len(lit):]):
            cx.err("E-nonfinite", f"'{v.name}' is not a finite value; every value must be a finite number", v.span)
            return
    if v.name in cx.prog.broken_names or v.name in cx.broken:
        return  # its definition already has an error
    cx.err("E-undefined", f"unknown name '{v.name}'" + did_you_mean(v.name, list(cx.vars)), v.span,
           *(("define it first with: let NAME = value",) if not cx.vars else ()))


def quantity(cx: Lowering, a: ast.Arg | None, dim: Dim, *, positive: bool = False, nonneg: bool = False,
             default: float | None = None) -> float | None:
    """A quantity of dimension ``dim`` in SI."""
    if a is None:
        return default
    if id(a) in cx.hinted:
        return None  # already reported as a number and unit split by a space
    v = resolve(cx, a.value)
    if v is None:
        return None
    label = a.name or (cx.stmt.name if cx.stmt is not None else "value")
    if not isinstance(v, ast.Quantity):
        kind = "a tuple" if isinstance(v, ast.Tuple) else "a string"
        cx.err("E-dim", f"{label} must be {dim.describe()}, not {kind}", v.span)
        return None
    sep = "=" if a.name else " "
    if v.dim != dim:
        notes = ()
        if v.dim == DIMENSIONLESS:
            notes = (f"every physical value carries a unit, e.g. {label}{sep}{example(dim)}",)
        cx.err("E-dim", f"{label}{sep}{v.text} is {v.dim.describe()}, expected {dim.describe()}", v.span, *notes)
        return None
    shown = f"{label}{sep}{v.text}"
    if not math.isfinite(v.value):
        cx.err("E-nonfinite", f"{shown} is not a finite value", v.span)
        return None
    if positive and not v.value > 0:
        cx.err("E-nonpositive", f"{shown} must be positive", v.span)
        return None
    if nonneg and v.value < 0:
        cx.err("E-nonpositive", f"{shown} must not be negative", v.span)
        return None
    return v.value


def _plain(cx: Lowering, a: ast.Arg, label: str, kind: str) -> ast.Quantity | None:
    """The value of ``a`` when it is a finite plain (unitless) ``kind`` of number."""
    v = resolve(cx, a.value)
    if v is None:
        return None
    if not isinstance(v, ast.Quantity) or v.dim != DIMENSIONLESS:
        got = v.text if isinstance(v, ast.Quantity) else ("a tuple" if isinstance(v, ast.Tuple) else "a string")
        cx.err("E-dim", f"{label} must be a plain {kind} without a unit, got {got}", v.span)
        return None
    if not math.isfinite(v.value):
        cx.err("E-nonfinite", f"{label}={v.text} is not a finite number", v.span)
        return None
    return v


def count(cx: Lowering, a: ast.Arg | None, label: str, minimum: int = 1, default: int | None = None) -> int | None:
    """A whole number of at least ``minimum`` (cols, points, a repeat count)."""
    if a is None:
        return default
    v = _plain(cx, a, label, "whole number")
    if v is None:
        return None
    if v.value != math.floor(v.value):
        cx.err("E-not-integer", f"{label} must be a whole number, got {v.text}", v.span)
        return None
    n = int(v.value)
    if n < minimum:
        cx.err("E-nonpositive", f"{label} must be at least {minimum}, got {v.text}", v.span)
        return None
    return n


def number(cx: Lowering, a: ast.Arg | None, label: str, default: float | None = None) -> float | None:
    """A plain positive real number (turns, cycles)."""
    if a is None:
        return default
    v = _plain(cx, a, label, "number")
    if v is None:
        return None
    if not v.value > 0:
        cx.err("E-nonpositive", f"{label}={v.text} must be positive", v.span)
        return None
    return v.value


def pair(cx: Lowering, a: ast.Arg | None, dim: Dim, *, scalar_ok: bool = False, positive: bool = False,
         default=None):
    """``(a, b)`` of dimension ``dim``; a single value means (v, v) when ``scalar_ok``."""
    if a is None:
        return default
    v = resolve(cx, a.value)
    if v is None:
        return None
    if isinstance(v, ast.Tuple):
        if len(v.items) != 2:
            n = len(v.items)
            cx.err("E-dim", f"{a.name} must be a pair (a, b), got {n} value{'s' if n != 1 else ''}", v.span)
            return None
        out = [quantity(cx, ast.Arg(a.name, i, i.span), dim, positive=positive) for i in v.items]
        return None if None in out else (out[0], out[1])
    if scalar_ok:
        x = quantity(cx, ast.Arg(a.name, v, v.span), dim, positive=positive)
        return None if x is None else (x, x)
    cx.err("E-dim", f"{a.name} must be a pair ({example(dim)}, {example(dim)})", v.span)
    return None


def word(cx: Lowering, a: ast.Arg | None, choices, default: str | None = None) -> str | None:
    """One of the bare words ``choices`` (order=serpentine)."""
    if a is None:
        return default
    v = a.value
    if isinstance(v, ast.Ref) and not v.negate and v.name in choices:
        return v.name
    text = v.name if isinstance(v, ast.Ref) else getattr(v, "text", getattr(v, "value", "?"))
    cx.err("E-bad-value", f"{a.name}={text} is not one of: " + ", ".join(choices)
           + (did_you_mean(v.name, choices) if isinstance(v, ast.Ref) else ""), v.span)
    return None


def is_word(a: ast.Arg, words) -> bool:
    """Is ``a`` one of ``words`` as a bare word, not a variable of that name?"""
    v = a.value
    return isinstance(v, ast.Ref) and not v.negate and v.name in words


def unbound_ref(cx: Lowering, a: ast.Arg) -> bool:
    """Is ``a`` a bare name that no ``let`` defines (so it can only be meant as a word)?"""
    return isinstance(a.value, ast.Ref) and a.value.name not in cx.vars


def did_you_mean(word_: str, choices) -> str:
    close = difflib.get_close_matches(word_, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def is_unit(text: str) -> bool:
    if not text:
        return True
    try:
        parse_unit(text)
    except (UnitError, OverflowError, ValueError):
        return False
    return True


def example(dim: Dim) -> str:
    return {LENGTH: "10mm", ANGLE: "1mrad", TIME: "50ms", SPEED: "2.5mm/s", ACCEL: "0.5m/s^2", JERK: "20m/s^3",
            ANG_SPEED: "0.5rad/s", FREQUENCY: "5Hz"}.get(dim, "1" + dim.si_unit())


def _negate(v: ast.Value):
    if isinstance(v, ast.Quantity):
        return ast.Quantity(-v.value, v.dim, "-" + v.text, v.span)
    if isinstance(v, ast.Tuple):
        items = [_negate(i) for i in v.items]
        return None if None in items else ast.Tuple(tuple(items), v.span)
    return None


def _at(v: ast.Value, span, name: str) -> ast.Value:
    """A variable's value as seen at its use: errors point at the use and name the variable."""
    if isinstance(v, ast.Quantity):
        return ast.Quantity(v.value, v.dim, f"{name} (= {v.text})", span)
    if isinstance(v, ast.Tuple):
        return ast.Tuple(v.items, span)
    if isinstance(v, ast.Str):
        return ast.Str(v.value, span)
    return v
