"""Seeded measurement noise: model, normalisation and the in-kernel random generator.

Model (per axis i in AXES order, MODEL.md §8, paper Fig. 10):

    n_i[k] = sigma_i * ( sqrt(1 - f^2) * s_i[k] + f * w_i[k] )

* ``sigma_i``: ``noise.lateral_rms_m`` for x, y; ``noise.vertical_rms_m`` for z;
  ``noise.angular_rms_rad`` for theta, psi, phi.
* ``f`` = ``noise.white_fraction``: the share of the rms that is white. White and narrow-band
  parts are independent, so the total rms is exactly sigma_i.
* ``w_i``: unit white Gaussian noise.
* ``s_i``: a unit-variance narrow-band resonance, the AR(2) process
  s[k] = phi1 s[k-1] + phi2 s[k-2] + c e[k] with poles r exp(+-j w0 T),
  w0 = 2 pi ``noise.peak_hz``, r = exp(-w0 T / (2 Q)) (-3 dB bandwidth about w0 / Q,
  Q = ``noise.quality``). The innovation gain c is set analytically from the AR(2) variance
  gamma0 = (1 - phi2) / ((1 + phi2) ((1 - phi2)^2 - phi1^2)), and the state starts from its
  stationary distribution, so the rms is sigma_i from the first sample.

The noise is added to the *pose* before the sensor geometry: the kernel maps it through the
interferometer and vertical-sensor matrices, adds it to the readings, quantises, and inverts
the geometry, so the measured pose is true + n + quantisation. The closed loop then feeds the
in-band part of n into the true position (true = -T(z) n at standstill); ``tests`` and the
report give both rms figures.

Random numbers: xoshiro256** (Blackman & Vigna) seeded from ``numpy.random.SeedSequence(seed)``
and Gaussian variates by the 256-layer ziggurat (Marsaglia & Tsang, tables as numpy's
``Generator.standard_normal``). The generator state is an explicit (4,) uint64 array carried
in the simulator, so runs are bit-identical for the same seed and chunk-invariant. It is
written in numba because 12 variates per 200 us period at numpy's ~10 ns each would alone
cost more than half of the 200 ns budget per period.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit, uint64

from maglevctl.stage.description import Stage

_ZIG_R = 3.6541528853610088  # start of the tail for 256 layers
_ZIG_V = 0.00492867323399  # area of each layer under exp(-x^2/2)
_M52 = 2.0**52


@functools.lru_cache(maxsize=1)
def ziggurat_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ki (256,) int64, wi (256,), fi (256,)): Marsaglia-Tsang zigset for 256 layers, 52-bit."""
    ki = np.zeros(256, dtype=np.int64)
    wi = np.zeros(256)
    fi = np.zeros(256)
    dn = tn = _ZIG_R
    q = _ZIG_V / math.exp(-0.5 * dn * dn)
    ki[0] = int((dn / q) * _M52)
    ki[1] = 0
    wi[0] = q / _M52
    wi[255] = dn / _M52
    fi[0] = 1.0
    fi[255] = math.exp(-0.5 * dn * dn)
    for i in range(254, 0, -1):
        dn = math.sqrt(-2.0 * math.log(_ZIG_V / dn + math.exp(-0.5 * dn * dn)))
        ki[i + 1] = int((dn / tn) * _M52)
        tn = dn
        fi[i] = math.exp(-0.5 * dn * dn)
        wi[i] = dn / _M52
    return ki, wi, fi


def seed_state(seed: int) -> np.ndarray:
    """(4,) uint64 xoshiro256** state from an integer seed (never all zero)."""
    st = np.random.SeedSequence(int(seed)).generate_state(4, dtype=np.uint64)
    if not st.any():  # pragma: no cover - probability 2^-256
        st[0] = 1
    return st


@njit(inline="always", cache=True)
def _rotl(x, k):
    return (x << uint64(k)) | (x >> uint64(64 - k))


@njit(inline="always", cache=True)
def next_u64(s0, s1, s2, s3):
    """xoshiro256**: (output, new state)."""
    out = _rotl(s1 * uint64(5), 7) * uint64(9)
    t = s1 << uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    return out, s0, s1, s2, s3


@njit(inline="always", cache=True)
def next_double(s0, s1, s2, s3):
    r, s0, s1, s2, s3 = next_u64(s0, s1, s2, s3)
    return float(r >> uint64(11)) * (1.0 / 9007199254740992.0), s0, s1, s2, s3


@njit(inline="always", cache=True)
def _draw(s0, s1, s2, s3, wi):
    # one ziggurat attempt: layer index, 52-bit magnitude, signed candidate x
    r, s0, s1, s2, s3 = next_u64(s0, s1, s2, s3)
    idx = np.intp(r & uint64(0xFF))
    r >>= uint64(8)
    rabs = np.int64((r >> uint64(1)) & uint64(0x000FFFFFFFFFFFFF))
    x = rabs * wi[idx]
    if r & uint64(1):
        x = -x
    return idx, rabs, x, s0, s1, s2, s3


