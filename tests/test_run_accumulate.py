"""Streaming reductions of run: exact against whole-array numpy, and chunk-invariant."""

import numpy as np
import pytest

from maglevctl.run.accumulate import Decimator, GroupStats
from maglevctl.run.sites import SiteTracker


def test_group_stats_match_numpy():
    rng = np.random.default_rng(0)
    keys = rng.integers(0, 5, 1000)
    err = rng.normal(size=(1000, 6))
    p = rng.uniform(50, 60, 1000)
    g = GroupStats()
    for a in range(0, 1000, 137):  # uneven chunks
        g.add(keys[a:a + 137], err[a:a + 137], p[a:a + 137])
    for k in range(5):
        m = keys == k
        s = g.summary(k)
        assert s["n"] == m.sum()
        assert s["rms"] == pytest.approx(np.sqrt(np.mean(err[m] ** 2, axis=0)))
        assert s["max"] == pytest.approx(np.abs(err[m]).max(axis=0))
        assert s["mean_W"] == pytest.approx(p[m].mean())
        assert s["peak_W"] == p[m].max()


def _site_stream(T=2e-4):
    # two sites: 100 moving samples then 400 dwell samples each; error decays 1 um * exp(-k/50)
    n_move, n_dwell = 100, 400
    site = np.r_[np.zeros(500, int), np.ones(500, int)]
    moving = np.tile(np.r_[np.ones(n_move, bool), np.zeros(n_dwell, bool)], 2)
    k = np.arange(n_dwell)
    e1 = 1e-6 * np.exp(-k / 50.0)
    err = np.zeros((1000, 6))
    err[100:500, 0] = e1
    err[600:1000, 1] = -e1
    err[:100, 0] = 5e-6
    err[500:600, 1] = 5e-6
    ref = np.zeros((1000, 6))
    ref[500:, 0] = 0.01
    return site, moving, err, ref


@pytest.mark.parametrize("chunk", [1000, 333, 7])
def test_site_tracker_settle_and_ma(chunk):
    site, moving, err, ref = _site_stream()
    tr = SiteTracker(window_m=50e-9, period_s=2e-4)
    for a in range(0, 1000, chunk):
        b = a + chunk
        tr.add(site[a:b], np.full(len(site[a:b]), 3), ref[a:b], moving[a:b], err[a:b])
    tr.close()
    assert [s.index for s in tr.sites] == [0, 1]
    # 1 um * exp(-k/50) <= 50 nm  <=>  k >= 50 ln 20 = 149.8 -> first inside sample 150
    for s in tr.sites:
        assert s.move_s == pytest.approx(100 * 2e-4)
        assert s.settle_s == pytest.approx(150 * 2e-4)
        assert s.dwell_s == pytest.approx(400 * 2e-4)
        e1 = 1e-6 * np.exp(-np.arange(150, 400) / 50.0)  # the exposure: the dwell after settling
        assert s.ma_m == pytest.approx(e1.mean())
        assert s.msd_m == pytest.approx(e1.std())
    assert tr.sites[1].x_m == 0.01


def test_site_never_settles_when_window_below_noise():
    rng = np.random.default_rng(1)
    n = 600
    err = np.zeros((n, 6))
    err[:, 0] = rng.normal(0, 10e-9, n)
    err[-1, 0] = 30e-9  # the last dwell sample is outside: it never stays inside
    tr = SiteTracker(window_m=20e-9, period_s=2e-4)
    tr.add(np.zeros(n, int), np.zeros(n, int), np.zeros((n, 6)), np.r_[np.ones(100, bool), np.zeros(500, bool)], err)
    tr.close()
    assert tr.sites[0].settle_s is None


def test_decimator_is_chunk_invariant():
    x = np.arange(1000)
    whole = Decimator(7)
    whole.add(x=x)
    parts = Decimator(7)
    for a in range(0, 1000, 33):
        parts.add(x=x[a:a + 33])
    assert np.array_equal(whole.arrays()["x"], parts.arrays()["x"])
    assert np.array_equal(whole.arrays()["x"], x[::7])


def test_decimator_does_not_keep_chunks_alive():
    d = Decimator(1000)
    big = np.zeros((100_000, 6))
    d.add(x=big)
    assert d.parts["x"][0].base is None  # its own small array, not a view of the chunk
