"""Check a trajectory against every limit of the stage and of the program's ``limits``.

Quantities, at every 5 kHz sample and at the between-sample points of
:mod:`maglevctl.check.points` (exact extrema for line moves, an 8x finer grid on paths):

* travel      x, y within the stage's [min, max] (120 mm square);
* vertical    z within [min, max] and each vertical sensor reading
              (:func:`maglevctl.stage.geometry.vertical_readings`) within the sensor range;
* angles      theta, psi, phi within the stage's [min, max];
* speed       planar speed ||(v_x, v_y)|| within the planar limit (the tighter of the stage's
              and the op's ``limits``);
* axes        per-axis |velocity|, |acceleration|, |jerk| within the op's limits (which are
              the stage limits tightened by ``limits`` statements);
* currents    the nine phase currents for wrench = mass_matrix @ acc + weight, through the
              allocation and DQ commutation at the planned pose
              (:func:`maglevctl.physics.motor.phase_currents_for_wrench`), within
              ``coils.max_current_A``.

A value is a violation when it passes its limit by more than ``REL_TOL`` (1e-9) of the
limit's magnitude (of the range's width for a bound at zero).  Each violation is one error
diagnostic per (statement, quantity) at the statement's span, naming the worst value and
the limit.  Nothing is clamped.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.check.points import REL_TOL, extra_time_blocks
from maglevctl.check.report import AxisPeaks, CheckReport
from maglevctl.diagnostics import Diagnostic
from maglevctl.plan.trajectory import Trajectory
from maglevctl.stage.description import AXES
from maglevctl.units import ACCEL, ANG_ACCEL, ANG_JERK, ANG_SPEED, ANGLE, JERK, LENGTH, SPEED, apart, fmt, fmt_length

PHASES = tuple(f"{m}_{p}" for m in "ABC" for p in "abc")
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

    def __init__(self, traj: Trajectory):
        self.traj = traj
        self.worst: dict[tuple[int, str], tuple[float, object, bool]] = {}
        self.first_iteration: dict[tuple[int, str], int] = {}  # of its innermost repeat, 0-based
        self._stmt = np.array([s.origin.stmt for s in traj.segments] or [-1], dtype=np.int64)
        self._iter = np.array([s.origin.iteration for s in traj.segments] or [-1], dtype=np.int64)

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
            span = self.traj.statements[st].span if 0 <= st < len(self.traj.statements) else None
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


CURRENT_CHUNK = 8192


def _peak_phase_current(stage, acc: np.ndarray, pos: np.ndarray):
    """(peak |phase current| (n,) A, its phase index (n,)) for the planned acc and pose (n, 6).

    The envelope amp*|i_dq| (the maximum over the electrical angle) bounds every phase
    current of a motor and costs little.  The true phase currents
    (:func:`phase_currents_for_wrench`) are computed for the 8192 largest envelopes, then for
    every point whose envelope passes the amplifier limit or the largest true current found.  Points never evaluated get peak -1 (phase -1):
    they can neither break the limit nor raise the maximum, so both are exact.
    """
    from maglevctl.physics.motor import phase_currents_for_wrench
    from maglevctl.stage.geometry import allocation_inverse, mass_matrix

    M = mass_matrix(stage)
    Tinv = allocation_inverse(stage)
    g = np.zeros(6)
    g[2] = stage.mass.weight_N
    # motor forces u = T^-1 (M acc + weight), computed on (6, n) rows (the sampled arrays are
    # transposed views of such rows, so this is contiguous)
    uT = (Tinv @ M) @ np.asarray(acc).T + (Tinv @ g)[:, None]
    # |i_dq| per motor as in motor_forces_to_dq: [i_Q, i_D] = [f_lat, f_z] / K_f
    amp = math.sqrt(2.0 / 3.0) if stage.coils.transform == "power_invariant" else 1.0
    env = np.maximum(np.maximum(np.hypot(uT[0], uT[3]), np.hypot(uT[1], uT[4])), np.hypot(uT[2], uT[5]))
    env *= amp / stage.force_law.force_constant_NpA
    imax = stage.coils.max_current_A
    n = env.shape[0]
    peak = np.full(n, -1.0)
    phase = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return peak, phase

    def evaluate(idx):
        w = (M @ np.asarray(acc)[idx].T).T
        w[:, 2] += stage.mass.weight_N
        cur = np.abs(phase_currents_for_wrench(stage, w, np.asarray(pos)[idx]))
        ph = np.argmax(cur, axis=1)
        peak[idx] = cur[np.arange(idx.shape[0]), ph]
        phase[idx] = ph

    # the largest envelopes first (O(n) partition), then every point whose envelope passes
    # the limit or the largest true current found: the others can change neither
    k = min(CURRENT_CHUNK, n)
    top = np.argpartition(-env, k - 1)[:k]
    evaluate(top)
    best = float(peak[top].max())
    rest = np.flatnonzero((peak < 0) & ((env > best) | (env > imax * (1 + REL_TOL))))
    if rest.size:
        evaluate(rest)
    return peak, phase


class _Limits:
    """Per-segment limits in force: the op's (tightened) limits, the stage's without an op."""

    def __init__(self, traj: Trajectory, stage):
        lims = stage.limits
        S = max(len(traj.segments), 1)
        self.lo = np.array([lims.axis(a).min for a in AXES])
        self.hi = np.array([lims.axis(a).max for a in AXES])
        st = {f: np.array([getattr(lims.axis(a), f) for a in AXES]) for f in ("vel", "acc", "jerk")}
        self.per = {f: np.tile(st[f], (S, 1)) for f in st}
        self.planar = np.full(S, lims.planar_speed_mps)
        # per distinct limits object, then spread over its segments (200,000 at the op cap)
        kinds: dict[int, int] = {}
        used, which = [], []
        for i, m in enumerate(traj.limits[: len(traj.segments)] if traj.limits else ()):
            if m is not None:
                if id(m) not in kinds:
                    kinds[id(m)] = len(used)
                    used.append(m)
                which.append((i, kinds[id(m)]))
        if which:
            seg, k = np.array(which).T
            for f in st:
                self.per[f][seg] = np.array([np.minimum(st[f], getattr(m, f)) for m in used])[k]
            self.planar[seg] = np.array([min(lims.planar_speed_mps, m.planar_speed_mps) for m in used])[k]

    def arc(self, i: int):
        return self.lo, self.hi, self.per["vel"][i], self.per["acc"][i], self.per["jerk"][i], self.planar[i]


def _check_block(col: _Collector, L: _Limits, stage, seg, pos, vel, acc, jerk, ordered: bool) -> dict:
    """Check one block of points; returns its peaks."""
    from maglevctl.stage.geometry import vertical_readings

    finite = np.isfinite(pos).all(1) & np.isfinite(vel).all(1) & np.isfinite(acc).all(1) & np.isfinite(jerk).all(1)
    if not finite.all():  # a NaN compares false with every limit: it must not pass as "ok"
        col.report(seg, ~finite, np.zeros(finite.shape[0]), "finite",
                   lambda v: "the planned trajectory is not finite here (NaN or infinite pose or rates)")
    for i, name in enumerate(AXES):
        what = {"x": "x travel", "y": "y travel", "z": "z height"}.get(name, f"{name} angle")
        _range_check(col, seg, pos[:, i], L.lo[i], L.hi[i], what, lambda v, digits=None, i=i: _fmt_value(i, v, 0, digits), ordered)
    readings = vertical_readings(stage, pos)
    vlo, vhi = stage.sensors.vertical_range_m
    for k in range(readings.shape[1]):
        _range_check(col, seg, readings[:, k], vlo, vhi, f"vertical sensor {'ABC'[k]} reading", fmt_length, ordered)

    planar = np.hypot(vel[:, 0], vel[:, 1])
    if planar.max(initial=0.0) > L.planar.min() * (1 + REL_TOL):
        lim_p = L.planar[seg]
        bad = planar > lim_p * (1 + REL_TOL)
        if np.any(bad):
            lt = float(np.min(lim_p[bad]))
            col.report(seg, bad, planar, "planar",
                       lambda v, lt=lt: f"planar speed {v * 1e3:.6g} mm/s exceeds the limit {lt * 1e3:.6g} mm/s")
    for order_, (arr, f, word) in enumerate(((vel, "vel", "speed"), (acc, "acc", "acceleration"),
                                             (jerk, "jerk", "jerk")), start=1):
        for i in range(6):
            a = np.abs(arr[:, i])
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
    cur_peak, cur_phase = _peak_phase_current(stage, acc, pos)
    bad = cur_peak > imax * (1 + REL_TOL)
    if np.any(bad):
        worst = np.flatnonzero(bad)[np.argmax(cur_peak[bad])]
        ph = PHASES[int(cur_phase[worst])]
        col.report(seg, bad, cur_peak, "current",
                   lambda v, ph=ph: f"phase current {v:.6g} A (worst phase {ph}) exceeds the amplifier limit {imax:.6g} A")
    n = pos.shape[0]
    return {
        "min": pos.min(axis=0) if n else None, "max": pos.max(axis=0) if n else None,
        "vel": np.abs(vel).max(axis=0) if n else None, "acc": np.abs(acc).max(axis=0) if n else None,
        "jerk": np.abs(jerk).max(axis=0) if n else None,
        "planar": planar.max(initial=0.0), "current": cur_peak.max(initial=0.0),
    }


CHUNK_SAMPLES = 250_000  # samples checked per block (about 50 MB of arrays)


def check_trajectory(traj: Trajectory, stage, setpoints=None) -> CheckReport:
    """Check ``traj`` on ``stage``; ``setpoints`` (its 5 kHz samples) are computed if not given.

    The samples are checked, then the between-sample points of :mod:`maglevctl.check.points`.
    Returns a :class:`CheckReport`; its diagnostics hold every violation (``ok`` is False then).
    """
    from maglevctl.plan.sample import LazySetpoints

    sp = setpoints if setpoints is not None else LazySetpoints(traj, stage)
    L = _Limits(traj, stage)
    col = _Collector(traj)
    S = len(traj.segments)
    blocks = []
    for a in range(0, len(sp), CHUNK_SAMPLES):  # blocks in order, so memory stays bounded
        c = sp.chunk(a, a + CHUNK_SAMPLES)
        seg = traj.segment_index(c.t) if S else np.zeros(len(c), dtype=np.int64)
        blocks.append(_check_block(col, L, stage, seg, c.pos, c.vel, c.acc, c.jerk, ordered=True))
    for te in extra_time_blocks(traj, L.arc, CHUNK_SAMPLES):
        if te.shape[0]:
            seg_e = traj.segment_index(te)
            pe, ve, ae, je = traj.evaluate(te)
            blocks.append(_check_block(col, L, stage, seg_e, pe, ve, ae, je, ordered=False))

    def comb(key, fn):
        return fn(np.vstack([b[key] for b in blocks if b[key] is not None]), axis=0)

    mn, mx = comb("min", np.min), comb("max", np.max)
    vl, ac, jk = comb("vel", np.max), comb("acc", np.max), comb("jerk", np.max)
    peaks = {name: AxisPeaks(min=float(mn[i]), max=float(mx[i]), vel=float(vl[i]), acc=float(ac[i]), jerk=float(jk[i]))
             for i, name in enumerate(AXES)}
    return CheckReport(
        duration_s=traj.duration_s, samples=len(sp), diagnostics=tuple(col.diagnostics()), peaks=peaks,
        planar_speed_mps=float(max(b["planar"] for b in blocks)),
        phase_current_A=float(max(b["current"] for b in blocks)), stage=stage,
        tightened=_tightened(L, stage),
    )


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
