"""Seeds, chunking and decimation: same inputs give bit-identical outputs."""

import numpy as np

from maglevctl.sim import Simulator, simulate
from sim_helpers import hold, smooth_step

FIELDS = ("t", "measured", "true", "control", "phase_currents", "power", "motor_power")


def _ref(stage, n=3000):
    ref = hold(stage, n)
    ref[:, 0] += 5e-6 * smooth_step(n, 200, 100)
    ref[:, 1] += 3e-3 * smooth_step(n, 0, n)  # 1 mm/s-class motion: commutation changes
    return ref


def _same(a, b):
    for f in FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert a.dac_saturations == b.dac_saturations and a.current_saturations == b.current_saturations


def test_same_seed_bit_identical(stage):
    ref = _ref(stage)
    _same(simulate(stage, ref, seed=7), simulate(stage, ref, seed=7))
    a, b = simulate(stage, ref, seed=7), simulate(stage, ref, seed=8)
    assert not np.array_equal(a.measured, b.measured)
    assert np.max(np.abs(a.measured - b.measured)) < 1e-6  # noise-level difference only


def test_default_seed_is_the_stage_seed(stage):
    ref = _ref(stage, 500)
    _same(simulate(stage, ref), simulate(stage, ref, seed=stage.noise.seed))


def test_chunked_equals_one_call(stage):
    ref = _ref(stage)
    whole = simulate(stage, ref, seed=3)
    sim = Simulator(stage, seed=3)
    parts = [sim.run(ref[a:b]) for a, b in ((0, 1), (1, 700), (700, 701), (701, 2222), (2222, 3000))]
    for f in FIELDS:
        assert np.array_equal(np.concatenate([getattr(p, f) for p in parts]), getattr(whole, f)), f
    assert sum(p.dac_saturations for p in parts) == whole.dac_saturations
    assert sim.step == 3000


def test_decimate_keeps_every_kth_global_sample_across_chunks(stage):
    ref = _ref(stage, 2000)
    whole = simulate(stage, ref, seed=1)
    sim = Simulator(stage, seed=1, decimate=7)
    parts = [sim.run(ref[a:b]) for a, b in ((0, 10), (10, 1003), (1003, 2000))]
    for f in FIELDS:
        got = np.concatenate([getattr(p, f) for p in parts])
        assert np.array_equal(got, getattr(whole, f)[::7]), f
    # summaries cover every sample, not only the recorded ones
    peak = max(p.summary.power_peak_W for p in parts)
    assert peak == whole.power.max()
    assert parts[1].summary.n == 993
