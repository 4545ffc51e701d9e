"""The six lead-lag controllers (eqs. 21-26), continuous and discrete.

Continuous: C(s) = K (s + a)/(s + b) (s + c)/s, output N (x, y, z) or N*m (angles) per m or rad.

Discrete, two readings selectable by ``controllers.discretisation``:

* ``matched``: pole-zero mapping z = exp(sT) of every root, the integrator pole going to
  z = 1. The gain is matched at the crossover frequency of the continuous loop, where
  python-control's ``c2d(method='matched')`` would return NaN for the integrator (docs/model.md §Controllers).
* ``paper``: the printed coefficients of eqs. 22 and 24 where the paper prints them (z, theta,
  psi); axes without a printed form fall back to ``matched``.

Either way a controller is C(z) = k (z - zz)(z - zi) / ((z - zp)(z - 1)), stored as a biquad
row [b0, b1, b2, a1, a2]: u[n] = b0 e[n] + b1 e[n-1] + b2 e[n-2] - a1 u[n-1] - a2 u[n-2].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maglevctl.physics.plant import plant_tf
from maglevctl.stage.description import AXES, LeadLag, Stage


@dataclass(frozen=True, slots=True)
class DiscreteLeadLag:
    """k (z - zero)(z - integrator_zero) / ((z - pole)(z - 1)); ``source`` is matched|paper."""

    gain: float
    zero: float
    pole: float
    integrator_zero: float
    source: str

    def biquad(self) -> np.ndarray:
        """(5,) [b0, b1, b2, a1, a2]."""
        k, zz, zi, zp = self.gain, self.zero, self.integrator_zero, self.pole
        return np.array([k, -k * (zz + zi), k * zz * zi, -(zp + 1.0), zp])

    def freq_response(self, w: np.ndarray, T: float) -> np.ndarray:
        z = np.exp(1j * np.asarray(w) * T)
        return self.gain * (z - self.zero) * (z - self.integrator_zero) / ((z - self.pole) * (z - 1.0))

    def tf(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) in z, highest power first."""
        return self.biquad()[:3].copy(), np.array([1.0, *self.biquad()[3:]])


def continuous_tf(ll: LeadLag) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of C(s), highest power first."""
    num = ll.gain * np.polymul([1.0, ll.zero], [1.0, ll.integrator_zero])
    den = np.polymul([1.0, ll.pole], [1.0, 0.0])
    return num, den


def continuous_response(ll: LeadLag, w: np.ndarray) -> np.ndarray:
    s = 1j * np.asarray(w, dtype=float)
    return ll.gain * (s + ll.zero) / (s + ll.pole) * (s + ll.integrator_zero) / s


def continuous_crossover(stage: Stage, axis: str) -> float:
    """Gain crossover (rad/s) of C(s) P(s): the highest w with |L(jw)| = 1."""
    ll = stage.controllers.axis(axis)
    num, den = plant_tf(stage, axis)

    def mag(w):
        s = 1j * np.asarray(w, dtype=float)
        return np.abs(continuous_response(ll, w) * np.polyval(num, s) / np.polyval(den, s))

    w = np.logspace(-1, math.log10(math.pi / stage.sample_period_s), 4000)
    m = mag(w)
    above = np.nonzero(m >= 1.0)[0]
    if len(above) == 0 or above[-1] == len(w) - 1:
        raise ValueError(f"{axis} loop has no gain crossover below Nyquist")
    lo, hi = float(w[above[-1]]), float(w[above[-1] + 1])
    numc, denc = [complex(v) for v in num], [complex(v) for v in den]

    def mag1(w: float) -> float:
        # the same |C P| in Python complex arithmetic: 80 numpy calls on one-element arrays
        # cost 2 ms per axis, and the simulator designs six controllers at start-up
        s = 1j * w
        c = ll.gain * (s + ll.zero) / (s + ll.pole) * (s + ll.integrator_zero) / s
        pn = pd = 0j
        for v in numc:
            pn = pn * s + v
        for v in denc:
            pd = pd * s + v
        return abs(c * pn / pd)

    for _ in range(80):  # bisection in log w
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if mag1(mid) >= 1.0 else (lo, mid)
    return math.sqrt(lo * hi)


def matched(stage: Stage, axis: str) -> DiscreteLeadLag:
    """Pole-zero mapped controller with its gain matched at the continuous crossover."""
    ll = stage.controllers.axis(axis)
    T = stage.sample_period_s
    d = DiscreteLeadLag(1.0, math.exp(-ll.zero * T), math.exp(-ll.pole * T), math.exp(-ll.integrator_zero * T), "matched")
    wc = continuous_crossover(stage, axis)
    k = abs(continuous_response(ll, np.array([wc]))[0]) / abs(d.freq_response(np.array([wc]), T)[0])
    return DiscreteLeadLag(k, d.zero, d.pole, d.integrator_zero, "matched")


def paper(stage: Stage, axis: str) -> DiscreteLeadLag | None:
    """The printed discrete coefficients, or None where the paper prints none."""
    ll = stage.controllers.axis(axis)
    if not ll.has_paper_form:
        return None
    return DiscreteLeadLag(ll.paper_gain, ll.paper_zero, ll.paper_pole, ll.paper_integrator_zero, "paper")


def discrete(stage: Stage, axis: str) -> DiscreteLeadLag:
    """The controller the loop runs, per ``controllers.discretisation``."""
    if stage.controllers.discretisation == "paper":
        p = paper(stage, axis)
        if p is not None:
            return p
    return matched(stage, axis)


def biquads(stage: Stage) -> np.ndarray:
    """(6, 5) biquad rows [b0, b1, b2, a1, a2] in AXES order, for the 5 kHz loop."""
    return np.array([discrete(stage, a).biquad() for a in AXES])
