"""`maglevctl run` (issue 4): hover power, determinism, paper programs, feedforward, faults."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.diagnostics import DiagnosticError
from maglevctl.physics.hover import hover
from maglevctl.pipeline import build
from maglevctl.run import execute, to_json, to_text
from maglevctl.physics.feedforward import aligned_feedforward

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"


def write(tmp_path, text, name="p.prog"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def hover_1s(tmp_path_factory):
    return write(tmp_path_factory.mktemp("hover"), "dwell 1s\n")


def test_hover_power_matches_model_hover_figure(stage, hover_1s):
    sp = build(hover_1s, stage).setpoints
    h = hover(stage)
    ideal = to_json(execute(stage, sp, ideal=True))
    assert ideal["power"]["w_per_n"] == pytest.approx(h.w_per_n, rel=1e-4)
    assert ideal["power"]["mean_W"] == pytest.approx(h.power_W, rel=1e-4)
    for m in "ABC":
        assert ideal["power"]["per_motor"][m]["mean_W"] == pytest.approx(h.per_motor("motor_power_W")[m], rel=1e-4)
    noisy = to_json(execute(stage, sp, seed=3))
    # noise and DAC quantisation only dither the currents around the hover values
    assert noisy["power"]["w_per_n"] == pytest.approx(h.w_per_n, rel=2e-3)
    assert noisy["power"]["energy_J"] == pytest.approx(noisy["power"]["mean_W"] * noisy["duration_s"], rel=1e-3)


def _same_to_rounding(a, b, path=""):
    """Equal structure, equal ints, strings and None; floats equal to 1e-12 relative (sums
    taken over different chunk boundaries round differently)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _same_to_rounding(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (u, v) in enumerate(zip(a, b)):
            _same_to_rounding(u, v, f"{path}[{i}]")
    elif isinstance(a, float) and not isinstance(b, bool):
        assert a == pytest.approx(b, rel=1e-12, abs=0, nan_ok=True), path
    else:
        assert a == b, path


def test_same_seed_same_report_and_chunking_invariant(stage, hover_1s):
    sp = build(PROGRAMS / "step_x.prog", stage).setpoints
    assert len(sp) > 3 * 97  # so the second run really is chunked
    a = to_json(execute(stage, sp, seed=7))
    a2 = to_json(execute(stage, sp, seed=7))
    b = to_json(execute(stage, sp, seed=7, chunk_samples=97))
    c = to_json(execute(stage, sp, seed=8))
    assert json.dumps(a, default=float) == json.dumps(a2, default=float)  # same seed: the same report
    _same_to_rounding(a, b)  # the simulation is chunk-invariant; only float sums round differently
    assert a["tracking"]["x"]["rms_m"] != c["tracking"]["x"]["rms_m"]


@pytest.mark.slow
@pytest.mark.parametrize("feedforward", [False, True])
def test_overlapped_loop_gives_the_serial_report(stage, feedforward):
    """threads=True runs the loop on chunk k while chunk k - 1 is reduced and k + 1's noise
    is drawn; the report must be the serial one exactly, sites and faults included."""
    sp = build(PROGRAMS / "wafer.prog", stage).setpoints.chunk(0, 60_000)
    kw = dict(seed=11, feedforward=feedforward, chunk_samples=7_001)
    serial = execute(stage, sp, threads=False, **kw)
    overlapped = execute(stage, sp, threads=True, **kw)
    assert json.dumps(to_json(serial), default=float) == json.dumps(to_json(overlapped), default=float)
    assert len(serial.sites) > 0 and serial.n_run > len(sp)  # the plan plus the waits for in-position
    for k in serial.trace:
        assert np.array_equal(serial.trace[k], overlapped.trace[k]), k


def _arc_error(stage, name):
    """Actual - setpoint on the constant-speed middle of a paper program's arc.

    The arc starts and ends at rest; its first and last second (the tangential ramps and
    the loop forgetting the approach move) are left out.
    """
    b = build(PROGRAMS / name, stage)
    traj, sp = b.trajectory, b.setpoints
    from maglevctl.sim import simulate

    res = simulate(stage, sp.pos, seed=0)
    seg = traj.segment_index(sp.t)
    kinds = np.array([s.kind for s in traj.segments])[seg]
    arc = np.flatnonzero(kinds == "arc")
    assert len(arc) > 20000
    arc = arc[5000:-5000]
    return res.true[arc] - sp.pos[arc]


@pytest.mark.parametrize("name, radius_m, omega", [("circle.prog", 5e-3, 0.5), ("helix.prog", 500e-6, 2.3)])
def test_paper_paths_track_as_the_loop_sensitivity_predicts(stage, name, radius_m, omega):
    # On the arc's constant-speed middle x and y are sinusoids of amplitude r at omega. The
    # 5 kHz loop (ZOH plant, controller, one-sample delay) leaves |S(j omega)| r of it as
    # error, r |S| / sqrt(2) rms, with 10 nm of sensor noise on top of that.
    from maglevctl.physics.loops import discrete_response

    L = discrete_response(stage, "x", np.array([omega]))[0]
    predicted_rms = radius_m * abs(1.0 / (1.0 + L)) / np.sqrt(2.0)
    e = _arc_error(stage, name)
    rms = np.sqrt(np.mean(e[:, :2] ** 2, axis=0))
    noise = 15e-9
    assert np.all(rms > 0.7 * predicted_rms), (rms, predicted_rms)
    assert np.all(rms < 1.3 * predicted_rms + noise), (rms, predicted_rms)


def test_feedforward_reduces_backforth_error(stage):
    sp = build(PROGRAMS / "backforth.prog", stage).setpoints
    fb = to_json(execute(stage, sp, ideal=True))
    ff = to_json(execute(stage, sp, ideal=True, feedforward=True))
    assert fb["tracking"]["y"]["max_m"] > 10e-6  # feedback alone lags ~a/wc^2 behind the moves
    assert ff["tracking"]["y"]["max_m"] < 0.05 * fb["tracking"]["y"]["max_m"]
    assert ff["tracking"]["y"]["rms_m"] < 0.05 * fb["tracking"]["y"]["rms_m"]


def test_aligned_feedforward_is_exact_for_linear_acceleration():
    a = np.outer(np.arange(10.0), np.ones(6))
    f = aligned_feedforward(a, 1)
    assert f[:8, 0] == pytest.approx(np.arange(8) + 1.5)


def test_stream_past_travel_is_refused_before_it_runs(tmp_path, stage):
    """A stream is checked against the stage it runs on (issue 11): one that leaves the soft
    range does not run (the simulator's fault past the hard range: test_sim_faults.py)."""
    T = stage.sample_period_s
    n = int(4.0 / T)
    t = np.arange(n) * T
    pos = np.tile(np.array(stage.home.pose), (n, 1))
    pos[:, 0] = np.minimum(t * 0.02, 0.07)  # 20 mm/s towards x = 70 mm
    p = tmp_path / "far.npz"
    np.savez(p, t=t, pos=pos, vel=np.zeros_like(pos), acc=np.zeros_like(pos), jerk=np.zeros_like(pos),
             line=np.ones(n, dtype=np.int32))
    r = CliRunner().invoke(cli, ["run", str(p), "--json", "--ideal"])
    assert r.exit_code == 1, r.output
    j = json.loads(r.stdout)
    assert j["ok"] is False and j["ran"] is False
    assert [d["code"] for d in j["diagnostics"]] == ["E-limit"]
    assert j["diagnostics"][0]["message"] == "x travel reaches 70 mm, above the limit 60 mm of [-60 mm, 60 mm]"


def test_overlapped_loop_stops_at_the_same_fault(tmp_path, stage):
    from maglevctl.pipeline import load_stream

    T = stage.sample_period_s
    n = int(4.0 / T)
    t = np.arange(n) * T
    pos = np.tile(np.array(stage.home.pose), (n, 1))
    pos[:, 0] = np.minimum(t * 0.02, 0.07)
    p = tmp_path / "far.npz"
    np.savez(p, t=t, pos=pos, vel=np.zeros_like(pos), acc=np.zeros_like(pos), jerk=np.zeros_like(pos),
             line=np.ones(n, dtype=np.int32))
    sp = load_stream(p, stage)
    serial = to_json(execute(stage, sp, seed=2, threads=False, chunk_samples=4_000))
    overlapped = to_json(execute(stage, sp, seed=2, threads=True, chunk_samples=4_000))
    assert serial["faults"] and serial == overlapped


def test_run_refuses_a_violating_program(tmp_path):
    p = write(tmp_path, "move x=10mm\nmove x=70mm\n")
    r = CliRunner().invoke(cli, ["run", str(p)])
    assert r.exit_code == 1
    assert f"{p}:2:" in r.output and "error" in r.output
    assert "Tracking error" not in r.output


def test_bad_stream_is_an_error_not_a_traceback(tmp_path):
    p = tmp_path / "bad.npz"
    np.savez(p, t=np.arange(10) * 1e-3, pos=np.zeros((10, 6)))
    r = CliRunner().invoke(cli, ["run", str(p)])
    assert r.exit_code == 1
    assert "5000 Hz" in r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)


