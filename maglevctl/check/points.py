"""Where to look between samples: the times at which a segment's extrema lie.

* Line: u(t) is piecewise cubic, so the pose is monotone between its end poses (extrema at
  the ends), |velocity| peaks where d2u/dt2 = 0 inside a phase (s = -c2 / (3 c3)),
  |acceleration| at phase ends (it is linear in a phase) and the jerk is constant in a
  phase: evaluating the phase starts, ends and zero-acceleration points gives every
  per-axis and planar peak exactly.  Vertical readings are linear in the pose: ends again.
* Arc: the same points of its u profile, plus exact bounds: x, y ranges from the swept
  angle, planar speed r*sweep*|du/dt| (exact), ||a_xy|| <= r sqrt(th''^2 + th'^4) and
  ||j_xy|| <= r (|th'''| + th'^3 + 3 th' |th''|) from the profile's exact peaks.  When every
  bound is inside its limit nothing between samples can break one; otherwise the arc is
  evaluated on a grid ``OVERSAMPLE`` times finer than the sample period, and that decides.
* Wave (sine): evaluated on the ``OVERSAMPLE`` grid.
* Hold: constant, nothing between samples.

The phase currents are checked at the same points (for a line move they include the
acceleration extrema; the commutation angle between samples is not searched).
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.plan.trajectory import Arc, Hold, Line, Trajectory, Wave

OVERSAMPLE = 8


def _profile_times(prof) -> list[np.ndarray]:
    out = [prof.breaks, prof.acc_extrema_s]
    c2, c3 = prof.coef[:, 2], prof.coef[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(c3 != 0.0, -c2 / (3.0 * c3), -1.0)
    ok = (s > 0.0) & (prof.breaks + s < prof.acc_extrema_s)
    out.append((prof.breaks + s)[ok])
    return out  # a phase start evaluates that phase, so its (constant) jerk is seen too


def _angle_range_hits(th0: float, sweep: float, phase: float) -> bool:
    """True when some angle phase + k*2pi lies in [th0, th0 + sweep]."""
    k = math.ceil((th0 - phase) / (2 * math.pi))
    return phase + k * 2 * math.pi <= th0 + sweep


def arc_within_bounds(seg: Arc, lims) -> bool:
    """True when the exact/upper bounds of ``seg`` are all inside ``lims``.

    ``lims`` = (lo (6,), hi (6,), vel (6,), acc (6,), jerk (6,), planar) in force.
    """
    lo, hi, vel, acc, jerk, planar = lims
    r, S, p = seg.radius_m, seg.sweep_rad, seg.profile
    cx, cy = seg.center
    xs = [cx + r * math.cos(seg.start_rad), cx + r * math.cos(seg.start_rad + S)]
    ys = [cy + r * math.sin(seg.start_rad), cy + r * math.sin(seg.start_rad + S)]
    xmax = cx + r if _angle_range_hits(seg.start_rad, S, 0.0) else max(xs)
    xmin = cx - r if _angle_range_hits(seg.start_rad, S, math.pi) else min(xs)
    ymax = cy + r if _angle_range_hits(seg.start_rad, S, 0.5 * math.pi) else max(ys)
    ymin = cy - r if _angle_range_hits(seg.start_rad, S, 1.5 * math.pi) else min(ys)
    w, w1, w2 = S * p.peak_vel, S * p.peak_acc, S * p.peak_jerk
    v_xy = r * w
    a_xy = r * math.sqrt(w1 * w1 + w**4)
    j_xy = r * (w2 + w**3 + 3 * w * w1)
    ok = (xmin >= lo[0] and xmax <= hi[0] and ymin >= lo[1] and ymax <= hi[1]
          and v_xy <= planar and v_xy <= min(vel[0], vel[1])
          and a_xy <= min(acc[0], acc[1]) and j_xy <= min(jerk[0], jerk[1]))
    return bool(ok)


def extra_times(traj: Trajectory, seg_limits=None) -> np.ndarray:
    """(M,) absolute times (s) between samples where the trajectory's extrema may lie.

    ``seg_limits(i)`` gives the limits tuple of :func:`arc_within_bounds` for segment i;
    without it every arc is oversampled.
    """
    parts: list[np.ndarray] = []
    T = traj.cycle_s
    for i, (seg, t0, n) in enumerate(zip(traj.segments, traj.starts_s, traj.cycles)):
        fine = False
        if isinstance(seg, Line):
            parts += [t0 + x for x in _profile_times(seg.line.profile)]
        elif isinstance(seg, Arc):
            parts += [t0 + x for x in _profile_times(seg.profile)]
            fine = seg_limits is None or not arc_within_bounds(seg, seg_limits(i))
        elif isinstance(seg, Wave):
            fine = True
        if fine:
            k = np.arange(int(n) * OVERSAMPLE)
            parts.append(t0 + (k[k % OVERSAMPLE != 0]) * (T / OVERSAMPLE))
    if not parts:
        return np.zeros(0)
    return np.concatenate(parts)


def candidate_points(traj: Trajectory, seg_limits=None) -> tuple[np.ndarray, np.ndarray]:
    """(t (M,) s, seg (M,) int): the points where each segment's extrema lie, in time order.

    The analytic check (issue 11) evaluates only these: a hold at its start (it is constant);
    a line at its start, end and the points of :func:`_profile_times` (its extrema there are
    exact: see the module docstring); an arc at its own samples and those points, and on the
    ``OVERSAMPLE`` grid when its bounds pass a limit; a wave at its samples and that grid.
    So a program of moves and dwells costs a few points per statement, whatever it lasts.
    A segment's end is evaluated as its own (``seg`` names it), not as the next one's start.
    """
    ts: list[np.ndarray] = []
    ss: list[np.ndarray] = []
    T = traj.cycle_s
    for i, (seg, t0, n) in enumerate(zip(traj.segments, traj.starts_s, traj.cycles)):
        if isinstance(seg, Hold):
            t = np.array([t0])
        elif isinstance(seg, Line):
            t = np.concatenate([[t0, t0 + seg.duration_s], *(t0 + x for x in _profile_times(seg.line.profile))])
        else:
            k = np.arange(int(n) + 1)
            parts = [t0 + k * T]
            if isinstance(seg, Arc):
                parts += [t0 + x for x in _profile_times(seg.profile)]
            if isinstance(seg, Wave) or seg_limits is None or not arc_within_bounds(seg, seg_limits(i)):
                f = np.arange(int(n) * OVERSAMPLE)
                parts.append(t0 + f[f % OVERSAMPLE != 0] * (T / OVERSAMPLE))
            t = np.concatenate(parts)
        t = np.unique(np.clip(t, t0, t0 + n * T))
        ts.append(t)
        ss.append(np.full(t.shape[0], i, dtype=np.int64))
    if not ts:
        return np.zeros(1), np.zeros(1, dtype=np.int64)  # the start pose, at rest
    return np.concatenate(ts), np.concatenate(ss)
