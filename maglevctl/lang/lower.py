"""AST -> :class:`maglevctl.ir.MotionProgram`: the walk over the statements.

The lowering walks the program in execution order from the stage's home pose at rest,
tracking the current pose with :func:`maglevctl.ir.end_pose`, so every op in the IR is
absolute. Each statement is bound against its schema (:mod:`bind`) and lowered by its handler
(the table STATEMENTS), which checks what it asks for at the statement (travel, path speed,
the acceleration and jerk a pattern implies, against the limits in force there). Every
problem is collected before one :class:`DiagnosticError` is raised. Caps and repeats are
:mod:`caps`'s.

Sites that an order by move time is to visit (``wafer order=fastest``) are ordered by a pass
between walks: the first walk lists them (:class:`maglevctl.lang.wafer.SiteSet`), the pass
``order_sites`` orders each set, and the walk runs again with those orders, so that every
statement after the sites starts where they end (see :func:`lower_partial`).
"""

from __future__ import annotations

from pathlib import Path

from maglevctl import ir
from maglevctl.diagnostics import Diagnostic, DiagnosticError, Span
from maglevctl.grid.geometry import GridError
from maglevctl.lang import ast, exposure, motion, patterns, sites, values, wafer
from maglevctl.lang.bind import bind
from maglevctl.lang.caps import MAX_DURATION_S, MAX_OPS, MAX_WORK, count_statement, expand  # noqa: F401 (re-exported)
from maglevctl.lang.context import Abort, Lowering
from maglevctl.lang.parser import MAX_DEPTH

STATEMENTS = {
    "let": None, "repeat": None,
    "limits": (motion.LIMITS, motion.lower_limits), "move": (motion.MOVE, motion.lower_move),
    "dwell": (motion.DWELL, motion.lower_dwell), "grid": (sites.GRID, sites.lower_grid),
    "circle": (patterns.CIRCLE, patterns.lower_circle), "star": (patterns.STAR, patterns.lower_star),
    "helix": (patterns.HELIX, patterns.lower_helix), "sine": (patterns.SINE, patterns.lower_sine),
    "site": (sites.SITE, sites.lower_site), "sites": (sites.SITES, sites.lower_sites),
    "wafer": (wafer.WAFER, wafer.lower_wafer), "spec": (exposure.SPEC, exposure.lower_spec),
}
"""Every statement: its schema and handler (``let`` and ``repeat`` are the walk's own)."""


def lower(program: ast.Program, stage, *, base_dir: Path | None = None, order_sites=None) -> ir.MotionProgram:
    """Lower a parsed program for ``stage``; raises DiagnosticError with every semantic error.

    ``base_dir`` is where relative CSV paths are resolved (default: the program file's folder).
    ``order_sites`` is the ordering pass (see :func:`lower_partial`).
    """
    return lower_partial(program, stage, base_dir=base_dir, prior=[], order_sites=order_sites)


def lower_partial(program: ast.Program, stage, *, base_dir: Path | None = None, prior: list[Diagnostic] = (),
                  order_sites=None) -> ir.MotionProgram:
    """Like :func:`lower`, raising also the ``prior`` (syntax) diagnostics, merged in line order.

    ``order_sites(order, sites) -> list[int]`` orders a set of sites by move time (indices into
    ``sites``, a tuple of :class:`maglevctl.grid.fields.Site`), or raises GridError, which becomes
    an E-grid at the statement; ``maglevctl.pipeline`` passes the one built on the planner's
    move times. Without it those sites keep the serpentine order. The walk is repeated until
    every set it meets has its order (twice when there are any).
    """
    cx, aborted = _walk(program, stage, base_dir, prior, {}, {})
    orders: dict = {}
    while order_sites is not None:
        new = [s for s in dict.fromkeys(cx.site_sets) if s not in orders]
        if not new:
            break
        for s in new:
            try:
                orders[s] = tuple(order_sites(s.order, s.sites))
            except GridError as exc:
                orders[s] = exc
        cx, aborted = _walk(program, stage, base_dir, prior, orders, cx.site_cache)
    return _result(cx, program, stage, prior, aborted)


