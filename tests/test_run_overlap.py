"""run/overlap.py: chunk bounds cover the stream exactly, with short first and last chunks."""

from hypothesis import given
from hypothesis import strategies as st

from maglevctl.run.overlap import chunk_bounds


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
    assert chunk_bounds(503_817, 50_000)[:2] == [(0, 5_000), (5_000, 55_000)]
    assert chunk_bounds(503_817, 50_000)[-1] == (498_817, 503_817)
