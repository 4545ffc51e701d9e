"""The library entry point: run a program (or a compiled stream) as ``maglevctl run`` does.

    from maglevctl import run_program
    r = run_program("programs/wafer.prog", seed=0)
    r.result.exposure.exposed, r.result.power.w_per_n, r.report()["sites"][0]

``run_program`` compiles and checks the program (``load``: pipeline.build), refuses it with
a DiagnosticError when the check fails, and runs it on the simulated closed loop
(run.runner.execute, or run.learn.learn's trials). This is the one place where building and
running meet: the CLI's ``run`` (and so ``grid``'s round trip through it), the examples and
the tests go through it. A caller that needs the stream before the run (a progress bar, a
prediction) calls ``load`` first and passes the Program.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from maglevctl.ir import DEFAULT_WINDOW_M


@dataclass(frozen=True)
class Program:
    """A program compiled and checked, or a compiled stream loaded: what ``run_program`` runs.

    source: the path; build: pipeline.Build (None for a stream); stream: the plan.Setpoints
    to run; warnings: the check's warnings (Diagnostics)."""

    source: str
    build: object
    stream: object
    warnings: tuple = ()

    @property
    def sources(self) -> dict[str, str] | None:
        """file -> text of the program and the files it reads, for rendering diagnostics."""
        return None if self.build is None else self.build.sources


@dataclass(frozen=True)
class ProgramRun:
    """source: the path run; stage: the Stage; build: pipeline.Build (None for a stream);
    stream: the setpoints run; result: run.result.RunResult (the last trial's with ``learn``);
    warnings: the check's warnings; trials: run.learn.Learned with ``learn``, else None;
    load_s: wall time (s) of the warm-up sample (0 without ``warm_up``); wall_s: wall time (s)
    of the run itself."""

    source: str
    stage: object
    build: object
    stream: object
    result: object
    warnings: tuple = ()
    trials: object = None
    load_s: float = 0.0
    wall_s: float = 0.0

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


def load(source: str | Path, stage) -> Program:
    """The Program of a program path (compiled and checked), or of a compiled ``.npz`` stream.
    Raises DiagnosticError (with ``.sources``) when the program does not pass its check or
    the stream is malformed."""
    from maglevctl.diagnostics import DiagnosticError
    from maglevctl.pipeline import build, load_stream

    if str(source).lower().endswith(".npz"):
        from maglevctl.check.limits import check_setpoints

        sp = load_stream(source, stage)
        checked = check_setpoints(sp, stage)  # every limit of the stage it runs on, at every sample
        if not checked.ok:
            err = DiagnosticError(list(checked.diagnostics))
            err.sources = {}  # type: ignore[attr-defined]
            raise err
        return Program(str(source), None, sp)
    b = build(source, stage)
    if not b.check.ok:
        err = DiagnosticError(list(b.check.diagnostics))
        err.sources = b.sources  # type: ignore[attr-defined]
        raise err
    return Program(str(source), b, b.stream, tuple(d for d in b.check.diagnostics if d.severity == "warning"))


def run_program(source: str | Path | Program, stage=None, *, seed: int | None = None, ideal: bool = False,
                feedforward: bool | str = False, settle_m: float = DEFAULT_WINDOW_M, save_every: int | None = None,
                progress=None, threads: bool | None = None, plant=None, commutation: str | None = None,
                learned=None, learn: int | None = None, warm_up: bool = False,
                trace_points: int | None = None) -> ProgramRun:
    """Compile, check and run ``source`` (a program file, a stream .npz from ``compile``, or a
    Program from ``load``) on ``stage`` (default: the built-in paper stage), starting
    levitated at rest at the stream's first pose. Options as ``maglevctl run``'s:
    ``feedforward`` False, "ma" or "full" (True); ``plant`` a Stage the simulator integrates in
    place of ``stage`` (the controller and the feedforward keep ``stage``'s); ``commutation``
    "measured" or "predicted"; ``learned`` a run.learn.Signal of this stream; ``learn`` N runs
    N + 1 learning trials (run.learn.learn; ``save_every`` and ``progress`` do not apply);
    ``warm_up`` runs one sample first, so that ``wall_s`` leaves out loading the compiled loop.
    ``save_every`` keeps the time series (``result.series``); ``trace_points`` how many samples
    ``result.trace`` keeps for plots (runner.execute's default when None). Raises DiagnosticError when the
    program does not pass its check, ValueError when ``learn`` cannot learn this run."""
    from maglevctl.run.runner import execute
    from maglevctl.stage import load_stage

    stage = load_stage() if stage is None else stage
    prog = source if isinstance(source, Program) else load(source, stage)
    sp = prog.stream
    loop = dict(seed=seed, ideal=ideal, feedforward=feedforward, commutation=commutation, settle_m=settle_m,
                plant=plant, threads=threads)
    load_s = 0.0
    if warm_up:  # loads the compiled loop and reductions (numba's cache, or a compile after an install)
        t_load = time.perf_counter()
        execute(stage, replace(sp.chunk(0, 1), exposures=()), **loop)
        load_s = time.perf_counter() - t_load
    t0 = time.perf_counter()
    trials = None
    if learn:
        from maglevctl.run.learn import learn as run_trials

        trials = run_trials(stage, sp, learn, wrench=learned, **loop)
        result = trials.trials[-1].result
    else:
        result = execute(stage, sp, **loop, learned=learned, save_every=save_every, progress=progress,
                         **({} if trace_points is None else {"trace_points": trace_points}))
    return ProgramRun(prog.source, stage, prog.build, sp, result, prog.warnings, trials, load_s,
                      time.perf_counter() - t0)
