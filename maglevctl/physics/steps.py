"""Step responses: metrics of a measured response, and the paper's step experiments (§5.2).

Metrics (``step_metrics``), all about the *commanded* step, time from the step instant:

* rise time: 10 % to 90 % of the step, first crossings, linearly interpolated between samples;
* overshoot: (peak - target) / step in %, 0 when the response never passes the target;
* settling time: the instant the response enters the band |y - target| <= 2 % of the step
  for the last time (``band_frac``); None when it is still outside at the end of the record;
* steady-state error: mean of the response over the last ``tail_s`` minus the target (m).

Experiments (``PAPER_STEPS``, paper §5.2, Figs. 8-9): 5 um in x, 20 um in y from the home
pose, and 10 um in z from z = 1.5 um. ``linear_step`` runs the single-axis loop exactly as
loops.discrete_loop describes it (ZOH plant, discrete controller, computation delay) as an
explicit difference equation; ``maglevctl.sim.steps.nonlinear_step`` drives the full 6-DOF
simulator (it lives in ``sim``, so that ``physics`` does not import the simulator).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl.physics.controllers import DiscreteLeadLag
from maglevctl.physics.loops import delay_samples, discrete_controller
from maglevctl.physics.plant import axis_inertia, zoh_axis
from maglevctl.stage.description import AXES, Stage
from maglevctl.stage.geometry import stiffness_vector

BAND_FRAC = 0.02
TAIL_S = 0.05


class StepError(RuntimeError):
    """A step simulation that faulted or produced non-finite positions."""


@dataclass(frozen=True, slots=True)
class StepExperiment:
    """One of the paper's steps: ``initial_m`` None means from the home pose."""

    axis: str
    size_m: float
    initial_m: float | None
    figure: str  # where the paper shows it


# [paper §5.2] "5 um in x and 20 um in y" (Fig. 8); "the initial position of z was set at
# 1.5 um, and a 10 um step command was given" (Fig. 9).
PAPER_STEPS: tuple[StepExperiment, ...] = (
    StepExperiment("x", 5e-6, None, "Fig. 8a"),
    StepExperiment("y", 20e-6, None, "Fig. 8b"),
    StepExperiment("z", 10e-6, 1.5e-6, "Fig. 9"),
)


@dataclass(frozen=True, slots=True)
class StepMetrics:
    """Figures of one step response; times in s from the step, lengths in m."""

    size_m: float
    initial_m: float
    rise_s: float | None
    overshoot_pct: float
    peak_s: float | None
    settling_s: float | None
    band_frac: float
    steady_state_error_m: float
    record_s: float  # length of the record after the step

    @property
    def band(self) -> str:
        return f"+-{self.band_frac * 100:g} % of the step about the commanded position"


