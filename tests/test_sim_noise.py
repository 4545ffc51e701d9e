"""The seeded noise model: generator, normalisation, standstill rms and spectrum."""

import math

import numpy as np
import pytest
from scipy import signal, stats

from maglevctl.sim import noise, simulate
from sim_helpers import hold


def test_ziggurat_is_standard_normal():
    st = noise.seed_state(123)
    x = noise.normal(st, 200_000)
    assert abs(x.mean()) < 0.01 and x.std() == pytest.approx(1.0, abs=0.01)
    assert stats.kstest(x, "norm").pvalue > 1e-3
    assert (np.abs(x) > 3.0).mean() == pytest.approx(2 * stats.norm.sf(3.0), rel=0.2)


def test_generator_state_is_explicit_and_chunk_invariant():
    a = noise.seed_state(5)
    b = noise.seed_state(5)
    whole = noise.normal(a, 1000)
    parts = np.concatenate([noise.normal(b, 1), noise.normal(b, 598), noise.normal(b, 401)])
    assert np.array_equal(whole, parts) and np.array_equal(a, b)


def test_ar2_variance_formula():
    phi1, phi2 = 1.5, -0.8
    rng = np.random.default_rng(0)
    s = signal.lfilter([1.0], [1.0, -phi1, -phi2], rng.standard_normal(400_000))[1000:]
    assert s.var() == pytest.approx(noise.ar2_variance(phi1, phi2), rel=0.03)


def test_measured_noise_rms_and_150hz_peak_at_standstill(stage):
    n = 5000  # 1 s hover
    res = simulate(stage, hold(stage, n))
    err = res.measured - hold(stage, n)
    rms_x = math.sqrt(np.mean(err[:, 0] ** 2))
    assert 7e-9 <= rms_x <= 13e-9
    f, p = signal.welch(err[:, 0], fs=1.0 / stage.sample_period_s, nperseg=1024)
    band = (f > 50) & (f < 1000)
    assert 120 <= f[band][np.argmax(p[band])] <= 180
    # the loop follows the in-band part of the noise: the true position moves, less than measured
    true_rms = math.sqrt(np.mean((res.true[:, 0] - stage.home.pose[0]) ** 2))
    assert 0.5e-9 < true_rms < rms_x


def test_ideal_mode_is_noise_free(stage):
    res = simulate(stage, hold(stage, 500), ideal=True)
    assert np.array_equal(res.measured, res.true) or np.max(np.abs(res.measured - res.true)) < 1e-18


@pytest.mark.parametrize("f", [0.0, 0.05, 0.3, 0.9, 1.0])
def test_innovations_form_has_the_ar2_plus_white_autocovariance(stage, f):
    # the kernel draws sqrt(1 - f^2) s + f w as one ARMA(2, 2) per axis: same law iff the same
    # autocovariance at every lag, (1 - f^2) rho_s(k) + f^2 delta(k)
    m = noise.noise_model(stage)
    b1, b2, sv = noise.innovations(m.phi1, m.phi2, m.c, f)
    m = noise.NoiseModel(sigma=m.sigma, g_nb=m.g_nb, g_w=m.g_w, phi1=m.phi1, phi2=m.phi2, c=m.c,
                         rho1=m.rho1, b1=b1, b2=b2, sv=sv)
    assert np.all(np.abs(np.roots([1.0, b1, b2])) < 1.0)  # minimum phase
    lags = 200
    rho = np.empty(lags)
    rho[0], rho[1] = 1.0, m.rho1
    for k in range(2, lags):
        rho[k] = m.phi1 * rho[k - 1] + m.phi2 * rho[k - 2]
    want = (1.0 - f * f) * rho
    want[0] += f * f
    assert np.max(np.abs(noise.autocovariance(m, lags) - want)) < 1e-12
    # and the filter, run on unit white noise, gives that autocovariance
    y = signal.lfilter(sv * np.array([1.0, b1, b2]), [1.0, -m.phi1, -m.phi2],
                       np.random.default_rng(1).standard_normal(400_000))[2000:]
    assert y.var() == pytest.approx(1.0, rel=0.03)
    assert np.mean(y[1:] * y[:-1]) == pytest.approx(want[1], abs=0.02)
