"""Seeded measurement noise: model, normalisation and the in-kernel random generator.

Model (per axis i in AXES order, docs/model.md "Noise and disturbance", paper Fig. 10):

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

Simulated in one filter per axis. The sum of the AR(2) part and the independent white part
is a Gaussian ARMA(2, 2) process, and the loop draws it as exactly that, in innovations form:

    y[k] = (B(q) / A(q)) sv v[k],   A = 1 - phi1 q^-1 - phi2 q^-2,   B = 1 + b1 q^-1 + b2 q^-2,

with one unit white variate v per axis and period, where sv^2 B(z) B(1/z) = (1 - f^2) c^2 +
f^2 A(z) A(1/z) (spectral factorisation, B minimum phase; ``innovations``). Both forms have
the same spectrum, hence (Gaussian, zero mean) the same law: the same autocovariance at every
lag, and the same rms sigma_i. Only the draws are fewer, 6 instead of 12 per period. The filter
(direct form II transposed, two states per axis) starts from its stationary distribution.

The noise is added to the *pose* before the sensor geometry: the kernel maps it through the
Random numbers: xoshiro256** (Blackman & Vigna) seeded from ``numpy.random.SeedSequence(seed)``
and Gaussian variates by the 256-layer ziggurat (Marsaglia & Tsang, tables as numpy's
``Generator.standard_normal``). The generator state is an explicit (4,) uint64 array carried
in the simulator, so runs are bit-identical for the same seed and chunk-invariant. It is
written in numba because 6 variates per 200 us period at numpy's ~10 ns each would alone
cost a third of the 200 ns budget per period.
"""

from __future__ import annotations

import cmath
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
    """(ki (256,) int64, wi (256,), fi (256,)): Marsaglia-Tsang zigset for 256 layers, 52-bit.
    Computed once per process and read-only, since every generator shares them."""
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
    for a in (ki, wi, fi):
        a.setflags(write=False)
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


CHANNELS = 12
"""Columns of a noise block: 0-5 the sensor noise in pose space (m, rad; AXES order), 6-11
the force disturbance on the platen (N, N m; AXES order)."""


