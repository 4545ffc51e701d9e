"""The linear rigid-body plant per axis (eqs. 10, 14, 25): m q'' + k q = f.

Lateral axes are a pure mass, as in the paper; z, theta, psi carry the magnetic springs.
Polynomials are numpy-style coefficient arrays, highest power first.
"""

from __future__ import annotations

import math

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


def plant_stiffness(stage: Stage, gap_law: bool) -> np.ndarray:
    """(6, 6) stiffness matrix of the simulated plant about the home pose.

    The paper's springs (eq. 10) are the *measured* total stiffness in z, theta, psi. Eq. 19
    derives that spring from the gap law e^(-gamma1 dgap), which the simulator applies in
    the force itself when ``gap_law`` is on; its hover stiffness (physics.hover.gap_stiffness,
    gamma1 M g = 7146 N/m in z, three times the measured 2382 N/m) is then taken out of the
    plant's spring, so the linearised stiffness at hover is exactly the measured one and the
    spring is not counted twice. The remainder is a (negative) residual spring.
    """
    K = np.diag(stiffness_vector(stage))
    if gap_law:
        from maglevctl.physics.hover import gap_stiffness  # hover imports this module

        K[2:5, 2:5] -= gap_stiffness(stage)
    return K


def expm_small(X: np.ndarray) -> np.ndarray:
    """e^X for a small square matrix, in numpy: scaling and squaring of a Taylor series.

    X is scaled by 2^-s to an inf-norm of at most 1/4, where 18 terms leave a truncation
    error below 1e-28, then squared s times. Here (X = [A, B] dt with dt = 200 us, norm about
    0.25) it agrees with scipy.linalg.expm to a few ulp, and the simulator does not pay the
    ~0.17 s import of scipy.linalg at start-up.
    """
    n = X.shape[0]
    nrm = float(np.max(np.sum(np.abs(X), axis=1)))
    s = max(0, math.ceil(math.log2(nrm / 0.25))) if nrm > 0.25 else 0
    Y = X / float(2**s)
    E = np.eye(n)
    term = np.eye(n)
    for k in range(1, 19):
        term = term @ Y / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def _zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of x' = A x + B u over dt: the exponential of the augmented [[A, B], [0, 0]] dt."""
    n, m = B.shape
    E = np.zeros((n + m, n + m))
    E[:n, :n] = A * dt
    E[:n, n:] = B * dt
    X = expm_small(E)
    return np.ascontiguousarray(X[:n, :n]), np.ascontiguousarray(X[:n, n:])


def plant_zoh(stage: Stage, dt: float, gap_law: bool = False) -> tuple[np.ndarray, np.ndarray, bool]:
    """(Ad (12, 12), Bd (12, 6), coupled) for state [q - home (6), q' (6)] over dt.

    Decoupled axes (the paper's diagonal springs, no products of inertia) are discretised one
    by one, as plant.zoh_axis does; with mass.use_products, or with the gap-law share taken
    out of the springs (``gap_law``, see plant_stiffness), the full system M q'' + K q = f is
    discretised with one matrix exponential. Both in numpy (expm_small).
    """
    Ad = np.zeros((12, 12))
    Bd = np.zeros((12, 6))
    Kmat = plant_stiffness(stage, gap_law)
    k = np.diag(Kmat)
    if not stage.mass.use_products and not gap_law:
        m = axis_inertia(stage)
        for i in range(6):
            a, b = _zoh(np.array([[0.0, 1.0], [-float(k[i]) / float(m[i]), 0.0]]),
                        np.array([[0.0], [1.0 / float(m[i])]]), dt)
            Ad[np.ix_([i, 6 + i], [i, 6 + i])] = a
            Bd[[i, 6 + i], i] = b[:, 0]
        return Ad, Bd, False
    Minv = np.linalg.inv(mass_matrix(stage))
    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6:, :6] = -Minv @ Kmat
    B = np.zeros((12, 6))
    B[6:, :] = Minv
    Ad, Bd = _zoh(A, B, dt)
    return Ad, Bd, True
