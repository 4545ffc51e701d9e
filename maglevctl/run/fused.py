"""One compiled pass per chunk for the per-sample reductions of ``execute``.

The runner used to reduce each simulated chunk in about fifteen numpy passes (error,
key runs, reduceat sums and maxima, moving flags), which
cost as much as the simulation itself. ``reduce_chunk`` does the same work in one numba
pass with the same results bit for bit: every sum is taken in the order numpy takes it
(sequential per column for the (n, 6) reduceat, numpy's pairwise summation for the 1-D
power sums), so the reported figures do not move (tests/test_run_fused.py checks this).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from maglevctl.arrays import carve
from maglevctl.stage.description import AXES

_PW_BLOCK = 128  # numpy's PW_BLOCKSIZE (umath loops_utils pairwise_sum)


@njit(inline="always", cache=True)
def _term(a, i, square):
    return a[i] * a[i] if square else a[i]


@njit(cache=True, nogil=True)
def _pairwise_sum(a, lo, hi, square):
    """sum(a[lo:hi]) (of a^2 with ``square``) in numpy's pairwise order, bit for bit.

    numpy (umath pairwise_sum): under 8 terms a plain loop; up to 128, eight interleaved
    partial sums combined as ((r0+r1)+(r2+r3))+((r4+r5)+(r6+r7)), then the remainder;
    beyond, the two halves (the first a multiple of 8 long) recursively. a^2 is rounded
    before it is added (no FMA: numba does not contract without fastmath), as err * err is.
    """
    n = hi - lo
    if n < 8:
        s = 0.0
        for i in range(lo, hi):
            s += _term(a, i, square)
        return s
    if n <= _PW_BLOCK:
        r0, r1, r2, r3 = _term(a, lo, square), _term(a, lo + 1, square), _term(a, lo + 2, square), _term(a, lo + 3, square)
        r4, r5, r6, r7 = _term(a, lo + 4, square), _term(a, lo + 5, square), _term(a, lo + 6, square), _term(a, lo + 7, square)
        i = lo + 8
        end8 = lo + n - n % 8
        while i < end8:
            r0 += _term(a, i, square)
            r1 += _term(a, i + 1, square)
            r2 += _term(a, i + 2, square)
            r3 += _term(a, i + 3, square)
            r4 += _term(a, i + 4, square)
            r5 += _term(a, i + 5, square)
            r6 += _term(a, i + 6, square)
            r7 += _term(a, i + 7, square)
            i += 8
        s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < hi:
            s += _term(a, i, square)
            i += 1
        return s
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise_sum(a, lo, lo + n2, square) + _pairwise_sum(a, lo + n2, hi, square)


@njit(cache=True, nogil=True)
def _first_plus_rest(a, lo, hi, square):
    """np.add.reduceat's sum of a[lo:hi] (hi > lo): a[lo] + the pairwise sum of the rest;
    numpy takes this order per column even when reducing (n, 6) along axis 0."""
    first = _term(a, lo, square)
    return first + _pairwise_sum(a, lo + 1, hi, square) if hi - lo > 1 else first


@njit(cache=True, nogil=True)
def _reduce(true, meas, ref, vel, stmt, iteration, approach, power, n_iter,
            err, meas_err, moving, r_start, r_key, r_s2, r_max, r_sp, r_mp, bad_vel, planar):
    """Fill err, meas_err (n, 6), moving (n,) and the per-run arrays; return the run count.

    A run is a stretch of equal key = ((stmt + 1) * n_iter + iteration + 1) * 2 + approach.
    r_start (n,), r_key (n,), r_s2 / r_max (n, 6), r_sp / r_mp (n,): one row per run.
    bad_vel (2,) int64 gets the first (sample, axis) of a non-finite velocity (else -1, -1).
    planar (2,) gets the largest planar error e_x^2 + e_y^2 and its sample (for the zoom).
    """
    n = true.shape[0]
    use_app = approach.shape[0] > 0
    nr = -1
    prev = np.int64(-1)
    pmax = -1.0
    pk = 0
    for k in range(n):
        key = ((np.int64(stmt[k]) + 1) * n_iter + (np.int64(iteration[k]) + 1)) * 2
        if use_app and approach[k]:
            key += 1
        if k == 0 or key != prev:
            # a new run: its first sample initialises the sums as reduceat does
            nr += 1
            r_start[nr] = k
            r_key[nr] = key
            prev = key
            for i in range(6):
                e = true[k, i] - ref[k, i]
                err[k, i] = e
                r_max[nr, i] = abs(e)
        else:
            for i in range(6):
                e = true[k, i] - ref[k, i]
                err[k, i] = e
                if abs(e) > r_max[nr, i] or e != e:
                    r_max[nr, i] = abs(e)  # a NaN sticks, as in np.maximum
        mv = False
        for i in range(6):
            meas_err[k, i] = meas[k, i] - ref[k, i]
            v = vel[k, i]
            if v != 0.0:
                mv = True
            if bad_vel[0] < 0 and not math.isfinite(v):
                bad_vel[0] = k
                bad_vel[1] = i
        moving[k] = mv
        ep = err[k, 0] * err[k, 0] + err[k, 1] * err[k, 1]
        if ep > pmax:
            pmax = ep
            pk = k
    planar[0] = pmax
    planar[1] = pk
    nr += 1
    for j in range(nr):
        lo = r_start[j]
        hi = r_start[j + 1] if j + 1 < nr else n
        # the sums in np.add.reduceat's order (err * err then reduceat, as GroupStats.add)
        for i in range(6):
            r_s2[j, i] = _first_plus_rest(err[:, i], lo, hi, True)
        r_sp[j] = _first_plus_rest(power, lo, hi, False)
        mp = power[lo]
        for k in range(lo + 1, hi):
            if power[k] > mp:
                mp = power[k]
        r_mp[j] = mp
    return nr


@dataclass
class ChunkReduction:
    """What one chunk gives the accumulators.

    err, meas_err (n, 6): true and measured pose minus setpoint; moving (n,) bool: the
    setpoint velocity is non-zero on some axis. Runs of equal key in time order: keys (r,)
    int64, counts (r,), sum_e2 / max_e (r, 6), sum_p / max_p (r,) W. planar_max: the largest
    planar error |(e_x, e_y)| and planar_at its sample.
    """

    err: np.ndarray
    meas_err: np.ndarray
    moving: np.ndarray
    keys: np.ndarray
    counts: np.ndarray
    sum_e2: np.ndarray
    max_e: np.ndarray
    sum_p: np.ndarray
    max_p: np.ndarray
    planar_max: float = 0.0
    planar_at: int = 0


class ChunkReducer:
    """Runs ``_reduce`` into buffers kept between chunks (fresh arrays per chunk page-fault).

    The arrays of a result are overwritten by the next ``reduce`` call: consumers that keep
    samples (Decimator, SiteTracker, the standstill tail) copy them.
    """

    def __init__(self, n_iter: int):
        self.n_iter = int(n_iter)
        self._cap = 0
        self._bufs: tuple = ()

    def _buffers(self, n: int) -> tuple:
        if n > self._cap:
            self._cap = n
            # the float buffers cut from one block: huge pages from 4 MiB on (maglevctl.arrays)
            err, meas_err, s2, mx, sp, mp = carve((n,) * 6, ((6,), (6,), (6,), (6,), (), ()))
            self._bufs = (err, meas_err, np.empty(n, bool), np.empty(n, np.int64), np.empty(n, np.int64),
                          s2, mx, sp, mp)
        return tuple(b[:n] for b in self._bufs)

    def reduce(self, true, meas, ref, vel, stmt, iteration, approach, power) -> ChunkReduction:
        """true, meas, ref, vel (n, 6); stmt, iteration (n,) int; approach (n,) bool or None;
        power (n,) W. (Phase and motor sums come from the kernel's Summary.)"""
        n = true.shape[0]
        err, meas_err, moving, start, key, s2, mx, sp, mp = self._buffers(n)
        app = np.zeros(0, bool) if approach is None else approach
        bad = np.full(2, -1, np.int64)
        planar = np.zeros(2)
        nr = _reduce(true, meas, ref, vel, stmt, iteration, app, np.ascontiguousarray(power),
                     self.n_iter, err, meas_err, moving, start, key, s2, mx, sp, mp, bad, planar)
        if bad[0] >= 0:  # the check Simulator.run makes of ref_vel, folded into this pass
            raise ValueError(f"ref_vel is not finite at sample {bad[0]}, axis {AXES[bad[1]]}")
        counts = np.diff(np.append(start[:nr], n))
        return ChunkReduction(err, meas_err, moving, key[:nr], counts, s2[:nr], mx[:nr], sp[:nr], mp[:nr],
                              float(np.sqrt(planar[0])), int(planar[1]))
