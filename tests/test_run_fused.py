"""The compiled chunk reduction equals the numpy formulas it replaced, bit for bit."""

import numpy as np
import pytest

from maglevctl.run.fused import ChunkReducer, _pairwise_sum

N_ITER = 1 << 20


def _numpy_reference(true, meas, ref, vel, stmt, iteration, approach, power):
    """The runner's former numpy passes (GroupStats.add and the power sums)."""
    err = true - ref
    part = approach.astype(np.int64) if approach is not None else 0
    keys = ((stmt.astype(np.int64) + 1) * N_ITER + (iteration.astype(np.int64) + 1)) * 2 + part
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    return {
        "err": err, "meas_err": meas - ref, "moving": np.any(vel != 0.0, axis=1),
        "keys": keys[starts], "counts": np.diff(np.r_[starts, len(keys)]),
        "sum_e2": np.add.reduceat(err * err, starts, axis=0),
        "max_e": np.maximum.reduceat(np.abs(err), starts, axis=0),
        "sum_p": np.add.reduceat(power, starts), "max_p": np.maximum.reduceat(power, starts),
    }


def _stream(n, rng, with_approach=True):
    # runs of very different lengths: 1 sample, under 8, under 128, and long ones
    lengths = [1, 3, 7, 8, 9, 127, 128, 129, 1000, n]
    stmt = np.repeat(np.arange(len(lengths), dtype=np.int32), lengths)[:n]
    iteration = (np.arange(n, dtype=np.int32) // 5000)
    approach = (np.arange(n) % 3000) < 200 if with_approach else None
    vel = rng.normal(size=(n, 6)) * (rng.uniform(size=(n, 1)) < 0.5)  # half the samples at rest
    ref = np.asfortranarray(rng.normal(size=(n, 6)) * 1e-3)  # the stream's layout
    true = ref + rng.normal(size=(n, 6)) * 1e-7
    meas = true + rng.normal(size=(n, 6)) * 1e-8
    power = rng.uniform(40, 60, n)
    return true, meas, ref, np.asfortranarray(vel), stmt, iteration, approach, power


@pytest.mark.parametrize("with_approach", [True, False])
def test_reduce_chunk_is_bit_identical_to_numpy(with_approach):
    rng = np.random.default_rng(4)
    args = _stream(20_000, rng, with_approach)
    want = _numpy_reference(*args)
    got = ChunkReducer(N_ITER).reduce(*args)
    for name in ("err", "meas_err", "moving", "keys", "counts", "sum_e2", "max_e", "sum_p", "max_p"):
        assert np.array_equal(getattr(got, name), want[name]), name


@pytest.mark.parametrize("n", [0, 1, 7, 8, 15, 16, 128, 129, 1000, 12345])
def test_pairwise_sum_matches_numpy(n):
    a = np.random.default_rng(n).normal(size=n) * 10.0 ** np.random.default_rng(n + 1).integers(-8, 8, n)
    assert _pairwise_sum(a, 0, n, False) == np.add.reduce(a)
    assert _pairwise_sum(a, 0, n, True) == np.add.reduce(a * a)


def test_non_finite_velocity_is_still_refused(stage, tmp_path):
    # Simulator.run no longer gets ref_vel from the runner: the fused pass checks it instead
    import dataclasses

    from maglevctl.pipeline import build
    from maglevctl.run import execute

    prog = tmp_path / "p.prog"
    prog.write_text("dwell 20ms\nmove rel x=5um\n")
    sp = build(str(prog), stage).stream
    vel = sp.vel.copy()
    vel[len(vel) // 2, 3] = np.nan
    with pytest.raises(ValueError, match=f"ref_vel is not finite at sample {len(vel) // 2}, axis theta"):
        execute(stage, dataclasses.replace(sp, vel=vel))
