"""Dies in the field and the partial-field policy, against an independent brute-force count.

The reference below shares no code with maglevctl.grid: it walks every cell and every die in
plain Python, with its own die arithmetic (dies added one at a time while they still fit),
and tests completeness on the four corners (exact for a disc and a flat: the farthest point
of a rectangle from the centre, and its lowest point, are corners). A rectangle that touches
the usable edge counts as inside, with the layout's 1 nm of slack (1e-6 mm here).
"""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maglevctl.grid.dies import die_grid
from maglevctl.grid.layout import GridError, plan_wafer

mm = 1e-3
TOUCH = 1e-6  # mm: the layout's slack for a rectangle that touches the edge


def brute_dies(D, edge, flat, field, scribe, die, die_scribe, offset, policy):
    """(complete fields, exposed fields, complete dies on exposed fields, {(col,row): dies} of
    partial fields). Lengths in mm; ``flat`` a chord length or None; ``die`` None = the field."""
    R, Ru = D / 2, D / 2 - edge
    fy = -math.sqrt(R * R - flat * flat / 4) if flat else -math.inf
    fw, fh = field
    dw, dh = die if die else field
    ds = die_scribe if die else 0.0

    def fit(size, d):
        n = 0
        while (n + 1) * d + n * ds <= size + 1e-9:
            n += 1
        return n

    nx, ny = fit(fw, dw), fit(fh, dh)
    x_first = -(nx * dw + (nx - 1) * ds) / 2 + dw / 2  # centre of the leftmost die
    y_first = -(ny * dh + (ny - 1) * ds) / 2 + dh / 2

    def complete(cx, cy, w, h):
        corners = [(cx + sx * w / 2, cy + sy * h / 2) for sx in (-1, 1) for sy in (-1, 1)]
        return (all(x * x + y * y <= (Ru + TOUCH) ** 2 for x, y in corners)
                and cy - h / 2 >= fy + edge - TOUCH)

    def touches(cx, cy, w, h):
        nx_, ny_ = min(max(0.0, cx - w / 2), cx + w / 2), min(max(0.0, cy - h / 2), cy + h / 2)
        return math.hypot(nx_, ny_) < R and cy + h / 2 > fy

    px, py = fw + scribe, fh + scribe
    n = int(D / min(px, py)) + 3
    fields = exposed = dies = 0
    partial = {}
    for col in range(-n, n + 1):
        for row in range(-n, n + 1):
            cx, cy = offset[0] + col * px, offset[1] + row * py
            if not touches(cx, cy, fw, fh):
                continue
            held = sum(complete(cx + x_first + i * (dw + ds), cy + y_first + j * (dh + ds), dw, dh)
                       for i in range(nx) for j in range(ny))
            if complete(cx, cy, fw, fh):
                fields += 1
                exposed += 1
                dies += held
            else:
                partial[(col, row)] = held
                if policy == "expose" and held:
                    exposed += 1
                    dies += held
    return fields, exposed, dies, partial


def layout(stage, D, edge, flat, field, scribe, die, die_scribe, offset, policy):
    return plan_wafer(stage, D * mm, (field[0] * mm, field[1] * mm), scribe_m=scribe * mm, edge_m=edge * mm,
                      flat="none" if flat is None else flat * mm,
                      offset=offset if isinstance(offset, str) else (offset[0] * mm, offset[1] * mm),
                      die_m=None if die is None else (die[0] * mm, die[1] * mm), die_scribe_m=die_scribe * mm,
                      partial=policy, order="raster")


CASES = [
    # D, edge, flat, field, scribe, die, die scribe, offset (mm), policy
    (100, 3, None, (10, 10), 0.0, (5, 5), 0.0, (0, 0), "skip"),          # 2 x 2 dies, no scribe
    (100, 3, None, (10, 10), 0.0, (5, 5), 0.0, (0, 0), "expose"),
    (100, 3, None, (10, 10), 0.2, (4.9, 4.9), 0.2, (1.3, -2.1), "skip"),  # 2 x 2 dies with scribe
    (100, 3, None, (10, 10), 0.2, (4.9, 4.9), 0.2, (1.3, -2.1), "expose"),
    (100, 3, 32.5, (10, 10), 0.1, (4.95, 4.95), 0.1, (2.5, 2.5), "skip"),  # with the SEMI flat
    (100, 3, 32.5, (10, 10), 0.1, (4.95, 4.95), 0.1, (2.5, 2.5), "expose"),
    (100, 1, 32.5, (12, 8), 0.0, (5.9, 3.9), 0.2, (0.7, 3.31), "expose"),  # edge exclusions 1, 5, 8 mm
    (100, 5, 32.5, (12, 8), 0.0, (5.9, 3.9), 0.2, (0.7, 3.31), "expose"),
    (100, 8, None, (12, 8), 0.0, (5.9, 3.9), 0.2, (0.7, 3.31), "expose"),
    (100, 8, None, (12, 8), 0.0, (5.9, 3.9), 0.2, (0.7, 3.31), "skip"),
    (75, 2, 22.22, (10, 10), 0.0, (3.2, 3.2), 0.1, (0, 0), "expose"),     # 3 x 3 dies
    (100, 3, None, (10, 10), 0.0, None, 0.0, (0, 0), "expose"),           # no die: the field is the die
    # corners of fields (+-4, -3) land exactly on the 25 mm edge: touching counts as complete
    (50, 0, None, (4, 4), 0.5, (3.999, 3.999), 0.0, (0, 0.5), "skip"),
]


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}mm-e{c[1]}-{'flat' if c[2] else 'disc'}-{c[5]}-{c[8]}"
                                              for c in CASES])
