"""What ``run`` will do, predicted before it runs: the linear closed loop at 5 kHz.

The model is the loop ``maglevctl model`` analyses, per axis: the discrete lead-lag
controller (physics.controllers), a computation delay of D samples, and the exact ZOH of
the rigid-body plant M q'' + K q = f with the measured springs (physics.plant.plant_zoh,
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

from dataclasses import dataclass

import numpy as np
from numba import njit

from maglevctl.physics.controllers import biquads
from maglevctl.physics.feedforward import aligned_feedforward
from maglevctl.physics.plant import plant_zoh
from maglevctl.plan.exposure import Schedule
from maglevctl.stage.geometry import mass_matrix

CHUNK = 50_000


@njit(cache=True, nogil=True)
def _loop(ref, acc, use_ff, home, bq, Ad, Bd, Mm, dense, xs, ce, cu, dbuf, step, out_true, ipw, ips):
    """Advance the linear loop over ref (n, 6); acc (n, 6) the aligned feedforward
    acceleration (read when use_ff). State xs (12,) [q - home, q'], ce / cu (6, 2) controller
    history, dbuf (D + 1, 6) delay ring of wrenches, step (1,) sample counter, all advanced in
    place. out_true (n, 6): the true (= measured) pose per sample. ipw, ips: the in-position
    stop of sim.kernel (ips[0] = 0: off). Returns the periods run."""
    n = ref.shape[0]
    nslot = dbuf.shape[0]
    w = np.empty(6)
    f = np.empty(6)
    xn = np.empty(12)
    hold = ips[0]
    count = ips[1]
    done = 0
    g = step[0]
    for k in range(n):
        inside = True
        for i in range(6):
            y = home[i] + xs[i]
            out_true[k, i] = y
            e = ref[k, i] - y
            if not abs(e) <= ipw[i]:
                inside = False
            u = bq[i, 0] * e + bq[i, 1] * ce[i, 0] + bq[i, 2] * ce[i, 1] - bq[i, 3] * cu[i, 0] - bq[i, 4] * cu[i, 1]
            ce[i, 1] = ce[i, 0]
            ce[i, 0] = e
            cu[i, 1] = cu[i, 0]
            cu[i, 0] = u
            w[i] = u
        if use_ff:
            for i in range(6):
                a = 0.0
                for j in range(6):
                    a += Mm[i, j] * acc[k, j]
                w[i] += a
        slot = g % nslot
        for i in range(6):
            dbuf[slot, i] = w[i]
        rs = (g + 1) % nslot  # written D periods ago
        for i in range(6):
            f[i] = dbuf[rs, i]
        if dense:
            for i in range(12):
                v = 0.0
                for j in range(12):
                    v += Ad[i, j] * xs[j]
                for j in range(6):
                    v += Bd[i, j] * f[j]
                xn[i] = v
            for i in range(12):
                xs[i] = xn[i]
        else:
            for i in range(6):
                q, v = xs[i], xs[6 + i]
                xs[i] = Ad[i, i] * q + Ad[i, 6 + i] * v + Bd[i, i] * f[i]
                xs[6 + i] = Ad[6 + i, i] * q + Ad[6 + i, 6 + i] * v + Bd[6 + i, i] * f[i]
        g += 1
        done += 1
        if hold > 0:
            count = count + 1 if inside else 0
            if count >= hold:
                ips[2] = 1
                break
    step[0] = g
    ips[1] = count
    return done


@dataclass(frozen=True)
class LinearLoop:
    """The linear loop's parameters for one stage: bq (6, 5) controller biquads, Ad (12, 12)
    and Bd (12, 6) ZOH plant about home, Mm (6, 6) mass matrix (feedforward), D delay."""

    bq: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Mm: np.ndarray
    home: np.ndarray
    delay: int
    dense: bool

    @classmethod
    def of(cls, stage, plant=None) -> "LinearLoop":
        """The loop of ``stage``: its controllers and feedforward mass, and the plant of
        ``plant`` (a Stage; default ``stage`` itself: no mismatch)."""
        T = stage.sample_period_s
        Ad, Bd, coupled = plant_zoh(stage if plant is None else plant, T, gap_law=False)
        return cls(np.ascontiguousarray(biquads(stage)), Ad, Bd, np.ascontiguousarray(mass_matrix(stage)),
                   np.array(stage.home.pose, dtype=float), stage.controllers.computation_delay_samples, bool(coupled))

    def process_sensitivity(self, f_hz: np.ndarray, T: float) -> np.ndarray:
        """(6, nf) complex: the position response of each axis to a force (N or N m) added
        to the controller's output, z^-D P / (1 + z^-D C P), at frequencies f_hz (Hz); from
        the per-axis plant (the diagonal of Ad, Bd; decoupled loops only)."""
        z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * T)
        out = np.empty((6, len(z)), complex)
        for i in range(6):
            b0, b1, b2, a1, a2 = self.bq[i]
            C = (b0 + b1 / z + b2 / z**2) / (1 + a1 / z + a2 / z**2)
            A = np.array([[self.Ad[i, i], self.Ad[i, 6 + i]], [self.Ad[6 + i, i], self.Ad[6 + i, 6 + i]]])
            B = np.array([self.Bd[i, i], self.Bd[6 + i, i]])
            # P(z) = [1 0] (zI - A)^-1 B
            det = (z - A[0, 0]) * (z - A[1, 1]) - A[0, 1] * A[1, 0]
            P = ((z - A[1, 1]) * B[0] + A[0, 1] * B[1]) / det
            Dz = z ** (-self.delay)
            out[i] = Dz * P / (1 + Dz * C * P)
        return out


class LinearState:
    """The linear loop at rest at ``pose`` with its controllers at zero (as sim.params
    initial_state starts the simulator)."""

    def __init__(self, loop: LinearLoop, pose):
        self.loop = loop
        self.xs = np.zeros(12)
        self.xs[:6] = np.asarray(pose, dtype=float) - loop.home
        self.ce = np.zeros((6, 2))
        self.cu = np.zeros((6, 2))
        self.dbuf = np.zeros((loop.delay + 1, 6))
        self.step = np.zeros(1, dtype=np.int64)

    def advance(self, ref, acc, out, ipw=None, ips=None) -> int:
        """Run ref (n, 6) (acc: (n, 6) feedforward acceleration, or _NO_ACC); the true pose
        of each period goes to out (at least n rows: the loop writes them unchecked)."""
        if out.shape[0] < ref.shape[0] or out.shape[1] != 6 or (acc is not _NO_ACC and acc.shape != ref.shape):
            raise ValueError(f"out must hold {ref.shape[0]} rows and acc match ref, got {out.shape}, {acc.shape}")
        L = self.loop
        if ipw is None:
            ipw, ips = _INF6, np.zeros(3, dtype=np.int64)
        return int(_loop(ref, acc, acc is not _NO_ACC, L.home, L.bq, L.Ad, L.Bd, L.Mm, L.dense, self.xs, self.ce,
                         self.cu, self.dbuf, self.step, out, ipw, ips))


_INF6 = np.full(6, np.inf)
_NO_ACC = np.zeros((1, 6))


@dataclass(frozen=True)
class Prediction:
    """sites: run.sites.SiteResult per site, as the linear loop runs them (MSD is only the
    deterministic ripple: there is no noise); samples: the predicted run length (plan plus
    the predicted waits); waited: the periods spent waiting for in-position."""

    sites: tuple
    samples: int
    waited: int
    feedforward: bool


def predict(stage, sp, *, feedforward: bool = False, settle_m: float = 50e-9) -> Prediction:
    """Run the stream ``sp`` (Setpoints or LazySetpoints) on the linear loop of ``stage``,
    its sites waiting for in-position as in ``maglevctl run``."""
    from maglevctl.run.sites import SiteTracker
    from maglevctl.sim.loop import InPosition

    N = len(sp)
    T = sp.sample_period_s
    loop = LinearLoop.of(stage)
    exposures = tuple(e for e in getattr(sp, "exposures", ()) or () if e.sample < N)
    n_sites = max(max((e.site for e in exposures), default=-1) + 1, sp.n_sites)
    state = LinearState(loop, sp.chunk(0, 1).pos[0] if N else loop.home)
    tracker = SiteTracker(exposures, settle_m, T, n_sites)
    schedule = Schedule(N, exposures, CHUNK)
    out = np.empty((CHUNK, 6))  # plan pieces and wait pieces are at most CHUNK long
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
            n = state.advance(ref, acc, out)
            true = out[:n]
            err = true - ref
            tracker.add(c.site, c.line, ref, err, err, g0, a)
            continue
        e = item[1]
        test = InPosition(e.window(settle_m), e.n_hold)
        c = sp.chunk(e.sample, e.sample + 1)
        got = 0
        while got < e.n_timeout and not test.reached:
            n = min(e.n_timeout - got, CHUNK)
            ref = np.ascontiguousarray(np.repeat(c.pos, n, axis=0))
            k = state.advance(ref, _NO_ACC if not feedforward else np.zeros((n, 6)), out, test.window, test.state)
            err = out[:k] - ref[:k]
            rep = (lambda v: np.repeat(v, k))
            tracker.add(rep(c.site), rep(c.line), ref[:k], err, err, g0 + got)
            got += k
        waited += got
        if not test.reached:
            schedule.skip(e.end)
    tracker.close()
    return Prediction(tuple(tracker.sites), int(state.step[0]), waited, feedforward)
