"""The text report of `maglevctl run` (issue 12): the verdict first, a report that fits on a
screen, --sites and --quiet, one unit style with an ASCII fallback, and options that are
never dropped without a word."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.run.text import WIDTH

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).parent / "golden" / "text"
PROGRAMS = sorted(p.name for p in (ROOT / "programs").glob("*.prog"))
CLOCK = re.compile(r"^  simulated .* wall.*$", re.M)  # the only line that depends on the machine


def invoke(args, **kw):
    return CliRunner(**kw).invoke(cli, args)


def write(tmp_path, text, name="p.prog"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def assert_tidy(text: str) -> None:
    """No line wider than WIDTH, no trailing space, no ASCII stand-ins for µ, no dangling unit."""
    for line in text.splitlines():
        assert len(line) <= WIDTH, line
        assert line == line.rstrip(), repr(line)
        assert not line.endswith(("(nm)", "(um)", "(µm)")), line
    assert not re.search(r"\b(um|urad)\b", text), text
    assert "maglevctl run  " not in text


@pytest.fixture(scope="module")
def wafer(request):
    """run programs/wafer.prog, from the repository root as a user types it."""
    old = os.getcwd()
    os.chdir(ROOT)
    try:
        return {k: invoke(["run", "programs/wafer.prog", *a]) for k, a in
                (("default", []), ("sites", ["--sites"]), ("quiet", ["-q"]), ("ideal", ["--ideal"]))}
    finally:
        os.chdir(old)


def _against_saved(text: str, name: str) -> str:
    saved = GOLDEN / name
    if os.environ.get("MAGLEVCTL_UPDATE_GOLDEN"):
        saved.parent.mkdir(exist_ok=True)
        saved.write_text(text, encoding="utf-8")
    return saved.read_text(encoding="utf-8")


@pytest.mark.slow
def test_wafer_report_is_the_saved_one(wafer):
    """The whole default report but the wall-clock line: its layout, words and units, with the
    numbers masked (a noisy run's figures differ between machines: tests/golden_compare.py);
    and the ideal run's report, figures and all (regenerate with MAGLEVCTL_UPDATE_GOLDEN=1)."""
    from golden_compare import mask_numbers

    r = wafer["default"]
    assert r.exit_code == 0, r.output
    text = CLOCK.sub("  simulated ... (wall clock)", r.stdout)
    assert mask_numbers(text) == mask_numbers(_against_saved(text, "wafer.prog.txt"))
    r = wafer["ideal"]
    assert r.exit_code == 0, r.output
    text = CLOCK.sub("  simulated ... (wall clock)", r.stdout)
    assert text == _against_saved(text, "wafer.prog.ideal.txt")


@pytest.mark.slow
def test_wafer_report_fits_a_screen_with_the_verdict_on_top(wafer):
    text = wafer["default"].stdout
    lines = text.splitlines()
    assert lines[0] == "maglevctl run programs/wafer.prog: ok: 81 of 81 sites exposed in spec"
    assert len(lines) <= 32, text
    assert_tidy(text)
    heads = [line for line in lines if line and not line.startswith(" ")]
    assert [h.split(":")[0].split(" (")[0] for h in heads[1:]] == [
        "Tracking error", "Coil power", "Per statement", "Sites", "Standstill noise"]
    assert "run --sites for each site" in text and "    40 " not in text  # no site rows by default


@pytest.mark.slow
def test_sites_prints_every_site_and_quiet_the_verdict(wafer):
    s, q = wafer["sites"], wafer["quiet"]
    assert s.exit_code == 0 and q.exit_code == 0
    rows = [line for line in s.stdout.splitlines() if re.match(r"^ +\d+ +-?\d+\.\d{3} +-?\d+\.\d{3} ", line)]
    assert len(rows) == 81 and all(line.rstrip().endswith("exposed") for line in rows)
    assert_tidy(s.stdout)
    assert s.stdout.startswith(wafer["default"].stdout.split("\n\nStandstill")[0])  # the table is added, not moved
    assert q.stdout == wafer["default"].stdout.splitlines()[0] + "\n"


@pytest.mark.slow
@pytest.mark.parametrize("prog", PROGRAMS)
def test_every_shipped_programs_report_is_tidy(prog):
    r = invoke(["run", str(ROOT / "programs" / prog)])
    assert r.exit_code == 0, r.output
    assert r.stdout.startswith(f"maglevctl run {ROOT / 'programs' / prog}: ok: ")
    assert_tidy(r.stdout.replace(str(ROOT), "<repo>"))


TIMEOUT_PROG = ("site x=1mm y=0mm expose=100ms\n"
                "site x=10mm y=0mm expose=100ms settle=1nm timeout=50ms\n")


@pytest.mark.slow
def test_a_failing_run_leads_with_fail_and_quiet_keeps_the_exit_status(tmp_path):
    p = write(tmp_path, TIMEOUT_PROG)
    r = invoke(["run", p, "--seed", "1"])
    assert r.exit_code == 1
    first = r.stdout.splitlines()[0]
    assert first == f"maglevctl run {p}: FAIL: 1 of 2 sites exposed in spec; 1 timed out, nothing exposed there (sites 1)"
    q = invoke(["run", p, "--seed", "1", "--quiet"])
    assert q.exit_code == 1 and q.stdout == first + "\n"
    assert_tidy(invoke(["run", p, "--seed", "1", "--sites"]).stdout.replace(str(tmp_path), "<tmp>"))


SHORT_PLANT = """# sensors that lose the platen sooner than the stage believes: a program that passes
# the check on the stage faults on this plant
[sensors]
vertical_range_m = [40e-6, 60e-6]
[limits.z]
min = 45e-6
max = 55e-6
"""


def test_a_fault_leads_with_the_fault_and_its_line(tmp_path):
    """A tilt that drives a vertical sensor out of the plant's range: FAULT, its time and source
    line first, the fault's detail before any table, in µm."""
    p = write(tmp_path, "dwell 10ms\nmove theta=0.4mrad\n")
    plant = tmp_path / "short.toml"
    plant.write_text(SHORT_PLANT)
    r = invoke(["run", p, "--plant", str(plant)])
    assert r.exit_code == 1, r.output
    lines = r.stdout.splitlines()
    assert re.fullmatch(rf"maglevctl run {re.escape(p)}: FAULT: a vertical_range fault stopped the run "
                        r"at t = \d+\.\d{4} s, line 2", lines[0]), lines[0]
    at = lines.index("Faults")
    assert at < lines.index("Tracking error (true pose minus setpoint)") and "reads 60.0150 µm" in lines[at + 1]
    assert invoke(["run", p, "--plant", str(plant), "-q"]).stdout == lines[0] + "\n"


@pytest.mark.parametrize("args, message", [
    (["--ideal", "--seed", "5"], "--seed has no effect with --ideal"),
    (["--quiet", "--json"], "--quiet prints the verdict line only; it does not go with --json"),
    (["--quiet", "--sites"], "--quiet prints the verdict line only; it does not go with --sites"),
    (["--sites", "--json"], "--sites adds the per-site table to the text report"),
])
def test_options_that_cannot_hold_together_are_usage_errors(tmp_path, args, message):
    r = invoke(["run", write(tmp_path, "move x=1mm\n"), *args])
    assert r.exit_code == 2 and message in r.stderr, r.output
    assert "Tracking error" not in r.output


@pytest.mark.slow
def test_settle_option_overridden_by_a_statement_says_so(tmp_path):
    p = write(tmp_path, "site x=1mm y=0mm expose=10ms settle=200nm\nsite x=0mm y=0mm expose=10ms\n")
    r = invoke(["run", p, "--settle", "300nm", "--seed", "1"])
    assert r.exit_code == 0, r.output
    assert (f"{p}:1:30: warning[W-settle]: --settle 300 nm does not apply to the 1 site of this statement: "
            "its settle= (200 nm) sets its in-position window") in r.stderr
    assert "inside ±300 nm (settle= of line 1: ±200 nm)" in r.stdout
    assert "W-settle" not in invoke(["run", p, "--seed", "1"]).stderr  # the default --settle warns of nothing
    j = invoke(["run", p, "--settle", "300nm", "--json", "--seed", "1"])
    import json

    assert [w["code"] for w in json.loads(j.stdout)["warnings"]] == ["W-settle"]
    c = invoke(["compile", p, "-o", str(tmp_path / "p.npz"), "--settle", "300nm"])
    assert c.exit_code == 0 and "W-settle" in c.stderr
    k = invoke(["check", p, "--settle", "300nm"])
    assert k.exit_code == 0 and f"{p}:1:30: warning[W-settle]" in k.stderr
    kj = json.loads(invoke(["check", p, "--settle", "300nm", "--json"]).stdout)
    assert [d["code"] for d in kj["diagnostics"] if d["severity"] == "warning"] == ["W-settle"]
    s = invoke(["run", str(tmp_path / "p.npz"), "--settle", "300nm", "--seed", "1"])  # a stream knows its statements
    assert s.exit_code == 0 and f"{p}:1:30: warning[W-settle]" in s.stderr


def test_micro_falls_back_to_u_where_the_output_cannot_show_it(tmp_path):
    p = write(tmp_path, "move z=1mm\n")  # E-range: "... [0, 100 µm]"
    r = invoke(["check", p], charset="ascii")
    assert r.exit_code == 1 and "[0, 100 um]" in r.output and "µ" not in r.output
    assert "[0, 100 µm]" in invoke(["check", p]).output


@pytest.mark.slow
def test_the_fallback_also_holds_on_a_real_ascii_terminal(tmp_path):
    p = write(tmp_path, "dwell 10ms\n")
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    r = subprocess.run([sys.executable, "-m", "maglevctl", "run", p], cwd=ROOT, env=env, capture_output=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    assert b"theta urad" in r.stdout and b"\xc2\xb5" not in r.stdout
    r.stdout.decode("ascii")


def test_fit_stream_maps_only_what_the_encoding_lacks():
    import io

    from maglevctl.text import fit_stream

    for enc, want in (("ascii", b"+-5 um, 3 urad, caf\\xe9"), ("latin-1", "±5 µm, 3 µrad, café".encode("latin-1")),
                      ("koi8-r", b"+-5 um, 3 urad, caf\\xe9"), ("utf-8", "±5 µm, 3 µrad, café".encode())):
        buf = io.BytesIO()
        s = io.TextIOWrapper(buf, encoding=enc)
        fit_stream(s)
        s.write("±5 µm, 3 µrad, café")
        s.flush()
        assert buf.getvalue() == want, enc


@pytest.mark.slow
def test_no_compile_line_when_the_loop_is_cached(tmp_path):
    p = write(tmp_path, "dwell 10ms\n")
    assert invoke(["run", p]).exit_code == 0  # compiled (or loaded) in this process: the cache now holds it
    r = invoke(["run", p])
    assert r.exit_code == 0 and "compiling the simulation loop" not in r.stderr


@pytest.mark.slow
def test_the_first_run_after_an_install_says_it_is_compiling(tmp_path):
    """An empty numba cache stands for a fresh install: one line, on stderr, before the wait."""
    p = write(tmp_path, "dwell 10ms\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-m", "maglevctl", "run", p], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("compiling the simulation loop") == 1 and "compiling" not in r.stdout
    again = subprocess.run([sys.executable, "-m", "maglevctl", "run", p, "-q"], cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=900)
    assert again.returncode == 0 and "compiling" not in again.stderr


@pytest.mark.slow
def test_a_stream_given_as_a_program_says_what_it_is(tmp_path):
    """compile reads programs only; check reads a program or a STREAM.npz, not the stream CSV."""
    p = write(tmp_path, "move x=1mm\n")
    npz, csv = tmp_path / "s.npz", tmp_path / "s.csv"
    for out in (npz, csv):
        assert invoke(["compile", p, "-o", str(out)]).exit_code == 0
    r = invoke(["compile", str(npz), "-o", str(tmp_path / "o.npz")])
    assert r.exit_code == 1
    assert (f"error[E-file]: '{npz}' is a compiled setpoint stream (.npz), not a program: `maglevctl check {npz}` "
            f"checks it and `maglevctl run {npz}` runs it") in r.stderr and "UTF-8" not in r.stderr
    for args in (["compile", str(csv), "-o", str(tmp_path / "o.npz")], ["check", str(csv)]):
        r = invoke(args)
        assert r.exit_code == 1 and "is a compiled setpoint stream (.csv), not a program" in r.stderr, args
    assert invoke(["check", str(npz)]).exit_code == 0


def test_run_save_names_the_setpoint_as_compile_does(tmp_path):
    p = write(tmp_path, "move x=1mm\n")
    assert invoke(["compile", p, "-o", str(tmp_path / "s.npz")]).exit_code == 0
    assert invoke(["run", p, "--save", str(tmp_path / "r.npz")]).exit_code == 0
    with np.load(tmp_path / "s.npz") as s, np.load(tmp_path / "r.npz") as r:
        assert "pos" in r.files and "ref" not in r.files
        assert np.array_equal(r["pos"], s["pos"])


@pytest.mark.slow
def test_json_is_indented_alike_in_check_run_and_model(tmp_path):
    p = write(tmp_path, "move x=1mm\n")
    outs = [invoke(["check", p, "--json"]).stdout, invoke(["run", p, "--json"]).stdout,
            invoke(["model", "--json", "--linear-only"]).stdout]
    for text in outs:
        assert text.splitlines()[1].startswith('  "') and not text.splitlines()[1].startswith('   ')


def test_model_noisy_adds_rows_and_is_refused_with_linear_only():
    r = invoke(["model", "--noisy", "--linear-only"])
    assert r.exit_code == 2 and "--noisy runs the nonlinear steps" in r.stderr


@pytest.mark.slow
def test_model_noisy_changes_the_table():
    plain, noisy = invoke(["model"]), invoke(["model", "--noisy"])
    assert plain.exit_code == noisy.exit_code == 0
    rows = [line for line in noisy.stdout.splitlines() if ", noise on " in line]
    assert len(rows) == 9 and "noise on" not in plain.stdout  # rise, overshoot, settling of three steps


def test_help_examples_use_files_the_repository_ships():
    from maglevctl.cli import COMMANDS

    for name in COMMANDS:
        text = invoke([name, "--help"]).stdout.partition("Examples:")[2].partition("Options:")[0]
        for path in re.findall(r"(?<![\w/.])((?:programs|examples)/[\w./-]+)", text):
            assert (ROOT / path).exists(), f"maglevctl {name} --help cites {path}"
        for toml in re.findall(r"--(?:stage|plant) (\S+)", text):
            assert (ROOT / toml).exists(), f"maglevctl {name} --help cites {toml}"


@pytest.mark.slow
def test_learning_report_is_tidy_and_a_long_setup_line_wraps(tmp_path):
    p = write(tmp_path, "move x=2mm\ndwell 200ms\nmove x=0mm\ndwell 200ms\n")
    r = invoke(["run", p, "--learn", "1", "--plant", str(ROOT / "examples" / "heavy.toml")])
    assert r.exit_code == 0, r.output
    text = r.stdout.replace(str(tmp_path), "<tmp>").replace(str(ROOT), "<repo>")
    assert text.startswith("Learning control: 2 trials") and "maglevctl run <tmp>/p.prog: ok: " in text
    assert "  loop: feedforward M a and the commutation-lag term" in text  # the setup line would pass 120
    assert_tidy(text)


def test_a_run_past_the_soft_range_leads_with_fail_and_the_line(tmp_path):
    """The feedback-only loop overshoots a move that ends 10 µm inside the travel (issue 11)."""
    p = write(tmp_path, "dwell 10ms\nmove x=59.99mm\ndwell 100ms\n")
    r = invoke(["run", p])
    assert r.exit_code == 1, r.output
    lines = r.stdout.splitlines()
    assert re.fullmatch(rf"maglevctl run {re.escape(p)}: FAIL: left the soft range 1 time "
                        r"\(first at t = \d+\.\d{4} s, line 2\)", lines[0]), lines[0]
    assert lines[4].startswith("Soft range") and " line 2: true x reaches 60.0" in lines[5]
    assert_tidy(r.stdout.replace(str(tmp_path), "<tmp>"))


@pytest.mark.slow
def test_sites_of_a_focus_energy_job_show_each_shot_s_dose_and_focus(tmp_path):
    p = write(tmp_path, "site x=0mm y=0mm expose=50ms dose=20mJ/cm^2 focus=-0.3um\n"
                        "site x=5mm y=0mm expose=60ms dose=24mJ/cm^2 focus=0.1um\n")
    r = invoke(["run", str(p), "--sites", "--feedforward"])
    assert r.exit_code == 0, r.output
    head = next(line for line in r.stdout.splitlines() if line.lstrip().startswith("site "))
    assert head.split()[-3:] == ["dose", "focus", "status"]
    rows = [line.split() for line in r.stdout.splitlines() if re.match(r"\s+[01]\s+-?\d", line)]
    assert [(row[-3], row[-2]) for row in rows] == [("20.00", "-0.300"), ("24.00", "0.100")]
    plain = invoke(["run", str(write(tmp_path, "site x=0mm y=0mm expose=50ms\n", "q.prog")), "--sites", "--feedforward"])
    assert "dose" not in plain.stdout


def test_a_run_with_timeouts_adds_up(tmp_path):
    """The run's length is the plan plus the waits, less the exposures skipped after timed-out
    sites, in run and in check's prediction (run printed -0.294 s of waiting here)."""
    prog = write(tmp_path, "".join(f"site x={10 * (k % 2)}mm y=0mm expose=10ms timeout=5ms\n" for k in range(6)))
    num = r"(\d+\.\d+)"
    for args, head in ((["run", prog, "--ideal"], "ran"), (["check", prog], "duration")):
        text = invoke(args).stdout
        m = re.search(rf"  {head} {num} s.*?: the plan's {num} s and {num} s waiting for in-position,\n"
                      rf"    less {num} s of exposures skipped after timeouts", text)
        assert m, text
        ran, plan, waited, skipped = map(float, m.groups())
        assert waited > 0 and skipped > 0
        assert abs(plan + waited - skipped - ran) < 2e-3, m.group(0)
        assert_tidy("\n".join(line for line in text.splitlines() if not line.startswith("maglevctl run")))