def _walk(program, stage, base_dir, prior, orders, site_cache) -> tuple[Lowering, bool]:
    cx = Lowering(program, stage, base_dir, orders)
    cx.site_cache = site_cache
    cx.syntax_line = min((d.span.line for d in prior if d.severity == "error" and d.span
                          and d.span.file == program.file), default=1 << 62)
    try:
        _block(cx, program.body)
    except Abort:
        return cx, True
    return cx, False


def _result(cx: Lowering, program: ast.Program, stage, prior, aborted: bool) -> ir.MotionProgram:
    """The program, or the DiagnosticError of its errors (with ``.sources`` and ``.prefix``)."""
    items = [(d.span.line if d.span else 0, d) for d in prior] + cx.diags

    def place(it):  # by line, then column within it (a syntax error and a semantic one can share a line)
        sp = it[1].span
        same = sp is not None and sp.file == program.file and sp.line == it[0]
        return it[0], sp.col if same else 0  # a CSV row's error keeps its place after its statement

    items.sort(key=place)
    diags = [d for _, d in items]
    if any(d.severity == "error" for d in diags):
        err = DiagnosticError(diags)
        err.sources = cx.sources  # type: ignore[attr-defined]
        cut = len(cx.ops) if cx.cut is None else cx.cut
        # what runs before the first error, for the trajectory check (pipeline.build); not
        # after an abort on the work cap, when the prefix is the 200,000 ops that hit it
        err.prefix = None if aborted else ir.MotionProgram(  # type: ignore[attr-defined]
            tuple(cx.ops[:cut]), tuple(stage.home.pose), tuple(cx.statements), cx.sources, ())
        raise err
    if not cx.ops:
        # nothing to plan: the stream would be the home pose alone (1 sample), which is almost
        # surely not what was meant (an empty file, a file of comments, lets and limits)
        diags.insert(0, Diagnostic("warning", "W-empty", "program has no motion statements", Span(program.file, 1, 1)))
    return ir.MotionProgram(tuple(cx.ops), tuple(stage.home.pose), tuple(cx.statements), cx.sources, tuple(diags))


def _block(cx: Lowering, body) -> None:
    for node in body:
        if cx.cut is None and node.span.file == cx.prog.file and node.span.line >= cx.syntax_line:
            cx.cut = len(cx.ops)
        count_statement(cx, node)
        if isinstance(node, ast.Let):
            _let(cx, node)
        elif isinstance(node, ast.Repeat):
            _repeat(cx, node)
        else:
            _command(cx, node)


def _let(cx: Lowering, node: ast.Let) -> None:
    cx.stmt = None
    v = values.resolve(cx, node.value)
    if v is not None:
        cx.vars[node.name] = v
    else:
        cx.vars.pop(node.name, None)
        cx.broken.add(node.name)


def _repeat(cx: Lowering, node: ast.Repeat) -> None:
    cx.stmt = None
    if len(cx.iters) >= MAX_DEPTH:
        # the parser reported E-nesting where the cap is crossed; the blocks inside are not
        # lowered, so the walk's recursion stays as shallow as the cap however deep they go
        return
    n = None
    if node.count is not None:
        n = values.count(cx, ast.Arg("count", node.count, node.count.span), "repeat count", minimum=1)
    expand(cx, node, n, lambda body: _block(cx, body))


def _command(cx: Lowering, node: ast.Command) -> None:
    cx.stmt = node
    entry = STATEMENTS.get(node.name)
    if entry is None:
        cx.suggested = set()
        cx.err("E-unknown-stmt", f"unknown statement '{node.name}'" + values.did_you_mean(node.name, STATEMENTS),
               node.name_span, "statements: " + " ".join(STATEMENTS))
        return
    schema, handler = entry
    handler(cx, node, bind(cx, node, schema))


__all__ = ["lower", "lower_partial", "MAX_OPS", "MAX_WORK", "MAX_DURATION_S", "STATEMENTS"]
