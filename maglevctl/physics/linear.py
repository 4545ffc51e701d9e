"""The linear closed loop at 5 kHz, as a simulator: per axis the discrete controller, the
computation delay and the exact ZOH plant (the loops ``maglevctl model`` analyses), with
no noise and no nonlinear term. ``check`` predicts runs with it (check/predict.py), and
the learning control takes its process sensitivity for its learning filter (run/learn.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl.compiled import kernel
from maglevctl.physics.model import Model


@kernel("b1(i8, f8[:, ::1], f8[:, ::1], b1, f8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[::1], "
        "f8[:, ::1], f8[:, ::1], f8[:, ::1])")
def _axis_still(i, ref, acc, use_ff, home, bq, Ad, Bd, Mm, xs, ce, cu, dbuf):
    """True when decoupled axis i is at a fixed point of its recursion for all of ref (n, 6):
    its setpoint constant, no feedforward reaching it, and one period computed from its state
    giving that state back exactly (so every period after gives it too). An axis the program
    never moves stays so; :func:`_loop` then skips its arithmetic, with the same results."""
    n = ref.shape[0]
    r = ref[0, i]
    for k in range(1, n):
        if ref[k, i] != r:
            return False
    if use_ff:
        for j in range(6):
            if Mm[i, j] != 0.0:
                for k in range(n):
                    if acc[k, j] != 0.0:
                        return False
    q, v = xs[i], xs[6 + i]
    e = r - (home[i] + q)
    u = bq[i, 0] * e + bq[i, 1] * ce[i, 0] + bq[i, 2] * ce[i, 1] - bq[i, 3] * cu[i, 0] - bq[i, 4] * cu[i, 1]
    if not (ce[i, 0] == e and ce[i, 1] == e and cu[i, 0] == u and cu[i, 1] == u):
        return False
    for s in range(dbuf.shape[0]):
        if dbuf[s, i] != u:
            return False
    return (Ad[i, i] * q + Ad[i, 6 + i] * v + Bd[i, i] * u == q
            and Ad[6 + i, i] * q + Ad[6 + i, 6 + i] * v + Bd[6 + i, i] * u == v)


@kernel("void(f8[:, ::1], f8[:, ::1], f8[::1], f8[::1], f8[::1])")
def _coupled_step(Ad, Bd, xs, f, xn):
    """xs (12,) <- Ad xs + Bd f, the coupled plant's period (xn (12,) scratch)."""
    for i in range(12):
        v = 0.0
        for j in range(12):
            v += Ad[i, j] * xs[j]
        for j in range(6):
            v += Bd[i, j] * f[j]
        xn[i] = v
    for i in range(12):
        xs[i] = xn[i]


@kernel("i8(f8[:, ::1], f8[:, ::1], b1, f8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], b1, "
        "f8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], i8[::1], f8[:, ::1], f8[::1], i8[::1], f8[:, ::1])")
def _loop(ref, acc, use_ff, home, bq, Ad, Bd, Mm, dense, xs, ce, cu, dbuf, step, out_true, ipw, ips, out_w):
    """Advance the linear loop over ref (n, 6); acc (n, 6) the aligned feedforward
    acceleration (read when use_ff). State xs (12,) [q - home, q'], ce / cu (6, 2) controller
    history, dbuf (D + 1, 6) delay ring of wrenches, step (1,) sample counter, all advanced in
    place. out_true (n, 6): the true (= measured) pose per sample. ipw, ips: the in-position
    stop of sim.kernel (ips[0] = 0: off). out_w (n, 6) or (0, 6): the wrench each period
    commands (controller and feedforward; the hover bias is not in it). Returns the periods run."""
    n = ref.shape[0]
    nslot = dbuf.shape[0]
    w = np.empty(6)
    f = np.empty(6)
    xn = np.empty(12)
    hold = ips[0]
    count = ips[1]
    done = 0
    g = step[0]
    slot = g % nslot  # the ring slot of period g, carried (no division per period)
    still = np.zeros(6, dtype=np.bool_)
    if not dense:
        for i in range(6):
            still[i] = _axis_still(i, ref, acc, use_ff, home, bq, Ad, Bd, Mm, xs, ce, cu, dbuf)
    for k in range(n):
        inside = True
        for i in range(6):
            y = home[i] + xs[i]
            out_true[k, i] = y
            e = ref[k, i] - y
            if not abs(e) <= ipw[i]:
                inside = False
            if still[i]:
                w[i] = cu[i, 0]
                continue
            u = bq[i, 0] * e + bq[i, 1] * ce[i, 0] + bq[i, 2] * ce[i, 1] - bq[i, 3] * cu[i, 0] - bq[i, 4] * cu[i, 1]
            ce[i, 1] = ce[i, 0]
            ce[i, 0] = e
            cu[i, 1] = cu[i, 0]
            cu[i, 0] = u
            w[i] = u
        if use_ff:
            for i in range(6):
                if still[i]:
                    continue
                a = 0.0
                for j in range(6):
                    a += Mm[i, j] * acc[k, j]
                w[i] += a
        keep = out_w.shape[0] > k
        for i in range(6):
            dbuf[slot, i] = w[i]
            if keep:
                out_w[k, i] = w[i]
        rs = slot + 1  # (g + 1) % nslot: written D periods ago
        if rs == nslot:
            rs = 0
        for i in range(6):
            f[i] = dbuf[rs, i]
        slot = rs
        if dense:
            _coupled_step(Ad, Bd, xs, f, xn)
        else:
            for i in range(6):
                if still[i]:
                    continue
                q, v = xs[i], xs[6 + i]
                xs[i] = Ad[i, i] * q + Ad[i, 6 + i] * v + Bd[i, i] * f[i]
                xs[6 + i] = Ad[6 + i, i] * q + Ad[6 + i, 6 + i] * v + Bd[6 + i, i] * f[i]
        g += 1
        done += 1
        if hold > 0:
            count = count + 1 if inside else 0
            if count >= hold:
                ips[2] = 1
                break
    step[0] = g
    ips[1] = count
    return done


