"""`check` predicts what `run` will do (issue 11): on near-limit programs the two give the
same verdict, with and without --feedforward; a stream is checked against the limits of the
stage it runs on; the hard range lies beyond the soft one."""

import json

import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.stage import load_stage

SLOW = "limits speed=2mm/s accel=0.02m/s^2 jerk=0.5m/s^3\n"
SLOW_Z = "limits z.vel=0.1mm/s z.acc=0.002m/s^2\n"
NEAR_LIMIT = {  # name: (program, verdict without feedforward; with it every one passes)
    # moves to within a micrometre of each edge, gently: the prediction stays inside
    "x_hi_1um": (SLOW + "move x=59.999mm\ndwell 200ms\n", 0),
    "x_lo_1um": (SLOW + "move x=-59.999mm\ndwell 200ms\n", 0),
    "y_hi_1um": (SLOW + "move y=59.999mm\ndwell 200ms\n", 0),
    "y_lo_1um": (SLOW + "move y=-59.999mm\ndwell 200ms\n", 0),
    # fast moves that end near an edge: the feedback-only loop overshoots by tens of um
    "x_fast_10um": ("move x=59.99mm\ndwell 100ms\n", 1),
    "y_fast_10um": ("move y=-59.99mm\ndwell 100ms\n", 1),
    "x_fast_0.5mm": ("move x=59.5mm\ndwell 100ms\n", 0),
    # z near 0 and 100 um: fast overshoots the range (past the hard one: run faults), slow does not
    "z_0_fast": ("move z=0um\ndwell 100ms\n", 1),
    "z_100_fast": ("move z=100um\ndwell 100ms\n", 1),
    "z_0.5um_slow": (SLOW_Z + "move z=0.5um\ndwell 200ms\n", 0),
    "z_99.5um_slow": (SLOW_Z + "move z=99.5um\ndwell 200ms\n", 0),
    # tilts near the vertical range: sensor C (arm 84.3 mm) reads 99.3 um in the plan
    "tilt_fast": ("move z=90um theta=0.11mrad\ndwell 100ms\n", 1),
    "tilt_slow": ("limits theta.vel=1mrad/s theta.acc=0.02rad/s^2\n" + SLOW_Z + "move z=90um theta=0.1mrad\ndwell 100ms\n", 0),
    # a circle touching the edge: its approach overshoots; a slower one just inside does not
    "circle_touching": ("move x=50mm\ncircle center=(50mm,0mm) radius=9.99mm omega=0.5rad/s turns=1\n", 1),
    "circle_inside": ("move x=50mm\ncircle center=(50mm,0mm) radius=9.9mm omega=0.2rad/s turns=1\n", 0),
}


@pytest.mark.slow
@pytest.mark.parametrize("ff", [False, True], ids=["feedback", "feedforward"])
@pytest.mark.parametrize("name", sorted(NEAR_LIMIT))
def test_check_and_run_give_the_same_verdict(tmp_path, name, ff):
    text, verdict = NEAR_LIMIT[name]
    p = tmp_path / f"{name}.prog"
    p.write_text(text)
    opts = ["--feedforward"] if ff else []
    c = CliRunner().invoke(cli, ["check", str(p), *opts])
    r = CliRunner().invoke(cli, ["run", str(p), "--json", *opts])
    want = 0 if ff else verdict
    assert (c.exit_code, r.exit_code) == (want, want), c.output + r.output
    if want:
        # check names the statement and the size of the excursion; run reports the true one
        assert "error[E-limit]: predicted " in c.output, c.output
        assert " above the soft limit " in c.output or " below the soft limit " in c.output, c.output
        js = json.loads(r.stdout)
        assert js["ok"] is False and (js["soft_range"] or js["faults"]), js["verdict"]
        if js["soft_range"]:
            assert js["soft_range"][0]["excess"] > load_stage().limits.noise_margin_m


def test_prediction_is_close_to_the_run(tmp_path):
    """The predicted overshoot past the soft limit is the run's to within a few per cent
    (the loop's nonlinear terms and the noise are all that differ)."""
    p = tmp_path / "e.prog"
    p.write_text("move x=59.99mm\ndwell 100ms\n")
    c = json.loads(CliRunner().invoke(cli, ["check", str(p), "--json"]).stdout)
    r = json.loads(CliRunner().invoke(cli, ["run", str(p), "--json"]).stdout)
    [x] = r["soft_range"]
    assert x["quantity"] == "x" and x["line"] == 1 and x["past_hard"] is False
    # check's prediction failed, so it carries no predicted block: compare the message's figure
    msg = next(d["message"] for d in c["diagnostics"] if d["message"].startswith("predicted x"))
    predicted_um = float(msg.split(", ")[1].split(" µm")[0])
    assert predicted_um == pytest.approx(x["excess"] * 1e6, rel=0.05)


