"""Plots that fit the program (issue 12): the panel set per program kind, the figures they
mark (checked against independent calculations), and the CLI's --plot options."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from maglevctl.cli import cli
from maglevctl.pipeline import build
from maglevctl.plots.figure import panel_names, plot_run
from maglevctl.plots.metrics import contour_error, minmax, step_response
from maglevctl.plots.parts import parts_of
from maglevctl.run import execute

PROGRAMS = {
    "steps": "dwell 20ms\nmove rel x=5um\ndwell 60ms\n",
    "moves": "move y=5mm\ndwell 20ms\nmove y=0mm\n",
    "circle": "circle center=(0mm,0mm) radius=1mm omega=2rad/s turns=0.3\n",
    "sine": "sine axis=y amplitude=1um freq=20Hz cycles=3\n",
    "helix": "helix center=(0mm,0mm) radius=200um turns=0.5 rise=5um omega=5rad/s\n",
    "sites": "grid cols=2 rows=1 pitch=1mm origin=(0mm,0mm) expose=10ms settle=5um\n",
    "rest": "dwell 300ms\n",
    "mixed": "circle center=(0mm,0mm) radius=1mm omega=2rad/s turns=0.3\n"
             "grid cols=2 rows=1 pitch=1mm origin=(0mm,0mm) expose=10ms settle=5um\n",
}
PANELS = {
    "steps": ["step x", "run error"],
    "moves": ["moves position", "moves velocity", "moves error", "power"],
    "circle": ["circle xy", "contour error"],
    "sine": ["sine position", "sine error"],
    "helix": ["helix xy", "helix z", "contour error", "run error"],
    "sites": ["wafer map", "worst site"],
    "rest": ["fft", "run error"],  # nothing moves: the noise at rest and its spectrum
    "mixed": ["circle xy", "contour error", "wafer map", "worst site"],
}


def _run(tmp_path, stage, text, name="p.prog"):
    p = tmp_path / name
    p.write_text(text)
    return execute(stage, build(p, stage).stream, seed=1, trace_points=500_000)


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(PROGRAMS))
def test_the_panels_follow_what_the_program_does(tmp_path, stage, kind):
    r = _run(tmp_path, stage, PROGRAMS[kind])
    assert panel_names(r, stage) == PANELS[kind]
    plot_run(r, tmp_path / "p.png", stage=stage)
    assert (tmp_path / "p.png").stat().st_size > 20_000


def test_a_pattern_leaves_out_its_approach_and_the_moves_around_it(tmp_path, stage):
    r = _run(tmp_path, stage, "move z=10um\n" + PROGRAMS["circle"] + "move x=0mm y=0mm\n")
    (part,) = parts_of(r.statements, r.trace)
    assert part.kind == "circle"
    tr = r.trace
    assert not tr["approach"][part.mask].any() and tr["approach"].any()
    # the approach and the return move are the largest errors of the run; the part has neither
    planar = np.hypot(tr["err"][:, 0], tr["err"][:, 1])
    assert planar[part.mask].max() < planar.max()
    assert set(tr["stmt"][part.mask]) == {1}
    from maglevctl.plots.paths import contour, largest, steady_from

    err, _ = contour(r, part.mask)
    s0 = steady_from(err)
    i = largest(err, s0)
    t = tr["t"][part.mask]
    assert s0 > 0 and t[i] > t[s0 - 1] > tr["t"][tr["approach"]].max()  # the inset is past the approach's tail
    assert err[i] < err[:s0].max()  # the tail of the approach, left out, is larger


def test_step_response_of_a_first_order_lag_matches_its_formulas():
    """y = 1 - exp(-t/tau): 10-90 % rise tau ln 9, inside 2 % from tau ln 50."""
    tau, T = 0.01, 2e-4
    t = np.arange(0, 0.2, T)
    ref = np.where(t >= 0.02, 1e-6, 0.0)
    act = np.where(t >= 0.02, 1e-6 * (1 - np.exp(-(t - 0.02) / tau)), 0.0)
    s = step_response(t, ref, act, 0.02, t[-1])
    assert s.size == pytest.approx(1e-6)
    assert s.rise_s == pytest.approx(tau * np.log(9), rel=0.01)
    assert s.settle_s == pytest.approx(tau * np.log(50), rel=0.1)
    assert s.overshoot == 0.0


def test_contour_error_of_a_circle_is_the_radius_difference():
    a = np.linspace(0, 2 * np.pi, 20_000)
    path = np.c_[np.cos(a), np.sin(a)] * 5e-3
    b = np.random.default_rng(1).uniform(0, 2 * np.pi, 500)
    dr = np.random.default_rng(2).normal(0, 50e-9, 500)
    pts = np.c_[np.cos(b), np.sin(b)] * (5e-3 + dr)[:, None]
    d, near = contour_error(path, pts)
    chord = 5e-3 * (1 - np.cos(np.pi / 20_000))  # a chord lies this far inside the arc at most
    assert np.allclose(d, np.abs(dr), atol=chord + 1e-12)
    assert np.allclose(np.hypot(*near.T), 5e-3, atol=chord + 1e-12)


@pytest.mark.slow
@given(st.integers(10_000, 60_000), st.integers(0, 9_999), st.floats(1.0, 1e6))
def test_min_max_decimation_keeps_a_one_sample_peak(n, at, peak):
    y = np.sin(np.arange(n) * 0.01)
    y[at] = peak
    y[(at + n // 2) % n] = -peak
    x, d = minmax(np.arange(n) * 2e-4, y, 500)
    assert len(x) == len(d) <= 1000
    assert d.max() == peak and d.min() == -peak


@pytest.mark.parametrize("top_nm", [3.0, 40.0, 5e4])
def test_error_axes_keep_their_ticks(top_nm):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maglevctl.plots.axes import error_axis

    fig, ax = plt.subplots()
    ax.plot([0, 1], [-top_nm, top_nm])
    error_axis(ax, top_nm)
    lo, hi = ax.get_ylim()
    ticks = [v for v in ax.get_yticks() if lo <= v <= hi]
    assert len(ticks) >= 3, ticks
    plt.close(fig)


def test_the_star_stays_within_the_stage_travel(tmp_path, stage):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maglevctl.plots.axes import xy_limits

    fig, ax = plt.subplots()
    x = np.array([-59e-3, 59.9e-3])
    xy_limits(ax, x, np.array([-1e-3, 1e-3]), 1e3, travel=((-0.06, 0.06), (-0.06, 0.06)))
    assert -75 < ax.get_xlim()[0] and ax.get_xlim()[1] < 75
    plt.close(fig)


@pytest.mark.slow
def test_run_check_and_compile_plot_exit_codes(tmp_path):
    p = tmp_path / "s.prog"
    p.write_text(PROGRAMS["steps"])
    runner = CliRunner()
    r = runner.invoke(cli, ["run", str(p), "--plot", str(tmp_path / "r.png"), "--ideal"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "r.png").stat().st_size > 20_000
    r = runner.invoke(cli, ["check", str(p), "--plot", str(tmp_path / "c.svg")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "c.svg").read_text().startswith("<?xml")
    r = runner.invoke(cli, ["compile", str(p), "-o", str(tmp_path / "s.npz"), "--plot", str(tmp_path / "k.png")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "k.png").exists() and (tmp_path / "s.npz").exists()
    r = runner.invoke(cli, ["check", str(tmp_path / "s.npz"), "--plot", str(tmp_path / "n.png")])  # a stream too
    assert r.exit_code == 0, r.output
    assert (tmp_path / "n.png").stat().st_size > 20_000
    for cmd in (["check", str(p)], ["run", str(p)], ["compile", str(p), "-o", str(tmp_path / "x.npz")]):
        r = runner.invoke(cli, cmd + ["--plot", str(tmp_path / "p.txt")])
        assert r.exit_code == 2 and "must end in .png or .svg or .pdf" in r.output
    r = runner.invoke(cli, ["run", str(p), "--html", str(tmp_path / "r.htm")])
    assert r.exit_code == 2 and "must end in .html" in r.output


@pytest.mark.slow
def test_check_plot_draws_a_program_that_breaks_a_limit(tmp_path):
    """The preview is drawn when the trajectory check fails (that is when it is most
    wanted), exit 1; a program that does not compile has nothing to draw: exit 1, no file."""
    p = tmp_path / "tilt.prog"
    p.write_text("move z=90um\nmove theta=0.4mrad\n")  # sensor C leaves its range: seen only by the check
    r = CliRunner().invoke(cli, ["check", str(p), "--plot", str(tmp_path / "c.png")])
    assert r.exit_code == 1 and "E-limit" in r.output
    assert (tmp_path / "c.png").stat().st_size > 20_000
    p.write_text("move x=70mm\n")
    r = CliRunner().invoke(cli, ["check", str(p), "--plot", str(tmp_path / "d.png")])
    assert r.exit_code == 1 and "E-range" in r.output
    assert not (tmp_path / "d.png").exists()


def test_preview_limits_are_the_ones_in_force(stage, tmp_path):
    from maglevctl.plots.preview import profiles

    p = tmp_path / "l.prog"
    p.write_text("move x=1mm\nlimits accel=0.1m/s^2\nmove x=0mm\n")
    b = build(p, stage)
    prof = profiles(b.trajectory, b.stream)
    first = prof["t"] < b.trajectory.starts_s[1]
    assert np.allclose(prof["acc_limit"][first, 0], stage.limits.x.acc)
    assert np.allclose(prof["acc_limit"][~first, 0], 0.1)
    assert prof["acc"][~first, 0].max() <= 0.1 * (1 + 1e-9) and prof["acc"][first, 0].max() > 0.1
