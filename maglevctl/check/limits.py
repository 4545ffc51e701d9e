"""Check a trajectory against every limit of the stage and of the program's ``limits``.

Quantities, at the points of :func:`maglevctl.check.points.candidate_blocks` (where each
segment's extrema lie: a few per line move and dwell, the samples and a finer grid only on
paths), or, for a stream without its trajectory, at every sample (:func:`check_setpoints`):

* travel      x, y within the soft range (the stage's [min, max], 120 mm square);
* vertical    z within [min, max] and each vertical sensor reading
              (:func:`maglevctl.stage.geometry.vertical_readings`) within the same [min, max]
              of z: each reading is the platen's height at its sensor;
* angles      theta, psi, phi within the stage's [min, max];
* speed       planar speed ||(v_x, v_y)|| within the planar limit (the tighter of the stage's
              and the op's ``limits``);
* axes        per-axis |velocity|, |acceleration|, |jerk| within the op's limits (which are
              the stage limits tightened by ``limits`` statements);
* currents    the phase current amplitude for wrench = mass_matrix @ acc + weight
              (check/current.py), and where it passes ``coils.max_current_A`` the nine
              phase currents at the planned pose.

A value is a violation when it passes its limit by more than ``REL_TOL`` (1e-9) of the
limit's magnitude (of the range's width for a bound at zero).  Each violation is one error
diagnostic per (statement, quantity) at the statement's span, naming the worst value and
the limit.  Nothing is clamped.  Each peak keeps where it lies (time and segment), and the
limit in force there (check/report.py shows both).
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.check import current
from maglevctl.check.points import REL_TOL, candidate_blocks, extra_time_blocks
from maglevctl.check.report import AxisPeaks, CheckReport, PeakAt
from maglevctl.diagnostics import Diagnostic
from maglevctl.plan.trajectory import Trajectory
from maglevctl.stage.description import AXES
from maglevctl.units import ACCEL, ANG_ACCEL, ANG_JERK, ANG_SPEED, ANGLE, JERK, LENGTH, SPEED, apart, fmt, fmt_length

PHASES = current.PHASES
_LINEAR = (0, 1, 2)


def _fmt_value(axis: int, v: float, order: int, digits: int | None = None) -> str:
    """Human text for a value of an axis quantity: order 0 pos, 1 vel, 2 acc, 3 jerk."""
    if order == 0 and axis in _LINEAR:
        return fmt(v, LENGTH, digits)
    dim = ((LENGTH, SPEED, ACCEL, JERK) if axis in _LINEAR else (ANGLE, ANG_SPEED, ANG_ACCEL, ANG_JERK))[order]
    return fmt(v, dim, digits or 6, prefix="m" if order == 0 or (order == 1 and axis in _LINEAR) else "")


def _tol(limit: float, width: float = 0.0) -> float:
    return REL_TOL * max(abs(limit), abs(width))


class _Collector:
    """Collects the worst violation per (statement, quantity) over blocks of points.

    ``key`` names the quantity; ``high`` says whether larger values are worse.  Range
    violations are attributed to the statement where the stage *enters* the bad region
    (a pose out of range stays out over the following holds and moves) when the block is
    in time order; otherwise to the statement that owns the point.
    """

    def __init__(self, statements, seg_stmt: np.ndarray, seg_iter: np.ndarray):
        self.statements = statements
        self.worst: dict[tuple[int, str], tuple[float, object, bool]] = {}
        self.first_iteration: dict[tuple[int, str], int] = {}  # of its innermost repeat, 0-based
        self._stmt = np.asarray(seg_stmt, dtype=np.int64) if len(seg_stmt) else np.array([-1])
        self._iter = np.asarray(seg_iter, dtype=np.int64) if len(seg_iter) else np.array([-1])

    @classmethod
    def of(cls, traj: Trajectory) -> "_Collector":
        return cls(traj.statements, np.array([s.origin.stmt for s in traj.segments], dtype=np.int64),
                   np.array([s.origin.iteration for s in traj.segments], dtype=np.int64))

    def _keep(self, st: int, key: str, v: float, make_msg, high: bool) -> None:
        old = self.worst.get((st, key))
        if old is None or (v > old[0] if high else v < old[0]):
            self.worst[(st, key)] = (v, make_msg, high)

    def report(self, seg: np.ndarray, bad: np.ndarray, value: np.ndarray, key: str, make_msg,
               high: bool = True, entries: bool = False, range_: bool = False) -> None:
        if not np.any(bad):
            return
        where = np.flatnonzero(bad)
        if not entries and range_:
            # points out of time order (between samples): fold a range violation into the one
            # the samples already found, at the statement where the stage entered the region
            known = [k for k in self.worst if k[1] == key]
            if known:
                st = min(known)[0]
                v = value[where]
                self._keep(st, key, float(v.max() if high else v.min()), make_msg, high)
                return
        if entries:
            start = bad & ~np.concatenate([[False], bad[:-1]])
            run_first = np.flatnonzero(start)
            owner = seg[run_first][np.cumsum(start)[where] - 1]
        else:
            owner = seg[where]
        stmts, iters = self._stmt[owner], self._iter[owner]
        vals = value[where]
        for st in np.unique(stmts):
            mine = stmts == st
            v = vals[mine]
            self._keep(int(st), key, float(v.max() if high else v.min()), make_msg, high)
            it = int(iters[mine].min())
            if it >= 0:
                k = (int(st), key)
                self.first_iteration[k] = min(it, self.first_iteration.get(k, it))

    def diagnostics(self) -> list[Diagnostic]:
        out = []
        for (st, key), (v, make_msg, _) in sorted(self.worst.items(), key=lambda kv: kv[0][0]):
            span = self.statements[st].span if 0 <= st < len(self.statements) else None
            it = self.first_iteration.get((st, key))
            notes = () if it is None else (f"first in iteration {it + 1} of its innermost 'repeat'; the value is the worst of all",)
            out.append(Diagnostic("error", "E-limit", make_msg(v), span, notes))
        return out


def _range_check(col: _Collector, seg, vals: np.ndarray, lo: float, hi: float, what: str, fmt, ordered: bool) -> None:
    tol = _tol(max(abs(lo), abs(hi)), hi - lo)
    rng = f"[{fmt(lo) if lo else '0'}, {fmt(hi)}]"  # '[0, 100 µm]' as the statement checks write it, not '[0 m, ...
    if vals.max(initial=lo) > hi + tol:
        col.report(seg, vals > hi + tol, vals, what + " hi",
                   lambda v: f"{what} reaches {apart(fmt, v, hi)}, above the limit {fmt(hi)} of {rng}", True, ordered, True)
    if vals.min(initial=hi) < lo - tol:
        col.report(seg, vals < lo - tol, vals, what + " lo",
                   lambda v: f"{what} reaches {apart(fmt, v, lo)}, below the limit {fmt(lo) if lo else '0'} of {rng}", False, ordered, True)


class _Limits:
    """Per-segment limits in force: the op's (tightened) limits, the stage's without an op."""

    def __init__(self, traj: Trajectory | None, stage, S: int | None = None):
        lims = stage.limits
        S = max(len(traj.segments) if traj is not None else S or 0, 1)
        self.lo = np.array([lims.axis(a).min for a in AXES])
        self.hi = np.array([lims.axis(a).max for a in AXES])
        st = {f: np.array([getattr(lims.axis(a), f) for a in AXES]) for f in ("vel", "acc", "jerk")}
        self.per = {f: np.tile(st[f], (S, 1)) for f in st}
        self.planar = np.full(S, lims.planar_speed_mps)
        for i, m in enumerate(traj.limits[: len(traj.segments)] if traj is not None and traj.limits else ()):
            if m is not None:
                for f in st:
                    self.per[f][i] = np.minimum(st[f], getattr(m, f))
                self.planar[i] = min(lims.planar_speed_mps, m.planar_speed_mps)

    def arc(self, i: int):
        return self.lo, self.hi, self.per["vel"][i], self.per["acc"][i], self.per["jerk"][i], self.planar[i]


def _check_block(col: _Collector, L: _Limits, stage, seg, pos, vel, acc, jerk, ordered: bool) -> dict:
    """Check one block of points; returns its peaks, each (value, row of the block)."""
    from maglevctl.stage.geometry import vertical_readings

    finite = np.isfinite(pos).all(1) & np.isfinite(vel).all(1) & np.isfinite(acc).all(1) & np.isfinite(jerk).all(1)
    if not finite.all():  # a NaN compares false with every limit: it must not pass as "ok"
        col.report(seg, ~finite, np.zeros(finite.shape[0]), "finite",
                   lambda v: "the planned trajectory is not finite here (NaN or infinite pose or rates)")
    for i, name in enumerate(AXES):
        what = {"x": "x travel", "y": "y travel", "z": "z height"}.get(name, f"{name} angle")
        _range_check(col, seg, pos[:, i], L.lo[i], L.hi[i], what, lambda v, digits=None, i=i: _fmt_value(i, v, 0, digits), ordered)
    readings = vertical_readings(stage, pos)
    for k in range(readings.shape[1]):  # each reading is the height at its sensor: z's soft range
        _range_check(col, seg, readings[:, k], L.lo[2], L.hi[2], f"vertical sensor {'ABC'[k]} reading", fmt_length, ordered)

    planar = np.hypot(vel[:, 0], vel[:, 1])
    if planar.max(initial=0.0) > L.planar.min() * (1 + REL_TOL):
        lim_p = L.planar[seg]
        bad = planar > lim_p * (1 + REL_TOL)
        if np.any(bad):
            lt = float(np.min(lim_p[bad]))
            col.report(seg, bad, planar, "planar",
                       lambda v, lt=lt: f"planar speed {v * 1e3:.6g} mm/s exceeds the limit {lt * 1e3:.6g} mm/s")
    mags = {}
    for order_, (arr, f, word) in enumerate(((vel, "vel", "speed"), (acc, "acc", "acceleration"),
                                             (jerk, "jerk", "jerk")), start=1):
        mags[f] = a_all = np.abs(arr)
        for i in range(6):
            a = a_all[:, i]
            if not a.max(initial=0.0) > L.per[f][:, i].min() * (1 + REL_TOL):
                continue  # fast path: nothing reaches any limit in force
            lim_i = L.per[f][seg, i]
            bad = a > lim_i * (1 + REL_TOL)
            if np.any(bad):
                lv = float(np.min(lim_i[bad]))
                lt = _fmt_value(i, lv, order_)
                col.report(seg, bad, a, f"{f}{i}", lambda v, i=i, o=order_, w=word, lt=lt, lv=lv:
                           f"{AXES[i]} {w} {apart(lambda x, digits: _fmt_value(i, x, o, digits), v, lv)} exceeds the limit {lt}")
    imax = stage.coils.max_current_A
    wT = current.planned_wrench_T(stage, acc)
    amp = current.amplitude(stage, wT)
    peak, ph, where = current.over_limit(stage, wT, pos, amp, REL_TOL)
    if where.size:
        v = np.zeros(amp.shape[0])
        v[where] = peak
        worst = PHASES[int(ph[np.argmax(peak)])]
        col.report(seg, v > 0, v, "current",
                   lambda x, w=worst: f"phase current {x:.6g} A (worst phase {w}) exceeds the amplifier limit {imax:.6g} A")
    return _block_peaks(pos, mags, planar, amp)


def _block_peaks(pos, mags: dict, planar, amp) -> dict:
    """{figure: (value(s), row(s))} of one block: min/max (6,) of the pose, vel/acc/jerk (6,)
    of the magnitudes, planar and current scalars; empty for an empty block."""
    if not pos.shape[0]:
        return {}
    out = {"min": (pos.min(axis=0), pos.argmin(axis=0)), "max": (pos.max(axis=0), pos.argmax(axis=0))}
    for f, m in mags.items():
        out[f] = (m.max(axis=0), m.argmax(axis=0))
    out["planar"] = (float(planar.max()), int(planar.argmax()))
    out["current"] = (float(amp.max()), int(amp.argmax()))
    return out


CHUNK_SAMPLES = 250_000  # points checked per block (about 50 MB of arrays)


class _Peaks:
    """The peaks over blocks, each with where it lies: (value, t_s, seg)."""

    def __init__(self):
        self.best: dict = {}

    def add(self, block: dict, t: np.ndarray, seg: np.ndarray) -> None:
        for f, (v, row) in block.items():
            low = f == "min"
            for i, (vi, ri) in enumerate(zip(np.atleast_1d(v), np.atleast_1d(row))):
                old = self.best.get((f, i))
                if old is None or (vi < old[0] if low else vi > old[0]):
                    self.best[(f, i)] = (float(vi), float(t[ri]), int(seg[ri]))

    def report_parts(self, L: _Limits, where) -> tuple[dict, float, float, dict, dict]:
        """(AxisPeaks per axis, planar, current, PeakAt per figure, limit in force per figure)."""
        get = lambda f, i=0: self.best.get((f, i), (0.0, 0.0, -1))  # noqa: E731
        peaks = {a: AxisPeaks(*(get(f, i)[0] for f in ("min", "max", "vel", "acc", "jerk"))) for i, a in enumerate(AXES)}
        at = {a: {f: where(get(f, i)[2], get(f, i)[1]) for f in ("min", "max", "vel", "acc", "jerk")}
              for i, a in enumerate(AXES)}
        at["planar_speed_mps"] = where(get("planar")[2], get("planar")[1])
        at["phase_current_A"] = where(get("current")[2], get("current")[1])
        S = L.planar.shape[0]
        seg_ = lambda f, i=0: min(max(get(f, i)[2], 0), S - 1)  # noqa: E731
        in_force = {a: {f: float(L.per[f][seg_(f, i), i]) for f in ("vel", "acc", "jerk")} for i, a in enumerate(AXES)}
        in_force["planar_speed_mps"] = float(L.planar[seg_("planar")])
        return peaks, get("planar")[0], get("current")[0], at, in_force


def _where_of(statements, seg_stmt, seg_approach=None):
    """seg -> PeakAt(line, t) maker: the source line of the segment's statement (None outside
    any), and whether the segment is a pattern's automatic approach."""
    def where(seg: int, t: float) -> PeakAt:
        if seg < 0 or seg >= len(seg_stmt):
            return PeakAt(None, t)
        st = int(seg_stmt[seg])
        line = statements[st].span.line if 0 <= st < len(statements) and statements[st].span else None
        return PeakAt(line, t, bool(seg_approach[seg]) if seg_approach is not None and seg < len(seg_approach) else False)
    return where


