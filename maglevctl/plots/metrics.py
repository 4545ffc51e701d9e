"""Numbers the plots mark: step response figures, contour error, min/max decimation.

Arrays are SI (s, m); nothing here draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SMOOTH_S = 5e-3
"""Moving mean before a step's rise and settle are read: the paper's 10 nm noise peaks near
150 Hz (6.7 ms), so one sample crossing a level says nothing about a 50 nm step."""

SETTLE_BAND = 0.02
"""Settled: inside +-2 % of the step, or four standard deviations of the smoothed response at
rest, whichever is wider: a 50 nm step in 10 nm rms noise settles into a noise band, and
four of its deviations are left about once in 30 000 independent samples."""


@dataclass(frozen=True)
class StepResponse:
    """One step on one axis: start time, size (m), the 10-90 % rise time and the settle time
    from the start (s; None when it never rises or never settles), overshoot as a fraction of
    the step (0 inside the settle band), and the settle band (m, half-width)."""

    t0: float
    size: float
    rise_s: float | None
    settle_s: float | None
    overshoot: float
    band: float
    rise_from_s: float | None = None  # when the 10 % level is reached, from t0


def moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving mean of ``x`` (n,) over ``n`` samples, the ends over what there is."""
    if n <= 1 or len(x) < 2:
        return np.asarray(x, float)
    c = np.cumsum(np.r_[0.0, x])
    i = np.arange(len(x))
    lo = np.clip(i - n // 2, 0, len(x))
    hi = np.clip(i + n - n // 2, 0, len(x))
    return (c[hi] - c[lo]) / (hi - lo)


def step_response(t, ref, act, t0: float, t1: float) -> StepResponse:
    """The response to the setpoint's move from ``t0`` on, read until ``t1`` (the next move or
    the end). t (n,) s, ref and act (n,) m of one axis, at the trace's rate. A response whose
    rest is noisy (more than 0.5 % of the step) is read through a SMOOTH_S moving mean."""
    w = (t >= t0) & (t <= t1)
    k0 = int(np.searchsorted(t, t0))
    if k0 > 0:  # from the sample before the move: a setpoint that jumps at t0 starts from there
        w[k0 - 1] = True
    if np.count_nonzero(w) < 3 or ref[w][-1] == ref[w][0]:
        return StepResponse(t0, 0.0, None, None, 0.0, 0.0)
    tw, rw = t[w], ref[w]
    y0, size = rw[0], rw[-1] - rw[0]
    raw = (act[w] - y0) / size
    dt = float(np.median(np.diff(tw)))
    rest = np.flatnonzero(rw != rw[-1])
    rest0 = int(rest[-1]) + 1 if len(rest) else 0  # where the setpoint has arrived
    half = rest0 + (len(raw) - rest0) // 2  # the second half of the rest after it: noise, not motion
    noisy = len(raw) - half > 4 and float(np.std(raw[half:])) > 0.005
    frac = moving_mean(raw, max(1, int(round(SMOOTH_S / dt)))) if noisy else raw
    tail = frac[half:]
    band = max(SETTLE_BAND, 4.0 * float(np.std(tail)) if len(tail) > 2 else 0.0)
    rise_from = _crossing(tw, frac, 0.1) if frac.max() >= 0.9 else None
    rise = None if rise_from is None else _crossing(tw, frac, 0.9) - rise_from
    outside = np.flatnonzero(np.abs(frac - 1.0) > band)
    settle = None if len(outside) and outside[-1] == len(frac) - 1 else (
        float(tw[outside[-1] + 1] - t0) if len(outside) else 0.0)
    over = float(frac.max() - 1.0)  # an overshoot inside the band is noise, not overshoot
    return StepResponse(t0, float(size), rise, settle, over if over > band else 0.0, band * abs(size),
                        None if rise_from is None else rise_from - t0)


def _crossing(t, frac, level: float) -> float:
    """First time ``frac`` reaches ``level``, interpolated between samples."""
    k = int(np.argmax(frac >= level))
    if k == 0:
        return float(t[0])
    a, b = frac[k - 1], frac[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * (level - a) / (b - a))


def contour_error(path: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point to the polyline ``path`` and the nearest point on it.

    path (m, 2) the setpoint samples in order, pts (n, 2): returns (n,) m and (n, 2) m. The
    error across the path, not the lag along it (the paper's Figs. 11-12 show the path
    followed, not the timing)."""
    from scipy.spatial import cKDTree

    keep = np.r_[True, np.any(np.diff(path, axis=0) != 0, axis=1)]
    path = path[keep]
    if len(path) < 2:
        d = pts - path[0]
        return np.hypot(d[:, 0], d[:, 1]), np.repeat(path[:1], len(pts), axis=0)
    _, i = cKDTree(path).query(pts)
    best_d = np.full(len(pts), np.inf)
    best_p = np.zeros_like(pts)
    for j in (np.maximum(i - 1, 0), np.minimum(i, len(path) - 2)):  # the segments either side
        a, b = path[j], path[j + 1]
        ab = b - a
        s = np.clip(np.einsum("ij,ij->i", pts - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
        p = a + s[:, None] * ab
        d = np.hypot(*(pts - p).T)
        better = d < best_d
        best_d[better], best_p[better] = d[better], p[better]
    return best_d, best_p


def minmax(x: np.ndarray, y: np.ndarray, buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """``y`` (n,) or (n, k) decimated to at most 2 * ``buckets`` points that keep every
    bucket's minimum and maximum, drawn as a stroke from one to the other at the bucket's
    start and end times: a peak one sample wide survives, however long the run."""
    n = len(x)
    if n <= 2 * buckets:
        return x, y
    edges = np.linspace(0, n, buckets + 1).astype(int)
    y2 = y if y.ndim == 2 else y[:, None]
    xs, ys = [], []
    for c in range(y2.shape[1]):
        lo = np.minimum.reduceat(y2[:, c], edges[:-1])
        hi = np.maximum.reduceat(y2[:, c], edges[:-1])
        ys.append(np.column_stack([lo, hi]).ravel())
    mid = x[edges[:-1]]
    end = x[np.maximum(edges[1:] - 1, edges[:-1])]
    xs = np.column_stack([mid, end]).ravel()
    out = np.column_stack(ys)
    return xs, out if y.ndim == 2 else out[:, 0]
