import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maglevctl import ir
from maglevctl.check import check_trajectory
from maglevctl.diagnostics import DiagnosticError
from maglevctl.plan import plan, sample
from maglevctl.plan.compile import MAX_SAMPLES

from plan_util import assert_continuous, assert_within, limits, program


def run(stage, ops):
    traj = plan(program(stage, ops), stage)
    return traj, sample(traj, stage)


def test_paper_circle_is_the_circle(stage):
    lim = limits(stage)
    op = ir.Circle((0.0, 0.0), 5e-3, 1.0, 5e-3 * 0.5, lim, ir.Origin(0))
    traj, sp = run(stage, [op])
    assert [s.kind for s in traj.segments] == ["line", "arc"]
    arc = traj.segments[1]
    k0 = traj.start_cycle[1]
    r = np.hypot(sp.pos[k0:, 0], sp.pos[k0:, 1])
    assert np.max(np.abs(r - 5e-3)) < 1e-12
    # cruises at exactly 2.5 mm/s, starts and ends at rest
    speed = np.hypot(sp.vel[k0:, 0], sp.vel[k0:, 1])
    assert speed.max() <= 2.5e-3 and speed.max() == pytest.approx(2.5e-3, rel=1e-4)  # cycle rounding slows it a hair
    assert speed[-1] < 1e-15 and speed[0] < 1e-15
    assert arc.duration_s == pytest.approx(2 * math.pi / 0.5, rel=0.01)
    assert np.all(np.abs(sp.pos[-1] - np.array(ir.end_pose(op, stage.home.pose))) < 1e-12)
    assert_within(sp, lim)
    assert_continuous(traj)
    assert check_trajectory(traj, stage, sp).ok


def test_helix_rises_and_stays_within(stage):
    lim = limits(stage)
    h = stage.home.pose
    ops = [ir.Move((0, 0, 10e-6, 0, 0, 0), lim, ir.Origin(0)),
           ir.Circle((0.0, 0.0), 500e-6, 7.0, 500e-6 * 2.3, lim, ir.Origin(1), rise_m=70e-6)]
    traj, sp = run(stage, ops)
    assert sp.pos[-1, 2] == pytest.approx(80e-6, abs=1e-12)
    assert_within(sp, lim)
    assert_continuous(traj)
    rep = check_trajectory(traj, stage, sp)
    assert rep.ok, rep.diagnostics
    assert rep.peaks["z"].max == pytest.approx(80e-6, abs=1e-12)


def test_star_stops_at_vertices(stage):
    lim = limits(stage)
    op = ir.Star((0.0, 0.0), 5, 10e-3, 4e-3, 2.5e-3, lim, ir.Origin(0))
    traj, sp = run(stage, [op])
    assert len(traj.segments) == 1 + 10
    for seg, k0 in zip(traj.segments[1:], traj.start_cycle[1:]):
        assert np.all(np.abs(sp.vel[k0]) < 1e-15)
    k1 = traj.start_cycle[1]
    assert np.hypot(sp.vel[k1:, 0], sp.vel[k1:, 1]).max() <= 2.5e-3 * (1 + 1e-9)
    assert np.all(np.abs(sp.pos[-1] - np.array(ir.end_pose(op, stage.home.pose))) < 1e-12)
    assert check_trajectory(traj, stage, sp).ok


@pytest.mark.parametrize("cycles", [10.0, 2.5, 1.0, 0.75])
def test_sine_starts_and_ends_at_rest_where_end_pose_says(stage, cycles):
    lim = limits(stage)
    op = ir.Sine(1, 1e-6, 5.0, cycles, lim, ir.Origin(0))
    traj, sp = run(stage, [op])
    assert np.all(sp.vel[0] == 0) and np.abs(sp.vel[-1]).max() < 1e-18
    assert np.abs(sp.acc[-1]).max() < 1e-15
    end = ir.end_pose(op, stage.home.pose)
    assert np.abs(sp.pos[-1] - np.array(end)).max() < 1e-18
    assert_continuous(traj)
    # jerk is continuous too (order-7 envelope): zero at both ends, no jumps between samples
    j = sp.jerk[:, 1]
    assert abs(j[0]) < 1e-15 and abs(j[-1]) < 1e-15
    assert np.abs(np.diff(j)).max() < 0.1 * np.abs(j).max()
    if cycles >= 2:
        assert np.abs(sp.pos[:, 1]).max() == pytest.approx(1e-6, rel=1e-3)


def test_infeasible_circle_is_an_error_at_its_statement(stage):
    lim = limits(stage)
    op = ir.Circle((0.0, 0.0), 5e-3, 1.0, 5e-3 * 10.0, lim, ir.Origin(0))
    with pytest.raises(DiagnosticError) as exc:
        plan(program(stage, [ir.Dwell(0.1, ir.Origin(1)), op], 2), stage)
    msgs = [d.message for d in exc.value.diagnostics]
    assert any("planar speed 50 mm/s exceeds the limit 24.8 mm/s" in m for m in msgs), msgs
    assert all(d.span.line == 1 for d in exc.value.diagnostics)


def test_too_large_is_detected_before_allocating(stage):
    with pytest.raises(DiagnosticError) as exc:
        plan(program(stage, [ir.Dwell(1e7, ir.Origin(0))]), stage)
    d = exc.value.diagnostics[0]
    assert d.code == "E-too-large" and str(MAX_SAMPLES) in d.message
    lim = limits(stage)
    with pytest.raises(DiagnosticError) as exc:
        plan(program(stage, [ir.Sine(1, 1e-6, 5.0, 1e9, lim, ir.Origin(0))]), stage)
    assert exc.value.diagnostics[0].code == "E-too-large"
    traj = plan(program(stage, [ir.Dwell(1.0, ir.Origin(0))]), stage)
    with pytest.raises(DiagnosticError):
        sample(traj, stage, max_samples=1000)


@settings(max_examples=12, deadline=None)
@given(
    r=st.floats(100e-6, 20e-3), omega=st.floats(0.05, 4.0), turns=st.floats(0.1, 2.0),
    start=st.floats(0, 2 * math.pi), acc_scale=st.floats(0.02, 1.0),
)
@pytest.mark.slow
def test_random_circles_within_limits(stage, r, omega, turns, start, acc_scale):
    lim = limits(stage, scale=(1.0, acc_scale, acc_scale))
    v = min(r * omega, 0.9 * lim.planar_speed_mps, 0.9 * math.sqrt(0.9 * lim.acc[0] * r))
    op = ir.Circle((0.01, -0.02), r, turns, v, lim, ir.Origin(0), start_rad=start)
    traj, sp = run(stage, [op, ir.Dwell(0.01, ir.Origin(1))])
    assert_within(sp, lim)
    assert_continuous(traj)
    assert np.abs(sp.pos[-1] - np.array(ir.end_pose(op, stage.home.pose))).max() < 1e-12
    assert check_trajectory(traj, stage, sp).ok
