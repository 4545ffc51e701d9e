"""AST -> :class:`maglevctl.ir.MotionProgram`: names, units, limits, ``rel``, repeats, patterns.

The lowering walks the program in execution order from the stage's home pose at rest,
tracking the current pose with :func:`maglevctl.ir.end_pose`, so every op in the IR is
absolute. It checks each request at the statement that makes it (travel, path speed and
the acceleration and jerk a pattern implies, against the limits in force there) and
collects every problem before raising one :class:`DiagnosticError`.

Caps (see docs/language.md): at most MAX_OPS ops, MAX_WORK executed statements plus ops,
and MAX_DURATION_S of lower-bound motion time; a ``repeat`` is checked against them
before it is expanded, so ``repeat 1000000000 { ... }`` fails at once.
"""

from __future__ import annotations

import difflib
import gc
import math
from dataclasses import dataclass
from pathlib import Path, PurePath

from maglevctl import ir
from maglevctl.ir import DEFAULT_HOLD_S, DEFAULT_TIMEOUT_S
from maglevctl.diagnostics import Diagnostic, DiagnosticError, Span
from maglevctl.lang import ast
from maglevctl.lang.sitefile import SiteRow, read_sites
from maglevctl.stage.description import AXES
from maglevctl.units import (ACCEL, ANG_ACCEL, ANG_JERK, ANG_SPEED, ANGLE, DIMENSIONLESS, DOSE, FREQUENCY,
                             JERK, LENGTH, SPEED, TIME, Dim, UnitError, apart, parse_unit)

MAX_OPS = 200_000
MAX_WORK = 500_000
MAX_DURATION_S = 4_000.0  # 20,000,000 samples at 5 kHz: the planner's sample cap (plan.MAX_SAMPLES)
MAX_STAR_POINTS = 1_000

ALIASES = {"rx": "theta", "ry": "psi", "rz": "phi"}
AXIS_DIM = {"x": LENGTH, "y": LENGTH, "z": LENGTH, "theta": ANGLE, "psi": ANGLE, "phi": ANGLE}
_RATE_DIMS = {LENGTH: (SPEED, ACCEL, JERK), ANGLE: (ANG_SPEED, ANG_ACCEL, ANG_JERK)}
_EPS_POS = 1e-12  # m or rad: float round-off allowed at a travel limit
_REL = 1e-9  # relative slack on rate limits

STATEMENTS = ("let", "repeat", "limits", "move", "dwell", "grid", "circle", "star", "helix", "sine",
              "site", "sites", "wafer", "spec")

SITE_ARGS = {"expose", "dwell", "settle", "settle_z", "hold", "timeout", "focus", "dose"}
"""The exposure arguments of site, grid, sites and wafer (docs/language.md, Exposure)."""

SPEC_ARGS = {f"{k}_{g}": (LENGTH if g in ("xy", "z") else ANGLE)
             for g in ("xy", "z", "tilt", "rz") for k in ("ma", "msd")}

_UNITS = {LENGTH: "m", ANGLE: "rad", TIME: "s", SPEED: "m/s", ACCEL: "m/s^2", JERK: "m/s^3",
          ANG_SPEED: "rad/s", ANG_ACCEL: "rad/s^2", ANG_JERK: "rad/s^3"}


def fmt(v: float, dim: Dim, scale: float | None = None, digits: int | None = None) -> str:
    """A value in SI with a readable prefix: fmt(0.05, SPEED) -> '50 mm/s'.

    ``scale`` (SI) chooses the prefix instead of ``v``, so that two values compared in one
    message share their unit: fmt(0.5, ACCEL, scale=98.7) -> '0.5 m/s^2', not '500 mm/s^2'.
    """
    g = digits or 4
    if dim == FREQUENCY:
        return f"{v:.{g}g} Hz"
    if dim == DIMENSIONLESS:
        return f"{v:.{digits or 6}g}"
    unit = _UNITS.get(dim, dim.si_unit())
    a = abs(v) if scale is None else abs(scale)
    if v == 0:
        return "0"
    if not math.isfinite(v) or a >= 1:
        return f"{v:.{g}g} {unit}"
    for pre, f in (("m", 1e-3), ("µ", 1e-6), ("n", 1e-9)):
        if a >= f or pre == "n":
            return f"{v / f:.{g}g} {pre}{unit}"
    return f"{v:.{g}g} {unit}"  # pragma: no cover


def fmt_apart(v: float, limit: float, dim: Dim, scale: float | None = None) -> str:
    """``fmt(v, dim, scale)`` with the digits that keep it from reading as ``limit``."""
    return apart(lambda x, digits: fmt(x, dim, scale, digits), v, limit)


class _Abort(Exception):
    """A cap was hit: stop lowering (the diagnostic is already recorded)."""


@dataclass
class _Bound:
    """The arguments of one command, checked against its schema."""

    kw: dict[str, ast.Arg]
    pos: list[ast.Arg]
    flags: set[str]
    unknown: bool = False  # an unknown or extra argument was reported


def lower(program: ast.Program, stage, *, base_dir: Path | None = None) -> ir.MotionProgram:
    """Lower a parsed program for ``stage``; raises DiagnosticError with every semantic error.

    ``base_dir`` is where relative CSV paths are resolved (default: the program file's folder).
    """
    return lower_partial(program, stage, base_dir=base_dir, prior=[])


def lower_partial(program: ast.Program, stage, *, base_dir: Path | None = None,
                  prior: list[Diagnostic] = ()) -> ir.MotionProgram:
    """Like :func:`lower`, raising also the ``prior`` (syntax) diagnostics, merged in line order."""
    low = _Lowerer(program, stage, base_dir)
    low.syntax_line = min((d.span.line for d in prior if d.severity == "error" and d.span
                           and d.span.file == program.file), default=1 << 62)
    was_enabled = gc.isenabled()
    gc.disable()  # the lowering allocates many small frozen objects and no cycles
    aborted = False
    try:
        low.block(program.body)
    except _Abort:
        aborted = True
    finally:
        if was_enabled:
            gc.enable()
    items = [(d.span.line if d.span else 0, d) for d in prior] + low.diags
    # by line, then column within it (a syntax error and a semantic one can share a line)
    def place(it):
        sp = it[1].span
        same = sp is not None and sp.file == program.file and sp.line == it[0]
        return it[0], sp.col if same else 0  # a CSV row's error keeps its place after its statement

    items.sort(key=place)
    diags = [d for _, d in items]
    if any(d.severity == "error" for d in diags):
        err = DiagnosticError(diags)
        err.sources = low.sources  # type: ignore[attr-defined]
        cut = len(low.ops) if low.cut is None else low.cut
        # what runs before the first error, for the trajectory check (pipeline.build); not
        # after an abort on the work cap, when the prefix is the 200,000 ops that hit it
        err.prefix = None if aborted else ir.MotionProgram(  # type: ignore[attr-defined]
            tuple(low.ops[:cut]), tuple(stage.home.pose), tuple(low.statements), low.sources, ())
        raise err
    if not low.ops:
        # nothing to plan: the stream would be the home pose alone (1 sample), which is almost
        # surely not what was meant (an empty file, a file of comments, lets and limits)
        diags.insert(0, Diagnostic("warning", "W-empty", "program has no motion statements",
                                   Span(program.file, 1, 1)))
    return ir.MotionProgram(tuple(low.ops), tuple(stage.home.pose), tuple(low.statements), low.sources,
                            tuple(diags))