@pytest.mark.parametrize("kind, needle", [("text", "not an .npz archive of arrays"),
                                           ("objects", "holds object arrays")])
def test_a_file_that_is_no_stream_says_what_it_is_not(tmp_path, kind, needle):
    p = tmp_path / "x.npz"
    if kind == "text":
        p.write_text("junk\n")  # np.load alone calls this "pickled (object) data"
    else:
        np.savez(p, t=np.arange(3) * 2e-4, pos=np.array([object()] * 3))
    r = CliRunner().invoke(cli, ["run", str(p)])
    assert r.exit_code == 1 and needle in r.stderr and "pickle" not in r.stderr, r.output


@pytest.mark.slow
def test_sites_report_and_outputs(tmp_path, stage):
    p = write(tmp_path, "grid cols=3 rows=2 pitch=2mm origin=(-2mm,-1mm) order=serpentine expose=150ms\n")
    png, npz = tmp_path / "r.png", tmp_path / "r.npz"
    r = CliRunner().invoke(cli, ["run", str(p), "--json", "--plot", str(png), "--save", str(npz), "--save-every", "10",
                                 "--settle", "200nm"])
    assert r.exit_code == 0, r.output
    j = json.loads(r.output)
    assert [s["index"] for s in j["sites"]] == list(range(6))
    xy = [(round(s["x_m"] * 1e3, 6), round(s["y_m"] * 1e3, 6)) for s in j["sites"]]
    assert xy == [(-2, -1), (0, -1), (2, -1), (2, 1), (0, 1), (-2, 1)]
    keys = {"index", "x_m", "y_m", "move_s", "settle_s", "expose_start_s", "expose_s", "status", "ma", "msd"}
    t_end = 0.0
    for s in j["sites"]:
        assert keys <= set(s) and s["status"] == "exposed" and s["expose_s"] == 0.15
        assert set(s["ma"]) == set(s["msd"]) == {"x", "y", "z", "theta", "psi", "phi"}
        # the exposure starts when the site has settled, after its move, and the next site after it
        assert s["expose_start_s"] == pytest.approx(t_end + s["move_s"] + s["settle_s"], abs=1e-9)
        t_end = s["expose_start_s"] + s["expose_s"]
    ex = j["exposure"]
    assert {"sites", "exposed", "out_of_spec", "timed_out", "wafer_time_s", "sites_per_hour", "wafers_per_hour"} <= set(ex)
    assert (ex["sites"], ex["exposed"], ex["out_of_spec"], ex["timed_out"]) == (6, 6, 0, 0)
    assert ex["wafer_time_s"] == pytest.approx(ex["move_s"] + ex["settle_s"] + ex["expose_s"])
    assert ex["wafer_time_s"] == pytest.approx(t_end, abs=1e-9)  # the sites run back to back from t = 0
    assert ex["sites_per_hour"] == pytest.approx(6 * 3600 / ex["wafer_time_s"])
    assert ex["wafers_per_hour"] == pytest.approx(3600 / ex["wafer_time_s"])
    assert j["settle_window_m"] == pytest.approx(200e-9)
    assert png.stat().st_size > 10_000
    with np.load(npz) as z:
        assert z["true"].shape == (len(range(0, j["samples"], 10)), 6)
        assert z["phase_currents"].shape[1] == 9


