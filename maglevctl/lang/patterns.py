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
from maglevctl.units import ACCEL, ANG_SPEED, ANGLE, FREQUENCY, JERK, LENGTH, SPEED, TIME, fmt

MAX_STAR_POINTS = 1_000

MIN_SIZE_M = 1e-12
"""Smallest radius, star tip or notch, or sine amplitude (1 pm): the planner takes a pose change
under 1e-15 m for none (plan.ptp.TINY), and a pattern a thousand times that still has distinct
points; below it the rates v^2/r, v^3/r^2 leave the range of floats."""

ANGLE_RESOLUTION_M = 1e-9
"""How far (1 nm) one float step of a start angle may move a pattern's points at its radius.
An angle is reduced modulo 2 pi before use, exactly on the float (math.remainder); the float
2 pi's own error adds at most a third of a float step, so the points lie within about 1 nm
of where the written angle puts them. A larger angle is refused: at start=1e15rad one float
step is 0.125 rad (125 um at 1 mm)."""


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


def big_enough(cx: Lowering, args: Args, name: str) -> bool:
    """Is the size ``name`` at least MIN_SIZE_M? E-range at it otherwise."""
    v = args[name]
    if v is None or v >= MIN_SIZE_M:
        return True
    cx.err("E-range", f"{name}={_tiny(v, LENGTH)} is below the smallest pattern size {_tiny(MIN_SIZE_M, LENGTH)} (1 pm)",
           args.span(name), "the planner takes motion under 1e-15 m for none")
    return False


def start_angle(cx: Lowering, args: Args, reach: float, what: str) -> float | None:
    """``start=`` reduced to [-pi, pi], or None (E-range) when one float step of it moves the
    pattern's points (``reach`` m from the centre) by more than ANGLE_RESOLUTION_M."""
    start = args["start"]
    step = math.ulp(start) * reach
    if step <= ANGLE_RESOLUTION_M:
        return math.remainder(start, 2 * math.pi)
    # the largest |start| whose float step is within the resolution at this reach
    top = 2.0 ** (52 + math.floor(math.log2(ANGLE_RESOLUTION_M / reach)) + 1)
    cx.err("E-range", f"start={fmt(start, ANGLE, 6)} cannot be an angle of this {what}: one float step of it is "
           f"{fmt(math.ulp(start), ANGLE, 3)}, {fmt(step, LENGTH, 3)} at {fmt(reach, LENGTH)} from the centre, "
           f"past the {fmt(ANGLE_RESOLUTION_M, LENGTH)} resolution", args.span("start"),
           f"|start| must be below {top:.4g} rad here; give the angle reduced modulo 2 pi")
    return None


def _check_arc(cx: Lowering, node: ast.Command, args: Args, vxy: float) -> float | None:
    """The arc's rates and extent against the limits in force; its start angle reduced, or None."""
    center, radius, turns = args["center"], args["radius"], args["turns"]
    if not big_enough(cx, args, "radius"):
        return None
    start = start_angle(cx, args, radius, node.name)
    lim, name = path_speed_limit(cx)
    span = args.span("omega" if "omega" in args.given else "speed")
    ok = rate(cx, "E-speed", vxy, lim, SPEED, "planar path speed", name, span,
              *((f"radius {fmt(radius, LENGTH)} x omega gives the speed",) if "omega" in args.given else ()))
    a_lim, j_lim = min(cx.acc[0], cx.acc[1]), min(cx.jerk[0], cx.jerk[1])
    w = vxy / radius  # products, not powers: no OverflowError, an overflow is inf and fails
    ok = ok and rate(cx, "E-accel", vxy * w, a_lim, ACCEL, "centripetal acceleration",
                     "the x/y acceleration limit", span, "a = v^2/r at the requested speed")
    ok = ok and rate(cx, "E-jerk", vxy * w * w, j_lim, JERK, "jerk of the turning",
                     "the x/y jerk limit", span, "j = v^3/r^2 at the requested speed")
    if start is None:
        return None
    for i, (lo, hi) in enumerate(_arc_extent(start, turns)):
        for val in (center[i] + radius * lo, center[i] + radius * hi):
            if not in_travel(cx, i, val, node.span, f"the {node.name} reaches "):
                ok = False
                break
    return start if ok else None


