"""Hover figures: allocation, phase currents, power and W/N (docs/model.md §Geometry, §Power; paper eq. 18)."""

import numpy as np
import pytest

from maglevctl.physics import hover, motor


def test_hover_allocation(stage):
    h = hover.hover(stage)
    assert h.vertical_force_N == pytest.approx([19.74, 18.12, 20.12], abs=0.005)
    assert h.motor_force_N.sum() == pytest.approx(stage.mass.weight_N)


def test_model_md_power_invariant_figures_with_paper_kf(stage):
    h = hover.hover(stage, stage.force_law.paper_force_constant_NpA)
    assert h.phase_rms_A == pytest.approx([0.560, 0.514, 0.570], abs=0.0006)
    assert h.power_W == pytest.approx(52.6, abs=0.05)
    assert h.w_per_n == pytest.approx(0.907, abs=0.0006)


def test_model_kf_figures_scale_as_one_over_kf_squared(stage):
    h, hp = hover.hover(stage), hover.hover(stage, stage.force_law.paper_force_constant_NpA)
    r = stage.force_law.paper_force_constant_NpA / stage.force_law.force_constant_NpA
    assert h.power_W == pytest.approx(hp.power_W * r**2, rel=1e-12)
    assert h.phase_rms_A == pytest.approx(hp.phase_rms_A * r, rel=1e-12)


def test_power_is_sum_of_instantaneous_i2r(stage):
    # the motor module's phase currents over an electrical period give the same power
    h = hover.hover(stage)
    wrench = np.array([0, 0, stage.mass.weight_N, 0, 0, 0.0])
    poses = np.zeros((64, 6))
    poses[:, 0] = poses[:, 1] = np.linspace(0, stage.force_law.pitch_m, 64, endpoint=False)
    poses[:, 2] = stage.home.pose[2]
    i = motor.phase_currents_for_wrench(stage, np.tile(wrench, (64, 1)), poses)
    p = motor.coil_power(stage, i)
    assert np.mean(p) == pytest.approx(h.power_W, rel=1e-9)
    rms = np.sqrt(np.mean(i**2, axis=0)).reshape(3, 3)
    assert rms == pytest.approx(np.repeat(h.phase_rms_A[:, None], 3, axis=1), rel=1e-6)


def test_eq18_reckoning(stage):
    assert hover.paper_power_W(stage) == pytest.approx(54.8675, abs=1e-3)
    assert hover.paper_power_W(stage) / 57.98 == pytest.approx(0.946, abs=5e-4)


def test_gap_stiffness_z_is_gamma1_weight(stage):
    K = hover.gap_stiffness(stage)
    assert K[0, 0] == pytest.approx(stage.force_law.gamma1_per_m * stage.mass.weight_N)
    assert K == pytest.approx(K.T)
    # numerically: the gap law's vertical force falls by K dz for a small rise at fixed currents
    i = motor.phase_currents_for_wrench(stage, np.array([0, 0, stage.mass.weight_N, 0, 0, 0.0]),
                                        np.array(stage.home.pose))
    dz = 1e-7
    pose = np.array(stage.home.pose)
    up = pose.copy()
    up[2] += dz
    f0 = motor.wrench_from_forces(stage, motor.phases_to_forces(stage, i, pose))
    f1 = motor.wrench_from_forces(stage, motor.phases_to_forces(stage, i, up))
    assert (f0[2] - f1[2]) / dz == pytest.approx(K[0, 0], rel=1e-4)
