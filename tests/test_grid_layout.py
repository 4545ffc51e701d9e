"""Wafer layout: die counts against hand-checked layouts, flats, notch, offsets, bad input."""

import math

import numpy as np
import pytest

from maglevctl.grid.layout import GridError, Wafer, complete_mask, dpw_estimate, plan_wafer

mm = 1e-3


def plan(stage, d, field, **kw):
    kw.setdefault("order", "raster")
    return plan_wafer(stage, d * mm, tuple(f * mm for f in field), **kw)


# 100 mm wafer, 10 mm fields, 3 mm edge, no flat: usable radius 47 mm, 47^2 = 2209.
# A field is complete when its far corner (a, b) has a^2 + b^2 <= 2209.
# centre offset: far corners a, b in {5, 15, 25, 35, 45} (|col| = 0..4).
#   |col| 0 (a=5):  b^2 <= 2184 -> b <= 45 -> 9 rows
#   |col| 1 (a=15): b^2 <= 1984 -> b <= 35 -> 7 rows, two columns -> 14
#   |col| 2 (a=25): b^2 <= 1584 -> b <= 35 -> 7 rows, x2 -> 14
#   |col| 3 (a=35): b^2 <= 984  -> b <= 25 -> 5 rows, x2 -> 10
#   |col| 4 (a=45): b^2 <= 184  -> b = 5   -> 1 row,  x2 -> 2          total 49
# half offset: a, b in {10, 20, 30, 40}, two cells each side:
#   a=10: b <= 40 -> 8 rows; a=20: b <= 40 (400+1600=2000) -> 8; a=30: b <= 30 -> 6;
#   a=40: b <= 20 -> 4; per side 26, total 52
# half-x: a in {10, 20, 30, 40} (x2 sides), b in {5..45} as rows:
#   a=10: b <= 45 -> 9; a=20: b^2 <= 1809 -> b <= 35 -> 7; a=30: b^2 <= 1309 -> 7;
#   a=40: b^2 <= 609 -> b <= 15 -> 3; per side 26, total 52 (half-y the same by symmetry)
@pytest.mark.parametrize("offset, count", [("center", 49), ("half", 52), ("half-x", 52), ("half-y", 52)])
def test_100mm_10mm_no_flat_by_corner_test(stage, offset, count):
    lay = plan(stage, 100, (10, 10), edge_m=3 * mm, flat="none", offset=offset)
    assert lay.count == count


# The SEMI M1 100 mm flat is 32.5 mm: flat line y = -sqrt(50^2 - 16.25^2) = -47.286 mm, so a
# field must start at y >= -44.286 mm. centre: the lone field of row -4 (y from -45) is lost -> 48.
# half-x: row -4 (y from -45) holds cols -1 and 0 -> both lost -> 50. half-y: the lowest row
# starts at y = -40 -> nothing lost -> 52. half: lowest row starts at -40 -> 52.
@pytest.mark.parametrize("offset, count", [("center", 48), ("half-x", 50), ("half-y", 52), ("half", 52)])
def test_100mm_semi_flat(stage, offset, count):
    lay = plan(stage, 100, (10, 10), edge_m=3 * mm, flat="auto", offset=offset)
    assert lay.wafer.flat_m == pytest.approx(32.5 * mm)
    assert lay.count == count


def test_rectangular_field(stage):
    # 50 mm wafer, 10 x 5 mm fields, no edge, centred: R^2 = 625.
    # a (x far) in {5, 15, 25}, b (y far) in {2.5, 7.5, ..., 22.5}:
    #   a=5:  b^2 <= 600 -> b <= 22.5 -> 9 rows; a=15: b^2 <= 400 -> b <= 17.5 -> 7 rows x2 = 14;
    #   a=25: nothing. Total 23.
    lay = plan(stage, 50, (10, 5), edge_m=0.0, flat="none", offset="center")
    assert lay.count == 23


def test_scribe_sets_the_pitch(stage):
    # 50 mm wafer, 10 mm field + 2 mm scribe -> pitch 12 mm; centred, no edge, R^2 = 625:
    # far corners 5 + 12k: a=5: b <= 17 -> 3 rows; a=17: b^2 <= 336 -> b <= 17 -> 3 rows x2. Total 9.
    lay = plan(stage, 50, (10, 10), scribe_m=2 * mm, edge_m=0.0, flat="none", offset="center")
    assert lay.count == 9
    assert lay.pitch_m == pytest.approx((12 * mm, 12 * mm))
    pos = {(s.col, s.row): (s.x_m, s.y_m) for s in lay.sites}
    assert pos[(1, -1)] == pytest.approx((12 * mm, -12 * mm))


