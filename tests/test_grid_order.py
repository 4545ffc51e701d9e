"""Exposure orders: same sites in every order, and fastest never slower than serpentine
under the compiler's own move times (recomputed here move by move, not from the matrix)."""

import numpy as np
import pytest

from maglevctl.grid import order as ordering
from maglevctl.grid.layout import Site, plan_wafer
from maglevctl.plan.ptp import line_move_duration

mm = 1e-3


def compiler_total(stage, path):
    lim = ordering.motion_limits(stage)
    z = tuple(stage.home.pose[2:])
    return sum(line_move_duration((a.x_m, a.y_m) + z, (b.x_m, b.y_m) + z, lim) for a, b in zip(path, path[1:]))


@pytest.fixture(scope="module")
def layouts(stage):
    kw = dict(compare=True)
    return {
        "100/10": plan_wafer(stage, 100 * mm, (10 * mm, 10 * mm), order="fastest", **kw),
        "75/6x8": plan_wafer(stage, 75 * mm, (6 * mm, 8 * mm), scribe_m=0.1 * mm, order="fastest", **kw),
        "50/4 notch": plan_wafer(stage, 50 * mm, (4 * mm, 4 * mm), notch=True, order="fastest", **kw),
    }


@pytest.mark.slow
@pytest.mark.parametrize("name", ["100/10", "75/6x8", "50/4 notch"])
def test_orders_are_permutations_of_the_same_sites(stage, layouts, name):
    lay = layouts[name]
    keys = sorted((s.col, s.row) for s in lay.sites)
    assert len(set(keys)) == lay.count
    res = ordering.order_sites(lay.sites, ("raster", "serpentine", "fastest"), ordering.compiler_cost(stage))
    for path in res.paths.values():
        assert sorted((s.col, s.row) for s in path) == keys
        assert len(path) == lay.count


@pytest.mark.slow
@pytest.mark.parametrize("name", ["100/10", "75/6x8", "50/4 notch"])
def test_fastest_never_slower_than_serpentine_under_compiler_times(stage, layouts, name):
    lay = layouts[name]
    res = ordering.order_sites(lay.sites, ("raster", "serpentine", "fastest"), ordering.compiler_cost(stage))
    t = {k: compiler_total(stage, p) for k, p in res.paths.items()}
    assert t["fastest"] <= t["serpentine"] + 1e-12
    assert t["serpentine"] < t["raster"]  # serpentine saves the long row returns
    # the reported totals are the compiler's totals
    for k in t:
        assert res.times_s[k] == pytest.approx(t[k], abs=1e-9)
    assert lay.move_time_s == pytest.approx(compiler_total(stage, lay.sites), abs=1e-9)


def test_raster_and_serpentine_shapes():
    sites = [Site(c, r, c * 1e-2, r * 1e-2) for r in (1, 0, -1) for c in (-1, 0, 1)]
    rast = [(s.col, s.row) for s in ordering.raster(sites)]
    serp = [(s.col, s.row) for s in ordering.serpentine(sites)]
    assert rast == [(-1, 1), (0, 1), (1, 1), (-1, 0), (0, 0), (1, 0), (-1, -1), (0, -1), (1, -1)]
    assert serp == [(-1, 1), (0, 1), (1, 1), (1, 0), (0, 0), (-1, 0), (-1, -1), (0, -1), (1, -1)]


@pytest.mark.slow
def test_cost_matrix_matches_direct_calls(stage, layouts):
    sites = layouts["75/6x8"].sites
    cost = ordering.compiler_cost(stage)
    m = ordering.cost_matrix(sites, cost)
    rng = np.random.default_rng(0)
    for i, j in rng.integers(0, len(sites), size=(40, 2)):
        assert m[i, j] == cost(sites[i], sites[j])
    assert np.array_equal(m, m.T) and np.all(np.diag(m) == 0)
    # whole 200 us cycles, as the compiler plans them
    assert np.allclose(np.round(m / 2e-4) * 2e-4, m, atol=1e-12)


