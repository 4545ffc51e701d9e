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
from maglevctl.plan.exposure import Schedule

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


def predict(stage, sp, *, feedforward: bool = False, settle_m: float = 50e-9, plant=None) -> Prediction:
    """Run the stream ``sp`` (Setpoints or LazySetpoints) on the linear loop of ``stage``'s
    controllers and feedforward and ``plant``'s plant (default the stage's), its sites
    waiting for in-position as in ``maglevctl run``."""
    from maglevctl.run.sites import SiteTracker
    from maglevctl.sim.loop import InPosition

    N = len(sp)
    T = sp.sample_period_s
    loop = LinearLoop.of(stage, plant)
    exposures = tuple(e for e in getattr(sp, "exposures", ()) or () if e.sample < N)
    n_sites = max(max((e.site for e in exposures), default=-1) + 1, sp.n_sites)
    state = LinearState(loop, sp.chunk(0, 1).pos[0] if N else loop.home)
    tracker = SiteTracker(exposures, settle_m, T, n_sites)
    schedule = Schedule(N, exposures, CHUNK)
    out = np.empty((CHUNK, 6))  # plan pieces and wait pieces are at most CHUNK long
    out_w = np.empty((CHUNK, 6))
    exc = ExcursionTracker(stage, len(sp.statements))
    cur = CurrentTracker(stage, len(sp.statements))
    waited = 0
    D = loop.delay
    for item in schedule:
        g0 = int(state.step[0])
        if item[0] == "plan":
            _, a, b, s1 = item
            c = sp.chunk(a, b)
            acc = _NO_ACC
            if feedforward:
                look = sp.chunk(a, min(b + D + 1, s1)).acc
                if s1 < N and len(look) < b - a + D + 1:  # a wait follows: at rest there
                    look = np.vstack([look, np.zeros((b - a + D + 1 - len(look), 6))])
                acc = np.ascontiguousarray(aligned_feedforward(look, D, end=N - a)[: b - a])
            ref = np.ascontiguousarray(c.pos, dtype=float)
            n = state.advance(ref, acc, out, out_w=out_w)
            true = out[:n]
            err = true - ref
            tracker.add(c.site, c.line, ref, err, err, g0, a)
            exc.add(true, c.stmt, g0)
            cur.add(out_w[:n], true, c.stmt, g0)
            continue
        e = item[1]
        test = InPosition(e.window(settle_m), e.n_hold)
        c = sp.chunk(e.sample, e.sample + 1)
        got = 0
        while got < e.n_timeout and not test.reached:
            n = min(e.n_timeout - got, CHUNK)
            ref = np.ascontiguousarray(np.repeat(c.pos, n, axis=0))
            k = state.advance(ref, _NO_ACC if not feedforward else np.zeros((n, 6)), out, test.window, test.state,
                              out_w=out_w)
            err = out[:k] - ref[:k]
            rep = (lambda v: np.repeat(v, k))
            tracker.add(rep(c.site), rep(c.line), ref[:k], err, err, g0 + got)
            exc.add(out[:k], rep(c.stmt), g0 + got)
            cur.add(out_w[:k], out[:k], rep(c.stmt), g0 + got)
            got += k
        waited += got
        if not test.reached:
            schedule.skip(e.end)
    tracker.close()
    return Prediction(tuple(tracker.sites), int(state.step[0]), waited, feedforward, tuple(exc.excursions()),
                      exc.extremes(), cur.peak, dict(cur.over))
