"""The state of one lowering walk, and how its errors are recorded.

A :class:`Lowering` is what the statement handlers read and change: the pose the stage is at
(m, m, m, rad, rad, rad in AXES order), the limits in force, the ops and statements emitted so
far, the ``let`` variables, the exposure state, and the diagnostics. One is made per
:func:`maglevctl.lang.lower.lower_partial` call and thrown away after it; nothing lives
between two lowerings.
"""

from __future__ import annotations

from pathlib import Path

from maglevctl import ir
from maglevctl.diagnostics import Diagnostic, Span
from maglevctl.lang import ast
from maglevctl.stage.description import AXES


class Abort(Exception):
    """A cap was hit: stop lowering (the diagnostic is already recorded)."""


class Lowering:
    """One walk over a program for one stage. ``site_orders`` maps a :class:`SiteSet` to the
    order the ordering pass chose for it (indices into its sites) or to the error it gave."""

    def __init__(self, program: ast.Program, stage, base_dir: Path | None, site_orders=None):
        self.prog = program
        self.stage = stage
        self.base_dir = Path(base_dir) if base_dir is not None else Path(program.file).parent
        self.sources: dict[str, str] = {program.file: program.source}
        self.site_cache: dict[str, object] = {}  # site files by displayed name, read once per walk
        self.site_orders = site_orders or {}
        self.site_sets: list = []  # the site sets whose order needs move times, as met
        # diagnostics
        self.diags: list[tuple[int, Diagnostic]] = []  # (line of the statement it belongs to, diagnostic)
        self._seen: set = set()
        self.stmt: ast.Command | None = None  # the statement being lowered (None: let, repeat)
        self.iters: list[tuple[int, int]] = []  # (iteration, repeat line), innermost last
        # names
        self.vars: dict[str, ast.Value] = {}
        self.broken: set[str] = set()  # let names whose value had an error
        self.hinted: set[int] = set()  # id() of arguments already reported as a number and unit split by a space
        self.suggested: set[str] = set()  # names offered as "did you mean" in the statement
        # what was emitted
        self.ops: list = []
        self.statements: list[ir.Statement] = []
        self._stmt_ix: dict[int, int] = {}
        self.work = 0  # statements and ops executed (MAX_WORK)
        self.duration = 0.0  # lower bound of the motion time so far, s (MAX_DURATION_S)
        self.too_long = False  # the duration cap was reported
        # ops emitted before the first error (or before the walk reaches the first line with a
        # syntax error): that prefix still plans from the right poses, so its limits are checked
        self.cut: int | None = None
        self.syntax_line = 1 << 62
        # motion state
        self.pose = list(stage.home.pose)
        lim = stage.limits
        self.planar = lim.planar_speed_mps
        self.vel = [lim.axis(a).vel for a in AXES]
        self.acc = [lim.axis(a).acc for a in AXES]
        self.jerk = [lim.axis(a).jerk for a in AXES]
        self.ranges = [lim.axis(a) for a in AXES]
        self.mlimits = self.make_limits()
        # exposure state
        self.spec = ir.ExposureSpec()  # MA/MSD limits in force (spec statements)
        # the z offset the last site op applied with focus=: the next site's focus is taken from
        # the same base z, so consecutive sites of a focus series do not add up their offsets
        self.focus_offset = 0.0
        # exposure sites so far, of every site/grid/sites/wafer statement: each site gets its own
        # index, so run never merges two sites that follow each other (a 'site' then a 'grid')
        self.n_sites = 0

    def err(self, code: str, message: str, span: Span | None, *notes: str) -> None:
        """Record an error once per (code, span); inside a repeat it names the iteration."""
        key = (code, span)
        if key in self._seen:
            return
        self._seen.add(key)
        if self.iters:
            it, line = self.iters[-1]
            notes = notes + (f"in iteration {it + 1} of the 'repeat' at line {line}",)
        anchor = self.stmt.span.line if self.stmt is not None else (span.line if span else 0)
        self.diags.append((anchor, Diagnostic("error", code, message, span, tuple(notes))))
        if self.cut is None:
            self.cut = len(self.ops)

    def origin(self, site: int = -1) -> ir.Origin:
        """The origin of an op of the current statement (registered on first use)."""
        node = self.stmt
        ix = self._stmt_ix.get(id(node))
        if ix is None:
            ix = self._stmt_ix[id(node)] = len(self.statements)
            self.statements.append(ir.Statement(node.span, node.text))
        it = self.iters[-1][0] if self.iters else -1
        return ir.Origin(ix, it, site)

    def make_limits(self) -> ir.MotionLimits:
        return ir.MotionLimits(self.planar, tuple(self.vel), tuple(self.acc), tuple(self.jerk))
