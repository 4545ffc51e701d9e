"""Geometry derived from the stage description: allocation, sensors, mass matrix.

Sign conventions, fixed here once (docs/model.md §Geometry):

* Platen frame origin at the CM; x, y planar, z up; theta about x, psi about y, phi about z,
  all right-handed.
* Motor force vector ``u`` (6,) in newtons, ordered ``MOTOR_FORCES``:
  [f_Ay, f_By, f_Cx, f_Az, f_Bz, f_Cz] (the lateral axis of each motor first).
* Modal wrench ``w`` (6,) in N and N*m, ordered like AXES: [f_x, f_y, f_z, tau_theta, tau_psi, tau_phi].
* ``w = T @ u`` with T = ``allocation_matrix``; tau = r x F for force centres at height 0:
  tau_theta = sum y_k f_kz, tau_psi = -sum x_k f_kz, tau_phi = sum (x_k f_ky - y_k f_kx).
  With the paper's geometry tau_phi = -l_Ax f_Ay + l_Bx f_By - l_Cy f_Cx (eq. 17 repaired).
"""

from __future__ import annotations

import numpy as np

from maglevctl.stage.allocation import allocation_rows, check_geometry
from maglevctl.stage.description import AXES, MOTORS, Mass, Stage

MOTOR_FORCES: tuple[str, ...] = ("A_lat", "B_lat", "C_lat", "A_z", "B_z", "C_z")


def motor_positions(stage: Stage) -> np.ndarray:
    """(3, 2) motor force-centre positions [x, y] in the platen frame, metres."""
    return np.array([[m.x_m, m.y_m] for m in stage.motors])


def lateral_axes(stage: Stage) -> tuple[str, str, str]:
    return tuple(m.lateral_axis for m in stage.motors)  # type: ignore[return-value]


def allocation_matrix(stage: Stage) -> np.ndarray:
    """T (6, 6): modal wrench w = T @ u for motor forces u (see module docstring)."""
    return np.array(allocation_rows(stage))


def allocation_inverse(stage: Stage) -> np.ndarray:
    """T^-1 (6, 6): motor forces u = T^-1 @ w for a wanted modal wrench w."""
    return np.linalg.inv(allocation_matrix(stage))


def hover_forces(stage: Stage) -> np.ndarray:
    """(6,) motor forces (N) that hold the weight with zero net torque."""
    w = np.zeros(6)
    w[2] = stage.mass.weight_N
    return allocation_inverse(stage) @ w


def inertia_tensor(mass: Mass) -> np.ndarray:
    """(3, 3) inertia tensor about the CM, kg*m^2 (eq. 2 with products when enabled)."""
    ixx, iyy, izz = mass.inertia_kgm2
    J = np.diag([ixx, iyy, izz])
    if mass.use_products:
        ixy, ixz, iyz = mass.products_kgm2
        J = J + np.array([[0, -ixy, -ixz], [-ixy, 0, -iyz], [-ixz, -iyz, 0]])
    return J


def mass_matrix(stage: Stage) -> np.ndarray:
    """(6, 6) generalised mass for [x, y, z, theta, psi, phi]: diag(M, M, M) and J."""
    Mm = np.zeros((6, 6))
    Mm[:3, :3] = np.eye(3) * stage.mass.mass_kg
    Mm[3:, 3:] = inertia_tensor(stage.mass)
    return Mm


def stiffness_vector(stage: Stage) -> np.ndarray:
    """(6,) magnetic spring per axis: 0, 0, K_z, K_theta, K_psi, 0 (N/m or N*m/rad)."""
    s = stage.springs
    return np.array([0.0, 0.0, s.kz_Npm, s.ktheta_Nmprad, s.kpsi_Nmprad, 0.0])


def vertical_sensor_positions(stage: Stage) -> np.ndarray:
    """(3, 2) [x, y] of the three vertical distance sensors in the platen frame, metres."""
    return motor_positions(stage)  # sensors.vertical_at_motors is validated to be true


def vertical_sensor_matrix(stage: Stage) -> np.ndarray:
    """S_v (3, 3): sensor readings [z1, z2, z3] = S_v @ [z, theta, psi] (small angles).

    A rotation theta about x raises a point at y by y*theta; psi about y lowers a point at x by x*psi.
    """
    p = vertical_sensor_positions(stage)
    return np.column_stack([np.ones(3), p[:, 1], -p[:, 0]])


def lateral_sensor_matrix(stage: Stage) -> np.ndarray:
    """S_l (3, 3): interferometer readings [x_i, y_1, y_2] = S_l @ [x, y, phi] (small angles).

    The x beam hits the x mirror at y = x_beam_y_m; the y beams hit the y mirror at
    x = -b/2 and +b/2.
    """
    se = stage.sensors
    b = se.y_beam_baseline_m
    return np.array([
        [1.0, 0.0, -se.x_beam_y_m],
        [0.0, 1.0, -b / 2],
        [0.0, 1.0, +b / 2],
    ])


def vertical_readings(stage: Stage, pose: np.ndarray) -> np.ndarray:
    """(..., 3) vertical sensor readings (m) for poses (..., 6)."""
    pose = np.asarray(pose)
    return pose[..., [2, 3, 4]] @ vertical_sensor_matrix(stage).T


__all__ = [
    "AXES", "MOTORS", "MOTOR_FORCES", "allocation_matrix", "allocation_inverse", "check_geometry",
    "hover_forces", "inertia_tensor", "mass_matrix", "stiffness_vector", "motor_positions",
    "lateral_axes", "vertical_sensor_positions", "vertical_sensor_matrix", "lateral_sensor_matrix",
    "vertical_readings",
]
