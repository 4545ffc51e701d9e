"""In linear mode the loop is LTI and must agree with an independent scipy model."""

import numpy as np
import pytest
from scipy import signal

from maglevctl.sim import simulate
from maglevctl.stage.description import AXES
from sim_helpers import closed_loop_ss, hold, smooth_step

N = 4000  # 0.8 s
STEPS = {"x": 5e-6, "y": 20e-6, "z": 10e-6, "theta": 50e-6, "psi": -40e-6, "phi": 100e-6}


@pytest.mark.slow
def test_linear_mode_matches_scipy_dlsim(stage):
    ref = hold(stage, N)
    for i, a in enumerate(AXES):
        ref[:, i] += STEPS[a] * smooth_step(N, 100 + 150 * i, 50)
    res = simulate(stage, ref, linear=True)
    assert res.n_steps == N and not res.faults
    home = np.asarray(stage.home.pose)
    gravity = np.array([0, 0, stage.mass.weight_N, 0, 0, 0])
    for i, a in enumerate(AXES):
        A, B, C, D = closed_loop_ss(stage, a)
        _, y, _ = signal.dlsim((A, B, C, D, stage.sample_period_s), ref[:, i] - home[i])
        q = res.true[:, i] - home[i]
        assert np.max(np.abs(q - y[:, 0])) <= 1e-9 * np.max(np.abs(y[:, 0])), a
        u = res.control[:, i] - gravity[i]
        assert np.max(np.abs(u - y[:, 1])) <= 1e-9 * np.max(np.abs(y[:, 1])), a
        assert np.array_equal(res.measured[:, i] - home[i], q) or \
            np.max(np.abs(res.measured[:, i] - res.true[:, i])) < 1e-15


def test_linear_mode_superposition(stage):
    # LTI: the response to 2 r is twice the response to r (about home)
    ref = hold(stage, 1500)
    ref[:, 1] += 10e-6 * smooth_step(1500, 50, 100)
    ref2 = hold(stage, 1500)
    ref2[:, 1] += 20e-6 * smooth_step(1500, 50, 100)
    y1 = simulate(stage, ref, linear=True).true[:, 1]
    y2 = simulate(stage, ref2, linear=True).true[:, 1]
    assert y2 == pytest.approx(2 * y1, rel=1e-9, abs=1e-18)
