import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.plan.export import csv_header

PROGRAMS = sorted((Path(__file__).resolve().parent.parent / "programs").glob("*.prog"))


def write(tmp_path, text, name="p.prog"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_programs_exist():
    names = {p.stem for p in PROGRAMS}
    assert {"step_x", "step_y", "step_z", "step_50nm", "circle", "star", "scan_x", "scan_y", "sine",
            "helix", "backforth", "wafer"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("prog", PROGRAMS, ids=lambda p: p.stem)
def test_every_program_passes_check(prog):
    r = CliRunner().invoke(cli, ["check", str(prog), "--json"])
    assert r.exit_code == 0, r.output
    js = json.loads(r.output)
    assert js["ok"] is True and js["diagnostics"] == []
    assert js["peaks"]["planar_speed_mps"] <= js["limits"]["planar_speed_mps"] * (1 + 1e-9)


@pytest.mark.slow
def test_backforth_reaches_max_speed():
    prog = next(p for p in PROGRAMS if p.stem == "backforth")
    js = json.loads(CliRunner().invoke(cli, ["check", str(prog), "--json"]).output)
    assert js["peaks"]["y"]["vel"] == pytest.approx(0.0248, rel=2e-3)


def test_check_violation_exit_1_and_json(tmp_path):
    # a valid program whose stream breaks a limit only the check can see: a tilt that
    # lifts sensor C out of the vertical range
    p = write(tmp_path, "move z=90um\nmove theta=0.4mrad\n")
    r = CliRunner().invoke(cli, ["check", p, "--json"])
    assert r.exit_code == 1
    js = json.loads(r.output)
    assert js["ok"] is False
    d = js["diagnostics"][0]
    assert (d["severity"], d["line"], d["code"]) == ("error", 2, "E-limit")
    assert "vertical sensor C reading reaches" in d["message"] and "100 µm" in d["message"]
    r = CliRunner().invoke(cli, ["check", p])
    assert r.exit_code == 1
    assert f"{p}:2:1: error[E-limit]: vertical sensor C" in r.output


def test_check_program_error_exit_1(tmp_path):
    p = write(tmp_path, "move x=70mm\n")
    r = CliRunner().invoke(cli, ["check", p])
    assert r.exit_code == 1 and "70 mm" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(cli, ["check", p, "--json"])
    assert r.exit_code == 1 and json.loads(r.output)["ok"] is False


def test_usage_errors_exit_2(tmp_path):
    p = write(tmp_path, "move rel x=1mm\n")
    assert CliRunner().invoke(cli, ["check"]).exit_code == 2
    assert CliRunner().invoke(cli, ["compile", p, "-o", str(tmp_path / "a.txt")]).exit_code == 2
    assert CliRunner().invoke(cli, ["compile", p]).exit_code == 2


def test_compile_npz_and_csv(tmp_path):
    p = write(tmp_path, "dwell 2ms\nmove rel x=5um\nmove rel y=-20um\n")
    out = tmp_path / "s.npz"
    r = CliRunner().invoke(cli, ["compile", p, "-o", str(out)])
    assert r.exit_code == 0, r.output
    z = np.load(out)
    n = z["t"].shape[0]
    assert z["pos"].shape == (n, 6) and z["jerk"].shape == (n, 6)
    assert np.allclose(np.diff(z["t"]), 2e-4, atol=1e-15, rtol=0)
    assert set(np.unique(z["line"])) == {1, 2, 3}
    assert z["pos"][-1, 0] == pytest.approx(5e-6, abs=1e-18) and z["pos"][-1, 1] == pytest.approx(-20e-6, abs=1e-18)
    csv = tmp_path / "s.csv"
    assert CliRunner().invoke(cli, ["compile", p, "-o", str(csv)]).exit_code == 0
    lines = csv.read_text().splitlines()
    assert lines[0].split(",") == csv_header() and lines[0].startswith("t_s,x_m,y_m,z_m,theta_rad")
    assert len(lines) == n + 1
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    # 10 significant digits (plan/export.py, CSV_DIGITS), t to 0.1 ms exactly, no "-0"
    assert np.allclose(data[:, 1:25], np.column_stack([z["pos"], z["vel"], z["acc"], z["jerk"]]), rtol=5e-10, atol=0)
    assert np.array_equal(data[:, 0], np.arange(n) / 5000) and np.array_equal(data[:, 25], z["line"])
    mantissas = {v.lstrip("-").split("e")[0].replace(".", "").lstrip("0") for line in lines[1:] for v in line.split(",")[1:25]}
    assert max(map(len, mantissas)) == 10  # not the 17 digits of a float64's repr
    assert not any(v == "-0" for line in lines[1:] for v in line.split(","))
    assert np.all(data[:, 26] == -1) and np.all(data[:, 27] == 0)  # no sites, no exposures


def test_csv_stream_marks_the_sites_and_their_exposures(tmp_path):
    p = write(tmp_path, "site x=1mm y=0mm expose=10ms\nsite x=2mm y=0mm dwell=20ms\n")
    csv, npz = tmp_path / "s.csv", tmp_path / "s.npz"
    assert CliRunner().invoke(cli, ["compile", p, "-o", str(csv)]).exit_code == 0
    assert CliRunner().invoke(cli, ["compile", p, "-o", str(npz)]).exit_code == 0
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    z = np.load(npz)
    assert np.array_equal(data[:, 26], z["site"])
    for code, site, n in ((1, 0, 50), (2, 1, 100)):  # 10 ms and 20 ms at 5 kHz
        rows = np.flatnonzero(data[:, 27] == code)
        assert len(rows) == n and np.all(data[rows, 26] == site) and np.all(np.diff(rows) == 1)
        assert rows[0] == z["exposure_sample"][site]


def test_compile_refuses_to_write_on_violation(tmp_path):
    p = write(tmp_path, "move z=90um\nmove theta=0.4mrad\n")
    out = tmp_path / "s.npz"
    r = CliRunner().invoke(cli, ["compile", p, "-o", str(out)])
    assert r.exit_code == 1 and "nothing written" in r.output
    assert not out.exists() and list(tmp_path.iterdir()) == [Path(p)]


@pytest.mark.slow
def test_compile_writes_long_streams_block_by_block(tmp_path, monkeypatch):
    import numpy as np

    from maglevctl.pipeline import build
    from maglevctl.plan import export
    from maglevctl.plan.sample import LazySetpoints
    from maglevctl.stage import load_stage

    stage = load_stage()
    b = build(Path(__file__).resolve().parent.parent / "programs" / "circle.prog", stage)
    monkeypatch.setattr(export, "BLOCK", 997)  # many uneven blocks
    p = tmp_path / "c.npz"
    export.write_stream(LazySetpoints(b.trajectory, stage), p)
    full = b.setpoints
    with np.load(p, allow_pickle=False) as z:
        for k in ("t", "pos", "vel", "acc", "jerk", "line", "stmt", "iteration", "site", "approach"):
            assert np.array_equal(z[k], getattr(full, k)), k
        assert list(z["statement_text"]) == [s.text for s in full.statements]
    c = tmp_path / "c.csv"
    export.write_stream(LazySetpoints(b.trajectory, stage), c)
    rows = np.loadtxt(c, delimiter=",", skiprows=1)
    assert rows.shape == (len(full), 28)
    assert np.allclose(rows[:, 1:7], full.pos, rtol=5e-10, atol=0)  # export.CSV_DIGITS significant digits
    monkeypatch.setattr(export, "BLOCK", 250_000)
    whole = tmp_path / "whole.csv"
    export.write_stream(b.setpoints, whole)
    assert c.read_text() == whole.read_text()  # the blocks change nothing in the file


EMPTY_WARNING = "1:1: warning[W-empty]: program has no motion statements"


@pytest.mark.slow
@pytest.mark.parametrize("text", ["", "# comments only\nlet a = 5mm\nlimits speed=10mm/s\n"],
                         ids=["empty-file", "settings-only"])
def test_program_without_motion_warns_in_check_compile_and_run(tmp_path, text):
    """A program that would be the home pose alone is legal (exit 0) but never silent."""
    p = write(tmp_path, text)
    r = CliRunner().invoke(cli, ["check", p])
    assert r.exit_code == 0, r.output
    assert r.stderr.startswith(f"{p}:{EMPTY_WARNING}\n")
    assert r.stdout.rstrip().endswith("ok (1 warning)")
    r = CliRunner().invoke(cli, ["check", p, "--json"])
    assert r.exit_code == 0
    js = json.loads(r.stdout)
    assert js["ok"] is True and [(d["severity"], d["code"], d["line"], d["column"]) for d in js["diagnostics"]] \
        == [("warning", "W-empty", 1, 1)]
    out = tmp_path / "s.npz"
    r = CliRunner().invoke(cli, ["compile", p, "-o", str(out)])
    assert r.exit_code == 0 and f"{p}:{EMPTY_WARNING}" in r.stderr and out.exists()
    r = CliRunner().invoke(cli, ["run", p, "--ideal"])
    assert r.exit_code == 0 and f"{p}:{EMPTY_WARNING}" in r.stderr and "Traceback" not in r.output
    r = CliRunner().invoke(cli, ["run", p, "--ideal", "--json"])  # machines get it in the report
    assert r.exit_code == 0
    assert [(d["code"], d["line"], d["column"]) for d in json.loads(r.stdout)["warnings"]] == [("W-empty", 1, 1)]


def test_a_dwell_is_motion_enough(tmp_path):
    r = CliRunner().invoke(cli, ["check", write(tmp_path, "dwell 2ms\n")])
    assert r.exit_code == 0 and "W-empty" not in r.output and r.stdout.rstrip().endswith("ok")


def _argv(cmd, path, tmp_path):
    return [cmd, path] + (["-o", str(tmp_path / "out.npz")] if cmd == "compile" else [])


@pytest.mark.parametrize("cmd", ["check", "compile", "run"])
@pytest.mark.parametrize("kind", ["missing", "directory", "missing-npz"])
def test_unreadable_program_path_is_a_usage_error(tmp_path, cmd, kind):
    """Exit 2 and one 'error:' line naming the path, as click does for a bad path argument.
    (A missing file used to exit 1 with an E-file diagnostic, a directory 2 with click's
    usage text.)"""
    if kind == "directory":
        (tmp_path / "d.prog").mkdir()
        path, reason = str(tmp_path / "d.prog"), "is a directory"
    else:
        path, reason = str(tmp_path / ("none.npz" if kind == "missing-npz" else "none.prog")), "no such file or directory"
    what = "stream" if cmd in ("run", "check") and path.endswith(".npz") else "program"
    r = CliRunner().invoke(cli, _argv(cmd, path, tmp_path))
    assert r.exit_code == 2, r.output
    assert r.stderr == f"error: cannot read {what} '{path}': {reason}\n" and r.stdout == ""
    assert not (tmp_path / "out.npz").exists()


@pytest.mark.parametrize("cmd", ["check", "compile", "run"])
def test_unreadable_program_file_is_a_usage_error(tmp_path, monkeypatch, cmd):
    import builtins
    import os

    from maglevctl.cli import common

    p = write(tmp_path, "move x=1mm\n")
    if os.geteuid() == 0:  # root reads a mode-000 file: simulate the refusal the OS would give
        def fake_open(f, *a, **k):
            if str(f) == p:
                raise PermissionError(13, "Permission denied", p)
            return builtins.open(f, *a, **k)

        monkeypatch.setattr(common, "open", fake_open, raising=False)
    else:
        os.chmod(p, 0)
    r = CliRunner().invoke(cli, _argv(cmd, p, tmp_path))
    assert r.exit_code == 2, r.output
    assert r.stderr == f"error: cannot read program '{p}': permission denied\n"


def test_a_file_that_is_not_a_program_is_still_a_program_error(tmp_path):
    p = tmp_path / "b.prog"
    p.write_bytes(b"\xff\xfe\x00")
    r = CliRunner().invoke(cli, ["check", str(p)])
    assert r.exit_code == 1 and "error[E-file]: cannot read program" in r.stderr and "not UTF-8" in r.stderr


def test_peaks_name_their_line_time_and_the_limit_in_force(tmp_path):
    """Each peak names its line and time; the limit shown is the program's `limits` where one
    is in force, with the stage's beside it; small values keep their prefix (50 nm, not
    0.0000 mm) and a value at its limit reads as its limit."""
    p = write(tmp_path, "move x=1mm\nlimits speed=20mm/s\nmove x=20mm\nmove rel y=50nm\n")
    r = CliRunner().invoke(cli, ["check", p])
    assert r.exit_code == 0, r.output
    out = r.stdout
    assert re.search(r"\|vel\|  19\.9\d+ mm/s \(line 3, [0-9.]+ s\), limit 20 mm/s \(stage 24\.8 mm/s\)", out), out
    assert re.search(r"planar speed 19\.9\d+ mm/s \(line 3, [0-9.]+ s\), limit 20 mm/s \(stage 24\.8 mm/s\)", out), out
    y = next(ln for ln in out.splitlines() if ln.startswith("y "))
    assert y.startswith("y      0 (line 1, 0.0000 s) to 50 nm (line 4, "), y
    assert "z      50 µm throughout, soft range [0, 100 µm]" in out
    js = json.loads(CliRunner().invoke(cli, ["check", p, "--json"]).stdout)
    assert js["peak_at"]["x"]["vel"]["line"] == 3 and js["peak_at"]["y"]["max"]["line"] == 4
    assert js["limit_at_peak"]["x"]["vel"] == pytest.approx(0.02) and js["limits"]["x"]["vel"] == 0.0248


def test_check_shows_the_tightest_limits_a_program_sets(tmp_path):
    """The table's limit columns are the stage's; `limits` statements go lower and say so."""
    p = write(tmp_path, "limits speed=5mm/s accel=0.2m/s^2\nmove x=10mm\n")
    r = CliRunner().invoke(cli, ["check", p])
    assert r.exit_code == 0, r.output
    assert "tightest limits in force from `limits` statements: planar speed 5 mm/s" in r.stdout
    assert "x acc 0.2 m/s^2" in r.stdout
    js = json.loads(CliRunner().invoke(cli, ["check", p, "--json"]).stdout)
    assert js["program_limits"]["planar_speed_mps"] == pytest.approx(5e-3)
    assert js["program_limits"]["x"]["acc"] == pytest.approx(0.2)
    plain = json.loads(CliRunner().invoke(cli, ["check", write(tmp_path, "move x=1mm\n", "q.prog"), "--json"]).stdout)
    assert plain["program_limits"] == {}


@pytest.mark.parametrize("bad", ["move x=bogus", "move x=("], ids=["semantic", "syntax"])
def test_limit_violations_before_the_first_error_come_in_the_same_pass(tmp_path, bad):
    """A tilt that lifts sensor C out of range (E-limit, seen only by the trajectory check)
    before a broken statement: both are reported at once, the violation first."""
    p = write(tmp_path, f"move z=90um\nmove theta=0.4mrad\n{bad}\n")
    r = CliRunner().invoke(cli, ["check", p, "--json"])
    assert r.exit_code == 1
    got = [(d["line"], d["code"]) for d in json.loads(r.stdout)["diagnostics"]]
    assert got[0] == (2, "E-limit") and got[1][0] == 3 and len(got) == 2


def test_nothing_after_the_first_error_is_limit_checked(tmp_path):
    # the poses after a broken statement are unknown: no E-limit is guessed there
    p = write(tmp_path, "move x=bogus\nmove z=90um\nmove theta=0.4mrad\n")
    r = CliRunner().invoke(cli, ["check", p, "--json"])
    assert [d["code"] for d in json.loads(r.stdout)["diagnostics"]] == ["E-undefined"]


@pytest.mark.parametrize("depth", [9, 500, 4_980])
def test_deeply_nested_tuples_are_an_error_not_a_crash(tmp_path, depth):
    p = write(tmp_path, "circle center=" + "(" * depth + "0mm" + ")" * depth + "\n")
    r = CliRunner().invoke(cli, ["check", str(p)])
    assert r.exit_code == 1 and "E-nesting" in r.output and "tuples nest deeper than 8 levels" in r.output
    assert isinstance(r.exception, SystemExit)


@pytest.mark.parametrize("digit", ["\uff11", "\u0663", "\u0967"])  # fullwidth 1, Arabic-Indic 3, Devanagari 1
def test_only_ascii_digits_are_numbers(tmp_path, digit):
    r = CliRunner().invoke(cli, ["check", str(write(tmp_path, f"move x={digit}mm\n"))])
    assert r.exit_code == 1 and "E-syntax" in r.output and "unexpected character" in r.output


def test_check_json_keeps_the_notes(tmp_path):
    p = write(tmp_path, "repeat 5 {\n  move rel x=20mm\n}\n")
    j = json.loads(CliRunner().invoke(cli, ["check", str(p), "--json"]).stdout)
    assert any("in iteration 4 of the 'repeat' at line 1" in n for d in j["diagnostics"] for n in d["notes"])


def test_non_utf8_byte_is_located(tmp_path):
    p = tmp_path / "lat.prog"
    p.write_bytes(b"move x=1mm\nmove y=2mm z\xe9\n")
    r = CliRunner().invoke(cli, ["check", str(p)])
    assert r.exit_code == 1 and f"{p}:2:13: error[E-file]" in r.output and "not UTF-8 text (byte 23)" in r.output


def test_a_value_just_past_its_limit_reads_past_it(tmp_path):
    """Messages add digits until the value no longer reads as the limit (60.001 mm, not 60 mm)."""
    p = write(tmp_path, "move x=60.001mm\nmove z=100.00001um\nmove x=1mm speed=24.801mm/s\n"
                        "circle center=(55.001mm,0mm) radius=5mm speed=5mm/s\nlimits z.acc=0.2000001m/s^2\n")
    out = CliRunner().invoke(cli, ["check", str(p)]).output
    for text in ("x = 60.001 mm is outside the travel [-60 mm, 60 mm]",
                 "z = 100.00001 µm is outside the vertical range [0, 100 µm]",
                 "speed 24.801 mm/s exceeds the planar speed limit 24.8 mm/s",
                 "the circle reaches x = 60.001 mm", "z.acc=200.0001 mm/s^2 would loosen"):
        assert text in out, (text, out)


def test_apart_adds_only_the_digits_needed():
    from maglevctl.units import apart, fmt_length

    assert apart(fmt_length, 0.070, 0.060) == "70 mm"
    assert apart(fmt_length, 0.060001, 0.060) == "60.001 mm"
    assert apart(fmt_length, -0.0600000001, -0.060) == "-60.0000001 mm"


def test_limit_violation_in_a_repeat_names_its_first_iteration(tmp_path):
    """Sensor C sits 84.3 mm from the tilt axis: theta 0.1, 0.2, 0.3 mrad from z = 90 um read
    98.4, 106.9 and 115.3 um, so the range is first left in iteration 2 (1-based, as the
    statement checks count) and the worst reading is 115.3 um."""
    p = write(tmp_path, "move z=90um\nrepeat 3 {\n  move rel theta=0.1mrad\n}\n")
    r = CliRunner().invoke(cli, ["check", str(p)])
    assert r.exit_code == 1
    assert "vertical sensor C reading reaches 115.3 µm" in r.output
    assert "first in iteration 2 of its innermost 'repeat'" in r.output


@pytest.mark.parametrize("text", [
    "move x=50mm z=80um theta=0.1mrad psi=0.1mrad phi=0.5mrad\ndwell 100ms\n",
    "limits speed=5mm/s x.acc=0.1m/s^2 y.acc=0.1m/s^2 z.acc=0.01m/s^2 x.jerk=2m/s^3 y.jerk=2m/s^3 "
    "theta.acc=0.1rad/s^2 psi.acc=0.1rad/s^2 phi.acc=0.1rad/s^2 z.vel=0.5mm/s\nmove x=-50mm y=40mm z=20um\n",
    "".join(f"site x={10 * (k % 2)}mm y=0mm expose=10ms timeout=5ms\n" for k in range(60)),
], ids=["six-axes", "many-limits", "many-timeouts"])
def test_check_text_fits_the_width(tmp_path, text):
    """Every line of check's text within the report width, however many axes move or limits
    tighten: the prediction and the tightened limits wrap between their parts."""
    from maglevctl.run.text import WIDTH

    r = CliRunner().invoke(cli, ["check", write(tmp_path, text)])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert all(len(line) <= WIDTH and line == line.rstrip() for line in lines), [len(x) for x in lines]
    assert any(line.startswith("    ") for line in lines) or any(line.startswith("  y vel") for line in lines)
    flat = " ".join(line.strip() for line in lines)
    assert any(s in flat for s in ("phi 0 to 500", "phi acc 0.1 rad/s^2", " in all)")), flat  # nothing lost
