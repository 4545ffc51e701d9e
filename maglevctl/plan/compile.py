"""Motion IR -> :class:`~maglevctl.plan.trajectory.Trajectory` (the planner proper).

A program starts at rest at ``program.start_pose``.  Ops are planned in order:

* ``Move``   one ruckig line (:mod:`maglevctl.plan.ptp`); a zero-length move adds nothing;
* ``Dwell``  a hold, rounded up to whole cycles;
* ``Expose`` an :class:`~maglevctl.plan.exposure.Exposure` at the current sample (where the
  site's move ended) and a hold of its exposure (or fixed dwell) time; the wait for
  in-position before it takes no plan time (plan/exposure.py);
* ``Circle``, ``Star``: an automatic line approach from the current pose to
  :func:`maglevctl.ir.start_pose` (the op's limits, no speed cap), then the path
  (:mod:`maglevctl.plan.path`);
* ``Sine``   the enveloped wave about the current pose.

Each op then leaves the stage exactly at :func:`maglevctl.ir.end_pose` (the pose carried to
the next op is that value, not a re-computed one), and every segment carries the op's Origin.

Requests that break a limit the planner itself needs (a circle faster than the planar
speed, a centripetal acceleration beyond the limit, ...) are error diagnostics at the
statement; planning continues with a feasible value so that one pass reports everything.
Past ``max_samples`` (default :data:`MAX_SAMPLES`) the planner stops with E-too-large
before anything of that size is allocated.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl import ir
from maglevctl.diagnostics import Diagnostic, DiagnosticError, Span
from maglevctl.plan import exposure, path
from maglevctl.plan.ptp import PlanError, plan_line
from maglevctl.plan.trajectory import Hold, Line, Trajectory

MAX_SAMPLES = 20_000_000
"""Sample cap: 20 million samples, 4000 s (66.7 min) at 5 kHz, 3.8 GB of float64 setpoints."""


def _span(program: ir.MotionProgram, origin: ir.Origin) -> Span | None:
    if 0 <= origin.stmt < len(program.statements):
        return program.statements[origin.stmt].span
    return None


def too_large(program: ir.MotionProgram, origin: ir.Origin | None, cycles: int, cycle_s: float,
              max_samples: int) -> DiagnosticError:
    span = _span(program, origin) if origin is not None else None
    msg = (f"the program lasts at least {cycles * cycle_s:.6g} s ({cycles + 1} samples at {1 / cycle_s:.6g} Hz), "
           f"past the cap of {max_samples} samples ({(max_samples - 1) * cycle_s / 60:.4g} min)")
    return DiagnosticError([Diagnostic("error", "E-too-large", msg, span)])


def plan(program: ir.MotionProgram, stage, max_samples: int = MAX_SAMPLES) -> Trajectory:
    """Plan ``program`` on ``stage``; raises DiagnosticError with every planning error."""
    cycle_s = stage.sample_period_s
    cur = np.asarray(program.start_pose, dtype=float)
    segs: list = []
    exposures: list = []
    diags: list[Diagnostic] = []
    total, limit_cycles = 0, max_samples - 1
    profiles: dict = {}  # line moves with the same unit limits share one profile (ptp.plan_line)

    def add(seg, lim=None) -> None:
        nonlocal total
        n = int(round(seg.duration_s / cycle_s))
        if n <= 0:
            return
        segs.append((seg, total, n, lim))
        total += n
        if total > limit_cycles:
            raise too_large(program, seg.origin, total, cycle_s, max_samples)

    for op in program.ops:
        span = _span(program, op.origin)
        try:
            if isinstance(op, ir.Dwell):
                if not (op.duration_s >= 0 and math.isfinite(op.duration_s)):
                    raise PlanError(f"dwell duration must be non-negative and finite, got {op.duration_s} s")
                n = math.ceil(op.duration_s / cycle_s - 1e-9)
                if total + n > limit_cycles:
                    raise too_large(program, op.origin, total + n, cycle_s, max_samples)
                add(Hold(cur.copy(), n * cycle_s, op.origin), None)
                continue
            if isinstance(op, ir.Expose):
                e = exposure.from_op(op, total, cur, cycle_s)
                if e.fixed and e.n_hold >= e.n_expose:
                    raise PlanError(f"the hold ({e.n_hold} periods) leaves nothing of the {e.n_expose}-period dwell "
                                    "for the exposure")
                if total + e.n_expose > limit_cycles:
                    raise too_large(program, op.origin, total + e.n_expose, cycle_s, max_samples)
                exposures.append(e)
                add(Hold(cur.copy(), e.n_expose * cycle_s, op.origin), None)
                continue
            if isinstance(op, ir.Move):
                add(Line(plan_line(cur, op.target, op.limits, op.speed_mps, cycle_s, profiles), op.origin), op.limits)
                cur = np.asarray(op.target, dtype=float)
                continue
            here = tuple(float(v) for v in cur)
            first = np.asarray(ir.start_pose(op, here), dtype=float)
            if isinstance(op, (ir.Circle, ir.Star)):
                add(Line(plan_line(cur, first, op.limits, None, cycle_s, profiles), op.origin, approach=True), op.limits)
            if isinstance(op, ir.Circle):
                new, errs = path.plan_circle(op, first, cycle_s)
            elif isinstance(op, ir.Star):
                new, errs = path.plan_star(op, first, cycle_s)
            elif isinstance(op, ir.Sine):
                if op.freq_hz > 0 and math.isfinite(op.cycles / op.freq_hz):
                    n = math.ceil(op.cycles / op.freq_hz / cycle_s)
                    if total + n > limit_cycles:
                        raise too_large(program, op.origin, total + n, cycle_s, max_samples)
                new, errs = path.plan_sine(op, first, cycle_s)
            else:  # pragma: no cover - the IR has no other ops
                raise PlanError(f"unknown op {type(op).__name__}")
            for seg in new:
                add(seg, op.limits)
            for msg in errs:
                diags.append(Diagnostic("error", "E-limit", msg, span))
            cur = np.asarray(ir.end_pose(op, here), dtype=float)
        except PlanError as exc:
            diags.append(Diagnostic("error", "E-plan", str(exc), span))
    if any(d.severity == "error" for d in diags):
        raise DiagnosticError(diags)
    return Trajectory(
        segments=tuple(s for s, _, _, _ in segs),
        start_cycle=np.array([a for _, a, _, _ in segs], dtype=np.int64),
        cycles=np.array([n for _, _, n, _ in segs], dtype=np.int64),
        limits=tuple(m for _, _, _, m in segs),
        cycle_s=cycle_s,
        start_pose=np.asarray(program.start_pose, dtype=float),
        statements=program.statements,
        exposures=tuple(exposures),
    )


def stage_motion_limits(stage) -> ir.MotionLimits:
    """The stage's own limits as IR MotionLimits (what a program has before any ``limits``)."""
    _, _, vel, acc, jerk = stage.limits.as_arrays()
    return ir.MotionLimits(stage.limits.planar_speed_mps, tuple(vel), tuple(acc), tuple(jerk))
