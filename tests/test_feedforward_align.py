"""physics.feedforward.aligned_feedforward against its definition written out plainly: the
mean of samples k + d and k + d + 1, the last sample held past the end, bit for bit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from maglevctl.physics.feedforward import aligned_feedforward


def plain(acc, delay, end=None, rows=None):
    end = len(acc) if end is None else min(end, len(acc))
    a = acc[:end]
    n = end if rows is None else min(rows, end)
    held = lambda i: a[min(i, end - 1)]  # noqa: E731
    return np.array([0.5 * (held(k + delay) + held(k + delay + 1)) for k in range(n)]).reshape(n, acc.shape[1])


@settings(max_examples=300)
@given(n=st.integers(1, 25), delay=st.integers(0, 4), end=st.none() | st.integers(1, 40),
       rows=st.none() | st.integers(0, 40), seed=st.integers(0, 2**32 - 1))
def test_aligned_feedforward_is_its_definition(n, delay, end, rows, seed):
    acc = np.random.default_rng(seed).normal(size=(n, 6))
    got = aligned_feedforward(acc, delay, end, rows)
    want = plain(acc, delay, end, rows)
    assert got.shape == want.shape and np.array_equal(got, want)
