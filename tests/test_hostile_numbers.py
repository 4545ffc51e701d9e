"""Issue 14's numeric classes, as properties: any angle, size, rate or count a program can
write either lowers and plans to finite values that mean what it says, or is an error at
the statement; the planner's fast paths give the same values as the plain ones.

Reference values are independent of the code under test: the angle reduction is checked
against exact rational arithmetic with 60 digits of pi, the check's peaks against a dense
evaluation of the trajectory.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import assume, given, strategies as st

from fuzzing import fuzz
from plan_util import program

from maglevctl import ir
from maglevctl.check import check_trajectory
from maglevctl.check.points import wave_rate
from maglevctl.cli import cli
from maglevctl.diagnostics import DiagnosticError
from maglevctl.lang import compile_text
from maglevctl.lang.patterns import ANGLE_RESOLUTION_M
from maglevctl.plan import plan, ptp, trajectory

PI = Fraction("3.14159265358979323846264338327950288419716939937510582097494459")
TAU = 2 * PI
FAST = fuzz(60)


def _lower(stage, text: str):
    try:
        return compile_text(text, "t.prog", stage), None
    except DiagnosticError as err:
        return None, err


def _exact_mod_tau(x: float) -> Fraction:
    """x mod 2 pi in [-pi, pi], exactly (to 60 digits of pi)."""
    f = Fraction(x)
    k = round(f / TAU)
    return f - k * TAU


ANGLES = st.one_of(st.floats(-1e3, 1e3), st.floats(-1e12, 1e12), st.floats(-1e300, 1e300),
                   st.sampled_from([1e15, -1e15, 1e17, 2.0 ** 33, 2.0 ** 33 - 1, math.pi, -math.pi, 7.0]))


@FAST
@given(start=ANGLES, radius_mm=st.sampled_from([0.001, 1.0, 10.0, 50.0]))
def test_any_start_angle_is_its_value_mod_2pi_or_an_error(stage, start, radius_mm):
    text = f"circle center=(0mm,0mm) radius={radius_mm}mm omega=0.01rad/s turns=0.25 start={start!r}rad\n"
    prog, err = _lower(stage, text)
    r = radius_mm * 1e-3
    if err is not None:
        d = err.diagnostics[0]
        assert [x.code for x in err.diagnostics] == ["E-range"]
        assert d.message.startswith("start=") and "resolution" in d.message
        assert d.span.col == text.index("start=") + 1
        assert math.ulp(start) * r > ANGLE_RESOLUTION_M  # only where a float step is too coarse
        return
    assert math.ulp(start) * r <= ANGLE_RESOLUTION_M
    got = prog.ops[0].start_rad
    assert -math.pi <= got <= math.pi
    # the points lie within the resolution (plus a rounding of the reduced angle) of the true angle's
    err_rad = abs(Fraction(got) - _exact_mod_tau(start))
    err_rad = min(err_rad, abs(err_rad - TAU))
    assert float(err_rad) * r <= 1.5 * ANGLE_RESOLUTION_M + 4 * math.ulp(math.pi) * r


@pytest.mark.slow
@FAST
@given(turns=st.integers(0, 10**6))
def test_a_start_whole_turns_away_plans_the_same_circle(stage, turns):
    base = 0.3
    start = base + turns * 2 * math.pi
    assume(math.ulp(start) * 5e-3 <= ANGLE_RESOLUTION_M)
    text = "circle center=(1mm,2mm) radius=5mm omega=0.5rad/s turns=0.5 start={}rad\n"
    a = plan(compile_text(text.format(repr(base)), "a.prog", stage), stage)
    b = plan(compile_text(text.format(repr(start)), "b.prog", stage), stage)
    t = np.linspace(0, a.duration_s, 2001)
    pa, pb = a.evaluate(t)[0], b.evaluate(t)[0]
    assert a.total_cycles == b.total_cycles
    # the angle's float step at this turn count, times the radius, bounds the difference
    assert np.max(np.abs(pa - pb)) <= 5e-3 * 4 * math.ulp(start) + 1e-15


def test_star_start_past_the_resolution_is_refused(stage):
    _, err = _lower(stage, "star center=(0mm,0mm) points=5 outer=10mm inner=4mm speed=2.5mm/s start=1e17rad\n")
    (d,) = err.diagnostics
    assert d.code == "E-range" and "start=1e+17 rad" in d.message and "1 nm resolution" in d.message
    assert "|start| must be below 536870912 rad" in d.notes[0]


NUMBERS = st.one_of(st.sampled_from([1e-300, 1e-30, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3, 0.5, 1.0, 3.0, 1e3, 1e6, 1e30,
                                     1e300]), st.floats(1e-12, 1e3))


@FAST
@given(kind=st.sampled_from(["circle", "sine", "star", "helix", "limits"]), a=NUMBERS, b=NUMBERS, c=NUMBERS)
def test_extreme_numbers_plan_finite_or_fail_at_the_statement(stage, kind, a, b, c):
    """No number breaks lowering or planning: the result is finite or an E- diagnostic."""
    text = {
        "circle": f"circle center=(0mm,0mm) radius={a!r}m omega={b!r}rad/s turns={c!r}\n",
        "helix": f"move z=1um\nhelix center=(0mm,0mm) radius={a!r}m rise={b!r}um omega=0.1rad/s turns={c!r}\n",
        "sine": f"sine axis=x amplitude={a!r}m freq={b!r}Hz cycles={c!r}\n",
        "star": f"star center=(0mm,0mm) points=5 outer={a!r}m inner={b!r}m speed={c!r}m/s\n",
        "limits": f"limits speed={a!r}m/s accel={b!r}m/s^2 jerk={c!r}m/s^3\nmove x=1um\nmove y=-2um\n",
    }[kind]
    prog, err = _lower(stage, text)
    if err is not None:
        assert all(d.code.startswith("E-") for d in err.diagnostics)
        return
    try:
        traj = plan(prog, stage)
    except DiagnosticError as e:
        assert all(d.code in ("E-plan", "E-limit", "E-too-large") for d in e.diagnostics), e.diagnostics
        return
    t = np.linspace(-1.0, traj.duration_s + 1.0, 4001)
    for arr in traj.evaluate(t):
        assert np.all(np.isfinite(arr))


@pytest.mark.slow
@FAST
@given(amp_um=st.floats(0.05, 400), freq=st.floats(0.5, 200), cycles=st.floats(0.3, 6))
def test_the_check_finds_the_peaks_of_a_sine(stage, amp_um, freq, cycles):
    """Samples plus the extra points find every peak a 64x finer grid finds, to the 8x grid's
    resolution in the ramps: a peak of rate W sampled every h is off by at most (W h)^2 / 8,
    with W = check.points.wave_rate."""
    assume(cycles / freq >= 2e-3)
    lim = ir.MotionLimits(1.0, (1.0,) * 6, (1e4,) * 6, (1e8,) * 6)  # far away: only the peaks matter
    traj = plan(program(stage, [ir.Sine(0, amp_um * 1e-6, freq, cycles, lim, ir.Origin(0))]), stage)
    rep = check_trajectory(traj, stage)
    t = np.arange(traj.total_cycles * 64 + 1) * (traj.cycle_s / 64)
    _, vel, acc, jerk = traj.evaluate(t)
    tol = (wave_rate(traj.segments[-1]) * traj.cycle_s / 8) ** 2 / 8 + 1e-9
    for name, arr in (("vel", vel), ("acc", acc), ("jerk", jerk)):
        dense = float(np.abs(arr[:, 0]).max())
        assert getattr(rep.peaks["x"], name) >= dense * (1 - tol), name


@pytest.mark.slow
@FAST
@given(steps=st.lists(st.tuples(st.floats(-5e-3, 5e-3), st.floats(-5e-3, 5e-3), st.booleans()), min_size=1,
                      max_size=100))
def test_vectorised_line_moves_are_bitwise_the_plain_ones(stage, steps, monkeypatch):
    lim = ir.MotionLimits(stage.limits.planar_speed_mps, *(tuple(getattr(stage.limits.axis(a), f)
                          for a in ("x", "y", "z", "theta", "psi", "phi")) for f in ("vel", "acc", "jerk")))
    pose = list(stage.home.pose)
    ops = []
    for k, (dx, dy, hold) in enumerate(steps):
        pose = [pose[0] + dx, pose[1] + dy] + pose[2:]
        ops.append(ir.Move(tuple(pose), lim, ir.Origin(0)))
        if hold:
            ops.append(ir.Dwell(1e-3, ir.Origin(0)))
    traj = plan(program(stage, ops), stage)
    t = np.concatenate([np.arange(traj.total_cycles + 1) * traj.cycle_s,
                        np.random.default_rng(len(steps)).uniform(-0.1, traj.duration_s + 0.1, 3000)])
    monkeypatch.setattr(trajectory, "VECTOR_RUNS", 1 << 62)
    plain = traj.evaluate(t)
    monkeypatch.setattr(trajectory, "VECTOR_RUNS", 1)
    fast = traj.evaluate(t)
    for a, b in zip(plain, fast):
        assert np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


def test_a_repeated_step_plans_one_profile(stage):
    prog = compile_text("repeat 500 {\n  move rel x=1nm\n}\n", "r.prog", stage)
    traj = plan(prog, stage)
    assert len({id(s.line.profile) for s in traj.segments}) <= 2  # a bucket edge may split them
    alone = ptp.plan_line(traj.segments[0].line.start, traj.segments[0].line.target, prog.ops[0].limits,
                          cycle_s=stage.sample_period_s)
    assert alone.profile.duration_s == traj.segments[0].line.profile.duration_s


def test_a_move_longer_than_ruckig_takes_is_stretched(stage):
    """1 um at 1e-10 m/s^2: 200 s, past ruckig's minimum-duration range (its result -101)."""
    traj = plan(compile_text("limits accel=1e-10m/s^2\nmove x=1um\n", "a.prog", stage), stage)
    (seg,) = traj.segments
    prof = seg.line.profile
    assert seg.duration_s == pytest.approx(2 * math.sqrt(1e-6 / 1e-10), rel=1e-3)
    assert prof.peak_acc * 1e-6 <= 1e-10 and prof.peak_vel * 1e-6 <= stage.limits.x.vel
    assert check_trajectory(traj, stage).ok