@njit(inline="always", cache=True)
def _gauss_slow(idx, rabs, x, s0, s1, s2, s3, ki, wi, fi):
    # the ~1.5 % of draws outside a layer's rectangle core: wedge or tail test, redraw on reject
    while True:
        if idx == 0:  # tail beyond R
            while True:
                u1, s0, s1, s2, s3 = next_double(s0, s1, s2, s3)
                u2, s0, s1, s2, s3 = next_double(s0, s1, s2, s3)
                xx = -(1.0 / 3.6541528853610088) * math.log1p(-u1)
                yy = -math.log1p(-u2)
                if yy + yy > xx * xx:
                    if (rabs >> 8) & 1:
                        return -(3.6541528853610088 + xx), s0, s1, s2, s3
                    return 3.6541528853610088 + xx, s0, s1, s2, s3
        u, s0, s1, s2, s3 = next_double(s0, s1, s2, s3)
        if (fi[idx - 1] - fi[idx]) * u + fi[idx] < math.exp(-0.5 * x * x):
            return x, s0, s1, s2, s3
        idx, rabs, x, s0, s1, s2, s3 = _draw(s0, s1, s2, s3, wi)
        if rabs < ki[idx]:
            return x, s0, s1, s2, s3


@njit(inline="always", cache=True)
def gauss(s0, s1, s2, s3, ki, wi, fi):
    """One standard normal variate and the new generator state (ziggurat; ki as int64).

    Everything is inlined at numba-IR level: called as an ordinary (non-inlined) njit
    function, the rare slow path made the whole draw ~15x slower (measured: 3.8 vs 60 ns).
    """
    idx, rabs, x, s0, s1, s2, s3 = _draw(s0, s1, s2, s3, wi)
    if rabs < ki[idx]:
        return x, s0, s1, s2, s3
    return _gauss_slow(idx, rabs, x, s0, s1, s2, s3, ki, wi, fi)


@njit(cache=True)
def fill_normal(state, out, ki, wi, fi):
    """Fill ``out`` (n,) with standard normal variates, advancing ``state`` (4,) uint64 in place."""
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    for k in range(out.shape[0]):
        x, s0, s1, s2, s3 = gauss(s0, s1, s2, s3, ki, wi, fi)
        out[k] = x
    state[0], state[1], state[2], state[3] = s0, s1, s2, s3


def normal(state: np.ndarray, n: int) -> np.ndarray:
    """(n,) standard normal variates from the generator ``state`` (advanced in place)."""
    out = np.empty(n)
    fill_normal(state, out, *ziggurat_tables())
    return out


@dataclass(frozen=True, slots=True)
class NoiseModel:
    """Per-axis gains and the shared AR(2) resonance (see module docstring).

    sigma (6,) rms per axis (m or rad); g_nb, g_w (6,) gains of the unit narrow-band and
    white parts; phi1, phi2 AR(2) coefficients; c the innovation gain giving unit variance;
    rho1 the lag-1 autocorrelation of s (for the stationary start).
    """

    sigma: np.ndarray
    g_nb: np.ndarray
    g_w: np.ndarray
    phi1: float
    phi2: float
    c: float
    rho1: float


def ar2_variance(phi1: float, phi2: float) -> float:
    """Stationary variance of s[k] = phi1 s[k-1] + phi2 s[k-2] + e[k], unit-variance e."""
    return (1.0 - phi2) / ((1.0 + phi2) * ((1.0 - phi2) ** 2 - phi1**2))


def noise_model(stage: Stage) -> NoiseModel:
    n = stage.noise
    T = stage.sample_period_s
    sigma = np.array([n.lateral_rms_m, n.lateral_rms_m, n.vertical_rms_m,
                      n.angular_rms_rad, n.angular_rms_rad, n.angular_rms_rad])
    w0 = 2.0 * math.pi * n.peak_hz
    r = math.exp(-w0 * T / (2.0 * n.quality))
    phi1 = 2.0 * r * math.cos(w0 * T)
    phi2 = -r * r
    c = 1.0 / math.sqrt(ar2_variance(phi1, phi2))
    f = n.white_fraction
    return NoiseModel(sigma=sigma, g_nb=sigma * math.sqrt(1.0 - f * f), g_w=sigma * f,
                      phi1=phi1, phi2=phi2, c=c, rho1=phi1 / (1.0 - phi2))


def stationary_start(model: NoiseModel, rng: np.random.Generator) -> np.ndarray:
    """(6, 2) [s[-1], s[-2]] per axis drawn from the stationary AR(2) law (unit variance).

    Drawn from a numpy Generator on a second SeedSequence branch of the seed, so the kernel's
    own stream starts untouched and no extra numba function loads at start-up.
    """
    z = rng.standard_normal((6, 2))
    rho = model.rho1
    out = np.empty((6, 2))
    out[:, 0] = z[:, 0]
    out[:, 1] = rho * z[:, 0] + math.sqrt(1.0 - rho * rho) * z[:, 1]
    return out
