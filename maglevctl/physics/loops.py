"""Open-loop analysis of the six single-axis loops: margins, crossover, closed-loop poles.

Two loops per axis, both L = C P with unity negative feedback:

* ``continuous``: L(s) = C(s) P(s), the paper's design (eqs. 20-26) against the plant
  m s^2 + k (plant.plant_tf).
* ``discrete``: the loop as implemented at 5 kHz, L(z) = C(z) P_zoh(z) z^-d, with P_zoh the
  exact zero-order-hold discretisation of the same plant (plant.zoh_axis), C(z) the
  controller the loop runs (controllers.discrete) and d the computation delay in samples
  (``controllers.computation_delay_samples``; overridable to separate ZOH and delay).

Polynomials are numpy coefficient arrays, highest power first. Frequencies are rad/s inside
the module; figures carry hertz where the name says ``_hz``. Closed-loop poles of the
discrete loop are mapped back to the s-plane by s = ln(z) / T.

Dominant poles (``dominant_pair``): closed-loop poles that (nearly) cancel a loop zero are
dropped first, because their residue is small (the slow pole near -9.9 rad/s sits next to the
integrator zero at -10). Of the rest, the complex pair with the largest real part is dominant
(the paper quotes the pair its zeta = 0.5 design places); a loop with only real poles left
reports its two slowest. The full sorted pole list is always given beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maglevctl.physics import controllers
from maglevctl.physics.plant import axis_inertia, plant_tf, zoh_axis
from maglevctl.stage.description import AXES, Stage
from maglevctl.stage.geometry import stiffness_vector

CANCEL_REL = 0.05  # a pole within 5 % of a loop zero counts as cancelled


class LoopError(ValueError):
    """A loop without a gain crossover below Nyquist, or otherwise not analysable."""


@dataclass(frozen=True, slots=True)
class LoopFigures:
    """Figures of one loop. ``poles``/``dominant`` are complex s-plane roots (rad/s)."""

    axis: str
    kind: str  # "continuous" | "discrete"
    controller: str  # "continuous" | "matched" | "paper"
    delay_samples: int
    crossover_rad_s: float
    phase_margin_deg: float
    gain_margin_db: float | None  # None: the phase never reaches -180 deg below Nyquist
    poles: np.ndarray
    dominant: np.ndarray
    stable: bool

    @property
    def crossover_hz(self) -> float:
        return self.crossover_rad_s / (2.0 * math.pi)


# ---------------------------------------------------------------------------------------
# Transfer functions


def continuous_loop(stage: Stage, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of L(s) = C(s) P(s)."""
    cn, cd = controllers.continuous_tf(stage.controllers.axis(axis))
    pn, pd = plant_tf(stage, axis)
    return np.polymul(cn, pn), np.polymul(cd, pd)


def zoh_plant_tf(stage: Stage, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) in z of the exact ZOH plant, position output, from plant.zoh_axis.

    For x[n+1] = A x[n] + B f[n], y = x_0: P(z) = C adj(zI - A) B / det(zI - A), which for
    2x2 A is (b0 z + a01 b1 - a11 b0) / (z^2 - tr(A) z + det(A)).
    """
    i = AXES.index(axis)
    A, B = zoh_axis(axis_inertia(stage)[i], stiffness_vector(stage)[i], stage.sample_period_s)
    num = np.array([B[0], A[0, 1] * B[1] - A[1, 1] * B[0]])
    den = np.array([1.0, -np.trace(A), np.linalg.det(A)])
    return num, den


def discrete_controller(stage: Stage, axis: str, source: str | None = None) -> controllers.DiscreteLeadLag:
    """The discrete controller: ``None`` = as the stage runs it, else "matched" or "paper"."""
    if source is None:
        return controllers.discrete(stage, axis)
    if source == "paper":
        p = controllers.paper(stage, axis)
        if p is None:
            raise LoopError(f"the paper prints no discrete controller for {axis}")
        return p
    if source == "matched":
        return controllers.matched(stage, axis)
    raise ValueError(f"controller source must be None, 'matched' or 'paper', not {source!r}")


def delay_samples(stage: Stage, delay: int | None) -> int:
    d = stage.controllers.computation_delay_samples if delay is None else int(delay)
    if d < 0:
        raise ValueError(f"delay must be >= 0 samples, not {d}")
    return d


def discrete_loop(stage: Stage, axis: str, delay: int | None = None, source: str | None = None,
                  controller: controllers.DiscreteLeadLag | None = None, gain: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) in z of L(z) = gain C(z) P_zoh(z) z^-d.

    ``controller`` (a precomputed discrete controller) takes precedence over ``source``;
    ``gain``: the actuator's gain beyond what the controller assumes (a plant whose force
    constant differs from the nominal: K_f,plant / K_f,nominal).
    """
    ctrl = discrete_controller(stage, axis, source) if controller is None else controller
    cn, cd = ctrl.tf()
    pn, pd = zoh_plant_tf(stage, axis)
    den = np.polymul(cd, pd)
    d = delay_samples(stage, delay)
    if d:
        den = np.concatenate([den, np.zeros(d)])
    return gain * np.polymul(cn, pn), den


