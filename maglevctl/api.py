"""The library entry point: run a program (or a compiled stream) as ``maglevctl run`` does.

    from maglevctl import run_program
    r = run_program("programs/wafer.prog", seed=0)
    r.result.exposure.exposed, r.result.power.w_per_n, r.report()["sites"][0]

``run_program`` compiles and checks the program (pipeline.build), refuses it with a
DiagnosticError when the check fails, and runs it on the simulated closed loop
(run.runner.execute). The CLI's ``run`` command, the examples and the tests go through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from maglevctl.ir import DEFAULT_WINDOW_M


@dataclass(frozen=True)
class ProgramRun:
    """source: the path run; stage: the Stage; build: pipeline.Build (None for a stream);
    stream: the setpoints run; result: run.result.RunResult; warnings: the check's warnings."""

    source: str
    stage: object
    build: object
    stream: object
    result: object
    warnings: tuple = ()

    @property
    def ok(self) -> bool:
        """No fault, and every exposure site exposed in spec (run's exit status 0)."""
        return self.result.ok

    def report(self) -> dict:
        """The report as ``run --json`` gives it (without the wall-clock keys)."""
        from maglevctl.run.report import to_json

        return to_json(self.result, self.source, self.stage.source)

    def text(self) -> str:
        """The report as ``run`` prints it."""
        from maglevctl.run.text import to_text

        return to_text(self.result, self.source, self.stage.source)


def load(source: str | Path, stage):
    """(build, stream, warnings) of a program path, or (None, stream, ()) of a compiled
    ``.npz`` stream. Raises DiagnosticError (with ``.sources``) when the program does not
    pass its check or the stream is malformed."""
    from maglevctl.diagnostics import DiagnosticError
    from maglevctl.pipeline import build, load_stream

    if str(source).lower().endswith(".npz"):
        return None, load_stream(source, stage), ()
    b = build(source, stage)
    if not b.check.ok:
        err = DiagnosticError(list(b.check.diagnostics))
        err.sources = b.sources  # type: ignore[attr-defined]
        raise err
    return b, b.stream, tuple(d for d in b.check.diagnostics if d.severity == "warning")


def run_program(source: str | Path, stage=None, *, seed: int | None = None, ideal: bool = False,
                feedforward: bool | str = False, settle_m: float = DEFAULT_WINDOW_M, save_every: int | None = None,
                progress=None, threads: bool | None = None, plant=None, commutation: str | None = None,
                learned=None) -> ProgramRun:
    """Compile, check and run ``source`` (a program file, or a stream .npz from ``compile``)
    on ``stage`` (default: the built-in paper stage), starting levitated at rest at the
    stream's first pose. Options as ``maglevctl run``'s: ``feedforward`` False, "ma" or
    "full" (True); ``plant`` a Stage the simulator integrates in place of ``stage`` (the
    controller and the feedforward keep ``stage``'s); ``commutation`` "measured" or
    "predicted"; ``learned`` a run.learn.Signal of this stream. ``save_every`` keeps the time
    series (``result.series``). Raises DiagnosticError when the program does not pass its
    check."""
    from maglevctl.run.runner import execute
    from maglevctl.stage import load_stage

    stage = load_stage() if stage is None else stage
    b, stream, warnings = load(source, stage)
    result = execute(stage, stream, seed=seed, ideal=ideal, feedforward=feedforward, settle_m=settle_m,
                     save_every=save_every, progress=progress, threads=threads, plant=plant,
                     commutation=commutation, learned=learned)
    return ProgramRun(str(source), stage, b, stream, result, warnings)