def test_text_report_names_lines(tmp_path):
    p = write(tmp_path, "move x=1mm\ndwell 100ms\n")
    r = CliRunner().invoke(cli, ["run", str(p), "--seed", "1"])
    assert r.exit_code == 0, r.output
    assert "move x=1mm" in r.output and "dwell 100ms" in r.output
    assert "W/N" in r.output


def test_compiled_stream_runs_like_the_program(tmp_path):
    p = write(tmp_path, "move x=2mm\ndwell 100ms\nsite x=0mm y=1mm dwell=100ms settle=20nm\n")
    npz = tmp_path / "p.npz"
    r = CliRunner().invoke(cli, ["compile", str(p), "-o", str(npz)])
    assert r.exit_code == 0, r.output
    a = json.loads(CliRunner().invoke(cli, ["run", str(p), "--json", "--seed", "2"]).stdout)
    b = json.loads(CliRunner().invoke(cli, ["run", str(npz), "--json", "--seed", "2"]).stdout)
    assert [s["text"] for s in b["statements"]] == ["move x=2mm", "dwell 100ms", "site x=0mm y=1mm dwell=100ms settle=20nm"]
    assert b["tracking"] == a["tracking"] and b["power"] == a["power"] and b["sites"] == a["sites"]
    assert a["sites"][0]["window_m"] == pytest.approx(20e-9)  # the site's own settle= travels in the .npz


