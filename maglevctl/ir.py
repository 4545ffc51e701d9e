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

import math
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
    """Hold the current pose for ``duration_s`` (a plain ``dwell``: not an exposure)."""

    duration_s: float
    origin: Origin


DEFAULT_WINDOW_M = 50e-9
"""In-position window on x and y when a site gives no ``settle=``: five times the paper's
10 nm rms position noise, so noise alone rarely leaves it (``run --settle`` changes it)."""

DEFAULT_HOLD_S = 1e-3
"""How long the measured error must stay inside the window before the shutter opens: five
control periods at 5 kHz. One sample inside says little while the error still sweeps through
the window; five consecutive ones (1 ms, a sixth of the 150 Hz noise period) keep a single
noise dip from opening the shutter, and cost little against settle times of tens to hundreds
of ms."""

DEFAULT_TIMEOUT_S = 1.0
"""The longest wait for in-position before a site is given up: about 1.6 times what the
paper's feedback-only loop needs after a 10 mm move to enter +-50 nm (0.63 s, docs/model.md),
so a program exposes on the paper's loop without feedforward; a site that has not settled by
then has something wrong with it."""


@dataclass(frozen=True, slots=True)
class ExposureSpec:
    """MA / MSD limits for an exposure (``spec`` statements), per axis group; None: no limit.

    MA is the mean of the error over the exposure (|MA| is compared), MSD its standard
    deviation. ``xy`` applies to x and y each (overlay), ``z`` to z and ``tilt`` to theta and
    psi each (focus), ``rz`` to phi (rotation). Lengths in m, angles in rad.
    """

    ma_xy: float | None = None
    msd_xy: float | None = None
    ma_z: float | None = None
    msd_z: float | None = None
    ma_tilt: float | None = None
    msd_tilt: float | None = None
    ma_rz: float | None = None
    msd_rz: float | None = None

    GROUPS = {"xy": (0, 1), "z": (2,), "tilt": (3, 4), "rz": (5,)}

    def per_axis(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """((6,) MA limits, (6,) MSD limits) in AXES order; inf where no limit is set."""
        ma, msd = [math.inf] * 6, [math.inf] * 6
        for g, axes in self.GROUPS.items():
            a, s = getattr(self, f"ma_{g}"), getattr(self, f"msd_{g}")
            for i in axes:
                ma[i] = math.inf if a is None else a
                msd[i] = math.inf if s is None else s
        return tuple(ma), tuple(msd)

    @property
    def empty(self) -> bool:
        return all(getattr(self, f) is None for f in self.__dataclass_fields__)


@dataclass(frozen=True, slots=True)
class Expose:
    """The exposure at a site, after the site's move (issue 9's step-and-repeat semantics).

    ``fixed`` False (``expose=``): wait until the stage is in position (the measured error
    inside the window on x, y, and on z with ``window_z_m``, for ``hold_s``), at most
    ``timeout_s``; then hold the pose with the shutter open for ``duration_s``. A site that
    does not settle within the timeout is not exposed, and the program moves on.
    ``fixed`` True (``dwell=``): hold the pose for exactly ``duration_s``; the shutter opens
    when the stage is in position within it and closes at its end (never in position: not
    exposed). ``window_xy_m`` None: the run's default window (DEFAULT_WINDOW_M). ``dose_Jm2``
    is reported only; ``focus_m`` is the z offset the site's move applied (reported).
    """

    duration_s: float
    fixed: bool
    window_xy_m: float | None
    window_z_m: float | None
    hold_s: float
    timeout_s: float
    spec: ExposureSpec
    origin: Origin
    dose_Jm2: float | None = None
    focus_m: float = 0.0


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


Op = Union[Move, Dwell, Expose, Circle, Star, Sine]


@dataclass(frozen=True, slots=True)
class MotionProgram:
    ops: tuple[Op, ...]
    start_pose: Pose  # the stage's home pose: a program starts there at rest
    statements: tuple[Statement, ...] = ()
    sources: dict[str, str] = field(default_factory=dict)  # file name -> text, for diagnostics
    diagnostics: tuple[Diagnostic, ...] = ()  # warnings of the front end (errors are raised instead)

    def statement(self, origin: Origin) -> Statement:
        return self.statements[origin.stmt]


OpKind = Literal["move", "dwell", "expose", "circle", "star", "sine"]


def start_pose(op: Op, current: Pose) -> Pose:
    """Where ``op`` begins when the stage stands at ``current``: the approach target.

    A pattern keeps every axis it does not drive at its current value.
    """
    p = list(current)
    if isinstance(op, Move):
        return tuple(current)  # type: ignore[return-value]
    if isinstance(op, (Dwell, Expose, Sine)):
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
    if isinstance(op, Move):
        return op.target
    if isinstance(op, (Dwell, Expose, Star)):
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
