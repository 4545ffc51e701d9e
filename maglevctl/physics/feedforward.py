"""Acceleration feedforward for the 5 kHz loop, aligned with when its force acts.

Used by the simulated loop (run/runner.py) and by the linear prediction of ``check``
(check/predict.py), so both feed the same wrench.
"""

from __future__ import annotations

import numpy as np


def aligned_feedforward(acc: np.ndarray, delay: int, end: int | None = None) -> np.ndarray:
    """(n, 6) acceleration feedforward aligned with when its force acts.

    The command computed at sample k reaches the coils ``delay`` samples later and is held
    for one period, so the force it should carry is the mean planned acceleration over
    [t_(k+d), t_(k+d+1)]; for the piecewise-linear acceleration of a jerk-limited plan that is
    (a[k+d] + a[k+d+1]) / 2 exactly. ``acc`` may run ahead of the samples wanted; past
    ``end`` (the stream's end) the last acceleration is held. Without this alignment the
    feedforward lags by 1.5 samples and leaves more error (tests/test_run.py measures both).
    """
    end = len(acc) if end is None else min(end, len(acc))
    acc = acc[:end]
    n = len(acc)
    pad = np.vstack([acc, np.repeat(acc[-1:], delay + 1, axis=0)])
    return 0.5 * (pad[delay:delay + n] + pad[delay + 1:delay + 1 + n])
