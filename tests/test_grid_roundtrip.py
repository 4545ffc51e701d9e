"""grid -> prog -> check -> run, and the `wafer` statement against `maglevctl grid`."""

import json

import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.grid import plan_wafer
from maglevctl.lang import compile_text


def test_prog_check_run_round_trip(tmp_path):
    prog = tmp_path / "w.prog"
    r = CliRunner().invoke(cli, ["grid", "--wafer", "50mm", "--field", "10mm", "--edge", "3mm", "--order", "fastest",
                                 "--format", "prog", "--dwell", "300ms", "-o", str(prog)])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(cli, ["check", str(prog), "--json"])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(cli, ["grid", "--wafer", "50mm", "--field", "10mm", "--edge", "3mm", "--order", "fastest",
                                 "--format", "json"])
    layout = json.loads(r.stdout)
    r = CliRunner().invoke(cli, ["run", str(prog), "--json", "--ideal", "--feedforward", "--settle", "300nm"])
    assert r.exit_code == 0, r.output
    run = json.loads(r.stdout)
    assert len(run["sites"]) == layout["count"] > 0
    for site, want in zip(run["sites"], layout["sites"]):
        assert site["x_m"] * 1e3 == pytest.approx(want["x_mm"], abs=1e-6)
        assert site["y_m"] * 1e3 == pytest.approx(want["y_mm"], abs=1e-6)
        # a fixed dwell: the wait for in-position and the exposure share its 300 ms
        assert site["settle_s"] + site["expose_s"] == pytest.approx(0.3, abs=2.01e-4)
    # the move times run reports are the compiler's, which grid summed up for its order
    assert sum(s["move_s"] for s in run["sites"][1:]) == pytest.approx(layout["move_time_s"], abs=1e-6)
    # with feedforward the ideal loop settles into +-300 nm within the 300 ms dwell (measured ~0.2 s)
    assert all(s["settle_s"] is not None for s in run["sites"])


def test_wafer_statement_expands_to_the_grid_command_sites(stage):
    text = "wafer diameter=100mm field=(10mm,10mm) edge=3mm order=serpentine dwell=20ms settle=20nm\n"
    prog = compile_text(text, "w.prog", stage)
    layout = plan_wafer(stage, 100e-3, (10e-3, 10e-3), edge_m=3e-3, order="serpentine")
    moves = [op for op in prog.ops if type(op).__name__ == "Move"]
    got = [v for m in moves for v in m.target[:2]]
    assert got == pytest.approx([v for s in layout.sites for v in (s.x_m, s.y_m)], abs=1e-12)
    assert [m.origin.site for m in moves] == list(range(layout.count))
    dwells = [op for op in prog.ops if type(op).__name__ == "Expose"]
    assert len(dwells) == layout.count and all(d.fixed and d.window_xy_m == pytest.approx(20e-9) for d in dwells)


@pytest.mark.slow
def test_wafer_partial_expose_has_the_grid_commands_sites(stage):
    """wafer ... die= partial=expose exposes the partial fields that hold a complete die, as
    `maglevctl grid --die ... --partial expose` lays them out."""
    text = "wafer diameter=100mm field=(10mm,10mm) edge=3mm die=(4.95mm,4.95mm) die_scribe=0.1mm partial=expose expose=50ms\n"
    prog = compile_text(text, "w.prog", stage)
    moves = [op.target[:2] for op in prog.ops if type(op).__name__ == "Move"]
    r = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10mm", "--edge", "3mm", "--die", "4.95mm",
                                 "--die-scribe", "0.1mm", "--partial", "expose", "--format", "json"])
    lay = json.loads(r.stdout)
    assert len(moves) == len(lay["sites"]) > lay["count"] == 54  # the 54 complete fields and the partial ones
    assert [v for m in moves for v in m] == pytest.approx([v for s in lay["sites"] for v in (s["x_mm"] * 1e-3,
                                                                                           s["y_mm"] * 1e-3)], abs=1e-12)


def test_unreachable_wafer_is_an_error(stage):
    from maglevctl.diagnostics import DiagnosticError

    with pytest.raises(DiagnosticError) as exc:
        compile_text("wafer diameter=150mm field=(10mm,10mm) edge=3mm\n", "big.prog", stage)
    assert any(d.code == "E-range" and ("unreachable" in d.message or "outside" in d.message)
               for d in exc.value.diagnostics)


def test_tiny_fields_are_refused_before_allocating(stage):
    # 10 um fields on 100 mm would be 1e8 cells (GBs of arrays); a hypothesis fuzz run found it
    from maglevctl.diagnostics import DiagnosticError
    from maglevctl.grid.layout import GridError

    with pytest.raises(GridError, match="at most 300,000"):
        plan_wafer(stage, 100e-3, (10e-6, 10e-6), edge_m=3e-3)
    with pytest.raises(DiagnosticError):
        compile_text("wafer diameter=100mm field=(10um,10um) edge=3mm\n", "w.prog", stage)


