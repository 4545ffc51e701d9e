"""The linear rigid-body plant per axis (eqs. 10, 14, 25): m q'' + k q = f.

Lateral axes are a pure mass, as in the paper; z, theta, psi carry the magnetic springs.
Polynomials are numpy-style coefficient arrays, highest power first.
"""

from __future__ import annotations

import numpy as np

from maglevctl.stage.description import AXES, Stage
from maglevctl.stage.geometry import mass_matrix, stiffness_vector


def axis_inertia(stage: Stage) -> np.ndarray:
    """(6,) mass (kg) or principal moment (kg*m^2) per axis, AXES order."""
    return np.diag(mass_matrix(stage)).copy()


def plant_tf(stage: Stage, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """P(s) = 1 / (m s^2 + k) for one axis, as (num, den); output m or rad per N or N*m."""
    i = AXES.index(axis)
    m = axis_inertia(stage)[i]
    k = stiffness_vector(stage)[i]
    return np.array([1.0]), np.array([m, 0.0, k])


def zoh_axis(m: float, k: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of [q, q'] under a force held over T.

    Returns (Ad (2, 2), Bd (2,)) with x[n+1] = Ad x[n] + Bd f[n].
    """
    from scipy.linalg import expm

    A = np.array([[0.0, 1.0], [-k / m, 0.0]])
    B = np.array([0.0, 1.0 / m])
    M = np.zeros((3, 3))
    M[:2, :2] = A * T
    M[:2, 2] = B * T
    E = expm(M)
    return E[:2, :2], E[:2, 2]
