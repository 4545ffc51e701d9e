"""The wafer outline and the rectangle tests the layout is built from.

Coordinates (SEMI G85 / KLARF convention): the origin is the wafer centre, +x to the right,
+y away from the flat or notch, so the flat or notch is at the bottom (-y). Lengths in m.

A rectangle (a field or a die) is *complete* when it lies wholly on the usable wafer, the
wafer eroded by the edge exclusion ``e``: all four corners within ``D/2 - e`` of the centre,
above the flat line moved inward by ``e`` and, with a notch, at least ``e`` from the notch (the
wafer is then not convex, so the distance from the whole rectangle to the notch is tested, not
just the corners). Every function here is vectorised over any array shape of centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NOTCH_DEPTH_M = 1.0e-3  # SEMI M1 orientation notch: 1.00 mm deep, 90 deg included angle
# A rectangle that touches the edge-exclusion circle or the flat line counts as inside. Inputs
# arrive in mm and are scaled to m, so a touching corner can land a rounding error outside;
# 1 nm of slack keeps that rounding from deciding, far below any lithographic dimension.
TOUCH_M = 1.0e-9


class GridError(ValueError):
    """Bad wafer, field or stage input; the message names the parameter and its value."""


@dataclass(frozen=True, slots=True)
class Wafer:
    """The wafer outline, in wafer coordinates (m). ``flat_y_m`` is the flat line, or None."""

    diameter_m: float
    edge_m: float
    flat_m: float | None  # flat chord length, None without a flat
    notch: bool

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def usable_radius_m(self) -> float:
        return self.radius_m - self.edge_m

    @property
    def fit_radius_sq(self) -> float:
        """(m^2) the square of the radius a complete rectangle's corners must lie within."""
        return (self.usable_radius_m + TOUCH_M) ** 2

    @property
    def fit_flat_y_m(self) -> float | None:
        """(m) the line a complete rectangle's bottom must lie above, or None without a flat."""
        f = self.flat_y_m
        return None if f is None else f + self.edge_m - TOUCH_M

    @property
    def flat_y_m(self) -> float | None:
        if self.flat_m is None:
            return None
        return -math.sqrt(self.radius_m**2 - (0.5 * self.flat_m) ** 2)

    @property
    def notch_apex(self) -> tuple[float, float]:
        """The notch tip (m): NOTCH_DEPTH_M in from the bottom of the wafer."""
        return (0.0, -self.radius_m + NOTCH_DEPTH_M)


# --- rectangle tests (vectorised over any array shape) ------------------------------------




def _point_rect_distance(px, py, x0, x1, y0, y1):
    dx = np.maximum(np.maximum(x0 - px, 0.0), px - x1)
    dy = np.maximum(np.maximum(y0 - py, 0.0), py - y1)
    return np.hypot(dx, dy)


def _point_segment_distance(px, py, ax, ay, bx, by):
    vx, vy = bx - ax, by - ay
    t = np.clip(((px - ax) * vx + (py - ay) * vy) / (vx * vx + vy * vy), 0.0, 1.0)
    return np.hypot(px - (ax + t * vx), py - (ay + t * vy))


def _segment_hits_rect(ax, ay, bx, by, x0, x1, y0, y1):
    """Liang-Barsky: does segment a-b meet the closed rectangle?"""
    dx, dy = bx - ax, by - ay
    lo = np.zeros(np.broadcast(x0, y0).shape)
    hi = np.ones_like(lo)
    ok = np.ones(lo.shape, dtype=bool)
    for p, q in ((-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)):
        q = np.broadcast_to(q, lo.shape)
        if p == 0.0:
            ok &= q >= 0.0
            continue
        r = q / p
        if p < 0.0:
            lo = np.maximum(lo, r)
        else:
            hi = np.minimum(hi, r)
    return ok & (lo <= hi)


def _rect_segment_distance(x0, x1, y0, y1, a, b):
    """Distance (m) from axis-aligned rectangles to segment a-b; 0 where they meet."""
    (ax, ay), (bx, by) = a, b
    d = np.minimum(_point_rect_distance(ax, ay, x0, x1, y0, y1), _point_rect_distance(bx, by, x0, x1, y0, y1))
    for cx, cy in ((x0, y0), (x0, y1), (x1, y0), (x1, y1)):
        d = np.minimum(d, _point_segment_distance(cx, cy, ax, ay, bx, by))
    return np.where(_segment_hits_rect(ax, ay, bx, by, x0, x1, y0, y1), 0.0, d)


def complete_mask(wafer: Wafer, cx, cy, w: float, h: float) -> np.ndarray:
    """True where the w x h field centred at (cx, cy) (wafer coordinates, m) is complete."""
    x0, x1, y0, y1 = cx - 0.5 * w, cx + 0.5 * w, cy - 0.5 * h, cy + 0.5 * h
    # the disc is convex: the rectangle is inside when its farthest corner is
    far_x = np.maximum(np.abs(x0), np.abs(x1))
    far_y = np.maximum(np.abs(y0), np.abs(y1))
    ok = far_x * far_x + far_y * far_y <= wafer.fit_radius_sq
    if wafer.flat_y_m is not None:
        ok &= y0 >= wafer.fit_flat_y_m
    if wafer.notch:
        ax, ay = wafer.notch_apex
        t = NOTCH_DEPTH_M  # the 45 deg sides reach y = -R, outside the wafer, after NOTCH_DEPTH_M
        left, right = (ax - t, ay - t), (ax + t, ay - t)
        e = wafer.edge_m
        # only fields still complete and within reach of the notch need the distance test
        ok = np.array(ok, copy=True)
        near = ok & (y0 < ay + e) & (x0 < ax + t + e) & (x1 > ax - t - e)
        if np.any(near):
            b = np.broadcast_arrays(x0, x1, y0, y1)
            nx0, nx1, ny0, ny1 = (v[near] for v in b)
            clear = np.ones(nx0.shape, dtype=bool)
            for end in (left, right):
                clear &= _rect_segment_distance(nx0, nx1, ny0, ny1, (ax, ay), end) >= e - TOUCH_M
            # a rectangle wholly inside the notch would touch neither side
            for qx, qy in ((nx0, ny0), (nx1, ny0), (nx0, ny1), (nx1, ny1)):
                clear &= ~(qy < ay - np.abs(qx))
            ok[near] = clear
    return ok


def reaches_radius(cx, cy, w: float, h: float, radius: float) -> np.ndarray:
    """True where the w x h rectangle centred at (cx, cy) comes closer than ``radius`` to the centre."""
    return _point_rect_distance(0.0, 0.0, cx - 0.5 * w, cx + 0.5 * w, cy - 0.5 * h, cy + 0.5 * h) < radius


def touches_wafer_mask(wafer: Wafer, cx, cy, w: float, h: float) -> np.ndarray:
    """True where the field touches the wafer (disc above the flat; the notch is ignored)."""
    y1 = cy + 0.5 * h
    ok = reaches_radius(cx, cy, w, h, wafer.radius_m)
    if wafer.flat_y_m is not None:
        ok &= y1 > wafer.flat_y_m
    return ok
