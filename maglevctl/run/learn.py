"""Iterative learning control for repeated motion: a feedforward wrench learned trial by
trial from the measured error (``maglevctl run --learn N``).

A program runs N + 1 times. After trial j, per axis and per stretch of time:

    u[j+1] = Q ( u[j] + alpha L e[j] )

* u: the learned wrench (N, N m) added to the controller's output, on top of the model
  feedforward (a ``Signal``): at each plan sample, except that a site that waits for
  in-position before its exposure has its own by period since the end of its move, over the
  wait and then the exposure. How long a wait lasts changes from trial to trial (it shortens
  as the stage learns to settle), so the time after a move is learned by its own clock: one
  stretch is a site's move (the plan since the last exposure ended) and the time after it;
* e: the measured error, setpoint minus the sensors' pose, at each plan sample;
* L = SP_nom^-1: the inverse of the nominal process sensitivity SP = z^-D P / (1 + z^-D C P),
  the response of the position to a force added to the controller's output, from the
  nominal stage's controllers, delay and plant (check/predict.py: LinearLoop);
* Q: the robustness filter, zero phase: a Butterworth band-pass magnitude, high-pass at f_lo
  and low-pass at fc, so that neither the measurement noise nor the model's error at high
  frequency is learned, nor what the loop's integrators do at low frequency (L is infinite
  at DC, where the controllers' integrators hold the error at zero themselves: a static
  error such as a heavier platen's weight is theirs);
* alpha: the learning gain (1: the model's inverse in one step; below 1 the noise each
  trial carries into the next is smaller, at the price of more trials).

Filtered in the frequency domain over each stretch (zero-padded, non-causal: the whole
trial is known). L is regularised where the loop hardly responds (|SP| below ``floor`` of its
largest value: L = SP* / (|SP|^2 + (floor max|SP|)^2)), so that what the loop cannot move,
it does not try to. The update converges, for the true plant SP_true, when

    max over f of | Q(f) (1 - alpha L(f) SP_true(f)) | < 1,

which ``convergence`` evaluates per axis (below 1 means convergent; the smaller, the faster).
With Q the error converges to what Q lets through, not to zero: that is the price of not
learning noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_CUTOFF_HZ = 80.0
"""Q's cut-off: above the content of the jerk-limited moves (tens of Hz at the stage's
limits) and below the 150 Hz noise peak of the paper's Fig. 10."""

DEFAULT_LOW_HZ = 0.2
"""Q's high-pass corner: below the slow closed-loop pole near 1.6 Hz, whose tail is what a
site waits for (it must be learned), above the drift of a run of seconds."""

DEFAULT_FLOOR = 0.01
"""Where |SP| falls below this share of its largest value, L is regularised (module docstring)."""

DEFAULT_ORDER = 4
DEFAULT_GAIN = 1.0
"""alpha: the error falls by about 1 - alpha a trial, and the measurement noise a trial learns
adds alpha / (2 - alpha) of its variance to the next trial's error (all of it at 1, where a
model error of a few per cent is learned in one trial)."""
PAD = 4096
"""Zero samples after a stretch before the FFT (0.8 s): the non-causal filters' responses
decay within it, so a stretch does not wrap onto its own start."""