def test_an_unnamed_ruckig_result_is_an_e_plan(stage, monkeypatch):
    import ruckig

    class Failing:
        def __init__(self, dofs):
            pass

        def calculate(self, inp, traj):
            raise ValueError("-101 is not a valid Result.")

    monkeypatch.setattr(ruckig, "Ruckig", Failing)
    prog = compile_text("move x=1mm\n", "m.prog", stage)
    with pytest.raises(DiagnosticError) as exc:
        plan(prog, stage)
    (d,) = exc.value.diagnostics
    assert d.code == "E-plan" and d.span.line == 1 and "ruckig could not plan the move (result -101" in d.message


def test_sines_the_stream_cannot_carry_are_refused(stage):
    _, err = _lower(stage, "sine axis=x amplitude=1e-12m freq=3kHz\nsine axis=x amplitude=1um freq=1Hz cycles=1e-300\n")
    msgs = [(d.code, d.span.line, d.message) for d in err.diagnostics]
    assert msgs == [("E-range", 1, "freq=3000 Hz is above 2500 Hz, the Nyquist frequency of the 5000 Hz setpoint stream"),
                    ("E-range", 2, "cycles=1e-300 at 1 Hz lasts 1e-300 s, less than one sample period (200 µs)")]


def test_pattern_sizes_below_a_picometre_are_refused(stage):
    _, err = _lower(stage, "circle center=(0mm,0mm) radius=1e-300m omega=0.5rad/s\n")
    (d,) = err.diagnostics
    assert d.code == "E-range" and d.message == "radius=1e-300 m is below the smallest pattern size 1e-12 m (1 pm)"