@pytest.mark.slow
@pytest.mark.parametrize("prog", sorted(p.name for p in PROGRAMS.glob("*.prog")))
def test_every_shipped_program_runs_without_a_fault(prog):
    r = CliRunner().invoke(cli, ["run", str(PROGRAMS / prog), "--json"])
    assert r.exit_code == 0, r.output[-2000:]
    assert json.loads(r.stdout)["faults"] == []


def test_pattern_approach_is_reported_apart(stage):
    b = build(PROGRAMS / "circle.prog", stage)
    j = to_json(execute(stage, b.stream, ideal=True))
    row = next(s for s in j["statements"] if s["text"].startswith("circle"))
    assert "approach" in row
    total = sum(s["duration_s"] + s.get("approach", {}).get("duration_s", 0.0) for s in j["statements"])
    # rows count one 200 us period per sample; the program's duration ends at the last sample
    assert total == pytest.approx(j["simulated_s"], abs=1e-9)
    assert total == pytest.approx(j["duration_s"] + 2e-4, abs=1e-9)
    # the 5 mm approach at 0.5 m/s^2 lags tens of um; the circle itself far less
    assert row["approach"]["tracking"]["x"]["max_m"] > 10e-6
    assert row["tracking"]["y"]["rms_m"] < 0.1 * row["approach"]["tracking"]["x"]["rms_m"]


def test_feedforward_alignment_and_what_limits_it(stage):
    # aligning the feedforward with the delay and hold beats applying a[k] at k; what is left
    # comes from the commutation angle (docs/model.md): the linear model, which has none,
    # follows to nanometres
    from maglevctl.sim import simulate

    sp = build(PROGRAMS / "backforth.prog", stage).setpoints
    d = stage.controllers.computation_delay_samples
    aligned = aligned_feedforward(sp.acc, d)
    e_plain = np.abs(simulate(stage, sp.pos, ref_acc=sp.acc, ideal=True, feedforward=True).true - sp.pos)[:, 1].max()
    e_aligned = np.abs(simulate(stage, sp.pos, ref_acc=aligned, ideal=True, feedforward=True).true - sp.pos)[:, 1].max()
    e_linear = np.abs(simulate(stage, sp.pos, ref_acc=aligned, linear=True, feedforward=True).true - sp.pos)[:, 1].max()
    assert e_aligned < 0.7 * e_plain
    assert e_linear < 10e-9 < e_aligned


@pytest.mark.slow
def test_a_statements_settle_window_times_its_own_sites(tmp_path, stage):
    """site ... settle= sets that site's window; the others use --settle (QA: settle= was ignored)."""
    p = write(tmp_path, "site x=5mm y=0mm dwell=800ms settle=5um\n"
                        "site x=0mm y=0mm dwell=800ms settle=1nm\n"
                        "site x=2mm y=0mm dwell=800ms\n")
    r = CliRunner().invoke(cli, ["run", str(p), "--json", "--seed", "1"])
    assert r.exit_code == 1, r.output  # the 1 nm site never gets in position: a timeout
    sites = json.loads(r.stdout)["sites"]
    assert [s["window_m"] for s in sites] == pytest.approx([5e-6, 1e-9, 50e-9])
    assert sites[1]["settle_s"] is None and sites[1]["status"] == "timeout"  # 1 nm is far inside the noise
    # the same site timed against 5 um by --settle settles at the same instant as with settle=5um
    wide = json.loads(CliRunner().invoke(cli, ["run", str(p), "--json", "--seed", "1", "--settle", "5um"]).stdout)["sites"]
    assert sites[0]["settle_s"] == wide[0]["settle_s"] < wide[2]["settle_s"] + 0.2
    assert sites[2]["settle_s"] > wide[2]["settle_s"]  # 50 nm takes longer than 5 um
    text = CliRunner().invoke(cli, ["run", str(p), "--seed", "1"]).stdout
    assert "inside ±50 nm (settle= of line 1: ±5000 nm; line 2: ±1 nm)" in text
    assert text.splitlines()[0].endswith("2 of 3 sites exposed in spec; 1 timed out, nothing exposed there (sites 1)")


def test_run_duration_is_the_programs_as_check_says(tmp_path):
    p = write(tmp_path, "dwell 1s\n")
    run = json.loads(CliRunner().invoke(cli, ["run", str(p), "--json", "--ideal"]).stdout)
    check = json.loads(CliRunner().invoke(cli, ["check", str(p), "--json"]).stdout)
    assert run["duration_s"] == pytest.approx(check["duration_s"], abs=1e-12)
    assert run["simulated_s"] == pytest.approx(run["duration_s"] + 2e-4)  # one period per sample


