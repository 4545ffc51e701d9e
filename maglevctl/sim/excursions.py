"""Where a pose stream leaves the soft range: the predicted one (check) or the true one (run).

Nine quantities per sample: the six axes and the three vertical sensor readings (each the
platen's height at its sensor, against z's range). A sample is outside when a quantity
passes its soft limit by more than the stage's noise margin (``limits.noise_margin_m`` for
lengths, ``noise_margin_rad`` for angles): ``check`` predicts the pose without noise and
``run`` measures it with the noise, so both allow the same margin and give one verdict.

An excursion is a run of outside samples on one side of one quantity; it is charged to the
statement where it begins (a pose carried past the limit stays there through the dwells
after it), with its largest excess over the soft limit. The hard range (the sensors' range,
past which the simulated stage faults) is compared with the same excess afterwards.
One compiled pass per chunk; nothing is kept per sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl.compiled import kernel
from maglevctl.stage.description import AXES

NAMES = (*AXES, "vertical sensor A reading", "vertical sensor B reading", "vertical sensor C reading")
NQ = 9


@kernel("void(f8[:, ::1], i8[::1], i8, i8, f8[:, ::1], f8[::1], f8[::1], f8[::1], b1[::1], i8[::1], "
        "f8[:, ::1], i8[:, ::1], f8[::1], i8[::1])")
def _fold(pose, stmt, g0, nst, Sv, lo, hi, margin, prev, owner, worst, worst_at, ext, ext_at):
    """Fold pose (n, 6) with statement slots stmt (n,) into the excursion tables: per channel
    c = 2 q + side (side 0 above hi[q], 1 below lo[q]) ``prev`` (2 NQ,) whether the last
    sample was outside, ``owner`` its excursion's statement slot, ``worst`` / ``worst_at``
    (nst + 1, 2 NQ) the largest excess and its sample; ``ext`` / ``ext_at`` (2 NQ,) the
    overall min (even) and max (odd) of each quantity and their samples.

    Two passes: the chunk's extremes first, then, only for a channel whose extreme is
    outside (x - hi[q] is monotonic in x: the largest excess is the maximum's), the
    excursions sample by sample. A chunk inside the range costs the extremes alone."""
    n = pose.shape[0]
    mn = np.full(NQ, np.inf)
    mx = np.full(NQ, -np.inf)
    imn = np.zeros(NQ, dtype=np.int64)
    imx = np.zeros(NQ, dtype=np.int64)
    for k in range(n):
        for q in range(NQ):
            x = pose[k, q] if q < 6 else _reading(Sv, pose, k, q - 6)
            if x < mn[q]:
                mn[q] = x
                imn[q] = k
            if x > mx[q]:
                mx[q] = x
                imx[q] = k
    for q in range(NQ):
        if mn[q] < ext[2 * q]:
            ext[2 * q] = mn[q]
            ext_at[2 * q] = g0 + imn[q]
        if mx[q] > ext[2 * q + 1]:
            ext[2 * q + 1] = mx[q]
            ext_at[2 * q + 1] = g0 + imx[q]
        for side in range(2):
            c = 2 * q + side
            peak = mx[q] - hi[q] if side == 0 else lo[q] - mn[q]
            if not peak > margin[q]:
                prev[c] = False  # every sample inside: an excursion in progress ended at the first
                continue
            for k in range(n):
                x = pose[k, q] if q < 6 else _reading(Sv, pose, k, q - 6)
                e = x - hi[q] if side == 0 else lo[q] - x
                if e > margin[q]:
                    if not prev[c]:
                        s = stmt[k]
                        owner[c] = s if 0 <= s < nst else nst
                        prev[c] = True
                    o = owner[c]
                    if e > worst[o, c]:
                        worst[o, c] = e
                        worst_at[o, c] = g0 + k
                else:
                    prev[c] = False


@kernel("f8(f8[:, ::1], f8[:, ::1], i8, i8)")
def _reading(Sv, pose, k, j):
    """Vertical sensor j's reading at row k of pose (n, 6): its height from z, theta and psi."""
    return Sv[j, 0] * pose[k, 2] + Sv[j, 1] * pose[k, 3] + Sv[j, 2] * pose[k, 4]


@dataclass(frozen=True)
class Excursion:
    """One excursion past a soft limit: the quantity (index into NAMES), side ("above" or
    "below"), the statement it began in (-1 for none), the value reached (m or rad), the soft
    limit, the hard limit on that side (None where the stage has none), the run sample."""

    quantity: int
    side: str
    stmt: int
    value: float
    soft: float
    hard: float | None
    sample: int

    @property
    def excess(self) -> float:
        return abs(self.value - self.soft)

    @property
    def faults(self) -> bool:
        """Past the hard range: the simulated stage faults there."""
        return self.hard is not None and (self.value > self.hard if self.side == "above" else self.value < self.hard)


class ExcursionTracker:
    """Folds a pose stream chunk by chunk; ``excursions()`` lists what left the soft range."""

    def __init__(self, stage, n_statements: int):
        from maglevctl.stage.geometry import vertical_sensor_matrix

        L, se = stage.limits, stage.sensors
        self.nst = int(n_statements)
        self.Sv = np.ascontiguousarray(vertical_sensor_matrix(stage), dtype=float)
        z = L.axis("z")
        self.lo = np.array([L.axis(a).min for a in AXES] + [z.min] * 3)
        self.hi = np.array([L.axis(a).max for a in AXES] + [z.max] * 3)
        self.margin = np.array([L.noise_margin_m] * 3 + [L.noise_margin_rad] * 3 + [L.noise_margin_m] * 3)
        none = (None, None)
        # z is the height at no sensor, but at zero tilt every reading is z: it shares their range
        hard = [se.x_range_m, se.y_range_m, se.vertical_range_m, none, none, none] + [se.vertical_range_m] * 3
        self.hard = [(h[0], h[1]) for h in hard]
        self.prev = np.zeros(2 * NQ, dtype=np.bool_)
        self.owner = np.zeros(2 * NQ, dtype=np.int64)
        self.worst = np.full((self.nst + 1, 2 * NQ), -np.inf)
        self.worst_at = np.zeros((self.nst + 1, 2 * NQ), dtype=np.int64)
        self.ext = np.tile([np.inf, -np.inf], NQ)
        self.ext_at = np.zeros(2 * NQ, dtype=np.int64)

    def add(self, pose: np.ndarray, stmt: np.ndarray, g0: int) -> None:
        """pose (n, 6) of run samples g0 .. g0 + n - 1; stmt (n,) their statements."""
        if len(pose):
            _fold(np.ascontiguousarray(pose, dtype=float), np.asarray(stmt, dtype=np.int64), int(g0), self.nst,
                  self.Sv, self.lo, self.hi, self.margin, self.prev, self.owner, self.worst, self.worst_at,
                  self.ext, self.ext_at)

    def excursions(self) -> list[Excursion]:
        """Each excursion; a reading's is left out where z's of the same statement and side
        says the same (no tilt: the readings are z)."""
        out = []
        W = self.worst
        for o, c in zip(*np.nonzero(np.isfinite(W))):
            q, side = divmod(int(c), 2)
            e = float(W[o, c])
            if q >= 6 and abs(e - W[o, 4 + side]) <= self.margin[q]:
                continue
            soft = float(self.hi[q] if side == 0 else self.lo[q])
            h = self.hard[q][1 - side]
            out.append(Excursion(q, "above" if side == 0 else "below", int(o) if o < self.nst else -1,
                                 soft + e if side == 0 else soft - e, soft, h, int(self.worst_at[o, c])))
        return sorted(out, key=lambda x: (x.sample, x.quantity))

    def extremes(self) -> dict:
        """{name: (min, max)} over what was folded (the six axes and three readings)."""
        return {n: (float(self.ext[2 * q]), float(self.ext[2 * q + 1])) for q, n in enumerate(NAMES)}

