import dataclasses
import json

import numpy as np
import pytest

from maglevctl import ir
from maglevctl.check import check_trajectory
from maglevctl.plan import plan, sample

from plan_util import limits, program


def check(stage, ops, n=None):
    traj = plan(program(stage, ops, n), stage)
    return traj, check_trajectory(traj, stage)


def test_move_beyond_travel_is_an_error_at_its_statement(stage):
    lim = limits(stage)
    ops = [ir.Dwell(0.01, ir.Origin(0)), ir.Move((0.07, 0, 50e-6, 0, 0, 0), lim, ir.Origin(1)),
           ir.Dwell(0.01, ir.Origin(2)), ir.Move((0, 0, 50e-6, 0, 0, 0), lim, ir.Origin(3))]
    _, rep = check(stage, ops)
    assert not rep.ok
    assert [(d.span.line, d.message) for d in rep.diagnostics] == [
        (2, "x travel reaches 70 mm, above the limit 60 mm of [-60 mm, 60 mm]")]
    assert rep.peaks["x"].max == pytest.approx(0.07)


def test_helix_rise_beyond_vertical_range(stage):
    lim = limits(stage)
    op = ir.Circle((0, 0), 500e-6, 7, 1.15e-3, lim, ir.Origin(0), rise_m=150e-6)
    _, rep = check(stage, [op])
    msgs = [d.message for d in rep.diagnostics]
    assert any(m.startswith("z height reaches 200 µm, above the limit 100 µm") for m in msgs), msgs
    assert any(m.startswith("vertical sensor") for m in msgs)


def test_tilt_moves_sensor_out_of_range(stage):
    lim = limits(stage)
    _, rep = check(stage, [ir.Move((0, 0, 90e-6, 0.4e-3, 0, 0), lim, ir.Origin(0))])
    msgs = [d.message for d in rep.diagnostics]
    assert msgs == ["vertical sensor C reading reaches 123.7 µm, above the limit 100 µm of [0, 100 µm]"]


def test_fast_sine_names_value_and_limit(stage):
    lim = limits(stage)
    _, rep = check(stage, [ir.Sine(1, 1e-3, 20.0, 3, lim, ir.Origin(0))])
    msgs = " | ".join(d.message for d in rep.diagnostics)
    assert "planar speed" in msgs and "exceeds the limit 24.8 mm/s" in msgs
    assert f"exceeds the limit {stage.limits.y.acc:.6g} m/s^2" in msgs and "y acceleration" in msgs
    assert "y jerk" in msgs and "phase current" in msgs


def test_peaks_between_samples_are_exact_for_lines(stage):
    lim = limits(stage)
    traj, rep = check(stage, [ir.Move((3e-3, 0, 50e-6, 0, 0, 0), lim, ir.Origin(0))])
    prof = traj.segments[0].line.profile
    assert rep.ok
    assert rep.peaks["x"].vel == pytest.approx(prof.peak_vel * 3e-3, rel=1e-12)
    assert rep.peaks["x"].acc == pytest.approx(prof.peak_acc * 3e-3, rel=1e-12)
    sp = sample(traj, stage)
    assert np.abs(sp.vel[:, 0]).max() <= rep.peaks["x"].vel


def test_tightened_limits_are_checked(stage):
    tight = limits(stage, scale=(0.5, 1.0, 1.0))
    lim = limits(stage)
    # a sine does not plan against its limits, so the check must catch the tighter one
    _, rep = check(stage, [ir.Sine(0, 0.8e-3, 3.0, 3, tight, ir.Origin(0))])
    msgs = [d.message for d in rep.diagnostics]
    assert any("x speed" in m and "exceeds the limit 12.4 mm/s" in m for m in msgs), msgs
    _, rep = check(stage, [ir.Sine(0, 0.8e-3, 3.0, 3, lim, ir.Origin(0))])
    assert rep.ok, rep.diagnostics


def test_phase_current_limit(stage):
    lim = limits(stage)
    weak = dataclasses.replace(stage, coils=dataclasses.replace(stage.coils, max_current_A=0.8))
    traj = plan(program(stage, [ir.Move((0.01, 0, 50e-6, 0, 0, 0), lim, ir.Origin(0))]), stage)
    rep = check_trajectory(traj, weak)
    assert [d.code for d in rep.diagnostics] == ["E-limit"]
    assert "exceeds the amplifier limit 0.8 A" in rep.diagnostics[0].message
    ok = check_trajectory(traj, stage)
    assert ok.ok and 0.8 < ok.phase_current_A < stage.coils.max_current_A


def test_json_shape(stage):
    lim = limits(stage)
    _, rep = check(stage, [ir.Move((0.01, 0.01, 50e-6, 0, 0, 0), lim, ir.Origin(0))])
    js = json.loads(json.dumps(rep.to_json()))
    assert set(js) == {"ok", "duration_s", "planned_s", "samples", "diagnostics", "limits", "program_limits", "peaks",
                       "peak_at", "limit_at_peak", "predicted"}
    # every peak says where it lies: the move's line (1 in plan_util's programs) and a plan time
    assert set(js["peak_at"]) == set(js["peaks"]) and set(js["peak_at"]["x"]) == set(js["peaks"]["x"])
    vel_at = js["peak_at"]["x"]["vel"]
    assert vel_at["line"] == rep.peak_at["x"]["vel"].line and 0 < vel_at["t_s"] < js["planned_s"]
    axes = {"x", "y", "z", "theta", "psi", "phi"}
    assert set(js["limits"]) == axes | {"planar_speed_mps"}
    assert set(js["peaks"]) == axes | {"planar_speed_mps", "phase_current_A"}
    assert set(js["peaks"]["x"]) == {"min", "max", "vel", "acc", "jerk"}
    x = stage.limits.x
    assert js["limits"]["x"] == {"min": x.min, "max": x.max, "vel": x.vel, "acc": x.acc, "jerk": x.jerk}
    assert js["limits"]["x"]["min"] == -0.06 and js["limits"]["x"]["vel"] == 0.0248
    assert js["ok"] is True and js["samples"] == round(js["duration_s"] / 2e-4) + 1
    assert js["peaks"]["planar_speed_mps"] <= 0.0248