def test_die_counts_equal_the_brute_force(stage, case):
    fields, exposed, dies, partial = brute_dies(*case)
    lay = layout(stage, *case)
    assert (lay.count, len(lay.exposed), lay.die_count) == (fields, exposed, dies)
    assert {(s.col, s.row): s.dies for s in lay.partial} == partial
    if case[8] == "skip":
        assert not lay.exposed_partial
    else:
        assert {(s.col, s.row) for s in lay.exposed_partial} == {k for k, v in partial.items() if v}


def test_the_2x2_reticle_numbers(stage):
    # the figures the docs quote: 100 mm wafer, SEMI flat, 3 mm edge, 10 mm field of 2 x 2 dies
    case = (100, 3, 32.5, (10, 10), 0.1, (4.95, 4.95), 0.1, (2.5, 2.5), "skip")
    lay = layout(stage, *case)
    assert lay.dies.per_field == 4 and lay.die_count == 4 * lay.count
    expose = layout(stage, *case[:-1], "expose")
    assert expose.die_count > lay.die_count and expose.count == lay.count
    assert expose.die_count - lay.die_count == sum(s.dies for s in expose.exposed_partial)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(
    D=st.sampled_from([50, 75, 100]),
    edge=st.floats(0.0, 6.0),
    flat=st.booleans(),
    fw=st.floats(4.0, 16.0), fh=st.floats(4.0, 16.0), scribe=st.floats(0.0, 0.5),
    nx=st.integers(1, 3), ny=st.integers(1, 3), die_scribe=st.floats(0.0, 0.3),
    ox=st.floats(-5.0, 5.0), oy=st.floats(-5.0, 5.0),
    policy=st.sampled_from(["skip", "expose"]),
)
def test_die_counts_property(stage, D, edge, flat, fw, fh, scribe, nx, ny, die_scribe, ox, oy, policy):
    die = ((fw + die_scribe) / nx - die_scribe - 1e-3, (fh + die_scribe) / ny - die_scribe - 1e-3)
    if min(die) <= 0.1:
        return
    flat_len = {50: 15.88, 75: 22.22, 100: 32.5}[D] if flat else None
    case = (D, edge, flat_len, (fw, fh), scribe, die, die_scribe, (ox, oy), policy)
    fields, exposed, dies, _ = brute_dies(*case)
    try:
        lay = layout(stage, *case)
    except GridError as exc:
        assert exposed == 0, exc  # the layout refuses a wafer with nothing to expose
        return
    assert (lay.count, len(lay.exposed), lay.die_count) == (fields, exposed, dies)
    assert lay.dies.per_field == nx * ny


def test_auto_offset_maximises_dies_not_fields(stage):
    # 2 x 2 dies, expose: the auto offset holds at least as many dies as every offset the
    # brute force tries, and its own count is the brute force's at that offset
    base = (100, 3, 32.5, (10, 10), 0.1, (4.95, 4.95), 0.1)
    lay = layout(stage, *base, "auto", "expose")
    assert lay.offset_metric == "dies"
    at_auto = brute_dies(*base, (lay.offset_m[0] / mm, lay.offset_m[1] / mm), "expose")[2]
    assert lay.die_count == at_auto == max(lay.offset_counts.values())
    tried = [(0, 0), (5.05, 0), (0, 5.05), (5.05, 5.05), (1.7, 3.9), (8.2, 0.4), (3.3, 6.6)]
    assert all(brute_dies(*base, o, "expose")[2] <= at_auto for o in tried)


