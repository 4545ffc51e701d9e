"""Iterative learning control for repeated motion: a feedforward wrench learned trial by
trial from the measured error (``maglevctl run --learn N``).

A program runs N + 1 times. After trial j, per axis and per stretch of plan samples between
two waits for in-position (a stretch is continuous in time; what happens during a wait is
not learned, since its length changes from trial to trial):

    u[j+1] = Q ( u[j] + alpha L e[j] )

* u: the learned wrench (N, N m) added to the controller's output at each plan sample, on
  top of the model feedforward;
* e: the measured error, setpoint minus the sensors' pose, at each plan sample;
* L = SP_nom^-1: the inverse of the nominal process sensitivity SP = z^-D P / (1 + z^-D C P),
  the response of the position to a force added to the controller's output, from the
  nominal stage's controllers, delay and plant (check/predict.py: LinearLoop);
* Q: the robustness filter, zero phase: a Butterworth low-pass magnitude |1 / (1 + (f/fc)^2n)|
  with no DC (the loop's integrator removes a constant error itself, and L is infinite
  there), so that neither the measurement noise nor the model's error at high frequency is
  learned;
* alpha: the learning gain (1: the model's inverse in one step).

Filtered in the frequency domain over each stretch (zero-padded, non-causal: the whole
trial is known). The update converges monotonically, for the true plant SP_true, when

    max over f of | Q(f) (1 - alpha SP_true(f) / SP_nom(f)) | < 1,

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

DEFAULT_ORDER = 4
DEFAULT_GAIN = 1.0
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

    @classmethod
    def of(cls, stage, **kw) -> "Learning":
        from maglevctl.check.predict import LinearLoop

        return cls(LinearLoop.of(stage), stage.sample_period_s, **kw)

    def q(self, f_hz: np.ndarray) -> np.ndarray:
        """Q(f): the zero-phase robustness filter (real, 0 .. 1; 0 at DC)."""
        f = np.abs(np.asarray(f_hz, dtype=float))
        out = 1.0 / (1.0 + (f / self.cutoff_hz) ** (2 * self.order))
        return np.where(f > 0, out, 0.0)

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
            with np.errstate(divide="ignore", invalid="ignore"):
                L = np.where(f > 0, 1.0 / self.loop.process_sensitivity(f, self.period_s), 0.0)
            Q = self.q(f)
            U = np.fft.rfft(u[a:b], n=m, axis=0)
            E = np.fft.rfft(e[a:b], n=m, axis=0)
            out[a:b] = np.fft.irfft(Q[:, None] * (U + self.alpha * L.T * E), n=m, axis=0)[:n]
        return out

    def convergence(self, plant_loop, f_hz: np.ndarray | None = None) -> np.ndarray:
        """(6,) max over f of |Q (1 - alpha SP_true / SP_nom)| for the true plant's loop
        ``plant_loop`` (LinearLoop.of(nominal, plant)): < 1 converges."""
        if f_hz is None:
            f_hz = np.linspace(0.01, 0.5 / self.period_s, 20_000)
        nom = self.loop.process_sensitivity(f_hz, self.period_s)
        true = plant_loop.process_sensitivity(f_hz, self.period_s)
        return np.max(np.abs(self.q(f_hz) * (1.0 - self.alpha * true / nom)), axis=1)
