"""The exposed fields of a wafer, by geometry alone: no order by move time, no planner.

Coordinates and the *complete* test are those of :mod:`maglevctl.grid.geometry` (origin at
the wafer centre, +y away from the flat or notch, lengths in m).

A field is the exposed rectangle ``field_m = (w, h)``; fields repeat at the pitch
``(w + scribe, h + scribe)``. Cell ``(col, row)`` has its centre at
``offset_m + (col * pitch_x, row * pitch_y)`` in wafer coordinates; negatives are allowed.
A field is *partial* when it touches the wafer but is not complete.

Stage coordinates are wafer coordinates plus ``wafer_offset_m``: a site is reachable when its
stage position lies inside ``stage.limits.x/y`` (both ends inclusive, :func:`split_reachable`).
The orders that need only the lattice (:func:`raster`, :func:`serpentine`) are here too; the
one that needs move times (``fastest``) is :mod:`maglevctl.grid.order`'s. The ``wafer``
statement of the language lowers through this module and nothing else of :mod:`maglevctl.grid`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from maglevctl.grid.count import _cells, count_complete
from maglevctl.grid.dies import PARTIAL_POLICIES, DieGrid, complete_dies, die_grid
from maglevctl.grid.geometry import GridError, Wafer, complete_mask, touches_wafer_mask
from maglevctl.units import LENGTH, fmt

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


MAX_WAFER_M = 1.0
"""Largest wafer diameter (1 m; SEMI wafers end at 450 mm): past it the layout's arithmetic
loses the precision of its sites (a 1e300 m wafer overflowed)."""
MAX_COORD_M = 1.0
"""Largest |wafer offset| on the stage (1 m, beyond any wafer stage's travel): at 1e12 m the
sites came out 10.009766 mm apart, at 1e308 m as infinities."""


def range_problem(diameter_m, offset, wafer_offset_m) -> tuple[str, str] | None:
    """(which, message) for the first of the wafer diameter, the cell offset (dx, dy) and the
    wafer offset outside its sane range, or None. ``which`` is "wafer", "offset" or
    "wafer_offset"; the offset must put cell (0, 0) on the wafer (|dx|, |dy| <= D/2)."""
    if isinstance(diameter_m, (int, float)) and diameter_m > MAX_WAFER_M:
        return "wafer", f"wafer diameter {_len(diameter_m)} is outside the sane range (0, {_len(MAX_WAFER_M)}]"
    r = 0.5 * diameter_m if isinstance(diameter_m, (int, float)) and diameter_m > 0 else None
    if r is not None and not isinstance(offset, str) and offset is not None:
        for name, v in zip(("dx", "dy"), offset):
            if not abs(v) <= r:
                return "offset", (f"offset {name} = {_len(v)} is outside the sane range [{_len(-r)}, {_len(r)}]: "
                                  "cell (0, 0) must lie on the wafer")
    for name, v in zip(("dx", "dy"), wafer_offset_m or ()):
        if not abs(v) <= MAX_COORD_M:
            return "wafer_offset", (f"wafer offset {name} = {_len(v)} is outside the sane range "
                                    f"[{_len(-MAX_COORD_M)}, {_len(MAX_COORD_M)}]")
    return None


def _len(v: float) -> str:
    """A length for a range message: mm up to a metre, then m in g format."""
    return f"{v * 1e3:g} mm" if abs(v) <= 1.0 else f"{v:g} m"


MAX_CELLS = 300_000
"""Cap on the grid cells a layout examines (about a 300 mm wafer with 0.55 mm fields), so memory stays small."""
MAX_DIES = 2_000_000
"""Cap on the dies of those cells (cells x dies per field): the E142 die map and the die list
stay tens of MB."""


@dataclass(frozen=True, slots=True)
class Fields:
    """The exposed fields of a wafer and how they were laid out.

    ``exposed``: the complete fields, row-major from the bottom row, left to right, then (with
    ``partial_policy == "expose"``) the partial fields that hold at least one complete die, in
    stage coordinates. ``partial``: every field that touches the wafer without being complete,
    exposed or not. ``offset_counts``: complete fields (or dies) of each offset tried;
    ``offset_steps``: grid steps per axis of the auto search, 0 without one.
    """

    wafer: Wafer
    field_m: tuple[float, float]
    scribe_m: float
    pitch_m: tuple[float, float]
    offset_m: tuple[float, float]
    offset_mode: str
    offset_counts: dict[str, int]
    offset_steps: int
    wafer_offset_m: tuple[float, float]
    dies: DieGrid
    partial_policy: str
    exposed: list[Site]
    partial: list[Site]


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


# --- offsets and cells ---------------------------------------------------------------------


def _standard_offsets(pitch) -> dict[str, tuple[float, float]]:
    px, py = pitch
    return {"center": (0.0, 0.0), "half-x": (0.5 * px, 0.0), "half-y": (0.0, 0.5 * py), "half": (0.5 * px, 0.5 * py)}


def _mm(v) -> str:
    """A length (m) for a message, in mm; anything that is not a finite number as it is."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return repr(v)
    return fmt(f, LENGTH, 6, prefix="m") if math.isfinite(f) else repr(v)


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


def lay_out_fields(diameter_m: float, field_m=(10e-3, 10e-3), scribe_m: float = 0.0, edge_m: float = 3e-3,
                   flat="auto", notch: bool = False, offset="auto", wafer_offset_m: Sequence[float] = (0.0, 0.0), *,
                   die_m=None, die_scribe_m: float = 0.0, partial: str = "skip", order: str | None = None) -> Fields:
    """The exposed fields of a wafer (the arguments are :func:`maglevctl.grid.layout.plan_wafer`'s).

    ``order``, when given, is only checked to be one of ORDERS, at the point plan_wafer always
    checked it. Raises GridError for bad input and when no field is exposed.
    """
    w, h = _field_pair(field_m)
    bad = range_problem(diameter_m, offset, wafer_offset_m) if _numbers(offset, wafer_offset_m) else None
    if bad:
        raise GridError(bad[1])
    if not isinstance(scribe_m, (int, float)) or not math.isfinite(scribe_m) or scribe_m < 0.0:
        raise GridError(f"scribe must be zero or a positive length, got {_mm(scribe_m)}")
    wafer = resolve_wafer(diameter_m, edge_m, flat, notch)
    if w > wafer.diameter_m or h > wafer.diameter_m:
        raise GridError(
            f"field {w * 1e3:g} x {h * 1e3:g} mm is larger than the {wafer.diameter_m * 1e3:g} mm wafer"
        )
    if order is not None and order not in ORDERS:
        raise GridError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    try:
        wox, woy = (float(v) for v in wafer_offset_m)
    except (TypeError, ValueError):
        raise GridError(f"wafer offset must be a (dx, dy) pair, got {wafer_offset_m!r}") from None
    if partial not in PARTIAL_POLICIES:
        raise GridError(f"partial must be one of {', '.join(PARTIAL_POLICIES)}, got {partial!r}")
    dies = die_grid((w, h), die_m, die_scribe_m)
    pitch = (w + scribe_m, h + scribe_m)
    _check_size(diameter_m, (w, h), pitch, dies)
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
    return Fields(wafer, (w, h), float(scribe_m), pitch, off, mode, tried, steps if offset == "auto" else 0,
                  (wox, woy), dies, partial, sites, edge)


def _numbers(offset, wafer_offset_m) -> bool:
    """Are the offsets pairs of numbers (else the checks below report their shape)?"""
    def pair(v):
        return isinstance(v, (tuple, list)) and len(v) == 2 and all(isinstance(x, (int, float)) for x in v)
    return (isinstance(offset, str) or pair(offset)) and pair(wafer_offset_m)


def _check_size(diameter_m: float, field_wh, pitch, dies: DieGrid) -> None:
    """Refuse a layout of more than MAX_CELLS cells or MAX_DIES dies before allocating it."""
    w, h = field_wh
    cells = (diameter_m / pitch[0] + 2) * (diameter_m / pitch[1] + 2)
    if cells > MAX_CELLS:
        raise GridError(f"a {w * 1e3:g} x {h * 1e3:g} mm field on a {diameter_m * 1e3:g} mm wafer gives about "
                        f"{cells:.3g} cells; at most {MAX_CELLS:,} are laid out (fields of a few mm and up are usual)")
    if cells * dies.per_field > MAX_DIES:
        raise GridError(f"{dies.per_field:,} dies per field on about {cells:.3g} cells give about "
                        f"{cells * dies.per_field:.3g} dies; at most {MAX_DIES:,} are laid out")


def split_reachable(stage, sites: Sequence[Site]):
    """(travel, reachable, unreachable): the stage's x/y travel ((xmin, xmax), (ymin, ymax)) in m,
    the sites inside it in the order given, and the others in raster order."""
    lim = stage.limits
    travel = ((lim.x.min, lim.x.max), (lim.y.min, lim.y.max))
    tol = 1e-12  # 1 pm: a site on the travel limit stays reachable despite float rounding
    inside = lambda s: (travel[0][0] - tol <= s.x_m <= travel[0][1] + tol
                        and travel[1][0] - tol <= s.y_m <= travel[1][1] + tol)
    return travel, [s for s in sites if inside(s)], raster([s for s in sites if not inside(s)])


def raster(sites: Sequence[Site]) -> list[Site]:
    """Rows from the top (+y, away from the flat) down, each row left to right."""
    return sorted(sites, key=lambda s: (-s.row, s.col))


def serpentine(sites: Sequence[Site]) -> list[Site]:
    """The rows of :func:`raster`, alternating direction (left to right on the top row)."""
    rows = sorted({s.row for s in sites}, reverse=True)
    out: list[Site] = []
    for i, r in enumerate(rows):
        row = sorted((s for s in sites if s.row == r), key=lambda s: s.col, reverse=bool(i % 2))
        out.extend(row)
    return out
