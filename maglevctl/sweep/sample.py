"""One sample of a sweep: the program, compiled once, run on the plant with the sample's
overrides; the result is the row's figures (figures.py).

This is the one place where the plant and the nominal stage meet. Until ``--plant`` lands
(issue 10), the overrides change the nominal stage too: the controller, the force allocation
and the feedforward see the sampled plant, not the nominal one. When issue 10 gives
:func:`maglevctl.run.runner.execute` (or ``maglevctl.run_program``) a plant apart from the
stage, :func:`run_sample` passes ``plant_stage(...)`` as the plant and the nominal
``Stage`` as the stage; nothing else in the sweep changes.
"""

from __future__ import annotations

from dataclasses import dataclass

from maglevctl.run.runner import DEFAULT_SETTLE_M
from maglevctl.stage.description import Stage, _merge, from_dict


@dataclass(frozen=True)
class RunOptions:
    """What ``run`` takes besides the stage: --feedforward, --ideal, --settle (m)."""

    feedforward: bool = False
    ideal: bool = False
    settle_m: float = DEFAULT_SETTLE_M


def plant_stage(nominal: dict, overrides: dict, where: str) -> Stage:
    """The stage ``nominal`` (a complete stage dict, stage.description.to_dict) with the
    ``overrides`` (stage-file shape: {"mass": {"mass_kg": 6.03}}) on top, validated exactly
    as a --stage file is; raises StageError naming ``where`` and the key."""
    return from_dict(_merge(nominal, overrides, where), where)


def run_sample(stream, nominal: dict, overrides: dict, options: RunOptions, where: str = "sweep sample") -> dict:
    """Run ``stream`` (the program's Setpoints, compiled once on the nominal stage) on the
    plant ``nominal`` + ``overrides``; the figures of figures.figures.

    The noise seed is the plant's ``noise.seed`` (vary it to vary the noise).
    """
    from maglevctl.run.report import to_json
    from maglevctl.run.runner import execute
    from maglevctl.sweep.figures import figures

    # until --plant lands (issue 10), the overrides change the nominal stage too
    plant = plant_stage(nominal, overrides, where)
    result = execute(plant, stream, seed=None, ideal=options.ideal, feedforward=options.feedforward,
                     settle_m=options.settle_m)
    return figures(to_json(result))
