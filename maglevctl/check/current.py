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
