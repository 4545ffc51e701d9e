"""Simulator(record="pose"): the same loop, fewer arrays written, summaries that cover the rest."""

import numpy as np
import pytest

from maglevctl.sim import Simulator


def _ref(stage, n=3000):
    k = np.arange(n)[:, None]
    ref = np.tile(np.asarray(stage.home.pose, float), (n, 1))
    ref[:, 0] += 2e-3 * np.sin(2 * np.pi * k[:, 0] / n)  # a 2 mm sine in x, moving currents
    return ref


def test_pose_record_matches_full_record_and_summaries(stage):
    ref = _ref(stage)
    full = Simulator(stage, seed=7).run(ref)
    pose = Simulator(stage, seed=7, record="pose").run(ref)
    for name in ("measured", "true", "power"):
        assert np.array_equal(getattr(pose, name), getattr(full, name)), name
    for name in ("t", "control", "phase_currents", "motor_power"):
        assert len(getattr(pose, name)) == 0, name
    # the summaries replace the arrays not recorded: the kernel adds i^2 sample by sample with
    # fused multiply-adds (fastmath 'contract'), einsum rounds each square first, so the two
    # sums agree to rounding (3000 terms of ~0.3 A^2: a few ulp of the total)
    ph = full.phase_currents
    np.testing.assert_allclose(pose.summary.phase_sum_sq_A2, np.einsum("ij,ij->j", ph, ph), rtol=1e-13, atol=0)
    assert np.array_equal(pose.summary.motor_power_peak_W, full.motor_power.max(axis=0))
    assert np.array_equal(full.summary.phase_sum_sq_A2, pose.summary.phase_sum_sq_A2)


def test_record_mode_is_checked(stage):
    with pytest.raises(ValueError, match="record must be"):
        Simulator(stage, record="some")
