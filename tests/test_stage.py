import math
import tomllib

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.physics.loopcheck import load_checked_stage as load_stage  # as the CLI loads stage files
from maglevctl.stage import StageError, to_toml
from maglevctl.stage.geometry import allocation_inverse, allocation_matrix, hover_forces


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_builtin_values(stage):
    assert stage.mass.mass_kg == 5.91
    assert stage.mass.weight_N == pytest.approx(57.98, abs=0.01)
    assert stage.force_law.gamma1_per_m == pytest.approx(123.25, abs=0.01)
    assert stage.dac.quantum_A == pytest.approx(2.77e-4, rel=1e-3)
    assert stage.home.pose == (0.0, 0.0, 50e-6, 0.0, 0.0, 0.0)
    assert stage.limits.planar_speed_mps == 0.0248


def test_hover_allocation_matches_model_md(stage):
    f = hover_forces(stage)
    assert f[:3] == pytest.approx([0, 0, 0], abs=1e-12)
    assert f[3:] == pytest.approx([19.74, 18.12, 20.12], abs=0.005)


def test_allocation_inverse_roundtrip(stage):
    T = allocation_matrix(stage)
    assert allocation_inverse(stage) @ T == pytest.approx(np.eye(6), abs=1e-12)


def test_tau_phi_is_eq17_repaired(stage):
    T = allocation_matrix(stage)
    # tau_phi = -l_Ax f_Ay + l_Bx f_By - l_Cy f_Cx
    assert T[5, :3] == pytest.approx([-0.0497, 0.0527, -0.0843])


def test_override_subset(tmp_path):
    s = load_stage(write(tmp_path, "[mass]\nmass_kg = 7.5\n"))
    assert s.mass.mass_kg == 7.5
    assert s.mass.inertia_kgm2 == (0.0357, 0.0261, 0.0561)
    assert s.source.endswith("s.toml")