@pytest.mark.slow
def test_zoom_keeps_the_full_rate_error_vector_and_short_rests_give_no_spectrum(tmp_path, stage):
    import warnings

    from maglevctl.plots.figure import plot_run
    from maglevctl.run.analysis import standstill_noise

    sp = build(PROGRAMS / "backforth.prog", stage).stream
    r = execute(stage, sp, seed=0)
    z = r.zoom
    d = z.true[z.k] - z.ref[z.k]
    # the vector drawn is the sample of largest planar error, at full rate
    assert float(np.hypot(*d)) == pytest.approx(z.emax, rel=1e-12)
    assert z.emax >= float(np.hypot(r.trace["err"][:, 0], r.trace["err"][:, 1]).max())
    assert len(z.ref) > 100  # not the few decimated points of the trace
    # its longest rest is a 50 ms dwell: its second half is settling, not noise
    assert standstill_noise(r) is None and "Standstill noise" not in to_text(r)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plot_run(r, tmp_path / "bf.png")
    assert not [w for w in caught if "limits" in str(w.message)], [str(w.message) for w in caught]
    assert (tmp_path / "bf.png").stat().st_size > 50_000


def test_progress_bar_appears_only_after_a_second(monkeypatch, capsys):
    from maglevctl.cli import run_cmd

    now = [100.0]
    monkeypatch.setattr(run_cmd.time, "perf_counter", lambda: now[0])
    show = run_cmd._progress_bar(1000)
    now[0] += 0.5
    show(500, 1000)
    assert capsys.readouterr().err == ""  # under a second: nothing drawn
    now[0] += 0.7
    show(800, 1000)
    err = capsys.readouterr().err
    assert "80.0 %" in err and "1.2 s" in err
    show(1000, 1000, finished=True)
    assert capsys.readouterr().err.endswith("100.0 %    1.2 s\n")
    quick = run_cmd._progress_bar(10)
    quick(10, 10, finished=True)  # a run done within the second leaves no trace, not even a newline
    assert capsys.readouterr().err == ""


def test_stream_with_an_incomplete_exposure_table_is_refused(tmp_path, stage):
    T = stage.sample_period_s
    n = 100
    pos = np.tile(np.array(stage.home.pose), (n, 1))
    p = tmp_path / "s.npz"
    np.savez(p, t=np.arange(n) * T, pos=pos, exposure_site=np.array([0]), exposure_sample=np.array([3]))
    r = CliRunner().invoke(cli, ["run", str(p)])
    assert r.exit_code == 1 and "the exposure table is incomplete: missing exposure_stmt" in r.output


def test_durations_are_period_counts_over_the_rate(tmp_path):
    """3500 periods print as 0.7 s (not 3500 * 0.0002 = 0.7000000000000001), and the site
    totals are summed as counts."""
    p = write(tmp_path, "site x=1mm y=0mm expose=700ms\nsite x=2mm y=0mm expose=700ms\ndwell 300ms\n")
    j = json.loads(CliRunner().invoke(cli, ["run", str(p), "--json", "--ideal"]).stdout)
    assert [s["expose_s"] for s in j["sites"]] == [0.7, 0.7]
    assert j["exposure"]["expose_s"] == 1.4
    assert j["statements"][-1]["duration_s"] == 0.3002  # with the last sample's period (rows add up to duration + T)
    n_move = [round(s["move_s"] * 5000) for s in j["sites"]]
    assert j["exposure"]["move_s"] == sum(n_move) / 5000


def test_standstill_noise_after_a_long_move_is_the_noise_not_the_tail(tmp_path, stage):
    """The 700 ms dwell after a 10 mm step still settles (a 150 nm rms tail in its second
    half); with the trend removed its noise figure is that of a rest of seconds."""
    from maglevctl.run.analysis import standstill_noise

    def noise(text):
        return standstill_noise(execute(stage, build(write(tmp_path, text), stage).stream, seed=5))

    short = noise("limits accel=0.4m/s^2 jerk=15m/s^3\nmove x=10mm\ndwell 700ms\n")
    rest = noise("dwell 5s\n")
    assert short["trend_rms"]["x"] > 50e-9  # the tail is there, and removed
    assert rest["trend_rms"]["x"] < 2e-9
    for a in ("x", "y", "z"):
        assert short["measured_rms"][a] == pytest.approx(rest["measured_rms"][a], rel=0.25), a
    # the paper's 10 nm rms (Fig. 10): the model's sensor noise gives about 11-14 nm
    assert 8e-9 < rest["measured_rms"]["x"] < 16e-9


