"""Lowering: source -> IR, checked op by op against hand-computed values."""

from __future__ import annotations

import importlib.util
import math
import sys
import types
from dataclasses import dataclass

import pytest

from maglevctl import ir
from maglevctl.diagnostics import DiagnosticError
from maglevctl.lang import compile_text, load_program, lower, parse
from maglevctl.lang import ast


def compile_(stage, text, **kw):
    return compile_text(text, "t.prog", stage, **kw)


def codes(stage, text, **kw):
    with pytest.raises(DiagnosticError) as ei:
        compile_(stage, text, **kw)
    return [d.code for d in ei.value.diagnostics]


def test_starts_at_home_and_rel_moves_are_absolute(stage):
    p = compile_(stage, "move x=1mm y=2mm\nmove rel x=0.5mm z=-10um\nmove rel rz=1mrad\n")
    assert p.start_pose == stage.home.pose
    home_z = stage.home.pose[2]
    assert p.ops[0].target == (1e-3, 2e-3, home_z, 0.0, 0.0, 0.0)
    assert p.ops[1].target == pytest.approx((1.5e-3, 2e-3, home_z - 1e-5, 0, 0, 0), abs=1e-18)
    assert p.ops[2].target[5] == pytest.approx(1e-3) and p.ops[2].target[0] == pytest.approx(1.5e-3)


def test_units_convert_to_si_exactly_for_decimal_prefixes(stage):
    p = compile_(stage, "move x=10um y=50nm z=20um theta=100urad psi=0.01deg phi=-1mrad\n")
    assert p.ops[0].target[:3] == (1e-05, 5e-08, 2e-05)  # exact, not 9.999999999999999e-06
    assert p.ops[0].target[3] == pytest.approx(1e-4)
    assert p.ops[0].target[4] == pytest.approx(0.01 * math.pi / 180)
    assert p.ops[0].target[5] == -1e-3


def test_let_tuples_and_negation(stage):
    p = compile_(stage, "let p = 2mm\nlet o = (-p, p)\ngrid cols=2 rows=1 pitch=(p,p) origin=o\nmove x=-p\n")
    assert [op.target[:2] for op in p.ops] == [(-2e-3, 2e-3), (0.0, 2e-3), (-2e-3, 2e-3)]


def test_repeat_iterations_and_nesting(stage):
    p = compile_(stage, "repeat 2 {\n  move rel x=1mm\n  repeat 3 {\n    move rel y=1um\n  }\n}\n")
    assert len(p.ops) == 2 * (1 + 3)
    its = [(p.statement(op.origin).span.line, op.origin.iteration) for op in p.ops]
    assert its == [(2, 0), (4, 0), (4, 1), (4, 2), (2, 1), (4, 0), (4, 1), (4, 2)]
    assert p.ops[-1].target[0] == pytest.approx(2e-3) and p.ops[-1].target[1] == pytest.approx(6e-6)
    assert p.statements[p.ops[1].origin.stmt].text == "move rel y=1um"


def test_grid_serpentine_order_and_site_index(stage):
    p = compile_(stage, "grid cols=3 rows=2 pitch=(1mm,2mm) origin=(-1mm,0mm) order=serpentine dwell=5ms settle=20nm\n")
    moves = [op for op in p.ops if isinstance(op, ir.Move)]
    dwells = [op for op in p.ops if isinstance(op, ir.Expose)]
    xy = [(round(m.target[0] * 1e3, 9), round(m.target[1] * 1e3, 9)) for m in moves]
    assert xy == [(-1, 0), (0, 0), (1, 0), (1, 2), (0, 2), (-1, 2)]
    assert [m.origin.site for m in moves] == list(range(6)) == [d.origin.site for d in dwells]
    assert all(d.duration_s == 5e-3 and d.fixed and d.window_xy_m == 2e-8 for d in dwells)
    raster = compile_(stage, "grid cols=3 rows=2 pitch=1mm\n")
    assert [round(op.target[0] * 1e3, 9) for op in raster.ops] == [0, 1, 2, 0, 1, 2]
    assert len(raster.ops) == 6  # no dwell= means no dwell ops


