"""Seeds, chunking and decimation: same inputs give bit-identical outputs."""

import numpy as np
import pytest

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


def test_noise_drawn_ahead_gives_the_same_run(stage):
    """The noise is one stream apart from the loop: drawing blocks ahead (as run.runner does
    while the previous chunk runs) changes nothing."""
    ref = _ref(stage, 2000)
    whole = simulate(stage, ref, seed=5)
    sim = Simulator(stage, seed=5)
    n1 = sim.draw_noise(800)
    n2 = sim.draw_noise(1200)  # drawn before the first block is used
    parts = [sim.run(ref[:800], noise=n1), sim.run(ref[800:], noise=n2)]
    for f in FIELDS:
        assert np.array_equal(np.concatenate([getattr(p, f) for p in parts]), getattr(whole, f)), f
    assert np.std(n1[:, 0]) > 0  # the blocks really carry the noise


def test_noise_misuse_is_refused(stage):
    ref = _ref(stage, 100)
    sim = Simulator(stage, seed=5)
    sim.draw_noise(100)
    with pytest.raises(ValueError, match="drawn ahead"):
        sim.run(ref)  # the drawn block must be passed, not silently skipped
    with pytest.raises(ValueError, match="noise must be"):
        Simulator(stage).run(ref, noise=np.zeros((99, 6)))


def test_ideal_noise_blocks_are_zero(stage):
    assert not Simulator(stage, ideal=True).draw_noise(10).any()


def test_alternating_buffers_keep_the_previous_chunk(stage):
    """reuse_buffers=2: a chunk's arrays survive the next run() call (and are reused after it)."""
    ref = _ref(stage, 600)
    whole = simulate(stage, ref, seed=2)
    sim = Simulator(stage, seed=2, reuse_buffers=2)
    a = sim.run(ref[:300])
    kept = a.true.copy()
    b = sim.run(ref[300:])
    assert np.array_equal(a.true, kept) and not np.shares_memory(a.true, b.true)
    assert np.array_equal(np.concatenate([a.true, b.true]), whole.true)
    c = sim.run(np.repeat(ref[-1:], 300, axis=0))  # the third call writes into the first call's arrays again
    assert np.shares_memory(a.true, c.true)


def test_error_summary_off_changes_nothing_else(stage):
    ref = _ref(stage, 500)
    on = simulate(stage, ref, seed=4)
    off = Simulator(stage, seed=4, error_summary=False).run(ref)
    _same(on, off)
    assert off.summary.err_rms is None and off.summary.true_err_max is None
    assert on.summary.err_rms is not None and off.summary.power_mean_W == on.summary.power_mean_W


def test_buffer_samples_sizes_the_sets_once(stage):
    """Growing stretches (the runner's ramp of chunks) write into the sets sized up front; the
    records are the same as into fresh arrays."""
    ref = _ref(stage, 700)
    whole = simulate(stage, ref, seed=3)
    sim = Simulator(stage, seed=3, reuse_buffers=2, buffer_samples=400)
    parts, firsts = [], {}
    for k, (lo, hi) in enumerate([(0, 100), (100, 300), (300, 700)]):
        r = sim.run(ref[lo:hi])
        parts.append(r.true.copy())
        base = r.true.base if r.true.base is not None else r.true
        if k % 2 in firsts:
            assert np.shares_memory(firsts[k % 2], r.true)  # 100 then 400 rows: no new set
        firsts.setdefault(k % 2, base)
    assert np.array_equal(np.concatenate(parts), whole.true)
    with pytest.raises(ValueError, match="buffer_samples"):
        Simulator(stage, buffer_samples=-1)
