"""Trajectory -> :class:`Setpoints`: the 5 kHz setpoint stream, sampled at t = k * T exactly.

Sampling is vectorised per segment (no per-sample ruckig ``at_time`` calls): each segment
evaluates its piecewise polynomials for all of its samples at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl import ir
from maglevctl.plan.compile import MAX_SAMPLES, too_large
from maglevctl.plan.trajectory import Trajectory

_NO_ROWS = np.zeros((0, 6))  # line_poses writes no accelerations into it


@dataclass(frozen=True, slots=True)
class Setpoints:
    """The sampled stream. N samples, k = 0 .. N-1 at t = k * sample_period_s.

    t (N,) s; pos, vel, acc, jerk (N, 6) SI in AXES order; per sample the producing
    statement ``stmt`` (index into ``statements``, -1 for none), its source ``line`` (-1 for
    none), the repeat ``iteration`` and the ``site`` index (-1 outside repeats / sites).
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    jerk: np.ndarray
    stmt: np.ndarray
    line: np.ndarray
    iteration: np.ndarray
    site: np.ndarray
    statements: tuple[ir.Statement, ...]
    sample_period_s: float
    approach: np.ndarray | None = None  # (N,) bool: the sample belongs to a pattern's automatic approach
    exposures: tuple = ()  # plan.exposure.Exposure of the whole stream (sample indices from its start)

    def __len__(self) -> int:
        return self.t.shape[0]

    @property
    def n_sites(self) -> int:
        """Site indices run 0 .. n_sites - 1."""
        return int(self.site.max(initial=-1)) + 1

    def chunk(self, start: int, stop: int) -> "Setpoints":
        """Samples start .. stop-1 as a Setpoints view (no copy)."""
        sl = slice(start, stop)
        return Setpoints(self.t[sl], self.pos[sl], self.vel[sl], self.acc[sl], self.jerk[sl], self.stmt[sl],
                         self.line[sl], self.iteration[sl], self.site[sl], self.statements, self.sample_period_s,
                         None if self.approach is None else self.approach[sl], self.exposures)


def _check_clock(traj: Trajectory, stage) -> float:
    T = traj.cycle_s if stage is None else stage.sample_period_s
    if abs(T - traj.cycle_s) > 1e-15:
        raise ValueError(f"trajectory planned at {traj.cycle_s} s cycles, stage samples at {T} s")
    return T


def sample(traj: Trajectory, stage=None, max_samples: int = MAX_SAMPLES) -> Setpoints:
    """Sample ``traj`` at its cycle (the stage's 5 kHz); E-too-large past ``max_samples``."""
    T = _check_clock(traj, stage)
    n = traj.total_cycles + 1
    if n > max_samples:
        prog = ir.MotionProgram((), tuple(traj.start_pose), traj.statements)
        raise too_large(prog, traj.segments[-1].origin if traj.segments else None, n - 1, T, max_samples)
    return sample_range(traj, T, 0, n)


def segment_tables(traj: Trajectory) -> tuple[np.ndarray, ...]:
    """Per segment (S,): statement, iteration, site (int32), approach (bool); and the source
    line per statement, plus -1 for none (len(statements) + 1,). Built once per stream."""
    segs = traj.segments
    return (np.array([s.origin.stmt for s in segs], dtype=np.int32),
            np.array([s.origin.iteration for s in segs], dtype=np.int32),
            np.array([s.origin.site for s in segs], dtype=np.int32),
            np.array([getattr(s, "approach", False) for s in segs], dtype=bool),
            np.array([s.span.line for s in traj.statements] + [-1], dtype=np.int32))


def sample_range(traj: Trajectory, T: float, start: int, stop: int, tables=None) -> Setpoints:
    """Samples k = start .. stop-1 of ``traj`` (t = k T) as a Setpoints block. ``tables``:
    ``segment_tables(traj)``, when the caller samples many blocks of one stream."""
    k = np.arange(start, stop, dtype=np.int64)
    n = len(k)
    t = k * T
    S = len(traj.segments)
    if S:
        # the owning segment by integer cycle, once, for both the evaluation and the tags
        idx = np.clip(np.searchsorted(traj.start_cycle, k, side="right") - 1, 0, S - 1)
        pos, vel, acc, jerk = traj.evaluate(t, idx=idx)
        st, it, si, app, lines_by_stmt = segment_tables(traj) if tables is None else tables
        stmt = st[idx]
        safe = np.where((stmt >= 0) & (stmt < len(traj.statements)), stmt, len(traj.statements))
        line = lines_by_stmt[safe]
        iteration, site = it[idx], si[idx]
        approach = app[idx]
    else:
        pos, vel, acc, jerk = traj.evaluate(t)
        stmt = np.full(n, -1, dtype=np.int32)
        line, iteration, site = stmt.copy(), stmt.copy(), stmt.copy()
        approach = np.zeros(n, dtype=bool)
    return Setpoints(t, pos, vel, acc, jerk, stmt, line, iteration, site, traj.statements, T, approach,
                     traj.exposures)


