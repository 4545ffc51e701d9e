"""The model report: every figure computed from the stage, changing as the physics says."""

import math

import pytest

from maglevctl.physics.plant import axis_inertia
from maglevctl.paper import compare as report
from maglevctl.stage import load_stage


def write(tmp_path, text, name="other.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def base(stage):
    return report.build(stage, nonlinear=False)


def fig(rep, key):
    return {f.key: f for f in rep.figures}[key]


@pytest.mark.slow
def test_figures_cover_the_issue(base):
    keys = {f.key for f in base.figures}
    for k in ("constants.force_constant_NpA", "constants.force_quantum_N", "hover.power_W", "hover.w_per_n",
              "hover.paper_kf.power_W", "roots.z.zero", "roots.theta.zero", "steps.z.rise_s",
              "steps.x.settling_s", "steps.y.steady_state_error_m"):
        assert k in keys
    for a in ("x", "y", "z", "theta", "psi", "phi"):
        for k in ("continuous.phase_margin_deg", "continuous.crossover_hz", "discrete.phase_margin_deg",
                  "discrete.crossover_hz"):
            assert f"loops.{a}.{k}" in keys
    assert fig(base, "loops.z.continuous.dominant_pole").paper == [-289.0, 192.0]
    assert fig(base, "constants.force_constant_NpA").paper == 20.3695
    assert fig(base, "constants.force_constant_NpA").model == pytest.approx(20.14, abs=0.01)
    assert fig(base, "constants.force_quantum_N").model == pytest.approx(5.58e-3, abs=1e-5)
    assert fig(base, "hover.paper_kf.w_per_n").model == pytest.approx(0.907, abs=6e-4)


def test_json_shape(base):
    d = base.to_json()
    assert set(d) >= {"stage", "figures", "hover", "loops", "steps"}
    assert all(set(f) >= {"name", "unit", "paper", "model"} for f in d["figures"])
    assert set(d["hover"]["motor_force_N"]) == {"A", "B", "C"}
    assert set(d["hover"]["phase_rms_A"]) == {"A", "B", "C"}
    for a in ("x", "y", "z", "theta", "psi", "phi"):
        c, dd = d["loops"][a]["continuous"], d["loops"][a]["discrete"]
        assert {"phase_margin_deg", "crossover_hz", "dominant_poles"} <= set(c)
        assert {"phase_margin_deg", "crossover_hz"} <= set(dd)
        assert all(len(p) == 2 for p in c["dominant_poles"])
    for a in ("x", "y", "z"):
        assert {"size_m", "rise_s", "overshoot_pct", "settling_s", "band", "steady_state_error_m"} <= set(d["steps"][a])
    assert d["steps"]["z"]["size_m"] == 10e-6 and d["steps"]["z"]["initial_m"] == 1.5e-6


def test_table_lists_every_figure(base):
    text = report.format_table(base)
    for f in base.figures:
        assert f.name in text
    assert "paper" in text and "derived" in text and "model" in text
    assert "docs/model.md" in text
    assert "2 % of the step" in text


@pytest.mark.slow
def test_heavier_stage_changes_every_figure_as_physics_says(tmp_path, stage, base):
    other = load_stage(write(tmp_path, """
[mass]
mass_kg = 11.82
inertia_kgm2 = [0.0714, 0.0522, 0.1122]
[motors.C]
y_m = 0.0943
[controllers.z]
gain = 3000000.0
[coils]
max_current_A = 2.0
trip_current_A = 4.0
"""))  # twice the mass needs 1.66 A phase amplitude at hover: bigger amplifiers
    r = report.build(other, nonlinear=False)
    f0 = {f.key: f for f in base.figures}
    f1 = {f.key: f for f in r.figures}
    # heavier platen and inertias: every loop gain falls, and with it the crossover
    for a in ("x", "y", "phi", "theta", "psi"):
        assert f1[f"loops.{a}.continuous.crossover_hz"].model < f0[f"loops.{a}.continuous.crossover_hz"].model
        assert f1[f"loops.{a}.discrete.crossover_hz"].model < f0[f"loops.{a}.discrete.crossover_hz"].model
    assert f1["loops.z.continuous.phase_margin_deg"].model != f0["loops.z.continuous.phase_margin_deg"].model
    # hover: the allocation changes with motor C's arm; at equal geometry power would scale as M^2
    assert f1["hover.motor_force_N.C"].model != pytest.approx(2 * f0["hover.motor_force_N.C"].model, rel=1e-3)
    assert sum(f1[f"hover.motor_force_N.{m}"].model for m in "ABC") == pytest.approx(2 * 57.9771)
    assert f1["constants.weight_N"].model == pytest.approx(2 * f0["constants.weight_N"].model)
    # the paper column does not move
    assert f1["hover.power_W"].paper == f0["hover.power_W"].paper
    assert f1["steps.x.rise_s"].model > f0["steps.x.rise_s"].model


@pytest.mark.slow
def test_hover_power_scales_as_mass_squared(tmp_path, base):
    heavy = load_stage(write(tmp_path, "[mass]\nmass_kg = 11.82\n[coils]\nmax_current_A = 2.0\ntrip_current_A = 4.0\n"))
    r = report.build(heavy, nonlinear=False)
    assert r.hover.power_W == pytest.approx(4 * base.hover.power_W, rel=1e-12)
    assert r.hover.w_per_n == pytest.approx(2 * base.hover.w_per_n, rel=1e-12)
    assert r.hover.phase_rms_A == pytest.approx(2 * base.hover.phase_rms_A, rel=1e-12)
    # x loop: L = C/(m s^2); doubling m is halving the gain
    w2 = r.continuous["x"].crossover_rad_s
    from maglevctl.physics import loops

    assert abs(loops.continuous_response(heavy, "x", [w2])[0]) == pytest.approx(1.0, rel=1e-9)
    assert axis_inertia(heavy)[0] == 11.82
    assert r.continuous["x"].crossover_hz < base.continuous["x"].crossover_hz


@pytest.mark.slow
def test_gains_and_delay_move_the_loops(tmp_path, base):
    s = load_stage(write(tmp_path, "[controllers]\ncomputation_delay_samples = 2\n[controllers.x]\ngain = 1.8e6\n"))
    r = report.build(s, nonlinear=False)
    assert r.continuous["x"].crossover_hz > base.continuous["x"].crossover_hz
    assert r.discrete["z"].delay_samples == 2
    # one more sample of delay costs w_c T more phase at (nearly) the same crossover
    extra = math.degrees(r.discrete["z"].crossover_rad_s * s.sample_period_s)
    assert base.discrete["z"].phase_margin_deg - r.discrete["z"].phase_margin_deg == pytest.approx(extra, abs=0.1)
    assert r.continuous["z"].phase_margin_deg == base.continuous["z"].phase_margin_deg


@pytest.fixture(scope="module")
def full(stage):
    return report.build(stage)


@pytest.mark.slow
def test_nonlinear_steps_are_the_headline(full):
    r = full
    d = r.to_json()["steps"]
    for a in ("x", "y", "z"):
        assert d[a]["model"] == "nonlinear"
        assert d[a]["linear"]["rise_s"] == pytest.approx(d[a]["rise_s"], rel=0.05)
    assert fig(r, "steps.z.rise_s").note.startswith("nonlinear")


def test_nonlinear_z_step_keeps_the_measured_spring(full):
    # the simulator takes the gap law's hover stiffness out of the plant spring, so the
    # nonlinear z step follows the linear loop built on the measured K_z (eq. 20)
    z = full.steps["z"]
    assert z.nonlinear.metrics.settling_s == pytest.approx(z.linear.settling_s, rel=0.1)
    assert z.nonlinear.metrics.overshoot_pct == pytest.approx(z.linear.overshoot_pct, abs=2.0)

