"""cli.common.LengthParam: the one length option type of run (--settle) and grid (--wafer,
--field, --scribe, --edge, --flat, --offset, --wafer-offset), with its messages."""

import click
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli, common, grid_cmd, run_cmd


def test_run_and_grid_share_the_one_length_type():
    settle = next(p for p in run_cmd.run.params if p.name == "settle_m")
    assert type(settle.type) is common.LengthParam and settle.type.positive
    for name in ("wafer", "scribe", "edge"):
        opt = next(p for p in grid_cmd.grid.params if p.name == name)
        assert type(opt.type) is common.LengthParam and not opt.type.positive
    assert not hasattr(grid_cmd, "_length") and not hasattr(run_cmd, "LengthParam")  # run takes it from loop_options


@pytest.mark.parametrize("text, hint, want", [
    ("50nm", None, 50e-9), (" 2.5mm ", None, 2.5e-3), ("1e-3m", None, 1e-3),
    ("10", "mm", 10e-3), ("1e1", "um", 10e-6), ("-3", "mm", -3e-3), ("10um", "mm", 10e-6),
])
def test_parse_with_a_unit_hint(text, hint, want):
    assert common.LengthParam().parse(text, unit_hint=hint) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("text, sep, want", [
    ("10mmx12mm", "x", (10e-3, 12e-3)), ("10x12mm", "x", (10e-3, 12e-3)), ("1,2mm", ",", (1e-3, 2e-3)),
    ("2.5mm,0mm", ",", (2.5e-3, 0.0)), ("500umx1mm", "x", (0.5e-3, 1e-3)),
])
def test_parse_pair(text, sep, want):
    assert common.LengthParam().parse_pair(text, sep, "--x") == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("call, message", [
    (lambda t: t.parse("10"), "'10' is a plain number, expected a length"),
    (lambda t: t.parse("10s"), "'10s' is a time, expected a length"),
    (lambda t: t.parse("10qq"), "unknown unit 'qq'"),
    (lambda t: t.parse_pair("10mmx12", "x", "--field"), "'12' is a plain number, expected a length"),
    (lambda t: t.parse_pair("10xx12mm", "x", "--field"),
     "--field must be two lengths separated by 'x', e.g. 10mmx12mm; got '10xx12mm'"),
    (lambda t: common.LengthParam(positive=True).parse("0nm"), "must be positive, got 0nm"),
    (lambda t: common.LengthParam(positive=True).parse("-5nm"), "must be positive, got -5nm"),
])
def test_messages(call, message):
    with pytest.raises(click.BadParameter) as ei:
        call(common.LengthParam())
    assert ei.value.message == message


@pytest.mark.parametrize("argv, message", [
    (["run", "p.prog", "--settle", "0nm"], "Error: Invalid value for '--settle': must be positive, got 0nm"),
    (["run", "p.prog", "--settle", "20"], "Error: Invalid value for '--settle': '20' is a plain number, expected a length"),
    (["grid", "--wafer", "100mm", "--field", "10mmx12"], "Error: Invalid value for '--field': '12' is a plain number, expected a length"),
    (["grid", "--wafer", "100", "--field", "10mm"], "Error: Invalid value for '--wafer': '100' is a plain number, expected a length"),
    (["grid", "--wafer", "100mm", "--field", "10mm", "--wafer-offset", "1mm"],
     "Error: Invalid value for '--wafer-offset': --wafer-offset must be two lengths separated by ',', e.g. 10mm,12mm; got '1mm'"),
])
def test_cli_messages_exit_2(tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p.prog").write_text("move x=1mm\n")
    r = CliRunner().invoke(cli, argv)
    assert r.exit_code == 2 and r.stderr.rstrip().splitlines()[-1] == message


@pytest.mark.slow
def test_unit_hint_in_the_grid_command():
    a = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10x12mm", "--offset", "1,2mm", "--format", "json"])
    b = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10mmx12mm", "--offset", "1mm,2mm", "--format", "json"])
    assert a.exit_code == b.exit_code == 0 and a.stdout == b.stdout
