"""Limit checks of a planned trajectory (:func:`check_trajectory`, at each segment's exact
extrema) or of a compiled stream (:func:`check_setpoints`, at every sample) -> :class:`CheckReport`;
the closed-loop prediction of a run is check/predict.py."""

from maglevctl.check.limits import check_setpoints, check_trajectory, REL_TOL
from maglevctl.check.report import CheckReport

__all__ = ["CheckReport", "REL_TOL", "check_setpoints", "check_trajectory"]
