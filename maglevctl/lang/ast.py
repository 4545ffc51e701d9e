"""Typed syntax tree of a motion program. Every node and every argument carries a Span.

Values are kept as written (a :class:`Quantity` is already converted to SI, with its
dimension); names are resolved, units checked against what an argument expects, and
patterns expanded by :mod:`maglevctl.lang.lower`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from maglevctl.diagnostics import Span
from maglevctl.units import Dim


@dataclass(frozen=True, slots=True)
class Quantity:
    """A number with its unit, in SI: ``10mm`` -> value 0.01, dim LENGTH, text '10mm'."""

    value: float
    dim: Dim
    text: str
    span: Span


@dataclass(frozen=True, slots=True)
class Ref:
    """A bare name: a ``let`` variable, or a word such as ``serpentine`` or ``y``."""

    name: str
    span: Span
    negate: bool = False  # written ``-name``


@dataclass(frozen=True, slots=True)
class Str:
    """A double-quoted string (no escapes), e.g. a file name."""

    value: str
    span: Span


@dataclass(frozen=True, slots=True)
class Tuple:
    """``(a, b, ...)``."""

    items: tuple["Value", ...]
    span: Span


Value = Union[Quantity, Ref, Str, Tuple]


@dataclass(frozen=True, slots=True)
class Arg:
    """``name=value`` (keyword) or a bare ``value`` (positional, ``name`` None)."""

    name: str | None
    value: Value
    span: Span  # the whole argument
    name_span: Span | None = None


@dataclass(frozen=True, slots=True)
class Let:
    name: str
    value: Value
    span: Span  # the whole statement
    name_span: Span
    text: str = ""  # the source line, stripped


@dataclass(frozen=True, slots=True)
class Command:
    """Any other statement: ``move rel x=1mm``, ``dwell 50ms``, ``circle ...``."""

    name: str
    args: tuple[Arg, ...]
    span: Span  # the whole statement
    name_span: Span
    text: str = ""


@dataclass(frozen=True, slots=True)
class Repeat:
    """``repeat COUNT {`` body ``}``; ``count`` is None when its header failed to parse."""

    count: Value | None
    body: tuple["Stmt", ...]
    span: Span  # the header line
    end_span: Span | None = None  # the closing brace
    text: str = ""


Stmt = Union[Let, Command, Repeat]


@dataclass(frozen=True, slots=True)
class Program:
    """A parsed file. ``broken_names`` are ``let`` names whose line failed to parse, so the
    lowering of a partially parsed program does not also call them undefined."""

    file: str
    source: str
    body: tuple[Stmt, ...]
    broken_names: frozenset[str] = field(default_factory=frozenset)
