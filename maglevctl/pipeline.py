"""The whole compile pipeline in one call: program file -> IR -> trajectory -> setpoints -> check.

    source text --lang.parse--> AST --lang.lower--> ir.MotionProgram --plan.plan--> Trajectory
      --plan.sample--> Setpoints (5 kHz) --check.check_trajectory--> CheckReport
      --check.predict--> the sites' predicted settling and the program's predicted length

The lowering knows no move times: the sites of ``wafer order=fastest`` are ordered by a pass
after it, ``grid.order.by_move_time`` on the compiler's move times, which :func:`load` wires
in (:func:`site_orderer`).

Used by the ``check``, ``compile`` and ``run`` commands and by library users.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from maglevctl.diagnostics import DiagnosticError


PREFIX_CHECK_MAX_OPS = 5_000
"""Longest part before a program's first error that is still limit-checked: the errors of a
long program come back at once (planning 40,000 short moves takes about 12 s here)."""

IN_MEMORY_SAMPLES = 2_000_000
"""Streams up to this many samples (400 s, ~400 MB) are sampled once and kept; longer ones are
sampled block by block (plan.sample.LazySetpoints) by the check and by run."""


@dataclass
class Build:
    program: object  # ir.MotionProgram
    trajectory: object  # plan.Trajectory
    stream: object  # plan.Setpoints, or plan.sample.LazySetpoints for long programs
    check: object  # check.CheckReport

    @property
    def sources(self) -> dict[str, str]:
        return self.program.sources

    @property
    def setpoints(self):
        """The whole stream in memory (compile, analysis); long programs pay for it here."""
        from maglevctl.plan.sample import Setpoints

        if not isinstance(self.stream, Setpoints):
            self.stream = self.stream.chunk(0, len(self.stream))
        return self.stream


def build(path: str | Path, stage, *, predict: bool = False, feedforward: bool = False,
          settle_m: float | None = None, plant=None) -> Build:
    """Compile and check the program at ``path``.

    Raises DiagnosticError (with ``.sources`` for caret lines) for errors before the check;
    a failed check is returned, not raised: ``build.check.ok`` is False and its diagnostics
    say why. Warnings of the front end (``W-empty``) lead ``build.check.diagnostics``.
    With ``predict`` (check, compile), a program that passes is run on the linear closed
    loop (check/predict.py, with ``feedforward`` as run would): ``build.check.prediction``
    holds the sites' predicted settling, and sites predicted to time out are warnings.
    """
    from maglevctl.check import check_trajectory
    from maglevctl.plan import plan
    from maglevctl.plan.sample import LazySetpoints

    try:
        program = load(path, stage)
    except DiagnosticError as err:
        _check_prefix(err, stage)
        raise
    try:
        traj = plan(program, stage)
        stream = LazySetpoints(traj, stage)
        if len(stream) <= IN_MEMORY_SAMPLES:
            stream = stream.chunk(0, len(stream))
    except DiagnosticError as err:
        if not hasattr(err, "sources"):
            err.sources = program.sources  # type: ignore[attr-defined]
        raise
    report = check_trajectory(traj, stage, stream)
    if predict and report.ok:
        report = with_prediction(report, stage, stream, feedforward, settle_m, plant)
    if program.diagnostics:  # the front end's warnings come first, as in source order
        report = replace(report, diagnostics=tuple(program.diagnostics) + tuple(report.diagnostics))
    return Build(program, traj, stream, report)


def load(path: str | Path, stage):
    """The program at ``path`` lowered, with its sites ordered by move time where it asks for it
    (``lang.load_program`` with the ordering pass of :func:`site_orderer`); raises DiagnosticError."""
    from maglevctl.lang import load_program

    return load_program(path, stage, order_sites=site_orderer(stage))


def site_orderer(stage):
    """The ordering pass for the front end: ``(order, sites) -> indices``, the path of ``order``
    (``fastest``) under the compiler's own move times (``grid.order.compiler_cost``, ruckig line
    moves at the stage limits), as ``maglevctl grid`` orders the same sites."""
    cost = []

    def order_sites(order: str, sites) -> list[int]:
        from maglevctl.grid.order import by_move_time, compiler_cost

        if not cost:  # built on first use: a program without such sites loads no planner here
            cost.append(compiler_cost(stage))
        return by_move_time(order, sites, cost[0])

    return order_sites


def with_prediction(report, stage, stream, feedforward: bool, settle_m: float | None, plant=None):
    """``report`` with the linear loop's prediction and a W-timeout per statement whose sites
    are predicted not to get in position (check/predict.py)."""
    from maglevctl.check.predict import predict
    from maglevctl.ir import DEFAULT_WINDOW_M

    pred = predict(stage, stream, feedforward=feedforward, settle_m=DEFAULT_WINDOW_M if settle_m is None else settle_m,
                   plant=plant)
    warn = timeout_warnings(pred, stream)
    errors = prediction_errors(pred, stream, stage)
    return replace(report, prediction=pred, diagnostics=tuple(report.diagnostics) + errors + warn)


PREDICTION_NOTE = ("predicted by the linear closed loop without noise (docs/model.md, 'Soft and hard limits'): "
                   "the setpoints stay inside, the stage following them does not")


def prediction_errors(pred, stream, stage) -> tuple:
    """E-limit per statement where the predicted true pose leaves the soft range by more than
    the noise margin (and says so where it passes the hard range too: run would fault), and
    where the predicted phase current passes the amplifier limit."""
    from maglevctl.check.current import PHASES
    from maglevctl.sim.excursions import describe
    from maglevctl.diagnostics import Diagnostic

    T = stream.sample_period_s
    stmts = stream.statements
    out = []

    def span(k):
        return stmts[k].span if 0 <= k < len(stmts) else None

    for x in pred.excursions:
        what = "run would fault there" if x.faults else "run would report it as a violation"
        out.append(Diagnostic("error", "E-limit", f"{describe(x, 'predicted')} at t = {x.sample * T:.4f} s: {what}",
                              span(x.stmt), (PREDICTION_NOTE,)))
    imax = stage.coils.max_current_A
    for k, (v, ph, g) in sorted(pred.current_over.items()):
        out.append(Diagnostic("error", "E-limit", f"predicted phase current {v:.6g} A (phase {PHASES[ph]}) exceeds the "
                              f"amplifier limit {imax:.6g} A at t = {g * T:.4f} s: the amplifier would clip it",
                              span(k), (PREDICTION_NOTE,)))
    return tuple(out)


def timeout_warnings(pred, stream) -> tuple:
    """One W-timeout per statement whose sites the linear loop predicts to time out."""
    from maglevctl.diagnostics import Diagnostic
    from maglevctl.run.exposure import site_list
    from maglevctl.units import LENGTH, TIME, fmt

    by_stmt: dict[int, list] = {}
    asked: dict[int, int] = {}
    stmt_of = {e.site: e.stmt for e in stream.exposures}
    limit_of = {e.site: e for e in stream.exposures}
    for s in pred.sites:
        if s.status == "visited":
            continue
        k = stmt_of.get(s.index, -1)
        asked[k] = asked.get(k, 0) + 1
        if s.status == "timeout":
            by_stmt.setdefault(k, []).append(s)
    out = []
    for k, bad in by_stmt.items():
        e = limit_of[bad[0].index]
        T = stream.sample_period_s
        within = f"its {fmt(e.n_expose * T, TIME, 6, prefix='m')} dwell" if e.fixed else \
            f"its {fmt(e.n_timeout * T, TIME, 6, prefix='m')} timeout"
        span = stream.statements[k].span if 0 <= k < len(stream.statements) else None
        out.append(Diagnostic(
            "warning", "W-timeout",
            f"{len(bad)} of {asked[k]} site{'s are' if asked[k] != 1 else ' is'} predicted not to get in position "
            f"(+-{fmt(bad[0].window_m, LENGTH, 6, prefix='n')} for {fmt(e.n_hold * T, TIME, 6, prefix='m')}) "
            f"within {within}: nothing would be "
            f"exposed there (sites {site_list(s.index for s in bad)})", span,
            ("predicted by the linear closed loop without noise (docs/exposure.md, 'What check predicts'); "
             "a longer dwell or timeout, or a wider settle=, lets them settle",)))
    return tuple(out)


STREAM_KEYS = ("t", "pos", "vel", "acc", "jerk", "line")


def _check_prefix(err: DiagnosticError, stage) -> None:
    """Add to ``err`` the limit violations of the part of the program before its first error.

    That prefix starts where the program does and reaches exactly the poses it would, so its
    trajectory check is as valid as for a program without errors: one pass shows the
    statement errors and the limit violations before them. Beyond the first error nothing
    is checked (the poses there depend on the broken statement).
    """
    prefix = getattr(err, "prefix", None)
    if prefix is None or not prefix.ops or len(prefix.ops) > PREFIX_CHECK_MAX_OPS:
        return
    from maglevctl.check import check_trajectory
    from maglevctl.plan import plan

    try:
        traj = plan(prefix, stage)
        report = check_trajectory(traj, stage)
    except DiagnosticError:
        return  # the prefix does not plan (too large, say): the statement errors stand alone
    # the prefix ends before the first error, so its violations come first in line order too
    err.diagnostics = [d for d in report.diagnostics if d.severity == "error"] + list(err.diagnostics)


def load_stream(path: str | Path, stage):
    """Setpoints from an ``.npz`` written by ``maglevctl compile``; see plan/load.py."""
    from maglevctl.plan.load import load_stream as load

    return load(path, stage)
