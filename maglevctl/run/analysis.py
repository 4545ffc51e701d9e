"""Signal analysis of a run: the standstill noise and its spectrum (cf. the paper's Fig. 10).

Works on a RunResult (run/result.py); the report (run/report.py) and the plots
(maglevctl/plots/) show what it finds.
"""

from __future__ import annotations

import numpy as np

from maglevctl.run.result import RunResult
from maglevctl.stage.description import AXES

MIN_STANDSTILL_TAIL_S = 0.1
"""Shortest analysed rest (the second half of the longest one) for a noise figure: 10 Hz
bins. A shorter rest, e.g. the 50 ms dwell of backforth.prog, is mostly the settling tail."""

PEAK_FROM_HZ = 20.0
"""The spectrum peak is sought above this: below it the slow settling tail (the pole near
-10 rad/s) still shows through the detrend."""

NOISE_FLOOR_M = 1e-12
"""Below this rms (1 pm, far under the 0.6 nm sensor resolution) a rest has no noise to
find a spectrum peak in: --ideal leaves about 1e-15 m of rounding."""

DETREND_DEGREE = 3
"""Polynomial removed from a rest before its noise figure. In ``maglevctl run
programs/wafer.prog`` the second half of a 700 ms dwell after a 10 mm step still carries a
156 nm rms settling tail: a quadratic left x at 20.2 nm rms, a cubic gives 11.97 nm. Over
rests of seconds the degree moves the figure by under 0.01 nm: 12.12 nm for
programs/step_50nm.prog, 11.45 nm for a program of ``dwell 5s``."""


def has_standstill(r: RunResult) -> bool:
    """True when the longest rest is long enough for the noise figures and spectrum."""
    return r.standstill is not None and len(r.standstill.err) // 2 * r.period_s >= MIN_STANDSTILL_TAIL_S


def standstill_noise(r: RunResult) -> dict | None:
    """rms of the *measured* error over the longest stretch at rest (what the paper's Fig. 10
    shows): its second half, with a cubic trend (the settling tail) removed; ``trend_rms`` is
    the rms of what was removed about its mean, so the tail's size stays visible;
    ``true_rms`` the same of the true error (the platen's own jitter: the disturbance's share,
    with the loop's response to the sensor noise)."""
    if not has_standstill(r):
        return None
    tail = standstill_tail(r)
    e = detrend(tail)
    rms = np.sqrt(np.mean(e * e, axis=0))
    trend = tail - e
    trend_rms = np.sqrt(np.mean((trend - trend.mean(axis=0)) ** 2, axis=0))
    f, P = spectrum(e[:, 0], r.period_s)
    hi = f >= PEAK_FROM_HZ
    t0 = r.standstill.t0_s + (len(r.standstill.err) - len(e)) * r.period_s
    true = r.standstill.true_err
    true_rms = None
    if true is not None:
        et = detrend(true[len(true) // 2:])
        true_rms = {a: float(v) for a, v in zip(AXES, np.sqrt(np.mean(et * et, axis=0)))}
    return {"t0_s": t0, "duration_s": len(e) * r.period_s, "line": r.standstill.line,
            "measured_rms": {a: float(rms[i]) for i, a in enumerate(AXES)},
            "true_rms": true_rms,
            "trend_rms": {a: float(trend_rms[i]) for i, a in enumerate(AXES)},
            # with --ideal the rest is still to 1e-15 m: its "peak" would be rounding noise
            "x_peak_hz": float(f[hi][np.argmax(P[hi])]) if hi.any() and rms[0] > NOISE_FLOOR_M else None}


def standstill_tail(r: RunResult) -> np.ndarray:
    """The second half of the longest stretch at rest: the first half still settles."""
    e = r.standstill.err
    return e[len(e) // 2:]


def detrend(e: np.ndarray, degree: int = DETREND_DEGREE) -> np.ndarray:
    """(n, k) with a least-squares polynomial of ``degree`` removed per column.

    A stretch at rest often still carries the slow settling tail of the move before it
    (the loop's pole near -10 rad/s); removing a cubic leaves the noise (DETREND_DEGREE).
    """
    t = np.linspace(-1.0, 1.0, len(e))
    V = np.vander(t, degree + 1)
    coef, *_ = np.linalg.lstsq(V, e, rcond=None)
    return e - V @ coef


def spectrum(x: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum (Hann window) of x: (f Hz, amplitude in x's unit)."""
    n = len(x)
    w = np.hanning(n)
    X = np.fft.rfft((x - x.mean()) * w)
    return np.fft.rfftfreq(n, T), 2.0 * np.abs(X) / w.sum()