def test_offset_search_finds_narrow_plateaus(stage):
    # an independent brute-force counter finds 146 complete 5 mm fields on a 75 mm wafer
    # (1 mm edge, SEMI flat) at offset (2.46, 2.69) mm; the 32 x 32 grid alone found 145
    lay = plan_wafer(stage, 75e-3, (5e-3, 5e-3), edge_m=1e-3, offset="auto")
    assert lay.count == 146
    given = plan_wafer(stage, 75e-3, (5e-3, 5e-3), edge_m=1e-3, offset=lay.offset_m)
    assert given.count == 146


def test_the_800ms_dwell_lets_the_paper_loop_settle(tmp_path):
    """`grid --format prog --dwell 800ms` (the measured dwell of DEFAULT_DWELL_S), run as a user
    would (noise on, feedback only, run's default +-50 nm window): every site settles within
    its dwell. A 20 ms dwell reported 'never' for every site."""
    from maglevctl.grid.formats import DEFAULT_DWELL_S

    prog = tmp_path / "g.prog"
    dwell = f"{DEFAULT_DWELL_S * 1e3:g}ms"
    r = CliRunner().invoke(cli, ["grid", "--wafer", "50mm", "--field", "10mm", "--format", "prog", "--dwell", dwell,
                                 "-o", str(prog)])
    assert r.exit_code == 0, r.output
    assert f"dwell={dwell}" in prog.read_text()
    r = CliRunner().invoke(cli, ["run", str(prog), "--json"])
    assert r.exit_code == 0, r.output
    sites = json.loads(r.stdout)["sites"]
    assert len(sites) == 9
    for s in sites:
        assert s["status"] == "exposed" and s["settle_s"] is not None, s
        assert s["settle_s"] + s["expose_s"] == pytest.approx(DEFAULT_DWELL_S, abs=2.01e-4)
        # the margin the default promises: some of the dwell is left settled for the exposure
        assert s["expose_s"] > 0.1, s


def test_default_prog_exposes_every_site_in_spec(tmp_path):
    """`grid --format prog` with no --expose or --dwell writes exposure semantics (expose=50ms);
    `check` accepts it and `run` exposes every site (the stage waits until it is in position)."""
    prog = tmp_path / "g.prog"
    r = CliRunner().invoke(cli, ["grid", "--wafer", "50mm", "--field", "10mm", "--format", "prog", "-o", str(prog)])
    assert r.exit_code == 0, r.output
    assert "expose=50ms" in prog.read_text()
    assert CliRunner().invoke(cli, ["check", str(prog)]).exit_code == 0
    r = CliRunner().invoke(cli, ["run", str(prog), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert len(out["sites"]) == 9 and all(s["status"] == "exposed" for s in out["sites"])
    assert all(s["expose_s"] == pytest.approx(0.05, abs=2.01e-4) for s in out["sites"])


@pytest.mark.slow
def test_fem_job_on_100mm_compiles_checks_runs_and_reports_dose_and_focus(tmp_path):
    """Issue 15's done-when: a FEM job on a 100 mm wafer compiles, checks and runs, and `run`
    reports each site's dose and focus (sites[i].dose_mJcm2, sites[i].focus_m)."""
    prog, lay = tmp_path / "fem.prog", tmp_path / "fem.json"
    fem = ["grid", "--wafer", "100mm", "--field", "10mm", "--fem-dose", "20mJ/cm^2:2mJ/cm^2",
           "--fem-focus=-0.3um:0.1um", "--irradiance", "400mW/cm^2"]
    r = CliRunner().invoke(cli, [*fem, "--format", "prog", "-o", str(prog)])
    assert r.exit_code == 0, r.output
    assert CliRunner().invoke(cli, [*fem, "--format", "json", "-o", str(lay)]).exit_code == 0
    want = json.loads(lay.read_text())["sites"]
    assert CliRunner().invoke(cli, ["compile", str(prog), "-o", str(tmp_path / "fem.npz")]).exit_code == 0
    assert CliRunner().invoke(cli, ["check", str(prog)]).exit_code == 0
    r = CliRunner().invoke(cli, ["run", str(prog), "--json"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout)["sites"]
    assert len(got) == len(want) > 0
    for g, w in zip(got, want):
        assert g["dose_mJcm2"] == pytest.approx(w["dose_mJcm2"]) and g["focus_m"] == pytest.approx(w["focus_m"])
        assert g["expose_s"] == pytest.approx(w["expose_s"], abs=2.01e-4)