def check_trajectory(traj: Trajectory, stage, setpoints=None, dense: bool = False) -> CheckReport:
    """Check ``traj`` on ``stage`` at the points where its extrema lie (check/points.py).

    ``dense``: the per-sample check instead (the issue-3 path, kept as the benchmark's peer
    and for the property tests): every 5 kHz sample of ``setpoints`` (sampled if not given),
    then the between-sample points of ``extra_time_blocks``. Both find the same violations; the
    analytic one evaluates a few points per line move and dwell. Returns a
    :class:`CheckReport`; its diagnostics hold every violation (``ok`` is False then).
    """
    from maglevctl.plan.sample import LazySetpoints

    L = _Limits(traj, stage)
    col = _Collector.of(traj)
    pk = _Peaks()
    n_samples = traj.total_cycles + 1
    if dense:
        sp = setpoints if setpoints is not None else LazySetpoints(traj, stage)
        S = len(traj.segments)
        for a in range(0, len(sp), CHUNK_SAMPLES):  # blocks in order, so memory stays bounded
            c = sp.chunk(a, a + CHUNK_SAMPLES)
            seg = traj.segment_index(c.t) if S else np.zeros(len(c), dtype=np.int64)
            pk.add(_check_block(col, L, stage, seg, c.pos, c.vel, c.acc, c.jerk, ordered=True), c.t, seg)
        for te in extra_time_blocks(traj, L.arc, CHUNK_SAMPLES):
            if te.shape[0]:
                seg_e = traj.segment_index(te)
                pe, ve, ae, je = traj.evaluate(te)
                pk.add(_check_block(col, L, stage, seg_e, pe, ve, ae, je, ordered=False), te, seg_e)
    else:
        for tb, sb, ordered in candidate_blocks(traj, L.arc, CHUNK_SAMPLES):
            pe, ve, ae, je = traj.evaluate(tb, idx=sb) if traj.segments else traj.evaluate(tb)
            pk.add(_check_block(col, L, stage, sb, pe, ve, ae, je, ordered=ordered), tb, sb)
    approach = np.array([getattr(s, "approach", False) for s in traj.segments], dtype=bool)
    return _report(traj.duration_s, n_samples, col, L, pk, stage, _where_of(traj.statements, col._stmt, approach))