@dataclass(frozen=True)
class Learning:
    """The learning law for one nominal stage: alpha, Q's cut-off (Hz) and order, the
    control period T (s), and the nominal loop (check.predict.LinearLoop)."""

    loop: object
    period_s: float
    alpha: float = DEFAULT_GAIN
    cutoff_hz: float = DEFAULT_CUTOFF_HZ
    order: int = DEFAULT_ORDER
    low_hz: float = DEFAULT_LOW_HZ
    floor: float = DEFAULT_FLOOR

    @classmethod
    def of(cls, stage, **kw) -> "Learning":
        from maglevctl.physics.linear import LinearLoop

        return cls(LinearLoop.of(stage), stage.sample_period_s, **kw)

    def q(self, f_hz: np.ndarray) -> np.ndarray:
        """Q(f): the zero-phase robustness filter (real, 0 .. 1; 0 at DC)."""
        f = np.abs(np.asarray(f_hz, dtype=float))
        hi = (f / self.low_hz) ** (2 * self.order)
        return hi / (1.0 + hi) / (1.0 + (f / self.cutoff_hz) ** (2 * self.order))

    def inverse(self, f_hz: np.ndarray) -> np.ndarray:
        """(6, nf) L: the regularised inverse of the nominal process sensitivity (0 at DC,
        where the controllers' integrators make SP zero and Q is zero too)."""
        f = np.asarray(f_hz, dtype=float)
        sp = np.zeros((6, len(f)), complex)
        on = f > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            sp[:, on] = self.loop.process_sensitivity(f[on], self.period_s)
        lam = self.floor * np.max(np.abs(sp), axis=1, keepdims=True)
        return np.where(on, np.conj(sp) / (np.abs(sp) ** 2 + lam ** 2 + 1e-300), 0.0)

    def update(self, u: np.ndarray, e: np.ndarray, stretches) -> np.ndarray:
        """u (n, 6) the wrench of this trial, e (n, 6) its measured error at the same plan
        samples; stretches: [(a, b)] the plan samples to learn on (between waits). Returns
        the next trial's (n, 6); zero outside the stretches."""
        out = np.zeros_like(u)
        for a, b in stretches:
            n = b - a
            if n <= 1:
                continue
            m = int(2 ** np.ceil(np.log2(n + PAD)))
            f = np.fft.rfftfreq(m, self.period_s)
            L = self.inverse(f)
            Q = self.q(f)
            U = np.fft.rfft(u[a:b], n=m, axis=0)
            E = np.fft.rfft(e[a:b], n=m, axis=0)
            out[a:b] = np.fft.irfft(Q[:, None] * (U + self.alpha * L.T * E), n=m, axis=0)[:n]
        return out

    def convergence(self, plant_loop, f_hz: np.ndarray | None = None) -> np.ndarray:
        """(6,) max over f of |Q (1 - alpha L SP_true)| for the true plant's loop ``plant_loop``
        (LinearLoop.of(nominal, plant)): < 1 converges."""
        if f_hz is None:
            f_hz = np.linspace(0.01, 0.5 / self.period_s, 20_000)
        f_hz = np.asarray(f_hz, dtype=float)
        true = plant_loop.process_sensitivity(f_hz, self.period_s)
        return np.max(np.abs(self.q(f_hz) * (1.0 - self.alpha * self.inverse(f_hz) * true)), axis=1)




@dataclass
class Signal:
    """A wrench (or an error) over a run as learning sees it: ``plan`` (N, 6) at each plan
    sample, and ``after`` per wait for in-position (in program order) (W, 6) by period since
    the end of that site's move, W = its exposure's timeout + exposure; the plan samples of
    those exposures are in ``after``, not in ``plan`` (there they stay zero)."""

    plan: np.ndarray
    after: list

    @classmethod
    def zeros(cls, sp) -> "Signal":
        waits = [e for e in sp.exposures if not e.fixed]
        return cls(np.zeros((len(sp), 6)), [np.zeros((e.n_timeout + e.n_expose, 6)) for e in waits])

    def copy(self) -> "Signal":
        return Signal(self.plan.copy(), [a.copy() for a in self.after])


def blocks(sp) -> list[tuple[tuple[int, int], int]]:
    """The stretches learning filters over, each continuous in time: [((a, b), k)] the plan
    samples a .. b - 1 followed, for k >= 0, by Signal.after[k] (a site's move and the time
    after it); k -1 for the plan after the last such site."""
    waits = [e for e in sp.exposures if not e.fixed]
    out, a = [], 0
    for k, e in enumerate(waits):
        out.append(((a, e.sample), k))
        a = e.end
    if a < len(sp):
        out.append(((a, len(sp)), -1))
    return out


def update(learning: Learning, u: Signal, e: Signal, sp) -> Signal:
    """The next trial's Signal from this one's wrench ``u`` and measured error ``e``."""
    out = Signal.zeros(sp)
    for (a, b), k in blocks(sp):
        if k < 0:
            uu, ee = u.plan[a:b], e.plan[a:b]
        else:
            uu, ee = np.vstack([u.plan[a:b], u.after[k]]), np.vstack([e.plan[a:b], e.after[k]])
        nxt = learning.update(uu, ee, [(0, len(uu))])
        out.plan[a:b] = nxt[:b - a]
        if k >= 0:
            out.after[k][:] = nxt[b - a:]
    return out


@dataclass(frozen=True)
class Trial:
    """One run of a learning sequence: its index, the RunResult, and the rms of the measured
    error over what was learned from (m, rad per axis)."""

    index: int
    result: object
    error_rms: tuple


@dataclass(frozen=True)
class Learned:
    """What ``learn`` gives: every trial, the wrench (a Signal) the last one ran with, the law,
    and, with a plant, its convergence factor per axis (< 1 converges)."""

    trials: tuple
    wrench: Signal
    learning: Learning
    convergence: tuple | None


MAX_LEARN_SAMPLES = 2_000_000
"""Longest run ``learn`` takes (400 s of plan and of waits' windows): it holds the learned
wrench and the error of every period of it, (N, 6) each."""


