"""The ``wafer`` statement: the exposure sites of a wafer, by geometry alone.

The fields are those of ``maglevctl grid`` for the same arguments
(:func:`maglevctl.grid.fields.lay_out_fields`); raster and serpentine are orders of the
lattice. An order that needs move times (``fastest``) is not decided here: the walk lists the
reachable sites as a :class:`SiteSet` (``Lowering.site_sets``) and, until the ordering pass
has given its order (``Lowering.site_orders``, see :func:`maglevctl.lang.compile_text`), visits
them in serpentine order, the order that pass starts from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from maglevctl.grid import fields
from maglevctl.grid.geometry import GridError
from maglevctl.lang import ast, values
from maglevctl.lang.bind import Args
from maglevctl.lang.context import Lowering
from maglevctl.lang.exposure import EXPOSURE, request
from maglevctl.lang.schema import Schema, custom, pair, quantity, word
from maglevctl.lang.sites import expand
from maglevctl.units import LENGTH, fmt

TIMED_ORDERS = ("fastest",)
"""Orders that need the planner's move times: decided by the ordering pass, not here."""

_FLATS = ("auto", "none", "notch")
_OFFSETS = ("auto", "center", "half", "half-x", "half-y")


@dataclass(frozen=True, slots=True)
class SiteSet:
    """The sites of one ``wafer`` statement that an order by move time is to visit: the
    reachable exposed fields in layout order (:class:`maglevctl.grid.fields.Site`, stage
    coordinates, m) and the order asked for."""

    order: str
    sites: tuple[fields.Site, ...]


def _flat(cx: Lowering, a: ast.Arg | None):
    """(flat, notch): flat is 'auto', 'none' or a length in m; None when bad."""
    if a is None:
        return "auto", False
    if values.is_word(a, _FLATS):
        return ("none", True) if a.value.name == "notch" else (a.value.name, False)
    if values.unbound_ref(cx, a):
        values.word(cx, a, _FLATS)
        return None
    x = values.quantity(cx, a, LENGTH, positive=True)
    return (x, False) if x is not None else None


def _offset(cx: Lowering, a: ast.Arg | None):
    """'auto', 'center', 'half', 'half-x', 'half-y' or (dx, dy) in m; None when bad."""
    if a is None:
        return "auto"
    if values.is_word(a, _OFFSETS):
        return a.value.name
    if values.unbound_ref(cx, a):
        return values.word(cx, a, _OFFSETS)
    return values.pair(cx, a, LENGTH)


WAFER = Schema(
    params=(quantity("diameter", LENGTH, positive=True), pair("field", LENGTH, scalar_ok=True, positive=True),
            quantity("edge", LENGTH, nonneg=True), quantity("scribe", LENGTH, nonneg=True, default=0.0),
            word("order", fields.ORDERS, default="serpentine"), pair("wafer_offset", LENGTH, default=(0.0, 0.0)),
            pair("die", LENGTH, scalar_ok=True, positive=True), quantity("die_scribe", LENGTH, nonneg=True, default=0.0),
            word("partial", ("skip", "expose"), default="skip")) + EXPOSURE
    + (custom("flat", _flat), custom("offset", _offset)),
    required=("diameter", "field", "edge"),
)


def lower_wafer(cx: Lowering, node: ast.Command, args: Args) -> None:
    req, ok = request(cx, args)
    if not args.ok or not ok or not _consistent(cx, args):
        return
    flat, notch = args["flat"]
    try:
        lay = fields.lay_out_fields(args["diameter"], args["field"], args["scribe"], args["edge"], flat, notch,
                                    args["offset"], args["wafer_offset"], die_m=args["die"],
                                    die_scribe_m=args["die_scribe"], partial=args["partial"], order=args["order"])
    except GridError as exc:
        cx.err("E-grid", str(exc), node.span)
        return
    _, reachable, unreachable = fields.split_reachable(cx.stage, lay.exposed)
    path = _ordered(cx, args["order"], reachable)
    if isinstance(path, GridError):
        cx.err("E-grid", str(path), node.span)
        return
    if unreachable:
        u = unreachable[0]
        cx.err("E-range", f"{len(unreachable)} wafer site{'s are' if len(unreachable) != 1 else ' is'} "
               "outside the stage travel", node.span,
               f"e.g. site (col {u.col}, row {u.row}) at x = {fmt(u.x_m, LENGTH)}, y = {fmt(u.y_m, LENGTH)}")
        return
    expand(cx, [(s.x_m, s.y_m) for s in path], req)


def _consistent(cx: Lowering, args: Args) -> bool:
    """The checks of the arguments together, before the layout is computed."""
    dia, field, edge, flat = args["diameter"], args["field"], args["edge"], args["flat"][0]
    if "die_scribe" in args.given and args["die"] is None:
        cx.err("E-conflict", "die_scribe= needs die= (the die size inside the field)", args.given["die_scribe"].name_span)
        return False
    if edge >= dia / 2:
        cx.err("E-range", f"edge={fmt(edge, LENGTH)} leaves nothing of a {fmt(dia, LENGTH)} wafer "
               f"(it must be less than half the diameter, {fmt(dia / 2, LENGTH)})", args.span("edge"))
        return False
    usable = dia - 2 * edge
    if math.hypot(*field) > usable:
        cx.err("E-range", f"a {fmt(field[0], LENGTH)} x {fmt(field[1], LENGTH)} field (diagonal "
               f"{fmt(math.hypot(*field), LENGTH)}) is larger than the usable wafer diameter {fmt(usable, LENGTH)}",
               args.span("field"))
        return False
    if isinstance(flat, float) and flat >= dia:
        cx.err("E-range", f"flat={fmt(flat, LENGTH)} must be shorter than the diameter {fmt(dia, LENGTH)}",
               args.span("flat"))
        return False
    return True


def _ordered(cx: Lowering, order: str, reachable: list):
    """The reachable sites in ``order``, or the GridError the ordering pass gave for them."""
    if order == "raster":
        return fields.raster(reachable)
    if order not in TIMED_ORDERS:
        return fields.serpentine(reachable)
    key = SiteSet(order, tuple(reachable))
    cx.site_sets.append(key)
    chosen = cx.site_orders.get(key)
    if chosen is None:
        return fields.serpentine(reachable)  # not ordered yet: the pass's starting order
    if isinstance(chosen, GridError):
        return chosen
    return [reachable[i] for i in chosen]
