"""Step-and-repeat as the stepper runs it (issue 9): the in-position trigger on the measured
error, MA/MSD over the exposure against a hand computation on a saved series, every status
with its exit code, the prediction of check, and everything shipped exposing in spec."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"
AXES = ("x", "y", "z", "theta", "psi", "phi")
T = 2e-4

# the README's language example before exposures had their own semantics: 20 ms dwells that
# the paper's loop cannot settle in (it needs about 0.6 s after a 10 mm move)
OLD_README = """let pitch = 10mm
limits speed=20mm/s accel=0.5m/s^2 jerk=20m/s^3
move x=-40mm y=-40mm
grid cols=9 rows=9 pitch=(pitch,pitch) origin=(-40mm,-40mm) order=serpentine dwell=20ms
circle center=(0mm,0mm) radius=5mm omega=0.5rad/s turns=1
wafer diameter=100mm field=(10mm,10mm) edge=3mm order=serpentine dwell=20ms settle=20nm
site x=5mm y=5mm dwell=100ms
repeat 5 {
  move rel y=10mm
  move rel y=-10mm
}
"""


def write(tmp_path, text, name="p.prog"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def run_json(*args):
    r = CliRunner().invoke(cli, ["run", *map(str, args), "--json"])
    return r.exit_code, json.loads(r.stdout)


def test_exposure_starts_when_the_measured_error_has_held_inside_the_window(tmp_path):
    """Two sites after the same 5 mm move, one timed against +-200 nm and one against
    +-20 nm: the tighter one settles later and so exposes later, and in the saved series the
    measured error is inside the window for exactly the hold before the shutter opens, and
    was outside just before that hold."""
    p = write(tmp_path, "limits accel=0.4m/s^2 jerk=15m/s^3\n"
                        "site x=5mm y=0mm expose=20ms settle=200nm hold=2ms\n"
                        "site x=10mm y=0mm expose=20ms settle=20nm hold=2ms\n")
    npz = tmp_path / "s.npz"
    code, j = run_json(p, "--seed", "3", "--save", npz)
    assert code == 0, j["verdict"]
    a, b = j["sites"]
    assert a["move_s"] == pytest.approx(b["move_s"], abs=2.01e-4)  # the same move
    assert b["settle_s"] > a["settle_s"] + 0.05
    with np.load(npz) as z:
        t, ref, meas = z["t"], z["pos"], z["measured"]
    e = meas - ref
    hold = 10  # 2 ms
    for s in (a, b):
        k = int(round(s["expose_start_s"] / T))  # the first exposed sample
        assert t[k] == pytest.approx(s["expose_start_s"])
        inside = np.max(np.abs(e[k - hold:k, :2]), axis=1) <= s["window_m"]
        assert inside.all(), s  # the hold: every period in the window
        assert np.max(np.abs(e[k - hold - 1, :2])) > s["window_m"]  # and the period before it outside
        end_of_move = k - int(round(s["settle_s"] / T))
        assert np.all(ref[end_of_move:k] == ref[k])  # at rest at the site while waiting
        # no earlier run of `hold` inside periods since the end of the move
        ins = np.max(np.abs(e[end_of_move:k, :2]), axis=1) <= s["window_m"]
        runs = np.convolve(ins.astype(int), np.ones(hold, int), "valid")
        assert np.flatnonzero(runs == hold)[0] == len(ins) - hold


def test_ma_and_msd_are_the_mean_and_std_of_the_true_error_over_the_exposure(tmp_path):
    p = write(tmp_path, "site x=2mm y=1mm expose=30ms settle=100nm\n"
                        "site x=-1mm y=2mm expose=15ms settle=100nm settle_z=80nm hold=0ms\n")
    npz = tmp_path / "s.npz"
    code, j = run_json(p, "--seed", "5", "--save", npz)
    assert code == 0, j["verdict"]
    with np.load(npz) as z:
        err = z["true"] - z["pos"]
    for s in j["sites"]:
        k = int(round(s["expose_start_s"] / T))
        n = int(round(s["expose_s"] / T))
        e = err[k:k + n]
        for i, ax in enumerate(AXES):
            assert s["ma"][ax] == pytest.approx(e[:, i].mean(), rel=1e-9, abs=1e-18), ax
            assert s["msd"][ax] == pytest.approx(e[:, i].std(), rel=1e-6, abs=1e-18), ax
    assert j["sites"][0]["expose_s"] == 0.03 and j["sites"][1]["expose_s"] == 0.015


@pytest.mark.slow
def test_each_status_and_its_exit_code(tmp_path):
    # in spec: exit 0
    ok = write(tmp_path, "site x=1mm y=0mm expose=20ms settle=200nm\n", "ok.prog")
    code, j = run_json(ok, "--seed", "1")
    assert (code, j["ok"], j["sites"][0]["status"]) == (0, True, "exposed")
    # out of spec: exposed, but the MA is beyond a 0.1 nm limit
    oos = write(tmp_path, "spec ma_xy=0.1nm\nsite x=1mm y=0mm expose=20ms settle=200nm\n", "oos.prog")
    code, j = run_json(oos, "--seed", "1")
    s = j["sites"][0]
    assert (code, j["ok"], s["status"]) == (1, False, "out_of_spec")
    assert s["ma"] is not None and {b["figure"] for b in s["beyond_spec"]} == {"ma"}
    assert j["exposure"]["out_of_spec"] == 1 and j["exposure"]["sites_per_hour"] == 0
    text = CliRunner().invoke(cli, ["run", str(oos), "--seed", "1"]).stdout
    assert text.splitlines()[0].endswith("0 of 1 sites exposed in spec; 1 exposed out of spec (sites 0)")
    assert "site 0 out of spec: |MA| x" in text
    # timeout: a window far inside the noise; nothing exposed, no figures
    to = write(tmp_path, "site x=1mm y=0mm expose=20ms settle=1nm timeout=50ms\nmove x=0mm\n", "to.prog")
    code, j = run_json(to, "--seed", "1")
    s = j["sites"][0]
    assert (code, j["ok"], s["status"], s["settle_s"], s["ma"], s["expose_s"]) == (1, False, "timeout", None, None, 0.0)
    assert s["wait_s"] == pytest.approx(0.05) and j["exposure"]["timed_out_sites"] == [0]


@pytest.mark.slow
def test_the_old_readme_example_and_a_too_short_timeout_exit_1_naming_the_sites(tmp_path):
    r = CliRunner().invoke(cli, ["run", str(write(tmp_path, OLD_README))])
    assert r.exit_code == 1
    first = r.stdout.splitlines()[0]
    assert first.endswith("0 of 136 sites settled: nothing exposed (timed out: sites 0, 1, 2, 3, 4, 5, 6, 7, "
                          "... (136 in all))"), first
    p = write(tmp_path, "limits accel=0.4m/s^2 jerk=15m/s^3\n"
                        "grid cols=3 rows=1 pitch=10mm origin=(-10mm,0mm) expose=50ms timeout=300ms\n", "g.prog")
    r = CliRunner().invoke(cli, ["run", str(p)])
    assert r.exit_code == 1 and "nothing exposed (timed out: sites 0, 1, 2)" in r.stdout.splitlines()[0]
    # check said so beforehand: a warning, not an error
    c = CliRunner().invoke(cli, ["check", str(p)])
    assert c.exit_code == 0 and "warning[W-timeout]: 3 of 3 sites are predicted not to get in position" in c.stderr


@pytest.mark.slow
def test_wafer_prog_exposes_81_of_81_in_spec_and_feedforward_ends_it_sooner():
    code, fb = run_json(PROGRAMS / "wafer.prog")
    assert code == 0 and fb["ok"]
    assert fb["verdict"] == "ok: 81 of 81 sites exposed in spec"
    ex = fb["exposure"]
    assert (ex["sites"], ex["exposed"], ex["timed_out"], ex["out_of_spec"]) == (81, 81, 0, 0)
    code, ff = run_json(PROGRAMS / "wafer.prog", "--feedforward")
    assert code == 0 and ff["exposure"]["exposed"] == 81
    mean = lambda j: np.mean([s["settle_s"] for s in j["sites"]])  # noqa: E731
    assert mean(ff) < 0.5 * mean(fb)  # its sites settle sooner ...
    assert ff["duration_s"] < fb["duration_s"] - 20  # ... so the program ends sooner
    assert ff["exposure"]["sites_per_hour"] > 1.3 * fb["exposure"]["sites_per_hour"]


@pytest.mark.slow
def test_check_predicts_the_settle_times_and_the_length(tmp_path):
    r = CliRunner().invoke(cli, ["check", str(PROGRAMS / "wafer.prog"), "--json"])
    assert r.exit_code == 0
    c = json.loads(r.stdout)
    pred = c["predicted"]
    assert c["duration_s"] == pred["duration_s"] > c["planned_s"] + 40  # the waits are in it
    code, ideal = run_json(PROGRAMS / "wafer.prog", "--ideal")
    # feedback only, the linear loop gives the full model's settle times to within 1 %
    for p, s in zip(pred["sites"], ideal["sites"]):
        assert p["settle_s"] == pytest.approx(s["settle_s"], rel=0.01), (p["index"], p["settle_s"], s["settle_s"])
    assert pred["duration_s"] == pytest.approx(ideal["duration_s"], rel=0.005)
    assert pred["exposure"]["exposed"] == 81
    text = CliRunner().invoke(cli, ["check", str(PROGRAMS / "wafer.prog")]).stdout
    assert re.search(r"  duration 103\.\d+ s: the plan.s 52\.1632 s and 50\.\d+ s waiting", text)


@pytest.mark.slow
def test_a_compiled_stream_waits_and_exposes_as_its_program(tmp_path):
    p = write(tmp_path, "spec ma_xy=80nm\nlimits accel=0.4m/s^2 jerk=15m/s^3\n"
                        "grid cols=2 rows=2 pitch=3mm origin=(0mm,0mm) expose=40ms settle=60nm hold=2ms\n"
                        "site x=1mm y=1mm dwell=900ms settle=30nm dose=25mJ/cm^2 focus=-0.2um\n"
                        "site x=2mm y=1mm expose=10ms settle=1nm timeout=20ms\n")
    npz = tmp_path / "p.npz"
    assert CliRunner().invoke(cli, ["compile", str(p), "-o", str(npz)]).exit_code == 0
    a = run_json(p, "--seed", "4")
    b = run_json(npz, "--seed", "4")
    assert a[0] == b[0] == 1  # the last site times out in both
    assert a[1]["sites"] == b[1]["sites"] and a[1]["exposure"] == b[1]["exposure"]
    assert [s["status"] for s in a[1]["sites"]] == ["exposed"] * 5 + ["timeout"]
    assert a[1]["sites"][4]["dose_mJcm2"] == pytest.approx(25) and a[1]["sites"][4]["focus_m"] == pytest.approx(-2e-7)


def _blocks_with_sites(text: str):
    for block in re.findall(r"```\n(.*?)```", text, flags=re.S):
        if ("expose=" in block or "dwell=" in block) and "error[" not in block and not block.lstrip().startswith("sites"):
            yield block


@pytest.mark.slow
def test_everything_shipped_exposes_every_site_in_spec(tmp_path):
    """programs/, the README's and docs/language.md's examples, examples/ and what
    `grid --format prog` writes: every site exposed in spec on the built-in stage."""
    progs = [p for p in PROGRAMS.glob("*.prog") if re.search(r"expose=|dwell=", p.read_text())]
    assert progs  # wafer.prog at least
    texts = list(_blocks_with_sites((ROOT / "README.md").read_text(encoding="utf-8")))
    texts += list(_blocks_with_sites((ROOT / "docs" / "language.md").read_text(encoding="utf-8")))
    assert len(texts) >= 5
    for k, text in enumerate(texts):
        progs.append(write(tmp_path, text, f"doc{k}.prog"))
    g = tmp_path / "grid.prog"
    assert CliRunner().invoke(cli, ["grid", "--wafer", "50mm", "--field", "10mm", "--format", "prog", "-o", str(g)]).exit_code == 0
    progs.append(g)
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(ROOT / "examples" / "wafer_grid.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    progs.append(tmp_path / "wafer_grid.prog")
    for p in progs:
        code, j = run_json(p)
        ex = j["exposure"]
        assert code == 0 and ex["sites"] > 0 and ex["exposed"] == ex["sites"], (p.name, j["verdict"])
