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


def _exposure(site, sample, n, fixed, hold=5, window=50e-9, ma=float("inf")):
    from maglevctl.plan.exposure import Exposure

    inf = float("inf")
    return Exposure(site=site, stmt=0, sample=sample, n_expose=n, fixed=fixed, n_hold=hold, n_timeout=n if fixed else 1000,
                    window_xy_m=window, window_z_m=inf, spec_ma=(ma,) * 6, spec_msd=(inf,) * 6, dose_Jm2=float("nan"),
                    focus_m=0.0, x_m=0.01 * site, y_m=0.0)


def _dwell_stream():
    """Two dwell= sites: 100 move samples then a 400-sample dwell each; the measured error
    decays 1 um exp(-k/50) on x (site 0) and -y (site 1), the true error is half of it."""
    from maglevctl.run.sites import DWELL, MOVE

    site = np.r_[np.zeros(500, int), np.ones(500, int)]
    phase = np.tile(np.r_[np.full(100, MOVE), np.full(400, DWELL)], 2).astype(np.int8)
    k = np.arange(400)
    e1 = 1e-6 * np.exp(-k / 50.0)
    meas = np.zeros((1000, 6))
    meas[100:500, 0] = e1
    meas[600:1000, 1] = -e1
    meas[:100, 0] = 5e-6
    meas[500:600, 1] = 5e-6
    ref = np.zeros((1000, 6))
    ref[500:, 0] = 0.01
    return site, phase, 0.5 * meas, meas, ref, (_exposure(0, 100, 400, True), _exposure(1, 600, 400, True))


@pytest.mark.parametrize("chunk", [1000, 333, 7])
def test_site_tracker_opens_the_shutter_after_the_hold(chunk):
    site, phase, err, meas, ref, exps = _dwell_stream()
    tr = SiteTracker(exps, 50e-9, 2e-4)
    for a in range(0, 1000, chunk):
        b = a + chunk
        tr.add(site[a:b], np.full(len(site[a:b]), 3), ref[a:b], err[a:b], meas[a:b], a, phase=phase[a:b])
    tr.close()
    assert [s.index for s in tr.sites] == [0, 1]
    # 1 um * exp(-k/50) <= 50 nm  <=>  k >= 50 ln 20 = 149.8: inside from dwell sample 150 on;
    # five in a row at 150..154, so the shutter opens with sample 155
    for s, (ax, start) in zip(tr.sites, ((0, 100), (1, 600))):
        assert s.status == "exposed" and s.mode == "dwell"
        assert s.move_s == pytest.approx(100 * 2e-4)
        assert s.settle_s == pytest.approx(155 * 2e-4)
        assert s.expose_s == pytest.approx(245 * 2e-4)
        assert s.expose_start_s == pytest.approx((start + 155) * 2e-4)
        e = err[start + 155:start + 400, ax]  # the exposure: the dwell after the shutter opened
        assert s.ma[ax] == pytest.approx(e.mean(), rel=1e-12)
        assert s.msd[ax] == pytest.approx(e.std(), rel=1e-9)
        assert s.ma[2] == 0.0 and s.msd[2] == 0.0
    assert tr.sites[1].x_m == 0.01


def test_a_site_never_in_position_is_a_timeout_with_no_figures():
    from maglevctl.run.sites import DWELL, MOVE

    rng = np.random.default_rng(1)
    n = 600
    meas = np.zeros((n, 6))
    meas[:, 0] = rng.normal(0, 10e-9, n)
    meas[100::4, 0] = 30e-9  # every fourth sample outside 20 nm: never five in a row
    phase = np.r_[np.full(100, MOVE), np.full(500, DWELL)].astype(np.int8)
    tr = SiteTracker((_exposure(0, 100, 500, True, window=20e-9),), 20e-9, 2e-4)
    tr.add(np.zeros(n, int), np.zeros(n, int), np.zeros((n, 6)), meas, meas, 0, phase=phase)
    tr.close()
    s = tr.sites[0]
    assert s.status == "timeout" and s.settle_s is None and s.ma is None and s.wait_s == pytest.approx(500 * 2e-4)


def test_exposures_beyond_the_spec_are_out_of_spec():
    from maglevctl.run.sites import EXPOSE, MOVE, WAIT

    n = 300
    phase = np.r_[np.full(100, MOVE), np.full(20, WAIT), np.full(180, EXPOSE)].astype(np.int8)
    err = np.zeros((n, 6))
    err[120:, 1] = 12e-9  # a constant 12 nm offset over the exposure: MA 12 nm
    for lim, want in ((10e-9, "out_of_spec"), (15e-9, "exposed")):
        tr = SiteTracker((_exposure(0, 100, 180, False, hold=1, ma=lim),), 50e-9, 2e-4)
        meas = np.zeros((n, 6))
        meas[100:119, 0] = 1e-6  # outside until the last wait sample
        tr.add(np.zeros(n, int), np.zeros(n, int), np.zeros((n, 6)), err, meas, 0, phase=phase)
        tr.close()
        s = tr.sites[0]
        assert s.status == want and s.settle_s == pytest.approx(20 * 2e-4) and s.ma[1] == pytest.approx(12e-9)
        assert s.beyond == ((("ma", 1, pytest.approx(12e-9), lim),) if want == "out_of_spec" else ())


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