def s_response(num: np.ndarray, den: np.ndarray):
    """w (rad/s) -> num(jw) / den(jw), vectorised."""
    return lambda w: np.polyval(num, 1j * np.asarray(w, dtype=float)) / np.polyval(den, 1j * np.asarray(w, dtype=float))


def z_response(num: np.ndarray, den: np.ndarray, T: float):
    """w (rad/s) -> num(z) / den(z) at z = exp(jwT), vectorised."""
    def f(w):
        z = np.exp(1j * np.asarray(w, dtype=float) * T)
        return np.polyval(num, z) / np.polyval(den, z)
    return f


def continuous_response(stage: Stage, axis: str, w: np.ndarray) -> np.ndarray:
    """L(jw) for w (rad/s), complex, same shape as w."""
    return s_response(*continuous_loop(stage, axis))(w)


def discrete_response(stage: Stage, axis: str, w: np.ndarray, delay: int | None = None, source: str | None = None,
                      controller: controllers.DiscreteLeadLag | None = None) -> np.ndarray:
    """L(e^{jwT}) for w (rad/s) below Nyquist, complex."""
    return z_response(*discrete_loop(stage, axis, delay, source, controller), stage.sample_period_s)(w)


# ---------------------------------------------------------------------------------------
# Margins


def _last_crossing(f, w_lo: float, w_hi: float, n: int = 3000) -> float | None:
    """Highest w in [w_lo, w_hi] where f changes sign from >= 0 to < 0, refined by bisection.

    ``f`` is vectorised over a (n,) grid; the bracket is refined in log w to machine precision.
    """
    w = np.logspace(math.log10(w_lo), math.log10(w_hi), n)
    v = f(w)
    idx = np.nonzero((v[:-1] >= 0.0) & (v[1:] < 0.0))[0]
    if len(idx) == 0:
        return None
    lo, hi = w[idx[-1]], w[idx[-1] + 1]
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        if f(np.array([mid]))[0] >= 0.0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def _wrap_margin(phase_rad: float) -> float:
    """Phase margin (deg) for a loop phase: 180 + arg L, wrapped into (-180, 180]."""
    pm = (math.degrees(phase_rad) + 180.0) % 360.0
    return pm - 360.0 if pm > 180.0 else pm


def margins(resp, w_lo: float, w_hi: float) -> tuple[float, float, float | None]:
    """(crossover rad/s, phase margin deg, gain margin dB or None) of a loop response.

    ``resp(w)`` returns L at w (rad/s). The gain crossover is the highest |L| = 1 crossing in
    [w_lo, w_hi]; the gain margin is -|L| in dB where L first crosses the negative real
    axis above the gain crossover.
    """
    wc = _last_crossing(lambda w: np.log(np.abs(resp(w))), w_lo, w_hi)
    if wc is None:
        raise LoopError("the loop has no gain crossover below Nyquist")
    pm = _wrap_margin(float(np.angle(resp(np.array([wc]))[0])))

    # gain margin: the first crossing of the negative real axis above the gain crossover
    grid = np.logspace(math.log10(wc), math.log10(w_hi), 2000)
    L = resp(grid)
    idx = np.nonzero((np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & (L.real[:-1] < 0))[0]
    gm = None
    if len(idx):
        lo, hi = grid[idx[0]], grid[idx[0] + 1]
        s_lo = np.sign(L.imag[idx[0]])
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            if np.sign(resp(np.array([mid]))[0].imag) == s_lo:
                lo = mid
            else:
                hi = mid
        gm = -20.0 * math.log10(abs(resp(np.array([math.sqrt(lo * hi)]))[0]))
    return wc, pm, gm


# ---------------------------------------------------------------------------------------
# Poles


def dominant_pair(poles: np.ndarray, zeros: np.ndarray, nyquist_rad_s: float | None = None,
                  cancel_rel: float = CANCEL_REL) -> np.ndarray:
    """The dominant closed-loop poles (complex, s-plane) by the rule in the module docstring.

    ``nyquist_rad_s`` (discrete loops): a pole at |Im s| = pi/T is a negative real z-pole,
    counted as real, not as one half of a complex pair.
    """
    poles = np.asarray(poles, dtype=complex)
    zeros = np.asarray(zeros, dtype=complex)
    keep = [p for p in poles
            if not any(abs(p - z) <= cancel_rel * max(abs(z), 1e-12) for z in zeros)]
    keep = np.array(keep if keep else list(poles), dtype=complex)
    tol = 1e-9 * np.maximum(np.abs(keep), 1.0)
    is_cplx = np.abs(keep.imag) > tol
    if nyquist_rad_s is not None:
        is_cplx &= np.abs(np.abs(keep.imag) - nyquist_rad_s) > 1e-6 * nyquist_rad_s
    upper = keep[is_cplx & (keep.imag > 0)]
    if len(upper):
        p = upper[np.argmax(upper.real)]
        return np.array([p, np.conj(p)])
    return keep[np.argsort(-keep.real)][:2]


def _sort_poles(p: np.ndarray) -> np.ndarray:
    """Slowest (largest real part) first, then by imaginary part descending."""
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((-p.imag, -p.real))]


