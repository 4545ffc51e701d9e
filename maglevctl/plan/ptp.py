"""Point-to-point line moves: straight, phase-synchronised, rest-to-rest, jerk-limited (ruckig).

A move from pose ``start`` to pose ``target`` (each (6,), m and rad, AXES order) is planned as
one 1-DOF jerk-limited profile of the line parameter u in [0, 1]::

    pose(t) = start + u(t) * (target - start)

so every axis moves in proportion (exact phase synchronisation, an exactly straight line).
The limits on u are the tightest over the axes that move:

    vel_u  = min( vel_i / |d_i|,  planar / ||(d_x, d_y)||,  speed_mps / ||(d_x, d_y)|| )
    acc_u  = min( acc_i / |d_i| ),     jerk_u = min( jerk_i / |d_i| )

which keeps every per-axis velocity, acceleration and jerk and the planar speed
||(v_x, v_y)|| within its limit.  ``speed_mps`` (a requested speed cap) applies to the
planar speed; for a move with no planar component it caps the translational speed
||(v_x, v_y, v_z)||, and it is ignored by a purely angular move.

**Scaling.** ruckig works in absolute tolerances (about 1e-8 in its own units), so it never
sees metres: the profile is planned in normalised units (distance 1, jerk 1; the time unit
is tau = jerk_u**(-1/3) s).  A 50 nm step and a 120 mm scan are then equally well
conditioned.  The limits handed to ruckig are shrunk by ``MARGIN`` (1e-10 relative) and the
integrated profile is rescaled so that it ends at u = 1 exactly; the rescale is ~1e-12, well
inside the margin, so the limits hold and the target is reached to a few ulps.

**Durations** are rounded up to whole control cycles (``cycle_s``, the stage's
``controllers.sample_period_s``, 200 us in the paper's stage): the move is re-planned
with ruckig's ``minimum_duration`` set to the rounded time, so it ends exactly on a cycle.
A zero-length move has duration 0.

Only ruckig's open-source core is used: no waypoints (the Community cloud API) and no
position limits.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from maglevctl import ir

MARGIN = 1e-10
"""Relative margin by which the limits given to ruckig are tightened (see module docstring)."""

TINY = 1e-15
"""Pose components (m or rad) that change by less than this do not enter the limits (their
speed is negligible); a move whose every component is below it is a zero-length move and
the pose snaps to the target (a jump of under a femtometre)."""

NORM_CAP = 1e6
"""Normalised velocity / acceleration limits above this are never reached by a unit move
with unit jerk (it peaks near 1), so they are capped here to keep ruckig's numerics sane."""


RUCKIG_MAX_DURATION = 7.0e3
"""Longest ``minimum_duration`` (normalised units) handed to ruckig: past about 7.6e3 it
refuses one (its ErrorTrajectoryDuration, -101, which the Python binding cannot even name).
A longer move is planned time-optimally and then stretched in time to its whole cycles."""


class PlanError(ValueError):
    """A move cannot be planned (invalid limits or a ruckig failure); the message says why."""


@dataclass(frozen=True, slots=True)
class UnitProfile:
    """A rest-to-rest profile of a parameter u from 0 to 1.

    ``u(t)`` for t in [0, duration_s] is piecewise cubic: phase k starts at ``breaks[k]`` (s)
    and u = c0 + c1*s + c2*s^2 + c3*s^3 with s = t - breaks[k] and (c0..c3) = ``coef[k]``.
    Phases of zero length are dropped.  After the last phase u holds 1 at rest; before, 0.
    ``peak_vel`` etc. are the exact maxima of |du/dt|, |d2u/dt2|, |d3u/dt3| (1/s^n);
    ``acc_extrema_s`` are the phase ends, where d2u/dt2 (linear within a phase) is extreme.
    """

    duration_s: float  # whole cycles
    breaks: np.ndarray  # (K,) s, relative to the profile's start
    coef: np.ndarray  # (K, 4)
    peak_vel: float
    peak_acc: float
    peak_jerk: float
    acc_extrema_s: np.ndarray  # (K,) s