def lower_circle(cx: Lowering, node: ast.Command, args: Args) -> None:
    if not args.ok:
        return
    vxy, v = _speeds(args, 0.0)
    start = _check_arc(cx, node, args, vxy)
    if start is None:
        return
    emit(cx, ir.Circle(args["center"], args["radius"], args["turns"], v, cx.mlimits, cx.origin(), start, 0.0),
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
    start = _check_arc(cx, node, args, vxy)
    ok = start is not None
    vz = abs(vxy * rise / (2 * math.pi * radius * turns))
    span = args.span("omega" if "omega" in args.given else "speed")
    ok &= rate(cx, "E-speed", vz, cx.vel[2], SPEED, "vertical speed", "the z speed limit", span)
    z0 = cx.pose[2]
    ok &= in_travel(cx, 2, z0 + rise, args.span("rise"),
                    f"rise={fmt(rise, LENGTH)} from z = {fmt(z0, LENGTH)} reaches ")
    if not ok:
        return
    emit(cx, ir.Circle(args["center"], radius, turns, v, cx.mlimits, cx.origin(), start, rise),
         2 * math.pi * radius * turns / vxy)


def lower_star(cx: Lowering, node: ast.Command, args: Args) -> None:
    if not args.ok:
        return
    center, points, outer, inner, speed = (args[k] for k in ("center", "points", "outer", "inner", "speed"))
    if points > MAX_STAR_POINTS:
        cx.err("E-too-large", f"points={points} is more than {MAX_STAR_POINTS}", args.span("points"))
        return
    ok = big_enough(cx, args, "outer") & big_enough(cx, args, "inner")
    if inner >= outer:
        cx.err("E-range", f"inner={fmt(inner, LENGTH)} must be smaller than outer={fmt(outer, LENGTH)}",
               args.span("inner"))
        ok = False
    lim, name = path_speed_limit(cx)
    ok &= rate(cx, "E-speed", speed, lim, SPEED, "path speed", name, args.span("speed"))
    start = start_angle(cx, args, max(outer, inner), "star")
    if start is None:
        return
    verts = _star_vertices(center, points, outer, inner, start)
    for i in (0, 1):
        for val in (min(p[i] for p in verts), max(p[i] for p in verts)):
            if not in_travel(cx, i, val, node.span, "the star reaches "):
                ok = False
                break
    if not ok:
        return
    perim = sum(math.dist(verts[k], verts[(k + 1) % len(verts)]) for k in range(len(verts)))
    emit(cx, ir.Star(center, points, outer, inner, speed, cx.mlimits, cx.origin(), start), perim / speed)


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
    ok &= rate(cx, "E-jerk", w * w * w * amp, cx.jerk[i], jd, f"peak {axis} jerk",
               f"the {axis} jerk limit", span, "A sin(2 pi f t) peaks at (2 pi f)^3 A in jerk")
    ok &= _sampled(cx, args, freq, cycles)
    for val in (cx.pose[i] - amp, cx.pose[i] + amp):
        if not in_travel(cx, i, val, args.span("amplitude"), "the sine reaches "):
            ok = False
            break
    if not ok:
        return
    emit(cx, ir.Sine(i, amp, freq, cycles, cx.mlimits, cx.origin()), cycles / freq)


def _sampled(cx: Lowering, args: Args, freq: float, cycles: float) -> bool:
    """Can the 5 kHz stream carry the wave? At most the Nyquist frequency, at least one sample
    period long (a shorter wave's envelope has no finite rates: cycles=1e-300 gave NaN)."""
    T = cx.stage.sample_period_s
    if freq > 0.5 / T:
        cx.err("E-range", f"freq={fmt(freq, FREQUENCY)} is above {fmt(0.5 / T, FREQUENCY)}, the Nyquist frequency "
               f"of the {fmt(1 / T, FREQUENCY)} setpoint stream", args.span("freq"))
        return False
    if cycles / freq < T:
        cx.err("E-range", f"cycles={cycles:.6g} at {fmt(freq, FREQUENCY)} lasts {_tiny(cycles / freq, TIME)}, "
               f"less than one sample period ({fmt(T, TIME)})", args.span("cycles" if "cycles" in args.given else "freq"))
        return False
    return True


def _tiny(v: float, dim) -> str:
    """fmt, or plain SI below the nano prefix ('1e-300 m', not '1e-291 nm')."""
    return fmt(v, dim) if abs(v) >= 1e-9 else f"{v:.4g} {dim.si_unit()}"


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