def continuous_figures(stage: Stage, axis: str) -> LoopFigures:
    num, den = continuous_loop(stage, axis)
    try:
        wc, pm, gm = margins(s_response(num, den), 0.1, math.pi / stage.sample_period_s)
    except LoopError as exc:
        raise LoopError(f"continuous {axis} loop: {exc}") from None
    poles = _sort_poles(np.roots(np.polyadd(den, num)))
    return LoopFigures(axis, "continuous", "continuous", 0, wc, pm, gm, poles,
                       dominant_pair(poles, np.roots(num)), bool(np.all(poles.real < 0)))


def z_to_s(z: np.ndarray, T: float) -> np.ndarray:
    """s = ln(z) / T (principal branch), complex."""
    z = np.asarray(z, dtype=complex)
    with np.errstate(divide="ignore"):
        return np.log(z) / T


def discrete_figures(stage: Stage, axis: str, delay: int | None = None, source: str | None = None,
                     controller: controllers.DiscreteLeadLag | None = None, gain: float = 1.0) -> LoopFigures:
    """Figures of the 5 kHz loop; ``delay``/``source``/``controller`` override the stage's
    choices; ``gain`` as discrete_loop's."""
    T = stage.sample_period_s
    d = delay_samples(stage, delay)
    ctrl = discrete_controller(stage, axis, source) if controller is None else controller
    num, den = discrete_loop(stage, axis, d, controller=ctrl, gain=gain)
    w_nyq = math.pi / T
    try:
        wc, pm, gm = margins(z_response(num, den, T), 0.1, 0.999 * w_nyq)
    except LoopError as exc:
        raise LoopError(f"5 kHz {axis} loop: {exc}") from None
    zp = np.roots(np.polyadd(den, num))
    poles = _sort_poles(z_to_s(zp, T))
    zz = np.roots(num)
    zeros = z_to_s(zz[np.abs(zz) > 1e-12], T)
    return LoopFigures(axis, "discrete", ctrl.source, d, wc, pm, gm, poles,
                       dominant_pair(poles, zeros, w_nyq), bool(np.all(np.abs(zp) < 1.0)))


# ---------------------------------------------------------------------------------------
# Discrete root mapping (docs/model.md §Controllers)


@dataclass(frozen=True, slots=True)
class RootRow:
    """One root of a discrete controller: continuous s-root, exp(sT), the paper's print."""

    axis: str
    root: str  # "zero" | "pole" | "integrator_zero" | "gain"
    s: float  # continuous root (rad/s, the root is at s = -value) or continuous gain
    mapped: float  # exp(-value T), or the matched discrete gain
    paper: float | None  # the printed discrete figure, None where the paper prints none

    @property
    def rel_diff(self) -> float | None:
        return None if self.paper is None else (self.paper - self.mapped) / self.mapped


def root_mapping(stage: Stage) -> list[RootRow]:
    """Every discrete root and gain of the six controllers, mapped vs printed."""
    T = stage.sample_period_s
    rows = []
    for a in AXES:
        ll = stage.controllers.axis(a)
        m = controllers.matched(stage, a)
        p = controllers.paper(stage, a)
        for name in ("zero", "pole", "integrator_zero"):
            v = getattr(ll, name)
            rows.append(RootRow(a, name, v, math.exp(-v * T), None if p is None else getattr(p, name)))
        rows.append(RootRow(a, "gain", ll.gain, m.gain, None if p is None else p.gain))
    return rows