@pytest.mark.slow
def test_nesting_past_the_cap_lowers_no_deeper(stage):
    text = "repeat 1 {\n" * 2000 + "move rel x=1nm\n" + "}\n" * 2000
    _, err = _lower(stage, text)
    assert [d.code for d in err.diagnostics] == ["E-nesting"] and err.diagnostics[0].span.line == 9


@pytest.mark.parametrize("args, option, needle", [
    (["--offset", "1e12m,0mm"], "--offset", "offset dx = 1e+12 m is outside the sane range [-50 mm, 50 mm]"),
    (["--offset", "0mm,-51mm"], "--offset", "offset dy = -51 mm is outside the sane range [-50 mm, 50 mm]"),
    (["--wafer-offset", "1e308m,1e308m", "--format", "json"], "--wafer-offset",
     "wafer offset dx = 1e+308 m is outside the sane range [-1000 mm, 1000 mm]"),
])
def test_grid_offsets_outside_their_range_are_usage_errors(args, option, needle):
    r = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10mm", *args])
    assert r.exit_code == 2 and option in r.output and needle in r.output, r.output
    assert "Infinity" not in r.output


def test_grid_wafer_past_a_metre_is_a_usage_error():
    r = CliRunner().invoke(cli, ["grid", "--wafer", "1e300m", "--field", "1e299m"])
    assert r.exit_code == 2 and "wafer diameter 1e+300 m is outside the sane range (0, 1000 mm]" in r.output


def test_a_given_offset_inside_the_range_lays_out_its_sites():
    r = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10mm", "--offset", "2.5mm,0mm"])
    assert r.exit_code == 0
    xs = sorted({float(line.split(",")[2]) for line in r.stdout.splitlines()[1:]})
    assert np.allclose(np.diff(xs), 10.0, atol=1e-9)