def test_limits_tighten_per_axis_and_planar(stage):
    p = compile_(stage, "move x=1mm\nlimits speed=20mm/s accel=0.5m/s^2 jerk=20m/s^3 z.vel=1mm/s rx.acc=0.5rad/s^2\n"
                        "move x=2mm\n")
    before, after = p.ops[0].limits, p.ops[1].limits
    assert before.planar_speed_mps == stage.limits.planar_speed_mps
    assert after.planar_speed_mps == pytest.approx(0.02)
    assert after.vel[:3] == pytest.approx((0.02, 0.02, 1e-3))
    assert after.acc[:2] == (0.5, 0.5) and after.acc[3] == 0.5 and after.acc[4] == stage.limits.psi.acc
    assert after.jerk[:2] == (20.0, 20.0) and after.jerk[2] == stage.limits.z.jerk


def test_limits_cannot_loosen(stage):
    assert codes(stage, "limits speed=30mm/s\n") == ["E-loosen"]
    assert codes(stage, "limits speed=10mm/s\nlimits speed=20mm/s\n") == ["E-loosen"]
    compile_(stage, "limits speed=10mm/s\nlimits speed=10mm/s\n")  # equal is fine
    assert codes(stage, "limits z.jerk=21m/s^3\n") == ["E-loosen"]
    assert codes(stage, "limits speed=1rad/s\n") == ["E-dim"]


def test_circle_speed_from_omega_and_pose_follows_the_pattern(stage):
    p = compile_(stage, "circle center=(1mm,0mm) radius=5mm omega=0.5rad/s turns=1.25 start=90deg\nmove rel y=1mm\n")
    c = p.ops[0]
    assert isinstance(c, ir.Circle) and c.speed_mps == pytest.approx(2.5e-3) and c.start_rad == pytest.approx(math.pi / 2)
    # 1.25 turns from 90 deg ends at 180 deg: (1mm - 5mm, 0)
    assert p.ops[1].target[0] == pytest.approx(-4e-3) and p.ops[1].target[1] == pytest.approx(1e-3)


def test_issue_examples_are_errors_at_their_statement(stage):
    with pytest.raises(DiagnosticError) as ei:
        compile_(stage, "move x=1mm\ncircle center=(0mm,0mm) radius=5mm omega=10rad/s\nmove x=70mm\n"
                        "helix center=(0mm,0mm) radius=500um rise=150um omega=2.3rad/s\n")
    d = {x.code: x for x in ei.value.diagnostics}
    assert d["E-speed"].span.line == 2 and "50 mm/s" in d["E-speed"].message and "24.8 mm/s" in d["E-speed"].message
    ranges = [x for x in ei.value.diagnostics if x.code == "E-range"]
    assert [r.span.line for r in ranges] == [3, 4]
    assert "70 mm" in ranges[0].message and "60 mm" in ranges[0].message
    assert "200 µm" in ranges[1].message and "100 µm" in ranges[1].message


def test_helix_speed_is_3d_and_rise_is_followed(stage):
    p = compile_(stage, "move z=10um\nhelix center=(0mm,0mm) radius=500um turns=7 rise=70um omega=2.3rad/s\n")
    h = p.ops[1]
    vxy = 2.3 * 500e-6
    vz = 70e-6 / (7 * 2 * math.pi / 2.3)
    assert h.rise_m == pytest.approx(7e-5) and h.speed_mps == pytest.approx(math.hypot(vxy, vz))
    assert ir.end_pose(h, p.ops[0].target)[2] == pytest.approx(8e-5)


def test_star_and_sine(stage):
    p = compile_(stage, "star center=(0mm,0mm) points=5 outer=10mm inner=4mm speed=2.5mm/s\n"
                        "sine axis=ry amplitude=10urad freq=5Hz cycles=10\n")
    s, w = p.ops
    assert s.points == 5 and s.start_rad == pytest.approx(math.pi / 2) and s.speed_mps == 2.5e-3
    assert w.axis == 4 and w.amplitude == pytest.approx(1e-5) and w.cycles == 10.0
    # vertex 0 at x = 59 mm is inside the travel; shifted 2 mm it is not
    compile_(stage, "star center=(0mm,0mm) points=5 outer=59mm inner=4mm start=0deg speed=1mm/s\n")
    assert codes(stage, "star center=(2mm,0mm) points=5 outer=59mm inner=4mm start=0deg speed=1mm/s\n") == ["E-range"]


