"""Control that lets the stage settle (issue 10): the commutation-lag term against its formula,
the compensated loop against the linear reference, learning on the full simulator, a plant
apart from the nominal stage, and the standstill noise against the paper's Fig. 10."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.physics.feedforward import aligned_feedforward, commutation_lag
from maglevctl.physics.model import Model
from maglevctl.pipeline import build
from maglevctl.sim import simulate
from maglevctl.stage import StageError, load_stage
from maglevctl.stage.description import from_dict, to_dict

from test_exposure import PROGRAMS, run_json, write

ROW = "limits accel=0.4m/s^2 jerk=15m/s^3\ngrid cols=3 rows=1 pitch=10mm origin=(-10mm,0mm) expose=50ms\n"


def _constant_velocity(stage, axis, v, n=40):
    """(n + 2, 6) poses from home at v (m/s) along axis (0 x, 1 y)."""
    T = stage.sample_period_s
    pos = np.tile(np.asarray(stage.home.pose, dtype=float), (n + 2, 1))
    pos[:, axis] += v * T * np.arange(n + 2)
    return pos


@pytest.mark.parametrize("axis", [0, 1])
def test_the_lag_term_is_gamma1_v_one_and_a_half_samples_times_the_motor_lift(stage, axis):
    """At constant speed v each motor whose lateral axis is the direction of travel has its
    force turned by gamma1 v (D + 1/2) T; the term pushes back -delta f_z along the travel, so
    the plan's wrench is F = -sum over those motors of gamma1 v 1.5 T f_z (the issue's 35 mN
    along y at 24.8 mm/s). The lifts f_z come from the allocation, the rest from first
    principles."""
    model = Model.of(stage)
    v, T, D = 24.8e-3, stage.sample_period_s, stage.controllers.computation_delay_samples
    n = 40
    hover = np.zeros((n, 6))
    hover[:, 2] = stage.mass.weight_N
    lag = commutation_lag(model, _constant_velocity(stage, axis, v, n), hover, D)
    lift = (hover[0] @ model.allocation_inv.T)[3:]  # f_Az, f_Bz, f_Cz
    moving = [k for k in range(3) if bool(model.lateral_x[k]) == (axis == 0)]
    gamma1 = 2 * math.pi / stage.force_law.pitch_m
    expect = -sum(gamma1 * v * (D + 0.5) * T * lift[k] for k in moving)
    assert lag[:, axis] == pytest.approx(np.full(n, expect), rel=1e-3)
    if axis == 1:
        assert expect == pytest.approx(-0.035, abs=0.001)
    # the other in-plane force stays second order
    assert np.abs(lag[:, 1 - axis]).max() < 1e-3 * abs(expect)


def _backforth(stage):
    return build(PROGRAMS / "backforth.prog", stage).setpoints


@pytest.mark.parametrize("how", ["velocity term", "predicted commutation"])
def test_the_compensated_loop_follows_the_linear_reference(stage, how):
    """The ideal back-and-forth: with the lag compensated either way the nonlinear loop's true
    pose follows the linear loop (no commutation, the same controller and M a feedforward)
    to a nanometre at every sample, and its max error is the issue's under 10 nm; with M a
    alone it is hundreds of times further off."""
    sp = _backforth(stage)
    D = stage.controllers.computation_delay_samples
    model = Model.of(stage)
    ma = aligned_feedforward(sp.acc, D) @ model.mass.T
    linear = simulate(stage, sp.pos, linear=True, feedforward=True, ref_wrench=ma).true
    if how == "velocity term":
        need = ma.copy()
        need[:, 2] += stage.mass.weight_N
        pos = np.vstack([sp.pos, np.repeat(sp.pos[-1:], D + 1, axis=0)])
        w = ma + commutation_lag(model, pos, need, D)
        got = simulate(stage, sp.pos, ideal=True, feedforward=True, ref_wrench=w).true
    else:
        got = simulate(stage, sp.pos, ideal=True, feedforward=True, ref_wrench=ma, commutation="predicted").true
    plain = simulate(stage, sp.pos, ideal=True, feedforward=True, ref_wrench=ma).true
    off = np.abs(got - linear)[:, :2].max()
    # the velocity term uses the plan's poses; the prediction extrapolates the last two
    # measured poses, which misses the acceleration's share of the 1.5 samples
    assert off < (1e-9 if how == "velocity term" else 5e-9)
    assert np.abs(got - sp.pos)[:, :2].max() < 10e-9
    assert np.abs(plain - linear)[:, :2].max() > 100 * off


def _settles(j):
    s = [x["settle_s"] for x in j["sites"]]
    assert None not in s, j["verdict"]
    return np.array(s)


def _heavier(tmp_path):
    return write(tmp_path, "[mass]\nmass_kg = 6.0282  # 2 % heavier\n", "heavy.toml")


@pytest.mark.slow
def test_settling_a_10mm_row_with_noise_feedforward_and_a_heavier_plant(tmp_path):
    """The issue's done-when on a row of 10 mm sites, noise on: the compensated feedforward
    settles in under 20 ms on average, M a alone takes far longer, a 2 % heavier plant makes
    the compensated feedforward measurably slower, and five learning trials bring it back to
    within a few ms of the exact one."""
    p = write(tmp_path, ROW)
    heavy = _heavier(tmp_path)
    _, fb = run_json(p, "--seed", "2")
    _, ma = run_json(p, "--seed", "2", "--feedforward=ma")
    _, full = run_json(p, "--seed", "2", "--feedforward")
    _, off = run_json(p, "--seed", "2", "--feedforward", "--plant", heavy)
    code, learned = run_json(p, "--seed", "2", "--feedforward", "--plant", heavy, "--learn", "5")
    assert code == 0
    exact = _settles(full).mean()
    assert exact < 0.020
    assert _settles(ma).mean() > 5 * exact and _settles(fb).mean() > _settles(ma).mean()
    assert _settles(off).mean() > exact + 2e-3  # measurably slower
    trials = learned["learning"]["trials"]
    assert len(trials) == 6 and trials[0]["settle_mean_s"] == pytest.approx(_settles(off).mean())
    assert abs(trials[-1]["settle_mean_s"] - exact) < 3e-3
    assert _settles(learned).mean() == pytest.approx(trials[-1]["settle_mean_s"])
    assert learned["plant"] is not None and full["plant"] is None


@pytest.mark.slow
def test_learning_on_the_full_simulator_converges(tmp_path):
    """Two trials of ILC on the ideal nonlinear loop with a heavier plant and M a feedforward:
    each trial's tracking error is a fraction of the one before, and what was saved runs
    again to the last trial's figures."""
    p = write(tmp_path, "limits accel=0.4m/s^2 jerk=15m/s^3\nmove x=5mm\nsite x=5mm y=0mm expose=20ms\n")
    heavy = _heavier(tmp_path)
    saved = tmp_path / "learned.npz"
    code, j = run_json(p, "--ideal", "--feedforward", "--plant", heavy, "--learn", "2", "--save-learned", saved)
    assert code == 0
    err = [t["tracking"]["x"]["max_m"] for t in j["learning"]["trials"]]
    assert err[1] < 0.2 * err[0] and err[2] < err[1]
    assert all(c < 1 for c in j["learning"]["convergence"].values())
    _, again = run_json(p, "--ideal", "--feedforward", "--plant", heavy, "--learned", saved)
    assert again["tracking"]["x"]["max_m"] == pytest.approx(err[2], rel=1e-6)


