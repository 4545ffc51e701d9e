"""Property test: random whole programs compile to streams that keep every limit, are
continuous in position, velocity and acceleration across statement boundaries, and end
where the program says."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maglevctl.check import check_trajectory
from maglevctl.lang import compile_text
from maglevctl.plan import plan, sample
from maglevctl.stage.description import AXES

REL = 1e-9


def mm(v):
    return f"{v:.4f}mm"


def independent_violations(stage, sp) -> list[str]:
    """Limits broken at the samples, recomputed here without the checker."""
    from maglevctl.stage.geometry import vertical_readings

    lim, out = stage.limits, []
    for i, a in enumerate(AXES):
        al = lim.axis(a)
        if not (np.all(sp.pos[:, i] >= al.min - 1e-12) and np.all(sp.pos[:, i] <= al.max + 1e-12)):
            out.append(f"{a} range")
        for name, arr, cap in (("vel", sp.vel, al.vel), ("acc", sp.acc, al.acc), ("jerk", sp.jerk, al.jerk)):
            if np.abs(arr[:, i]).max() > cap * (1 + REL):
                out.append(f"{a} {name}")
    if np.hypot(sp.vel[:, 0], sp.vel[:, 1]).max() > lim.planar_speed_mps * (1 + REL):
        out.append("planar speed")
    lo, hi = lim.z.min, lim.z.max  # each reading is the height at its sensor: z's soft range
    r = vertical_readings(stage, sp.pos)
    if r.min() < lo - 1e-12 or r.max() > hi + 1e-12:
        out.append("vertical sensor")
    return out


statement = st.one_of(
    st.tuples(st.floats(-50, 50), st.floats(-50, 50)).map(lambda p: f"move x={mm(p[0])} y={mm(p[1])}"),
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)).map(lambda p: f"move rel x={mm(p[0])} y={mm(p[1])}"),
    st.floats(5, 95).map(lambda z: f"move z={z:.3f}um"),
    st.floats(-100, 100).map(lambda a: f"move theta={a:.2f}urad"),
    st.floats(1, 80).map(lambda t: f"dwell {t:.1f}ms"),
    st.tuples(st.floats(0.2, 5), st.floats(0.05, 1.0)).map(
        lambda p: f"circle center=(0mm,0mm) radius={mm(p[0])} omega={p[1]:.3f}rad/s turns=0.25"),
    st.floats(0.5, 5).map(lambda v: f"star center=(0mm,0mm) points=3 outer=2mm inner=1mm speed={v:.2f}mm/s"),
    st.floats(0.05, 1).map(lambda a: f"sine axis=y amplitude={a:.3f}um freq=5Hz cycles=2"),
    st.tuples(st.floats(0.05, 0.5), st.floats(2, 20)).map(lambda p: f"limits accel={p[0]:.3f}m/s^2 jerk={p[1]:.2f}m/s^3"),
)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(statement, min_size=1, max_size=6))
def test_random_programs_keep_limits_and_are_continuous(stage, lines):
    # a 'limits' line that loosens an earlier one is a diagnostic, which is fine here
    text = "\n".join(lines) + "\n"
    try:
        prog = compile_text(text, "random.prog", stage)
    except Exception as exc:  # noqa: BLE001 - only diagnostics are acceptable
        from maglevctl.diagnostics import DiagnosticError

        assert isinstance(exc, DiagnosticError), exc
        return
    traj = plan(prog, stage)
    sp = sample(traj, stage)
    rep = check_trajectory(traj, stage, sp)
    broken = independent_violations(stage, sp)
    if not rep.ok:
        # the checker may refuse what lowering let through (e.g. a tilt that takes a vertical
        # sensor out of range): then the violation must be real, and an E-limit at a statement
        assert all(d.code == "E-limit" and d.span is not None for d in rep.diagnostics)
        assert broken, [d.message for d in rep.diagnostics]
        return
    assert not broken, broken
    lim = stage.limits
    # continuity at the sample level: no step larger than the next derivative's limit allows
    T = stage.sample_period_s
    vmax = np.array([lim.axis(a).vel for a in AXES])
    amax = np.array([lim.axis(a).acc for a in AXES])
    jmax = np.array([lim.axis(a).jerk for a in AXES])
    assert np.all(np.abs(np.diff(sp.pos, axis=0)) <= vmax * T * (1 + 1e-6) + 1e-15)
    assert np.all(np.abs(np.diff(sp.vel, axis=0)) <= amax * T * (1 + 1e-6) + 1e-15)
    assert np.all(np.abs(np.diff(sp.acc, axis=0)) <= jmax * T * (1 + 1e-6) + 1e-15)
    # starts at rest at home, ends at rest where the lowering says the program ends
    from maglevctl.ir import end_pose

    pose = prog.start_pose
    for op in prog.ops:
        pose = end_pose(op, pose)
    assert np.allclose(sp.pos[0], stage.home.pose, atol=1e-15)
    assert np.allclose(sp.pos[-1], pose, atol=1e-10)
    assert np.abs(sp.vel[-1]).max() < 1e-12 and np.abs(sp.acc[-1]).max() < 1e-9  # at rest (round-off)


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(lines=st.lists(statement, min_size=1, max_size=6))
def test_the_analytic_check_is_the_per_sample_check(stage, lines):
    """The check at each segment's extrema (check/points.py: candidate_points) finds what the
    per-sample check finds (every sample and the between-sample extrema), with the same peaks."""
    try:
        prog = compile_text("\n".join(lines) + "\n", "random.prog", stage)
    except Exception as exc:  # noqa: BLE001 - only diagnostics are acceptable
        from maglevctl.diagnostics import DiagnosticError

        assert isinstance(exc, DiagnosticError), exc
        return
    traj = plan(prog, stage)
    fast, dense = check_trajectory(traj, stage), check_trajectory(traj, stage, dense=True)
    key = lambda r: sorted((d.span.line if d.span else None, d.message.split(" reaches ")[0].split(" exceeds")[0])  # noqa: E731
                           for d in r.diagnostics)
    assert fast.ok == dense.ok and key(fast) == key(dense)
    for a in AXES:
        for f in ("min", "max", "vel", "acc", "jerk"):
            assert getattr(fast.peaks[a], f) == pytest.approx(getattr(dense.peaks[a], f), rel=1e-9, abs=1e-15), (a, f)
    assert fast.planar_speed_mps == pytest.approx(dense.planar_speed_mps, rel=1e-9, abs=1e-15)
    assert fast.phase_current_A == pytest.approx(dense.phase_current_A, rel=1e-9)
