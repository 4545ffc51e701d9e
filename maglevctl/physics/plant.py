"""The linear rigid-body plant (eqs. 10, 14, 25): M q'' + K q = f, and its one discretisation.

Lateral axes are a pure mass, as in the paper; z, theta, psi carry the magnetic springs.
Polynomials are numpy-style coefficient arrays, highest power first. ``zoh`` is the exact
zero-order-hold discretisation used everywhere (the simulator, check's linear prediction and
the loop analysis), in numpy (``expm_small``).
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
    """Exact ZOH of one axis m q'' + k q = f: [q, q'] under a force held over T.

    Returns (Ad (2, 2), Bd (2,)) with x[n+1] = Ad x[n] + Bd f[n]; the same numbers as that
    axis's block of plant_zoh (both are ``zoh``).
    """
    Ad, Bd = zoh(np.array([[0.0, 1.0], [-float(k) / float(m), 0.0]]), np.array([[0.0], [1.0 / float(m)]]), T)
    return Ad, Bd[:, 0]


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


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of x' = A x + B u over dt: (Ad (n, n), Bd (n, m)), the exponential of the
    augmented [[A, B], [0, 0]] dt. The one discretisation of the plant: the simulator, the
    linear prediction of ``check`` and the loop analysis all use it."""
    n, m = B.shape
    E = np.zeros((n + m, n + m))
    E[:n, :n] = A * dt
    E[:n, n:] = B * dt
    X = expm_small(E)
    return np.ascontiguousarray(X[:n, :n]), np.ascontiguousarray(X[:n, n:])


def discretise(M: np.ndarray, K: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """(Ad (12, 12), Bd (12, 6), coupled): M q'' + K q = f over dt, state [q - home (6), q' (6)].

    M (6, 6) mass matrix, K (6, 6) stiffness about home. When both are diagonal (the paper's
    springs, no products of inertia, no gap-law share) each axis is discretised on its own
    (zoh_axis) and ``coupled`` is False; otherwise the full system is discretised with one
    matrix exponential (zoh) and ``coupled`` is True.
    """
    Ad = np.zeros((12, 12))
    Bd = np.zeros((12, 6))
    if not (np.any(M - np.diag(np.diag(M))) or np.any(K - np.diag(np.diag(K)))):
        m, k = np.diag(M), np.diag(K)
        for i in range(6):
            a, b = zoh_axis(float(m[i]), float(k[i]), dt)
            Ad[np.ix_([i, 6 + i], [i, 6 + i])] = a
            Bd[[i, 6 + i], i] = b
        return Ad, Bd, False
    Minv = np.linalg.inv(M)
    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6:, :6] = -Minv @ K
    B = np.zeros((12, 6))
    B[6:, :] = Minv
    Ad, Bd = zoh(A, B, dt)
    return Ad, Bd, True