def test_auto_offset_keeps_most_fields(stage):
    lay = plan(stage, 100, (10, 10), edge_m=3 * mm, flat="none", offset="auto")
    std = [lay.offset_counts[k] for k in ("center", "half-x", "half-y", "half")]
    assert std == [49, 52, 52, 52]
    assert lay.count == max(lay.offset_counts.values()) >= 52
    # the layout really is that count at the chosen offset
    again = plan(stage, 100, (10, 10), edge_m=3 * mm, flat="none", offset=(lay.offset_m[0], lay.offset_m[1]))
    assert again.count == lay.count


def test_origin_and_plus_y_away_from_flat(stage):
    lay = plan(stage, 100, (10, 10), edge_m=3 * mm, flat="auto", offset="center")
    by = {(s.col, s.row): s for s in lay.sites}
    assert (by[(0, 0)].x_m, by[(0, 0)].y_m) == (0.0, 0.0)
    assert by[(0, 4)].y_m == pytest.approx(40 * mm)  # top kept, bottom (flat side) lost
    assert (0, -4) not in by


def test_wafer_offset_moves_sites_and_reachability(stage):
    lay = plan(stage, 100, (10, 10), offset="center", flat="none", wafer_offset_m=(25 * mm, -3 * mm))
    s = next(s for s in lay.sites if (s.col, s.row) == (0, 0))
    assert (s.x_m, s.y_m) == pytest.approx((25 * mm, -3 * mm))
    # of the 49 centred fields only (4, 0), at x = 40 mm on the wafer, lands beyond +60 mm (65 mm);
    # (3, *) sit at 55 mm and (-4, 0) at -15 mm
    assert [(u.col, u.row) for u in lay.unreachable] == [(4, 0)]
    assert lay.unreachable[0].x_m == pytest.approx(65 * mm)


def test_150mm_wafer_has_unreachable_sites(stage):
    lay = plan(stage, 150, (10, 10), offset="half-x")
    fields = lay.sites + lay.unreachable  # every complete field
    far = [s for s in fields if abs(s.x_m) > 60 * mm or abs(s.y_m) > 60 * mm]
    assert len(lay.unreachable) == len(far) > 0 and lay.count == len(fields)
    with pytest.raises(GridError, match=rf"{len(far)} of {lay.count} complete fields lie outside the stage travel"):
        lay.require_reachable()


@pytest.mark.slow
@pytest.mark.parametrize("order", ["raster", "serpentine", "fastest"])
def test_unreachable_sites_are_in_no_order_and_no_move_time(stage, order):
    """A site the stage cannot reach is listed apart, not visited: every order and every move
    time covers the reachable sites alone."""
    from maglevctl.grid import order as ordering

    lay = plan(stage, 150, (10, 10), offset="half-x", order=order, compare=True)
    far = {(s.col, s.row) for s in lay.unreachable}
    assert len(far) == 6  # x = +-65 mm, rows -1..1 (the half-x centres beyond +-60 mm)
    assert all(abs(s.x_m) > 60 * mm for s in lay.unreachable)
    assert not far & {(s.col, s.row) for s in lay.sites}
    assert all(abs(s.x_m) <= 60 * mm and abs(s.y_m) <= 60 * mm for s in lay.sites)
    assert lay.count == len(lay.sites) + 6 == 138
    # the reported totals are the compiler's over the reachable sites only
    cost = ordering.compiler_cost(stage)
    assert lay.move_time_s == pytest.approx(sum(cost(a, b) for a, b in zip(lay.sites, lay.sites[1:])), abs=1e-9)
    res = ordering.order_sites(lay.sites, ("raster", "serpentine"), cost)
    for k in ("raster", "serpentine"):
        assert lay.move_times_s[k] == pytest.approx(res.times_s[k], abs=1e-9)


def test_a_wafer_off_the_stage_has_no_order(stage):
    lay = plan(stage, 50, (10, 10), offset="center", wafer_offset_m=(200 * mm, 0.0))
    assert lay.sites == [] and lay.count == len(lay.unreachable) > 0
    assert lay.move_time_s == 0.0


def test_notch_removes_the_field_at_its_tip(stage):
    # 50 mm wafer, 2 mm fields, 0.5 mm edge, grid offset (0, -0.6 mm): cell (0, -11) spans
    # x in [-1, 1], y in [-23.6, -21.6]. Its far corner (1, 23.6) is inside 24.5 mm, so it is
    # complete without a notch; the notch tip sits at (0, -24), 0.4 mm < 0.5 mm below it.
    # Cells (+-1, -11) are 1.08 mm from the tip and 0.99 mm from the 45 deg sides: kept.
    kw = dict(edge_m=0.5 * mm, offset=(0.0, -0.6 * mm))
    plain = plan(stage, 50, (2, 2), flat="none", **kw)
    notched = plan(stage, 50, (2, 2), notch=True, **kw)
    a = {(s.col, s.row) for s in plain.sites}
    b = {(s.col, s.row) for s in notched.sites}
    assert a - b == {(0, -11)} and b <= a