class _Lowerer:
    def __init__(self, program: ast.Program, stage, base_dir: Path | None):
        self.prog = program
        self.stage = stage
        self.base_dir = Path(base_dir) if base_dir is not None else Path(program.file).parent
        self.sources: dict[str, str] = {program.file: program.source}
        self.diags: list[tuple[int, Diagnostic]] = []
        self._seen: set = set()
        self.vars: dict[str, ast.Value] = {}
        self.ops: list = []
        self.statements: list[ir.Statement] = []
        self._stmt_ix: dict[int, int] = {}
        self.pose = list(stage.home.pose)
        lim = stage.limits
        self.planar = lim.planar_speed_mps
        self.vel = [lim.axis(a).vel for a in AXES]
        self.acc = [lim.axis(a).acc for a in AXES]
        self.jerk = [lim.axis(a).jerk for a in AXES]
        self.mlimits = self._make_limits()
        self._ranges = [lim.axis(a) for a in AXES]
        self.work = 0
        self.duration = 0.0
        self.iters: list[tuple[int, int]] = []  # (iteration, repeat line), innermost last
        self.site_cache: dict[str, object] = {}
        self.stmt: ast.Command | None = None
        self._hinted: set[int] = set()
        self._suggested: set[str] = set()
        self.too_long = False
        self.spec = ir.ExposureSpec()  # MA/MSD limits in force (spec statements)
        # the z offset the last site op applied with focus=: the next site's focus is taken from
        # the same base z, so consecutive sites of a focus series do not add up their offsets
        self.focus_offset = 0.0
        # exposure sites so far, of every site/grid/sites/wafer statement: each site gets its own
        # index, so run never merges two sites that follow each other (a 'site' then a 'grid')
        self.n_sites = 0
        # ops emitted before the first error (or before the walk reaches the first line with a
        # syntax error): that prefix still plans from the right poses, so its limits are checked
        self.cut: int | None = None
        self.syntax_line = 1 << 62

    # ---------------------------------------------------------------- diagnostics
    def err(self, code: str, message: str, span: Span | None, *notes: str) -> None:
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

    @property
    def has_errors(self) -> bool:
        return bool(self.diags)

    # ---------------------------------------------------------------- structure
    def block(self, body) -> None:
        for node in body:
            if self.cut is None and node.span.file == self.prog.file and node.span.line >= self.syntax_line:
                self.cut = len(self.ops)
            self.work += 1
            if self.work > MAX_WORK:
                self.err("E-too-large", f"the program executes more than {MAX_WORK:,} statements and ops",
                         node.span)
                raise _Abort
            if isinstance(node, ast.Let):
                self.let(node)
            elif isinstance(node, ast.Repeat):
                self.repeat(node)
            else:
                self.command(node)

    def let(self, node: ast.Let) -> None:
        self.stmt = None
        v = self.resolve(node.value, define=True)
        if v is not None:
            self.vars[node.name] = v
        else:
            self.vars.pop(node.name, None)
            self.broken = getattr(self, "broken", set()) | {node.name}

    def repeat(self, node: ast.Repeat) -> None:
        self.stmt = None
        n = None
        if node.count is not None:
            n = self.count(ast.Arg("count", node.count, node.count.span), "repeat count", minimum=1)
        line = node.span.line
        ops0, work0, dur0, errs0 = len(self.ops), self.work, self.duration, len(self.diags)
        self.iters.append((0, line))
        try:
            self.block(node.body)
        finally:
            self.iters.pop()
        if n is None or n == 1 or self.too_long or len(self.diags) > errs0 and self._too_large_since(errs0):
            return
        k_ops, k_work, k_dur = len(self.ops) - ops0, self.work - work0, self.duration - dur0
        rest = n - 1
        self.stmt = None
        problem = None
        if len(self.ops) + k_ops * rest > MAX_OPS:
            problem = (f"repeat {_n(n)} would make {_n(ops0 + k_ops * n)} ops; the cap is {MAX_OPS:,}",
                       f"the block makes {k_ops:,} op{'s' if k_ops != 1 else ''} per iteration")
        elif self.work + max(1, k_work) * rest > MAX_WORK:
            problem = (f"repeat {_n(n)} would execute {_n(work0 + max(1, k_work) * n)} statements and ops; "
                       f"the cap is {MAX_WORK:,}",)
        elif self.duration + k_dur * rest > MAX_DURATION_S:
            problem = (f"repeat {_n(n)} would take at least {fmt_apart(dur0 + k_dur * n, MAX_DURATION_S, TIME)}; "
                       f"programs are capped at {MAX_DURATION_S:g} s",)
        if problem:  # not expanded; lowering goes on so later statements are still checked
            self.err("E-too-large", problem[0], node.span, *problem[1:])
            return
        for it in range(1, n):
            self.iters.append((it, line))
            try:
                self.block(node.body)
            finally:
                self.iters.pop()

    def _too_large_since(self, i0: int) -> bool:
        return any(d.code == "E-too-large" for _, d in self.diags[i0:])

    def command(self, node: ast.Command) -> None:
        self.stmt = node
        self._suggested = set()
        handler = getattr(self, "c_" + node.name, None) if node.name in STATEMENTS else None
        if handler is None:
            self.err("E-unknown-stmt", f"unknown statement '{node.name}'" + _dym(node.name, STATEMENTS),
                     node.name_span, "statements: " + " ".join(STATEMENTS))
            return
        handler(node)

    def origin(self, site: int = -1) -> ir.Origin:
        node = self.stmt
        ix = self._stmt_ix.get(id(node))
        if ix is None:
            ix = self._stmt_ix[id(node)] = len(self.statements)
            self.statements.append(ir.Statement(node.span, node.text))
        it = self.iters[-1][0] if self.iters else -1
        return ir.Origin(ix, it, site)

    def emit(self, op, duration_lb: float) -> None:
        """Append ``op`` and follow the pose; past the caps, report once and stop."""
        if len(self.ops) >= MAX_OPS:
            self.err("E-too-large", f"the program has more than {MAX_OPS:,} ops", self.stmt.span)
            raise _Abort
        if self.duration + duration_lb > MAX_DURATION_S:
            if not self.too_long:  # report once, at the statement that crosses the cap
                self.too_long = True
                shown = fmt_apart(self.duration + duration_lb, MAX_DURATION_S, TIME)
                self.err("E-too-large", f"the program would take at least {shown}; "
                         f"programs are capped at {MAX_DURATION_S:g} s ({MAX_DURATION_S * 5000:,.0f} samples at 5 kHz)",
                         self.stmt.span)
            return
        self.duration += duration_lb
        self.work += 1
        self.ops.append(op)
        if op.origin.site < 0:
            self.focus_offset = 0.0  # the stage now rests at this z: it is the next sites' base
        self.pose = list(ir.end_pose(op, tuple(self.pose)))

    def room_for(self, n_ops: int, what: str) -> bool:
        """Would ``n_ops`` more ops fit under MAX_OPS? If not, say so at the statement."""
        if len(self.ops) + n_ops > MAX_OPS:
            self.err("E-too-large", f"{what} would make {_n(n_ops)} ops; the program cap is {MAX_OPS:,}",
                     self.stmt.span, *((f"the program has {len(self.ops):,} ops before it",) if self.ops else ()))
            return False
        return True

    # ---------------------------------------------------------------- limits
    def _make_limits(self) -> ir.MotionLimits:
        return ir.MotionLimits(self.planar, tuple(self.vel), tuple(self.acc), tuple(self.jerk))

    def path_speed_limit(self) -> tuple[float, str]:
        lim = min(self.planar, self.vel[0], self.vel[1])
        return lim, ("the planar speed limit" if lim == self.planar else "the x/y speed limit")

    # ---------------------------------------------------------------- arguments
    def bind(self, node: ast.Command, kw: set[str], npos: int = 0, flags: set[str] = frozenset(),
             aliases: dict[str, str] | None = None, takes: str | None = None) -> _Bound:
        aliases = aliases or {}
        out = _Bound({}, [], set())
        prev = None
        for a in node.args:
            if a.name is None:
                v = a.value
                if isinstance(v, ast.Ref) and not v.negate and v.name in flags and v.name not in self.vars:
                    if v.name in out.flags:
                        self.err("E-duplicate-arg", f"'{v.name}' is given twice", v.span)
                    out.flags.add(v.name)
                elif len(out.pos) < npos:
                    out.pos.append(a)
                else:
                    out.unknown = True
                    if self.extra(node, a, prev, kw, flags):
                        self._hinted.add(id(prev))
            else:
                name = aliases.get(a.name, a.name)
                if name not in kw:
                    choices = sorted(kw | set(aliases))
                    close = difflib.get_close_matches(a.name, choices, n=1, cutoff=0.6)
                    self._suggested.update(aliases.get(c, c) for c in close)
                    out.unknown = True
                    self.err("E-unknown-arg", f"'{node.name}' has no argument '{a.name}'" + _dym(a.name, choices),
                             a.name_span, f"'{node.name}' takes: " + (takes or " ".join(_order(choices))))
                elif name in out.kw:
                    self.err("E-duplicate-arg", f"argument '{a.name}' is given twice"
                             + (f" (as '{out.kw[name].name}' too)" if out.kw[name].name != a.name else ""),
                             a.name_span)
                else:
                    out.kw[name] = a
            prev = a
        return out

    def extra(self, node, a, prev, kw, flags) -> None:
        v = a.value
        if isinstance(v, ast.Ref) and prev is not None and isinstance(prev.value, ast.Quantity) \
                and prev.value.dim == DIMENSIONLESS and _is_unit(v.name):
            self.err("E-syntax", f"'{v.name}' looks like a unit: write '{prev.value.text}{v.name}' without a space",
                     v.span)
            return True
        elif isinstance(v, ast.Ref) and v.name in kw:
            self.err("E-syntax", f"'{v.name}' needs a value: write {v.name}=...", v.span)
        else:
            what = "no positional values" if not flags else "only the word " + " or ".join(f"'{f}'" for f in sorted(flags))
            hint = _dym(v.name, flags) if isinstance(v, ast.Ref) and flags else ""
            self.err("E-unknown-arg", f"unexpected value here; '{node.name}' takes {what} besides name=value arguments{hint}"
                     if node.name not in ("dwell", "sites") else f"unexpected extra value for '{node.name}'", a.span)
        return False

    def require(self, node: ast.Command, b: _Bound, names) -> bool:
        missing = [n for n in names if n not in b.kw]
        if missing and not set(missing) <= self._suggested:  # a misspelt name is reported already
            s = "s" if len(missing) > 1 else ""
            self.err("E-missing-arg", f"'{node.name}' needs the argument{s} " + ", ".join(f"{m}=" for m in missing),
                     node.name_span)
        return not missing

    # ---------------------------------------------------------------- values
    def resolve(self, v: ast.Value, define: bool = False):
        """Replace variable references; None (reported) when a name is undefined."""
        if isinstance(v, ast.Tuple):
            items = [self.resolve(i) for i in v.items]
            return None if any(i is None for i in items) else ast.Tuple(tuple(items), v.span)
        if not isinstance(v, ast.Ref):
            return v
        if v.name in self.vars:
            val = self.vars[v.name]
            if v.negate:
                val = _negate(val)
                if val is None:
                    self.err("E-dim", f"'-{v.name}': only numbers can be negated", v.span)
                    return None
            return _at(val, v.span, v.name)
        self.undefined(v)
        return None

    def undefined(self, v: ast.Ref) -> None:
        low = v.name.lower()
        for lit in ("nan", "infinity", "inf"):
            if low.startswith(lit) and _is_unit(v.name[len(lit):]):
                self.err("E-nonfinite", f"'{v.name}' is not a finite value; every value must be a finite number",
                         v.span)
                return
        if v.name in self.prog.broken_names or v.name in getattr(self, "broken", ()):
            return  # its definition already has an error
        self.err("E-undefined", f"unknown name '{v.name}'" + _dym(v.name, list(self.vars)), v.span,
                 *(("define it first with: let NAME = value",) if not self.vars else ()))

    def q(self, a: ast.Arg | None, dim: Dim, *, positive: bool = False, nonneg: bool = False,
          default: float | None = None) -> float | None:
        """A quantity of dimension ``dim`` in SI; None if absent (then ``default``) or bad."""
        if a is None:
            return default
        if id(a) in self._hinted:
            return None  # already reported as a number and unit split by a space
        v = self.resolve(a.value)
        if v is None:
            return None
        label = a.name or (self.stmt.name if self.stmt is not None else "value")
        if not isinstance(v, ast.Quantity):
            kind = "a tuple" if isinstance(v, ast.Tuple) else "a string"
            self.err("E-dim", f"{label} must be {dim.describe()}, not {kind}", v.span)
            return None
        sep = "=" if a.name else " "
        if v.dim != dim:
            notes = ()
            if v.dim == DIMENSIONLESS:
                notes = (f"every physical value carries a unit, e.g. {label}{'=' if a.name else ' '}{_example(dim)}",)
            self.err("E-dim", f"{label}{sep}{v.text} is {v.dim.describe()}, expected {dim.describe()}", v.span, *notes)
            return None
        shown = f"{label}{sep}{v.text}"
        if not math.isfinite(v.value):
            self.err("E-nonfinite", f"{shown} is not a finite value", v.span)
            return None
        if positive and not v.value > 0:
            self.err("E-nonpositive", f"{shown} must be positive", v.span)
            return None
        if nonneg and v.value < 0:
            self.err("E-nonpositive", f"{shown} must not be negative", v.span)
            return None
        return v.value

    def _plain(self, a: ast.Arg, label: str, kind: str) -> ast.Quantity | None:
        """The value of ``a`` when it is a finite plain (unitless) ``kind`` of number, else
        None after reporting why."""
        v = self.resolve(a.value)
        if v is None:
            return None
        if not isinstance(v, ast.Quantity) or v.dim != DIMENSIONLESS:
            got = v.text if isinstance(v, ast.Quantity) else ("a tuple" if isinstance(v, ast.Tuple) else "a string")
            self.err("E-dim", f"{label} must be a plain {kind} without a unit, got {got}", v.span)
            return None
        if not math.isfinite(v.value):
            self.err("E-nonfinite", f"{label}={v.text} is not a finite number", v.span)
            return None
        return v

    def count(self, a: ast.Arg | None, label: str, minimum: int = 1, default: int | None = None) -> int | None:
        if a is None:
            return default
        v = self._plain(a, label, "whole number")
        if v is None:
            return None
        if v.value != math.floor(v.value):
            self.err("E-not-integer", f"{label} must be a whole number, got {v.text}", v.span)
            return None
        n = int(v.value)
        if n < minimum:
            self.err("E-nonpositive", f"{label} must be at least {minimum}, got {v.text}", v.span)
            return None
        return n

    def number(self, a: ast.Arg | None, label: str, default: float | None = None) -> float | None:
        """A plain positive real number (turns, cycles)."""
        if a is None:
            return default
        v = self._plain(a, label, "number")
        if v is None:
            return None
        if not v.value > 0:
            self.err("E-nonpositive", f"{label}={v.text} must be positive", v.span)
            return None
        return v.value

    def pair(self, a: ast.Arg | None, dim: Dim, *, scalar_ok: bool = False, positive: bool = False,
             default=None):
        """``(a, b)`` of dimension ``dim``; a single value means (v, v) when ``scalar_ok``."""
        if a is None:
            return default
        v = self.resolve(a.value)
        if v is None:
            return None
        if isinstance(v, ast.Tuple):
            if len(v.items) != 2:
                self.err("E-dim", f"{a.name} must be a pair (a, b), got {len(v.items)} value{'s' if len(v.items) != 1 else ''}", v.span)
                return None
            out = [self.q(ast.Arg(a.name, i, i.span), dim, positive=positive) for i in v.items]
            return None if None in out else (out[0], out[1])
        if scalar_ok:
            x = self.q(ast.Arg(a.name, v, v.span), dim, positive=positive)
            return None if x is None else (x, x)
        self.err("E-dim", f"{a.name} must be a pair ({_example(dim)}, {_example(dim)})", v.span)
        return None

    def word(self, a: ast.Arg | None, choices, default: str | None = None) -> str | None:
        if a is None:
            return default
        v = a.value
        if isinstance(v, ast.Ref) and not v.negate and v.name in choices:
            return v.name
        text = v.name if isinstance(v, ast.Ref) else getattr(v, "text", getattr(v, "value", "?"))
        self.err("E-bad-value", f"{a.name}={text} is not one of: " + ", ".join(choices)
                 + (_dym(v.name, choices) if isinstance(v, ast.Ref) else ""), v.span)
        return None

    # ---------------------------------------------------------------- checks
    def in_travel(self, i: int, value: float, span: Span, what) -> bool:
        """Is ``value`` within axis ``i``'s range? ``what`` (str or a function giving one)
        prefixes the message."""
        lim = self._ranges[i]
        if lim.min - _EPS_POS <= value <= lim.max + _EPS_POS:
            return True
        if callable(what):
            what = what()
        d = AXIS_DIM[AXES[i]]
        rng = "the vertical range" if i == 2 else ("the travel" if i < 2 else f"the {AXES[i]} range")
        lo_hi = f"{rng} [{fmt(lim.min, d)}, {fmt(lim.max, d)}]"
        shown = fmt_apart(value, lim.max if value > lim.max else lim.min, d)
        if what:
            self.err("E-range", f"{what}{AXES[i]} = {shown}, outside {lo_hi}", span)
        else:
            self.err("E-range", f"{AXES[i]} = {shown} is outside {lo_hi}", span)
        return False

    def rate(self, code: str, value: float, limit: float, dim: Dim, what: str, limit_name: str, span: Span,
             *notes: str) -> bool:
        if value <= limit * (1 + _REL):
            return True
        # both in the unit of the larger, so the two numbers compare at a glance
        big = max(abs(value), abs(limit))
        self.err(code, f"{what} {fmt_apart(value, limit, dim, big)} exceeds {limit_name} {fmt(limit, dim, big)}",
                 span, *notes)
        return False

    # ---------------------------------------------------------------- statements
    def c_limits(self, node: ast.Command) -> None:
        kw = {"speed", "accel", "jerk"} | {f"{a}.{r}" for a in AXES for r in ("vel", "acc", "jerk")}
        aliases = {f"{al}.{r}": f"{ax}.{r}" for al, ax in ALIASES.items() for r in ("vel", "acc", "jerk")}
        b = self.bind(node, kw, aliases=aliases, takes="speed accel jerk, and AXIS.vel AXIS.acc AXIS.jerk "
                      "for AXIS in x y z theta psi phi (or rx ry rz)")
        if not b.kw:
            if not b.unknown:
                self.err("E-missing-arg", "'limits' needs at least one of speed=, accel=, jerk= or AXIS.vel/acc/jerk=",
                         node.name_span)
            return
        slots = {"vel": self.vel, "acc": self.acc, "jerk": self.jerk}
        for name, a in b.kw.items():
            if "." in name:
                axis, kind = name.split(".")
                i = AXES.index(axis)
                dim = _RATE_DIMS[AXIS_DIM[axis]][("vel", "acc", "jerk").index(kind)]
                v = self.q(a, dim, positive=True)
                if v is None:
                    continue
                arr = slots[kind]
                if self._loosens(a, v, arr[i], dim, f"the {axis} {_KIND[kind]} limit"):
                    continue
                arr[i] = v
            else:
                dim = {"speed": SPEED, "accel": ACCEL, "jerk": JERK}[name]
                v = self.q(a, dim, positive=True)
                if v is None:
                    continue
                if name == "speed":
                    if self._loosens(a, v, self.planar, dim, "the planar speed limit"):
                        continue
                    self.planar = v
                    arr = self.vel
                else:
                    arr = self.acc if name == "accel" else self.jerk
                    if self._loosens(a, v, max(arr[0], arr[1]), dim, f"the x/y {_KIND[name]} limit"):
                        continue
                arr[0], arr[1] = min(arr[0], v), min(arr[1], v)
        self.mlimits = self._make_limits()

    def _loosens(self, a: ast.Arg, v: float, cur: float, dim: Dim, what: str) -> bool:
        if v <= cur * (1 + _REL):
            return False
        self.err("E-loosen", f"{a.name}={fmt_apart(v, cur, dim)} would loosen {what} in force ({fmt(cur, dim)}); "
                 "limits can only be tightened", a.span)
        return True

    def c_move(self, node: ast.Command) -> None:
        b = self.bind(node, set(AXES) | {"speed"}, flags={"rel"}, aliases=ALIASES)
        rel = "rel" in b.flags
        axes = [ax for ax in AXES if ax in b.kw]
        if not axes:
            if not b.unknown:
                self.err("E-missing-arg", "'move' needs at least one of x= y= z= theta= psi= phi=", node.name_span)
            return
        new = list(self.pose)
        ok = True
        for ax in axes:
            i = AXES.index(ax)
            v = self.q(b.kw[ax], AXIS_DIM[ax])
            if v is None:
                ok = False
                continue
            new[i] = self.pose[i] + v if rel else v
            what = (lambda a=b.kw[ax], v=v, ax=ax: f"move rel {a.name}={fmt(v, AXIS_DIM[ax])} reaches ") if rel else ""
            ok &= self.in_travel(i, new[i], b.kw[ax].span, what)
        speed = self.q(b.kw.get("speed"), SPEED, positive=True)
        if speed is not None:
            lim, name = self.path_speed_limit()
            ok &= self.rate("E-speed", speed, lim, SPEED, "speed", name, b.kw["speed"].span)
        elif "speed" in b.kw:
            ok = False
        if not ok:
            return
        self.emit(ir.Move(tuple(new), self.mlimits, self.origin(), speed), self._move_time(new, speed))

    def _move_time(self, new, speed) -> float:
        """Lower bound of a move's duration: the slowest axis at its speed limit."""
        t = max(abs(n - p) / v for n, p, v in zip(new, self.pose, self.vel))
        d = math.hypot(new[0] - self.pose[0], new[1] - self.pose[1])
        return max(t, d / (speed or self.planar))

    def c_dwell(self, node: ast.Command) -> None:
        b = self.bind(node, set(), npos=1)
        if not b.pos:
            self.err("E-missing-arg", "'dwell' needs a duration, e.g. dwell 50ms", node.name_span)
            return
        t = self.q(b.pos[0], TIME, positive=True)
        if t is None:
            return
        self.emit(ir.Dwell(t, self.origin()), t)

    def c_spec(self, node: ast.Command) -> None:
        """MA/MSD limits for the exposures from here on: any subset of SPEC_ARGS."""
        b = self.bind(node, set(SPEC_ARGS))
        if not b.kw:
            if not b.unknown:
                self.err("E-missing-arg", "'spec' needs at least one of " + " ".join(f"{k}=" for k in SPEC_ARGS),
                         node.name_span)
            return
        new = {}
        for name, a in b.kw.items():
            v = self.q(a, SPEC_ARGS[name], positive=True)
            if v is not None:
                new[name] = v
        from dataclasses import replace

        self.spec = replace(self.spec, **new)

    def _exposure(self, node: ast.Command, b: _Bound):
        """The exposure a site statement asks for: (_SiteRequest or None, ok)."""
        kw = b.kw
        vals = {"expose": self.q(kw.get("expose"), TIME, positive=True),
                "dwell": self.q(kw.get("dwell"), TIME, positive=True),
                "settle": self.q(kw.get("settle"), LENGTH, positive=True),
                "settle_z": self.q(kw.get("settle_z"), LENGTH, positive=True),
                "hold": self.q(kw.get("hold"), TIME, nonneg=True),
                "timeout": self.q(kw.get("timeout"), TIME, positive=True),
                "focus": self.q(kw.get("focus"), LENGTH),
                "dose": self.q(kw.get("dose"), DOSE, positive=True)}
        ok = all(v is not None for k, v in vals.items() if k in kw)
        if "expose" in kw and "dwell" in kw:
            self.err("E-conflict", "expose= and dwell= exclude each other: expose= waits until the stage is in "
                     "position and then exposes for its time; dwell= holds for a fixed time", kw["dwell"].name_span)
            ok = False
        elif "dwell" in kw and "timeout" in kw:
            self.err("E-conflict", "timeout= applies to expose=; with dwell= the stage holds for exactly the dwell "
                     "and a site not in position within it is a timeout", kw["timeout"].name_span)
            ok = False
        elif "expose" not in kw and "dwell" not in kw:
            for k in ("settle", "settle_z", "hold", "timeout", "focus", "dose"):
                if k in kw:
                    self.err("E-conflict", f"{k}= belongs to an exposure: give expose= (or dwell=) too; "
                             "a site without one is only visited", kw[k].name_span)
                    ok = False
            return None, ok
        if not ok:
            return None, False
        hold = DEFAULT_HOLD_S if vals["hold"] is None else vals["hold"]
        fixed = "dwell" in kw
        duration = vals["dwell"] if fixed else vals["expose"]
        timeout = duration if fixed else (DEFAULT_TIMEOUT_S if vals["timeout"] is None else vals["timeout"])
        if fixed and hold >= duration:
            at = kw.get("hold") or kw["dwell"]
            self.err("E-range", f"hold={fmt(hold, TIME)} is not shorter than dwell={fmt(duration, TIME)}: no part "
                     "of the dwell would be left for the exposure", at.span)
            return None, False
        if not fixed and timeout < hold:
            at = kw.get("timeout") or kw["hold"]
            self.err("E-range", f"timeout={fmt(timeout, TIME)} is shorter than hold={fmt(hold, TIME)}: the stage "
                     "could never be in position for the hold before the timeout", at.span,
                     *(() if "timeout" in kw else (f"the default timeout is {fmt(DEFAULT_TIMEOUT_S, TIME)}",)))
            return None, False
        return _SiteRequest(duration, fixed, vals["settle"], vals["settle_z"], hold, timeout,
                            0.0 if vals["focus"] is None else vals["focus"], vals["dose"],
                            kw.get("focus")), True

    def _expand_sites(self, xy: list[tuple[float, float]], req: "_SiteRequest | None") -> None:
        """A move to each (x, y) with the other axes kept (z at the focus plane), then the
        exposure ``req`` asks for; each site gets the next exposure index."""
        if not self.room_for(len(xy) * (2 if req else 1), f"'{self.stmt.name}' with {len(xy):,} site{'' if len(xy) == 1 else 's'}"):
            return
        focus = req.focus_m if req else 0.0
        z = self.pose[2] - self.focus_offset + focus
        if req and req.focus_arg is not None:
            if not self.in_travel(2, z, req.focus_arg.span, f"focus={fmt(focus, LENGTH)} puts the exposure at "):
                return
        for x, y in xy:
            target = list(self.pose)
            target[0], target[1], target[2] = x, y, z
            org = self.origin(site=self.n_sites)
            self.n_sites += 1
            self.emit(ir.Move(tuple(target), self.mlimits, org), self._move_time(target, None))
            if req:
                self.emit(ir.Expose(req.duration_s, req.fixed, req.window_xy_m, req.window_z_m, req.hold_s,
                                    req.timeout_s, self.spec, org, req.dose_Jm2, focus),
                          req.duration_s + (0.0 if req.fixed else req.hold_s))
            self.focus_offset = focus

    def c_site(self, node: ast.Command) -> None:
        """One exposure site: a move to x, y, then an optional exposure, reported per site by run."""
        b = self.bind(node, {"x", "y"} | SITE_ARGS)
        have = self.require(node, b, ("x", "y"))
        x = self.q(b.kw.get("x"), LENGTH)
        y = self.q(b.kw.get("y"), LENGTH)
        req, ok = self._exposure(node, b)
        if not have or x is None or y is None or not ok:
            return
        if not (self.in_travel(0, x, b.kw["x"].span, "site ") & self.in_travel(1, y, b.kw["y"].span, "site ")):
            return
        self._expand_sites([(x, y)], req)

    def c_grid(self, node: ast.Command) -> None:
        b = self.bind(node, {"cols", "rows", "pitch", "origin", "order"} | SITE_ARGS)
        have = self.require(node, b, ("cols", "rows", "pitch"))
        cols = self.count(b.kw.get("cols"), "cols")
        rows = self.count(b.kw.get("rows"), "rows")
        pitch = self.pair(b.kw.get("pitch"), LENGTH, scalar_ok=True, positive=True)
        origin = self.pair(b.kw.get("origin"), LENGTH, default=(self.pose[0], self.pose[1]))
        order = self.word(b.kw.get("order"), ("raster", "serpentine"), default="raster")
        req, ok = self._exposure(node, b)
        if not have or None in (cols, rows, pitch, origin, order) or not ok:
            return
        n = cols * rows
        if not self.room_for(n * (2 if req else 1), f"a {cols} x {rows} grid"):
            return
        xy = []
        for r in range(rows):
            cs = range(cols - 1, -1, -1) if (order == "serpentine" and r % 2) else range(cols)
            xy.extend((origin[0] + c * pitch[0], origin[1] + r * pitch[1]) for c in cs)
        lim = self.stage.limits
        bad = [(x, y) for x, y in xy if not (lim.x.min - _EPS_POS <= x <= lim.x.max + _EPS_POS
                                             and lim.y.min - _EPS_POS <= y <= lim.y.max + _EPS_POS)]
        if bad:
            xr = f"[{fmt(lim.x.min, LENGTH)}, {fmt(lim.x.max, LENGTH)}]"
            yr = f"[{fmt(lim.y.min, LENGTH)}, {fmt(lim.y.max, LENGTH)}]"
            travel = f"x, y in {xr}" if xr == yr else f"x in {xr}, y in {yr}"
            self.err("E-range", f"{len(bad)} of {n} grid sites are outside the travel {travel}", node.span,
                     f"the grid spans x {fmt(min(p[0] for p in xy), LENGTH)} to {fmt(max(p[0] for p in xy), LENGTH)}, "
                     f"y {fmt(min(p[1] for p in xy), LENGTH)} to {fmt(max(p[1] for p in xy), LENGTH)}")
            return
        self._expand_sites(xy, req)

    def _pattern_speed(self, node, b, radius: float | None, rise: float = 0.0, turns: float | None = None):
        """Planar speed from omega= or speed= (exactly one). Returns (v_xy, v_path) or None."""
        has_o, has_s = "omega" in b.kw, "speed" in b.kw
        if has_o and has_s:
            self.err("E-conflict", f"'{node.name}' takes omega= or speed=, not both", b.kw["speed"].name_span)
            return None
        if not has_o and not has_s:
            self.err("E-missing-arg", f"'{node.name}' needs omega= (angular rate) or speed= (path speed)",
                     node.name_span)
            return None
        if has_o:
            om = self.q(b.kw["omega"], ANG_SPEED, positive=True)
            if om is None or radius is None or turns is None:
                return None
            vxy = om * radius
        else:
            v = self.q(b.kw["speed"], SPEED, positive=True)
            if v is None or radius is None or turns is None:
                return None
            lxy = 2 * math.pi * radius * turns
            vxy = v * lxy / math.hypot(lxy, rise)
        vz = vxy * rise / (2 * math.pi * radius * turns)
        return vxy, math.hypot(vxy, vz)

    def _check_arc(self, node, b, center, radius, turns, start, vxy) -> bool:
        lim, name = self.path_speed_limit()
        ok = True
        arg = b.kw.get("omega") or b.kw.get("speed")
        ok &= self.rate("E-speed", vxy, lim, SPEED, "planar path speed", name, arg.span,
                        *((f"radius {fmt(radius, LENGTH)} x omega gives the speed",) if "omega" in b.kw else ()))
        a_lim, j_lim = min(self.acc[0], self.acc[1]), min(self.jerk[0], self.jerk[1])
        ok = ok and self.rate("E-accel", vxy * vxy / radius, a_lim, ACCEL, "centripetal acceleration",
                              "the x/y acceleration limit", arg.span, "a = v^2/r at the requested speed")
        ok = ok and self.rate("E-jerk", vxy ** 3 / radius ** 2, j_lim, JERK, "jerk of the turning",
                              "the x/y jerk limit", arg.span, "j = v^3/r^2 at the requested speed")
        for i, (lo, hi) in enumerate(_arc_extent(start, turns)):
            for val in (center[i] + radius * lo, center[i] + radius * hi):
                if not self.in_travel(i, val, node.span, f"the {node.name} reaches "):
                    ok = False
                    break
        return ok

    def c_circle(self, node: ast.Command) -> None:
        b = self.bind(node, {"center", "radius", "omega", "speed", "turns", "start"})
        have = self.require(node, b, ("center", "radius"))
        center = self.pair(b.kw.get("center"), LENGTH)
        radius = self.q(b.kw.get("radius"), LENGTH, positive=True)
        turns = self.number(b.kw.get("turns"), "turns", default=1.0)
        start = self.q(b.kw.get("start"), ANGLE, default=0.0)
        sp = self._pattern_speed(node, b, radius, 0.0, turns)
        if not have or None in (center, radius, turns, start, sp):
            return
        vxy, v = sp
        if not self._check_arc(node, b, center, radius, turns, start, vxy):
            return
        self.emit(ir.Circle(center, radius, turns, v, self.mlimits, self.origin(), start, 0.0),
                  2 * math.pi * radius * turns / vxy)

    def c_helix(self, node: ast.Command) -> None:
        b = self.bind(node, {"center", "radius", "omega", "speed", "turns", "start", "rise"})
        have = self.require(node, b, ("center", "radius", "rise"))
        center = self.pair(b.kw.get("center"), LENGTH)
        radius = self.q(b.kw.get("radius"), LENGTH, positive=True)
        turns = self.number(b.kw.get("turns"), "turns", default=1.0)
        start = self.q(b.kw.get("start"), ANGLE, default=0.0)
        rise = self.q(b.kw.get("rise"), LENGTH)
        if rise == 0.0:
            self.err("E-nonpositive", "rise=0 makes a circle: give a non-zero rise or use 'circle'", b.kw["rise"].span)
            rise = None
        sp = self._pattern_speed(node, b, radius, rise or 0.0, turns)
        if not have or None in (center, radius, turns, start, rise, sp):
            return
        vxy, v = sp
        ok = self._check_arc(node, b, center, radius, turns, start, vxy)
        vz = abs(vxy * rise / (2 * math.pi * radius * turns))
        arg = b.kw.get("omega") or b.kw.get("speed")
        ok &= self.rate("E-speed", vz, self.vel[2], SPEED, "vertical speed", "the z speed limit", arg.span)
        z0 = self.pose[2]
        ok &= self.in_travel(2, z0 + rise, b.kw["rise"].span,
                             f"rise={fmt(rise, LENGTH)} from z = {fmt(z0, LENGTH)} reaches ")
        if not ok:
            return
        self.emit(ir.Circle(center, radius, turns, v, self.mlimits, self.origin(), start, rise),
                  2 * math.pi * radius * turns / vxy)

    def c_star(self, node: ast.Command) -> None:
        b = self.bind(node, {"center", "points", "outer", "inner", "speed", "start"})
        have = self.require(node, b, ("center", "points", "outer", "inner", "speed"))
        center = self.pair(b.kw.get("center"), LENGTH)
        points = self.count(b.kw.get("points"), "points", minimum=2)
        outer = self.q(b.kw.get("outer"), LENGTH, positive=True)
        inner = self.q(b.kw.get("inner"), LENGTH, positive=True)
        speed = self.q(b.kw.get("speed"), SPEED, positive=True)
        start = self.q(b.kw.get("start"), ANGLE, default=0.5 * math.pi)
        if not have or None in (center, points, outer, inner, speed, start):
            return
        ok = True
        if points > MAX_STAR_POINTS:
            self.err("E-too-large", f"points={points} is more than {MAX_STAR_POINTS}", b.kw["points"].span)
            return
        if inner >= outer:
            self.err("E-range", f"inner={fmt(inner, LENGTH)} must be smaller than outer={fmt(outer, LENGTH)}",
                     b.kw["inner"].span)
            ok = False
        lim, name = self.path_speed_limit()
        ok &= self.rate("E-speed", speed, lim, SPEED, "path speed", name, b.kw["speed"].span)
        verts = _star_vertices(center, points, outer, inner, start)
        for i in (0, 1):
            for val in (min(p[i] for p in verts), max(p[i] for p in verts)):
                if not self.in_travel(i, val, node.span, "the star reaches "):
                    ok = False
                    break
        if not ok:
            return
        perim = sum(math.dist(verts[k], verts[(k + 1) % len(verts)]) for k in range(len(verts)))
        self.emit(ir.Star(center, points, outer, inner, speed, self.mlimits, self.origin(), start), perim / speed)

    def c_sine(self, node: ast.Command) -> None:
        names = tuple(AXES) + tuple(ALIASES)
        b = self.bind(node, {"axis", "amplitude", "freq", "cycles"})
        have = self.require(node, b, ("axis", "amplitude", "freq"))
        axis = self.word(b.kw.get("axis"), names)
        axis = ALIASES.get(axis, axis)
        amp = self.q(b.kw.get("amplitude"), AXIS_DIM[axis], positive=True) if axis else None
        freq = self.q(b.kw.get("freq"), FREQUENCY, positive=True)
        cycles = self.number(b.kw.get("cycles"), "cycles", default=1.0)
        if not have or None in (axis, amp, freq, cycles):
            return
        i = AXES.index(axis)
        d = AXIS_DIM[axis]
        vd, ad, jd = _RATE_DIMS[d]
        w = 2 * math.pi * freq
        span = b.kw["freq"].span
        vlim = min(self.vel[i], self.planar) if i < 2 else self.vel[i]
        ok = self.rate("E-speed", w * amp, vlim, vd, f"peak {axis} speed", f"the {axis} speed limit", span,
                       "A sin(2 pi f t) peaks at 2 pi f A in speed")
        ok &= self.rate("E-accel", w * w * amp, self.acc[i], ad, f"peak {axis} acceleration",
                        f"the {axis} acceleration limit", span, "A sin(2 pi f t) peaks at (2 pi f)^2 A in acceleration")
        ok &= self.rate("E-jerk", w ** 3 * amp, self.jerk[i], jd, f"peak {axis} jerk",
                        f"the {axis} jerk limit", span, "A sin(2 pi f t) peaks at (2 pi f)^3 A in jerk")
        for val in (self.pose[i] - amp, self.pose[i] + amp):
            if not self.in_travel(i, val, b.kw["amplitude"].span, "the sine reaches "):
                ok = False
                break
        if not ok:
            return
        self.emit(ir.Sine(i, amp, freq, cycles, self.mlimits, self.origin()), cycles / freq)

    def c_sites(self, node: ast.Command) -> None:
        b = self.bind(node, set(SITE_ARGS), npos=1)
        req, ok = self._exposure(node, b)
        if not b.pos:
            self.err("E-missing-arg", "'sites' needs a CSV file name, e.g. sites \"sites.csv\" dwell=20ms",
                     node.name_span)
            return
        f = self.resolve(b.pos[0].value)
        if f is None:
            return
        if not isinstance(f, ast.Str):
            self.err("E-dim", "the site file must be a quoted file name, e.g. \"sites.csv\"", f.span)
            return
        if not ok:
            return
        display = f.value if PurePath(f.value).is_absolute() else str(PurePath(self.prog.file).parent / f.value)
        path = Path(f.value) if PurePath(f.value).is_absolute() else self.base_dir / f.value
        if display not in self.site_cache:
            self.site_cache[display] = read_sites(path, display)
        res = self.site_cache[display]
        if res.text is not None:
            self.sources[display] = res.text
        for d in res.diagnostics:
            span = d.span if d.span is not None else f.span
            self.err(d.code, d.message, span, *d.notes)
        # the rows that did parse are still checked against the travel, so that one pass
        # reports every problem of the file; nothing is expanded when any row is bad
        ok = not res.diagnostics
        for row in res.rows:
            for i, v in ((0, row.x_m), (1, row.y_m)):
                ok &= self.in_travel(i, v, row.span, f"site {row.label()} at ")
        if ok:
            self._expand_sites([(r.x_m, r.y_m) for r in res.rows], req)

    def c_wafer(self, node: ast.Command) -> None:
        b = self.bind(node, {"diameter", "field", "edge", "scribe", "flat", "offset", "order", "wafer_offset", "die",
                             "die_scribe", "partial"}
                      | SITE_ARGS)
        have = self.require(node, b, ("diameter", "field", "edge"))
        dia = self.q(b.kw.get("diameter"), LENGTH, positive=True)
        field = self.pair(b.kw.get("field"), LENGTH, scalar_ok=True, positive=True)
        edge = self.q(b.kw.get("edge"), LENGTH, nonneg=True)
        scribe = self.q(b.kw.get("scribe"), LENGTH, nonneg=True, default=0.0)
        order = self.word(b.kw.get("order"), ("raster", "serpentine", "fastest"), default="serpentine")
        woff = self.pair(b.kw.get("wafer_offset"), LENGTH, default=(0.0, 0.0))
        die = self.pair(b.kw.get("die"), LENGTH, scalar_ok=True, positive=True)
        die_scribe = self.q(b.kw.get("die_scribe"), LENGTH, nonneg=True, default=0.0)
        partial = self.word(b.kw.get("partial"), ("skip", "expose"), default="skip")
        req, ok = self._exposure(node, b)
        flat, notch = self._flat(b.kw.get("flat"))
        offset = self._offset(b.kw.get("offset"))
        if not have or None in (dia, field, edge, scribe, order, woff, flat, offset, die_scribe, partial) or not ok \
                or ("die" in b.kw and die is None):
            return
        if "die_scribe" in b.kw and die is None:
            self.err("E-conflict", "die_scribe= needs die= (the die size inside the field)", b.kw["die_scribe"].name_span)
            return
        if edge >= dia / 2:
            self.err("E-range", f"edge={fmt(edge, LENGTH)} leaves nothing of a {fmt(dia, LENGTH)} wafer "
                     f"(it must be less than half the diameter, {fmt(dia / 2, LENGTH)})", b.kw["edge"].span)
            return
        usable = dia - 2 * edge
        if math.hypot(*field) > usable:
            self.err("E-range", f"a {fmt(field[0], LENGTH)} x {fmt(field[1], LENGTH)} field (diagonal "
                     f"{fmt(math.hypot(*field), LENGTH)}) is larger than the usable wafer diameter {fmt(usable, LENGTH)}",
                     b.kw["field"].span)
            return
        if isinstance(flat, float) and flat >= dia:
            self.err("E-range", f"flat={fmt(flat, LENGTH)} must be shorter than the diameter {fmt(dia, LENGTH)}",
                     b.kw["flat"].span)
            return
        try:
            from maglevctl.grid.layout import GridError, plan_wafer
        except ImportError:
            self.err("E-unavailable", "the 'wafer' statement needs maglevctl.grid.layout, which is not installed",
                     node.name_span)
            return
        try:
            plan = plan_wafer(self.stage, diameter_m=dia, field_m=field, scribe_m=scribe, edge_m=edge, flat=flat,
                              notch=notch, offset=offset, order=order, wafer_offset_m=woff, die_m=die,
                              die_scribe_m=die_scribe, partial=partial)
        except GridError as exc:
            self.err("E-grid", str(exc), node.span)
            return
        if plan.unreachable:
            u = plan.unreachable[0]
            self.err("E-range", f"{len(plan.unreachable)} wafer site{'s are' if len(plan.unreachable) != 1 else ' is'} "
                     "outside the stage travel", node.span,
                     f"e.g. site (col {u.col}, row {u.row}) at x = {fmt(u.x_m, LENGTH)}, y = {fmt(u.y_m, LENGTH)}")
            return
        if not plan.sites:
            self.err("E-grid", "no complete field fits on this wafer", node.span)
            return
        self._expand_sites([(s.x_m, s.y_m) for s in plan.sites], req)

    def _flat(self, a: ast.Arg | None):
        """(flat, notch): flat is 'auto', 'none' or a length in m; (None, None) when bad."""
        if a is None:
            return "auto", False
        v = a.value
        if isinstance(v, ast.Ref) and not v.negate and v.name in ("auto", "none", "notch"):
            return ("none", True) if v.name == "notch" else (v.name, False)
        if isinstance(v, ast.Ref) and v.name not in self.vars:
            self.word(a, ("auto", "none", "notch"))
            return None, None
        x = self.q(a, LENGTH, positive=True)
        return (x, False) if x is not None else (None, None)

    def _offset(self, a: ast.Arg | None):
        words = ("auto", "center", "half", "half-x", "half-y")
        if a is None:
            return "auto"
        v = a.value
        if isinstance(v, ast.Ref) and not v.negate and v.name in words:
            return v.name
        if isinstance(v, ast.Ref) and v.name not in self.vars:
            return self.word(a, words)
        return self.pair(a, LENGTH)


