"""What ``run`` will do, predicted before it runs: the linear closed loop at 5 kHz.

The model (physics/linear.py) is the loop ``maglevctl model`` analyses, per axis: the discrete lead-lag
controller (physics.controllers), a computation delay of D samples, and the exact ZOH of
the rigid-body plant M q'' + K q = f with the measured springs (physics.model.Model.zoh,
the simulator's plant linearised at hover). No noise, no quantisation, no commutation error,
no gap law, no saturation: what is left is exactly linear. With ``feedforward`` it adds the
simulator's aligned M a (physics.feedforward).

It is driven by the planned setpoints and runs the sites as the machine does: before each
``expose=`` exposure it holds the site's pose until the predicted error has stayed inside
the window for the hold (run/sites.py applies the same rule), at most the timeout, and a
``dwell=`` site opens its shutter where the predicted error settles. So ``check`` knows
each site's settle time, and how long the program lasts, before anything runs; both are
predictions (noise and the loop's nonlinear terms move them in ``run``).

``predict`` returns a :class:`Prediction`: per-site results (run.sites.SiteResult, the
same shape as a run's) and the predicted length in samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from maglevctl.check.predicted_current import CurrentTracker
from maglevctl.sim.excursions import ExcursionTracker
from maglevctl.physics.feedforward import aligned_feedforward
from maglevctl.physics.linear import _NO_ACC, LinearLoop, LinearState
from maglevctl.plan.exposure import Schedule, chunk_bounds

CHUNK = 50_000


@dataclass(frozen=True)
class Prediction:
    """sites: run.sites.SiteResult per site, as the linear loop runs them (MSD is only the
    deterministic ripple: there is no noise); samples: the predicted run length (plan plus
    the predicted waits); waited: the periods spent waiting for in-position."""

    sites: tuple
    samples: int
    waited: int
    feedforward: bool
    excursions: tuple = ()  # sim.excursions.Excursion: where the predicted pose leaves the soft range
    extremes: dict = field(default_factory=dict)  # name -> (min, max) of the predicted pose and readings
    current_peak: tuple = (0.0, -1, -1)  # predicted peak phase current amplitude (A), its sample, statement
    current_over: dict = field(default_factory=dict)  # statement -> (A, phase, sample) past the amplifier limit
    simulated: int = 0  # periods the loop ran; the others were folded at rest (predict's docstring)


def _plan_piece(sp, a: int, b: int, s1: int, N: int, D: int, feedforward: bool, bufs=None):
    """(ref (n, 6), feedforward acc (n, 6) or _NO_ACC, stmt, line, site) of plan samples
    [a, b) in the stretch that ends at s1: the feedforward looks D + 1 samples ahead inside it
    (a wait follows: at rest there), as run's does. ``bufs``: _Buffers to fill (a lazy stream)."""
    end = min(b + D + 1, s1) if feedforward else b
    if hasattr(sp, "poses"):  # a program's lazy stream: only what the loop needs
        pos, acc_all, stmt, line, site = sp.poses(a, end, with_acc=feedforward,
                                                  out=None if bufs is None else bufs.tagged)
        n = b - a
        stmt, line, site = stmt[:n], line[:n], site[:n]
    else:
        c = sp.chunk(a, end)
        pos, acc_all = c.pos, c.acc
        n = b - a
        stmt, line, site = c.stmt[:n], c.line[:n], c.site[:n]
    acc = _NO_ACC
    if feedforward:
        look = acc_all
        if s1 < N and len(look) < n + D + 1:
            look = np.vstack([look, np.zeros((n + D + 1 - len(look), 6))])
        acc = aligned_feedforward(look, D, end=N - a, rows=n, out=None if bufs is None else bufs.ff)
    return np.ascontiguousarray(pos[:n], dtype=float), acc, stmt, line, site


class _Buffers:
    """The arrays one prediction refills chunk after chunk (CHUNK + D + 1 rows: a plan piece
    and the feedforward's look-ahead): pos, acc and the tags (LazySetpoints.poses), the
    aligned feedforward and the error."""

    def __init__(self, sp, D: int):
        self.tagged = sp.pose_buffers(CHUNK + D + 1)
        self.ff = np.empty((CHUNK, 6))
        self.err = np.empty((CHUNK, 6))


