"""sweep --vary (issue 16): keys checked against the stage schema, every SPEC form, the
draws' independence of N and of the other keys, and the usage errors (exit 2)."""

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.stage.description import load_stage, to_dict
from maglevctl.sweep.keys import SpecError, lookup
from maglevctl.sweep.spec import draw, grid_size, parse, parse_all


@pytest.fixture(scope="module")
def nominal():
    return to_dict(load_stage())


def test_keys_take_type_and_unit_from_the_schema():
    k = lookup("mass.mass_kg")
    assert (k.kind, k.unit, k.ordered) == ("float", "kg", True)
    assert (lookup("noise.seed").kind, lookup("noise.seed").ordered) == ("int", False)
    k = lookup("mass.inertia_kgm2[2]")
    assert (k.path, k.index, k.unit, k.suffix) == (("mass", "inertia_kgm2"), 2, "kg m^2", "kgm2")
    assert lookup("sensors.vertical_range_m[1]").unit == "m"
    assert lookup("coils.transform").kind == "str" and not lookup("coils.transform").ordered


@pytest.mark.parametrize("key, message", [
    ("mass.mas_kg", "unknown stage key 'mass.mas_kg' (did you mean 'mass.mass_kg'?)"),
    ("massx.mass_kg", "unknown stage key 'massx' (did you mean 'mass'?)"),
    ("limits.x.vel", "'limits.x.vel' is a limit of the plan"),
    ("home.pose[0]", "'home.pose[0]' is the home pose"),
    ("controllers.x.gain", "'controllers.x.gain' belongs to the controller, which stays nominal"),
    ("mass", "'mass' is a table; vary one of its keys, e.g. mass.mass_kg"),
    ("mass.inertia_kgm2", "'mass.inertia_kgm2' is a list of 3: vary one entry, e.g. mass.inertia_kgm2[0]"),
    ("mass.inertia_kgm2[3]", "index 3 is past the end of a list of 3 (0..2)"),
    ("mass.mass_kg[0]", "'mass.mass_kg' is not a list; leave out the [0]"),
    ("mass.mass_kg.x", "'mass.mass_kg' is a value, not a table"),
])
def test_bad_keys(key, message):
    with pytest.raises(SpecError) as ei:
        lookup(key)
    assert message in str(ei.value)


def test_spec_forms(nominal):
    v = parse("mass.mass_kg=5.91kg±2%", nominal)
    assert (v.kind, v.a) == ("normal", 5.91) and v.b == pytest.approx(0.1182, rel=1e-12)
    v = parse("mass.mass_kg=±0.1kg", nominal)  # around the nominal
    assert (v.kind, v.a, v.b) == ("normal", 5.91, 0.1)
    v = parse("mass.mass_kg=+-100g", nominal)
    assert (v.a, v.b) == (5.91, pytest.approx(0.1, rel=1e-12))
    assert parse("noise.lateral_rms_m=normal(10nm,2nm)", nominal).b == pytest.approx(2e-9, rel=1e-12)
    v = parse("mass.mass_kg=uniform(5.8kg,6kg)", nominal)
    assert (v.kind, v.a, v.b) == ("uniform", 5.8, 6.0)
    v = parse("noise.seed=0..1000", nominal)
    assert (v.kind, v.a, v.b) == ("range", 0, 1000)
    v = parse("springs.kz_Npm=[2000,2382Npm]", nominal)  # a bare number, or the unit as the name spells it
    assert (v.kind, v.values) == ("list", (2000.0, 2382.0))
    assert parse("coils.transform=[power_invariant,amplitude_invariant]", nominal).values[1] == "amplitude_invariant"
    assert parse("mass.use_products=[true,false]", nominal).values == (True, False)
    assert parse("mass.mass_kg=6.03kg", nominal).values == (6.03,)  # a single value: every sample


@pytest.mark.parametrize("arg, message", [
    ("mass.mass_kg", "'mass.mass_kg' must be KEY=SPEC"),
    ("mass.mass_kg=", "mass.mass_kg: the SPEC after '=' is empty"),
    ("mass.mass_kg=5.91±2%", "'5.91' is a plain number, expected a mass (mass.mass_kg is in kg)"),
    ("mass.mass_kg=5.91s±2%", "'5.91s' is a time, expected a mass"),
    ("mass.mass_kg=5.91kg±2qq", "unknown unit 'qq'"),
    ("mass.mass_kg=0..10", "LO..HI is a range of integers, but mass.mass_kg is a number: use uniform(LO,HI)"),
    ("noise.seed=normal(1,2)", "normal() draws real numbers, but noise.seed is an integer"),
    ("noise.seed=±2%", "a tolerance ± draws real numbers, but noise.seed is an integer"),
    ("noise.seed=1.5", "'1.5' is not an integer (noise.seed is an integer key)"),
    ("noise.seed=10..1", "the range 10..1 is empty"),
    ("mass.mass_kg=uniform(6kg,5kg)", "uniform(LO,HI) needs LO below HI, got 6kg and 5kg"),
    ("mass.mass_kg=normal(5kg,-1kg)", "the standard deviation must not be negative, got -1kg"),
    ("mass.mass_kg=normal(5kg)", "normal takes two values: normal(MEAN,SD)"),
    ("mass.mass_kg=gauss(5kg,1kg)", "unknown distribution 'gauss'"),
    ("mass.mass_kg=5.91kg±-2%", "the tolerance must not be negative, got -2%"),
    ("sensors.x_beam_y_m=±2%", "2% of a nominal 0 is 0: give the tolerance in units"),
    ("mass.mass_kg=[]", "the list is empty"),
    ("mass.mass_kg=[5kg,,6kg]", "the list has an empty entry"),
    ("coils.transform=uniform(1,2)", "uniform() draws numbers, but coils.transform is a string: give a list"),
    ("mass.use_products=[yes]", "'yes' is not true or false"),
    ("springs.kz_Npm=2000N", "'2000N' is not a number in N/m"),
])
def test_bad_specs_name_the_key_and_the_problem(nominal, arg, message):
    with pytest.raises(SpecError) as ei:
        parse(arg, nominal)
    assert message in str(ei.value)