def _report(duration_s, samples, col, L, pk: _Peaks, stage, where) -> CheckReport:
    peaks, planar, cur, at, in_force = pk.report_parts(L, where)
    return CheckReport(
        duration_s=duration_s, samples=samples, diagnostics=tuple(col.diagnostics()), peaks=peaks,
        planar_speed_mps=float(planar), phase_current_A=float(cur), stage=stage,
        tightened=_tightened(L, stage), peak_at=at, in_force=in_force)


def check_setpoints(sp, stage) -> CheckReport:
    """Check a sampled stream (a compiled ``.npz``: no trajectory) against the limits of
    ``stage``: every sample, as the dense check does, with the stage's limits throughout
    (a stream keeps no ``limits`` statements). Violations are named at their statements
    where the stream has its statement table."""
    stmts = sp.statements
    nst = len(stmts)
    seg_stmt = np.arange(nst + 1, dtype=np.int64)  # one "segment" per statement, and one for none
    seg_stmt[nst] = -1
    L = _Limits(None, stage, nst + 1)
    col = _Collector(stmts, seg_stmt, np.full(nst + 1, -1, dtype=np.int64))
    pk = _Peaks()
    for a in range(0, len(sp), CHUNK_SAMPLES):
        c = sp.chunk(a, a + CHUNK_SAMPLES)
        st = np.asarray(c.stmt, dtype=np.int64)
        seg = np.where((st >= 0) & (st < nst), st, nst)
        pk.add(_check_block(col, L, stage, seg, c.pos, c.vel, c.acc, c.jerk, ordered=True), c.t, seg)
    return _report(max(len(sp) - 1, 0) * sp.sample_period_s, len(sp), col, L, pk, stage, _where_of(stmts, seg_stmt))


def _tightened(L: _Limits, stage) -> dict:
    """The tightest limit in force anywhere in the program, where a ``limits`` statement puts
    it below the stage's: {"planar_speed_mps": v, "x": {"vel": v, ...}, ...} (SI)."""
    lims = stage.limits
    out: dict = {}
    if L.planar.min() < lims.planar_speed_mps:
        out["planar_speed_mps"] = float(L.planar.min())
    for i, a in enumerate(AXES):
        tight = {f: float(L.per[f][:, i].min()) for f in ("vel", "acc", "jerk")
                 if L.per[f][:, i].min() < getattr(lims.axis(a), f)}
        if tight:
            out[a] = tight
    return out
