"""The planner: motion IR -> piecewise jerk-limited trajectory -> 5 kHz setpoints.

* :mod:`~maglevctl.plan.ptp`         straight line moves with ruckig (normalised, whole cycles);
* :mod:`~maglevctl.plan.path`        circle / helix, star, sine;
* :mod:`~maglevctl.plan.trajectory`  the piecewise, evaluable :class:`Trajectory`;
* :mod:`~maglevctl.plan.compile`     :func:`plan`: program -> Trajectory;
* :mod:`~maglevctl.plan.sample`      :func:`sample`: Trajectory -> :class:`Setpoints`.

See docs/planner.md.
"""

from maglevctl.plan.compile import MAX_SAMPLES, plan
from maglevctl.plan.sample import Setpoints, sample
from maglevctl.plan.trajectory import Trajectory

__all__ = ["MAX_SAMPLES", "Setpoints", "Trajectory", "plan", "sample"]
