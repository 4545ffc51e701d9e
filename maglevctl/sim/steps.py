"""The paper's step experiments (physics.steps.PAPER_STEPS) on the full nonlinear 6-DOF simulator.

The linear figures and the step metrics are in :mod:`maglevctl.physics.steps`; this module
runs the same steps through :func:`maglevctl.sim.simulate` (``maglevctl model``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maglevctl.physics.steps import StepError, StepExperiment, StepMetrics, initial_position, step_metrics, step_reference
from maglevctl.stage.description import AXES, Stage


def nonlinear_available() -> bool:
    try:
        import maglevctl.sim  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True, slots=True)
class NonlinearStep:
    metrics: StepMetrics
    t: np.ndarray  # (N,) s, 0 at the step
    measured: np.ndarray  # (N,) m, the step axis as the sensors report it
    true: np.ndarray  # (N,) m
    ideal: bool


def nonlinear_step(stage: Stage, exp: StepExperiment, duration_s: float = 0.3, settle_s: float = 1.0,
                   ideal: bool = True, seed: int | None = None, keep_before_s: float = 0.02) -> NonlinearStep:
    """One paper step on the full nonlinear 6-DOF simulator (maglevctl.sim).

    The simulator starts at rest at the initial pose with empty integrators, which is not an
    equilibrium away from home (the springs pull towards home; at z = 1.5 um the integrator
    must take up K_z * 48.5 um), so the loop first holds the initial pose for ``settle_s``
    and the step comes after that. Metrics: on the true position when ``ideal`` (the sensors
    then read it exactly), on the measured position otherwise (what the paper's sensors
    show). The returned traces start ``keep_before_s`` before the step; t = 0 at the step.
    """
    from maglevctl.sim import simulate

    _, ref = step_reference(stage, exp, settle_s + duration_s, settle_s)
    res = simulate(stage, ref, initial_pose=ref[0].copy(), ideal=ideal,
                   seed=stage.noise.seed if seed is None else seed)
    if res.fault is not None:
        raise StepError(f"the {exp.axis} step of {exp.size_m * 1e6:g} um stopped: {res.fault.message()}")
    i = AXES.index(exp.axis)
    t = np.asarray(res.t, dtype=float) - settle_s
    true = np.asarray(res.true, dtype=float)[:, i]
    meas = np.asarray(res.measured, dtype=float)[:, i]
    m = step_metrics(t, true if ideal else meas, 0.0, initial_position(stage, exp), exp.size_m)
    if not math.isfinite(m.steady_state_error_m):
        raise StepError(f"the {exp.axis} step simulation returned non-finite positions")
    keep = t >= -keep_before_s - 1e-12
    return NonlinearStep(m, t[keep], meas[keep], true[keep], ideal)