@dataclass(frozen=True)
class LinearLoop:
    """The linear loop's parameters for one stage: bq (6, 5) controller biquads, Ad (12, 12)
    and Bd (12, 6) ZOH plant about home, Mm (6, 6) mass matrix (feedforward), D delay."""

    bq: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Mm: np.ndarray
    home: np.ndarray
    delay: int
    dense: bool

    @classmethod
    def of(cls, stage, plant=None) -> "LinearLoop":
        """The loop of ``stage``: its controllers and feedforward mass, and the plant of
        ``plant`` (a Stage; default ``stage`` itself: no mismatch)."""
        m = Model.of(stage)
        p = m if plant is None else Model.of(plant)
        Ad, Bd, coupled = p.zoh(m.period_s, gap_law=False)
        if plant is not None:  # the controller commands forces of the nominal K_f; the plant's K_f makes them
            Bd = Bd * (plant.force_law.force_constant_NpA / stage.force_law.force_constant_NpA)
        return cls(m.biquads, Ad, Bd, m.mass, np.array(stage.home.pose, dtype=float),
                   stage.controllers.computation_delay_samples, bool(coupled))

    def process_sensitivity(self, f_hz: np.ndarray, T: float) -> np.ndarray:
        """(6, nf) complex: the position response of each axis to a force (N or N m) added
        to the controller's output, z^-D P / (1 + z^-D C P), at frequencies f_hz (Hz); from
        the per-axis plant (the diagonal of Ad, Bd; decoupled loops only)."""
        z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * T)
        out = np.empty((6, len(z)), complex)
        for i in range(6):
            b0, b1, b2, a1, a2 = self.bq[i]
            C = (b0 + b1 / z + b2 / z**2) / (1 + a1 / z + a2 / z**2)
            A = np.array([[self.Ad[i, i], self.Ad[i, 6 + i]], [self.Ad[6 + i, i], self.Ad[6 + i, 6 + i]]])
            B = np.array([self.Bd[i, i], self.Bd[6 + i, i]])
            # P(z) = [1 0] (zI - A)^-1 B
            det = (z - A[0, 0]) * (z - A[1, 1]) - A[0, 1] * A[1, 0]
            P = ((z - A[1, 1]) * B[0] + A[0, 1] * B[1]) / det
            Dz = z ** (-self.delay)
            out[i] = Dz * P / (1 + Dz * C * P)
        return out


class LinearState:
    """The linear loop at rest at ``pose`` with its controllers at zero (as sim.params
    initial_state starts the simulator)."""

    def __init__(self, loop: LinearLoop, pose):
        self.loop = loop
        self.xs = np.zeros(12)
        self.xs[:6] = np.asarray(pose, dtype=float) - loop.home
        self.ce = np.zeros((6, 2))
        self.cu = np.zeros((6, 2))
        self.dbuf = np.zeros((loop.delay + 1, 6))
        self.step = np.zeros(1, dtype=np.int64)

    def advance(self, ref, acc, out, ipw=None, ips=None, out_w=None) -> int:
        """Run ref (n, 6) (acc: (n, 6) feedforward acceleration, or _NO_ACC); the true pose
        of each period goes to out (at least n rows: the loop writes them unchecked), and with
        ``out_w`` (at least n rows) the wrench it commands (without the hover bias)."""
        if out.shape[0] < ref.shape[0] or out.shape[1] != 6 or (acc is not _NO_ACC and acc.shape != ref.shape):
            raise ValueError(f"out must hold {ref.shape[0]} rows and acc match ref, got {out.shape}, {acc.shape}")
        L = self.loop
        if ipw is None:
            ipw, ips = _INF6, np.zeros(3, dtype=np.int64)
        return int(_loop(ref, acc, acc is not _NO_ACC, L.home, L.bq, L.Ad, L.Bd, L.Mm, L.dense, self.xs, self.ce,
                         self.cu, self.dbuf, self.step, out, ipw, ips, _NO_W if out_w is None else out_w))


_INF6 = np.full(6, np.inf)
_NO_ACC = np.zeros((1, 6))
_NO_W = np.zeros((0, 6))
