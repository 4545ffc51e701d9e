"""Exposure-site layout on a wafer: which fields are exposed, and where they sit.

Coordinates and the *complete* test are those of :mod:`maglevctl.grid.geometry` (origin at
the wafer centre, +y away from the flat or notch, lengths in m).

A field is the exposed rectangle ``field_m = (w, h)``; fields repeat at the pitch
``(w + scribe, h + scribe)``. Cell ``(col, row)`` has its centre at
``offset_m + (col * pitch_x, row * pitch_y)`` in wafer coordinates; negatives are allowed.
A field is *partial* when it touches the wafer but is not complete.

Stage coordinates are wafer coordinates plus ``wafer_offset_m``: a site is reachable when its
stage position lies inside ``stage.limits.x/y`` (both ends inclusive). Only reachable sites are
ordered and timed; the others are listed apart (``WaferLayout.unreachable``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from maglevctl.grid.count import _cells, count_complete  # noqa: F401  (count_complete: re-exported)
from maglevctl.grid.dies import PARTIAL_POLICIES, DieGrid, complete_dies, die_grid
from maglevctl.grid.geometry import (  # noqa: F401  (re-exported: the layout's public names)
    NOTCH_DEPTH_M,
    GridError,
    Wafer,
    complete_mask,
    touches_wafer_mask,
)

# SEMI M1 primary flat length (m) by nominal diameter (m). 200 and 300 mm wafers carry a notch.
SEMI_M1_FLATS_M: dict[float, float] = {
    0.050: 15.88e-3,
    0.075: 22.22e-3,
    0.100: 32.5e-3,
    0.125: 42.5e-3,
    0.150: 57.5e-3,
}
NOTCH_DIAMETERS_M = (0.200, 0.300)
_NOMINAL_TOL_M = 0.5e-3  # a diameter within 0.5 mm of a nominal size takes that size's flat

OFFSET_MODES = ("auto", "center", "half", "half-x", "half-y")
ORDERS = ("raster", "serpentine", "fastest")
_FINE_STEPS = 32  # --offset auto also tries a 32 x 32 grid of offsets over one pitch cell, then refines
_SEARCH_DIE_TESTS = 4e7
"""Die tests an ``--offset auto`` search with dies may make (a few seconds): a field of many dies
searches a coarser grid (:func:`search_steps`) rather than for minutes."""


@dataclass(frozen=True, slots=True)
class Site:
    """One field: cell index, centre position (m, stage coordinates), whether it is partial
    (touches the wafer without being complete) and how many complete dies it holds."""

    col: int
    row: int
    x_m: float
    y_m: float
    partial: bool = False
    dies: int = 1


@dataclass(slots=True)
class WaferLayout:
    """A planned wafer: exposed fields in exposure order and the numbers that go with them.

    The *exposed* fields are the complete ones and, with ``partial_policy == "expose"``, the
    partial fields that hold at least one complete die. ``sites`` are the reachable exposed
    fields in exposure order (stage coordinates); ``unreachable`` the exposed fields whose
    position lies outside the stage travel, in raster order: they are in no exposure order and
    in no move time. ``partial`` are all the fields that touch the wafer without being
    complete, exposed or not, each with its complete dies (``Site.dies``). ``count`` is every
    complete field, reachable or not; ``die_count`` every complete die on an exposed field.
    ``move_time_s`` is the total of the compiler's move times between consecutive sites of
    ``order``; ``move_times_s`` holds the same total for every order that was evaluated, so
    the orders can be compared. ``offset_counts`` are complete fields per offset tried, or
    complete dies on exposed fields when dies are given (``offset_metric``).
    """

    wafer: Wafer
    field_m: tuple[float, float]
    scribe_m: float
    pitch_m: tuple[float, float]
    offset_m: tuple[float, float]
    offset_mode: str  # "center", "half-x", "half-y", "half", "search" or "given"
    offset_counts: dict[str, int]  # complete fields (or dies, see offset_metric) of each offset tried
    wafer_offset_m: tuple[float, float]
    sites: list[Site]
    partial: list[Site]
    unreachable: list[Site]
    order: str
    move_time_s: float
    move_times_s: dict[str, float]
    dpw_estimate: float
    travel_m: tuple[tuple[float, float], tuple[float, float]]  # ((xmin, xmax), (ymin, ymax))
    dies: DieGrid  # the dies in a field; DieGrid.of_field when no die size was given
    partial_policy: str  # "skip" or "expose"
    offset_metric: str  # what offset_counts count: "fields" or "dies"
    offset_steps: int  # grid steps per axis of the auto search (32, fewer for many dies), 0 without a search
    dpw_pitch_m: tuple[float, float]  # the pitch whose area the DPW estimate divides by
    solver: str = ""  # how the order was found (for fastest: the solver and whether it improved)

    @property
    def exposed(self) -> list[Site]:
        """Every exposed field: the ordered sites, then the unreachable ones."""
        return self.sites + self.unreachable

    @property
    def count(self) -> int:
        """Complete fields, reachable or not."""
        return sum(not s.partial for s in self.exposed)

    @property
    def die_count(self) -> int:
        """Complete dies on the exposed fields, reachable or not."""
        return sum(s.dies for s in self.exposed)

    @property
    def exposed_partial(self) -> list[Site]:
        """The partial fields that are exposed, in the order of ``exposed``."""
        return [s for s in self.exposed if s.partial]

    def require_reachable(self) -> None:
        """Raise GridError when any site lies outside the stage travel."""
        if self.unreachable:
            raise GridError(unreachable_message(self))


def unreachable_message(layout: WaferLayout) -> str:
    (x0, x1), (y0, y1) = layout.travel_m
    # a wafer that would fit the travel is not too big: it is placed off the stage
    fits = layout.wafer.diameter_m <= min(x1 - x0, y1 - y0)
    what = "wafer placed off the stage" if fits else "wafer too big for the stage"
    return (
        f"{what}: {len(layout.unreachable)} of {len(layout.exposed)} "
        f"{'complete' if layout.partial_policy == 'skip' else 'exposed'} fields "
        f"lie outside the stage travel x [{x0 * 1e3:g}, {x1 * 1e3:g}] mm, y [{y0 * 1e3:g}, {y1 * 1e3:g}] mm "
        f"(wafer centre at {layout.wafer_offset_m[0] * 1e3:g}, {layout.wafer_offset_m[1] * 1e3:g} mm)"
    )


def dpw_estimate(usable_diameter_m: float, pitch_area_m2: float) -> float:
    """Gross dies per wafer: pi d^2 / (4 S) - pi d / sqrt(2 S).

    ``d`` is the usable diameter (D - 2 edge) and ``S`` the die area including the scribe
    (pitch_x * pitch_y); the flat is ignored, as in the textbook formula.
    """
    d, s = usable_diameter_m, pitch_area_m2
    return math.pi * d * d / (4.0 * s) - math.pi * d / math.sqrt(2.0 * s)


# --- input checks -------------------------------------------------------------------------


def _positive(name: str, v: float) -> float:
    if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0.0:
        raise GridError(f"{name} must be a positive length, got {_mm(v)}")
    return float(v)


def resolve_wafer(diameter_m: float, edge_m: float, flat, notch: bool) -> Wafer:
    """Check the wafer parameters and pick the flat or notch; raises GridError."""
    d = _positive("wafer diameter", diameter_m)
    if not isinstance(edge_m, (int, float)) or not math.isfinite(edge_m) or edge_m < 0.0:
        raise GridError(f"edge exclusion must be zero or a positive length, got {_mm(edge_m)}")
    if edge_m >= 0.5 * d:
        raise GridError(
            f"edge exclusion {edge_m * 1e3:g} mm is half the wafer diameter ({d * 1e3:g} mm) or more: "
            "nothing is left to expose"
        )
    nominal = min(SEMI_M1_FLATS_M, key=lambda k: abs(k - d))
    if notch:
        if flat not in ("auto", "none", None):
            raise GridError("give either a flat length or --notch, not both")
        return Wafer(d, float(edge_m), None, True)
    if flat == "none" or flat is None:
        return Wafer(d, float(edge_m), None, False)
    if flat == "auto":
        if abs(nominal - d) <= _NOMINAL_TOL_M:
            return Wafer(d, float(edge_m), SEMI_M1_FLATS_M[nominal], False)
        if any(abs(n - d) <= _NOMINAL_TOL_M for n in NOTCH_DIAMETERS_M):
            return Wafer(d, float(edge_m), None, True)
        return Wafer(d, float(edge_m), None, False)  # no SEMI M1 size: plain disc
    if isinstance(flat, str):
        raise GridError(f"flat must be 'auto', 'none' or a length, got {flat!r}")
    length = _positive("flat length", flat)
    if length >= d:
        raise GridError(f"flat length {length * 1e3:g} mm must be shorter than the wafer diameter {d * 1e3:g} mm")
    return Wafer(d, float(edge_m), length, False)


def _field_pair(field_m) -> tuple[float, float]:
    if isinstance(field_m, (int, float)):
        field_m = (field_m, field_m)
    try:
        w, h = field_m
    except (TypeError, ValueError):
        raise GridError(f"field must be a length or a (width, height) pair, got {field_m!r}") from None
    return _positive("field width", w), _positive("field height", h)


# --- the planner --------------------------------------------------------------------------


def _standard_offsets(pitch) -> dict[str, tuple[float, float]]:
    px, py = pitch
    return {"center": (0.0, 0.0), "half-x": (0.5 * px, 0.0), "half-y": (0.0, 0.5 * py), "half": (0.5 * px, 0.5 * py)}


def _mm(v) -> str:
    """A length (m) for a message, in mm; anything that is not a finite number as it is."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return repr(v)
    return f"{f * 1e3:g} mm" if math.isfinite(f) else repr(v)


