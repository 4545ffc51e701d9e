"""Exposure orders: raster, serpentine, and the fastest path under the compiler's move times.

* ``raster``: rows from the top (+y, away from the flat) down, each row left to right.
* ``serpentine``: the same rows, alternating direction (left to right on the top row).
* ``fastest``: an open path through every site that minimises the sum of the move times
  between consecutive sites. Solved with OR-Tools routing: one vehicle, a dummy depot joined
  to every site at zero cost, so the path may start and end anywhere. That is exactly the
  quantity reported as ``move_time_s``; the approach from the stage home to the first site is
  not part of it. The search starts from the serpentine, runs guided local search for a fixed
  number of solutions (reproducible; a time cap guards against slow machines), and the
  better of its result and the serpentine is kept, so ``fastest`` is never slower.

The pair cost is a callable ``(Site, Site) -> s``. The default is the compiler's own
jerk-limited, phase-synchronised straight-line move (``maglevctl.plan.ptp``), which depends
only on ``(|dx|, |dy|)``; the cost matrix is therefore built from one call per distinct
``(|dcol|, |drow|)`` on the site lattice, a few hundred calls for any wafer.

Raster and serpentine times are summed over their consecutive pairs, with no matrix. The
n x n matrix (and OR-Tools' copy of it) is built for ``fastest`` only, up to
FASTEST_MAX_SITES sites; a layout with more is ordered serpentine and says so (an explicit
``fastest`` there is refused by ``plan_wafer``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from maglevctl.grid.fields import Site, raster, serpentine  # noqa: F401  (raster: re-exported)
from maglevctl.grid.geometry import GridError

Cost = Callable[[Site, Site], float]
_US = 1e-6  # the routing solver works in integer microseconds


def motion_limits(stage):
    """The stage's own limits as an :class:`maglevctl.ir.MotionLimits` (no ``limits`` tightening)."""
    from maglevctl.ir import MotionLimits

    _, _, vel, acc, jerk = stage.limits.as_arrays()
    return MotionLimits(planar_speed_mps=stage.limits.planar_speed_mps, vel=vel, acc=acc, jerk=jerk)


def compiler_cost(stage) -> Cost:
    """Pair cost = the compiler's move time (s) from one site to the next, at the home z and angles."""
    from maglevctl.plan.ptp import line_move_duration  # lazy: pulls in ruckig

    limits = motion_limits(stage)
    home = tuple(stage.home.pose)

    def cost(a: Site, b: Site) -> float:
        return line_move_duration((a.x_m, a.y_m) + home[2:], (b.x_m, b.y_m) + home[2:], limits)

    return cost


def cost_matrix(sites: Sequence[Site], cost: Cost) -> np.ndarray:
    """(n, n) pair move times (s). One ``cost`` call per distinct (|dcol|, |drow|).

    Valid for sites on one lattice and a cost that depends only on |dx| and |dy|, which holds
    for the compiler's rest-to-rest line moves; the value for each key is computed from a real
    site pair, so the pitch is taken from the sites themselves.
    """
    n = len(sites)
    col = np.array([s.col for s in sites])
    row = np.array([s.row for s in sites])
    dc = np.abs(col[:, None] - col[None, :])
    dr = np.abs(row[:, None] - row[None, :])
    key = dc * (int(dr.max(initial=0)) + 1) + dr
    uniq, first = np.unique(key, return_index=True)
    values = np.empty(len(uniq))
    for k, flat in enumerate(first):
        i, j = divmod(int(flat), n)
        values[k] = 0.0 if i == j else cost(sites[i], sites[j])
    m = values[np.searchsorted(uniq, key)]
    np.fill_diagonal(m, 0.0)
    return m


FASTEST_MAX_SITES = 1000
"""Most sites ``fastest`` searches: its matrix is n^2 (about 36 MB as OR-Tools' Python list at
1000 sites), and beyond a thousand sites the 2 s search no longer improves much on the
serpentine."""


def pair_times(path: Sequence[Site], cost: Cost) -> float:
    """Total move time (s) of visiting ``path`` in order, one ``cost`` call per distinct
    (|dcol|, |drow|) step (the lattice argument of ``cost_matrix``), without a matrix."""
    memo: dict[tuple[int, int], float] = {}
    total = 0.0
    for a, b in zip(path, path[1:]):
        key = (abs(a.col - b.col), abs(a.row - b.row))
        if key not in memo:
            memo[key] = cost(a, b)
        total += memo[key]
    return total


def path_time(path: Sequence[int], m: np.ndarray) -> float:
    """Total move time (s) of a path given as indices into the matrix."""
    p = np.asarray(path)
    return float(m[p[:-1], p[1:]].sum()) if len(p) > 1 else 0.0