@dataclass(frozen=True, slots=True)
class LineProfile:
    """A planned line move: pose(t) = start + u(t) * delta, u from :class:`UnitProfile`."""

    start: np.ndarray  # (6,)
    delta: np.ndarray  # (6,) target - start
    profile: UnitProfile
    target: np.ndarray  # (6,) exactly as requested: the pose from the profile's end on

    @property
    def duration_s(self) -> float:
        return self.profile.duration_s


def _line_limits(delta, limits: ir.MotionLimits, speed_mps: float | None) -> tuple[float, float, float]:
    """(vel_u, acc_u, jerk_u) in 1/s, 1/s^2, 1/s^3 for the line parameter u."""
    # plain floats: six of them cost less than the numpy calls (200,000 moves at the op cap)
    ad = [abs(float(x)) for x in delta]
    moving = [i for i in range(6) if ad[i] > TINY]
    rows = (("velocity", limits.vel), ("acceleration", limits.acc), ("jerk", limits.jerk))
    for name, arr in rows:
        if not all(math.isfinite(arr[i]) and arr[i] > 0 for i in moving):
            raise PlanError(f"{name} limits must be positive and finite for moving axes, got {[float(x) for x in arr]}")
    v_u, a_u, j_u = (min(float(arr[i]) / ad[i] for i in moving) for _, arr in rows)
    planar = math.hypot(delta[0], delta[1])
    if planar > 0.0:
        if not limits.planar_speed_mps > 0:
            raise PlanError(f"planar speed limit must be positive, got {limits.planar_speed_mps}")
        v_u = min(v_u, limits.planar_speed_mps / planar)
    if speed_mps is not None:
        if not (speed_mps > 0 and math.isfinite(speed_mps)):
            raise PlanError(f"requested speed must be positive and finite, got {speed_mps}")
        trans = planar if planar > 0.0 else float(np.linalg.norm(np.asarray(delta[:3], dtype=float)))
        if trans > 0.0:
            v_u = min(v_u, speed_mps / trans)
    return v_u, a_u, j_u


def _ruckig_profile(V: float, A: float, min_duration: float | None):
    """Normalised rest-to-rest 0 -> 1 profile with jerk 1: (phase durations (7,), jerks (7,))."""
    from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

    inp = InputParameter(1)
    inp.current_position = [0.0]
    inp.target_position = [1.0]
    inp.max_velocity = [min(V, NORM_CAP) * (1.0 - MARGIN)]
    inp.max_acceleration = [min(A, NORM_CAP) * (1.0 - MARGIN)]
    inp.max_jerk = [1.0 - MARGIN]
    if min_duration is not None:
        inp.minimum_duration = min_duration
    traj = Trajectory(1)
    try:
        res = Ruckig(1).calculate(inp, traj)
        name = res.name if res not in (Result.Working, Result.Finished) else None
    except ValueError as exc:  # a result code the binding's enum lacks (-101, ...)
        name = f"result {str(exc).split()[0]}"
    except RuckigError as exc:  # its input check refused the limits
        name = f"{type(exc).__name__}: {str(exc).strip().splitlines()[0]}"
    if name is not None:
        raise PlanError(f"ruckig could not plan the move ({name}; vel {V:.6g}, acc {A:.6g}, jerk 1 normalised"
                        + (f", duration {min_duration:.6g}" if min_duration is not None else "") + ")")
    prof = traj.profiles[0][0]
    return traj.duration, np.array(prof.t, dtype=float), np.array(prof.j, dtype=float)