@njit(cache=True, nogil=True)
def draw_block(rng, ar, out, gn, phi1, phi2, sv, b1, b2, ki, wi, fi):
    """Fill ``out`` (n, CHANNELS) with the next n periods of sensor noise and disturbance.

    Per period and channel i: one unit variate v through channel i's ARMA(2, 2) filter (direct
    form II transposed, state ar (CHANNELS, 2)), y = ar[i, 0] + sv[i] v, scaled by gn[i].
    gn, phi1, phi2, sv, b1, b2 (CHANNELS,) per channel. rng (4,) uint64 and ar are advanced in
    place, so consecutive blocks continue one stream. The noise does not depend on the loop's
    state, so it is drawn apart from the loop (kernel.run reads ``out``) and may be drawn
    ahead while the loop runs (run.runner).
    """
    s0, s1, s2, s3 = rng[0], rng[1], rng[2], rng[3]
    for k in range(out.shape[0]):
        for i in range(gn.shape[0]):
            ev, s0, s1, s2, s3 = gauss(s0, s1, s2, s3, ki, wi, fi)
            y = ar[i, 0] + sv[i] * ev
            ar[i, 0] = phi1[i] * y + sv[i] * b1[i] * ev + ar[i, 1]
            ar[i, 1] = phi2[i] * y + sv[i] * b2[i] * ev
            out[k, i] = gn[i] * y
    rng[0], rng[1], rng[2], rng[3] = s0, s1, s2, s3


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
    rho1 the lag-1 autocorrelation of s. b1, b2, sv: the ARMA(2, 2) innovations form of the
    unit sum sqrt(1 - f^2) s + f w that the kernel simulates (``innovations``).
    """

    sigma: np.ndarray
    g_nb: np.ndarray
    g_w: np.ndarray
    phi1: float
    phi2: float
    c: float
    rho1: float
    b1: float
    b2: float
    sv: float


def ar2_variance(phi1: float, phi2: float) -> float:
    """Stationary variance of s[k] = phi1 s[k-1] + phi2 s[k-2] + e[k], unit-variance e."""
    return (1.0 - phi2) / ((1.0 + phi2) * ((1.0 - phi2) ** 2 - phi1**2))


def innovations(phi1: float, phi2: float, c: float, f: float) -> tuple[float, float, float]:
    """(b1, b2, sv): y = sqrt(1 - f^2) s + f w (s the AR(2) with innovation gain c, w unit
    white, independent) as y = sv (1 + b1 q^-1 + b2 q^-2) / (1 - phi1 q^-1 - phi2 q^-2) v.

    Matches the MA part's autocovariance r0, r1, r2 = (1 - f^2) c^2 + f^2 (1 + phi1^2 +
    phi2^2), f^2 phi1 (phi2 - 1), -f^2 phi2, with the two roots of the palindromic
    r2 z^4 + r1 z^3 + r0 z^2 + r1 z + r2 inside the unit circle (minimum phase).
    """
    if f == 0.0:
        return 0.0, 0.0, c
    f2 = f * f
    r0 = (1.0 - f2) * c * c + f2 * (1.0 + phi1 * phi1 + phi2 * phi2)
    r1 = f2 * phi1 * (phi2 - 1.0)
    r2 = -f2 * phi2
    # z + 1/z = t turns the palindromic quartic into r2 t^2 + r1 t + (r0 - 2 r2) = 0; each t
    # gives the pair z, 1/z, of which the root inside the unit circle goes into B
    disc = cmath.sqrt(r1 * r1 - 4.0 * r2 * (r0 - 2.0 * r2))
    zs = []
    for t in ((-r1 + disc) / (2.0 * r2), (-r1 - disc) / (2.0 * r2)):
        w = cmath.sqrt(t * t - 4.0)
        z = (t + w) / 2.0 if abs(t + w) < abs(t - w) else (t - w) / 2.0
        zs.append(z)
    b1 = -(zs[0] + zs[1]).real
    b2 = (zs[0] * zs[1]).real
    return b1, b2, math.sqrt(r2 / b2)


def noise_model(stage: Stage) -> NoiseModel:
    """The sensor noise (stage.noise), in pose space (m, rad)."""
    n = stage.noise
    return _model(np.array([n.lateral_rms_m, n.lateral_rms_m, n.vertical_rms_m,
                            n.angular_rms_rad, n.angular_rms_rad, n.angular_rms_rad]), n, stage.sample_period_s)


def disturbance_model(stage: Stage) -> NoiseModel:
    """The force disturbance on the platen (stage.disturbance), per axis (N, N m): a resonance
    at peak_hz with a double zero at DC, y = sv (1 - q^-1)^2 / (1 - phi1 q^-1 - phi2 q^-2) v,
    normalised to unit variance from its stationary covariance: a force that goes with the
    acceleration of a vibrating floor (the second derivative of its displacement). Without
    the zeros the process sensitivity, which peaks at the loop's crossover near 20 Hz, would
    put most of the platen's motion there instead of at 150 Hz (docs/model.md)."""
    d = stage.disturbance
    T = stage.sample_period_s
    sigma = np.array([d.lateral_N, d.lateral_N, d.vertical_N, d.angular_Nm, d.angular_Nm, d.angular_Nm])
    w0 = 2.0 * math.pi * d.peak_hz
    r = math.exp(-w0 * T / (2.0 * d.quality))
    phi1, phi2 = 2.0 * r * math.cos(w0 * T), -r * r
    unit = NoiseModel(sigma=sigma, g_nb=sigma, g_w=np.zeros(6), phi1=phi1, phi2=phi2, c=1.0, rho1=0.0,
                      b1=-2.0, b2=1.0, sv=1.0)
    var = autocovariance(unit, 1)[0]
    return NoiseModel(sigma=sigma, g_nb=sigma, g_w=np.zeros(6), phi1=phi1, phi2=phi2, c=1.0, rho1=0.0,
                      b1=-2.0, b2=1.0, sv=1.0 / math.sqrt(var))


