"""Hover figures: motor forces, phase currents and coil power that hold the platen (§3, eq. 18).

At hover the allocation (geometry.hover_forces) asks each motor for a vertical force only;
DQ commutation turns that into |i_dq| = f / K_f, which the dq->abc transform of
``coils.transform`` spreads over three phases with rms ``phase_rms_factor * |i_dq|``.
Power is sum(i_rms^2 R) over the nine phases (docs/model.md §Power), W/N is power per newton of
levitated weight.

``force_constant_NpA`` lets the same computation run with the paper's quoted K_f
(20.3695 N/A) beside the model's eq. 4 value (about 20.14 N/A), which is how docs/model.md
§Power reaches its 52.6 W and 0.907 W/N by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl.physics.motor import phase_rms_factor
from maglevctl.stage.description import MOTORS, Stage
from maglevctl.stage.geometry import hover_forces


@dataclass(frozen=True, slots=True)
class Hover:
    """Hover figures. Arrays are (3,) per motor in MOTORS order (A, B, C)."""

    force_constant_NpA: float
    motor_force_N: np.ndarray  # |(f_lat, f_z)| per motor (f_lat is 0 at hover)
    vertical_force_N: np.ndarray
    i_dq_A: np.ndarray  # |i_dq| per motor
    phase_rms_A: np.ndarray  # rms current of each of the motor's three phases
    phase_peak_A: np.ndarray
    motor_power_W: np.ndarray
    power_W: float
    weight_N: float
    transform: str

    @property
    def w_per_n(self) -> float:
        return self.power_W / self.weight_N

    def per_motor(self, name: str) -> dict[str, float]:
        """{motor name: value} for one of the (3,) fields."""
        return {m: float(v) for m, v in zip(MOTORS, getattr(self, name))}


def hover(stage: Stage, force_constant_NpA: float | None = None) -> Hover:
    """Hover figures of ``stage``; K_f defaults to the model's eq. 4 value at the nominal gap."""
    kf = stage.force_law.force_constant_NpA if force_constant_NpA is None else float(force_constant_NpA)
    u = hover_forces(stage)
    f = np.hypot(u[:3], u[3:])
    i_dq = f / kf
    rms = phase_rms_factor(stage) * i_dq
    motor_power = 3.0 * rms**2 * stage.coils.resistance_ohm
    return Hover(kf, f, u[3:].copy(), i_dq, rms, rms * np.sqrt(2.0), motor_power,
                 float(motor_power.sum()), stage.mass.weight_N, stage.coils.transform)


def paper_power_W(stage: Stage) -> float:
    """Eq. 18's reckoning: nominal phase current in all nine phases, 9 i_nom^2 R (W)."""
    return 9.0 * stage.coils.nominal_current_A**2 * stage.coils.resistance_ohm


def gap_stiffness(stage: Stage) -> np.ndarray:
    """(3, 3) stiffness of the gap law at hover for [z, theta, psi] (N/m, N, N*m/rad).

    Each motor's vertical force is F_k e^(-gamma1 dgap_k) at fixed i_D, with
    dgap_k = v_k . [z, theta, psi] and v_k = [1, y_k, -x_k] (motor.motor_gaps), so the wrench
    [f_z, tau_theta, tau_psi] = sum v_k f_k falls off as K = gamma1 sum F_k v_k v_k^T: a
    restoring spring at hover. Its z entry is gamma1 M g. This is the term of eq. 19; the
    paper's measured K of eq. 20 is a separate stage key (springs.kz_Npm).
    """
    u = hover_forces(stage)
    g1 = stage.force_law.gamma1_per_m
    K = np.zeros((3, 3))
    for k, m in enumerate(stage.motors):
        v = np.array([1.0, m.y_m, -m.x_m])
        K += g1 * u[3 + k] * np.outer(v, v)
    return K