def test_every_node_and_argument_has_a_span():
    prog = parse("let a = 1mm\nrepeat 2 {\n  move rel x=a y=(1mm)\n}\n", "s.prog")
    let, rep = prog.body
    assert (let.span.line, let.name_span.col) == (1, 5)
    move = rep.body[0]
    assert rep.span.line == 2 and rep.end_span.line == 4
    x, y = move.args[1], move.args[2]
    assert isinstance(move, ast.Command) and move.args[0].value == ast.Ref("rel", move.args[0].span)
    assert (x.span.col, x.span.end_col, x.value.span.col) == (12, 15, 14)
    assert isinstance(y.value, ast.Tuple) and (y.value.span.col, y.value.span.end_col) == (18, 23)


def test_parse_reports_every_syntax_error(stage):
    with pytest.raises(DiagnosticError) as ei:
        parse("move x=(\nok_line x=1mm\nlet\nmove $\n", "s.prog")
    assert [d.span.line for d in ei.value.diagnostics] == [1, 3, 4]
    assert ei.value.sources == {"s.prog": "move x=(\nok_line x=1mm\nlet\nmove $\n"}
    prog = parse("move x=1mm\n", "s.prog")
    assert len(lower(prog, stage).ops) == 1


def test_broken_let_does_not_cascade(stage):
    with pytest.raises(DiagnosticError) as ei:
        compile_(stage, "let p = (1mm\nmove x=p\n")
    assert [d.code for d in ei.value.diagnostics] == ["E-syntax"]


def test_caps_fail_fast(stage):
    assert codes(stage, "repeat 1000000000 {\n  repeat 1000000000 {\n    move rel x=1nm\n  }\n}\n") == ["E-too-large"]
    assert codes(stage, "repeat 1000000000 {\n}\n") == ["E-too-large"]
    assert codes(stage, "grid cols=1000 rows=1000 pitch=1um\nmove x=70mm\n") == ["E-too-large", "E-range"]


def test_sites_csv(tmp_path, stage):
    (tmp_path / "s.csv").write_text("col,row,x_mm,y_mm\n0,0,-1.5,2\n1,0,1.5,2\n", encoding="utf-8")
    (tmp_path / "p.prog").write_text('sites "s.csv" dwell=20ms settle=20nm\n', encoding="utf-8")
    p = load_program(tmp_path / "p.prog", stage)
    assert [op.target[:2] for op in p.ops if isinstance(op, ir.Move)] == [(-1.5e-3, 2e-3), (1.5e-3, 2e-3)]
    assert [op.origin.site for op in p.ops] == [0, 0, 1, 1]
    assert str(tmp_path / "s.csv") in p.sources
    (tmp_path / "q.csv").write_text("x_mm,y_mm\n1,1\n", encoding="utf-8")  # col,row optional
    assert len(compile_(stage, 'sites "q.csv"\n', base_dir=tmp_path).ops) == 1


def test_missing_program_file_is_a_diagnostic(tmp_path, stage):
    with pytest.raises(DiagnosticError) as ei:
        load_program(tmp_path / "none.prog", stage)
    assert ei.value.diagnostics[0].code == "E-file" and "none.prog" in ei.value.diagnostics[0].message


@dataclass
class _Site:
    col: int
    row: int
    x_m: float
    y_m: float


def _fake_grid(monkeypatch, sites, unreachable=(), error=None):
    calls = []

    class GridError(ValueError):
        pass

    def plan_wafer(stage, **kw):
        calls.append(kw)
        if error:
            raise GridError(error)
        return types.SimpleNamespace(sites=list(sites), unreachable=list(unreachable))

    grid = types.ModuleType("maglevctl.grid")
    layout = types.ModuleType("maglevctl.grid.layout")
    layout.GridError, layout.plan_wafer = GridError, plan_wafer
    grid.layout = layout
    monkeypatch.setitem(sys.modules, "maglevctl.grid", grid)
    monkeypatch.setitem(sys.modules, "maglevctl.grid.layout", layout)
    return calls


