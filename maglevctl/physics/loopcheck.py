"""Can the model be built from a stage? Checked at load for every stage file the CLI reads.

The simulator designs each axis's discrete controller with its gain matched at the
continuous loop's crossover (physics/controllers.py), and ``maglevctl model`` analyses the
continuous loop and the loop as run at the sample rate (physics/loops.py). Both need a
gain crossover below Nyquist on every axis: a gain of 1e-300 has none, and the simulator
then failed after the program had been checked. This module asks the same questions of the
model's own transfer functions, on the same frequency grid as loops.margins, so a stage
that passes here is one that `run` and `model` can build.

It imports numpy, scipy and the physics only when called; the built-in stage is known good
and is not checked (``load_checked_stage()`` without a path stays light). It lives in physics,
not stage, because it asks the physics: the stage package stays below it.
"""

from __future__ import annotations

import math

from pathlib import Path

from maglevctl.stage.description import AXES, Stage, StageError, load_stage

GRID_POINTS = 3000  # loops.margins' grid: the same verdict as `maglevctl model`
LOW_RAD_S = 0.1


def _crosses(resp, w_hi: float) -> bool:
    """True when |L| falls through 1 somewhere on the log grid from LOW_RAD_S to ``w_hi``."""
    import numpy as np

    w = np.logspace(math.log10(LOW_RAD_S), math.log10(w_hi), GRID_POINTS)
    with np.errstate(all="ignore"):
        v = np.log(np.abs(resp(w)))
    return bool(np.any((v[:-1] >= 0.0) & (v[1:] < 0.0)))


def check_loops(stage: Stage) -> str | None:
    """None when every axis's loop can be designed and analysed, else a sentence that names
    the controller key and its values."""
    import numpy as np

    from maglevctl.physics import controllers, loops

    T = stage.sample_period_s
    nyq = math.pi / T
    for a in AXES:
        ll = stage.controllers.axis(a)
        key = (f"key 'controllers.{a}' (gain {ll.gain:g}, zero {ll.zero:g}, pole {ll.pole:g}, "
               f"integrator_zero {ll.integrator_zero:g})")
        if not _crosses(loops.s_response(*loops.continuous_loop(stage, a)), nyq):
            return (f"{key} gives the {a} loop no gain crossover below Nyquist ({nyq / (2 * math.pi):g} Hz): "
                    "no controller can be designed from it")
        try:
            ctrl = controllers.discrete(stage, a)
        except ValueError as exc:  # the simulator's own design fails
            return f"{key}: {exc}"
        if not np.all(np.isfinite(ctrl.biquad())):
            return f"{key} gives a {1 / T:g} Hz controller with non-finite coefficients"
        if not _crosses(loops.z_response(*loops.discrete_loop(stage, a, controller=ctrl), T), 0.999 * nyq):
            return (f"{key} gives the {a} loop as run at {1 / T:g} Hz no gain crossover below Nyquist: "
                    "it cannot be analysed")
    return None


def load_checked_stage(path: str | Path | None = None, base: Stage | None = None) -> Stage:
    """``stage.load_stage(path, base)``, refused (StageError naming the file) when the model
    cannot be built from it: what `run`, `model` and the rest would otherwise fail on after
    the program had been checked."""
    stage = load_stage(path, base=base)
    if path is not None:
        problem = check_loops(stage)
        if problem:
            from maglevctl.text import escape

            raise StageError(f"{escape(str(path))}: {problem}")
    return stage
