"""Acceleration feedforward for the 5 kHz loop, aligned with when its force acts.

Used by the simulated loop (run/runner.py) and by the linear prediction of ``check``
(check/predict.py), so both feed the same wrench.
"""

from __future__ import annotations

import numpy as np


def aligned_feedforward(acc: np.ndarray, delay: int, end: int | None = None, rows: int | None = None,
                        out: np.ndarray | None = None) -> np.ndarray:
    """(n, 6) acceleration feedforward aligned with when its force acts.

    The command computed at sample k reaches the coils ``delay`` samples later and is held
    for one period, so the force it should carry is the mean planned acceleration over
    [t_(k+d), t_(k+d+1)]; for the piecewise-linear acceleration of a jerk-limited plan that is
    (a[k+d] + a[k+d+1]) / 2 exactly. ``acc`` may run ahead of the samples wanted; past
    ``end`` (the stream's end) the last acceleration is held. Without this alignment the
    feedforward lags by 1.5 samples and leaves more error (tests/test_run.py measures both).
    n is the rows of ``acc`` up to ``end``, or ``rows`` where that is fewer (the samples a
    caller runs, when ``acc`` holds the look-ahead too). ``out``: a buffer of at least n rows
    to write them into (the result is its first n rows).
    """
    end = len(acc) if end is None else min(end, len(acc))
    acc = acc[:end]
    n = end if rows is None else min(rows, end)
    out = np.empty((n, acc.shape[1])) if out is None else out[:n]
    both = min(max(end - delay - 1, 0), n)  # rows whose two samples lie inside acc
    np.add(acc[delay:delay + both], acc[delay + 1:delay + 1 + both], out=out[:both])
    if both < n:  # the last rows hold the last acceleration
        k = np.arange(both, n)
        out[both:] = acc[np.minimum(k + delay, end - 1)] + acc[np.minimum(k + delay + 1, end - 1)]
    out *= 0.5
    return out


def lateral_position(model, pos: np.ndarray) -> np.ndarray:
    """(n, 3) each motor's position along its lateral axis (m, stator frame) at the planar
    poses of pos (n, 6) (physics.laws)."""
    from maglevctl.physics import laws

    c, s = np.cos(pos[:, 5]), np.sin(pos[:, 5])
    out = np.empty((len(pos), 3))
    for k in range(3):
        px, py = model.motor_xy[k]
        out[:, k] = (laws.lateral_x(pos[:, 0], c, s, px, py) if model.lateral_x[k]
                     else laws.lateral_y(pos[:, 1], c, s, px, py))
    return out


def commutation_lag(model, pos: np.ndarray, wrench: np.ndarray, delay: int) -> np.ndarray:
    """(n, 6) the wrench that cancels the commutation lag of the loop's measured-pose
    commutation, for the planned poses pos (n + delay + 1, 6) from the sample on and the
    wrench the plan needs, wrench (n, 6) (the hover bias and M a, N and N m).

    The currents computed at sample k are commutated at the pose of sample k, but their force
    acts over the period from k + D, at the mid-step pose (docs/model.md): each motor's force
    vector is turned by delta = gamma1 (s(k + D + 1/2) - s(k)), s its lateral position, and
    eq. 4 gives [f_lat, f_z] = Rot(delta) [f_lat, f_z]_commanded with Rot(d) = [[cos d, sin d],
    [-sin d, cos d]]. Commanding Rot(delta)^T of the motor forces the plan needs undoes it; the
    difference, back through the allocation, is this term. To first order in delta it is the
    velocity term f_lat -= delta f_z, about 35 mN along y at 24.8 mm/s. Uses the nominal
    model: geometry, gamma1 and allocation are what the controller believes.
    """
    n = len(wrench)
    gamma1 = 2.0 * np.pi / model.stage.force_law.pitch_m
    s = lateral_position(model, pos)
    mid = 0.5 * (s[delay:delay + n] + s[delay + 1:delay + 1 + n])
    delta = gamma1 * (mid - s[:n])
    u = wrench @ model.allocation_inv.T  # motor forces [f_Ay, f_By, f_Cx, f_Az, f_Bz, f_Cz]
    lat, vert = u[:, :3], u[:, 3:]
    c, sn = np.cos(delta), np.sin(delta)
    du = np.empty_like(u)
    du[:, :3] = (c - 1.0) * lat - sn * vert
    du[:, 3:] = sn * lat + (c - 1.0) * vert
    return du @ model.allocation.T
