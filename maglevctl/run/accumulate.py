"""Streaming reductions of a closed-loop run, chunk by chunk, in bounded memory (the
per-site figures are in run/sites.py).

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
