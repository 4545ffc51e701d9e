"""The force allocation of the three motors, in pure Python (loading a stage does not import numpy).

The one definition of the allocation geometry: ``allocation_rows`` gives T, with
w = T @ u for the modal wrench w = [f_x, f_y, f_z, tau_theta, tau_psi, tau_phi] (N, N*m) and
the motor forces u = [f_Ay, f_By, f_Cx, f_Az, f_Bz, f_Cz] (N), the lateral force of each motor
first. Force centres at height 0 in the platen frame (origin at the CM), tau = r x F:
tau_theta = sum y_k f_kz, tau_psi = -sum x_k f_kz, tau_phi = sum (x_k f_ky - y_k f_kx).
:mod:`maglevctl.stage.geometry` builds the numpy matrices from it; stage validation uses the
singularity test and the hover currents below.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from maglevctl.stage.description import Stage


def allocation_rows(stage: Stage) -> list[list[float]]:
    """Rows of T (6 x 6): modal wrench w = T @ u (module docstring)."""
    T = [[0.0] * 6 for _ in range(6)]
    for k, mot in enumerate(stage.motors):
        x, y = mot.x_m, mot.y_m
        if mot.lateral_axis == "x":
            T[0][k] = 1.0
            T[5][k] = -y
        else:
            T[1][k] = 1.0
            T[5][k] = x
        T[2][3 + k] = 1.0
        T[3][3 + k] = y
        T[4][3 + k] = -x
    return T


def hover_phase_amplitudes(stage: Stage) -> list[float]:
    """Peak phase current (A) of motors A, B, C holding the weight with zero tilt torque.

    Solves [1 1 1; y_k; -x_k] f_z = [M g, 0, 0] by Cramer's rule; |i_dq| = f_z / K_f, and the
    power-invariant dq -> abc transform gives phase amplitude sqrt(2/3) |i_dq| (physics.motor).
    """
    m = list(stage.motors)
    A = [[1.0, 1.0, 1.0], [mt.y_m for mt in m], [-mt.x_m for mt in m]]

    def det(M):
        return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
                + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))

    d = det(A)
    if d == 0.0:
        return [math.inf] * 3
    b = [stage.mass.weight_N, 0.0, 0.0]
    f = [det([[b[r] if c == k else A[r][c] for c in range(3)] for r in range(3)]) / d for k in range(3)]
    scale = math.sqrt(2.0 / 3.0) if stage.coils.transform == "power_invariant" else 1.0
    return [abs(fk) / stage.force_law.force_constant_NpA * scale for fk in f]


def check_geometry(stage: Stage) -> str | None:
    """None when the allocation is invertible, else a sentence saying why not.

    Gaussian elimination with partial pivoting on T with its rows scaled to unit length;
    a pivot below 1e-9 means the motors cannot produce every wrench.
    """
    lat = tuple(m.lateral_axis for m in stage.motors)
    if lat.count("x") == 0 or lat.count("y") == 0:
        return f"lateral axes {lat} leave x or y without a motor"
    A = [[v / (math.sqrt(sum(c * c for c in row)) or 1.0) for v in row] for row in allocation_rows(stage)]
    n = len(A)
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(A[r][col]))
        if abs(A[piv][col]) < 1e-9:
            return "the motors are collinear or coincident (the 6 x 6 allocation is singular)"
        A[col], A[piv] = A[piv], A[col]
        for r in range(col + 1, n):
            f = A[r][col] / A[col][col]
            for c in range(col, n):
                A[r][c] -= f * A[col][c]
    return None