def test_die_grid_fit_and_errors():
    g = die_grid((10 * mm, 10 * mm), (4.95 * mm, 4.95 * mm), 0.1 * mm)  # exactly fills the field
    assert (g.nx, g.ny, g.per_field) == (2, 2, 4)
    assert die_grid((10 * mm, 10 * mm), 5 * mm, 0.1 * mm).per_field == 1  # 5 + 0.1 + 5 > 10
    off = g.offsets_m / mm
    assert off.ravel().tolist() == pytest.approx([-2.525, -2.525, 2.525, -2.525, -2.525, 2.525, 2.525, 2.525])
    assert die_grid((10 * mm, 8 * mm)).is_field
    with pytest.raises(GridError, match=r"die 12 x 5 mm does not fit in the 10 x 8 mm field"):
        die_grid((10 * mm, 8 * mm), (12 * mm, 5 * mm))
    with pytest.raises(GridError, match="a die scribe \\(0.1 mm\\) needs a die size"):
        die_grid((10 * mm, 8 * mm), None, 0.1 * mm)
    with pytest.raises(GridError, match="die width must be a positive length"):
        die_grid((10 * mm, 8 * mm), (0.0, 5 * mm))
    with pytest.raises(GridError, match="die scribe must be zero or a positive length"):
        die_grid((10 * mm, 8 * mm), (2 * mm, 2 * mm), -1 * mm)


def test_bad_partial_policy(stage):
    with pytest.raises(GridError, match="partial must be one of skip, expose, got 'all'"):
        plan_wafer(stage, 100 * mm, 10 * mm, partial="all")


@pytest.mark.slow
def test_many_dies_search_a_coarser_grid_and_stay_exact(stage):
    # 400 dies per field, partial fields exposed: each offset costs ~1e5 die tests, so the
    # search takes 16 x 16 steps instead of 32 x 32; the count at the offset it picks is exact
    case = (150, 3, None, (10, 10), 0.0, (0.5, 0.5), 0.0)
    lay = layout(stage, *case, "auto", "expose")
    assert lay.dies.per_field == 400 and lay.offset_steps == 16
    at = (lay.offset_m[0] / mm, lay.offset_m[1] / mm)
    assert lay.die_count == brute_dies(*case, at, "expose")[2] == max(lay.offset_counts.values())
    assert layout(stage, *case, "auto", "skip").offset_steps == 32  # skip counts fields: no die tests


def test_too_many_dies_are_refused(stage):
    with pytest.raises(GridError, match=r"2,500 dies per field .* at most 2,000,000 are laid out"):
        plan_wafer(stage, 300 * mm, 10 * mm, die_m=0.2 * mm)


def _mask_count(wafer, offsets, pitch, field_wh):
    """The complete-field count by the full mask over every cell (the reference of the row counter)."""
    from maglevctl.grid.count import _cells
    from maglevctl.grid.geometry import complete_mask

    c, r = _cells(wafer, (0.0, 0.0), pitch, field_wh)
    cx = offsets[:, :1] + c[None, :] * pitch[0]
    cy = offsets[:, 1:] + r[None, :] * pitch[1]
    return complete_mask(wafer, cx, cy, *field_wh).sum(axis=1)


@settings(max_examples=60, deadline=None)
@given(D=st.sampled_from([50, 75, 100, 150, 200, 300]), edge=st.sampled_from([0.0, 0.5, 3.0, 5.0]),
       shape=st.sampled_from(["none", "auto", "notch"]), fw=st.floats(1.0, 30.0), fh=st.floats(1.0, 30.0),
       scribe=st.sampled_from([0.0, 0.1, 0.25]), seed=st.integers(0, 2**16))
def test_row_counter_equals_the_full_mask(D, edge, shape, fw, fh, scribe, seed):
    """count_complete counts fields row by row; it must agree with the mask on every cell,
    including the round offsets (centre, half) where corners land exactly on the circle."""
    import numpy as np

    from maglevctl.grid.count import count_complete
    from maglevctl.grid.layout import resolve_wafer

    wafer = resolve_wafer(D * mm, edge * mm, "none" if shape == "notch" else shape, shape == "notch")
    pitch = ((fw + scribe) * mm, (fh + scribe) * mm)
    rng = np.random.default_rng(seed)
    offs = np.vstack([[[0.0, 0.0], [pitch[0] / 2, 0.0], [0.0, pitch[1] / 2], [pitch[0] / 2, pitch[1] / 2]],
                      rng.uniform(0, 1, size=(12, 2)) * pitch])
    field = (fw * mm, fh * mm)
    assert count_complete(wafer, offs, pitch, field).tolist() == _mask_count(wafer, offs, pitch, field).tolist()