def test_without_a_plant_file_the_plant_is_the_stage(tmp_path):
    p = write(tmp_path, "move x=1mm\n")
    _, a = run_json(p, "--seed", "4")
    empty = write(tmp_path, "# nothing overridden\n", "same.toml")
    _, b = run_json(p, "--seed", "4", "--plant", empty)
    assert a["tracking"] == b["tracking"] and a["power"] == b["power"]


@pytest.mark.slow
def test_the_standstill_matches_the_papers_figure_10():
    """Paper Fig. 10 and Table 3: 10 nm rms at rest with its peak near 150 Hz. Three seeds of
    the shipped 50 nm step: measured rms within 20 % of 10 nm on x, y and z, the x spectrum's
    peak between 120 and 180 Hz, and most of it true motion of the platen (the disturbance),
    not sensor noise."""
    for seed in (0, 1, 2):
        code, j = run_json(PROGRAMS / "step_50nm.prog", "--seed", seed)
        assert code == 0
        s = j["standstill_noise"]
        for a in ("x", "y", "z"):
            assert s["measured_rms"][a] == pytest.approx(10e-9, rel=0.2), (seed, a)
            assert s["true_rms"][a] > 0.8 * s["measured_rms"][a]
        assert 120 <= s["x_peak_hz"] <= 180


