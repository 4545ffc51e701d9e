"""The checks a statement makes against the stage: travel per axis, and rates against the limits in force.

Each check records an E-range or rate diagnostic naming the value and the limit, both in the
same unit, and returns whether the value passes. Round-off is allowed: _EPS_POS at a travel
limit, a relative _REL on rate limits.
"""

from __future__ import annotations

import math

from maglevctl.diagnostics import Span
from maglevctl.lang.context import Lowering
from maglevctl.stage.description import AXES
from maglevctl.units import ACCEL, ANG_ACCEL, ANG_JERK, ANG_SPEED, ANGLE, JERK, LENGTH, SPEED, Dim, fmt, fmt_apart

ALIASES = {"rx": "theta", "ry": "psi", "rz": "phi"}
AXIS_DIM = {"x": LENGTH, "y": LENGTH, "z": LENGTH, "theta": ANGLE, "psi": ANGLE, "phi": ANGLE}
RATE_DIMS = {LENGTH: (SPEED, ACCEL, JERK), ANGLE: (ANG_SPEED, ANG_ACCEL, ANG_JERK)}
"""(speed, acceleration, jerk) dimensions of an axis of each position dimension."""

EPS_POS = 1e-12  # m or rad: float round-off allowed at a travel limit
REL = 1e-9  # relative slack on rate limits


def in_travel(cx: Lowering, i: int, value: float, span: Span, what) -> bool:
    """Is ``value`` within axis ``i``'s range? ``what`` (str or a function giving one)
    prefixes the message."""
    lim = cx.ranges[i]
    if lim.min - EPS_POS <= value <= lim.max + EPS_POS:
        return True
    if callable(what):
        what = what()
    d = AXIS_DIM[AXES[i]]
    rng = "the vertical range" if i == 2 else ("the travel" if i < 2 else f"the {AXES[i]} range")
    lo_hi = f"{rng} [{fmt(lim.min, d)}, {fmt(lim.max, d)}]"
    shown = fmt_apart(value, lim.max if value > lim.max else lim.min, d)
    if what:
        cx.err("E-range", f"{what}{AXES[i]} = {shown}, outside {lo_hi}", span)
    else:
        cx.err("E-range", f"{AXES[i]} = {shown} is outside {lo_hi}", span)
    return False


def rate(cx: Lowering, code: str, value: float, limit: float, dim: Dim, what: str, limit_name: str, span: Span,
         *notes: str) -> bool:
    """Is ``value`` within ``limit``? Both are printed in the unit of the larger."""
    if value <= limit * (1 + REL):
        return True
    big = max(abs(value), abs(limit))
    cx.err(code, f"{what} {fmt_apart(value, limit, dim, scale=big)} exceeds {limit_name} {fmt(limit, dim, scale=big)}",
           span, *notes)
    return False


def path_speed_limit(cx: Lowering) -> tuple[float, str]:
    """The planar path speed in force (m/s) and the name of the limit that sets it."""
    lim = min(cx.planar, cx.vel[0], cx.vel[1])
    return lim, ("the planar speed limit" if lim == cx.planar else "the x/y speed limit")


def move_time(cx: Lowering, new, speed: float | None) -> float:
    """Lower bound of a move's duration (s) from the pose: the slowest axis at its speed limit,
    or rest to rest at its acceleration limit (2 sqrt(d/a)) or jerk limit (cbrt(32 d/j)),
    whichever is longest (a tiny acceleration limit then meets the duration cap here)."""
    t = 0.0
    for n, p, v, a, j in zip(new, cx.pose, cx.vel, cx.acc, cx.jerk):
        d = abs(n - p)
        if d:
            t = max(t, d / v, 2 * math.sqrt(d / a), (32 * d / j) ** (1 / 3))
    d = math.hypot(new[0] - cx.pose[0], new[1] - cx.pose[1])
    return max(t, d / (speed or cx.planar))
