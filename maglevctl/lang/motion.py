"""The statements ``limits``, ``move`` and ``dwell``: their schemas and handlers."""

from __future__ import annotations

from maglevctl import ir
from maglevctl.lang import ast
from maglevctl.lang.bind import Args
from maglevctl.lang.caps import emit
from maglevctl.lang.checks import ALIASES, AXIS_DIM, RATE_DIMS, REL, in_travel, move_time, path_speed_limit, rate
from maglevctl.lang.context import Lowering
from maglevctl.lang.schema import Schema, quantity
from maglevctl.stage.description import AXES
from maglevctl.units import ACCEL, JERK, SPEED, TIME, Dim, fmt, fmt_apart

_KINDS = ("vel", "acc", "jerk")
_KIND = {"vel": "speed", "acc": "acceleration", "jerk": "jerk", "accel": "acceleration"}
_XY = {"speed": SPEED, "accel": ACCEL, "jerk": JERK}

LIMITS = Schema(
    params=tuple(quantity(n, d, positive=True) for n, d in _XY.items())
    + tuple(quantity(f"{a}.{k}", RATE_DIMS[AXIS_DIM[a]][_KINDS.index(k)], positive=True) for a in AXES for k in _KINDS),
    aliases={f"{al}.{k}": f"{ax}.{k}" for al, ax in ALIASES.items() for k in _KINDS},
    at_least_one=(None, "'limits' needs at least one of speed=, accel=, jerk= or AXIS.vel/acc/jerk="),
    takes="speed accel jerk, and AXIS.vel AXIS.acc AXIS.jerk for AXIS in x y z theta psi phi (or rx ry rz)",
)

MOVE = Schema(
    params=tuple(quantity(a, AXIS_DIM[a]) for a in AXES) + (quantity("speed", SPEED, positive=True),),
    flags=frozenset({"rel"}),
    aliases=ALIASES,
    at_least_one=(AXES, "'move' needs at least one of x= y= z= theta= psi= phi="),
)

DWELL = Schema(positional=quantity("duration", TIME, positive=True),
               missing="'dwell' needs a duration, e.g. dwell 50ms")


def lower_limits(cx: Lowering, node: ast.Command, args: Args) -> None:
    """Tighten the limits in force, in the order the arguments are written; never loosen."""
    if not args.given:
        return
    slots = {"vel": cx.vel, "acc": cx.acc, "jerk": cx.jerk}
    for name, a in args.given.items():
        v = args[name]
        if v is None:
            continue
        if "." in name:
            axis, kind = name.split(".")
            i = AXES.index(axis)
            dim = RATE_DIMS[AXIS_DIM[axis]][_KINDS.index(kind)]
            arr = slots[kind]
            if _loosens(cx, a, v, arr[i], dim, f"the {axis} {_KIND[kind]} limit"):
                continue
            arr[i] = v
        else:
            dim = _XY[name]
            if name == "speed":
                if _loosens(cx, a, v, cx.planar, dim, "the planar speed limit"):
                    continue
                cx.planar = v
                arr = cx.vel
            else:
                arr = cx.acc if name == "accel" else cx.jerk
                if _loosens(cx, a, v, max(arr[0], arr[1]), dim, f"the x/y {_KIND[name]} limit"):
                    continue
            arr[0], arr[1] = min(arr[0], v), min(arr[1], v)
    cx.mlimits = cx.make_limits()


def _loosens(cx: Lowering, a: ast.Arg, v: float, cur: float, dim: Dim, what: str) -> bool:
    if v <= cur * (1 + REL):
        return False
    cx.err("E-loosen", f"{a.name}={fmt_apart(v, cur, dim)} would loosen {what} in force ({fmt(cur, dim)}); "
           "limits can only be tightened", a.span)
    return True


def lower_move(cx: Lowering, node: ast.Command, args: Args) -> None:
    """A straight move to absolute (or, with ``rel``, relative) axis values; the others stay."""
    if not args.given.keys() & set(AXES):
        return
    rel = "rel" in args.flags
    new = list(cx.pose)
    ok = True
    for ax in AXES:
        if ax not in args.given:
            continue
        i = AXES.index(ax)
        v = args[ax]
        if v is None:
            ok = False
            continue
        a = args.given[ax]
        new[i] = cx.pose[i] + v if rel else v
        what = (lambda a=a, v=v, ax=ax: f"move rel {a.name}={fmt(v, AXIS_DIM[ax])} reaches ") if rel else ""
        ok &= in_travel(cx, i, new[i], a.span, what)
    speed = args["speed"]
    if speed is not None:
        lim, name = path_speed_limit(cx)
        ok &= rate(cx, "E-speed", speed, lim, SPEED, "speed", name, args.span("speed"))
    elif "speed" in args.given:
        ok = False
    if not ok:
        return
    emit(cx, ir.Move(tuple(new), cx.mlimits, cx.origin(), speed), move_time(cx, new, speed))


def lower_dwell(cx: Lowering, node: ast.Command, args: Args) -> None:
    t = args["duration"]
    if t is None:
        return
    emit(cx, ir.Dwell(t, cx.origin()), t)
