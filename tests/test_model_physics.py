"""One model for the simulator, check's linear prediction and the loop analysis (physics.model)."""

import numpy as np
import pytest

from maglevctl.physics.linear import LinearLoop
from maglevctl.physics.model import Model
from maglevctl.physics.plant import axis_inertia, zoh_axis
from maglevctl.sim.params import Mode, pack
from maglevctl.stage.geometry import stiffness_vector


def test_check_and_the_linear_simulator_run_the_same_loop(stage):
    lin = LinearLoop.of(stage)
    par = pack(stage, Mode(linear=True), feedforward=True, decimate=1).params[0]
    assert np.array_equal(lin.bq, par["controller"]["biquad"])
    from maglevctl.sim import Simulator

    assert np.array_equal(lin.Mm, Simulator(stage, feedforward=True).mass)  # the feedforward's M
    assert np.array_equal(lin.Ad, par["plant"]["Ad"]) and np.array_equal(lin.Bd, par["plant"]["Bd"])


def test_one_zoh_for_the_plant_and_the_loop_analysis(stage):
    """The 12 x 12 plant is, axis by axis, the 2 x 2 ZOH the loop analysis uses, bit for bit."""
    Ad, Bd, coupled = Model.of(stage).zoh(stage.sample_period_s)
    assert not coupled
    for i, (m, k) in enumerate(zip(axis_inertia(stage), stiffness_vector(stage))):
        a, b = zoh_axis(m, k, stage.sample_period_s)
        assert np.array_equal(Ad[np.ix_([i, 6 + i], [i, 6 + i])], a) and np.array_equal(Bd[[i, 6 + i], i], b)


def test_the_spring_is_counted_once(stage):
    """With the gap law in the force, the plant's spring plus the gap law's hover stiffness is
    the measured spring (docs/model.md, "The magnetic spring is counted once")."""
    m = Model.of(stage)
    K = m.stiffness(gap_law=True)
    K[2:5, 2:5] += m.gap_springs
    assert K == pytest.approx(m.springs, abs=1e-9)
    assert np.array_equal(m.stiffness(gap_law=False), m.springs)
    assert m.gap_springs[0, 0] == pytest.approx(stage.force_law.gamma1_per_m * stage.mass.weight_N, rel=1e-12)