def _exposure_table(**over):
    """A one-site exposure table, as compile writes it, with ``over`` replacing columns."""
    from maglevctl.plan.exposure import Exposure, table

    e = dict(site=0, stmt=0, sample=10, n_expose=50, fixed=False, n_hold=5, n_timeout=100, window_xy_m=float("nan"),
             window_z_m=float("inf"), spec_ma=(float("inf"),) * 6, spec_msd=(float("inf"),) * 6,
             dose_Jm2=float("nan"), focus_m=0.0, x_m=0.0, y_m=0.0)
    cols = table([Exposure(**e)])
    for k, v in over.items():
        cols[f"exposure_{k}"] = np.array([v])
    return cols


SHORT_PLANT = """# a machine whose sensors lose the platen sooner than the nominal stage believes
[sensors]
x_range_m = [-0.0405, 0.0405]
vertical_range_m = [40e-6, 60e-6]
[limits.x]
min = -0.04
max = 0.04
[limits.z]
min = 45e-6
max = 55e-6
"""


def _short_plant(tmp_path):
    """A --plant whose hard ranges are inside the nominal stage's soft ones: streams that pass
    the check on the stage fault on it (the fault path of run, since streams are checked)."""
    p = tmp_path / "short.toml"
    p.write_text(SHORT_PLANT)
    return str(p)


def _bad_stream(tmp_path, stage, **over):
    T = stage.sample_period_s
    n = 200
    arrays = {"t": np.arange(n) * T, "pos": np.tile(np.array(stage.home.pose), (n, 1)),
              "line": np.ones(n, np.int32), "stmt": np.zeros(n, np.int32), "site": np.full(n, -1, np.int32)}
    arrays.update(over)
    p = tmp_path / "bad.npz"
    np.savez(p, **arrays)
    return p


@pytest.mark.slow
@pytest.mark.parametrize("over, message", [
    (dict(line=np.arange(10)), "line must have one value per sample"),
    (dict(stmt=np.full(200, 2**31 - 1)), "stmt must lie in [-1, 199]"),
    (dict(stmt=np.full(200, -7)), "stmt must lie in [-1, 199]"),
    (dict(iteration=np.full(200, 2**20 - 1)), "iteration must lie in [-1, 1048574]"),
    (dict(site=np.full(200, 2**30)), "site must lie in [-1, 199]"),
    (dict(site=np.array(["a"] * 200)), "site must hold whole numbers"),
    (dict(approach=np.zeros(3, bool)), "approach must be one flag per sample"),
    (dict(t=np.where(np.arange(200) == 10, np.nan, np.arange(200) * 2e-4)), "t holds NaN or infinite values"),
    (dict(t=np.array(["x"] * 200)), "t must hold real numbers"),
    (dict(pos=np.tile(np.array([0, 0, 5e-5, 0, 0, 0], complex), (200, 1))), "pos must hold real numbers"),
    (dict(t=np.arange(200) * 1.0), "t must step by 0.0002 s, but steps by 1 s after sample 0"),
    (dict(site=np.zeros(200, np.int32), **_exposure_table(site=2**31 - 1)), "exposure_site must name sites of the stream"),
    (dict(site=np.zeros(200, np.int32), **_exposure_table(sample=500)), "exposure_sample must lie inside the stream"),
    (dict(site=np.zeros(200, np.int32), **_exposure_table(n_timeout=2)), "its timeout at least the hold"),
    (dict(site=np.zeros(200, np.int32), **_exposure_table(window_xy_m=-1.0)), "exposure windows must be positive"),
    (dict(site=np.zeros(200, np.int32), **_exposure_table(n_expose=250)), "exposure_n_expose must be at least 1"),
])
def test_malformed_stream_columns_are_refused(tmp_path, stage, over, message):
    """Every per-sample column of a hand-made stream is checked: no traceback, no run on
    garbage, no huge allocation from one bad index."""
    r = CliRunner().invoke(cli, ["run", str(_bad_stream(tmp_path, stage, **over))])
    assert r.exit_code == 1, r.output
    assert message in r.output, r.output
    assert isinstance(r.exception, SystemExit)  # a clean exit, not an exception


@pytest.mark.parametrize("args, message", [
    (["--plot", "x"], "'x' must end in .png or .svg or .pdf"),
    (["--plot", ""], "the path is empty"),
    (["--save", "s.txt"], "'s.txt' must end in .npz"),
    (["--save-every", "3"], "only applies with --save"),
])
def test_output_options_are_checked_before_the_run(tmp_path, args, message):
    p = write(tmp_path, "move x=1mm\n")
    r = CliRunner().invoke(cli, ["run", str(p), *args])
    assert r.exit_code == 2 and message in r.output, r.output
    assert "Tracking error" not in r.output


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_unwritable_output_folder_is_a_usage_error_even_for_root(tmp_path):
    """os.access says yes to root on /proc; a probe file says no."""
    p = write(tmp_path, "move x=1mm\n")
    for cmd in (["run", str(p), "--save", "/proc/maglevctl.npz"], ["compile", str(p), "-o", "/proc/maglevctl.npz"]):
        r = CliRunner().invoke(cli, cmd)
        assert r.exit_code == 2 and "cannot write '/proc/maglevctl.npz'" in r.output, (cmd, r.output)