def _points_triangle_distance(p, tri):
    """Distance (n,) from points p (n, 2) to the triangle's boundary."""
    a, b, c = (np.asarray(v) for v in tri)
    d = np.full(len(p), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip((p - u) @ (v - u) / np.dot(v - u, v - u), 0, 1)
        d = np.minimum(d, np.linalg.norm(p - (u + t[:, None] * (v - u)), axis=1))
    return d


@pytest.mark.slow
def test_notch_test_matches_brute_force():
    # Independent check of the rectangle-to-notch distance: sample each rectangle's boundary
    # (the closest point to a convex triangle lies on it) and skip cases near the threshold.
    wf = Wafer(0.05, 0.5e-3, None, True)
    ax, ay = wf.notch_apex
    tri = [(ax, ay), (ax - 1e-3, ay - 1e-3), (ax + 1e-3, ay - 1e-3)]
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(400):
        cx, cy = rng.uniform(-3e-3, 3e-3), rng.uniform(-23.5e-3, -19e-3)
        w, h = rng.uniform(0.5e-3, 3e-3, size=2)
        s = np.linspace(0, 1, 401)
        x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
        pts = np.concatenate([
            np.column_stack([x0 + s * w, np.full_like(s, y0)]), np.column_stack([x0 + s * w, np.full_like(s, y1)]),
            np.column_stack([np.full_like(s, x0), y0 + s * h]), np.column_stack([np.full_like(s, x1), y0 + s * h]),
        ])
        if np.hypot(pts[:, 0], pts[:, 1]).max() > wf.usable_radius_m:
            continue
        dist = _points_triangle_distance(pts, tri).min()
        inside = bool(np.any(pts[:, 1] < ay - np.abs(pts[:, 0])))
        if abs(dist - wf.edge_m) < 2e-5:
            continue
        expect = dist >= wf.edge_m and not inside
        assert bool(complete_mask(wf, np.array([cx]), np.array([cy]), w, h)[0]) == expect
        checked += 1
    assert checked > 200


def test_flat_auto_and_notch_choices(stage):
    assert plan(stage, 150, (10, 10)).wafer.flat_m == pytest.approx(57.5 * mm)
    assert plan(stage, 50, (5, 5)).wafer.flat_m == pytest.approx(15.88 * mm)
    w200 = plan(stage, 200, (10, 10)).wafer
    assert w200.notch and w200.flat_m is None
    w90 = plan(stage, 90, (10, 10)).wafer  # no SEMI M1 size: plain disc
    assert not w90.notch and w90.flat_m is None
    assert plan(stage, 100, (10, 10), flat=20 * mm).wafer.flat_m == pytest.approx(20 * mm)


def test_dpw_estimate_formula(stage):
    lay = plan(stage, 100, (10, 10), scribe_m=0.1 * mm, edge_m=3 * mm)
    d, s = 94 * mm, (10.1 * mm) ** 2
    assert lay.dpw_estimate == pytest.approx(math.pi * d * d / (4 * s) - math.pi * d / math.sqrt(2 * s))
    assert dpw_estimate(0.3, 1e-4) == pytest.approx(706.858 - 66.643, abs=1e-2)


@pytest.mark.parametrize(
    "args, kw, needle",
    [
        ((100, (120, 10)), {}, "field 120 x 10 mm is larger than the 100 mm wafer"),
        ((100, (10, 10)), {"edge_m": 50 * mm}, "edge exclusion 50 mm is half the wafer diameter"),
        ((100, (10, 10)), {"edge_m": -1 * mm}, "edge exclusion must be zero or a positive length"),
        ((0, (10, 10)), {}, "wafer diameter must be a positive length"),
        ((100, (0, 10)), {}, "field width must be a positive length"),
        ((100, (10, -2)), {}, "field height must be a positive length"),
        ((100, (10, 10)), {"scribe_m": -0.1 * mm}, "scribe must be zero or a positive length"),
        ((100, (10, 10)), {"flat": 120 * mm}, "flat length 120 mm must be shorter than the wafer diameter"),
        ((100, (10, 10)), {"flat": 30 * mm, "notch": True}, "either a flat length or --notch"),
        ((100, (10, 10)), {"offset": "middle"}, "offset must be one of auto, center"),
        ((100, (10, 10)), {"order": "zigzag"}, "order must be one of raster, serpentine, fastest"),
        ((100, (70, 70)), {"edge_m": 3 * mm}, "no complete 70 x 70 mm field fits"),
    ],
)
def test_bad_input_messages(stage, args, kw, needle):
    with pytest.raises(GridError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        plan(stage, *args, **kw)
