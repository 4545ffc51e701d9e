"""A stepper job: the wafer layout with what each exposed field receives and the marks it prints.

This is the value every output (:mod:`formats`, :mod:`g85`, :mod:`e142`, :mod:`asml`,
:mod:`plot`) reads. A bare :class:`~maglevctl.grid.layout.WaferLayout` stands for the default
job (:func:`as_job`): every field exposed for ``DEFAULT_EXPOSE_S`` at focus 0, no dose stated,
no marks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from maglevctl.grid.fem import DEFAULT_EXPOSE_S, Exposure, Ramp, check_focus, plan_exposures
from maglevctl.grid.layout import Site, WaferLayout
from maglevctl.grid.marks import MarkSpec, PlacedMark, place_marks


@dataclass(frozen=True)
class StepperJob:
    """``layout`` plus the :class:`Exposure` of every exposed field (keyed by (col, row)), the
    ramps and irradiance they came from, and the printed marks (stage coordinates)."""

    layout: WaferLayout
    exposures: dict[tuple[int, int], Exposure]
    expose_s: float = DEFAULT_EXPOSE_S
    dose: Ramp | None = None
    focus: Ramp | None = None
    irradiance_Wm2: float | None = None
    mark_spec: MarkSpec | None = None
    marks: tuple[PlacedMark, ...] = ()
    _by_field: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def fem(self) -> bool:
        return self.dose is not None or self.focus is not None

    @property
    def states_dose(self) -> bool:
        """Whether the fields carry a dose (a FEM dose or an irradiance)."""
        return self.dose is not None or self.irradiance_Wm2 is not None

    def exposure(self, site: Site) -> Exposure:
        return self.exposures[(site.col, site.row)]

    def marks_of(self, site: Site) -> list[PlacedMark]:
        if not self._by_field:
            for m in self.marks:
                self._by_field.setdefault((m.col, m.row), []).append(m)
        return self._by_field.get((site.col, site.row), [])


def make_job(layout: WaferLayout, *, expose_s: float = DEFAULT_EXPOSE_S, dose: Ramp | None = None,
             focus: Ramp | None = None, irradiance_Wm2: float | None = None, marks: MarkSpec | None = None,
             stage=None) -> StepperJob:
    """Resolve the exposures and marks of ``layout``; raises GridError naming a bad value. With
    ``stage`` every focus offset must keep z inside the stage's vertical travel."""
    exposures = plan_exposures(layout.exposed, expose_s, dose, focus, irradiance_Wm2)
    if stage is not None:
        check_focus(exposures, stage)
    placed = tuple(place_marks(layout, marks)) if marks is not None else ()
    return StepperJob(layout, exposures, expose_s, dose, focus, irradiance_Wm2, marks, placed)


def as_job(x: WaferLayout | StepperJob) -> StepperJob:
    """``x`` itself, or the default job of a bare layout."""
    return x if isinstance(x, StepperJob) else make_job(x)