def test_a_key_varied_twice(nominal):
    with pytest.raises(SpecError, match="mass.mass_kg is varied twice"):
        parse_all(["mass.mass_kg=±1%", "mass.mass_kg=±2%"], nominal)


@pytest.mark.slow
def test_draws_depend_on_seed_index_and_key_alone(nominal):
    a = parse_all(["mass.mass_kg=5.91kg±2%", "noise.seed=0..1000"], nominal)
    b = parse_all(["noise.seed=0..1000", "springs.kz_Npm=[2000,2400]", "mass.mass_kg=5.91kg±2%"], nominal)
    for i in (0, 1, 17, 63):
        pa, oa = draw(a, 7, i, nominal)
        pb, _ = draw(b, 7, i, nominal)
        assert pa["mass.mass_kg"] == pb["mass.mass_kg"] and pa["noise.seed"] == pb["noise.seed"]
        assert oa == {"mass": {"mass_kg": pa["mass.mass_kg"]}, "noise": {"seed": pa["noise.seed"]}}
        assert type(pa["noise.seed"]) is int and type(pa["mass.mass_kg"]) is float  # what the stage loader takes
    assert draw(a, 7, 3, nominal) != draw(a, 8, 3, nominal)
    masses = np.array([draw(a, 0, i, nominal)[0]["mass.mass_kg"] for i in range(2000)])
    assert masses.mean() == pytest.approx(5.91, abs=4 * 0.1182 / np.sqrt(2000))
    assert masses.std() == pytest.approx(0.1182, rel=0.1)
    seeds = [draw(a, 0, i, nominal)[0]["noise.seed"] for i in range(2000)]
    assert min(seeds) >= 0 and max(seeds) <= 1000 and len(set(seeds)) > 800


def test_grid_point_i_mod_G_last_list_fastest(nominal):
    vs = parse_all(["springs.kz_Npm=[1,2]", "mass.mass_kg=±1%", "noise.seed=[5,6,7]"], nominal)
    assert grid_size(vs) == 6
    got = [(p["springs.kz_Npm"], p["noise.seed"]) for p in (draw(vs, 0, i, nominal)[0] for i in range(7))]
    assert got == [(1.0, 5), (1.0, 6), (1.0, 7), (2.0, 5), (2.0, 6), (2.0, 7), (1.0, 5)]


def test_a_list_entry_writes_the_whole_list(nominal):
    vs = parse_all(["mass.inertia_kgm2[2]=[0.06]", "mass.inertia_kgm2[0]=[0.04]"], nominal)
    _, over = draw(vs, 0, 0, nominal)
    assert over == {"mass": {"inertia_kgm2": [0.04, nominal["mass"]["inertia_kgm2"][1], 0.06]}}


@pytest.mark.parametrize("argv, message", [
    ([], "give at least one --vary KEY=SPEC"),
    (["--vary", "mass.mas_kg=±1%"], "Invalid value for --vary: unknown stage key 'mass.mas_kg'"),
    (["--vary", "mass.mass_kg=5.91±2%"], "Invalid value for --vary: mass.mass_kg=5.91±2%: '5.91' is a plain number"),
    (["--vary", "mass.mass_kg=±2%"], "Invalid value for --samples: give --samples N"),
    (["--vary", "mass.mass_kg=normal(1kg,5kg)", "--samples", "8"],
     "sweep sample 4: key 'mass.mass_kg' must be positive, got -0.43"),
    (["--vary", "sensors.vertical_at_motors=[false]"], "sweep sample 0: key 'sensors.vertical_at_motors' must be true"),
    (["--vary", "mass.mass_kg=[6kg]", "--resume"], "Invalid value for --resume: only applies with --out"),
    (["--vary", "mass.mass_kg=[6kg]", "--scheduler", "tcp://127.0.0.1:1"],
     "Invalid value for --scheduler: only applies with --executor dask"),
    (["--vary", "mass.mass_kg=[6kg]", "--out", "rows.csv"], "Invalid value for --out: 'rows.csv' must end in .parquet"),
    (["--vary", "mass.mass_kg=[6kg]", "--plot", "p.gif"], "Invalid value for --plot: 'p.gif' must end in .png or .svg or .pdf"),
    (["--vary", "mass.mass_kg=[6kg]", "--workers", "2"], "Invalid value for --workers: the serial executor has one worker"),
])
def test_cli_usage_errors_exit_2(tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p.prog").write_text("move x=1mm\n")
    r = CliRunner().invoke(cli, ["sweep", "p.prog", *argv])
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert "Traceback" not in r.output
    assert not list(tmp_path.glob("*.parquet"))  # nothing ran, nothing written


def test_missing_program_exit_2_and_bad_program_exit_1(tmp_path):
    r = CliRunner().invoke(cli, ["sweep", str(tmp_path / "none.prog"), "--vary", "mass.mass_kg=[6kg]"])
    assert r.exit_code == 2 and "cannot read program" in r.output
    bad = tmp_path / "bad.prog"
    bad.write_text("move x=200mm\n")
    r = CliRunner().invoke(cli, ["sweep", str(bad), "--vary", "mass.mass_kg=[6kg]"])
    assert r.exit_code == 1 and "error[" in r.output
