"""run/overlap.py: chunk bounds cover the stream exactly, with short first and last chunks."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from maglevctl.plan.exposure import chunk_bounds


@pytest.mark.slow
@given(st.integers(0, 200_000), st.integers(1, 60_000))
def test_chunks_tile_the_stream(n, chunk):
    b = chunk_bounds(n, chunk)
    if n == 0:
        assert b == []
        return
    assert b[0][0] == 0 and b[-1][1] == n
    assert all(x[1] == y[0] for x, y in zip(b, b[1:]))
    assert all(0 < hi - lo <= chunk for lo, hi in b)
    edge = max(1, chunk // 10)
    assert b[0][1] - b[0][0] <= edge  # the only chunk prepared before the loop starts
    if len(b) > 1:
        assert b[-1][1] - b[-1][0] <= edge  # the only one reduced after it ends


def test_wafer_sized_stream():
    sizes = [hi - lo for lo, hi in chunk_bounds(503_817, 50_000)]
    # 4 ramp pieces each side and 8 full ones, scaled by 503,817 / 550,000
    assert sizes[:4] == [4_580, 9_160, 18_321, 36_641] and sizes[-4:] == [36_641, 18_321, 9_160, 4_580]
    assert len(sizes) == 16 and set(sizes[4:-4]) <= {45_801, 45_802}


def test_short_stream_is_one_chunk():
    assert chunk_bounds(3_000, 50_000) == [(0, 3_000)]
    assert [hi - lo for lo, hi in chunk_bounds(6_000, 50_000)] == [3_000, 3_000]


@given(st.integers(1, 2_000_000), st.integers(100, 60_000))
def test_neighbours_within_a_factor_of_two(n, chunk):
    """The loop never waits for the next chunk's preparation (up to the rounding of the tiling)."""
    sizes = [hi - lo for lo, hi in chunk_bounds(n, chunk)]
    assert all(b <= 2 * a + 2 and a <= 2 * b + 2 for a, b in zip(sizes, sizes[1:])), sizes
