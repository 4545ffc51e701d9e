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
* Wave (sine): the steady middle, exactly A sin(w t), at its extrema w t = k pi/2 (exact),
  and the two envelope ramps on the ``OVERSAMPLE`` grid, unless the wave is so slow that the
  samples alone find its peaks to within the tolerance (``SLOW``).
* Hold: constant, nothing between samples.

The points come in blocks of at most about ``block`` (:func:`extra_time_blocks`), so a long
arc or wave costs time in proportion to its length and the memory of one block.

The phase currents are checked at the same points (for a line move they include the
acceleration extrema; the commutation angle between samples is not searched).
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.plan.trajectory import Arc, Hold, Line, Trajectory, Wave

OVERSAMPLE = 8
REL_TOL = 1e-9
"""Relative slack of every limit (check.limits): a value passes its limit by at most this much
of the limit's magnitude (of the range's width for a bound at zero)."""
BLOCK = 250_000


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
    ok = (_inside(xmin, xmax, lo[0], hi[0]) and _inside(ymin, ymax, lo[1], hi[1])
          and _below(v_xy, planar) and _below(v_xy, min(vel[0], vel[1]))
          and _below(a_xy, min(acc[0], acc[1])) and _below(j_xy, min(jerk[0], jerk[1])))
    return bool(ok)


def _inside(vmin: float, vmax: float, lo: float, hi: float) -> bool:
    """Within [lo, hi] as the checker's tolerance reads it (a circle touching the travel's edge
    passes at the samples, so it is not oversampled for a round-off)."""
    tol = REL_TOL * max(abs(lo), abs(hi), hi - lo)
    return vmin >= lo - tol and vmax <= hi + tol


def _below(v: float, limit: float) -> bool:
    return v <= limit * (1 + REL_TOL)


