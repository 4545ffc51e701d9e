"""Streaming reductions of a closed-loop run, chunk by chunk, in bounded memory.

Every accumulator takes chunks of the setpoint stream and the simulation result for the same
samples and keeps only fixed-size state (or one open site), so a one-hour program holds no
more than one chunk of samples at a time.

Error is the *actual* (true) pose minus the setpoint, per axis, in m or rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class GroupStats:
    """Sums per group key (statement, or statement x iteration): n, sum e^2, max |e|, power."""

    n: dict = field(default_factory=dict)
    sum_e2: dict = field(default_factory=dict)
    max_e: dict = field(default_factory=dict)
    sum_p: dict = field(default_factory=dict)
    max_p: dict = field(default_factory=dict)

    def add(self, keys: np.ndarray, err: np.ndarray, power: np.ndarray) -> None:
        """keys (n,) int64, err (n, 6), power (n,).

        Keys come in long runs (one statement after another), so the reduction works on the
        runs in time order, with no sort: reduceat over each run, then a merge per run.
        The runner now uses the compiled pass of run/fused.py and ``merge``; this numpy form
        stays as the plain statement of what that pass computes.
        """
        if len(keys) == 0:
            return
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        counts = np.diff(np.r_[starts, len(keys)])
        s2 = np.add.reduceat(err * err, starts, axis=0)
        mx = np.maximum.reduceat(np.abs(err), starts, axis=0)
        sp = np.add.reduceat(power, starts)
        mp = np.maximum.reduceat(power, starts)
        for j, key in enumerate(keys[starts].tolist()):
            self.merge(key, int(counts[j]), s2[j], mx[j], float(sp[j]), float(mp[j]))

    def merge(self, key, n: int, sum_e2: np.ndarray, max_e: np.ndarray, sum_p: float, max_p: float) -> None:
        if key in self.n:
            self.n[key] += n
            self.sum_e2[key] = self.sum_e2[key] + sum_e2
            self.max_e[key] = np.maximum(self.max_e[key], max_e)
            self.sum_p[key] += sum_p
            self.max_p[key] = max(self.max_p[key], max_p)
        else:
            self.n[key] = n
            self.sum_e2[key] = np.array(sum_e2, dtype=float)
            self.max_e[key] = np.array(max_e, dtype=float)
            self.sum_p[key] = sum_p
            self.max_p[key] = max_p

    def regroup(self, key_of, keep=None) -> "GroupStats":
        """The same sums grouped by ``key_of(key)`` (e.g. statement from statement x iteration),
        over the keys for which ``keep(key)`` holds (all when None)."""
        out = GroupStats()
        for k in self.n:
            if keep is None or keep(k):
                out.merge(key_of(k), self.n[k], self.sum_e2[k], self.max_e[k], self.sum_p[k], self.max_p[k])
        return out

    def summary(self, key) -> dict:
        n = self.n[key]
        return {
            "n": n,
            "rms": np.sqrt(self.sum_e2[key] / n),
            "max": self.max_e[key],
            "mean_W": self.sum_p[key] / n,
            "peak_W": self.max_p[key],
        }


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


class SiteTracker:
    """Per exposure site: move time, settle time into +-window, MA and MSD over the dwell.

    A site is the run of consecutive samples with the same site index >= 0. Its move ends at
    the last sample with a moving setpoint; the rest is the dwell. Settle time counts from the
    end of the move until the planar error max(|e_x|, |e_y|) enters the window and stays
    there to the end of the dwell; None when it never does. MA and MSD are the norms over
    (x, y) of the mean and standard deviation of the error over the exposure, i.e. the
    dwell after settling (the whole dwell when the site never settles).
    """

    def __init__(self, window_m: float, period_s: float):
        self.window = window_m
        self.T = period_s
        self.sites: list[SiteResult] = []
        self._carry: dict | None = None

    def add(self, site: np.ndarray, line: np.ndarray, ref: np.ndarray, moving: np.ndarray, err: np.ndarray) -> None:
        """site (n,) int, line (n,), ref (n, 6) setpoint, moving (n,) bool, err (n, 6)."""
        chunk = {"site": site, "line": line, "ref": ref[:, :2], "moving": moving, "err": err[:, :2]}
        if self._carry is not None and len(site):
            # only the chunk's first run can continue the carried site: join that run alone,
            # not the whole chunk (a concatenation of every array of it, each chunk)
            b0 = int(np.argmax(site != site[0])) or len(site)
            head = {k: np.concatenate([self._carry[k], v[:b0]]) for k, v in chunk.items()}
            self._carry = None
            self._runs(head)
            if b0 == len(site):
                return
            self.close()  # the head's last run ends where the next site begins
            chunk = {k: v[b0:] for k, v in chunk.items()}
        self._runs(chunk)

    def _runs(self, chunk: dict) -> None:
        """Finish every run of ``chunk`` but the last; carry that one on if it is a site."""
        s = chunk["site"]
        if len(s) == 0:
            return
        bounds = np.flatnonzero(np.r_[True, s[1:] != s[:-1], True])
        for a, b in zip(bounds[:-2], bounds[1:-1]):
            self._finish(chunk, a, b)
        a = bounds[-2]
        if s[a] >= 0:  # only an open site is carried on; samples outside any site are done
            # a copy: the caller may reuse its chunk buffers, and a view would keep them alive
            self._carry = {k: v[a:].copy() for k, v in chunk.items()}

    def close(self) -> None:
        if self._carry is not None and len(self._carry["site"]):
            self._finish(self._carry, 0, len(self._carry["site"]))
        self._carry = None

    def _finish(self, c: dict, a: int, b: int) -> None:
        idx = int(c["site"][a])
        if idx < 0:
            return
        moving = c["moving"][a:b]
        mv = np.flatnonzero(moving)
        move_end = int(mv[-1]) + 1 if len(mv) else 0
        err = c["err"][a:b]
        dwell = err[move_end:]
        n_dwell = len(dwell)
        settle = None
        if n_dwell:
            # max over the two columns as one elementwise maximum: np.max(axis=1) over a
            # 2-wide axis is about 20x slower
            outside = np.flatnonzero(np.maximum(np.abs(dwell[:, 0]), np.abs(dwell[:, 1])) > self.window)
            if len(outside) == 0:
                settle = 0.0
            elif outside[-1] < n_dwell - 1:
                settle = (int(outside[-1]) + 1) * self.T
        # MA and MSD over the exposure: the dwell after settling (all of it if it never settles)
        expo = dwell[int(round(settle / self.T)):] if settle is not None else dwell
        ma = float(np.hypot(*expo.mean(axis=0))) if len(expo) else float("nan")
        msd = float(np.hypot(*expo.std(axis=0))) if len(expo) else float("nan")
        ref = c["ref"][b - 1]
        self.sites.append(SiteResult(idx, float(ref[0]), float(ref[1]), int(c["line"][a]),
                                     move_end * self.T, settle, n_dwell * self.T, ma, msd))


class Decimator:
    """Keeps every k-th sample of named arrays for plots and --save."""

    def __init__(self, every: int):
        self.every = max(1, int(every))
        self._offset = 0
        self.parts: dict[str, list[np.ndarray]] = {}

    def add(self, **arrays: np.ndarray) -> None:
        n = len(next(iter(arrays.values())))
        first = (-self._offset) % self.every
        sel = slice(first, n, self.every)
        for k, v in arrays.items():
            # a copy: a strided view would keep the whole chunk it came from alive
            self.parts.setdefault(k, []).append(np.array(np.asarray(v)[sel]))
        self._offset += n

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.concatenate(v) for k, v in self.parts.items()}
