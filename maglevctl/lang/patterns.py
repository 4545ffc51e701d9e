"""The patterns ``circle``, ``helix``, ``star`` and ``sine``: their schemas and handlers.

Each checks what the pattern implies on its own (path speed, centripetal acceleration and
jerk, peak rates of a sine, the extent against the travel) before it emits one op.
"""

from __future__ import annotations

import math

from maglevctl import ir
from maglevctl.lang import ast
from maglevctl.lang.bind import Args
from maglevctl.lang.caps import emit
from maglevctl.lang.checks import ALIASES, AXIS_DIM, RATE_DIMS, in_travel, path_speed_limit, rate
from maglevctl.lang.context import Lowering
from maglevctl.lang.schema import Schema, count, dependent, number, pair, quantity, word
from maglevctl.stage.description import AXES
from maglevctl.units import ACCEL, ANG_SPEED, ANGLE, FREQUENCY, JERK, LENGTH, SPEED, fmt

MAX_STAR_POINTS = 1_000


def _arc_params(name: str, rise: bool) -> Schema:
    params = (pair("center", LENGTH), quantity("radius", LENGTH, positive=True), number("turns", default=1.0),
              quantity("start", ANGLE, default=0.0)) + ((quantity("rise", LENGTH),) if rise else ()) + (
              quantity("omega", ANG_SPEED, positive=True), quantity("speed", SPEED, positive=True))
    return Schema(params=params, required=("center", "radius") + (("rise",) if rise else ()),
                  one_of=(("omega", "speed"), f"'{name}' needs omega= (angular rate) or speed= (path speed)"))


CIRCLE = _arc_params("circle", rise=False)
HELIX = _arc_params("helix", rise=True)
STAR = Schema(params=(pair("center", LENGTH), count("points", minimum=2), quantity("outer", LENGTH, positive=True),
                      quantity("inner", LENGTH, positive=True), quantity("speed", SPEED, positive=True),
                      quantity("start", ANGLE, default=0.5 * math.pi)),
              required=("center", "points", "outer", "inner", "speed"))
SINE = Schema(params=(word("axis", tuple(AXES) + tuple(ALIASES)),
                      dependent("amplitude", lambda v: _axis_dim(v.get("axis")), positive=True),
                      quantity("freq", FREQUENCY, positive=True), number("cycles", default=1.0)),
              required=("axis", "amplitude", "freq"))


def _axis_dim(axis: str | None):
    return AXIS_DIM[ALIASES.get(axis, axis)] if axis else None


def _speeds(args: Args, rise: float) -> tuple[float, float]:
    """(planar speed, path speed) in m/s from omega= or speed= (3-D along a helix)."""
    radius, turns = args["radius"], args["turns"]
    if args["omega"] is not None:
        vxy = args["omega"] * radius
    else:
        lxy = 2 * math.pi * radius * turns
        vxy = args["speed"] * lxy / math.hypot(lxy, rise)
    vz = vxy * rise / (2 * math.pi * radius * turns)
    return vxy, math.hypot(vxy, vz)


def _check_arc(cx: Lowering, node: ast.Command, args: Args, vxy: float) -> bool:
    center, radius, turns, start = args["center"], args["radius"], args["turns"], args["start"]
    lim, name = path_speed_limit(cx)
    span = args.span("omega" if "omega" in args.given else "speed")
    ok = rate(cx, "E-speed", vxy, lim, SPEED, "planar path speed", name, span,
              *((f"radius {fmt(radius, LENGTH)} x omega gives the speed",) if "omega" in args.given else ()))
    a_lim, j_lim = min(cx.acc[0], cx.acc[1]), min(cx.jerk[0], cx.jerk[1])
    ok = ok and rate(cx, "E-accel", vxy * vxy / radius, a_lim, ACCEL, "centripetal acceleration",
                     "the x/y acceleration limit", span, "a = v^2/r at the requested speed")
    ok = ok and rate(cx, "E-jerk", vxy ** 3 / radius ** 2, j_lim, JERK, "jerk of the turning",
                     "the x/y jerk limit", span, "j = v^3/r^2 at the requested speed")
    for i, (lo, hi) in enumerate(_arc_extent(start, turns)):
        for val in (center[i] + radius * lo, center[i] + radius * hi):
            if not in_travel(cx, i, val, node.span, f"the {node.name} reaches "):
                ok = False
                break
    return ok