def channels(stage: Stage) -> tuple:
    """draw_block's per-channel arguments (gn, phi1, phi2, sv, b1, b2), each (CHANNELS,):
    the sensor noise's six channels, then the disturbance's."""
    out = []
    models = (noise_model(stage), disturbance_model(stage))
    for name in ("sigma", "phi1", "phi2", "sv", "b1", "b2"):
        out.append(np.concatenate([np.broadcast_to(np.asarray(getattr(m, name), dtype=float), (6,)) for m in models]))
    return tuple(np.ascontiguousarray(a) for a in out)


def _model(sigma: np.ndarray, n, T: float) -> NoiseModel:
    """The model of rms ``sigma`` (6,) with the spectrum of ``n`` (peak_hz, quality, white_fraction)."""
    w0 = 2.0 * math.pi * n.peak_hz
    r = math.exp(-w0 * T / (2.0 * n.quality))
    phi1 = 2.0 * r * math.cos(w0 * T)
    phi2 = -r * r
    c = 1.0 / math.sqrt(ar2_variance(phi1, phi2))
    f = n.white_fraction
    b1, b2, sv = innovations(phi1, phi2, c, f)
    return NoiseModel(sigma=sigma, g_nb=sigma * math.sqrt(1.0 - f * f), g_w=sigma * f,
                      phi1=phi1, phi2=phi2, c=c, rho1=phi1 / (1.0 - phi2), b1=b1, b2=b2, sv=sv)


def filter_matrices(model: NoiseModel) -> tuple[np.ndarray, np.ndarray]:
    """(F (2, 2), G (2,)) of the kernel's direct-form-II-transposed filter state
    x = [x1, x2]: y = x1 + sv v, x' = F x + G v (F = [[phi1, 1], [phi2, 0]])."""
    F = np.array([[model.phi1, 1.0], [model.phi2, 0.0]])
    G = model.sv * np.array([model.b1 + model.phi1, model.b2 + model.phi2])
    return F, G


def autocovariance(model: NoiseModel, lags: int) -> np.ndarray:
    """(lags,) autocovariance of the kernel's unit filter output y at lags 0.. from its
    state space (for tests: it must equal (1 - f^2) rho_s(k) + f^2 delta(k))."""
    F, G = filter_matrices(model)
    P = stationary_covariance(model)
    out = np.empty(lags)
    out[0] = P[0, 0] + model.sv**2
    # E[y[k] y[0]] = e1' F^(k-1) (F P e1 + G sv) for k >= 1
    v = F @ P[:, 0] + G * model.sv
    for k in range(1, lags):
        out[k] = v[0]
        v = F @ v
    return out


def stationary_covariance(model: NoiseModel) -> np.ndarray:
    """(2, 2) P = F P F' + G G': the filter state's stationary covariance."""
    F, G = filter_matrices(model)
    return np.linalg.solve(np.eye(4) - np.kron(F, F), np.outer(G, G).ravel()).reshape(2, 2)


def stationary_start(stage: Stage, rng: np.random.Generator) -> np.ndarray:
    """(CHANNELS, 2) filter state per channel drawn from its stationary law (unit-variance
    output): the sensor noise's six, then the disturbance's.

    Drawn from a numpy Generator on a second SeedSequence branch of the seed, so the kernel's
    own stream starts untouched and no extra numba function loads at start-up.
    """
    parts = []
    for model in (noise_model(stage), disturbance_model(stage)):
        L = np.linalg.cholesky(stationary_covariance(model))
        parts.append(rng.standard_normal((6, 2)) @ L.T)
    return np.ascontiguousarray(np.vstack(parts))