@pytest.mark.slow
@pytest.mark.parametrize(
    "text, needle",
    [
        ("[mass]\nmas_kg = 3\n", "unknown key 'mass.mas_kg' (did you mean 'mass_kg'?)"),
        ("bogus = 1\n", "unknown key 'bogus'"),
        ("[mass]\nmass_kg = \"heavy\"\n", "key 'mass.mass_kg' must be a number"),
        ("[mass]\nmass_kg = -1.0\n", "key 'mass.mass_kg' must be positive"),
        ("[mass]\ninertia_kgm2 = [0.0357, 0.0, 0.0561]\n", "key 'mass.inertia_kgm2' Iyy must be positive"),
        ("[motors.C]\nlateral_axis = \"y\"\n", "key 'motors' give a singular force allocation"),
        ("[motors.B]\nx_m = -0.0497\n", "key 'motors' give a singular force allocation"),
        ("[limits.x]\nmin = 0.07\n", "key 'limits.x.min' (0.07) must be below limits.x.max"),
        ("[limits.z]\nmax = 2e-4\n", "key 'limits.z'"),
        ("[coils]\nnominal_current_A = 2.0\n", "key 'coils.nominal_current_A'"),
        ("[home]\npose = [0.1, 0, 5e-5, 0, 0, 0]\n", "key 'home.pose' x = 0.1 lies outside"),
        ("[mass\n", "not valid TOML"),
        ("[mass]\nmass_kg = 12.0\n", "key 'coils.max_current_A' (1.26 A) cannot levitate the platen: at hover motor C"),
        ("[sensors]\nvertical_at_motors = false\n", "key 'sensors.vertical_at_motors' must be true"),
        # issue 14: values outside the sane ranges (stage/bounds.py), parser limits, loops
        ("[noise]\nwhite_fraction = 1e-300\n", "key 'noise.white_fraction' must be 0 or at least 1e-4, got 1e-300"),
        ("[force_law]\npitch_m = 1e-300\n", "key 'force_law.pitch_m' = 1e-300 lies outside the sane range [0.001, 1] m"),
        ("[mass]\nmass_kg = 1e-300\n", "key 'mass.mass_kg' = 1e-300 lies outside the sane range [0.01, 1000] kg"),
        ("[controllers.z]\ngain = 1e300\n", "key 'controllers.z.gain' = 1e+300 lies outside"),
        ("[controllers.theta]\ngain = 1e-300\n", "key 'controllers.theta.gain' = 1e-300 lies outside"),
        ("[noise]\npeak_hz = 1e300\n", "key 'noise.peak_hz' = 1e+300 lies outside"),
        ("[noise]\npeak_hz = 4000.0\n", "key 'noise.peak_hz' (4000 Hz) must lie below the Nyquist frequency 2500 Hz"),
        ("[noise]\nquality = 1e300\n", "key 'noise.quality' = 1e+300 lies outside the sane range [0.5, 10000]"),
        ("[noise]\nseed = -1\n", "key 'noise.seed' = -1 lies outside the sane range [0, 9223372036854775807]"),
        ("[noise]\nlateral_rms_m = 1e300\n", "key 'noise.lateral_rms_m' = 1e+300 lies outside"),
        ("[mass]\ninertia_kgm2 = [0.0357, 1e300, 0.0561]\n", "key 'mass.inertia_kgm2' Iyy = 1e+300 lies outside"),
        ("[limits.x]\nvel = 1e300\n", "key 'limits.x.vel' = 1e+300 lies outside the sane range [1e-06, 10] m/s"),
        ("[dac]\nbits = " + "9" * 30 + "\n", "key 'dac.bits' = an integer of 30 digits lies outside the sane range [1, 24]"),
        ("[mass]\nmass_kg = " + "9" * 400 + "\n", "key 'mass.mass_kg' = an integer of 400 digits lies outside"),
        ("[noise]\nseed = " + "1" * 5000 + "\n", "not a usable TOML file: an integer has more than 4300 digits"),
        ("x = " + "[" * 5000 + "]" * 5000 + "\n", "not a usable TOML file: values nested too deep"),
        ("[sensors]\ninterferometer_resolution_m = 0.0\n", "must both be positive (sensors quantise) or both 0"),
        ("[controllers.x]\ngain = 0.01\n", "key 'controllers.x' (gain 0.01, zero 55.6904, pole 1134.22, integrator_zero 10) "
                                         "gives the x loop no gain crossover below Nyquist (2500 Hz)"),
        ("[controllers.z]\ngain = 1e12\n", "gives the z loop no gain crossover below Nyquist"),
        ('name = "two\\nlines"\n', "key 'name' must be at most 200 characters without control characters"),
    ],
)
def test_bad_stage_files(tmp_path, text, needle):
    p = write(tmp_path, text)
    with pytest.raises(StageError) as exc:
        load_stage(p)
    assert needle in str(exc.value)
    assert str(p) in str(exc.value)
    r = CliRunner().invoke(cli, ["stage", "--stage", str(p)])  # one line, exit 2
    assert r.exit_code == 2 and "Traceback" not in r.output and len(r.stderr.strip().splitlines()) == 1


def test_to_toml_roundtrip(tmp_path):
    s = load_stage(write(tmp_path, "[springs]\nkz_Npm = 3000.0\n"))
    text = to_toml(s)
    assert "built-in value 2382.0" in text
    again = load_stage(write(tmp_path, text, "again.toml"))
    assert again.springs.kz_Npm == 3000.0
    assert tomllib.loads(text)["mass"]["mass_kg"] == 5.91


def test_stage_cli(tmp_path):
    r = CliRunner().invoke(cli, ["stage"])
    assert r.exit_code == 0
    assert "mass_kg = 5.91" in r.output
    bad = write(tmp_path, "[mass]\nmass_kg = 0\n")
    r = CliRunner().invoke(cli, ["stage", "--stage", str(bad)])
    assert r.exit_code == 2
    assert f"{bad}: key 'mass.mass_kg' must be positive" in r.output


def test_every_command_has_help_with_example():
    runner = CliRunner()
    r = runner.invoke(cli, ["--help"])
    assert r.exit_code == 0
    import click

    names = cli.list_commands(click.Context(cli))
    assert "stage" in names
    for name in names:
        assert name in r.output
    for name in names:
        r = runner.invoke(cli, [name, "--help"])
        assert r.exit_code == 0, name
        assert "Example" in r.output, name
        assert "--stage" in r.output, name


def test_version():
    r = CliRunner().invoke(cli, ["--version"])
    assert r.exit_code == 0 and "0.1.0" in r.output
