"""Motion IR: what the language lowers to and the planner consumes. SI units throughout.

The lowering (``maglevctl.lang.lower``) resolves variables, units, ``rel`` moves, ``repeat``
blocks and site patterns, so every op here is absolute and self-contained:

* poses are (6,) tuples in AXES order (m, m, m, rad, rad, rad);
* each op carries the :class:`MotionLimits` in force at its statement (the stage limits,
  tightened by ``limits`` statements) and an :class:`Origin` naming the statement, the
  repeat iteration and the site index that produced it.

The planner (``maglevctl.plan``) turns a :class:`MotionProgram` into a piecewise trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Union

from maglevctl.diagnostics import Diagnostic, Span

Pose = tuple[float, float, float, float, float, float]


@dataclass(frozen=True, slots=True)
class Statement:
    """One source statement, for reports: index into MotionProgram.statements."""

    span: Span
    text: str  # the source line, stripped


@dataclass(frozen=True, slots=True)
class Origin:
    stmt: int  # index into MotionProgram.statements
    iteration: int = -1  # innermost repeat iteration (0-based), -1 outside any repeat
    site: int = -1  # exposure-site index (grid, wafer, sites), -1 otherwise


@dataclass(frozen=True, slots=True)
class MotionLimits:
    """Limits in force for one op. vel/acc/jerk are per axis, (6,) in AXES order."""

    planar_speed_mps: float
    vel: Pose
    acc: Pose
    jerk: Pose


@dataclass(frozen=True, slots=True)
class Move:
    """Straight-line, phase-synchronised, rest-to-rest move to an absolute pose."""

    target: Pose
    limits: MotionLimits
    origin: Origin
    speed_mps: float | None = None  # a requested planar speed cap (e.g. a star edge), else limits


@dataclass(frozen=True, slots=True)
class Dwell:
    """Hold the current pose. ``settle_m`` is a requested settle window for run reports."""

    duration_s: float
    origin: Origin
    settle_m: float | None = None


@dataclass(frozen=True, slots=True)
class Circle:
    """Circle in the xy plane, counter-clockwise, starting at angle ``start_rad`` from +x.

    Helix when ``rise_m`` != 0: z climbs ``rise_m`` in total over the turns.
    """

    center: tuple[float, float]
    radius_m: float
    turns: float
    speed_mps: float  # requested path speed (|v| along the path, 3-D for a helix)
    limits: MotionLimits
    origin: Origin
    start_rad: float = 0.0
    rise_m: float = 0.0


@dataclass(frozen=True, slots=True)
class Star:
    """Star polygon with ``points`` tips on radius outer_m and notches on inner_m.

    Vertex 0 is the first tip at angle ``start_rad`` from +x; the path runs counter-
    clockwise through 2*points vertices and closes on vertex 0.
    """

    center: tuple[float, float]
    points: int
    outer_m: float
    inner_m: float
    speed_mps: float
    limits: MotionLimits
    origin: Origin
    start_rad: float = 0.5 * 3.141592653589793


@dataclass(frozen=True, slots=True)
class Sine:
    """Sinusoid of one axis about the current pose: amplitude*sin(2 pi f t) for ``cycles``."""

    axis: int  # index into AXES
    amplitude: float  # m or rad
    freq_hz: float
    cycles: float
    limits: MotionLimits
    origin: Origin


Op = Union[Move, Dwell, Circle, Star, Sine]


@dataclass(frozen=True, slots=True)
class MotionProgram:
    ops: tuple[Op, ...]
    start_pose: Pose  # the stage's home pose: a program starts there at rest
    statements: tuple[Statement, ...] = ()
    sources: dict[str, str] = field(default_factory=dict)  # file name -> text, for diagnostics
    diagnostics: tuple[Diagnostic, ...] = ()  # warnings of the front end (errors are raised instead)

    def statement(self, origin: Origin) -> Statement:
        return self.statements[origin.stmt]


OpKind = Literal["move", "dwell", "circle", "star", "sine"]


def start_pose(op: Op, current: Pose) -> Pose:
    """Where ``op`` begins when the stage stands at ``current``: the approach target.

    A pattern keeps every axis it does not drive at its current value.
    """
    import math

    p = list(current)
    if isinstance(op, Move):
        return tuple(current)  # type: ignore[return-value]
    if isinstance(op, Dwell) or isinstance(op, Sine):
        return tuple(current)  # type: ignore[return-value]
    if isinstance(op, Circle):
        p[0] = op.center[0] + op.radius_m * math.cos(op.start_rad)
        p[1] = op.center[1] + op.radius_m * math.sin(op.start_rad)
    elif isinstance(op, Star):
        p[0] = op.center[0] + op.outer_m * math.cos(op.start_rad)
        p[1] = op.center[1] + op.outer_m * math.sin(op.start_rad)
    return tuple(p)  # type: ignore[return-value]


def end_pose(op: Op, current: Pose) -> Pose:
    """Where ``op`` leaves the stage when it starts from ``current`` (approach included)."""
    import math

    if isinstance(op, Move):
        return op.target
    if isinstance(op, Dwell) or isinstance(op, Star):
        return start_pose(op, current)
    p = list(start_pose(op, current))
    if isinstance(op, Circle):
        a = op.start_rad + 2.0 * math.pi * op.turns
        p[0] = op.center[0] + op.radius_m * math.cos(a)
        p[1] = op.center[1] + op.radius_m * math.sin(a)
        p[2] += op.rise_m
    elif isinstance(op, Sine):
        p[op.axis] += op.amplitude * math.sin(2.0 * math.pi * op.cycles)
    return tuple(p)  # type: ignore[return-value]
