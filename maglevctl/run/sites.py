"""Per exposure site, streamed: move time, settle time, and MA / MSD over the exposure.

A site is a run of consecutive samples with the same site index >= 0. Its move ends at the
last sample with a moving setpoint; the rest is the dwell. The settle time counts from the
end of the move until the planar error max(|e_x|, |e_y|) enters the +-window and stays
there to the end of the dwell (the window is the site's own ``settle=`` from the program
where it gives one, else the run's default); None when it never does (the last dwell sample is outside).
MA and MSD are the norms over (x, y) of the mean and the (population) standard deviation of
the error over the exposure: the dwell after settling, or the whole dwell when the site
never settles.

Everything here is known at the site's end from a few running sums, so no sample is kept:
a moving sample restarts the dwell sums, an outside sample restarts the sums of the
exposure-to-be. ``_site_pass`` does one compiled pass per chunk (numba, GIL-free); the sums
are shifted by the first sample they hold, so the variance loses nothing to cancellation at
these magnitudes (errors of nm to um).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

# state st[...] (float64): the open site and its running sums
_SITE, _LINE, _N, _NDWELL, _LASTOUT, _REFX, _REFY = 0, 1, 2, 3, 4, 5, 6
_W0X, _W0Y, _W1X, _W1Y, _W2X, _W2Y = 7, 8, 9, 10, 11, 12  # whole dwell: shift, sum, sum of squares
_E0X, _E0Y, _E1X, _E1Y, _E2X, _E2Y, _EN = 13, 14, 15, 16, 17, 18, 19  # since the last outside sample
_WIN = 20  # this site's window (m)
_NST = 21
# one finished site per row of out[...]
_O_SITE, _O_LINE, _O_REFX, _O_REFY, _O_MOVE, _O_SETTLE, _O_NDWELL, _O_MA, _O_MSD, _O_WIN = range(10)
_NOUT = 10


@njit(cache=True, nogil=True)
def _finish(st, rate, out, j):
    """Write the open site of ``st`` to out[j]; settle is NaN for never. Durations are sample
    counts over ``rate`` (1/T, Hz): 3500 / 5000 is 0.7, where 3500 * 0.0002 is 0.7000000000000001."""
    n, nd, last = st[_N], st[_NDWELL], st[_LASTOUT]
    out[j, _O_SITE] = st[_SITE]
    out[j, _O_LINE] = st[_LINE]
    out[j, _O_REFX] = st[_REFX]
    out[j, _O_REFY] = st[_REFY]
    out[j, _O_MOVE] = (n - nd) / rate
    out[j, _O_NDWELL] = nd
    out[j, _O_WIN] = st[_WIN]
    if nd == 0:
        out[j, _O_SETTLE] = math.nan
        out[j, _O_MA] = math.nan
        out[j, _O_MSD] = math.nan
        return
    if last < 0 or last < nd - 1:  # settled (at once, or after the last outside sample)
        out[j, _O_SETTLE] = (last + 1.0) / rate
        m, x0, y0, s1x, s1y, s2x, s2y = (st[_EN], st[_E0X], st[_E0Y], st[_E1X], st[_E1Y],
                                         st[_E2X], st[_E2Y])
    else:  # never: the exposure is the whole dwell
        out[j, _O_SETTLE] = math.nan
        m, x0, y0, s1x, s1y, s2x, s2y = (nd, st[_W0X], st[_W0Y], st[_W1X], st[_W1Y],
                                         st[_W2X], st[_W2Y])
    mx, my = s1x / m, s1y / m
    vx = max(s2x / m - mx * mx, 0.0)
    vy = max(s2y / m - my * my, 0.0)
    out[j, _O_MA] = math.hypot(x0 + mx, y0 + my)
    out[j, _O_MSD] = math.hypot(math.sqrt(vx), math.sqrt(vy))


@njit(inline="always", cache=True)
def _accumulate(st, b, ex, ey, first):
    """Add (ex, ey) to the sums at st[b:b + 6] = [shift x, y, sum x, y, sum of squares x, y];
    ``first`` restarts them, shifted by this sample."""
    if first:
        st[b], st[b + 1] = ex, ey
        for i in range(2, 6):
            st[b + i] = 0.0
    dx, dy = ex - st[b], ey - st[b + 1]
    st[b + 2] += dx
    st[b + 3] += dy
    st[b + 4] += dx * dx
    st[b + 5] += dy * dy


@njit(cache=True, nogil=True)
def _site_pass(site, line, ref, moving, err, window, wins, rate, st, out):
    """Advance the site state ``st`` (_NST,) over one chunk; finished sites go to out (rows);
    returns how many. site, line (n,) int; ref, err (n, >= 2); moving (n,) bool; wins (S,)
    the window per site index (NaN: ``window``, the default)."""
    n_out = 0
    for k in range(site.shape[0]):
        s = site[k]
        if s != st[_SITE]:
            if st[_SITE] >= 0:
                _finish(st, rate, out, n_out)
                n_out += 1
            st[:] = 0.0
            st[_SITE] = s
            st[_LINE] = line[k]
            st[_LASTOUT] = -1.0
            st[_WIN] = wins[s] if 0 <= s < wins.shape[0] and wins[s] == wins[s] else window
        if s < 0:
            continue
        st[_N] += 1.0
        st[_REFX] = ref[k, 0]
        st[_REFY] = ref[k, 1]
        if moving[k]:  # the dwell starts after the last moving sample
            st[_NDWELL] = 0.0
            st[_LASTOUT] = -1.0
            st[_EN] = 0.0
            continue
        ex, ey = err[k, 0], err[k, 1]
        _accumulate(st, _W0X, ex, ey, st[_NDWELL] == 0.0)
        if max(abs(ex), abs(ey)) > st[_WIN]:
            st[_LASTOUT] = st[_NDWELL]
            st[_EN] = 0.0
        else:
            _accumulate(st, _E0X, ex, ey, st[_EN] == 0.0)
            st[_EN] += 1.0
        st[_NDWELL] += 1.0
    return n_out


MIN_DWELL_SAMPLES = 2
"""A site whose setpoint rests for fewer samples has no dwell (no settle time, MA or MSD):
a site without ``dwell=`` at the end of a program rests only on the program's last sample."""