def lower_circle(cx: Lowering, node: ast.Command, args: Args) -> None:
    if not args.ok:
        return
    vxy, v = _speeds(args, 0.0)
    if not _check_arc(cx, node, args, vxy):
        return
    emit(cx, ir.Circle(args["center"], args["radius"], args["turns"], v, cx.mlimits, cx.origin(), args["start"], 0.0),
         2 * math.pi * args["radius"] * args["turns"] / vxy)


def lower_helix(cx: Lowering, node: ast.Command, args: Args) -> None:
    rise = args["rise"]
    if rise == 0.0:
        cx.err("E-nonpositive", "rise=0 makes a circle: give a non-zero rise or use 'circle'", args.span("rise"))
        return
    if not args.ok:
        return
    radius, turns = args["radius"], args["turns"]
    vxy, v = _speeds(args, rise)
    ok = _check_arc(cx, node, args, vxy)
    vz = abs(vxy * rise / (2 * math.pi * radius * turns))
    span = args.span("omega" if "omega" in args.given else "speed")
    ok &= rate(cx, "E-speed", vz, cx.vel[2], SPEED, "vertical speed", "the z speed limit", span)
    z0 = cx.pose[2]
    ok &= in_travel(cx, 2, z0 + rise, args.span("rise"),
                    f"rise={fmt(rise, LENGTH)} from z = {fmt(z0, LENGTH)} reaches ")
    if not ok:
        return
    emit(cx, ir.Circle(args["center"], radius, turns, v, cx.mlimits, cx.origin(), args["start"], rise),
         2 * math.pi * radius * turns / vxy)


def lower_star(cx: Lowering, node: ast.Command, args: Args) -> None:
    if not args.ok:
        return
    center, points, outer, inner, speed = (args[k] for k in ("center", "points", "outer", "inner", "speed"))
    if points > MAX_STAR_POINTS:
        cx.err("E-too-large", f"points={points} is more than {MAX_STAR_POINTS}", args.span("points"))
        return
    ok = True
    if inner >= outer:
        cx.err("E-range", f"inner={fmt(inner, LENGTH)} must be smaller than outer={fmt(outer, LENGTH)}",
               args.span("inner"))
        ok = False
    lim, name = path_speed_limit(cx)
    ok &= rate(cx, "E-speed", speed, lim, SPEED, "path speed", name, args.span("speed"))
    verts = _star_vertices(center, points, outer, inner, args["start"])
    for i in (0, 1):
        for val in (min(p[i] for p in verts), max(p[i] for p in verts)):
            if not in_travel(cx, i, val, node.span, "the star reaches "):
                ok = False
                break
    if not ok:
        return
    perim = sum(math.dist(verts[k], verts[(k + 1) % len(verts)]) for k in range(len(verts)))
    emit(cx, ir.Star(center, points, outer, inner, speed, cx.mlimits, cx.origin(), args["start"]), perim / speed)


def lower_sine(cx: Lowering, node: ast.Command, args: Args) -> None:
    if not args.ok:
        return
    axis = ALIASES.get(args["axis"], args["axis"])
    amp, freq, cycles = args["amplitude"], args["freq"], args["cycles"]
    i = AXES.index(axis)
    vd, ad, jd = RATE_DIMS[AXIS_DIM[axis]]
    w = 2 * math.pi * freq
    span = args.span("freq")
    vlim = min(cx.vel[i], cx.planar) if i < 2 else cx.vel[i]
    ok = rate(cx, "E-speed", w * amp, vlim, vd, f"peak {axis} speed", f"the {axis} speed limit", span,
              "A sin(2 pi f t) peaks at 2 pi f A in speed")
    ok &= rate(cx, "E-accel", w * w * amp, cx.acc[i], ad, f"peak {axis} acceleration",
               f"the {axis} acceleration limit", span, "A sin(2 pi f t) peaks at (2 pi f)^2 A in acceleration")
    ok &= rate(cx, "E-jerk", w ** 3 * amp, cx.jerk[i], jd, f"peak {axis} jerk",
               f"the {axis} jerk limit", span, "A sin(2 pi f t) peaks at (2 pi f)^3 A in jerk")
    for val in (cx.pose[i] - amp, cx.pose[i] + amp):
        if not in_travel(cx, i, val, args.span("amplitude"), "the sine reaches "):
            ok = False
            break
    if not ok:
        return
    emit(cx, ir.Sine(i, amp, freq, cycles, cx.mlimits, cx.origin()), cycles / freq)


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