def test_solver_keeps_the_start_when_it_cannot_improve():
    # three collinear points visited in order: already optimal
    m = np.array([[0, 1, 2], [1, 0, 1], [2, 1, 0]], dtype=float)
    path, note = ordering.solve_fastest(m, [0, 1, 2])
    assert path == [0, 1, 2] and "serpentine kept" in note
    # a bad start is improved to the optimum (total 2)
    path, _ = ordering.solve_fastest(m, [1, 0, 2])
    assert ordering.path_time(path, m) == 2.0


def test_injected_cost_is_used(stage):
    # a cost that makes x moves free: the best path only pays the row changes
    free_x = lambda a, b: abs(a.y_m - b.y_m) * 100.0
    lay = plan_wafer(stage, 100 * mm, 10 * mm, order="serpentine", cost=free_x, compare=True)
    rows = sorted({s.row for s in lay.sites})
    assert lay.move_times_s["serpentine"] == pytest.approx((rows[-1] - rows[0]) * 10 * mm * 100.0)


def test_large_layouts_skip_the_fastest_search(stage, monkeypatch):
    """Above FASTEST_MAX_SITES no n x n matrix is built: fastest is the serpentine, said so,
    and an explicit --order fastest is refused with the count."""
    from maglevctl.grid.layout import GridError

    monkeypatch.setattr(ordering, "FASTEST_MAX_SITES", 20)
    monkeypatch.setattr(ordering, "cost_matrix", lambda *a: pytest.fail("matrix built"))
    lay = plan_wafer(stage, 100 * mm, (10 * mm, 10 * mm), order="serpentine", compare=True)
    assert lay.move_times_s["fastest"] == lay.move_times_s["serpentine"]
    assert "not searched" in lay.solver and str(len(lay.sites)) in lay.solver
    with pytest.raises(GridError, match="at most 20 sites"):
        plan_wafer(stage, 100 * mm, (10 * mm, 10 * mm), order="fastest")


@pytest.mark.slow
def test_a_narrow_field_grid_runs_in_bounded_memory():
    """10 um x 12 mm fields on a 100 mm wafer: 49,597 sites. It used to build a 49,597^2
    matrix and 1024 x 1e5 offset arrays (tens of GB); now it finishes in a few seconds."""
    import subprocess
    import sys

    code = ("from maglevctl.cli import cli\n"
            "try:\n    cli(['grid', '--wafer', '100mm', '--field', '10umx12mm'], prog_name='maglevctl')\n"
            "except SystemExit as e:\n    assert e.code in (0, None), e.code\n"
            # the child's own peak (VmHWM, KB): its ru_maxrss would include the pytest process's
            # size at the fork, which Linux carries across exec
            "import re, sys\nprint(re.search(r'VmHWM:\\s*(\\d+)', open('/proc/self/status').read()).group(1), "
            "file=sys.stderr)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "complete fields: 49597" in p.stderr  # the summary; the site CSV is on stdout
    assert p.stdout.count("\n") > 40_000
    assert int(p.stderr.strip().splitlines()[-1]) < 600 * 1024  # KB: well under a GB


def test_blocked_offset_counts_equal_one_block(stage, monkeypatch):
    from maglevctl.grid import count as C
    from maglevctl.grid import layout as L

    wafer = L.resolve_wafer(100 * mm, 3 * mm, "auto", False)
    offs = np.array([[0.0, 0.0], [1 * mm, 2 * mm], [5 * mm, 5 * mm], [9.9 * mm, 0.1 * mm]])
    whole = L.count_complete(wafer, offs, (10 * mm, 10 * mm), (10 * mm, 10 * mm))
    monkeypatch.setattr(C, "_COUNT_BLOCK", 1)  # one offset per block
    assert np.array_equal(L.count_complete(wafer, offs, (10 * mm, 10 * mm), (10 * mm, 10 * mm)), whole)