@dataclass(frozen=True, slots=True)
class _SiteRequest:
    """The exposure arguments of one site statement, checked, in SI (see ir.Expose)."""

    duration_s: float
    fixed: bool
    window_xy_m: float | None
    window_z_m: float | None
    hold_s: float
    timeout_s: float
    focus_m: float
    dose_Jm2: float | None
    focus_arg: ast.Arg | None  # where a focus= outside the vertical range is reported


_KIND = {"vel": "speed", "acc": "acceleration", "jerk": "jerk", "accel": "acceleration"}


def _n(k: int) -> str:
    """A count for a message: 1,000,000 or, past 1e12, 1e+30."""
    return f"{k:,}" if k < 10**12 else f"{k:.3g}"


def _dym(word: str, choices) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _order(names):
    return sorted(names, key=lambda n: (n not in AXES, AXES.index(n) if n in AXES else 0, n))


def _is_unit(text: str) -> bool:
    if not text:
        return True
    try:
        parse_unit(text)
    except (UnitError, OverflowError, ValueError):
        return False
    return True


def _example(dim: Dim) -> str:
    return {LENGTH: "10mm", ANGLE: "1mrad", TIME: "50ms", SPEED: "2.5mm/s", ACCEL: "0.5m/s^2", JERK: "20m/s^3",
            ANG_SPEED: "0.5rad/s", FREQUENCY: "5Hz"}.get(dim, "1" + dim.si_unit())


