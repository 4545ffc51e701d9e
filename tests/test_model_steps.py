"""Step metrics on analytic responses, and the paper's steps on the linear and nonlinear loop."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from maglevctl.physics import loops, steps
from maglevctl.sim import steps as sim_steps


def second_order(zeta, wn, t):
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + phi)


@pytest.mark.parametrize("zeta", [0.3, 0.5, 0.7])
def test_metrics_of_a_second_order_step(zeta):
    wn = 2 * math.pi * 20
    t = np.arange(0, 1.0, 1e-5)
    y = 2e-6 + 5e-6 * second_order(zeta, wn, t)
    m = steps.step_metrics(t, y, 0.0, 2e-6, 5e-6)
    f = lambda tt, lvl: 1 - math.exp(-zeta * wn * tt) / math.sqrt(1 - zeta**2) * math.sin(
        wn * math.sqrt(1 - zeta**2) * tt + math.acos(zeta)) - lvl
    tp = math.pi / (wn * math.sqrt(1 - zeta**2))
    t10, t90 = brentq(f, 1e-9, tp, args=(0.1,)), brentq(f, 1e-9, tp, args=(0.9,))
    assert m.rise_s == pytest.approx(t90 - t10, abs=2e-5)
    assert m.overshoot_pct == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), abs=1e-3)
    assert m.peak_s == pytest.approx(tp, abs=2e-5)
    # 2 % settling: the last exit from the band, found on a fine grid independently
    tt = np.arange(0, 1.0, 1e-6)
    out = np.nonzero(np.abs(second_order(zeta, wn, tt) - 1) > 0.02)[0]
    assert m.settling_s == pytest.approx(tt[out[-1]], abs=2e-5)
    assert abs(m.steady_state_error_m) < 1e-12
    assert "2 % of the step" in m.band


def test_metrics_handle_delay_negative_steps_and_no_settling():
    t = np.arange(0, 0.5, 1e-4)
    y = np.where(t < 0.1, 0.0, -3.0 * (1 - np.exp(-(t - 0.1) / 0.01)))
    m = steps.step_metrics(t, y, 0.1, 0.0, -3.0)
    assert m.overshoot_pct == 0.0 and m.peak_s is None
    assert m.rise_s == pytest.approx(0.01 * math.log(9), abs=1e-4)
    assert m.settling_s == pytest.approx(0.01 * math.log(50), abs=1e-4)
    # a response still ramping at the end never settles, and its error is reported
    m2 = steps.step_metrics(t, t, 0.0, 0.0, 1.0)
    assert m2.settling_s is None
    assert m2.steady_state_error_m == pytest.approx(np.mean(t[t >= t[-1] - 0.05]) - 1.0)
    with pytest.raises(ValueError, match="non-zero"):
        steps.step_metrics(t, y, 0.0, 0.0, 0.0)


def test_linear_step_agrees_with_dlsim_of_the_closed_loop(stage):
    from scipy.signal import dlsim

    for axis in ("x", "z"):
        num, den = loops.discrete_loop(stage, axis)
        cl_den = np.polyadd(den, num)
        t, y = steps.linear_step(stage, axis, 1.0, 0.2)
        _, yd = dlsim((num, cl_den, stage.sample_period_s), np.ones(len(t)))
        # the transfer-function form (poles near z = 1) keeps about 8-9 digits
        assert np.max(np.abs(y - yd[:, 0])) < 1e-8


def test_linear_z_step_matches_model_md(stage):
    # docs/model.md §Controllers: linear z loop rise 2.6-2.9 ms, overshoot about 30 %, 2 % settling ~17 ms
    t, y = steps.linear_step(stage, "z", 10e-6, 0.3, delay=0)
    m = steps.step_metrics(t, y, 0.0, 0.0, 10e-6)
    assert 2.6e-3 <= m.rise_s <= 2.9e-3
    assert 28 < m.overshoot_pct < 35
    assert m.settling_s == pytest.approx(17e-3, abs=1.5e-3)


def test_step_reference(stage):
    z = steps.PAPER_STEPS[2]
    t, ref = steps.step_reference(stage, z, 0.1, 0.02)
    assert ref.shape == (len(t), 6)
    assert ref[0, 2] == 1.5e-6 and ref[-1, 2] == pytest.approx(11.5e-6)
    assert np.all(ref[:, [0, 1, 3, 4, 5]] == np.array(stage.home.pose)[[0, 1, 3, 4, 5]])
    assert np.count_nonzero(ref[:, 2] == 1.5e-6) == 100


@pytest.fixture(scope="module")
def nonlinear(stage):
    return {e.axis: sim_steps.nonlinear_step(stage, e, duration_s=0.3) for e in steps.PAPER_STEPS}


def test_nonlinear_steps_settle_and_resemble_the_linear_loop(stage, nonlinear):
    for e in steps.PAPER_STEPS:
        nl = nonlinear[e.axis].metrics
        lin = steps.linear_step_metrics(stage, e)
        assert nl.settling_s is not None
        assert nl.rise_s == pytest.approx(lin.rise_s, rel=0.05)
        assert abs(nl.overshoot_pct - lin.overshoot_pct) < 5
        assert abs(nl.steady_state_error_m) < 0.01 * e.size_m
        assert nonlinear[e.axis].t[0] < 0 <= nonlinear[e.axis].t[-1]


def test_lateral_nonlinear_step_is_close_to_linear(stage, nonlinear):
    # x, y: pure mass, no gap term in the lateral force: nonlinear ~ linear
    lin = steps.linear_step_metrics(stage, steps.PAPER_STEPS[0])
    nl = nonlinear["x"].metrics
    assert nl.settling_s == pytest.approx(lin.settling_s, rel=0.02)
    assert nl.overshoot_pct == pytest.approx(lin.overshoot_pct, abs=0.5)
