"""The planned program: a piecewise trajectory that can be evaluated at any time.

A :class:`Trajectory` is a sequence of segments laid end to end on a grid of whole control
cycles.  Each segment knows the :class:`maglevctl.ir.Origin` that produced it and evaluates
vectorised: ``segment.write(s, P, V, A, J)`` for times ``s`` (n,) relative to its start fills
(6, n) buffers with position, velocity, acceleration and jerk in SI units (m, rad and
their time derivatives; V, A, J arrive zeroed).
Outside its interval a segment holds its start or end pose at rest, so the trajectory is
defined everywhere and continuous in position, velocity and acceleration: every segment
starts and ends at rest with zero acceleration, at the pose where the previous one ended.

Segment kinds:

* :class:`Hold`   - a constant pose (a dwell);
* :class:`Line`   - pose = start + u(t) * delta, u a ruckig profile (:mod:`maglevctl.plan.ptp`);
* :class:`Arc`    - circle / helix: angle and height linear in u(t);
* :class:`Wave`   - the enveloped sinusoid of :mod:`maglevctl.plan.path`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from maglevctl import ir
from maglevctl.plan.ptp import LineProfile, UnitProfile, evaluate_u


@dataclass(frozen=True, slots=True)
class Hold:
    pose: np.ndarray  # (6,)
    duration_s: float
    origin: ir.Origin
    kind = "hold"

    @property
    def start_pose(self) -> np.ndarray:
        return self.pose

    @property
    def end_pose(self) -> np.ndarray:
        return self.pose

    def write(self, s: np.ndarray, P, V, A, J) -> None:
        P[:] = self.pose[:, None]


@dataclass(frozen=True, slots=True)
class Line:
    line: LineProfile
    origin: ir.Origin
    approach: bool = False  # the automatic move to a pattern's first point
    kind = "line"

    @property
    def duration_s(self) -> float:
        return self.line.duration_s

    @property
    def start_pose(self) -> np.ndarray:
        return self.line.start

    @property
    def end_pose(self) -> np.ndarray:
        return self.line.target

    def write(self, s: np.ndarray, P, V, A, J) -> None:
        u, du, ddu, dddu = evaluate_u(self.line.profile, s)
        d, p0 = self.line.delta, self.line.start
        for i in range(6):
            if d[i] == 0.0:
                P[i] = p0[i]
                continue
            np.multiply(u, d[i], out=P[i])
            P[i] += p0[i]
            np.multiply(du, d[i], out=V[i])
            np.multiply(ddu, d[i], out=A[i])
            np.multiply(dddu, d[i], out=J[i])
        # snap: from the end on, the pose is the requested target exactly
        idx = np.flatnonzero(s >= self.line.duration_s)
        if idx.size:
            if idx[-1] - idx[0] + 1 == idx.size:  # a contiguous tail when sampled in order
                P[:, idx[0]: idx[-1] + 1] = self.line.target[:, None]
            else:
                P[:, idx] = self.line.target[:, None]


@dataclass(frozen=True, slots=True)
class Arc:
    """Circle or helix: angle = start_rad + sweep_rad * u, z = base_z + rise_m * u."""

    base: np.ndarray  # (6,) the pose at the start (x, y on the circle)
    center: tuple[float, float]
    radius_m: float
    start_rad: float
    sweep_rad: float
    rise_m: float
    profile: UnitProfile
    origin: ir.Origin
    kind = "arc"

    @property
    def duration_s(self) -> float:
        return self.profile.duration_s

    @property
    def start_pose(self) -> np.ndarray:
        return self.base

    @property
    def end_pose(self) -> np.ndarray:
        p = self.base.copy()
        a = self.start_rad + self.sweep_rad
        p[0] = self.center[0] + self.radius_m * math.cos(a)
        p[1] = self.center[1] + self.radius_m * math.sin(a)
        p[2] = self.base[2] + self.rise_m
        return p

    def write(self, s: np.ndarray, P, V, A, J) -> None:
        u, du, ddu, dddu = evaluate_u(self.profile, s)
        r, S = self.radius_m, self.sweep_rad
        th = self.start_rad + S * u
        w, w1, w2 = S * du, S * ddu, S * dddu  # angular rate and its derivatives
        c, sn = np.cos(th), np.sin(th)
        P[3:] = self.base[3:, None]
        P[0] = self.center[0] + r * c
        P[1] = self.center[1] + r * sn
        V[0] = -r * sn * w
        V[1] = r * c * w
        w_2, w_3 = w * w, w * w * w
        A[0] = -r * (c * w_2 + sn * w1)
        A[1] = r * (c * w1 - sn * w_2)
        J[0] = r * (sn * (w_3 - w2) - 3.0 * c * w * w1)
        J[1] = r * (c * (w2 - w_3) - 3.0 * sn * w * w1)
        if self.rise_m:
            P[2] = self.base[2] + self.rise_m * u
            V[2] = self.rise_m * du
            A[2] = self.rise_m * ddu
            J[2] = self.rise_m * dddu
        else:
            P[2] = self.base[2]


def _smoothstep7(x: np.ndarray):
    """E(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7 on [0, 1] and its first three derivatives.

    E(0) = 0, E(1) = 1 and E', E'', E''' vanish at both ends (C3 at the joins).
    """
    x = np.clip(x, 0.0, 1.0)
    x2, x3 = x * x, x * x * x
    e = x2 * x2 * (35.0 - 84.0 * x + 70.0 * x2 - 20.0 * x3)
    e1 = x3 * (140.0 - 420.0 * x + 420.0 * x2 - 140.0 * x3)
    e2 = x2 * (420.0 - 1680.0 * x + 2100.0 * x2 - 840.0 * x3)
    e3 = x * (840.0 - 5040.0 * x + 8400.0 * x2 - 4200.0 * x3)
    return e, e1, e2, e3


@dataclass(frozen=True, slots=True)
class Wave:
    """q(t) = base + A [ e(t) sin(w t) + sin(w T) h(t) ] on one axis, for t in [0, T].

    e(t) rises 0 -> 1 over the first ``ramp_s`` and falls back over the last (smoothstep of
    order 7, so position, velocity, acceleration and jerk are continuous and the wave starts
    and ends at rest); h(t) rises 0 -> 1 over the last ``ramp_s`` so that the wave ends at
    base + A sin(w T), where :func:`maglevctl.ir.end_pose` says.  The segment lasts
    ``duration_s`` (T rounded up to whole cycles) and holds the end pose after T.
    """

    base: np.ndarray  # (6,)
    axis: int
    amplitude: float
    omega: float  # rad/s
    wave_s: float  # T
    ramp_s: float
    duration_s: float
    origin: ir.Origin
    kind = "wave"

    @property
    def start_pose(self) -> np.ndarray:
        return self.base

    @property
    def end_pose(self) -> np.ndarray:
        p = self.base.copy()
        p[self.axis] += self.amplitude * math.sin(self.omega * self.wave_s)
        return p

    def write(self, s: np.ndarray, P, V, Acc, J) -> None:
        T, R, w, A = self.wave_s, self.ramp_s, self.omega, self.amplitude
        t = np.clip(s, 0.0, T)
        up = _smoothstep7(t / R)
        down = _smoothstep7((T - t) / R)
        # e = up * down; both are 1 in the middle.  d/dt of down(T - t) flips odd orders.
        u0, u1, u2, u3 = up[0], up[1] / R, up[2] / R**2, up[3] / R**3
        d0, d1, d2, d3 = down[0], -down[1] / R, down[2] / R**2, -down[3] / R**3
        e0 = u0 * d0
        e1 = u1 * d0 + u0 * d1
        e2 = u2 * d0 + 2 * u1 * d1 + u0 * d2
        e3 = u3 * d0 + 3 * u2 * d1 + 3 * u1 * d2 + u0 * d3
        sn, cs = np.sin(w * t), np.cos(w * t)
        s0, s1, s2, s3 = sn, w * cs, -w * w * sn, -(w**3) * cs
        h = _smoothstep7((t - (T - R)) / R)
        q = math.sin(w * T)
        h0, h1, h2, h3 = q * h[0], q * h[1] / R, q * h[2] / R**2, q * h[3] / R**3
        x0 = e0 * s0 + h0
        x1 = e1 * s0 + e0 * s1 + h1
        x2 = e2 * s0 + 2 * e1 * s1 + e0 * s2 + h2
        x3 = e3 * s0 + 3 * e2 * s1 + 3 * e1 * s2 + e0 * s3 + h3
        rest = (s >= T) | (s < 0.0)
        if np.any(rest):
            x1, x2, x3 = (np.where(rest, 0.0, x) for x in (x1, x2, x3))
            x0 = np.where(s >= T, q, np.where(s < 0.0, 0.0, x0))
        P[:] = self.base[:, None]
        P[self.axis] += A * x0
        V[self.axis] = A * x1
        Acc[self.axis] = A * x2
        J[self.axis] = A * x3


Segment = Hold | Line | Arc | Wave

VECTOR_RUNS = 64
"""A block of points that spans this many segments or more evaluates its line moves through
:class:`LineTable` in one pass instead of one call per segment (a program at the op cap has
200,000 of them)."""


class LineTable:
    """The line moves of a trajectory as arrays, to evaluate points of many of them at once.

    Per segment (S,): ``row`` its profile's row (-1 for a segment that is not a Line), and
    start, delta, target (S, 6); per distinct profile (U,): breaks (U, 7) padded with +inf,
    coef (U, 7, 4), phase count and duration. The arithmetic is :func:`evaluate_u` and
    :meth:`Line.write`'s, operation for operation, so the values are the same to the bit.
    """

    def __init__(self, segments):
        S = len(segments)
        self.row = np.full(S, -1, dtype=np.int64)
        self.start, self.delta, self.target = np.zeros((S, 6)), np.zeros((S, 6)), np.zeros((S, 6))
        rows: dict[int, int] = {}
        profs = []
        for i, seg in enumerate(segments):
            if not isinstance(seg, Line) or seg.line.profile.coef.shape[0] == 0:
                continue
            prof = seg.line.profile
            r = rows.get(id(prof))
            if r is None:
                r = rows[id(prof)] = len(profs)
                profs.append(prof)
            self.row[i] = r
            self.start[i], self.delta[i], self.target[i] = seg.line.start, seg.line.delta, seg.line.target
        U = len(profs)
        self.breaks = np.full((U, 7), np.inf)
        self.coef = np.zeros((U, 7, 4))
        self.nk = np.zeros(U, dtype=np.int64)
        self.dur = np.zeros(U)
        for r, prof in enumerate(profs):
            K = prof.coef.shape[0]
            self.breaks[r, :K], self.coef[r, :K], self.nk[r], self.dur[r] = prof.breaks, prof.coef, K, prof.duration_s

    def write(self, seg: np.ndarray, s: np.ndarray, cols: np.ndarray, P, V, A, J) -> None:
        """Fill columns ``cols`` of the (6, n) buffers for times ``s`` (m,) relative to the
        start of each point's segment ``seg`` (m,); V, A, J arrive zeroed."""
        r = self.row[seg]
        dur = self.dur[r]
        tc = np.minimum(np.maximum(s, 0.0), dur)
        B = self.breaks[r]
        k = np.clip((B <= tc[:, None]).sum(axis=1) - 1, 0, self.nk[r] - 1)
        c = self.coef[r, k]
        sb = tc - B[np.arange(r.shape[0]), k]
        c0, c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        u = c0 + sb * (c1 + sb * (c2 + sb * c3))
        du = c1 + sb * (2.0 * c2 + sb * (3.0 * c3))
        ddu = 2.0 * c2 + sb * (6.0 * c3)
        dddu = 6.0 * c3
        end, out = s >= dur, (s >= dur) | (s < 0.0)
        u = np.where(end, 1.0, np.where(s < 0.0, 0.0, u))
        du, ddu, dddu = (np.where(out, 0.0, x) for x in (du, ddu, dddu))
        for i in range(6):
            d, p0 = self.delta[seg, i], self.start[seg, i]
            still = d == 0.0
            P[i, cols] = np.where(end, self.target[seg, i], np.where(still, p0, u * d + p0))
            V[i, cols] = np.where(still, 0.0, du * d)
            A[i, cols] = np.where(still, 0.0, ddu * d)
            J[i, cols] = np.where(still, 0.0, dddu * d)


@dataclass(frozen=True, slots=True)
class Trajectory:
    """Segments end to end from t = 0; ``starts_s[i]`` is where segment i begins (s).

    Every start and duration is a whole number of ``cycle_s``; ``start_cycle[i]`` is the
    integer cycle at which segment i begins.  ``statements`` is MotionProgram.statements;
    ``limits[i]`` the MotionLimits of the op that produced segment i. ``exposures``: the
    sites' exposures in plan order (plan/exposure.py); the waits for in-position they imply
    take no time here.
    """

    segments: tuple[Segment, ...]
    start_cycle: np.ndarray  # (S,) int64
    cycles: np.ndarray  # (S,) int64
    cycle_s: float
    start_pose: np.ndarray  # (6,)
    statements: tuple[ir.Statement, ...] = ()
    limits: tuple[ir.MotionLimits | None, ...] = ()  # per segment: the op's limits in force
    exposures: tuple = ()  # plan.exposure.Exposure, in plan order
    _cache: dict = field(default_factory=dict, repr=False, compare=False)  # the LineTable, built on first need

    @property
    def starts_s(self) -> np.ndarray:
        return self.start_cycle * self.cycle_s

    @property
    def total_cycles(self) -> int:
        return int(self.start_cycle[-1] + self.cycles[-1]) if len(self.segments) else 0

    @property
    def duration_s(self) -> float:
        return self.total_cycles * self.cycle_s

    @property
    def end_pose(self) -> np.ndarray:
        return self.segments[-1].end_pose if self.segments else self.start_pose

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """(n,) index of the segment that owns each time (a boundary belongs to the later one)."""
        if not self.segments:
            return np.zeros(np.shape(t), dtype=np.int64)
        idx = np.searchsorted(self.starts_s, t, side="right") - 1
        return np.clip(idx, 0, len(self.segments) - 1)

    def evaluate(self, t, idx=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(pos, vel, acc, jerk), each (n, 6) SI, at times t (n,) s; any order, any range.

        ``idx`` (n,): the segment of each time, when the caller has it (the sampler finds it
        by integer cycle); by default ``segment_index(t)``. The arrays are transposed views
        of (6, n) buffers (each axis contiguous).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = t.shape[0]
        P = np.empty((6, n))
        V, A, J = np.zeros((6, n)), np.zeros((6, n)), np.zeros((6, n))
        if not self.segments:
            P[:] = self.start_pose[:, None]
            return P.T, V.T, A.T, J.T
        idx = self.segment_index(t) if idx is None else np.asarray(idx)
        order = None
        if n > 1 and np.any(np.diff(idx) < 0):
            order = np.argsort(idx, kind="stable")
            idx = idx[order]
            t = t[order]
        cuts = np.flatnonzero(np.diff(idx)) + 1
        bounds = np.concatenate([[0], cuts, [n]])
        starts = self.starts_s
        runs = zip(bounds[:-1], bounds[1:])
        if len(cuts) >= VECTOR_RUNS:  # many short segments: every line move's points at once
            table = self._cache.get("lines") or self._cache.setdefault("lines", LineTable(self.segments))
            cols = np.flatnonzero(table.row[idx] >= 0)
            if cols.size:
                table.write(idx[cols], t[cols] - starts[idx[cols]], cols, P, V, A, J)
            runs = [(a, b) for a, b in runs if table.row[idx[a]] < 0]
        for a, b in runs:
            i = idx[a]
            self.segments[i].write(t[a:b] - starts[i], P[:, a:b], V[:, a:b], A[:, a:b], J[:, a:b])
        if order is not None:
            inv = np.empty_like(order)
            inv[order] = np.arange(n)
            P, V, A, J = P[:, inv], V[:, inv], A[:, inv], J[:, inv]
        return P.T, V.T, A.T, J.T
