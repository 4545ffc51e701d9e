"""Iterative learning control (run/learn.py) on the linear loop: its convergence condition
against what the iterations do, and a mismatched plant learned away."""

import numpy as np
import pytest

from maglevctl.physics.linear import LinearLoop, LinearState
from maglevctl.physics.feedforward import aligned_feedforward
from maglevctl.pipeline import build
from maglevctl.run.learn import Learning
from maglevctl.stage.description import from_dict, to_dict


def _heavier(stage, factor):
    d = to_dict(stage)
    d["mass"]["mass_kg"] = stage.mass.mass_kg * factor
    return from_dict(d, "heavier plant")


def _trials(stage, plant, sp, learning, n):
    """Max |e_x| per trial of the linear loop (nominal controller and m a feedforward, true
    plant ``plant``) with the learned wrench updated after each trial."""
    ref = np.ascontiguousarray(sp.pos)
    acc = aligned_feedforward(sp.acc, stage.controllers.computation_delay_samples)
    loop = LinearLoop.of(stage, plant)
    Minv = np.linalg.inv(loop.Mm)
    u = np.zeros_like(ref)
    out = []
    for _ in range(n):
        st, y = LinearState(loop, ref[0]), np.empty_like(ref)
        st.advance(ref, np.ascontiguousarray(acc + u @ Minv.T), y)
        e = ref - y
        out.append(float(np.abs(e[:, 0]).max()))
        u = learning.update(u, e, [(0, len(ref))])
    return out


@pytest.fixture(scope="module")
def move(tmp_path_factory, stage):
    p = tmp_path_factory.mktemp("ilc") / "m.prog"
    p.write_text("limits accel=0.4m/s^2 jerk=15m/s^3\nmove x=10mm\ndwell 300ms\nmove x=0mm\ndwell 300ms\n")
    return build(p, stage).setpoints


def test_a_heavier_plant_is_learned_away(stage, move):
    learning = Learning.of(stage)
    errs = _trials(stage, _heavier(stage, 1.02), move, learning, 4)
    assert errs[0] > 500e-9  # m a with a 2 % light model leaves close to a micrometre
    assert errs[1] < 0.03 * errs[0] and errs[3] < errs[1]  # the first trial learns most of it


@pytest.mark.slow
def test_the_convergence_factor_bounds_what_the_iterations_do(stage, move):
    """|Q (1 - alpha SP_true / SP_nom)| < 1 for a 2 % mass error at alpha = 1; at alpha = 2.2
    the same law overshoots (|1 - 2.2 / 1.02| > 1 at low frequency) and diverges."""
    plant = _heavier(stage, 1.02)
    good = Learning.of(stage)
    assert good.convergence(LinearLoop.of(stage, plant))[0] < 0.05
    bad = Learning.of(stage, alpha=2.2)
    assert bad.convergence(LinearLoop.of(stage, plant))[0] > 1.0
    errs = _trials(stage, plant, move, bad, 5)
    assert errs[-1] > errs[1]  # growing, as the factor says


def test_without_mismatch_nothing_is_left_to_learn(stage, move):
    errs = _trials(stage, stage, move, Learning.of(stage), 2)
    assert errs[0] < 2e-9 and errs[1] < 2e-9  # the linear loop with exact m a follows to nanometres
