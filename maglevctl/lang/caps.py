"""Size caps and repeats: every op goes through :func:`emit`, every ``repeat`` through :func:`expand`.

Caps (docs/language.md, "Limits, checks and caps"): at most MAX_OPS ops, MAX_WORK executed
statements plus ops, and MAX_DURATION_S of lower-bound motion time. A ``repeat`` is lowered
once; its later iterations are checked against the caps from what the first one made, before
they are expanded, so ``repeat 1000000000 { ... }`` fails at once without using memory.
"""

from __future__ import annotations

from maglevctl import ir
from maglevctl.lang import ast
from maglevctl.lang.context import Abort, Lowering
from maglevctl.units import TIME, fmt_apart

MAX_OPS = 200_000
MAX_WORK = 500_000
MAX_DURATION_S = 4_000.0  # 20,000,000 samples at 5 kHz: the planner's sample cap (plan.MAX_SAMPLES)


def count_statement(cx: Lowering, node) -> None:
    """Count one executed statement against MAX_WORK; past it, report and stop the walk."""
    cx.work += 1
    if cx.work > MAX_WORK:
        cx.err("E-too-large", f"the program executes more than {MAX_WORK:,} statements and ops", node.span)
        raise Abort


def emit(cx: Lowering, op, duration_lb: float) -> None:
    """Append ``op`` (``duration_lb``: a lower bound of its time, s) and follow the pose;
    past the op cap report and stop, past the duration cap report once and drop the op."""
    if len(cx.ops) >= MAX_OPS:
        cx.err("E-too-large", f"the program has more than {MAX_OPS:,} ops", cx.stmt.span)
        raise Abort
    if cx.duration + duration_lb > MAX_DURATION_S:
        if not cx.too_long:  # report once, at the statement that crosses the cap
            cx.too_long = True
            shown = fmt_apart(cx.duration + duration_lb, MAX_DURATION_S, TIME)
            cx.err("E-too-large", f"the program would take at least {shown}; programs are capped at "
                   f"{MAX_DURATION_S:g} s ({MAX_DURATION_S * 5000:,.0f} samples at 5 kHz)", cx.stmt.span)
        return
    cx.duration += duration_lb
    cx.work += 1
    cx.ops.append(op)
    if op.origin.site < 0:
        cx.focus_offset = 0.0  # the stage now rests at this z: it is the next sites' base
    cx.pose = list(ir.end_pose(op, tuple(cx.pose)))


def room_for(cx: Lowering, n_ops: int, what: str) -> bool:
    """Would ``n_ops`` more ops fit under MAX_OPS? If not, say so at the statement."""
    if len(cx.ops) + n_ops > MAX_OPS:
        cx.err("E-too-large", f"{what} would make {_n(n_ops)} ops; the program cap is {MAX_OPS:,}",
               cx.stmt.span, *((f"the program has {_n(len(cx.ops))} op{'s' if len(cx.ops) != 1 else ''} before it",)
                                if cx.ops else ()))
        return False
    return True


def expand(cx: Lowering, node: ast.Repeat, n: int | None, block) -> None:
    """Lower the body of ``repeat n`` with ``block(body)``: once, then, if the caps allow the
    other n - 1 iterations, those (``n`` None: its count was bad, the body runs once)."""
    line = node.span.line
    ops0, work0, dur0, errs0 = len(cx.ops), cx.work, cx.duration, len(cx.diags)
    _iteration(cx, 0, line, block, node.body)
    if n is None or n == 1 or cx.too_long or len(cx.diags) > errs0 and _too_large_since(cx, errs0):
        return
    k_ops, k_work, k_dur = len(cx.ops) - ops0, cx.work - work0, cx.duration - dur0
    rest = n - 1
    cx.stmt = None
    problem = None
    if len(cx.ops) + k_ops * rest > MAX_OPS:
        problem = (f"repeat {_n(n)} would make {_n(ops0 + k_ops * n)} ops; the cap is {MAX_OPS:,}",
                   f"the block makes {k_ops:,} op{'s' if k_ops != 1 else ''} per iteration")
    elif cx.work + max(1, k_work) * rest > MAX_WORK:
        problem = (f"repeat {_n(n)} would execute {_n(work0 + max(1, k_work) * n)} statements and ops; "
                   f"the cap is {MAX_WORK:,}",)
    elif cx.duration + k_dur * rest > MAX_DURATION_S:
        problem = (f"repeat {_n(n)} would take at least {fmt_apart(dur0 + k_dur * n, MAX_DURATION_S, TIME)}; "
                   f"programs are capped at {MAX_DURATION_S:g} s",)
    if problem:  # not expanded; lowering goes on so later statements are still checked
        cx.err("E-too-large", problem[0], node.span, *problem[1:])
        return
    for it in range(1, n):
        _iteration(cx, it, line, block, node.body)


def _iteration(cx: Lowering, it: int, line: int, block, body) -> None:
    cx.iters.append((it, line))
    try:
        block(body)
    finally:
        cx.iters.pop()


def _too_large_since(cx: Lowering, i0: int) -> bool:
    return any(d.code == "E-too-large" for _, d in cx.diags[i0:])


def _n(k: int) -> str:
    """A count for a message: 1,000,000 or, past 1e12, 1e+30."""
    return f"{k:,}" if k < 10**12 else f"{k:.3g}"
