"""Compile + sample speed, and path durations against the time-optimal bound.

1. A 200 s program (about 1,000,000 samples at 5 kHz: a step-and-repeat grid of line moves
   and dwells, built directly as IR) is planned and sampled; the best of 3 wall times is
   printed beside a naive loop that calls ruckig's ``Trajectory.at_time`` once per sample
   over the same ruckig trajectories, and the ratio.
2. For the paper's circle (5 mm, 0.5 rad/s), star (5 points, outer 10 mm, inner 4 mm,
   2.5 mm/s; the paper gives no star dimensions) and helix (7 turns, 500 um, 2.3 rad/s,
   70 um rise), the planned path duration (approach excluded) is printed beside the
   acceleration-limited time-optimal bound: toppra (TOPPRA, ConstAccel) on a fine explicit
   grid, in millimetres (its automatic grid breaks in metres), with the same per-axis
   velocity and acceleration limits, the requested path speed as the velocity limit of an
   extra arc-length coordinate, and no jerk limit.  The star's bound is the sum over its
   edges (a path through a corner must stop there).

3. benchmarks/bench_check.py: ``check`` against the per-sample check it replaced.

Run: PYTHONPATH=. python benchmarks/bench_compile.py
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from maglevctl import ir
from maglevctl.plan import plan, sample
from maglevctl.plan.compile import stage_motion_limits
from maglevctl.plan.path import star_vertices
from maglevctl.plan.trajectory import Line
from maglevctl.stage import load_stage


def grid_program(stage, duration_s: float = 200.0) -> ir.MotionProgram:
    lim = stage_motion_limits(stage)
    ops = []
    z = stage.home.pose[2]
    k = 0
    t = 0.0
    from maglevctl.plan.ptp import line_move_duration

    cur = stage.home.pose
    while t < duration_s:
        i, j = divmod(k, 11)
        x = -0.05 + 0.01 * (j if i % 2 == 0 else 10 - j)
        y = -0.05 + 0.01 * (i % 11)
        tgt = (x, y, z, 0.0, 0.0, 0.0)
        d = line_move_duration(cur, tgt, lim)
        dwell = min(0.05, duration_s - t - d)
        if d + max(dwell, 0) > duration_s - t:
            break
        ops.append(ir.Move(tgt, lim, ir.Origin(0, iteration=k)))
        if dwell > 0:
            ops.append(ir.Dwell(dwell, ir.Origin(1, iteration=k)))
        t += d + max(dwell, 0)
        cur = tgt
        k += 1
    ops.append(ir.Dwell(max(0.0, duration_s - t), ir.Origin(1)))
    return ir.MotionProgram(tuple(ops), stage.home.pose, ())


def best_of(fn, n=3):
    best = math.inf
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def naive_at_time(traj) -> float:
    """Per-sample ruckig at_time over the same (normalised, 1-DOF) ruckig trajectories."""
    from ruckig import InputParameter, Ruckig, Trajectory

    from maglevctl.plan.ptp import MARGIN, NORM_CAP, _line_limits

    T = traj.cycle_s
    t0 = time.perf_counter()
    pos = np.empty((traj.total_cycles + 1, 6))
    for seg, k0, n, lim in zip(traj.segments, traj.start_cycle, traj.cycles, traj.limits):
        if not isinstance(seg, Line):
            pos[k0:k0 + n] = seg.end_pose
            continue
        ln = seg.line
        v_u, a_u, j_u = _line_limits(ln.delta, lim, None)
        tau = j_u ** (-1 / 3)
        inp = InputParameter(1)
        inp.current_position, inp.target_position = [0.0], [1.0]
        inp.max_velocity = [min(v_u * tau, NORM_CAP) * (1 - MARGIN)]
        inp.max_acceleration = [min(a_u * tau * tau, NORM_CAP) * (1 - MARGIN)]
        inp.max_jerk = [1 - MARGIN]
        inp.minimum_duration = ln.duration_s / tau
        rt = Trajectory(1)
        Ruckig(1).calculate(inp, rt)
        for k in range(n):
            p, _, _ = rt.at_time(k * T / tau)
            pos[k0 + k] = ln.start + p[0] * ln.delta
    pos[-1] = traj.end_pose
    return time.perf_counter() - t0


def toppra_bound_mm(points_mm: np.ndarray, path_speed_mmps: float, vlim_mmps, alim_mmps2, n_grid=4001) -> float:
    """Time-optimal duration (s) of the rest-to-rest traverse of a polyline densely sampled
    from a smooth path (N, 3) in mm, under per-axis velocity / acceleration limits and a path
    speed limit (arc length as a fourth coordinate), without a jerk limit."""
    import toppra as ta

    logging.getLogger("toppra").setLevel(logging.ERROR)
    seg = np.linalg.norm(np.diff(points_mm, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    way = np.column_stack([points_mm, s])
    path = ta.SplineInterpolator(s, way)
    vlim = np.array([[-v, v] for v in (*vlim_mmps, path_speed_mmps)])
    alim = np.array([[-a, a] for a in (*alim_mmps2, 1e12)])
    algo = ta.algorithm.TOPPRA(
        [ta.constraint.JointVelocityConstraint(vlim), ta.constraint.JointAccelerationConstraint(alim)],
        path, gridpoints=np.linspace(0.0, s[-1], n_grid), parametrizer="ParametrizeConstAccel",
    )
    jt = algo.compute_trajectory(0.0, 0.0)
    if jt is None:
        raise RuntimeError("toppra found no parametrisation")
    return float(jt.duration)


def path_bench(stage) -> None:
    lim = stage_motion_limits(stage)
    vl = [v * 1e3 for v in lim.vel[:3]]
    al = [a * 1e3 for a in lim.acc[:3]]
    home = stage.home.pose
    cases = []
    circle = ir.Circle((0.0, 0.0), 5e-3, 1.0, 5e-3 * 0.5, lim, ir.Origin(0))
    th = np.linspace(0, 2 * math.pi, 4001)
    cases.append(("circle 5 mm, 0.5 rad/s", circle,
                  [np.column_stack([5 * np.cos(th), 5 * np.sin(th), 0 * th])], 2.5))
    helix = ir.Circle((0.0, 0.0), 500e-6, 7.0, math.hypot(500e-6 * 2.3, 70e-6 / (7 * 2 * math.pi / 2.3)),
                      lim, ir.Origin(0), rise_m=70e-6)
    th = np.linspace(0, 14 * math.pi, 28001)
    cases.append(("helix 7 x 500 um, 2.3 rad/s", helix,
                  [np.column_stack([0.5 * np.cos(th), 0.5 * np.sin(th), 0.07 * th / th[-1]])], helix.speed_mps * 1e3))
    star = ir.Star((0.0, 0.0), 5, 10e-3, 4e-3, 2.5e-3, lim, ir.Origin(0))
    v = star_vertices(star) * 1e3
    edges = [np.column_stack([np.linspace(a[0], b[0], 201), np.linspace(a[1], b[1], 201), np.zeros(201)])
             for a, b in zip(v[:-1], v[1:])]
    cases.append(("star 5 x 10/4 mm, 2.5 mm/s", star, edges, 2.5))
    print(f"{'path':<30} {'planned (s)':>12} {'bound (s)':>10} {'ratio':>7}")
    for name, op, pieces, speed in cases:
        traj = plan(ir.MotionProgram((op,), home, ()), stage)
        planned = sum(s.duration_s for s in traj.segments[1:])  # [0] is the approach
        bound = sum(toppra_bound_mm(p, speed, vl, al) for p in pieces)
        print(f"{name:<30} {planned:>12.4f} {bound:>10.4f} {planned / bound:>7.4f}")


def main() -> None:
    stage = load_stage()
    prog = grid_program(stage)
    plan(prog, stage)  # warm up imports
    t_fast, sp = best_of(lambda: sample(plan(prog, stage), stage))
    traj = plan(prog, stage)
    t_naive = naive_at_time(traj)
    print(f"program: {len(prog.ops)} ops, {traj.duration_s:.1f} s, {len(sp)} samples")
    print(f"plan + sample (vectorised, best of 3): {t_fast:.3f} s")
    print(f"naive per-sample ruckig at_time loop:  {t_naive:.3f} s")
    print(f"ratio naive / vectorised:              {t_naive / t_fast:.1f}x")
    path_bench(stage)
    # the check's cost against the per-sample check, measured in the same run (issue 11)
    import bench_check

    bench_check.main()


if __name__ == "__main__":
    main()