def _negate(v: ast.Value):
    if isinstance(v, ast.Quantity):
        return ast.Quantity(-v.value, v.dim, "-" + v.text, v.span)
    if isinstance(v, ast.Tuple):
        items = [_negate(i) for i in v.items]
        return None if None in items else ast.Tuple(tuple(items), v.span)
    return None


def _at(v: ast.Value, span: Span, name: str) -> ast.Value:
    """A variable's value as seen at its use: errors point at the use and name the variable."""
    if isinstance(v, ast.Quantity):
        return ast.Quantity(v.value, v.dim, f"{name} (= {v.text})", span)
    if isinstance(v, ast.Tuple):
        return ast.Tuple(v.items, span)
    if isinstance(v, ast.Str):
        return ast.Str(v.value, span)
    return v


def _arc_extent(start: float, turns: float):
    """Per axis (cos, sin): (min, max) of the unit circle over angles start .. start + 2 pi turns."""
    end = start + 2 * math.pi * turns
    if turns >= 1:
        return ((-1.0, 1.0), (-1.0, 1.0))
    out = []
    for f, phase in ((math.cos, 0.0), (math.sin, 0.5 * math.pi)):
        vals = [f(start), f(end)]
        k = math.ceil((start - phase) / math.pi)
        while phase + k * math.pi <= end:
            vals.append(f(phase + k * math.pi))
            k += 1
        out.append((min(vals), max(vals)))
    return tuple(out)


def _star_vertices(center, points: int, outer: float, inner: float, start: float):
    n = 2 * points
    return [(center[0] + (outer if k % 2 == 0 else inner) * math.cos(start + math.pi * k / points),
             center[1] + (outer if k % 2 == 0 else inner) * math.sin(start + math.pi * k / points)) for k in range(n)]


__all__ = ["lower", "lower_partial", "MAX_OPS", "MAX_WORK", "MAX_DURATION_S", "fmt", "SiteRow"]
