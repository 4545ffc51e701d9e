"""The linear loop kernel (physics/linear._loop) against a plain recursion written out here,
including the axes it skips as at rest (physics/linear._axis_still)."""

from __future__ import annotations

import numpy as np
import pytest

from maglevctl.physics.linear import _NO_ACC, LinearLoop, LinearState, _axis_still
from maglevctl.stage.description import load_stage


def reference(L, pose0, ref, acc, Mm):
    """The loop of physics/linear.py, period by period, every axis computed: (n, 6) true poses."""
    xs = np.zeros(12)
    xs[:6] = pose0 - L.home
    ce, cu = np.zeros((6, 2)), np.zeros((6, 2))
    ring = [np.zeros(6) for _ in range(L.delay)]  # the force applied is the one of D periods ago
    out = np.empty_like(ref)
    for k in range(len(ref)):
        y = L.home + xs[:6]
        out[k] = y
        e = ref[k] - y
        b = L.bq
        u = b[:, 0] * e + b[:, 1] * ce[:, 0] + b[:, 2] * ce[:, 1] - b[:, 3] * cu[:, 0] - b[:, 4] * cu[:, 1]
        ce[:, 1], ce[:, 0] = ce[:, 0], e
        cu[:, 1], cu[:, 0] = cu[:, 0], u
        w = u + (Mm @ acc[k] if acc is not None else 0.0)
        ring.append(w)
        f = ring.pop(0)
        xs = L.Ad @ xs + L.Bd @ f
    return out


@pytest.fixture(scope="module")
def loop():
    return LinearLoop.of(load_stage(None))


@pytest.mark.parametrize("ff", [False, True])
def test_the_kernel_is_the_plain_recursion_with_axes_at_rest(loop, ff):
    """x moves; y is held off its home (the loop holds it against the springs: not at rest at
    first); z and the angles sit at home (at rest: skipped). With feedforward, a mass matrix
    coupling x into theta must move theta although its setpoint is still."""
    n = 1500
    t = np.arange(n) / 5000.0
    pose0 = loop.home.copy()
    ref = np.tile(pose0, (n, 1))
    ref[:, 0] += 2e-3 * np.sin(2 * np.pi * 3.0 * t) ** 2
    ref[:, 1] += 1e-6
    Mm = np.array(loop.Mm, dtype=float)
    acc = None
    if ff:
        acc = np.zeros((n, 6))
        acc[:, 0] = np.gradient(np.gradient(ref[:, 0], 1 / 5000.0), 1 / 5000.0)
        Mm[3, 0] = 0.05 * Mm[0, 0]  # a coupling the stage has not: theta gets a torque from x
    L = LinearLoop(loop.bq, loop.Ad, loop.Bd, Mm, loop.home, loop.delay, loop.dense)
    want = reference(L, pose0, ref, acc, Mm)
    got = np.empty((n, 6))
    S = LinearState(L, pose0)
    for a in range(0, n, 400):  # in chunks: each chunk decides afresh which axes are at rest
        b = min(a + 400, n)
        S.advance(np.ascontiguousarray(ref[a:b]), _NO_ACC if acc is None else np.ascontiguousarray(acc[a:b]),
                  got[a:b])
    assert np.array_equal(got, want)  # the same operations in the same order: bit for bit
    zs = LinearState(L, pose0)
    assert _axis_still(2, np.ascontiguousarray(ref[:400]), _NO_ACC if acc is None else np.ascontiguousarray(acc[:400]),
                       acc is not None, L.home, L.bq, L.Ad, L.Bd, Mm, zs.xs, zs.ce, zs.cu, zs.dbuf)  # z is skipped
    assert np.ptp(got[:, 1]) > 1e-9  # y moved to its setpoint
    assert (np.ptp(got[:, 3]) > 1e-12) == ff  # theta moves only through the coupling
    assert np.ptp(got[:, 2]) == 0.0 and np.ptp(got[:, 5]) == 0.0


def test_the_coupled_plant_runs_the_full_step(loop):
    """A plant whose ZOH couples the axes (dense: no axis is skipped, the full 12 x 12 step):
    x drives theta through Ad, as the plain recursion says (numpy's matrix product sums in its
    own order: equal to rounding)."""
    n = 800
    pose0 = loop.home.copy()
    ref = np.tile(pose0, (n, 1))
    ref[:, 0] += 1e-3 * np.sin(np.linspace(0, 3, n)) ** 2
    Ad = np.array(loop.Ad)
    Ad[3, 0] = 1e-5  # theta's angle picks up x's position each period
    L = LinearLoop(loop.bq, Ad, loop.Bd, loop.Mm, loop.home, loop.delay, True)
    want = reference(L, pose0, ref, None, loop.Mm)
    got = np.empty((n, 6))
    LinearState(L, pose0).advance(np.ascontiguousarray(ref), _NO_ACC, got)
    assert np.allclose(got, want, rtol=1e-12, atol=1e-20)
    assert np.ptp(got[:, 3]) > 1e-12
