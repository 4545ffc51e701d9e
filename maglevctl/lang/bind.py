"""The one binder: a statement's arguments, checked against its :class:`Schema`, in SI.

``bind(cx, node, schema)`` reports, in this order, what is wrong with the arguments as
written (an unknown or repeated name, a stray value, a missing required one) and then with
each value (wrong dimension, not finite, not positive, not one of the words), all as
diagnostics at the offending text, and returns :class:`Args`. A handler reads the values from
it and returns early when ``args.ok`` is False; its own checks (travel, rates, geometry) come
after.
"""

from __future__ import annotations

import difflib
from maglevctl.lang import ast, values
from maglevctl.lang.context import Lowering
from maglevctl.lang.schema import Param, Schema
from maglevctl.stage.description import AXES
from maglevctl.units import DIMENSIONLESS


class Args:
    """The bound arguments of one statement.

    ``given``: the keyword arguments by (alias-resolved) name, in source order. ``values``:
    each parameter's value in SI (its default when absent, None when bad or not bound).
    ``pos``: the bare values; ``flags``: the bare words given. ``ok``: every required
    argument is there and every given value is good.
    """

    __slots__ = ("given", "pos", "flags", "values", "unknown", "ok")

    def __init__(self):
        self.given: dict[str, ast.Arg] = {}
        self.pos: list[ast.Arg] = []
        self.flags: set[str] = set()
        self.values: dict[str, object] = {}
        self.unknown = False  # an unknown or extra argument was reported
        self.ok = True

    def __getitem__(self, name: str):
        return self.values.get(name)

    def span(self, name: str):
        return self.given[name].span


def bind(cx: Lowering, node: ast.Command, schema: Schema) -> Args:
    args = _collect(cx, node, schema)
    if schema.at_least_one is not None:
        names, message = schema.at_least_one
        if not any(n in args.given for n in (names or args.given)):
            if not args.unknown:
                cx.err("E-missing-arg", message, node.name_span)
            args.ok = False
            return args
    missing = [n for n in schema.required if n not in args.given]
    if missing:
        args.ok = False
        if not set(missing) <= cx.suggested:  # a misspelt name is reported already
            s = "s" if len(missing) > 1 else ""
            cx.err("E-missing-arg", f"'{node.name}' needs the argument{s} " + ", ".join(f"{m}=" for m in missing),
                   node.name_span)
    group = _one_of(cx, node, schema, args) if schema.one_of is not None else ()
    args.values = dict(schema.defaults)
    given = args.given
    for name in sorted(given, key=schema.index.__getitem__) if len(given) > 1 else given:  # in schema order
        if name in group:
            continue
        v = _convert(cx, schema.param[name], given[name], args.values)
        args.values[name] = v
        if v is None:
            args.ok = False
    for p in schema.computed:  # absent, with a default that depends on the statement
        if p.name not in given:
            args.values[p.name] = p.convert(cx, None) if p.kind == "custom" else p.default(cx)
    if schema.positional is not None:
        _positional(cx, node, schema, args)
    return args


def _one_of(cx: Lowering, node: ast.Command, schema: Schema, args: Args) -> set[str]:
    """The names of the either-or group not to bind: all of them unless exactly one is given."""
    if schema.one_of is None:
        return set()
    names, message = schema.one_of
    given = [n for n in names if n in args.given]
    if len(given) == 1:
        return set(names) - set(given)
    args.ok = False
    if given:
        cx.err("E-conflict", f"'{node.name}' takes " + " or ".join(f"{n}=" for n in names) + ", not both",
               args.given[given[-1]].name_span)
    else:
        cx.err("E-missing-arg", message, node.name_span)
    return set(names)


def _positional(cx: Lowering, node: ast.Command, schema: Schema, args: Args) -> None:
    p = schema.positional
    if not args.pos:
        cx.err("E-missing-arg", schema.missing, node.name_span)
        args.ok = False
        return
    v = _convert(cx, p, args.pos[0], args.values)
    args.values[p.name] = v
    if v is None:
        args.ok = False


