"""A wafer's exposure layout for the stage: the exposed fields in exposure order, and its numbers.

The fields themselves (coordinates, pitch, the offset, complete and partial fields, the
travel split) are :mod:`maglevctl.grid.fields`'s, by geometry alone; this module adds their
order and its move times (:mod:`maglevctl.grid.order`, the compiler's move times by default).
Only reachable sites are ordered and timed; the others are listed apart
(``WaferLayout.unreachable``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

from maglevctl.grid.count import _cells, count_complete  # noqa: F401  (re-exported)
from maglevctl.grid.dies import DieGrid
from maglevctl.grid.fields import (  # noqa: F401  (re-exported: the layout's public names)
    MAX_CELLS,
    MAX_DIES,
    NOTCH_DIAMETERS_M,
    OFFSET_MODES,
    ORDERS,
    SEMI_M1_FLATS_M,
    Cell,
    Site,
    choose_offset,
    lay_out_fields,
    layout_cells,
    resolve_wafer,
    search_steps,
    split_reachable,
)
from maglevctl.grid.geometry import (  # noqa: F401  (re-exported: the layout's public names)
    NOTCH_DEPTH_M,
    GridError,
    Wafer,
    complete_mask,
    touches_wafer_mask,
)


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



def order_for_stage(stage, sites: list[Site], order: str, *, compare: bool = False, cost=None,
                    time_limit_s: float = 2.0):
    """(travel, unreachable, OrderResult): the sites outside the stage travel apart in raster
    order, and ``order`` (with raster and serpentine, or every order with ``compare``) of the
    reachable ones under ``cost`` (default: the compiler's move times). Raises GridError when
    ``fastest`` is asked of more sites than it searches."""
    from maglevctl.grid import order as ordering

    if order not in ORDERS:
        raise GridError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    # a site the stage cannot reach is never visited: order and time only the others
    travel, reachable, unreachable = split_reachable(stage, sites)
    ordering.check_fastest(order, len(reachable))
    if cost is None:
        cost = ordering.compiler_cost(stage)
    orders = ORDERS if compare else tuple(dict.fromkeys(("raster", "serpentine", order)))
    return travel, unreachable, ordering.order_sites(reachable, orders, cost, time_limit_s=time_limit_s)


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

    The fields come from :func:`maglevctl.grid.fields.lay_out_fields` (geometry), the order
    from :func:`order_for_stage`. Raises GridError for bad input. Unreachable sites do not
    raise: they are left out of the orders and the move times and listed in ``.unreachable``
    (call ``require_reachable()`` where they must not occur).
    """
    f = lay_out_fields(diameter_m, field_m, scribe_m, edge_m, flat, notch, offset, wafer_offset_m, die_m=die_m,
                       die_scribe_m=die_scribe_m, partial=partial, order=order)
    travel, unreachable, result = order_for_stage(stage, f.exposed, order, compare=compare, cost=cost,
                                                  time_limit_s=time_limit_s)
    dies = f.dies
    dpw_pitch = f.pitch_m if dies.is_field else dies.pitch_m  # gross dies: the die pitch, when there are dies
    return WaferLayout(
        wafer=f.wafer,
        field_m=f.field_m,
        scribe_m=f.scribe_m,
        pitch_m=f.pitch_m,
        offset_m=f.offset_m,
        offset_mode=f.offset_mode,
        offset_counts=f.offset_counts,
        wafer_offset_m=f.wafer_offset_m,
        sites=result.paths[order],
        partial=f.partial,
        unreachable=unreachable,
        order=order,
        move_time_s=result.times_s[order],
        move_times_s=dict(result.times_s),
        dpw_estimate=dpw_estimate(2.0 * f.wafer.usable_radius_m, dpw_pitch[0] * dpw_pitch[1]),
        travel_m=travel,
        dies=dies,
        partial_policy=f.partial_policy,
        offset_metric="fields" if dies.is_field else "dies",
        offset_steps=f.offset_steps,
        dpw_pitch_m=dpw_pitch,
        solver=result.solver,
    )


def layout_from_map(stage, site_map, order: str = "serpentine", wafer_offset_m=(0.0, 0.0), *,
                    compare: bool = False, cost=None, time_limit_s: float = 2.0):
    """A WaferLayout of the sites of ``site_map`` (a :class:`maglevctl.grid.maps.SiteMap`; stage
    coordinates = wafer coordinates + wafer offset), ordered and timed like :func:`plan_wafer`'s.

    The map states no edge exclusion, flat or partial fields that are not sites: the wafer is a
    plain disc with no edge exclusion, and ``partial`` holds only the sites the map marks partial.
    """
    wox, woy = (float(v) for v in wafer_offset_m)
    field = site_map.field_m or site_map.pitch_m
    if site_map.dies_xy and site_map.die_m:
        die_pitch = site_map.die_pitch_m or site_map.die_m
        dies = DieGrid(site_map.die_m, max(0.0, die_pitch[0] - site_map.die_m[0]), *site_map.dies_xy,
                       is_field=site_map.dies_xy == (1, 1) and site_map.die_m == field)
    else:
        dies = DieGrid.of_field(field)
    sites = [Site(s.col, s.row, s.x_m + wox, s.y_m + woy, s.partial,
                  s.dies if s.dies is not None else (0 if s.partial else dies.per_field)) for s in site_map.sites]
    far = max(math.hypot(s.x_m - wox, s.y_m - woy) + math.hypot(*field) / 2 for s in sites)
    dia = site_map.diameter_m or 2 * far
    travel, unreachable, result = order_for_stage(stage, sites, order, compare=compare, cost=cost,
                                                  time_limit_s=time_limit_s)
    pitch = dies.pitch_m if not dies.is_field else site_map.pitch_m
    return WaferLayout(
        wafer=Wafer(dia, 0.0, None, False), field_m=field, scribe_m=max(0.0, site_map.pitch_m[0] - field[0]),
        pitch_m=site_map.pitch_m, offset_m=site_map.offset_m, offset_mode="map", offset_counts={},
        wafer_offset_m=(wox, woy), sites=result.paths[order], partial=[s for s in sites if s.partial],
        unreachable=unreachable, order=order,
        move_time_s=result.times_s[order], move_times_s=dict(result.times_s),
        dpw_estimate=dpw_estimate(dia, pitch[0] * pitch[1]), travel_m=travel, dies=dies, partial_policy="map",
        offset_metric="fields", offset_steps=0, dpw_pitch_m=pitch, solver=result.solver)