def _first_crossing(t: np.ndarray, v: np.ndarray, level: float) -> float | None:
    """First time v reaches ``level`` from below, interpolated; None if it never does."""
    idx = np.nonzero(v >= level)[0]
    if len(idx) == 0:
        return None
    i = idx[0]
    if i == 0:
        return float(t[0])
    f = (level - v[i - 1]) / (v[i] - v[i - 1])
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def step_metrics(t: np.ndarray, y: np.ndarray, t_step: float, initial: float, size: float,
                 band_frac: float = BAND_FRAC, tail_s: float = TAIL_S) -> StepMetrics:
    """Metrics of response ``y`` (N,) at times ``t`` (N,) s to a step ``initial -> initial+size``.

    Only samples with t >= t_step count. ``size`` may be negative (a downward step).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"t and y must be (N,) arrays of equal length, got {t.shape} and {y.shape}")
    if size == 0.0:
        raise ValueError("step size must be non-zero")
    after = t >= t_step - 1e-12
    ts, v = t[after] - t_step, (y[after] - initial) / size  # normalised: 0 -> 1
    if len(ts) < 3:
        raise ValueError("the record has fewer than 3 samples after the step")
    t10, t90 = _first_crossing(ts, v, 0.1), _first_crossing(ts, v, 0.9)
    rise = None if t10 is None or t90 is None else t90 - t10
    ipk = int(np.argmax(v))
    overshoot = max(0.0, float(v[ipk]) - 1.0) * 100.0
    outside = np.nonzero(np.abs(v - 1.0) > band_frac)[0]
    if len(outside) == 0:
        settling = 0.0
    elif outside[-1] == len(v) - 1:
        settling = None
    else:
        i = outside[-1]  # last sample outside; interpolate the entry into the band
        e0, e1 = abs(v[i] - 1.0), abs(v[i + 1] - 1.0)
        f = (e0 - band_frac) / (e0 - e1) if e0 != e1 else 1.0
        settling = float(ts[i] + f * (ts[i + 1] - ts[i]))
    tail = ts >= ts[-1] - tail_s
    sse = float(np.mean(y[after][tail]) - (initial + size))
    return StepMetrics(size, initial, rise, overshoot, float(ts[ipk]) if overshoot > 0 else None,
                       settling, band_frac, sse, float(ts[-1]))


# ---------------------------------------------------------------------------------------
# Experiments


def initial_position(stage: Stage, exp: StepExperiment) -> float:
    return stage.home.pose[AXES.index(exp.axis)] if exp.initial_m is None else exp.initial_m


def step_reference(stage: Stage, exp: StepExperiment, duration_s: float, t_step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,), ref (N, 6)): home pose, the step axis at its initial value, stepping at t_step_s."""
    T = stage.sample_period_s
    n = int(round(duration_s / T)) + 1
    t = np.arange(n) * T
    ref = np.tile(np.asarray(stage.home.pose, dtype=float), (n, 1))
    i = AXES.index(exp.axis)
    x0 = initial_position(stage, exp)
    ref[:, i] = np.where(t >= t_step_s - 1e-12, x0 + exp.size_m, x0)
    return t, ref


def linear_step(stage: Stage, axis: str, size: float, duration_s: float, t_step_s: float = 0.0,
                delay: int | None = None, source: str | None = None,
                controller: DiscreteLeadLag | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,), y (N,)) of the linear discrete loop for a step of ``size`` from rest at 0.

    Per sample n: y[n] = position; e[n] = r[n] - y[n]; u[n] from the controller biquad;
    the plant receives u[n - d] held over the period (exact ZOH state update).
    """
    T = stage.sample_period_s
    i = AXES.index(axis)
    A, B = zoh_axis(axis_inertia(stage)[i], stiffness_vector(stage)[i], T)
    ctrl = discrete_controller(stage, axis, source) if controller is None else controller
    b0, b1, b2, a1, a2 = (float(c) for c in ctrl.biquad())
    d = delay_samples(stage, delay)
    n = int(round(duration_s / T)) + 1
    t = np.arange(n) * T
    r = np.where(t >= t_step_s - 1e-12, size, 0.0)
    y = np.empty(n)
    a00, a01, a10, a11 = (float(c) for c in A.ravel())
    bb0, bb1 = float(B[0]), float(B[1])
    x0 = x1 = 0.0
    e1 = e2 = u1 = u2 = 0.0
    pending = [0.0] * d  # controller outputs still in the computation pipeline
    for k in range(n):  # plain floats: 1500 samples in a few ms
        y[k] = x0
        e = r[k] - x0
        u = b0 * e + b1 * e1 + b2 * e2 - a1 * u1 - a2 * u2
        e2, e1, u2, u1 = e1, e, u1, u
        pending.append(u)
        f = pending.pop(0)
        x0, x1 = a00 * x0 + a01 * x1 + bb0 * f, a10 * x0 + a11 * x1 + bb1 * f
    return t, y


def linear_step_metrics(stage: Stage, exp: StepExperiment, duration_s: float = 0.3,
                        controller: DiscreteLeadLag | None = None) -> StepMetrics:
    """Metrics of the linear discrete loop for one paper step (the response is shift-invariant)."""
    t, y = linear_step(stage, exp.axis, exp.size_m, duration_s, controller=controller)
    x0 = initial_position(stage, exp)
    return step_metrics(t, y + x0, 0.0, x0, exp.size_m)