def _integrate(t: np.ndarray, j: np.ndarray):
    """Phase start states (p, v, a) (8,) each by exact cubic integration of jerk phases."""
    p = np.zeros(8)
    v = np.zeros(8)
    a = np.zeros(8)
    for k in range(7):
        tk, jk = t[k], j[k]
        p[k + 1] = p[k] + v[k] * tk + a[k] * tk * tk / 2.0 + jk * tk**3 / 6.0
        v[k + 1] = v[k] + a[k] * tk + jk * tk * tk / 2.0
        a[k + 1] = a[k] + jk * tk
    return p, v, a


@functools.cache
def builtin_cycle_s() -> float:
    """The built-in stage's sample period (s), for callers that plan without a stage."""
    from maglevctl.stage.description import builtin_dict

    return float(builtin_dict()["controllers"]["sample_period_s"])


def _round_cycles(duration_s: float, cycle_s: float) -> float:
    n = math.ceil(duration_s / cycle_s - 1e-9)
    return max(n, 1) * cycle_s


def plan_unit(v_u: float, a_u: float, j_u: float, cycle_s: float) -> UnitProfile:
    """Time-optimal rest-to-rest u: 0 -> 1 under |u'| <= v_u, |u''| <= a_u, |u'''| <= j_u.

    Planned by ruckig in normalised time (jerk 1), rounded up to whole cycles and re-planned
    with that minimum duration (see module docstring).
    """
    for name, val in (("velocity", v_u), ("acceleration", a_u), ("jerk", j_u)):
        if not (val > 0 and math.isfinite(val)):
            raise PlanError(f"{name} limit of the path parameter must be positive and finite, got {val}")
    tau = j_u ** (-1.0 / 3.0)  # time unit (s) in which the jerk limit is 1
    V, A = v_u * tau, a_u * tau * tau
    d0, t, j = _ruckig_profile(V, A, None)
    T = _round_cycles(d0 * tau, cycle_s)
    if T / tau <= RUCKIG_MAX_DURATION:
        _, t, j = _ruckig_profile(V, A, T / tau)
    else:  # stretched by 1/k: velocity, acceleration and jerk scale by k, k^2, k^3 <= 1
        k = d0 * tau / T
        t, j = t / k, j * k**3
    p, v, a = _integrate(t, j)
    scale = 1.0 / p[7]  # ~1 +- 1e-12: makes the profile end on u = 1 exactly
    keep = t > 0.0
    ends = np.cumsum(t)
    starts = np.concatenate([[0.0], ends[:-1]])
    coef = np.column_stack([p[:7], v[:7] / tau, a[:7] / (2 * tau**2), j / (6 * tau**3)])[keep] * scale
    peak_v = float(np.max(np.abs(v)))
    for k in range(7):  # |v| peaks inside a phase where a = 0 (a is linear within a phase)
        if t[k] > 0 and j[k] != 0.0:
            s = -a[k] / j[k]
            if 0.0 < s < t[k]:
                peak_v = max(peak_v, abs(v[k] + a[k] * s + j[k] * s * s / 2))
    peak_a = float(np.max(np.abs(a)))
    peak_j = float(np.max(np.abs(j[keep]))) if np.any(keep) else 0.0
    return UnitProfile(
        duration_s=T, breaks=starts[keep] * tau, coef=coef,
        peak_vel=peak_v * scale / tau, peak_acc=peak_a * scale / tau**2, peak_jerk=peak_j * scale / tau**3,
        acc_extrema_s=np.minimum(ends[keep] * tau, T),
    )


def _key(v: float) -> float:
    """``v`` to 12 significant digits: unit limits that differ by less than 1e-11 relative share
    one profile, which MARGIN (1e-10) keeps inside both moves' limits."""
    return float(f"{v:.12g}")