def test_ideal_turns_off_the_disturbance_too():
    _, j = run_json(PROGRAMS / "step_50nm.prog", "--ideal")
    assert max(j["standstill_noise"]["true_rms"][a] for a in ("x", "y", "z")) < 1e-12


def test_without_the_disturbance_the_platen_moves_far_less(tmp_path):
    """The split: with the [disturbance] zeroed only the sensors' noise (and the vertical
    sensors' 15 nm quantisation) is left, which the loop passes to the platen only below its
    bandwidth; the true motion at rest drops to well under half."""
    st = write(tmp_path, "[disturbance]\nlateral_N = 0.0\nvertical_N = 0.0\nangular_Nm = 0.0\n", "quiet.toml")
    _, quiet = run_json(PROGRAMS / "step_50nm.prog", "--stage", st)
    _, full = run_json(PROGRAMS / "step_50nm.prog")
    for a in ("x", "y", "z"):
        assert quiet["standstill_noise"]["true_rms"][a] < 0.45 * full["standstill_noise"]["true_rms"][a], a


@pytest.mark.parametrize("key, value, words", [
    ("disturbance.peak_hz", -1.0, "must be positive"),
    ("disturbance.peak_hz", 3000.0, "must lie below the Nyquist frequency 2500 Hz"),
    ("disturbance.lateral_N", -0.1, "lies outside the sane range [0, 1000] N"),
    ("disturbance.quality", 0.2, "lies outside the sane range [0.5, 10000]"),
    ("controllers.commutation", "guessed", "must be \"measured\" or \"predicted\""),
])
def test_new_stage_keys_are_validated_by_name(stage, key, value, words):
    d = to_dict(stage)
    section, name = key.split(".")
    d[section][name] = value
    with pytest.raises(StageError) as e:
        from_dict(d, "t.toml")
    assert key in str(e.value) and words in str(e.value)


def test_the_stage_key_selects_predicted_commutation(tmp_path):
    p = write(tmp_path, "move x=10mm\n")
    st = write(tmp_path, "[controllers]\ncommutation = \"predicted\"\n", "pred.toml")
    _, by_key = run_json(p, "--ideal", "--feedforward=ma", "--stage", st)
    _, by_flag = run_json(p, "--ideal", "--feedforward=ma", "--commutation", "predicted")
    assert by_key["commutation"] == by_flag["commutation"] == "predicted"
    assert by_key["tracking"] == by_flag["tracking"]


@pytest.mark.slow
def test_model_plant_shows_the_mismatched_loop(tmp_path):
    heavy = PROGRAMS.parent / "examples" / "heavy.toml"
    r = CliRunner().invoke(cli, ["model", "--json", "--plant", str(heavy)])
    assert r.exit_code == 0, r.output
    j = json.loads(r.stdout)
    assert j["plant"] is not None
    nominal = CliRunner().invoke(cli, ["model", "--json"])
    assert json.loads(nominal.stdout).get("plant") is None