@dataclass
class SiteResult:
    index: int
    x_m: float
    y_m: float
    line: int
    move_s: float
    settle_s: float | None
    dwell_s: float
    ma_m: float
    msd_m: float
    window_m: float = float("nan")  # the settle window the site was timed against


class SiteTracker:
    """Sites of a stream fed chunk by chunk (see the module docstring); ``sites`` lists the
    finished ones in time order, ``close()`` finishes the last. Holds no samples.

    window_m: the default settle window; windows: site index -> its own window (the
    program's ``settle=``), which takes precedence for that site.
    """

    def __init__(self, window_m: float, period_s: float, windows: dict | None = None):
        self.window = float(window_m)
        self.T = float(period_s)
        windows = windows or {}
        self._wins = np.full(max(windows, default=-1) + 1, np.nan)
        for k, w in windows.items():
            self._wins[int(k)] = float(w)
        self.sites: list[SiteResult] = []
        self._st = np.zeros(_NST)
        self._st[_SITE] = -1.0
        self._out = np.empty((0, _NOUT))

    def add(self, site: np.ndarray, line: np.ndarray, ref: np.ndarray, moving: np.ndarray, err: np.ndarray) -> None:
        """site (n,) int, line (n,), ref (n, 6) setpoint, moving (n,) bool, err (n, 6)."""
        n = len(site)
        if n == 0:
            return
        if len(self._out) < n + 1:
            self._out = np.empty((n + 1, _NOUT))
        k = _site_pass(np.asarray(site), np.asarray(line), ref, np.asarray(moving, dtype=np.bool_), err,
                       self.window, self._wins, 1.0 / self.T, self._st, self._out)
        self._collect(k)

    def close(self) -> None:
        """Finish the open site, if any (the stream ended inside it)."""
        if self._st[_SITE] >= 0:
            if not len(self._out):
                self._out = np.empty((1, _NOUT))
            _finish(self._st, 1.0 / self.T, self._out, 0)
            self._collect(1)
        self._st[:] = 0.0
        self._st[_SITE] = -1.0

    def _collect(self, k: int) -> None:
        rate = 1.0 / self.T
        for row in self._out[:k]:
            settle = None if math.isnan(row[_O_SETTLE]) else float(row[_O_SETTLE])
            move, nd, ma, msd = float(row[_O_MOVE]), float(row[_O_NDWELL]), float(row[_O_MA]), float(row[_O_MSD])
            if nd < MIN_DWELL_SAMPLES:  # no dwell: the program's last sample at rest is not one
                move, nd, settle, ma, msd = (round(move * rate) + nd) / rate, 0.0, None, math.nan, math.nan
            self.sites.append(SiteResult(int(row[_O_SITE]), float(row[_O_REFX]), float(row[_O_REFY]),
                                         int(row[_O_LINE]), move, settle, nd / rate, ma, msd, float(row[_O_WIN])))
