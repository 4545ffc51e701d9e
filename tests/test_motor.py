import math

import numpy as np
import pytest

from maglevctl.physics import motor
from maglevctl.stage.geometry import hover_forces


def test_force_constant_from_eq4(stage):
    # 1/2 * 0.71 * 3.5246e6 * 2 * 1.072e-5 * exp(-2 pi / 0.050977 * 2.324e-3)
    assert stage.force_law.force_constant_NpA == pytest.approx(20.1447, rel=1e-4)
    assert stage.force_law.paper_force_constant_NpA == 20.3695
    assert stage.dac.quantum_A * stage.force_law.paper_force_constant_NpA == pytest.approx(5.6433e-3, rel=1e-4)


@pytest.mark.parametrize("transform", ["power_invariant", "amplitude_invariant"])
def test_clarke_roundtrip(transform):
    C = motor.clarke_inverse_matrix(transform)
    P = motor.clarke_matrix(transform)
    assert P @ C == pytest.approx(np.eye(2), abs=1e-12)


def test_dq_roundtrip_reproduces_wrench(stage):
    rng = np.random.default_rng(1)
    pose = np.column_stack([rng.uniform(-0.06, 0.06, (50, 2)), rng.uniform(0, 1e-4, 50),
                            rng.uniform(-5e-4, 5e-4, (50, 2)), rng.uniform(-2e-3, 2e-3, 50)])
    pose[:, 2:5] = [stage.home.pose[2], 0.0, 0.0]  # at the nominal gap the DQ inverse is exact
    w = rng.normal(0, 5, (50, 6))
    i = motor.phase_currents_for_wrench(stage, w, pose)
    u = motor.phases_to_forces(stage, i, pose)
    assert motor.wrench_from_forces(stage, u) == pytest.approx(w, abs=1e-9)


def test_power_is_sum_i2R_and_position_independent(stage):
    w = np.array([0, 0, stage.mass.weight_N, 0, 0, 0])
    poses = np.zeros((20, 6))
    poses[:, 1] = np.linspace(0, 0.05, 20)
    i = motor.phase_currents_for_wrench(stage, np.tile(w, (20, 1)), poses)
    p = motor.coil_power(stage, i)
    kf = stage.force_law.force_constant_NpA
    expect = stage.coils.resistance_ohm * np.sum((hover_forces(stage)[3:] / kf) ** 2)
    assert p == pytest.approx(expect, rel=1e-12)
    assert motor.motor_power(stage, i).sum(axis=-1) == pytest.approx(p)


def test_phase_amplitude_power_invariant(stage):
    # |i_dq| = 1 A -> phase amplitude sqrt(2/3) A
    angles = np.linspace(0, 2 * np.pi, 721)[:, None] * np.ones(3)
    idq = np.zeros((721, 3, 2))
    idq[..., 1] = 1.0
    ph = motor.dq_to_phases(stage, idq, angles)
    assert np.abs(ph).max() == pytest.approx(math.sqrt(2 / 3), rel=1e-5)
    assert np.sqrt(np.mean(ph[:-1, 0] ** 2)) == pytest.approx(motor.phase_rms_factor(stage), rel=1e-9)


def test_gap_dependence(stage):
    pose = np.array([0, 0, stage.home.pose[2] + 50e-6, 0, 0, 0])
    w = np.array([0, 0, 50.0, 0, 0, 0])
    i = motor.phase_currents_for_wrench(stage, w, pose)
    fz = motor.wrench_from_forces(stage, motor.phases_to_forces(stage, i, pose))[2]
    assert fz == pytest.approx(50.0 * math.exp(-stage.force_law.gamma1_per_m * 50e-6), rel=1e-12)


def test_the_coils_are_driven_by_current(tmp_path):
    """The model applies the commanded currents (docs/model.md, "The coils are driven by
    current"): the phase inductance is not a stage key, and a file that sets it is refused."""
    from maglevctl.stage import StageError, load_stage

    f = tmp_path / "l.toml"
    f.write_text("[coils]\ninductance_H = 15.264e-3\n")
    with pytest.raises(StageError, match="unknown key 'coils.inductance_H'"):
        load_stage(f)
