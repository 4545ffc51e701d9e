"""One force evaluation per period vs 10 sub-steps: the measured cost of the ZOH choice."""

import numpy as np

from maglevctl.sim import simulate
from sim_helpers import hold, smooth_step


def test_one_force_evaluation_per_period_is_enough(stage):
    n = 6000
    ref = hold(stage, n)
    ref[:, 1] += 0.02 * smooth_step(n, 0, 5000)  # 20 mm in 1 s: peak 31 mm/s
    a = simulate(stage, ref, ideal=True)
    b = simulate(stage, ref, ideal=True, substeps=10)
    assert a.n_steps == b.n_steps == n
    d = np.abs(a.true - b.true)
    err = np.abs(a.true - ref)
    # at 31 mm/s the 10x sub-stepped run differs by 0.03 nm in y (measured 3.4e-11 m) and
    # 1.5e-11 rad, against a tracking error of 10 um. (Evaluating the force at the start of
    # the period instead of mid-period gave 84 nm here: the kernel uses the midpoint.)
    assert d[:, :3].max() < 2e-10 and d[:, 3:].max() < 2e-10
    assert err[:, 1].max() > 1e-6
