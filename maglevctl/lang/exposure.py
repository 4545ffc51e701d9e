"""Exposure arguments and the ``spec`` statement (docs/language.md, "Exposures").

``site``, ``grid``, ``sites`` and ``wafer`` take the EXPOSURE arguments: ``expose=`` (wait
until in position, then expose) or ``dwell=`` (a fixed hold), with ``settle=``, ``settle_z=``,
``hold=``, ``timeout=``, ``focus=`` and ``dose=``. :func:`request` checks how they combine
and gives the :class:`SiteRequest` every site of the statement gets. ``spec`` sets the MA/MSD
limits of the exposures that follow.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from maglevctl import ir
from maglevctl.ir import DEFAULT_HOLD_S, DEFAULT_TIMEOUT_S
from maglevctl.lang import ast
from maglevctl.lang.bind import Args
from maglevctl.lang.context import Lowering
from maglevctl.lang.schema import Schema, quantity
from maglevctl.units import ANGLE, DOSE, LENGTH, TIME, fmt

EXPOSURE = (quantity("expose", TIME, positive=True), quantity("dwell", TIME, positive=True),
            quantity("settle", LENGTH, positive=True), quantity("settle_z", LENGTH, positive=True),
            quantity("hold", TIME, nonneg=True), quantity("timeout", TIME, positive=True),
            quantity("focus", LENGTH), quantity("dose", DOSE, positive=True))
"""The exposure arguments of site, grid, sites and wafer, appended to their schemas."""

SPEC_ARGS = {f"{k}_{g}": (LENGTH if g in ("xy", "z") else ANGLE) for g in ("xy", "z", "tilt", "rz") for k in ("ma", "msd")}

SPEC = Schema(params=tuple(quantity(n, d, positive=True) for n, d in SPEC_ARGS.items()),
              at_least_one=(None, "'spec' needs at least one of " + " ".join(f"{k}=" for k in SPEC_ARGS)))


@dataclass(frozen=True, slots=True)
class SiteRequest:
    """The exposure one site statement asks for, checked, in SI: ``expose`` is the op every
    site gets, its ``spec`` and ``origin`` set at the site (:func:`expose_op`)."""

    expose: ir.Expose
    focus_arg: ast.Arg | None  # where a focus= outside the vertical range is reported


def lower_spec(cx: Lowering, node: ast.Command, args: Args) -> None:
    """MA/MSD limits for the exposures from here on: any subset of SPEC_ARGS."""
    new = {n: args[n] for n in args.given if args[n] is not None}
    if args.given:
        cx.spec = replace(cx.spec, **new)


def request(cx: Lowering, args: Args) -> tuple[SiteRequest | None, bool]:
    """The exposure a site statement asks for: (SiteRequest, or None for a visit only; ok)."""
    kw = args.given
    ok = all(args[p.name] is not None for p in EXPOSURE if p.name in kw)
    if "expose" in kw and "dwell" in kw:
        cx.err("E-conflict", "expose= and dwell= exclude each other: expose= waits until the stage is in "
               "position and then exposes for its time; dwell= holds for a fixed time", kw["dwell"].name_span)
        ok = False
    elif "dwell" in kw and "timeout" in kw:
        cx.err("E-conflict", "timeout= applies to expose=; with dwell= the stage holds for exactly the dwell "
               "and a site not in position within it is a timeout", kw["timeout"].name_span)
        ok = False
    elif "expose" not in kw and "dwell" not in kw:
        for k in ("settle", "settle_z", "hold", "timeout", "focus", "dose"):
            if k in kw:
                cx.err("E-conflict", f"{k}= belongs to an exposure: give expose= (or dwell=) too; "
                       "a site without one is only visited", kw[k].name_span)
                ok = False
        return None, ok
    if not ok:
        return None, False
    hold = DEFAULT_HOLD_S if args["hold"] is None else args["hold"]
    fixed = "dwell" in kw
    duration = args["dwell"] if fixed else args["expose"]
    timeout = duration if fixed else (DEFAULT_TIMEOUT_S if args["timeout"] is None else args["timeout"])
    if fixed and hold >= duration:
        at = kw.get("hold") or kw["dwell"]
        cx.err("E-range", f"hold={fmt(hold, TIME)} is not shorter than dwell={fmt(duration, TIME)}: no part "
               "of the dwell would be left for the exposure", at.span)
        return None, False
    if not fixed and timeout < hold:
        at = kw.get("timeout") or kw["hold"]
        cx.err("E-range", f"timeout={fmt(timeout, TIME)} is shorter than hold={fmt(hold, TIME)}: the stage "
               "could never be in position for the hold before the timeout", at.span,
               *(() if "timeout" in kw else (f"the default timeout is {fmt(DEFAULT_TIMEOUT_S, TIME)}",)))
        return None, False
    focus = 0.0 if args["focus"] is None else args["focus"]
    op = ir.Expose(duration, fixed, args["settle"], args["settle_z"], hold, timeout, ir.ExposureSpec(), ir.Origin(-1),
                   args["dose"], focus)
    return SiteRequest(op, kw.get("focus")), True


def expose_op(cx: Lowering, req: SiteRequest, origin: ir.Origin) -> tuple[ir.Expose, float]:
    """The Expose op of one site, under the spec in force, and the lower bound of its time (s)."""
    e = req.expose
    op = ir.Expose(e.duration_s, e.fixed, e.window_xy_m, e.window_z_m, e.hold_s, e.timeout_s, cx.spec, origin,
                   e.dose_Jm2, e.focus_m)
    return op, e.duration_s + (0.0 if e.fixed else e.hold_s)