def _convert(cx: Lowering, p: Param, a: ast.Arg | None, bound: dict):
    if p.kind == "quantity":
        dim = p.dim
        if p.dim_of is not None:
            dim = p.dim_of(bound)
            if dim is None:
                return None  # what it depends on is bad: nothing to check it against
        return values.quantity(cx, a, dim, positive=p.positive, nonneg=p.nonneg, default=p.default)
    if p.kind == "pair":
        return values.pair(cx, a, p.dim, scalar_ok=p.scalar_ok, positive=p.positive)
    if p.kind == "count":
        return values.count(cx, a, p.name, minimum=p.minimum, default=p.default)
    if p.kind == "number":
        return values.number(cx, a, p.name, default=p.default)
    if p.kind == "word":
        return values.word(cx, a, p.choices, default=p.default)
    return p.convert(cx, a)


def _collect(cx: Lowering, node: ast.Command, schema: Schema) -> Args:
    """Sort the arguments as written into keywords, bare words and bare values."""
    kw, flags, aliases = schema.names, schema.flags, schema.aliases
    npos = 1 if schema.positional is not None else 0
    out = Args()
    cx.suggested = set()
    prev = None
    for a in node.args:
        if a.name is None:
            v = a.value
            if isinstance(v, ast.Ref) and not v.negate and v.name in flags and v.name not in cx.vars:
                if v.name in out.flags:
                    cx.err("E-duplicate-arg", f"'{v.name}' is given twice", v.span)
                out.flags.add(v.name)
            elif len(out.pos) < npos:
                out.pos.append(a)
            else:
                out.unknown = True
                if _extra(cx, node, a, prev, kw, flags):
                    cx.hinted.add(id(prev))
        else:
            name = aliases.get(a.name, a.name)
            if name not in kw:
                choices = sorted(kw | set(aliases))
                close = difflib.get_close_matches(a.name, choices, n=1, cutoff=0.6)
                cx.suggested.update(aliases.get(c, c) for c in close)
                out.unknown = True
                cx.err("E-unknown-arg", f"'{node.name}' has no argument '{a.name}'" + values.did_you_mean(a.name, choices),
                       a.name_span, f"'{node.name}' takes: " + (schema.takes or " ".join(_axes_first(choices))))
            elif name in out.given:
                first = out.given[name].name
                cx.err("E-duplicate-arg", f"argument '{a.name}' is given twice"
                       + (f" (as '{first}' too)" if first != a.name else ""), a.name_span)
            else:
                out.given[name] = a
        prev = a
    return out


def _extra(cx: Lowering, node: ast.Command, a: ast.Arg, prev, kw, flags) -> bool:
    """Report a bare value no parameter takes; True when it is a unit split from its number."""
    v = a.value
    if isinstance(v, ast.Ref) and prev is not None and isinstance(prev.value, ast.Quantity) \
            and prev.value.dim == DIMENSIONLESS and values.is_unit(v.name):
        cx.err("E-syntax", f"'{v.name}' looks like a unit: write '{prev.value.text}{v.name}' without a space", v.span)
        return True
    if isinstance(v, ast.Ref) and v.name in kw:
        cx.err("E-syntax", f"'{v.name}' needs a value: write {v.name}=...", v.span)
    elif node.name in ("dwell", "sites"):
        cx.err("E-unknown-arg", f"unexpected extra value for '{node.name}'", a.span)
    else:
        what = "no positional values" if not flags else "only the word " + " or ".join(f"'{f}'" for f in sorted(flags))
        hint = values.did_you_mean(v.name, flags) if isinstance(v, ast.Ref) and flags else ""
        cx.err("E-unknown-arg", f"unexpected value here; '{node.name}' takes {what} besides name=value arguments{hint}",
               a.span)
    return False


def _axes_first(names):
    return sorted(names, key=lambda n: (n not in AXES, AXES.index(n) if n in AXES else 0, n))