class LazySetpoints:
    """The setpoint stream of ``traj``, sampled block by block on demand.

    Behaves like :class:`Setpoints` for streaming consumers (``len``, ``chunk``,
    ``statements``, ``sample_period_s``) without holding the whole stream: a one-hour
    program is 18 million samples, about 3.7 GB as full Setpoints.
    """

    def __init__(self, traj: Trajectory, stage=None, max_samples: int = MAX_SAMPLES):
        self.traj = traj
        self.sample_period_s = _check_clock(traj, stage)
        self.n = traj.total_cycles + 1
        if self.n > max_samples:
            prog = ir.MotionProgram((), tuple(traj.start_pose), traj.statements)
            raise too_large(prog, traj.segments[-1].origin if traj.segments else None, self.n - 1,
                            self.sample_period_s, max_samples)
        self.statements = traj.statements
        self._tables = segment_tables(traj)
        self.exposures = traj.exposures

    def __len__(self) -> int:
        return self.n

    @property
    def n_sites(self) -> int:
        """Site indices run 0 .. n_sites - 1 (from the segments: no sampling)."""
        return int(self._tables[2].max(initial=-1)) + 1

    def chunk(self, start: int, stop: int) -> Setpoints:
        return sample_range(self.traj, self.sample_period_s, start, min(stop, self.n), self._tables)

    def pose_buffers(self, rows: int) -> tuple:
        """Empty (pos (rows, 6), acc (rows, 6), stmt, line, site (rows,)) for ``poses(out=)``."""
        st, _, si, _, lines_by_stmt = self._tables
        return (np.empty((rows, 6)), np.empty((rows, 6)), np.empty(rows, dtype=st.dtype),
                np.empty(rows, dtype=lines_by_stmt.dtype), np.empty(rows, dtype=si.dtype))

    def poses(self, start: int, stop: int, with_acc: bool = False, out=None):
        """(pos (n, 6), acc (n, 6) or None, stmt, line, site (n,)) of samples start .. stop-1:
        what the closed-loop prediction needs, without the velocity and jerk, and a dwell's
        samples copied from its pose. The same values as ``chunk`` (the same segment code at
        the same times). ``out``: buffers (pos, acc, stmt, line, site) of at least n rows to
        fill, of the dtypes returned; the result is then views of them (a prediction runs
        thousands of chunks, and fresh pages cost more than the filling here)."""
        from maglevctl.plan.fastpose import line_poses
        from maglevctl.plan.trajectory import Hold, Line

        traj, T = self.traj, self.sample_period_s
        stop = min(stop, self.n)
        if not traj.segments:
            c = self.chunk(start, stop)
            return np.ascontiguousarray(c.pos), (np.ascontiguousarray(c.acc) if with_acc else None), c.stmt, c.line, c.site
        n = max(stop - start, 0)
        st, _, si, _, lines_by_stmt = self._tables
        nst = len(traj.statements)
        pos, acc, stmt, line, site = (b[:n] for b in (self.pose_buffers(n) if out is None else out))
        acc = acc if with_acc else None
        S = len(traj.segments)
        i = max(int(np.searchsorted(traj.start_cycle, start, side="right")) - 1, 0)
        starts = traj.starts_s
        a = 0
        sc = traj.start_cycle
        while a < n:  # the segments that own the samples, run by run (a sample at a start belongs to it)
            while i + 1 < S and sc[i + 1] <= start + a:  # past it, or of no cycles: the next owns the sample
                i += 1
            b = min(int(sc[i + 1]) - start, n) if i + 1 < S else n
            seg = traj.segments[i]
            if isinstance(seg, Hold):
                pos[a:b] = seg.pose
                if with_acc:
                    acc[a:b] = 0.0
            elif isinstance(seg, Line):  # compiled, the same values
                ln, pr = seg.line, seg.line.profile
                line_poses(start + a, T, float(starts[i]), pr.breaks, pr.coef, float(pr.duration_s), ln.start,
                           ln.delta, ln.target, pos[a:b], acc[a:b] if with_acc else _NO_ROWS)
            else:
                kk = np.arange(start + a, start + b, dtype=np.int64)
                P, V, A, J = np.empty((6, b - a)), np.zeros((6, b - a)), np.zeros((6, b - a)), np.zeros((6, b - a))
                seg.write(kk * T - starts[i], P, V, A, J)
                pos[a:b] = P.T
                if with_acc:
                    acc[a:b] = A.T
            s_i = int(st[i])
            stmt[a:b] = s_i
            line[a:b] = lines_by_stmt[s_i if 0 <= s_i < nst else nst]
            site[a:b] = si[i]
            a = b
            i += 1
        return pos, acc, stmt, line, site