@pytest.mark.slow
def test_plot_formats_and_upper_case_stream_suffix(tmp_path):
    p = write(tmp_path, "move x=1mm\ndwell 50ms\n")
    npz = tmp_path / "P.NPZ"
    assert CliRunner().invoke(cli, ["compile", str(p), "-o", str(npz)]).exit_code == 0
    r = CliRunner().invoke(cli, ["run", str(npz), "--plot", str(tmp_path / "r.svg")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "r.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")


@pytest.mark.slow
def test_plot_of_a_run_that_faults_at_once(tmp_path, stage):
    """A stream that starts outside the travel runs no sample: the plot says so and names the fault."""
    p = _bad_stream(tmp_path, stage, pos=np.tile(np.array([0.05, 0, 5e-5, 0, 0, 0]), (200, 1)))
    png = tmp_path / "f.png"
    r = CliRunner().invoke(cli, ["run", str(p), "--plot", str(png), "--plant", _short_plant(tmp_path)])
    assert r.exit_code == 1 and "travel fault" in r.output, r.output
    assert png.stat().st_size > 5_000


def test_vertical_range_fault_names_the_sensor_not_z(tmp_path, stage):
    """Tilting about x at constant z drives one vertical sensor out of its range while z stays
    at 50 um: the text names that sensor's reading."""
    n = 20_000
    pos = np.tile(np.array(stage.home.pose), (n, 1))
    pos[:, 3] = np.linspace(0.0, 0.4e-3, n)
    p = _bad_stream(tmp_path, stage, t=np.arange(n) * stage.sample_period_s, pos=pos, line=np.full(n, 4, np.int32),
                    stmt=np.zeros(n, np.int32), site=np.full(n, -1, np.int32))
    r = CliRunner().invoke(cli, ["run", str(p), "--plant", _short_plant(tmp_path)])
    assert r.exit_code == 1, r.output
    assert "vertical_range fault, the vertical sensor at motor" in r.output and "reads 60.0" in r.output


def test_settle_option_must_be_finite(tmp_path):
    r = CliRunner().invoke(cli, ["run", str(write(tmp_path, "move x=1mm\n")), "--settle", "1e999m"])
    assert r.exit_code == 2 and "1e999m is not a finite length" in r.output


def test_sites_without_an_exposure_are_only_visited(tmp_path):
    """Sites that ask for no exposure have no settle, MA or MSD (no MA from the program's last
    sample, which read 33 um once): they are 'visited', and the run is ok."""
    p = write(tmp_path, "grid cols=3 rows=1 pitch=1mm origin=(1mm,0mm)\nsite x=0mm y=0mm\n")
    r = CliRunner().invoke(cli, ["run", str(p), "--json"])
    j = json.loads(r.stdout)
    assert r.exit_code == 0 and j["ok"]
    assert len(j["sites"]) == 4
    for s in j["sites"]:
        assert s["status"] == "visited" and s["expose_s"] == 0 and s["settle_s"] is None and s["ma"] is None, s
    ex = j["exposure"]
    assert (ex["sites"], ex["visited"], ex["exposed"], ex["timed_out"]) == (0, 4, 0, 0)
    assert ex["move_s"] == pytest.approx(j["duration_s"] + 2e-4, abs=1e-12)  # every sample is a move sample
    r = CliRunner().invoke(cli, ["run", str(p)])
    assert "4 sites visited, none asks for an exposure" in r.output and "nan" not in r.output


def test_json_run_of_a_refused_program_prints_its_diagnostics(tmp_path):
    p = write(tmp_path, "move x=10mm\nmove x=70mm\n")
    r = CliRunner().invoke(cli, ["run", str(p), "--json"])
    assert r.exit_code == 1
    j = json.loads(r.stdout)
    assert j["ok"] is False and j["ran"] is False
    assert [(d["line"], d["code"]) for d in j["diagnostics"]] == [(2, "E-range")]


def test_ideal_rest_has_no_spectrum_peak(stage):
    from maglevctl.run.analysis import standstill_noise

    r = execute(stage, build(PROGRAMS / "step_50nm.prog", stage).stream, ideal=True)
    ns = standstill_noise(r)
    assert ns["measured_rms"]["x"] < 1e-12 and ns["x_peak_hz"] is None
    assert "no spectrum peak (no noise)" in to_text(r)


def test_stream_without_lines_says_so_in_faults(tmp_path, stage):
    T = stage.sample_period_s
    n = int(4.0 / T)
    pos = np.tile(np.array(stage.home.pose), (n, 1))
    pos[:, 0] = np.minimum(np.arange(n) * T * 0.02, 0.05)
    p = tmp_path / "noline.npz"
    np.savez(p, t=np.arange(n) * T, pos=pos)
    r = CliRunner().invoke(cli, ["run", str(p), "--plant", _short_plant(tmp_path)])
    assert r.exit_code == 1 and "no source line: travel fault" in r.output and "line -1" not in r.output, r.output


@pytest.mark.slow
def test_a_run_stopped_before_its_first_sample_has_no_power_figures(tmp_path, stage):
    p = _bad_stream(tmp_path, stage, pos=np.tile(np.array([0.05, 0, 5e-5, 0, 0, 0]), (200, 1)))
    plant = ["--plant", _short_plant(tmp_path)]
    r = CliRunner().invoke(cli, ["run", str(p), "--json", *plant])
    power = json.loads(r.stdout)["power"]
    assert r.exit_code == 1 and power["mean_W"] is None and power["w_per_n"] is None
    assert power["per_motor"]["A"]["mean_W"] is None and power["max_phase_A"] == 1.26
    assert "Coil power: none, the run stopped before its first sample" in CliRunner().invoke(cli, ["run", str(p), *plant]).output


def test_run_program_is_the_run_command(tmp_path):
    """The library entry point gives the report the CLI prints (the CLI adds only its clock)."""
    from maglevctl import run_program

    p = write(tmp_path, "site x=1mm y=0mm expose=20ms settle=200nm\nmove x=0mm\n")
    run = run_program(p, seed=3)
    cli_json = json.loads(CliRunner().invoke(cli, ["run", str(p), "--json", "--seed", "3"]).stdout)
    for k in ("wall_s", "load_s", "warnings"):
        cli_json.pop(k)
    assert json.loads(json.dumps(run.report())) == cli_json
    assert run.ok and run.result.exposure.exposed == 1 and run.build.check.ok
    with pytest.raises(DiagnosticError):
        run_program(write(tmp_path, "move x=70mm\n", "bad.prog"))


def test_the_run_command_goes_through_run_program(tmp_path, monkeypatch):
    """The CLI's run builds and executes through the library entry point, once, with the
    options it was given (the join of build and execute lives in api.py alone)."""
    from maglevctl import api

    calls = []
    real = api.run_program

    def spy(source, stage=None, **kw):
        calls.append((source, kw))
        return real(source, stage, **kw)

    monkeypatch.setattr(api, "run_program", spy)
    p = write(tmp_path, "move x=1mm\nmove x=0mm\n")
    r = CliRunner().invoke(cli, ["run", str(p), "--json", "--seed", "4", "--feedforward=ma"])
    assert r.exit_code == 0, r.output
    assert len(calls) == 1
    source, kw = calls[0]
    assert isinstance(source, api.Program) and source.source == str(p)
    assert kw["seed"] == 4 and kw["feedforward"] == "ma" and kw["warm_up"] is True and not kw["learn"]
    r = CliRunner().invoke(cli, ["run", str(p), "--json", "--ideal"])  # (--seed with --ideal is refused)
    assert r.exit_code == 0 and len(calls) == 2 and calls[1][1]["ideal"] is True and calls[1][1]["seed"] is None


def test_run_program_takes_a_loaded_program_and_learns(tmp_path):
    """load + run_program is run_program on the path; learn runs the trials as --learn does."""
    from maglevctl.api import load, run_program
    from maglevctl.stage import load_stage

    stage = load_stage()
    p = write(tmp_path, "move x=1mm\nmove x=0mm\n")
    prog = load(p, stage)
    a, b = run_program(prog, stage, seed=2), run_program(p, stage, seed=2)
    assert a.report() == b.report() and a.trials is None and a.load_s == 0.0
    learned = run_program(prog, stage, seed=2, feedforward="full", learn=1)
    assert len(learned.trials.trials) == 2 and learned.result is learned.trials.trials[-1].result
    with pytest.raises(ValueError, match="'ma' or 'full'"):
        run_program(prog, stage, learn=1)  # learning adds to the model feedforward


def test_a_learned_file_that_is_not_an_archive_says_so(tmp_path):
    """--learned on a program (or any text) names what the file is not, not numpy's "pickled data"."""
    p = write(tmp_path, "move x=1mm\n")
    r = CliRunner().invoke(cli, ["run", str(p), "--learned", str(p)])
    assert r.exit_code == 2
    assert "not an .npz archive" in r.output and "pickle" not in r.output
