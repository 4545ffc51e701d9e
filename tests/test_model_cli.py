"""`maglevctl model` through click's CliRunner."""

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from maglevctl.cli import cli

ROOT = Path(__file__).resolve().parent.parent


def run(*args):
    return CliRunner().invoke(cli, ["model", *args])


@pytest.mark.slow
def test_model_json_linear_only():
    r = run("--json", "--linear-only")
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["stage"] and d["stage_source"] == "builtin:paper"
    assert set(d) >= {"figures", "hover", "loops", "steps"}
    assert d["loops"]["z"]["continuous"]["phase_margin_deg"] == pytest.approx(48.5, abs=0.05)
    assert d["hover"]["w_per_n"] == pytest.approx(0.928, abs=1e-3)
    assert d["steps"]["z"]["model"] == "linear"


@pytest.mark.slow
def test_model_table():
    r = run("--linear-only")
    assert r.exit_code == 0, r.output
    assert "force constant K_f" in r.output
    assert "20.3695" in r.output and "20.14" in r.output
    assert "z PM, 5 kHz" in r.output


@pytest.mark.slow
def test_model_plot(tmp_path):
    out = tmp_path / "m.png"
    r = run("--linear-only", "--plot", str(out))
    assert r.exit_code == 0, r.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {out}" in r.output


def test_model_bad_plot_name_is_a_usage_error(tmp_path):
    r = run("--plot", str(tmp_path / "m.txt"))
    assert r.exit_code == 2
    assert "must end in .png or .svg or .pdf" in r.output


def test_model_bad_stage_is_a_usage_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[mass]\nmas_kg = 3\n")
    r = run("--stage", str(p))
    assert r.exit_code == 2
    assert "mass.mas_kg" in r.output and "Traceback" not in r.output


def test_model_unanalysable_loop_is_a_usage_error_at_load(tmp_path):
    """A loop without crossover is refused when the stage is loaded (exit 2), by every command."""
    p = tmp_path / "weak.toml"
    p.write_text("[controllers.x]\ngain = 0.01\n")
    for cmd in (["model", "--linear-only"], ["stage"], ["check", str(ROOT / "programs" / "step_x.prog")]):
        r = CliRunner().invoke(cli, [*cmd, "--stage", str(p)])
        assert r.exit_code == 2, (cmd, r.output)
        assert "key 'controllers.x' (gain 0.01" in r.output and "no gain crossover" in r.output
        assert "Traceback" not in r.output


@pytest.mark.slow
def test_model_stage_file_changes_the_json(tmp_path):
    p = tmp_path / "heavy.toml"
    p.write_text("[mass]\nmass_kg = 7.5\n")
    base = json.loads(run("--json", "--linear-only").output)
    heavy = json.loads(run("--json", "--linear-only", "--stage", str(p)).output)
    assert heavy["stage_source"].endswith("heavy.toml")
    assert heavy["hover"]["power_W"] == pytest.approx(base["hover"]["power_W"] * (7.5 / 5.91) ** 2, rel=1e-9)
    assert heavy["loops"]["x"]["continuous"]["crossover_hz"] < base["loops"]["x"]["continuous"]["crossover_hz"]
