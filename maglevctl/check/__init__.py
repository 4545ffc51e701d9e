"""Limit checks of a planned trajectory: :func:`check_trajectory` -> :class:`CheckReport`."""

from maglevctl.check.limits import check_trajectory, REL_TOL
from maglevctl.check.report import CheckReport

__all__ = ["CheckReport", "REL_TOL", "check_trajectory"]
