"""Argument schemas: what each statement takes, declared as data and bound by :mod:`bind`.

A :class:`Schema` lists a statement's keyword arguments (:class:`Param`: name, what the value
must be, its default), which are required, its bare words (``rel``), its one bare value
(``dwell 50ms``), its aliases (``rx`` for ``theta``) and its either-or pairs (``omega=`` or
``speed=``). Each statement's schema sits beside its handler (``motion.py``, ``patterns.py``,
``exposure.py``, ``sites.py``, ``wafer.py``).

Kinds of value (all lengths, times ... in SI once bound):

* ``quantity``: one number with a unit of ``dim`` (``positive``, ``nonneg``);
* ``pair``: ``(a, b)`` of ``dim``, or one value meaning (v, v) when ``scalar_ok``;
* ``count``: a whole number of at least ``minimum``;
* ``number``: a plain positive number;
* ``word``: one of ``choices``;
* ``custom``: ``convert(cx, arg)`` decides (the wafer's ``flat=`` and ``offset=``, the file of
  ``sites``); a ``quantity`` whose dimension depends on another argument has ``dim_of``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

from maglevctl.units import Dim


@dataclass(frozen=True, slots=True)
class Param:
    """One argument. ``default`` is its value when absent (None: absent stays None; a callable
    ``default(cx)`` is evaluated at the statement, as ``grid``'s origin is the current pose)."""

    name: str
    kind: str
    dim: Dim | None = None
    positive: bool = False
    nonneg: bool = False
    scalar_ok: bool = False
    default: object = None
    choices: tuple[str, ...] = ()
    minimum: int = 1
    dim_of: Callable | None = None  # (bound values so far) -> Dim, or None to leave the value unchecked
    convert: Callable | None = None  # custom: (Lowering, ast.Arg | None) -> value or None


def quantity(name: str, dim: Dim, *, positive: bool = False, nonneg: bool = False, default=None) -> Param:
    return Param(name, "quantity", dim, positive, nonneg, default=default)


def dependent(name: str, dim_of: Callable, *, positive: bool = False) -> Param:
    """A quantity whose dimension follows the values bound before it (``dim_of(values)``)."""
    return Param(name, "quantity", positive=positive, dim_of=dim_of)


def pair(name: str, dim: Dim, *, scalar_ok: bool = False, positive: bool = False, default=None) -> Param:
    return Param(name, "pair", dim, positive, scalar_ok=scalar_ok, default=default)


def count(name: str, *, minimum: int = 1, default=None) -> Param:
    return Param(name, "count", minimum=minimum, default=default)


def number(name: str, *, default=None) -> Param:
    return Param(name, "number", default=default)


def word(name: str, choices: tuple[str, ...], *, default=None) -> Param:
    return Param(name, "word", choices=choices, default=default)


def custom(name: str, convert: Callable) -> Param:
    return Param(name, "custom", convert=convert)


@dataclass(frozen=True)
class Schema:
    """A statement's arguments. ``params`` are bound in their order.

    ``required``: names that must be given (one E-missing-arg lists the absent ones).
    ``at_least_one``: (names or None for all, message): one of them must be given, else only
    that message and nothing is bound. ``one_of``: names of which exactly one must be given,
    with the message for none. ``positional``: the one bare value, with ``missing``, the
    message when it is absent. ``takes``: the "takes:" note of an unknown argument when the
    sorted names would not say it well.
    """

    params: tuple[Param, ...] = ()
    required: tuple[str, ...] = ()
    flags: frozenset[str] = frozenset()
    aliases: dict[str, str] = field(default_factory=dict)
    at_least_one: tuple[tuple[str, ...] | None, str] | None = None
    one_of: tuple[tuple[str, ...], str] | None = None
    positional: Param | None = None
    missing: str = ""
    takes: str | None = None

    @cached_property
    def names(self) -> frozenset[str]:
        return frozenset(p.name for p in self.params)

    @cached_property
    def param(self) -> dict[str, Param]:
        return {p.name: p for p in self.params}

    @cached_property
    def index(self) -> dict[str, int]:
        """Each parameter's place in ``params``: the order they are bound in."""
        return {p.name: i for i, p in enumerate(self.params)}

    @cached_property
    def defaults(self) -> dict[str, object]:
        """The value of each parameter when absent, where it is a constant."""
        return {p.name: None if callable(p.default) else p.default for p in self.params}

    @cached_property
    def computed(self) -> tuple[Param, ...]:
        """The parameters whose value when absent is computed at the statement (a callable
        default, or a custom converter given None)."""
        return tuple(p for p in self.params if p.kind == "custom" or callable(p.default))
