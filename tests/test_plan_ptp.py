import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maglevctl import ir
from maglevctl.plan import plan, sample
from maglevctl.plan.ptp import evaluate_u, line_move_duration, plan_line

from plan_util import assert_continuous, assert_within, limits, program


def home(stage):
    return np.array(stage.home.pose)


def test_50nm_step_is_exact(stage):
    lim = limits(stage)
    tgt = tuple(home(stage) + np.array([50e-9, 0, 0, 0, 0, 0]))
    sp = sample(plan(program(stage, [ir.Move(tgt, lim, ir.Origin(0))]), stage), stage)
    assert sp.pos[-1, 0] == pytest.approx(50e-9, abs=1e-18)
    assert np.all(sp.pos[:, 1:] == np.array(stage.home.pose)[1:])
    x = sp.pos[:, 0]
    assert np.all(np.diff(x) >= -1e-22)  # monotone: no overshoot
    assert x.max() <= 50e-9 * (1 + 1e-12)
    # the jerk-limited 50 nm step is short but still a whole number of cycles
    assert sp.t[-1] == pytest.approx(round(sp.t[-1] / stage.sample_period_s) * stage.sample_period_s, abs=1e-15)
    assert_within(sp, lim)


def test_line_duration_matches_plan_and_is_whole_cycles(stage):
    lim = limits(stage)
    s = stage.home.pose
    for d in ([5e-6, 0, 0, 0, 0, 0], [0, 20e-6, 0, 0, 0, 0], [0, 0, 10e-6, 0, 0, 0], [0.05, -0.03, 0, 0, 0, 1e-3]):
        t = tuple(np.array(s) + d)
        T = line_move_duration(s, t, lim)
        assert T == plan_line(s, t, lim).duration_s
        n = T / stage.sample_period_s
        assert abs(n - round(n)) < 1e-9 and T > 0
    assert line_move_duration(s, s, lim) == 0.0


def test_speed_cap_and_planar_synchronisation(stage):
    lim = limits(stage)
    s = stage.home.pose
    t = (0.04, 0.03, s[2], 0, 0, 0)  # 50 mm diagonal
    slow = plan_line(s, t, lim, speed_mps=2.5e-3)
    assert slow.profile.peak_vel * 0.05 <= 2.5e-3 and slow.profile.peak_vel * 0.05 == pytest.approx(2.5e-3, rel=1e-4)
    fast = plan_line(s, t, lim)
    # planar speed is the binding limit, not the per-axis 24.8 mm/s
    assert fast.profile.peak_vel * 0.05 <= lim.planar_speed_mps * (1 + 1e-12)
    assert fast.profile.peak_vel * 0.05 == pytest.approx(lim.planar_speed_mps, rel=1e-3)
    u, du, _, _ = evaluate_u(fast.profile, np.linspace(0, fast.duration_s, 1001))
    assert np.all(np.diff(u) >= 0) and u[0] == 0 and u[-1] == 1


pose_component = st.floats(-0.059, 0.059)


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(
    x=pose_component, y=pose_component, z=st.floats(1e-6, 99e-6),
    th=st.floats(-4e-4, 4e-4), ph=st.floats(-1.5e-3, 1.5e-3),
    scale=st.tuples(st.floats(0.05, 1.0), st.floats(0.05, 1.0), st.floats(0.05, 1.0)),
    tiny=st.floats(-1e-7, 1e-7),
)
def test_random_moves_stay_within_limits_and_reach_targets(stage, x, y, z, th, ph, scale, tiny):
    lim = limits(stage, scale=scale)
    h = stage.home.pose
    targets = [(x, y, z, th, 0.0, ph), (x + tiny, y, z, th, 0.0, ph), h]
    ops = [ir.Move(t, lim, ir.Origin(i)) for i, t in enumerate(targets)]
    ops.insert(1, ir.Dwell(0.0103, ir.Origin(3)))
    traj = plan(program(stage, ops), stage)
    sp = sample(traj, stage)
    assert_within(sp, lim)
    assert_continuous(traj)
    # each move ends on its target within 1e-10 m at the sample at its end
    for seg, k0, n in zip(traj.segments, traj.start_cycle, traj.cycles):
        if seg.kind == "line":
            end = sp.pos[k0 + n]
            assert np.all(np.abs(end - seg.end_pose) <= 1e-10)
            assert np.all(np.abs(sp.vel[k0 + n]) <= 1e-12)
    assert np.all(np.abs(sp.pos[-1] - np.array(h)) <= 1e-15)  # exact unless the last move is sub-fm
    assert sp.t[1] == stage.sample_period_s and sp.t[-1] == pytest.approx(traj.duration_s, abs=1e-12)


def test_cycles_are_the_stages_sample_period(stage):
    lim = limits(stage)
    s = stage.home.pose
    t = tuple(np.array(s) + [0.01, 0, 0, 0, 0, 0])
    assert line_move_duration(s, t, lim) == line_move_duration(s, t, lim, cycle_s=stage.sample_period_s)
    T = line_move_duration(s, t, lim, cycle_s=3e-4)
    assert T == plan_line(s, t, lim, cycle_s=3e-4).duration_s
    assert abs(T / 3e-4 - round(T / 3e-4)) < 1e-9


def test_a_step_seen_again_reuses_its_profile_only_under_the_same_limits(stage):
    """plan_line's per-program cache: the same step under the same limits object and speed
    gives the same profile; another limits object, or a speed, plans its own."""
    profiles = {}
    a, b = home(stage), home(stage) + np.array([5e-3, 0, 0, 0, 0, 0])
    fast, slow = limits(stage), limits(stage, scale=(0.5, 0.5, 0.5))
    first = plan_line(a, b, fast, cycle_s=stage.sample_period_s, profiles=profiles)
    again = plan_line(a + 1e-3, b + 1e-3, fast, cycle_s=stage.sample_period_s, profiles=profiles)
    assert again.profile is first.profile
    other = plan_line(a, b, slow, cycle_s=stage.sample_period_s, profiles=profiles)
    capped = plan_line(a, b, fast, speed_mps=1e-3, cycle_s=stage.sample_period_s, profiles=profiles)
    plain = [plan_line(a, b, L, speed_mps=v, cycle_s=stage.sample_period_s) for L, v in ((slow, None), (fast, 1e-3))]
    assert other.duration_s == plain[0].duration_s > first.duration_s
    assert capped.duration_s == plain[1].duration_s > first.duration_s
