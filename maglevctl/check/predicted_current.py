"""The phase currents a predicted wrench stream commands: the peak amplitude, compiled, and
the nine phase currents where the amplitude passes the amplifier limit (check/current.py)."""

from __future__ import annotations

import numpy as np

from maglevctl.compiled import kernel


@kernel("void(f8[:, ::1], f8[:, ::1], f8, f8, f8[::1])")
def _amp_fold(w, Tinv, wz, scale, best):
    """The largest phase amplitude of (w + hover bias) rows (n, 6): best[0] value, best[1]
    its row (as a float), per row u = Tinv (w + wz e_z), amplitude scale * max_k |(u_k, u_k+3)|."""
    b = -1.0
    at = -1
    wt = np.empty(6)
    for k in range(w.shape[0]):
        for i in range(6):
            wt[i] = w[k, i]
        wt[2] += wz
        m = 0.0
        for j in range(3):
            a = 0.0
            c = 0.0
            for i in range(6):
                a += Tinv[j, i] * wt[i]
                c += Tinv[j + 3, i] * wt[i]
            h = a * a + c * c
            if h > m:
                m = h
        if m > b:
            b = m
            at = k
    best[0] = np.sqrt(b) * scale if b >= 0 else 0.0
    best[1] = at


class CurrentTracker:
    """The peak phase current amplitude a commanded wrench stream needs (hover bias added),
    and, where it passes the amplifier limit, the phase currents at the pose: the statement,
    value, worst phase and sample of each statement's worst."""

    def __init__(self, stage, n_statements: int):
        import math

        from maglevctl.stage.geometry import allocation_inverse

        self.stage = stage
        self.nst = int(n_statements)
        self.Tinv = np.ascontiguousarray(allocation_inverse(stage))
        amp = math.sqrt(2.0 / 3.0) if stage.coils.transform == "power_invariant" else 1.0
        self.scale = amp / stage.force_law.force_constant_NpA
        self.peak = (0.0, -1, -1)  # value, sample, statement
        self.over: dict[int, tuple[float, int, int]] = {}  # statement -> (A, phase, sample)
        self._best = np.zeros(2)

    def add(self, w: np.ndarray, pose: np.ndarray, stmt: np.ndarray, g0: int) -> None:
        if not len(w):
            return
        _amp_fold(w, self.Tinv, self.stage.mass.weight_N, self.scale, self._best)
        v, k = float(self._best[0]), int(self._best[1])
        if v > self.peak[0]:
            self.peak = (v, g0 + k, int(stmt[k]))
        if v > self.stage.coils.max_current_A * (1 + 1e-9):
            self._phases(w, pose, stmt, g0)

    def _phases(self, w, pose, stmt, g0) -> None:
        from maglevctl.check import current

        wT = np.array(w).T
        wT[2] += self.stage.mass.weight_N
        amp = current.amplitude(self.stage, wT)
        peak, ph, rows = current.over_limit(self.stage, wT, pose, amp, 1e-9)
        for v, p, r in zip(peak, ph, rows):
            s = int(stmt[r]) if 0 <= int(stmt[r]) < self.nst else -1
            if v > self.over.get(s, (0.0,))[0]:
                self.over[s] = (float(v), int(p), g0 + int(r))