def search_steps(wafer: Wafer, pitch, dies: DieGrid | None, partial: str) -> int:
    """Grid steps per axis for ``--offset auto``: 32, or fewer (down to 4) when each offset costs
    many die tests (partial fields exposed, many dies per field), so the search stays bounded.

    Each offset costs a test of every cell, and of every die of the partial fields near the
    usable circle: a band about two cells wide along it, roughly 2 pi R_usable (1/px + 1/py)
    cells. One search with n steps counts n^2 + n^2 + 4 offsets (grid, refinement, the four
    standard ones). Fields alone are counted row by row (:mod:`maglevctl.grid.count`), cheaply.
    """
    if dies is None or dies.is_field or partial != "expose":
        return _FINE_STEPS
    band = 2.0 * math.pi * wafer.usable_radius_m * (1.0 / pitch[0] + 1.0 / pitch[1])
    cells = (wafer.diameter_m / pitch[0] + 4) * (wafer.diameter_m / pitch[1] + 4)
    per_offset = cells + band * dies.per_field
    n = _FINE_STEPS
    while n > 4 and (2 * n * n + 4) * per_offset > _SEARCH_DIE_TESTS:
        n //= 2
    return n


def choose_offset(wafer: Wafer, pitch, field_wh, offset, dies: DieGrid | None = None,
                  partial: str = "skip", steps: int = _FINE_STEPS) -> tuple[tuple[float, float], str, dict[str, int]]:
    """The grid offset (m), the name of the candidate it came from, and the counts tried.

    ``auto`` counts the four standard candidates, then a 32 x 32 grid over one pitch cell and
    a 16 x 16 refinement around its four best offsets (``steps`` x ``steps`` and half that when
    ``steps`` is below 32);
    a searched offset replaces the best standard one only when it gives strictly more fields
    (ties keep the first standard candidate in the order centre, half-x, half-y, half).
    With ``dies`` every count is of complete dies on the exposed fields (``count_complete``).
    """
    std = _standard_offsets(pitch)

    def count(offsets):
        return count_complete(wafer, offsets, pitch, field_wh, dies, partial)

    if isinstance(offset, str):
        if offset not in OFFSET_MODES:
            raise GridError(f"offset must be one of {', '.join(OFFSET_MODES)} or (dx, dy), got {offset!r}")
        if offset != "auto":
            n = int(count(np.array([std[offset]]))[0])
            return std[offset], offset, {offset: n}
        names = list(std)
        counts = count(np.array([std[k] for k in names]))
        tried = {k: int(n) for k, n in zip(names, counts)}
        best = names[int(np.argmax(counts))]  # argmax keeps the first of equals
        f = (np.arange(steps) + 0.5) / steps
        grid = np.stack(np.meshgrid(f * pitch[0], f * pitch[1], indexing="xy"), axis=-1).reshape(-1, 2)
        fine = count(grid)
        # among the best offsets take one inside its plateau: the count must hold on the
        # 8 neighbouring grid offsets too (periodic), so a tiny shift loses no field
        g = fine.reshape(steps, steps)
        worst = g.copy()
        for sy in (-1, 0, 1):
            for sx in (-1, 0, 1):
                worst = np.minimum(worst, np.roll(np.roll(g, sy, axis=0), sx, axis=1))
        k = int(np.lexsort((-worst.ravel(), -fine))[0])
        found, n_found = (float(grid[k, 0]), float(grid[k, 1])), int(fine[k])
        # refine: a plateau of more fields can be narrower than one grid step, so search a
        # finer 16 x 16 grid over +-1 step around the best few grid offsets
        step = np.array([pitch[0], pitch[1]]) / steps
        nr = 16 if steps >= _FINE_STEPS else max(2, steps // 2)
        loc = np.stack(np.meshgrid(np.linspace(-1, 1, nr), np.linspace(-1, 1, nr), indexing="xy"), axis=-1).reshape(-1, 2)
        for c in np.argsort(-fine, kind="stable")[:4]:
            pts = np.mod(grid[c] + loc * step, [pitch[0], pitch[1]])
            n = count(pts)
            j = int(np.argmax(n))
            if n[j] > n_found:
                found, n_found = (float(pts[j, 0]), float(pts[j, 1])), int(n[j])
        tried["search"] = n_found
        if n_found > tried[best]:
            return found, "search", tried
        return std[best], best, tried
    try:
        dx, dy = (float(v) for v in offset)
    except (TypeError, ValueError):
        raise GridError(f"offset must be one of {', '.join(OFFSET_MODES)} or (dx, dy), got {offset!r}") from None
    if not (math.isfinite(dx) and math.isfinite(dy)):
        raise GridError(f"offset must be finite, got {offset!r}")
    # counted through the same path as the candidates: reduce into [0, pitch) first
    red = np.array([[dx % pitch[0], dy % pitch[1]]])
    return (dx, dy), "given", {"given": int(count(red)[0])}


Cell = tuple[int, int, float, float, int]
"""(col, row, cx, cy, complete dies): a cell of the layout, centre in wafer coordinates (m)."""


def layout_cells(wafer: Wafer, pitch, field_wh, offset, dies: DieGrid) -> tuple[list[Cell], list[Cell]]:
    """(complete, partial) cells, row-major from the bottom row, left to right, each with the
    number of complete dies it holds (``dies.per_field`` for a complete field)."""
    c, r = _cells(wafer, offset, pitch, field_wh)
    cx = offset[0] + c * pitch[0]
    cy = offset[1] + r * pitch[1]
    comp = complete_mask(wafer, cx, cy, *field_wh)
    touch = touches_wafer_mask(wafer, cx, cy, *field_wh) & ~comp
    held = np.zeros(len(c), dtype=np.int64)
    held[comp] = dies.per_field
    if not dies.is_field:  # a field that is its own die holds none unless complete
        held[touch] = complete_dies(wafer, cx[touch], cy[touch], dies)
    pick = lambda m: [(int(c[i]), int(r[i]), float(cx[i]), float(cy[i]), int(held[i])) for i in np.flatnonzero(m)]
    return pick(comp), pick(touch)


def order_for_stage(stage, sites: list[Site], order: str, *, compare: bool = False, cost=None,
                    time_limit_s: float = 2.0):
    """(travel, unreachable, OrderResult): the sites outside the stage travel apart in raster
    order, and ``order`` (with raster and serpentine, or every order with ``compare``) of the
    reachable ones under ``cost`` (default: the compiler's move times). Raises GridError when
    ``fastest`` is asked of more sites than it searches."""
    from maglevctl.grid import order as ordering

    if order not in ORDERS:
        raise GridError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    lim = stage.limits
    travel = ((lim.x.min, lim.x.max), (lim.y.min, lim.y.max))
    tol = 1e-12  # 1 pm: a site on the travel limit stays reachable despite float rounding
    inside = lambda s: (travel[0][0] - tol <= s.x_m <= travel[0][1] + tol
                        and travel[1][0] - tol <= s.y_m <= travel[1][1] + tol)
    # a site the stage cannot reach is never visited: order and time only the others
    reachable = [s for s in sites if inside(s)]
    unreachable = ordering.raster([s for s in sites if not inside(s)])
    if order == "fastest" and len(reachable) > ordering.FASTEST_MAX_SITES:
        raise GridError(f"order fastest searches at most {ordering.FASTEST_MAX_SITES} sites; this layout has "
                        f"{len(reachable)} reachable sites (use serpentine or raster)")
    if cost is None:
        cost = ordering.compiler_cost(stage)
    orders = ORDERS if compare else tuple(dict.fromkeys(("raster", "serpentine", order)))
    return travel, unreachable, ordering.order_sites(reachable, orders, cost, time_limit_s=time_limit_s)


MAX_CELLS = 300_000
"""Cap on the grid cells a layout examines (about a 300 mm wafer with 0.55 mm fields), so memory stays small."""
MAX_DIES = 2_000_000
"""Cap on the dies of those cells (cells x dies per field): the E142 die map and the die list
stay tens of MB."""


def plan_wafer(
    stage,
    diameter_m: float,
    field_m=(10e-3, 10e-3),
    scribe_m: float = 0.0,
    edge_m: float = 3e-3,
    flat="auto",
    notch: bool = False,
    offset="auto",
    order: str = "raster",
    wafer_offset_m: Sequence[float] = (0.0, 0.0),
    *,
    die_m=None,
    die_scribe_m: float = 0.0,
    partial: str = "skip",
    compare: bool = False,
    cost: Callable[[Site, Site], float] | None = None,
    time_limit_s: float = 2.0,
) -> WaferLayout:
    """Lay out the complete exposure fields of a wafer and order them for the stage.

    ``field_m`` is (w, h) or one length for a square field. ``flat`` is "auto" (SEMI M1
    flat for 50-150 mm wafers, a notch for 200 and 300 mm, none otherwise), "none" or a chord
    length (m). ``offset`` is "auto", "center", "half", "half-x", "half-y" or (dx, dy) (m),
    the centre of cell (0, 0) relative to the wafer centre. ``wafer_offset_m`` places the
    wafer centre on the stage. ``die_m`` ((w, h), one length or None: the field is one die)
    and ``die_scribe_m`` lay out the dies in the field (:mod:`maglevctl.grid.dies`);
    ``partial`` is the partial-field policy, "skip" or "expose" (a partial field holding at
    least one complete die is exposed). With dies, ``offset="auto"`` maximises the complete
    dies on the exposed fields. ``cost`` is the pair move time (Site, Site) -> s; by default
    the compiler's own jerk-limited line move (``maglevctl.plan.ptp.line_move_duration``).
    With ``compare`` the move time of every order is computed (``fastest`` runs a fixed
    routing search capped at ``time_limit_s``), otherwise only raster, serpentine and ``order``.

    Raises GridError for bad input. Unreachable sites do not raise: they are left out of
    the orders and the move times and listed in ``.unreachable`` (call
    ``require_reachable()`` where they must not occur).
    """
    w, h = _field_pair(field_m)
    if not isinstance(scribe_m, (int, float)) or not math.isfinite(scribe_m) or scribe_m < 0.0:
        raise GridError(f"scribe must be zero or a positive length, got {_mm(scribe_m)}")
    wafer = resolve_wafer(diameter_m, edge_m, flat, notch)
    if w > wafer.diameter_m or h > wafer.diameter_m:
        raise GridError(
            f"field {w * 1e3:g} x {h * 1e3:g} mm is larger than the {wafer.diameter_m * 1e3:g} mm wafer"
        )
    if order not in ORDERS:
        raise GridError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    try:
        wox, woy = (float(v) for v in wafer_offset_m)
    except (TypeError, ValueError):
        raise GridError(f"wafer offset must be a (dx, dy) pair, got {wafer_offset_m!r}") from None
    if partial not in PARTIAL_POLICIES:
        raise GridError(f"partial must be one of {', '.join(PARTIAL_POLICIES)}, got {partial!r}")
    dies = die_grid((w, h), die_m, die_scribe_m)

    pitch = (w + scribe_m, h + scribe_m)
    cells = (diameter_m / pitch[0] + 2) * (diameter_m / pitch[1] + 2)
    if cells > MAX_CELLS:
        raise GridError(f"a {w * 1e3:g} x {h * 1e3:g} mm field on a {diameter_m * 1e3:g} mm wafer gives about "
                        f"{cells:.3g} cells; at most {MAX_CELLS:,} are laid out (fields of a few mm and up are usual)")
    if cells * dies.per_field > MAX_DIES:
        raise GridError(f"{dies.per_field:,} dies per field on about {cells:.3g} cells give about "
                        f"{cells * dies.per_field:.3g} dies; at most {MAX_DIES:,} are laid out")
    by_die = None if dies.is_field else dies
    steps = search_steps(wafer, pitch, by_die, partial)
    off, mode, tried = choose_offset(wafer, pitch, (w, h), offset, by_die, partial, steps)
    complete, partial_cells = layout_cells(wafer, pitch, (w, h), off, dies)
    to_site = lambda t, p: Site(t[0], t[1], t[2] + wox, t[3] + woy, p, t[4])
    edge = [to_site(t, True) for t in partial_cells]
    sites = [to_site(t, False) for t in complete]
    if partial == "expose":
        sites += [s for s in edge if s.dies > 0]
    if not sites:
        held = "" if partial == "skip" or dies.is_field else " and no partial field holds a complete die"
        raise GridError(
            f"no complete {w * 1e3:g} x {h * 1e3:g} mm field fits on the {wafer.diameter_m * 1e3:g} mm wafer "
            f"with {wafer.edge_m * 1e3:g} mm edge exclusion (usable radius {wafer.usable_radius_m * 1e3:g} mm){held}"
        )
    travel, unreachable, result = order_for_stage(stage, sites, order, compare=compare, cost=cost,
                                                  time_limit_s=time_limit_s)
    path = result.paths[order]
    dpw_pitch = pitch if dies.is_field else dies.pitch_m  # gross dies: the die pitch, when there are dies
    return WaferLayout(
        wafer=wafer,
        field_m=(w, h),
        scribe_m=float(scribe_m),
        pitch_m=pitch,
        offset_m=off,
        offset_mode=mode,
        offset_counts=tried,
        wafer_offset_m=(wox, woy),
        sites=path,
        partial=edge,
        unreachable=unreachable,
        order=order,
        move_time_s=result.times_s[order],
        move_times_s=dict(result.times_s),
        dpw_estimate=dpw_estimate(2.0 * wafer.usable_radius_m, dpw_pitch[0] * dpw_pitch[1]),
        travel_m=travel,
        dies=dies,
        partial_policy=partial,
        offset_metric="fields" if dies.is_field else "dies",
        offset_steps=steps if offset == "auto" else 0,
        dpw_pitch_m=dpw_pitch,
        solver=result.solver,
    )
