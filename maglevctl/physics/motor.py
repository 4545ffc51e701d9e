"""Planar levitation motors: force law (eq. 4), DQ commutation, three-phase currents, power.

The laws themselves are in :mod:`maglevctl.physics.laws`, shared with the 5 kHz loop; this
module applies them to arrays of poses and currents. Conventions:

* Per motor, eq. 4 reads [f_lat, f_z] = K0 e^(-gamma1 gap) Rot(gamma1 s) [i_a, i_b] with
  Rot(a) = [[cos a, sin a], [-sin a, cos a]], ``s`` the motor's position along its lateral
  axis in the stator frame and ``gap`` its air gap.
* DQ: with the commutation angle a = gamma1 s, [i_a, i_b] = Rot(a)^T [i_Q, i_D] gives
  f_lat = K_f i_Q and f_z = K_f i_D at the nominal gap (K_f = K0 e^(-gamma1 gap0)).
* Two-phase -> three-phase: power-invariant Clarke (phase amplitude sqrt(2/3)|i_ab|, so
  sum of i_phase^2 = |i_ab|^2) or amplitude-invariant (amplitude |i_ab|), per
  ``coils.transform``.
* The gap at the home height is the nominal gap: gap_k = gap0 + (z_k - z_home), with z_k the
  platen height at motor k (z + y_k theta - x_k psi).

Phase-current arrays are (..., 9): [A_a, A_b, A_c, B_a, B_b, B_c, C_a, C_b, C_c] in amperes.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.physics import laws
from maglevctl.stage.description import Stage
from maglevctl.stage.geometry import allocation_inverse, allocation_matrix, motor_positions

SQ23 = math.sqrt(2.0 / 3.0)
SQ3_2 = math.sqrt(3.0) / 2.0


def clarke_inverse_matrix(transform: str) -> np.ndarray:
    """C (3, 2): [i_a, i_b, i_c]phase = C @ [i_alpha, i_beta]."""
    C = np.array([[1.0, 0.0], [-0.5, SQ3_2], [-0.5, -SQ3_2]])
    return C * SQ23 if transform == "power_invariant" else C


def clarke_matrix(transform: str) -> np.ndarray:
    """P (2, 3): [i_alpha, i_beta] = P @ i_phase; the left inverse of clarke_inverse_matrix.

    For phase currents that do not sum to zero (quantised, clipped), P projects out the
    zero-sequence part, which produces no force.
    """
    return np.linalg.pinv(clarke_inverse_matrix(transform))


def commutation_angles(stage: Stage, pose: np.ndarray) -> np.ndarray:
    """(..., 3) electrical angle gamma1 * s_k (rad) of each motor for poses (..., 6)."""
    pose = np.asarray(pose, dtype=float)
    g = stage.force_law.gamma1_per_m
    p = motor_positions(stage)
    x, y, phi = pose[..., 0:1], pose[..., 1:2], pose[..., 5:6]
    c, s = np.cos(phi), np.sin(phi)
    mx = laws.lateral_x(x, c, s, p[:, 0], p[:, 1])
    my = laws.lateral_y(y, c, s, p[:, 0], p[:, 1])
    lat_is_x = np.array([m.lateral_axis == "x" for m in stage.motors])
    return g * np.where(lat_is_x, mx, my)


def gap_changes(stage: Stage, pose: np.ndarray) -> np.ndarray:
    """(..., 3) air gap of each motor less the nominal gap (m) for poses (..., 6)."""
    pose = np.asarray(pose, dtype=float)
    p = motor_positions(stage)
    return laws.height_at(pose[..., 2:3], pose[..., 3:4], pose[..., 4:5], p[:, 0], p[:, 1]) - stage.home.pose[2]


def motor_gaps(stage: Stage, pose: np.ndarray) -> np.ndarray:
    """(..., 3) air gap (m) of each motor for poses (..., 6)."""
    return stage.force_law.nominal_gap_m + gap_changes(stage, pose)


def motor_forces_to_dq(stage: Stage, u: np.ndarray) -> np.ndarray:
    """(..., 3, 2) [i_Q, i_D] per motor (A) for motor forces u (..., 6) at the nominal gap."""
    u = np.asarray(u, dtype=float)
    kf = stage.force_law.force_constant_NpA
    return np.stack([u[..., :3], u[..., 3:]], axis=-1) / kf


def dq_to_phases(stage: Stage, i_dq: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(..., 9) phase currents from [i_Q, i_D] (..., 3, 2) commutated at ``angles`` (..., 3)."""
    c, s = np.cos(angles), np.sin(angles)
    ia, ib = laws.commutate(c, s, i_dq[..., 0], i_dq[..., 1])
    C = clarke_inverse_matrix(stage.coils.transform)
    ph = np.stack([ia, ib], axis=-1) @ C.T  # (..., 3 motors, 3 phases)
    return ph.reshape(*ph.shape[:-2], 9)


def phases_to_forces(stage: Stage, i_phase: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(..., 6) motor forces u (N) produced by phase currents (..., 9) at the true pose (..., 6).

    Uses the true commutation angle and, with ``force_law.gap_dependence``, the true gap.
    """
    fl = stage.force_law
    P = clarke_matrix(stage.coils.transform)
    ph = np.asarray(i_phase, dtype=float).reshape(*np.shape(i_phase)[:-1], 3, 3)
    iab = ph @ P.T  # (..., 3, 2)
    a = commutation_angles(stage, pose)
    c, s = np.cos(a), np.sin(a)
    k = np.full(a.shape, fl.force_constant_NpA)
    if fl.gap_dependence:
        k = k * np.exp(-fl.gamma1_per_m * gap_changes(stage, pose))
    f_lat, f_z = laws.force(k, c, s, iab[..., 0], iab[..., 1])
    return np.concatenate([f_lat, f_z], axis=-1)


def phase_currents_for_wrench(stage: Stage, wrench: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(..., 9) phase currents (A) that produce modal wrench (..., 6) at poses (..., 6).

    The wrench is the total one (gravity included): f_z = M g holds the platen.
    Allocation -> DQ at the nominal gap -> inverse DQ at the given pose.
    """
    u = np.asarray(wrench, dtype=float) @ allocation_inverse(stage).T
    return dq_to_phases(stage, motor_forces_to_dq(stage, u), commutation_angles(stage, pose))


def wrench_from_forces(stage: Stage, u: np.ndarray) -> np.ndarray:
    """(..., 6) modal wrench from motor forces (..., 6)."""
    return np.asarray(u, dtype=float) @ allocation_matrix(stage).T


def coil_power(stage: Stage, i_phase: np.ndarray) -> np.ndarray:
    """(...,) total coil power sum(i^2) R over the nine phases (W)."""
    i = np.asarray(i_phase, dtype=float)
    return stage.coils.resistance_ohm * np.sum(i * i, axis=-1)


def motor_power(stage: Stage, i_phase: np.ndarray) -> np.ndarray:
    """(..., 3) coil power per motor A, B, C (W)."""
    i = np.asarray(i_phase, dtype=float)
    return stage.coils.resistance_ohm * np.sum((i * i).reshape(*i.shape[:-1], 3, 3), axis=-1)


def phase_rms_factor(stage: Stage) -> float:
    """rms phase current over an electrical period per unit |i_dq| (A/A)."""
    amp = SQ23 if stage.coils.transform == "power_invariant" else 1.0
    return amp / math.sqrt(2.0)
