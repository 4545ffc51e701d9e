"""The commutation the loop computes against the exact one (physics.motor, numpy's cos and sin)."""

import numpy as np
import pytest

from maglevctl.physics import motor
from maglevctl.sim import simulate


@pytest.mark.slow
def test_commutation_stays_exact_over_a_long_run(stage):
    """40 s of planar motion in ideal mode: each period's phase currents equal the exact
    commutation of its wrench at its measured pose to a few ulp. The loop rotates last period's
    (cos, sin) by the angle step and re-anchors them on math.sin/cos every 256 periods;
    without the re-anchoring the rounding walks away, to 3.9e-14 of the current here (measured)
    against 2.9e-15 with it."""
    T = stage.sample_period_s
    n = 200_000
    t = np.arange(n) * T
    ref = np.tile(np.asarray(stage.home.pose), (n, 1))
    ref[:, 1] += 0.05 * np.sin(np.pi * t / 8.0) ** 2  # up to 20 mm/s, from rest
    ref[:, 0] += 0.03 * np.sin(np.pi * t / 5.0) ** 2
    res = simulate(stage, ref, ideal=True)
    assert res.ok and res.current_saturations == 0
    D = stage.controllers.computation_delay_samples
    want = motor.phase_currents_for_wrench(stage, res.control[:-D], res.measured[:-D])
    rel = np.abs(res.phase_currents[D:] - want).max(axis=1) / np.abs(want).max(axis=1)
    assert rel.max() < 1e-14
