"""Shared helpers for the tests/test_sim_*.py files: references and an independent LTI model."""

from __future__ import annotations

import numpy as np
from scipy import signal

from maglevctl.physics.controllers import biquads
from maglevctl.physics.plant import axis_inertia, zoh_axis
from maglevctl.stage.description import AXES
from maglevctl.stage.geometry import stiffness_vector


def hold(stage, n: int) -> np.ndarray:
    """(n, 6) reference holding the home pose."""
    return np.tile(np.asarray(stage.home.pose, dtype=float), (n, 1))


def smooth_step(n: int, start: int, length: int) -> np.ndarray:
    """(n,) 0 -> 1 with a cosine blend from sample ``start`` over ``length`` samples."""
    k = np.arange(n)
    s = np.clip((k - start) / length, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * s)


def closed_loop_ss(stage, axis: str):
    """(A, B, C, D) of one axis' discrete closed loop: reference -> [q - home, controller output].

    Built independently of maglevctl.sim from the biquad, a D-sample delay line and the exact
    ZOH plant (plant.zoh_axis).
    """
    i = AXES.index(axis)
    b0, b1, b2, a1, a2 = biquads(stage)[i]
    Ac, Bc, Cc, Dc = signal.tf2ss([b0, b1, b2], [1.0, a1, a2])
    Ap, Bp = zoh_axis(float(axis_inertia(stage)[i]), float(stiffness_vector(stage)[i]), stage.sample_period_s)
    Cp = np.array([[1.0, 0.0]])
    nd = stage.controllers.computation_delay_samples
    nc = Ac.shape[0]
    nx = nc + nd + 2
    A = np.zeros((nx, nx))
    B = np.zeros((nx, 1))
    ic, idl, ip = slice(0, nc), slice(nc, nc + nd), slice(nc + nd, nx)
    # e = r - Cp xp ; u = Cc xc + Dc e
    A[ic, ic] = Ac
    A[ic, ip] = -Bc @ Cp
    B[ic, 0] = Bc[:, 0]
    urow = np.zeros((1, nx))
    urow[0, ic] = Cc[0]
    urow[0, ip] = -Dc[0, 0] * Cp[0]
    ud = Dc[0, 0]
    if nd == 0:
        A[ip, :] += Bp[:, None] @ urow
        B[ip, 0] += Bp * ud
    else:
        A[nc, :] = urow[0]  # first delay cell takes u
        B[nc, 0] = ud
        for j in range(1, nd):
            A[nc + j, nc + j - 1] = 1.0
        A[ip, ip] = Ap
        A[ip, nc + nd - 1] += Bp
    if nd == 0:
        A[ip, ip] += Ap
    C = np.vstack([np.concatenate([np.zeros(nc + nd), Cp[0]]), urow[0]])
    Dm = np.array([[0.0], [ud]])
    return A, B, C, Dm
