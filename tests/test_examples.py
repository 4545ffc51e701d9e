"""The scripts in examples/ run as a user would run them, and say what they should."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run(script, *args, cwd=ROOT):
    # a script's own folder comes first on sys.path, not the repository: point it at this
    # checkout's package, not at whichever one is installed
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    r = subprocess.run([sys.executable, str(ROOT / "examples" / script), *args], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.slow
def test_compile_program():
    out = run("compile_program.py")
    assert "circle.prog" in out and "check ok" in out
    assert "peak planar speed" in out


@pytest.mark.slow
def test_simulate_step():
    out = run("simulate_step.py")
    # the x loop crosses over at 22.8 Hz: a rise of about 7.6 ms (docs/model.md)
    lines = [line for line in out.splitlines() if line.startswith(("ideal", "noisy"))]
    assert len(lines) == 2
    rise = float(lines[0].split("rise ")[1].split(" ms")[0])
    assert rise == pytest.approx(7.6, abs=0.3)


@pytest.mark.slow
def test_run_report(tmp_path):
    prog = tmp_path / "small.prog"
    prog.write_text("grid cols=2 rows=2 pitch=2mm origin=(-1mm,-1mm) order=serpentine expose=100ms\n")
    out = run("run_report.py", str(prog))
    assert "W/N" in out and "4 of 4 sites exposed in spec" in out


@pytest.mark.slow
def test_readme_example_program_checks(tmp_path):
    from click.testing import CliRunner

    from maglevctl.cli import cli

    text = (ROOT / "README.md").read_text()
    start = text.index("let pitch = 10mm")
    prog = text[start:text.index("}\n", start) + 2]
    p = tmp_path / "readme.prog"
    p.write_text(prog)
    r = CliRunner().invoke(cli, ["check", str(p)])
    assert r.exit_code == 0, r.output


@pytest.mark.slow
def test_wafer_grid_writes_nothing_where_it_runs_without_a_folder(tmp_path):
    out = run("wafer_grid.py", cwd=tmp_path)
    assert list(tmp_path.iterdir()) == []  # the checkout (here: the folder it ran in) stays clean
    written = Path(out.strip().splitlines()[-1].split(" and ")[-1])
    assert written.name == "wafer_grid.prog" and written.exists()
    import shutil

    shutil.rmtree(written.parent)


@pytest.mark.slow
def test_wafer_grid_writes_where_it_is_told(tmp_path):
    out = run("wafer_grid.py", str(tmp_path / "o"), cwd=tmp_path)
    assert "complete fields" in out and (tmp_path / "o" / "wafer_grid.prog").exists()
    assert "expose=" in (tmp_path / "o" / "wafer_grid.prog").read_text()
    assert not (ROOT / "wafer_grid.prog").exists()  # nothing lands in the repository


@pytest.mark.slow
def test_exposure_report_compares_the_prediction_with_the_runs():
    out = run("exposure_report.py")
    rows = [line for line in out.splitlines() if "feedback only" in line and "sites/h" not in line]
    assert len(rows) == 3 and all(line.rstrip().endswith("81/81") for line in rows)
    pred, ideal = rows[0].split(), rows[1].split()
    # the linear prediction and the full model without noise agree to under 1 % feedback only
    assert float(pred[-4]) == pytest.approx(float(ideal[-4]), rel=0.01)