def plan_line(start, target, limits: ir.MotionLimits, speed_mps: float | None = None,
              cycle_s: float | None = None, profiles: dict | None = None) -> LineProfile:
    """Plan the straight, synchronised, rest-to-rest move ``start`` -> ``target`` (see module doc)
    in whole cycles of ``cycle_s`` (the stage's sample period; None: the built-in stage's).

    ``profiles``: a dict the caller keeps over one program, in which moves whose unit limits
    agree to 1e-11 share their (immutable) UnitProfile: a repeated step plans once, and the
    same step (delta, limits object, speed) again skips even the unit limits.
    """
    cycle_s = builtin_cycle_s() if cycle_s is None else cycle_s
    start = np.asarray(start, dtype=float)
    target = np.asarray(target, dtype=float)
    delta = target - start
    d = delta.tolist()  # six plain floats: cheaper to test than numpy calls are to make
    if not all(map(math.isfinite, start.tolist() + target.tolist())):
        raise PlanError(f"move poses must be finite, got {start.tolist()} -> {target.tolist()}")
    if not any(abs(x) > TINY for x in d):
        e = np.zeros((0,))
        return LineProfile(start, delta, UnitProfile(0.0, e, np.zeros((0, 4)), 0.0, 0.0, 0.0, e), target)
    if profiles is not None:  # the same step under the same limits again: its profile, no arithmetic
        seen = profiles.get(("step", id(limits), speed_mps, cycle_s, *d))
        if seen is not None and seen[0] is limits:
            return LineProfile(start, delta, seen[1], target)
    lims = _line_limits(d, limits, speed_mps)
    if profiles is None:
        return LineProfile(start, delta, plan_unit(*lims, cycle_s), target)
    key = (*(_key(v) for v in lims), cycle_s)
    prof = profiles.get(key)
    if prof is None:
        prof = profiles[key] = plan_unit(*lims, cycle_s)
    profiles[("step", id(limits), speed_mps, cycle_s, *d)] = (limits, prof)
    return LineProfile(start, delta, prof, target)


def line_move_duration(start: ir.Pose, target: ir.Pose, limits: ir.MotionLimits,
                       speed_mps: float | None = None, cycle_s: float | None = None) -> float:
    """Duration (s, whole cycles of ``cycle_s``) of the compiler's own line move ``start`` ->
    ``target``: exactly the duration :func:`plan_line` gives it (0 for a zero-length move).
    ``cycle_s``: the stage's sample period (None: the built-in stage's).
    """
    cycle_s = builtin_cycle_s() if cycle_s is None else cycle_s
    start_a = np.asarray(start, dtype=float)
    delta = np.asarray(target, dtype=float) - start_a
    if not np.any(np.abs(delta) > TINY):
        return 0.0
    v_u, a_u, j_u = _line_limits(delta, limits, speed_mps)
    tau = j_u ** (-1.0 / 3.0)
    return _round_cycles(_ruckig_profile(v_u * tau, a_u * tau * tau, None)[0] * tau, cycle_s)


def evaluate_u(prof: UnitProfile, t: np.ndarray):
    """(u, du, d2u, d3u), each (n,), at times t (n,) s relative to the profile start.

    Before the start u = 0 and after the end u = 1, both at rest.
    """
    t = np.asarray(t, dtype=float)
    n = t.shape[0]
    K = prof.coef.shape[0]
    if K == 0:
        z = np.zeros(n)
        return z, z, z.copy(), z.copy()
    tc = np.clip(t, 0.0, prof.duration_s)
    k = np.clip(np.searchsorted(prof.breaks, tc, side="right") - 1, 0, K - 1)
    c = prof.coef[k]
    s = tc - prof.breaks[k]
    c0, c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
    u = c0 + s * (c1 + s * (c2 + s * c3))
    du = c1 + s * (2.0 * c2 + s * (3.0 * c3))
    ddu = 2.0 * c2 + s * (6.0 * c3)
    dddu = 6.0 * c3
    out = (t >= prof.duration_s) | (t < 0.0)
    if np.any(out):
        u = np.where(t >= prof.duration_s, 1.0, np.where(t < 0.0, 0.0, u))
        du = np.where(out, 0.0, du)
        ddu = np.where(out, 0.0, ddu)
        dddu = np.where(out, 0.0, dddu)
    return u, du, ddu, dddu