SOLUTION_LIMIT = 25
"""Guided local search stops after this many solutions: a fixed effort, so the same sites
always give the same path (a wall-clock limit alone would depend on the machine's load)."""


def solve_fastest(m: np.ndarray, start: Sequence[int], time_limit_s: float = 2.0,
                  solution_limit: int = SOLUTION_LIMIT) -> tuple[list[int], str]:
    """Open path over all nodes of ``m`` minimising the summed pair cost.

    ``start`` (a permutation) seeds the search and is returned unchanged when the solver
    does not beat it. The search stops after ``solution_limit`` solutions or, as a safety
    cap, after ``time_limit_s`` (then the result may depend on the machine's speed; the
    note says so). Returns (path, note on what the solver did).
    """
    import time

    n = len(m)
    if n <= 2:
        return list(start), "trivial"
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    us = np.rint(m / _US).astype(np.int64)
    full = np.zeros((n + 1, n + 1), dtype=np.int64)  # node 0: the free start/end
    full[1:, 1:] = us
    manager = pywrapcp.RoutingIndexManager(n + 1, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(full.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(time_limit_s * 1000)))
    params.solution_limit = solution_limit
    initial = routing.ReadAssignmentFromRoutes([[int(i) + 1 for i in start]], True)
    t0 = time.perf_counter()
    sol = routing.SolveFromAssignmentWithParameters(initial, params) if initial else routing.SolveWithParameters(params)
    capped = time.perf_counter() - t0 >= 0.95 * time_limit_s
    if sol is None:
        return list(start), "OR-Tools found no solution; serpentine kept"
    path, idx = [], routing.Start(0)
    while not routing.IsEnd(idx):
        node = manager.IndexToNode(idx)
        if node:
            path.append(node - 1)
        idx = sol.Value(routing.NextVar(idx))
    if sorted(path) != list(range(n)) or path_time(path, m) >= path_time(start, m):
        return list(start), "OR-Tools guided local search did not beat the serpentine; serpentine kept"
    how = f"stopped by the {time_limit_s:g} s cap" if capped else f"{solution_limit} solutions"
    return path, f"OR-Tools guided local search from the serpentine ({how})"


@dataclass(frozen=True, slots=True)
class OrderResult:
    paths: dict[str, list[Site]]
    times_s: dict[str, float]
    solver: str


def order_sites(sites: Sequence[Site], orders: Sequence[str], cost: Cost, time_limit_s: float = 2.0) -> OrderResult:
    """Each requested order of ``sites`` with its total move time (s) under ``cost``."""
    sites = list(sites)
    paths = {"raster": raster(sites), "serpentine": serpentine(sites)}
    times = {k: pair_times(p, cost) for k, p in paths.items()}
    solver = ""
    if "fastest" in orders:
        if len(sites) > FASTEST_MAX_SITES:
            paths["fastest"], times["fastest"] = paths["serpentine"], times["serpentine"]
            solver = (f"not searched: {len(sites)} sites, more than the {FASTEST_MAX_SITES} it searches; "
                      "the serpentine is given")
        else:
            index = {(s.col, s.row): i for i, s in enumerate(sites)}
            m = cost_matrix(sites, cost)
            path, solver = solve_fastest(m, [index[(s.col, s.row)] for s in paths["serpentine"]], time_limit_s)
            paths["fastest"] = [sites[i] for i in path]
            times["fastest"] = path_time(path, m)
    return OrderResult({k: paths[k] for k in orders}, {k: times[k] for k in orders}, solver)


def check_fastest(order: str, n_sites: int) -> None:
    """Raise GridError when ``fastest`` is asked of more sites than it searches."""
    if order == "fastest" and n_sites > FASTEST_MAX_SITES:
        raise GridError(f"order fastest searches at most {FASTEST_MAX_SITES} sites; this layout has "
                        f"{n_sites} reachable sites (use serpentine or raster)")


def by_move_time(order: str, sites: Sequence[Site], cost: Cost, time_limit_s: float = 2.0) -> list[int]:
    """The ordering pass for one set of sites: the path of ``order`` under ``cost``, as indices
    into ``sites`` (the reachable exposed fields in layout order, as the lowering of a
    ``wafer`` statement lists them). The same path as ``plan_wafer(..., order=order)``'s.
    Raises GridError for a ``fastest`` of more than FASTEST_MAX_SITES sites."""
    check_fastest(order, len(sites))
    sites = list(sites)
    path = order_sites(sites, (order,), cost, time_limit_s=time_limit_s).paths[order]
    index = {(s.col, s.row): i for i, s in enumerate(sites)}
    return [index[(s.col, s.row)] for s in path]