def test_wafer_lowers_through_plan_wafer(monkeypatch, stage):
    calls = _fake_grid(monkeypatch, [_Site(0, 0, 0.0, 0.0), _Site(1, 0, 0.01, 0.0)])
    p = compile_(stage, "wafer diameter=100mm field=(10mm,12mm) edge=3mm scribe=0.1mm order=raster dwell=20ms "
                        "settle=20nm flat=notch offset=(1mm,0mm)\n")
    assert calls == [dict(diameter_m=0.1, field_m=(0.01, 0.012), scribe_m=1e-4, edge_m=3e-3, flat="none", notch=True,
                          offset=(1e-3, 0.0), order="raster", wafer_offset_m=(0.0, 0.0), die_m=None, die_scribe_m=0.0,
                          partial="skip")]
    assert [type(op).__name__ for op in p.ops] == ["Move", "Expose", "Move", "Expose"]
    assert p.ops[2].target[0] == 0.01 and p.ops[3].origin.site == 1


def test_wafer_errors_from_the_layout(monkeypatch, stage):
    _fake_grid(monkeypatch, [_Site(0, 0, 0.0, 0.0)], unreachable=[_Site(7, 0, 0.07, 0.0)] * 3)
    with pytest.raises(DiagnosticError) as ei:
        compile_(stage, "wafer diameter=150mm field=10mm edge=3mm\n")
    assert ei.value.diagnostics[0].code == "E-range" and "3 wafer sites" in ei.value.diagnostics[0].message
    _fake_grid(monkeypatch, [], error="field larger than wafer")
    assert codes(stage, "wafer diameter=100mm field=10mm edge=3mm\n") == ["E-grid"]


def test_every_example_in_the_language_doc_compiles(stage):
    import re
    from pathlib import Path

    doc = (Path(__file__).parent.parent / "docs" / "language.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```\n(.*?)```", doc, flags=re.S)
    checked = 0
    for block in blocks:
        if "error[" in block or block.lstrip().startswith("sites"):
            continue  # rendered output; needs a CSV file
        if block.lstrip().startswith("wafer") and importlib.util.find_spec("maglevctl.grid") is None:
            continue  # the layout library is integrated separately
        compile_(stage, block)
        checked += 1
    assert checked >= 11


def test_grid_range_error_names_each_axis_travel_of_an_asymmetric_stage(tmp_path):
    """With x and y travels that differ, the message gives both (it gave the x range as 'x, y')."""
    from maglevctl.stage import load_stage

    toml = tmp_path / "narrow.toml"
    toml.write_text("[limits.x]\nmin = -0.03\nmax = 0.03\n", encoding="utf-8")
    narrow = load_stage(toml)
    with pytest.raises(DiagnosticError) as ei:
        compile_(narrow, "grid cols=9 rows=9 pitch=10mm origin=(-40mm,-40mm)\n")
    (d,) = ei.value.diagnostics
    assert d.code == "E-range"
    assert d.message == "18 of 81 grid sites are outside the travel x in [-30 mm, 30 mm], y in [-60 mm, 60 mm]"


def test_site_indices_are_unique_across_site_statements(stage):
    """Every exposure site of the program has its own index, in the order the sites are run:
    run tells sites apart by a change of index, so a 'site' followed by a 'grid' (both 0) or a
    one-site grid in a repeat (0, 0) used to be reported as one merged site."""
    text = ("site x=1mm y=1mm dwell=10ms\n"
            "grid cols=2 rows=1 pitch=5mm origin=(0mm,0mm) dwell=10ms\n"
            "site x=3mm y=3mm\n"
            "repeat 2 {\n  grid cols=1 rows=1 pitch=1mm origin=(-2mm,0mm) dwell=10ms\n}\n")
    p = compile_(stage, text)
    moves = [op for op in p.ops if isinstance(op, ir.Move)]
    assert [m.origin.site for m in moves] == [0, 1, 2, 3, 4, 5]
    assert [m.target[:2] for m in moves] == [(1e-3, 1e-3), (0.0, 0.0), (5e-3, 0.0), (3e-3, 3e-3),
                                             (-2e-3, 0.0), (-2e-3, 0.0)]
    assert all(d.origin.site == m.origin.site for m, d in zip(moves[:3], [op for op in p.ops if isinstance(op, ir.Dwell)]))


def test_one_value_tuple_message_is_singular(stage):
    with pytest.raises(DiagnosticError) as ei:
        compile_(stage, "circle center=(0mm) radius=1mm speed=1mm/s\n")
    assert ei.value.diagnostics[0].message == "center must be a pair (a, b), got 1 value"