def test_a_stream_for_a_faster_stage_is_refused_on_this_one(tmp_path):
    fast = tmp_path / "fast.toml"
    fast.write_text("[limits]\nplanar_speed_mps = 0.06\n[limits.x]\nvel = 0.06\n[limits.y]\nvel = 0.06\n")
    p = tmp_path / "m.prog"
    p.write_text("move x=50mm\nmove x=0mm\n")
    s = tmp_path / "m.npz"
    assert CliRunner().invoke(cli, ["compile", str(p), "--stage", str(fast), "-o", str(s)]).exit_code == 0
    assert CliRunner().invoke(cli, ["check", str(s), "--stage", str(fast)]).exit_code == 0
    for cmd in ("check", "run"):
        r = CliRunner().invoke(cli, [cmd, str(s)])
        assert r.exit_code == 1, r.output
        assert "m.prog:1:1: error[E-limit]: planar speed 59.99" in r.output and "exceeds the limit 24.8 mm/s" in r.output


def test_check_json_gives_the_predicted_pose_and_current(tmp_path):
    p = tmp_path / "c.prog"
    p.write_text("move x=10mm\ndwell 100ms\n")
    js = json.loads(CliRunner().invoke(cli, ["check", str(p), "--json"]).stdout)
    pr = js["predicted"]
    assert pr["pose"]["x"]["min"] == pytest.approx(0.0, abs=1e-12)
    assert 0.010 < pr["pose"]["x"]["max"] < 0.0101  # the overshoot of the feedback-only loop
    assert pr["pose"]["z"]["min"] == pytest.approx(50e-6, abs=1e-9)
    assert 0.8 < pr["phase_current_A"] < load_stage().coils.max_current_A


def test_the_hard_range_lies_beyond_the_soft_one_with_the_margin(tmp_path):
    st = load_stage()
    m = st.limits.noise_margin_m
    for a, key in (("x", "x_range_m"), ("y", "y_range_m"), ("z", "vertical_range_m")):
        lo, hi = getattr(st.sensors, key)
        assert lo < st.limits.axis(a).min - m and st.limits.axis(a).max + m < hi
    bad = tmp_path / "b.toml"
    bad.write_text("[sensors]\nx_range_m = [-0.06, 0.06]\n")
    r = CliRunner().invoke(cli, ["check", "programs/step_x.prog", "--stage", str(bad)])
    assert r.exit_code == 2 and "must lie inside the hard range sensors.x_range_m" in r.output


def test_the_noise_margins_hold_the_standstill_noise_with_room():
    """The margins are 10 sigma of the true pose's motion at rest: its peaks over a few
    seconds stay under half of them (docs/model.md, 'Soft and hard limits')."""
    import numpy as np

    from maglevctl.sim.loop import Simulator

    st = load_stage()
    home = np.array(st.home.pose)
    res = Simulator(st).run(np.tile(home, (25_000, 1)))
    dev = np.abs(res.true[5_000:] - home).max(axis=0)
    m = st.limits
    assert np.all(dev[:3] < m.noise_margin_m / 2) and np.all(dev[3:] < m.noise_margin_rad / 2), dev
    assert np.all(dev[:3] > m.noise_margin_m / 20), dev  # and the margin is not far beyond the noise


@pytest.mark.slow
@pytest.mark.parametrize("ff", [False, True])
def test_the_predictions_poses_are_the_streams(ff):
    """LazySetpoints.poses (what the prediction samples: compiled line moves, dwells copied)
    gives the values, statements, lines and sites of the sampled stream, bit for bit."""
    import numpy as np

    from maglevctl.pipeline import build

    st = load_stage()
    for prog in ("programs/wafer.prog", "programs/circle.prog", "programs/helix.prog", "programs/sine.prog"):
        sp = build(prog, st, lazy=True).stream
        for a in (0, 777, len(sp) // 2, max(len(sp) - 3000, 0)):
            pos, acc, stmt, line, site = sp.poses(a, a + 20_000, with_acc=ff)
            c = sp.chunk(a, a + 20_000)
            assert np.array_equal(pos, c.pos) and np.array_equal(stmt, c.stmt), (prog, a)
            assert np.array_equal(line, c.line) and np.array_equal(site, c.site), (prog, a)
            assert not ff or np.array_equal(acc, c.acc)
