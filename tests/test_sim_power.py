"""Hover power and the kernel's motor physics against maglevctl.physics.motor."""

import numpy as np
import pytest

from maglevctl.physics import motor
from maglevctl.sim import simulate
from maglevctl.physics.model import Model
from maglevctl.stage.geometry import hover_forces
from sim_helpers import hold, smooth_step


@pytest.mark.slow
def test_hover_power_ideal(stage):
    res = simulate(stage, hold(stage, 5000), ideal=True)
    kf = stage.force_law.force_constant_NpA
    expect = stage.coils.resistance_ohm * np.sum((hover_forces(stage)[3:] / kf) ** 2)
    assert expect == pytest.approx(53.8, abs=0.05)
    assert res.power == pytest.approx(expect, rel=1e-9)
    assert res.summary.power_mean_W == pytest.approx(expect, rel=1e-9)
    assert res.motor_power.sum(axis=1) == pytest.approx(res.power, rel=1e-12)
    w_per_n = res.summary.power_mean_W / stage.mass.weight_N
    assert w_per_n == pytest.approx(expect / (stage.mass.mass_kg * stage.mass.gravity_mps2), rel=1e-9)
    assert w_per_n == pytest.approx(0.928, abs=0.001)
    assert res.dac_saturations == 0 and res.true == pytest.approx(hold(stage, 5000), abs=1e-15)


def test_power_is_sum_i2R_of_recorded_currents(stage):
    ref = hold(stage, 2000)
    ref[:, 1] += 2e-3 * smooth_step(2000, 0, 2000)
    res = simulate(stage, ref)
    assert res.power == pytest.approx(motor.coil_power(stage, res.phase_currents), rel=1e-12)
    assert res.motor_power == pytest.approx(motor.motor_power(stage, res.phase_currents), rel=1e-12)


def test_kernel_currents_and_forces_match_motor_module(stage):
    """Ideal mode, moving: phase currents = motor.phase_currents_for_wrench(control, measured)
    one delay earlier, and the plant step equals ZOH of motor.phases_to_forces at the true
    mid-period pose (approximated here by the mean of two samples: O(a T^2) = 1e-10 m).

    The gap law is off here so that the plant stays per-axis (with it, the gap-law share of
    the springs couples z, theta, psi: physics.model.Model.stiffness); its force is tested below.
    """
    import dataclasses

    stage = dataclasses.replace(stage, force_law=dataclasses.replace(stage.force_law, gap_dependence=False))
    n = 1500
    ref = hold(stage, n)
    ref[:, 1] += 10e-3 * smooth_step(n, 0, n)  # up to ~21 mm/s in y
    ref[:, 2] += 20e-6 * smooth_step(n, 300, 300)
    ref[:, 5] += 1e-3 * smooth_step(n, 100, 600)
    res = simulate(stage, ref, ideal=True)
    D = stage.controllers.computation_delay_samples
    want = motor.phase_currents_for_wrench(stage, res.control[:-D], res.measured[:-D])
    assert res.phase_currents[D:] == pytest.approx(want, abs=1e-12)
    mid = np.vstack([(res.true[:-1] + res.true[1:]) / 2, res.true[-1:]])
    u = motor.phases_to_forces(stage, res.phase_currents, mid)
    w = motor.wrench_from_forces(stage, u)
    w[:, 2] -= stage.mass.weight_N
    Ad, Bd, _ = Model.of(stage).zoh(stage.sample_period_s)
    home = np.asarray(stage.home.pose)
    for i in range(6):
        a11, a12, a21, a22 = Ad[i, i], Ad[i, 6 + i], Ad[6 + i, i], Ad[6 + i, 6 + i]
        b1, b2 = Bd[i, i], Bd[6 + i, i]
        q = res.true[:, i] - home[i]
        # ZOH with the velocity eliminated: q[k+2] from q[k+1], q[k], f[k+1], f[k]
        pred = ((a11 + a22) * q[1:-1] - (a11 * a22 - a12 * a21) * q[:-2]
                + b1 * w[1:-1, i] + (a12 * b2 - a22 * b1) * w[:-2, i])
        # residual as an equivalent force (N, N*m): measured 6e-5 N in y against forces of
        # 4 N (the two-sample midpoint is approximate); evaluating the force at the start-of-
        # period pose instead misses by 5e-2 N in y, 3e-3 N in z
        assert np.max(np.abs(q[2:] - pred)) / b1 < 2e-4, i


def test_gap_dependence_changes_force_as_exp(stage):
    # hold 40 um above home: the steady z controller output must supply M g e^(+gamma1 dz)
    n = 15000
    ref = hold(stage, n)
    ref[:, 2] += 40e-6 * smooth_step(n, 0, 2000)
    res = simulate(stage, ref, ideal=True)
    fz = res.control[-1, 2]
    g1 = stage.force_law.gamma1_per_m
    # the plant carries the measured spring less the gap law's hover share (physics.model.Model.stiffness)
    residual = stage.springs.kz_Npm - g1 * stage.mass.weight_N
    assert fz == pytest.approx(stage.mass.weight_N * np.exp(g1 * 40e-6) + residual * 40e-6, rel=2e-4)
    # linearised, that is M g + K_z dz again: the measured total spring
    assert stage.mass.weight_N * (1 + g1 * 40e-6) + residual * 40e-6 == pytest.approx(
        stage.mass.weight_N + stage.springs.kz_Npm * 40e-6, rel=1e-12)
    lin = simulate(stage, ref, linear=True).control[-1, 2]
    assert lin == pytest.approx(stage.mass.weight_N + stage.springs.kz_Npm * 40e-6, rel=2e-4)


def test_applied_currents_are_the_nearest_dac_codes(stage):
    """Full mode, moving: each applied phase current (not clipped) is the DAC code nearest its
    demand, the exact commutation of that period's wrench at its measured pose."""
    n = 3000
    ref = hold(stage, n)
    ref[:, 1] += 2e-3 * smooth_step(n, 0, n)
    ref[:, 2] += 10e-6 * smooth_step(n, 500, 1000)
    res = simulate(stage, ref)
    assert res.ok and res.current_saturations == 0
    q = stage.dac.quantum_A
    D = stage.controllers.computation_delay_samples
    demand = motor.phase_currents_for_wrench(stage, res.control[:-D], res.measured[:-D])
    applied = res.phase_currents[D:]
    assert np.abs(applied / q - np.rint(applied / q)).max() < 1e-9
    assert np.abs(applied - demand).max() <= 0.5 * q * (1 + 1e-9)
    assert np.abs(applied - demand).max() > 0.4 * q  # it does quantise
