"""Helpers for the planner and checker tests: IR built directly, stream verification."""

from __future__ import annotations

import numpy as np

from maglevctl import ir
from maglevctl.diagnostics import Span
from maglevctl.plan.compile import stage_motion_limits

REL = 1e-9


def program(stage, ops, n_statements=None):
    n = n_statements if n_statements is not None else max([op.origin.stmt for op in ops] + [-1]) + 1
    stm = tuple(ir.Statement(Span("t.prog", i + 1, 1, i + 1, 5), f"stmt {i}") for i in range(n))
    return ir.MotionProgram(tuple(ops), stage.home.pose, stm)


def limits(stage, scale=(1.0, 1.0, 1.0), planar=None) -> ir.MotionLimits:
    L = stage_motion_limits(stage)
    return ir.MotionLimits(
        planar if planar is not None else L.planar_speed_mps,
        tuple(v * scale[0] for v in L.vel), tuple(a * scale[1] for a in L.acc), tuple(j * scale[2] for j in L.jerk),
    )


def assert_within(sp, lim: ir.MotionLimits):
    """Every sample within the per-axis and planar limits (1e-9 relative)."""
    for arr, l in ((sp.vel, lim.vel), (sp.acc, lim.acc), (sp.jerk, lim.jerk)):
        assert np.all(np.abs(arr) <= np.asarray(l) * (1 + REL)), (np.abs(arr).max(axis=0), l)
    assert np.all(np.hypot(sp.vel[:, 0], sp.vel[:, 1]) <= lim.planar_speed_mps * (1 + REL))


def assert_continuous(traj):
    """Position, velocity and acceleration agree across every segment boundary."""
    for b in traj.starts_s[1:]:
        eps = 1e-9
        before = traj.evaluate(np.array([b - eps]))
        at = traj.evaluate(np.array([b]))
        for k, (x, y) in enumerate(zip(before[:3], at[:3])):
            # what the next derivative can change in eps (v 25 mm/s, a 1 m/s^2, j 50 m/s^3), x2
            tol = 2 * eps * [0.025, 1.0, 50.0][k] + 1e-15
            assert np.all(np.abs(x - y) <= tol), (b, k, x, y)