REST_HOLD = 1000
"""Periods (0.2 s, two time constants of the loop's slowest pole) the error must stay inside
±REST_EPS on every axis before a still stretch's loop counts as at rest."""
REST_EPS = 1e-13
"""m or rad: what a loop at rest may still move. It is far below every figure check prints
(nm with three decimals) and every margin it keeps."""


def still_runs(sp, min_len: int) -> np.ndarray:
    """(R, 2) plan-sample ranges [s, e), each at least ``min_len`` long, over which the
    setpoint is one constant pose of one statement and site, at zero acceleration: a program's
    holds (its dwells, read off the trajectory's segments) or, for a stream in memory, runs of
    equal rows."""
    traj = getattr(sp, "traj", None)
    if traj is not None:
        from maglevctl.plan.trajectory import Hold

        rows = [(int(c), int(c + n)) for seg, c, n in zip(traj.segments, traj.start_cycle, traj.cycles)
                if isinstance(seg, Hold) and n >= min_len]
        return np.array(rows, dtype=np.int64).reshape(-1, 2)
    pos, stmt, site = sp.pos, sp.stmt, sp.site
    if len(pos) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    # a stream's acceleration is its own column (the feedforward reads it): still means zero there too
    still = ~np.any(sp.acc, axis=1)
    same = (np.all(pos[1:] == pos[:-1], axis=1) & (stmt[1:] == stmt[:-1]) & (site[1:] == site[:-1])
            & still[1:] & still[:-1])
    edges = np.diff(np.concatenate([[0], same.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) + 1
    keep = ends - starts >= min_len
    return np.stack([starts[keep], ends[keep]], axis=1).astype(np.int64)


def predict(stage, sp, *, feedforward: bool = False, settle_m: float = 50e-9, plant=None,
            skip_rest: bool = True) -> Prediction:
    """Run the stream ``sp`` (Setpoints or LazySetpoints) on the linear loop of ``stage``'s
    controllers and feedforward and ``plant``'s plant (default the stage's), its sites
    waiting for in-position as in ``maglevctl run``.

    The cost follows the statements, not the duration: inside a still stretch (a dwell) the
    loop runs until it is at rest (its error inside ±REST_EPS, or a tenth of the smallest
    in-position window if that is less, for REST_HOLD periods), and the rest of the stretch is
    folded at once, as the rows it would give are all the same.
    ``skip_rest=False`` runs every sample (the tests compare the two)."""
    from maglevctl.sim.inposition import InPosition

    run = _Run(stage, sp, feedforward, settle_m, plant)
    N = len(sp)
    # the feedforward looks D + 1 samples ahead: a still stretch is skipped only that far from its end
    runs = still_runs(sp, 3 * REST_HOLD) if skip_rest else np.zeros((0, 2), dtype=np.int64)
    runs[:, 1] -= run.D + 2
    # at rest the error must also be far inside every in-position window (settle= may be tiny)
    rest_window = np.full(6, min(REST_EPS, 0.1 * run.sites.smallest_window_m))
    schedule = Schedule(N, run.exposures, CHUNK)
    for item in schedule:
        if item[0] == "wait":
            if not run.wait(item[1]):
                schedule.skip(item[1].end)
            continue
        _, a, b, s1 = item
        for u, v, still in _pieces(a, b, runs):
            if not still:
                run.plan(u, v, s1)
                continue
            rest = InPosition(rest_window, REST_HOLD)
            u += run.plan(u, v, s1, rest)
            if rest.reached and u < v:
                run.rest(u, v)
    return run.result()


class _Run:
    """The linear loop and the folds of one prediction (sites, excursions, currents), fed
    piece by piece by :func:`predict`."""

    def __init__(self, stage, sp, feedforward: bool, settle_m: float, plant):
        from maglevctl.run.sites import SiteTracker

        self.sp, self.feedforward, self.settle_m = sp, feedforward, settle_m
        self.N = len(sp)
        loop = LinearLoop.of(stage, plant)
        self.D = loop.delay
        self.exposures = tuple(e for e in getattr(sp, "exposures", ()) or () if e.sample < self.N)
        self.n_sites = max(max((e.site for e in self.exposures), default=-1) + 1, sp.n_sites)
        self.state = LinearState(loop, sp.chunk(0, 1).pos[0] if self.N else loop.home)
        self.sites = SiteTracker(self.exposures, settle_m, sp.sample_period_s, self.n_sites)
        self.exc = ExcursionTracker(stage, len(sp.statements))
        self.cur = CurrentTracker(stage, len(sp.statements))
        self.out = np.empty((CHUNK, 6))  # plan pieces and wait pieces are at most CHUNK long
        self.out_w = np.empty((CHUNK, 6))
        self.last = np.empty((2, 6))  # the true pose and the wrench of the last period run
        self.bufs = _Buffers(sp, self.D) if hasattr(sp, "poses") else None
        self.waited = 0  # periods spent waiting for in-position
        self.ran = 0  # periods the loop ran

    def _fold(self, n: int, ref, stmt, site, line, g0: int, a: int) -> None:
        """Fold the n periods just run (ref (n, 6) and their tags; a: their first plan sample, -1 in a wait)."""
        true, w = self.out[:n], self.out_w[:n]
        if self.n_sites:  # a program without sites has no errors to track
            err = np.subtract(true, ref, out=self.bufs.err[:n]) if self.bufs is not None else true - ref
            self.sites.add(site, line, ref, err, err, g0, a)
        self.exc.add(true, stmt, g0)
        self.cur.add(w, true, stmt, g0)
        self.last[0], self.last[1] = true[n - 1], w[n - 1]
        self.ran += n

    def plan(self, a: int, b: int, s1: int, rest=None) -> int:
        """Run plan samples [a, b) of the stretch that ends at s1 and fold them; with ``rest``
        (an InPosition test) stop where it fires. Returns the periods run."""
        g0 = int(self.state.step[0])
        ref, acc, stmt, line, site = _plan_piece(self.sp, a, b, s1, self.N, self.D, self.feedforward, self.bufs)
        if rest is None:
            n = self.state.advance(ref, acc, self.out, out_w=self.out_w)
        else:
            n = self.state.advance(ref, acc, self.out, rest.window, rest.state, out_w=self.out_w)
        self._fold(n, ref[:n], stmt[:n], site[:n], line[:n], g0, a)
        return n

    def rest(self, a: int, b: int) -> None:
        """Plan samples [a, b) of a still stretch with the loop at rest: every row equals the
        last one run, so each fold takes that row once (the sites with its count)."""
        g0 = int(self.state.step[0])
        c = self.sp.chunk(a, a + 1)
        true, w = self.last[:1].copy(), self.last[1:].copy()
        self.exc.add(true, c.stmt, g0)
        self.cur.add(w, true, c.stmt, g0)
        if self.n_sites:
            self.sites.add_still(int(c.site[0]), int(c.line[0]), c.pos[0], true[0] - c.pos[0], b - a, g0, a)
        self.state.step[0] += b - a

    def wait(self, e) -> bool:
        """Hold the pose of exposure ``e`` until in position or its timeout; True if it got there."""
        from maglevctl.sim.inposition import InPosition

        g0 = int(self.state.step[0])
        test = InPosition(e.window(self.settle_m), e.n_hold)
        c = self.sp.chunk(e.sample, e.sample + 1)
        got = 0
        while got < e.n_timeout and not test.reached:
            n = min(e.n_timeout - got, CHUNK)
            ref = np.ascontiguousarray(np.repeat(c.pos, n, axis=0))
            acc = np.zeros((n, 6)) if self.feedforward else _NO_ACC
            k = self.state.advance(ref, acc, self.out, test.window, test.state, out_w=self.out_w)
            self._fold(k, ref[:k], np.repeat(c.stmt, k), np.repeat(c.site, k), np.repeat(c.line, k), g0 + got, -1)
            got += k
        self.waited += got
        return test.reached

    def result(self) -> Prediction:
        self.sites.close()
        return Prediction(tuple(self.sites.sites), int(self.state.step[0]), self.waited, self.feedforward,
                          tuple(self.exc.excursions()), self.exc.extremes(), self.cur.peak, dict(self.cur.over),
                          self.ran)


def _pieces(a: int, b: int, runs: np.ndarray):
    """[a, b) cut at the still runs (R, 2): (u, v, still) in order."""
    i = int(np.searchsorted(runs[:, 1], a, side="right"))
    u = a
    while u < b:
        if i < len(runs) and runs[i, 0] < b and runs[i, 1] > u:
            s, e = max(int(runs[i, 0]), u), min(int(runs[i, 1]), b)
            if s > u:
                yield u, s, False
            yield s, e, True
            u = e
            i += 1
        else:
            yield u, b, False
            u = b