def _fine_grid(t0: float, c0: int, c1: int, T: float, block: int):
    """Blocks of the OVERSAMPLE grid strictly between the samples of cycles c0 .. c1 (absolute s)."""
    step = max(1, block // OVERSAMPLE)
    for a in range(c0, c1, step):
        k = np.arange(a * OVERSAMPLE, min(a + step, c1) * OVERSAMPLE)
        yield t0 + k[k % OVERSAMPLE != 0] * (T / OVERSAMPLE)


SLOW = math.sqrt(8 * REL_TOL)
"""W T (rad per sample) below which a wave needs no fine grid: a sampled peak of a signal of
rate W lies within (W T)^2 / 8 of the true one, below REL_TOL then. The enveloped wave's rate
is taken as W = 4 (w + 2 pi / R) (:func:`wave_rate`): the carrier and an order-7 envelope
over the ramp R, with room to spare."""


def wave_rate(seg: Wave) -> float:
    """W (rad/s) of :data:`SLOW` for a wave segment."""
    return 4.0 * (seg.omega + 2.0 * math.pi / seg.ramp_s)


def _wave_times(seg: Wave, t0: float, n: int, T: float, block: int):
    """The ramps on the fine grid (unless the wave is SLOW) and the steady middle's extrema."""
    R, w = seg.ramp_s, seg.omega
    fast = wave_rate(seg) * T > SLOW
    up, down = min(n, math.ceil(R / T)), max(0, math.floor((seg.wave_s - R) / T))
    if down <= up:  # no steady middle (under two cycles): all of it on the fine grid
        if fast:
            yield from _fine_grid(t0, 0, n, T, block)
        return
    if fast:
        yield from _fine_grid(t0, 0, up, T, block)
        yield from _fine_grid(t0, down, n, T, block)
    # R .. T - R is exactly A sin(w t): its pose and rates peak where w t is a multiple of pi/2
    quarter = 0.5 * math.pi / w
    k0, k1 = math.ceil(R / quarter), math.floor((seg.wave_s - R) / quarter)
    for a in range(k0, k1 + 1, block):
        yield t0 + np.arange(a, min(a + block, k1 + 1)) * quarter


def extra_time_blocks(traj: Trajectory, seg_limits=None, block: int = BLOCK):
    """Blocks (arrays of at most about ``block``) of the absolute times (s) between samples
    where the trajectory's extrema may lie.

    ``seg_limits(i)`` gives the limits tuple of :func:`arc_within_bounds` for segment i;
    without it every arc is evaluated on the fine grid.
    """
    T = traj.cycle_s
    small: list[np.ndarray] = []
    held = 0
    rel: dict[int, np.ndarray] = {}  # per profile: repeated moves share theirs (plan.ptp.plan_line)

    def times(prof, t0):
        x = rel.get(id(prof))
        if x is None:
            x = rel[id(prof)] = np.unique(np.concatenate(_profile_times(prof)))  # a phase's end starts the next
        return [t0 + x]

    for i, (seg, t0, n) in enumerate(zip(traj.segments, traj.starts_s, traj.cycles)):
        if isinstance(seg, Line):
            part = times(seg.line.profile, t0)
        elif isinstance(seg, Arc):
            part = times(seg.profile, t0)
            if seg_limits is None or not arc_within_bounds(seg, seg_limits(i)):
                yield from _fine_grid(t0, 0, int(n), T, block)
        else:
            part = []
            if isinstance(seg, Wave):
                yield from _wave_times(seg, t0, int(n), T, block)
        small += part
        held += sum(x.shape[0] for x in part)
        if held >= block:
            yield np.concatenate(small)
            small, held = [], 0
    if small:
        yield np.concatenate(small)


def extra_times(traj: Trajectory, seg_limits=None) -> np.ndarray:
    """(M,) all of :func:`extra_time_blocks` in one array."""
    parts = list(extra_time_blocks(traj, seg_limits))
    return np.concatenate(parts) if parts else np.zeros(0)


def candidate_blocks(traj: Trajectory, seg_limits=None, block: int = BLOCK):
    """Blocks ``(t (M,) s, seg (M,) int, ordered)`` of the points where each segment's extrema
    lie; ``ordered`` blocks are in time order.

    The analytic check (issue 11) evaluates only these: a hold at its start (it is constant);
    a line at its start, end and the points of :func:`_profile_times` (its extrema there are
    exact: see the module docstring); an arc or a wave at its own samples (and an arc at those
    points), plus the between-sample points of :func:`extra_time_blocks` (unordered blocks):
    an arc's fine grid when its bounds pass a limit, a wave's steady extrema and its ramps.
    So a program of moves and dwells costs a few points per statement, whatever it lasts, and an arc or a wave at most ``block`` points at a time. A segment's
    end is evaluated as its own (``seg`` names it), not as the next one's start.
    """
    T = traj.cycle_s
    small_t: list[np.ndarray] = []
    small_s: list[np.ndarray] = []
    held = 0
    # per profile, the sorted distinct times into the move: repeated moves share their profile
    # (plan.ptp.plan_line), so a program of many equal moves sorts one
    rel: dict[tuple, np.ndarray] = {}
    for i, (seg, t0, n) in enumerate(zip(traj.segments, traj.starts_s, traj.cycles)):
        n = int(n)
        if isinstance(seg, Hold):
            t = np.array([t0])
        elif isinstance(seg, Line):
            prof = seg.line.profile
            key = (id(prof), n, seg.duration_s)
            x = rel.get(key)
            if x is None:
                x = rel[key] = np.unique(np.clip(np.concatenate([[0.0, seg.duration_s], *_profile_times(prof)]),
                                                 0.0, n * T))
            t = t0 + x
        else:
            if small_t:  # keep time order: what came before this segment goes first
                yield np.concatenate(small_t), np.concatenate(small_s), True
                small_t, small_s, held = [], [], 0
            for a in range(0, n + 1, block):
                tb = t0 + np.arange(a, min(a + block, n + 1)) * T
                yield tb, np.full(tb.shape[0], i, dtype=np.int64), True
            if isinstance(seg, Arc):
                lims = None if seg_limits is None else seg_limits(i)
                for x in _profile_times(seg.profile):
                    if x.shape[0]:
                        tb = np.clip(t0 + x, t0, t0 + n * T)
                        yield tb, np.full(tb.shape[0], i, dtype=np.int64), False
                fine = _fine_grid(t0, 0, n, T, block) if lims is None or not arc_within_bounds(seg, lims) else ()
            else:  # a wave
                fine = _wave_times(seg, t0, n, T, block)  # its steady extrema; the ramps unless SLOW
            for tb in fine:
                if tb.shape[0]:
                    yield tb, np.full(tb.shape[0], i, dtype=np.int64), False
            continue
        small_t.append(t)
        small_s.append(np.full(t.shape[0], i, dtype=np.int64))
        held += t.shape[0]
        if held >= block:
            yield np.concatenate(small_t), np.concatenate(small_s), True
            small_t, small_s, held = [], [], 0
    if small_t:
        yield np.concatenate(small_t), np.concatenate(small_s), True
    elif not traj.segments:
        yield np.zeros(1), np.zeros(1, dtype=np.int64), True  # the start pose, at rest
