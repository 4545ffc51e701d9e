"""Phase currents for a wrench, as the check bounds them: the amplitude, then the phases.

Per motor the phase currents are the DQ currents [i_Q, i_D] = u / K_f rotated by the
commutation angle (physics/motor.py), so every phase of motor k stays within its amplitude
amp * |i_dq,k| (amp = sqrt(2/3) for the power-invariant transform), and one phase reaches it
wherever the angle puts that phase at its peak. The amplitude needs no angle: it is the
figure the check reports ("peak phase current amplitude"), and a point whose amplitude
passes the amplifier limit has its nine phase currents computed at its pose to decide.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.compiled import kernel

PHASES = tuple(f"{m}_{p}" for m in "ABC" for p in "abc")


def amplitude(stage, wrench_T: np.ndarray) -> np.ndarray:
    """(n,) the largest phase amplitude of the three motors (A) for total wrenches (6, n)
    (gravity included), at the nominal gap."""
    from maglevctl.stage.geometry import allocation_inverse

    uT = allocation_inverse(stage) @ wrench_T
    amp = math.sqrt(2.0 / 3.0) if stage.coils.transform == "power_invariant" else 1.0
    env = np.maximum(np.maximum(np.hypot(uT[0], uT[3]), np.hypot(uT[1], uT[4])), np.hypot(uT[2], uT[5]))
    env *= amp / stage.force_law.force_constant_NpA
    return env


@kernel("void(f8[:, ::1], f8[:, ::1], f8[::1], f8, f8[::1])")
def _amp_of_acc(AT, TM, tg, scale, out):
    """out (n,): scale * max_k |(u_k, u_k+3)| for u = TM a + tg, a the columns of AT (6, n)."""
    for k in range(AT.shape[1]):
        m = 0.0
        for j in range(3):
            a = tg[j]
            c = tg[j + 3]
            for i in range(6):
                a += TM[j, i] * AT[i, k]
                c += TM[j + 3, i] * AT[i, k]
            h = a * a + c * c
            if h > m:
                m = h
        out[k] = math.sqrt(m) * scale


def planned_amplitude(stage, AT: np.ndarray) -> np.ndarray:
    """(n,) the phase amplitude (A) the planned accelerations AT (6, n) need with the
    weight: :func:`amplitude` of M a + weight, in one compiled pass (no (6, n) wrench)."""
    from maglevctl.stage.geometry import allocation_inverse, mass_matrix

    Tinv = allocation_inverse(stage)
    g = np.zeros(6)
    g[2] = stage.mass.weight_N
    amp = math.sqrt(2.0 / 3.0) if stage.coils.transform == "power_invariant" else 1.0
    out = np.empty(AT.shape[1])
    _amp_of_acc(np.ascontiguousarray(AT, dtype=float), np.ascontiguousarray(Tinv @ mass_matrix(stage)), Tinv @ g,
                amp / stage.force_law.force_constant_NpA, out)
    return out


def planned_wrench_T(stage, acc: np.ndarray) -> np.ndarray:
    """(6, n) the wrench M a + weight for planned accelerations (n, 6)."""
    from maglevctl.stage.geometry import mass_matrix

    w = mass_matrix(stage) @ np.asarray(acc).T
    w[2] += stage.mass.weight_N
    return w


def over_limit(stage, wrench_T: np.ndarray, pos: np.ndarray, amp: np.ndarray, rel_tol: float):
    """(peak (m,) A, phase (m,) index into PHASES, where (m,) point index) of the points whose
    amplitude ``amp`` passes the amplifier limit and whose worst phase does too, with the
    phases commutated at ``pos`` (n, 6)."""
    from maglevctl.physics.motor import phase_currents_for_wrench

    imax = stage.coils.max_current_A
    idx = np.flatnonzero(amp > imax * (1 + rel_tol))
    if not idx.size:
        return np.zeros(0), np.zeros(0, dtype=np.int64), idx
    cur = np.abs(phase_currents_for_wrench(stage, np.asarray(wrench_T)[:, idx].T, np.asarray(pos)[idx]))
    ph = np.argmax(cur, axis=1)
    peak = cur[np.arange(idx.size), ph]
    bad = peak > imax * (1 + rel_tol)
    return peak[bad], ph[bad], idx[bad]
