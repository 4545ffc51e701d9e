"""One sample of a sweep: the program, compiled once, run on the plant with the sample's
overrides; the result is the row's figures (figures.py).

This is the one place where the plant and the nominal stage meet: the controller, the force
allocation and the feedforward keep the nominal stage (``--stage``), while the simulator
integrates the plant, the sweep's base plant (``--plant``, else the nominal stage) with the
sample's overrides on top (run.runner.execute's ``plant``).
"""

from __future__ import annotations

from dataclasses import dataclass

from maglevctl.run.runner import DEFAULT_SETTLE_M
from maglevctl.stage.description import Stage, from_dict, merge_keys


@dataclass(frozen=True)
class RunOptions:
    """What ``run`` takes besides the stage: --feedforward, --ideal, --settle (m)."""

    feedforward: bool | str | None = None  # None (False), "ma", or "full" (True)
    ideal: bool = False
    settle_m: float = DEFAULT_SETTLE_M
    commutation: str | None = None  # None: the stage's

    def __post_init__(self):
        # one spelling per feedforward, so that two sweeps of the same options compare equal
        ff = {False: None, None: None, True: "full"}.get(self.feedforward, self.feedforward)
        object.__setattr__(self, "feedforward", ff)


def plant_stage(nominal: dict, overrides: dict, where: str) -> Stage:
    """The stage ``nominal`` (a complete stage dict, stage.description.to_dict) with the
    ``overrides`` (stage-file shape: {"mass": {"mass_kg": 6.03}}) on top, validated exactly
    as a --stage file is; raises StageError naming ``where`` and the key."""
    return from_dict(merge_keys(nominal, overrides, where), where)


def run_sample(stream, nominal: dict, overrides: dict, options: RunOptions, where: str = "sweep sample",
               base: dict | None = None) -> dict:
    """Run ``stream`` (the program's Setpoints, compiled once on the nominal stage) with the
    controller of ``nominal`` on the plant ``base`` (default ``nominal``) + ``overrides``; the
    figures of figures.figures.

    The noise seed is the plant's ``noise.seed`` (vary it to vary the noise).
    """
    from maglevctl.run.report import to_json
    from maglevctl.run.runner import execute
    from maglevctl.sweep.figures import figures

    plant = plant_stage(nominal if base is None else base, overrides, where)
    result = execute(from_dict(nominal, "nominal"), stream, plant=plant, seed=None, ideal=options.ideal,
                     feedforward=options.feedforward, settle_m=options.settle_m, commutation=options.commutation)
    return figures(to_json(result))