def learn(stage, sp, trials: int, *, plant=None, seed: int | None = None, feedforward="full",
          learning: Learning | None = None, wrench: Signal | None = None, **run) -> Learned:
    """Run ``sp`` trials + 1 times, learning a feedforward wrench from each run's measured
    error (module docstring); ``wrench`` to start from (default zero). Trial j draws its noise
    from seed + j (the noise of a real machine does not repeat). Other keyword arguments go to
    run.runner.execute (ideal, settle_m, commutation, ...)."""
    from maglevctl.physics.linear import LinearLoop
    from maglevctl.run.runner import execute

    u = Signal.zeros(sp) if wrench is None else wrench
    size = len(u.plan) + sum(len(a) for a in u.after)
    if size > MAX_LEARN_SAMPLES:
        raise ValueError(f"learning holds the error of every period: this run has {size:,}, "
                         f"the limit is {MAX_LEARN_SAMPLES:,} ({MAX_LEARN_SAMPLES * stage.sample_period_s:g} s)")
    if feedforward not in ("ma", "full"):
        raise ValueError(f"learning adds to the model feedforward: 'ma' or 'full', got {feedforward!r}")
    learning = Learning.of(stage) if learning is None else learning
    base = (plant or stage).noise.seed if seed is None else int(seed)
    out = []
    for j in range(trials + 1):
        r = execute(stage, sp, plant=plant, seed=base + j, feedforward=feedforward, learned=u, plan_error=True, **run)
        e = r.plan_error
        sq = np.sum(e.plan ** 2, axis=0) + sum(np.sum(a ** 2, axis=0) for a in e.after)
        out.append(Trial(j, r, tuple(float(v) for v in np.sqrt(sq / size))))
        if r.faults or j == trials:
            break
        u = update(learning, u, e, sp)
    conv = None
    if plant is not None:
        conv = tuple(float(v) for v in learning.convergence(LinearLoop.of(stage, plant)))
    return Learned(tuple(out), u, learning, conv)


def fingerprint(sp) -> str:
    """sha256 of the stream's planned poses and clock: a learned wrench belongs to one stream."""
    import hashlib

    h = hashlib.sha256()
    h.update(np.float64(sp.sample_period_s).tobytes())
    for a in range(0, len(sp), 250_000):
        h.update(np.ascontiguousarray(sp.chunk(a, a + 250_000).pos, dtype=np.float64).tobytes())
    return h.hexdigest()


def save(path, signal: Signal, sp) -> None:
    """Write a learned Signal to ``path`` (.npz, atomically): plan (N, 6), after_0 .. (W, 6),
    and the stream's fingerprint, so that it is only ever used with the same stream."""
    from maglevctl.io import atomic_path

    arrays = {"plan": signal.plan, "fingerprint": np.array(fingerprint(sp)), "n_after": np.array(len(signal.after))}
    arrays.update({f"after_{k}": a for k, a in enumerate(signal.after)})
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)


def load(path, sp) -> Signal:
    """The learned Signal in ``path`` for the stream ``sp``; ValueError saying why not (another
    program or stage, a damaged file, wrong shapes, non-finite values). Only the members this
    stream's Signal has are read, each capped at the size that Signal gives it (a hostile file
    of huge or extra members is refused or never inflated: npzio.read_npz)."""
    from maglevctl.npzio import NpzError, read_npz

    want = Signal.zeros(sp)
    header = 4096  # an .npy header and a fingerprint's text are far below this
    caps = {"fingerprint": header, "plan": want.plan.nbytes + header}
    caps.update({f"after_{k}": a.nbytes + header for k, a in enumerate(want.after)})
    try:
        z = read_npz(path, caps)
    except NpzError as exc:
        if "not an .npz archive" in str(exc):
            raise ValueError("not an .npz archive (maglevctl run --learn N --save-learned FILE.npz writes one)") from None
        raise ValueError(f"cannot read it: {exc}") from None
    if "fingerprint" not in z or "plan" not in z:
        raise ValueError("not a learned feedforward (maglevctl run --save-learned writes one)")
    if str(z["fingerprint"]) != fingerprint(sp):
        raise ValueError("it was learned on another program or stage (the planned poses differ)")
    missing = [k for k in caps if k not in z]
    if missing:
        raise ValueError(f"its shapes are not this stream's (no {missing[0]})")
    try:
        plan = np.asarray(z["plan"], dtype=float)
        after = [np.asarray(z[f"after_{k}"], dtype=float) for k in range(len(want.after))]
    except (TypeError, ValueError):
        raise ValueError("it holds values that are not numbers") from None
    got = Signal(plan, after)
    if plan.shape != want.plan.shape or any(a.shape != b.shape for a, b in zip(after, want.after)):
        raise ValueError("its shapes are not this stream's")
    if not (np.all(np.isfinite(plan)) and all(np.all(np.isfinite(a)) for a in after)):
        raise ValueError("it holds NaN or infinite values")
    return got
