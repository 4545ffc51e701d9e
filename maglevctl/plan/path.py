"""Paths: circle / helix, star and sine, each as jerk-limited trajectory segments.

Every function takes the op, the pose the stage stands at when the pattern begins (after its
approach move, i.e. :func:`maglevctl.ir.start_pose`) and returns segments plus the list of
requested values that break a limit (as ``(message, ...)`` strings for the caller to turn
into diagnostics).  When a request is infeasible the path is still planned, with the value
reduced to what the limits allow, so that the rest of the program can be checked; the
caller reports the error, so nothing is clamped silently.

**Circle / helix** (constant curvature).  With arc length L = sqrt((r*sweep)^2 + rise^2) and
planar fraction c = r*sweep/L, curvature of the xy projection k = c^2/r, the path is one
1-D ruckig profile in u = s/L (:func:`maglevctl.plan.ptp.plan_unit`) with:

* path speed      v <= v_max = requested speed (3-D for a helix);  the requested speed must
  itself satisfy the planar limit (c v), per-axis x/y speed (c v) and z speed (rise/L v);
* acceleration    ||a_xy||^2 = (c a_t)^2 + (k v^2)^2 <= a_xy^2 with a_xy = min(acc_x, acc_y),
  so the tangential limit is a_t <= sqrt(a_xy^2 - (k v_max^2)^2) / c, and rise/L a_t <= acc_z;
* jerk            ||j_xy|| <= c |j_t| + c^3 v^3 / r^2 + 3 c^2 v |a_t| / r <= min(jerk_x, jerk_y),
  so |j_t| gets what is left of the budget (a_t is lowered first, if needed, so that at
  least half the budget remains); rise/L |j_t| <= jerk_z.

These bounds are sufficient (the norm of the xy vector bounds each component), so the
stream is within every limit by construction; the checker verifies it anyway.  The
approach is a :class:`Line` to the first point, the arc starts and ends at rest.

**Star.** The star's edges are straight lines: a path through a vertex with a corner must
stop there (any non-zero speed through a corner needs infinite acceleration), so the star
is the sequence of rest-to-rest line moves vertex to vertex at the requested speed, which is
also what the acceleration-limited time-optimal bound does.  No blending tolerance.

**Sine.** amplitude * sin(2 pi f t) on one axis about the current pose, multiplied by a
smooth envelope e(t) (order-7 smoothstep) that rises over the first cycle and falls over the
last (over half the wave each when cycles < 2), so the wave starts and ends at rest with
continuous acceleration and jerk; a second order-7 step over the last cycle carries the
pose to base + amplitude * sin(2 pi f T) where :func:`maglevctl.ir.end_pose` puts it (zero
for whole and half cycles).  The envelope lowers the amplitude in the first and last cycle.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl import ir
from maglevctl.plan.ptp import PlanError, plan_line, plan_unit
from maglevctl.plan.trajectory import Arc, Line, Wave
from maglevctl.units import LENGTH, SPEED, fmt

J_BUDGET_KEEP = 0.5  # fraction of the xy jerk budget reserved for the tangential jerk


def _fmt_speed(v: float) -> str:
    return fmt(v, SPEED, 6, prefix="m")


def plan_circle(op: ir.Circle, base: np.ndarray, cycle_s: float) -> tuple[list, list[str]]:
    """Segments ([Arc]) and limit messages for a circle / helix starting at pose ``base``."""
    lim = op.limits
    errors: list[str] = []
    r = op.radius_m
    sweep = 2.0 * math.pi * op.turns
    if not (r > 0 and math.isfinite(r) and sweep > 0 and math.isfinite(sweep)):
        raise PlanError(f"circle needs a positive radius and turns, got radius {r} m, turns {op.turns}")
    L_xy = r * sweep
    L = math.hypot(L_xy, op.rise_m)
    c = L_xy / L
    zf = abs(op.rise_m) / L
    kappa = c * c / r
    v_req = op.speed_mps
    if not (v_req > 0 and math.isfinite(v_req)):
        raise PlanError(f"path speed must be positive and finite, got {v_req} m/s")
    kind = "helix" if op.rise_m else "circle"
    v = v_req
    caps = [
        (lim.planar_speed_mps / c, "planar speed", lim.planar_speed_mps, c),
        (lim.vel[0] / c, "x speed", lim.vel[0], c),
        (lim.vel[1] / c, "y speed", lim.vel[1], c),
    ]
    if zf > 0:
        caps.append((lim.vel[2] / zf, "z speed", lim.vel[2], zf))
    for cap, name, limit, f in caps:
        if v_req > cap * (1 + 1e-9):
            errors.append(f"{kind} {name} {_fmt_speed(v_req * f)} exceeds the limit {_fmt_speed(limit)}")
        v = min(v, cap)
    a_xy = min(lim.acc[0], lim.acc[1])
    a_n = kappa * v_req * v_req
    if a_n >= a_xy:
        errors.append(
            f"{kind} centripetal acceleration {a_n:.6g} m/s^2 (v^2/r at {_fmt_speed(v_req * c)}, "
            f"r = {fmt(r, LENGTH)}) reaches the acceleration limit {a_xy:.6g} m/s^2")
        v = min(v, math.sqrt(0.9 * a_xy / kappa))
    a_t = math.sqrt(a_xy * a_xy - (kappa * v * v) ** 2) / c
    if zf > 0:
        a_t = min(a_t, lim.acc[2] / zf)
    j_xy = min(lim.jerk[0], lim.jerk[1])
    j_fixed = c**3 * v**3 / r**2
    if j_fixed >= j_xy:
        errors.append(f"{kind} jerk {j_fixed:.6g} m/s^3 (v^3/r^2) at constant speed reaches the jerk limit {j_xy:.6g} m/s^3")
        v = min(v, (0.5 * j_xy * r * r) ** (1 / 3) / c)
        j_fixed = c**3 * v**3 / r**2
        a_t = min(a_t, math.sqrt(a_xy * a_xy - (kappa * v * v) ** 2) / c)
    budget = j_xy - j_fixed
    a_t = min(a_t, (1 - J_BUDGET_KEEP) * budget * r / (3.0 * c * c * v))
    j_t = (budget - 3.0 * c * c * v * a_t / r) / c
    if zf > 0:
        j_t = min(j_t, lim.jerk[2] / zf)
    prof = plan_unit(v / L, a_t / L, j_t / L, cycle_s)
    arc = Arc(base=np.asarray(base, dtype=float), center=op.center, radius_m=r, start_rad=op.start_rad,
              sweep_rad=sweep, rise_m=op.rise_m, profile=prof, origin=op.origin)
    return [arc], errors


def star_vertices(op: ir.Star) -> np.ndarray:
    """(2*points + 1, 2) vertex positions (m): tips on outer_m, notches on inner_m, closed."""
    k = np.arange(2 * op.points + 1)
    ang = op.start_rad + k * math.pi / op.points
    rad = np.where(k % 2 == 0, op.outer_m, op.inner_m)
    pts = np.column_stack([op.center[0] + rad * np.cos(ang), op.center[1] + rad * np.sin(ang)])
    pts[-1] = pts[0]
    return pts


def plan_star(op: ir.Star, base: np.ndarray, cycle_s: float) -> tuple[list, list[str]]:
    """Segments (one rest-to-rest Line per edge) and limit messages for a star from ``base``."""
    errors: list[str] = []
    if op.speed_mps > op.limits.planar_speed_mps * (1 + 1e-9):
        errors.append(f"star speed {_fmt_speed(op.speed_mps)} exceeds the planar speed limit "
                      f"{_fmt_speed(op.limits.planar_speed_mps)}")
    segs = []
    cur = np.asarray(base, dtype=float).copy()
    for p in star_vertices(op)[1:]:
        tgt = cur.copy()
        tgt[0], tgt[1] = p
        line = plan_line(cur, tgt, op.limits, speed_mps=op.speed_mps, cycle_s=cycle_s)
        if line.duration_s > 0:
            segs.append(Line(line, op.origin))
        cur = tgt
    return segs, errors


def plan_sine(op: ir.Sine, base: np.ndarray, cycle_s: float) -> tuple[list, list[str]]:
    """Segments ([Wave]) for a sine; its limits are left to the checker (they are exact there)."""
    if not (op.freq_hz > 0 and op.cycles > 0 and math.isfinite(op.freq_hz) and math.isfinite(op.cycles)):
        raise PlanError(f"sine needs a positive frequency and cycles, got {op.freq_hz} Hz, {op.cycles} cycles")
    T = op.cycles / op.freq_hz
    ramp = min(1.0 / op.freq_hz, 0.5 * T)
    n = max(1, math.ceil(T / cycle_s - 1e-9))
    wave = Wave(base=np.asarray(base, dtype=float), axis=op.axis, amplitude=op.amplitude,
                omega=2.0 * math.pi * op.freq_hz, wave_s=T, ramp_s=ramp, duration_s=n * cycle_s, origin=op.origin)
    return [wave], []
