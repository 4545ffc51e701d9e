"""The poses of a line move at its samples, compiled: what the closed-loop prediction of
``check`` needs of most of a program (check/predict.py), with the values of
``trajectory.Line.write`` bit for bit (the same operations in the same order, no fused
multiply-adds: numba does not contract without fastmath), and their accelerations where the
feedforward needs them."""

from __future__ import annotations

import numpy as np

from maglevctl.compiled import kernel


@kernel("void(i8, f8, f8, f8[::1], f8[:, ::1], f8, f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[:, ::1])")
def line_poses(k0, T, start_s, breaks, coef, duration_s, p0, d, target, out, acc):
    """out (n, 6): the pose of the line move at samples k0 .. k0 + n - 1 (t = k T - start_s
    into the move): p0 + u(t) d, u the piecewise cubic (breaks (K,), coef (K, 4)); the target
    itself from the move's end on, and p0 on the axes the move does not drive. acc (n, 6), or
    (0, 6) for none: u''(t) d, zero outside the move (the feedforward's input)."""
    K = breaks.shape[0]
    with_acc = acc.shape[0] > 0
    for j in range(out.shape[0]):
        t = float(k0 + j) * T - start_s
        if t >= duration_s:
            for i in range(6):
                out[j, i] = target[i]
                if with_acc:
                    acc[j, i] = 0.0
            continue
        if K == 0 or t < 0.0:
            u = 0.0
            ddu = 0.0
        else:
            tc = min(max(t, 0.0), duration_s)
            k = 0
            while k + 1 < K and breaks[k + 1] <= tc:
                k += 1
            s = tc - breaks[k]
            u = coef[k, 0] + s * (coef[k, 1] + s * (coef[k, 2] + s * coef[k, 3]))
            ddu = 2.0 * coef[k, 2] + s * (6.0 * coef[k, 3])
        for i in range(6):
            if d[i] == 0.0:
                out[j, i] = p0[i]
                if with_acc:
                    acc[j, i] = 0.0
            else:
                out[j, i] = u * d[i] + p0[i]
                if with_acc:
                    acc[j, i] = ddu * d[i]
