"""`maglevctl grid`: exit codes, messages, outputs."""

import json

import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.grid import formats
from maglevctl.grid.g85 import read_g85


def run(*args):
    return CliRunner().invoke(cli, ["grid", *args])


def test_csv_to_stdout_summary_to_stderr():
    r = run("--wafer", "100mm", "--field", "10mm", "--edge", "3mm", "--flat", "none", "--offset", "center")
    assert r.exit_code == 0, r.output
    rows = formats.read_csv(r.stdout)
    assert len(rows) == 49  # hand count in test_grid_layout
    assert "complete fields: 49" in r.stderr
    for order in ("raster", "serpentine", "fastest"):
        assert f"move time {order}:" in r.stderr
    assert "unreachable:     0 of 49" in r.stderr


@pytest.mark.slow
def test_output_file_and_plot(tmp_path):
    out, png = tmp_path / "w.json", tmp_path / "w.png"
    r = run("--wafer", "100mm", "--field", "10mmx12mm", "--scribe", "0.1mm", "--order", "fastest",
            "--format", "json", "-o", str(out), "--plot", str(png))
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert d["order"] == "fastest" and d["count"] == len(d["sites"])
    assert d["move_times_s"]["fastest"] <= d["move_times_s"]["serpentine"]
    assert f"complete fields: {d['count']}" in r.stdout  # summary on stdout with -o
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp files left


@pytest.mark.slow
def test_g85_and_prog(tmp_path):
    r = run("--wafer", "75mm", "--field", "5mm", "--notch", "--format", "g85")
    assert r.exit_code == 0, r.output
    assert read_g85(r.stdout)["bins"][1] > 0
    p = tmp_path / "w.prog"
    r = run("--wafer", "100mm", "--field", "10mm", "--format", "prog", "--dwell", "50ms", "-o", str(p))
    assert r.exit_code == 0, r.output
    assert "dwell=50ms" in p.read_text()


@pytest.mark.slow
def test_prog_with_unreachable_sites_is_an_error(tmp_path):
    p = tmp_path / "w.prog"
    r = run("--wafer", "150mm", "--field", "10mm", "--format", "prog", "-o", str(p))
    assert r.exit_code == 1
    assert "error: wafer too big for the stage:" in r.stderr and "complete fields lie outside" in r.stderr
    assert not p.exists()


@pytest.mark.slow
def test_csv_with_unreachable_sites_warns():
    # half-x puts field centres at x = +-65 mm; centred ones would end exactly on +-60 mm (reachable)
    r = run("--wafer", "150mm", "--field", "10mm", "--offset", "half-x")
    assert r.exit_code == 0
    assert "warning: wafer too big for the stage: 6 of 138" in r.stderr
    assert "they are left out of the exposure order and the move times" in r.stderr
    # the csv is the exposure order: the 132 reachable sites; the summary names the other 6
    rows = formats.read_csv(r.stdout)
    assert len(rows) == 132 and all(abs(x) <= 60 and abs(y) <= 60 for _, _, x, y in rows)
    assert "unreachable:     6 of 138" in r.stderr and "not in the order or the move times" in r.stderr
    assert r.stderr.count("  unreachable col ") == 6 and "unreachable col   6 row   0 at x   65.0000 mm" in r.stderr


@pytest.mark.slow
def test_json_lists_unreachable_sites_apart():
    r = run("--wafer", "150mm", "--field", "10mm", "--offset", "half-x", "--order", "fastest", "--format", "json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert (d["count"], d["reachable"], d["unreachable"]) == (138, 132, 6)
    assert len(d["sites"]) == 132 and all(abs(s["x_mm"]) <= 60 for s in d["sites"])
    assert sorted((u["col"], u["row"], u["x_mm"]) for u in d["unreachable_sites"]) == sorted(
        (c, r_, 65.0 if c > 0 else -65.0) for c in (-7, 6) for r_ in (-1, 0, 1))
    assert not {(u["col"], u["row"]) for u in d["unreachable_sites"]} & {(s["col"], s["row"]) for s in d["sites"]}


@pytest.mark.slow
def test_wafer_offset_counts_unreachable_sites():
    # 100 mm wafer 20 mm right: field (4, 0) sits at 60 mm, on the travel limit (reachable);
    # 25 mm right it sits at 65 mm: 1 of 49 unreachable (see test_grid_layout)
    r = run("--wafer", "100mm", "--field", "10mm", "--offset", "center", "--flat", "none", "--wafer-offset", "20mm,0mm")
    assert r.exit_code == 0 and "warning" not in r.stderr
    r = run("--wafer", "100mm", "--field", "10mm", "--offset", "center", "--flat", "none", "--wafer-offset", "25mm,0mm")
    assert r.exit_code == 0
    assert "warning: wafer placed off the stage: 1 of 49" in r.stderr  # 100 mm fits the 120 mm travel


@pytest.mark.parametrize(
    "args, code, needle",
    [
        (["--wafer", "100mm", "--field", "10qq"], 2, "unknown unit 'qq'"),
        (["--wafer", "100", "--field", "10mm"], 2, "is a plain number, expected a length"),
        (["--wafer", "100mm", "--field", "10s"], 2, "is a time, expected a length"),
        (["--wafer", "100mm", "--field", "120mm"], 2, "error: field 120 x 120 mm is larger than the 100 mm wafer"),
        (["--wafer", "100mm", "--field", "10mm", "--edge", "50mm"], 2, "half the wafer diameter"),
        (["--wafer", "0mm", "--field", "10mm"], 2, "wafer diameter must be a positive length"),
        (["--wafer", "100mm", "--field", "10mm", "--offset", "3mm"], 2, "use auto, center, half"),
        (["--wafer", "100mm", "--field", "10mm", "--wafer-offset", "3mm"], 2, "two lengths separated by ','"),
        (["--wafer", "100mm", "--field", "10mm", "--flat", "30mm", "--notch"], 2, "either a flat length or --notch"),
        (["--wafer", "100mm", "--field", "10mm", "--order", "zigzag"], 2, "zigzag"),
    ],
)
def test_bad_input_exit_codes(args, code, needle):
    r = run(*args)
    assert r.exit_code == code
    assert needle in r.output
    assert "Traceback" not in r.output


def test_field_forms():
    a = run("--wafer", "100mm", "--field", "10x12mm", "--offset", "center")
    b = run("--wafer", "100mm", "--field", "10mmx12mm", "--offset", "center")
    assert a.exit_code == b.exit_code == 0
    assert a.stdout == b.stdout


def test_help_has_example():
    r = run("--help")
    assert r.exit_code == 0 and "Example" in r.output and "--stage" in r.output


@pytest.mark.slow
def test_prog_output_always_passes_check(tmp_path):
    """--dwell 0 visits without dwelling; a program past the 4000 s cap is refused, not written."""
    out = tmp_path / "g.prog"
    r = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10mm", "--dwell", "0ms", "--format", "prog", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "dwell=" not in out.read_text() and CliRunner().invoke(cli, ["check", str(out)]).exit_code == 0
    out.unlink()
    r = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10mm", "--dwell", "1e4s", "--format", "prog", "-o", str(out)])
    assert r.exit_code == 1 and "would not pass check" in r.output and "no program written" in r.output
    assert not out.exists()
    r = CliRunner().invoke(cli, ["grid", "--wafer", "100mm", "--field", "10mm", "--dwell", "1.23456789ms", "--format", "prog", "-o", str(out)])
    assert r.exit_code == 0 and "dwell=1.23456789ms" in out.read_text()


DIES = ["--wafer", "100mm", "--field", "10mm", "--die", "4.95mm", "--die-scribe", "0.1mm"]


@pytest.mark.slow
def test_json_gains_dies_and_partial_fields():
    from maglevctl.grid import plan_wafer
    from maglevctl.stage import load_stage

    lay = plan_wafer(load_stage(), 0.1, 0.01, edge_m=3e-3, die_m=4.95e-3, die_scribe_m=0.1e-3, partial="expose",
                     order="serpentine")
    r = run(*DIES, "--partial", "expose", "--format", "json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert (d["die_count"], d["dies_per_field"], d["dies_xy"]) == (lay.die_count, 4, [2, 2])
    assert d["partial_policy"] == "expose" and d["exposed"] == len(lay.exposed) == len(d["sites"])
    assert d["offset_metric"] == "dies" and max(d["offset_counts"].values()) == d["die_count"]
    assert sum(s["dies"] for s in d["sites"]) == d["die_count"]
    part = {(p["col"], p["row"]): p for p in d["partial_sites"]}
    assert len(part) == len(lay.partial) and all(p["exposed"] == (p["dies"] > 0) for p in part.values())
    assert {(s["col"], s["row"]) for s in d["sites"] if s["partial"]} == {k for k, p in part.items() if p["exposed"]}
    assert f"complete dies on the exposed fields: {d['die_count']}" in r.stderr
    assert "partial fields:  " in r.stderr and "complete dies (exposed)" in r.stderr


@pytest.mark.slow
def test_csv_lists_dies_and_marks(tmp_path):
    r = run(*DIES, "--list", "dies")
    assert r.exit_code == 0, r.output
    rows = r.stdout.splitlines()
    assert rows[0] == "col,row,die_i,die_j,x_mm,y_mm"
    d = json.loads(run(*DIES, "--format", "json").stdout)
    assert len(rows) - 1 == d["die_count"]  # every exposed field is reachable here
    centre = {(s["col"], s["row"]): (s["x_mm"], s["y_mm"]) for s in d["sites"]}
    for line in rows[1:]:
        c, r_, i, j, x, y = line.split(",")
        cx, cy = centre[(int(c), int(r_))]
        assert abs(float(x) - cx) == pytest.approx(2.525) and abs(float(y) - cy) == pytest.approx(2.525)
    r = run(*DIES, "--marks", "L=-4.9mm,0mm;R=4.9mm,0mm@global", "--list", "marks", "-o", str(tmp_path / "m.csv"))
    assert r.exit_code == 0, r.output
    marks = (tmp_path / "m.csv").read_text().splitlines()
    assert marks[0] == "mark,col,row,x_mm,y_mm" and len(marks) == 1 + 8
    assert "wrote " in r.stdout and "(csv, 8 marks)" in r.stdout


@pytest.mark.slow
def test_fem_in_csv_and_json():
    fem = ["--wafer", "100mm", "--field", "10mm", "--fem-dose", "20mJ/cm^2:2mJ/cm^2", "--fem-focus=-0.3um:0.1um",
           "--irradiance", "400mW/cm^2"]
    d = json.loads(run(*fem, "--format", "json").stdout)
    assert d["fem"]["dose_start_mJcm2"] == 20 and d["fem"]["focus_step_m"] == pytest.approx(1e-7)
    assert d["irradiance_mWcm2"] == 400
    col0 = min(s["col"] for s in d["sites"])
    for s in d["sites"]:
        assert s["dose_mJcm2"] == pytest.approx(20 + 2 * (s["col"] - col0))
        assert s["expose_s"] == pytest.approx(s["dose_mJcm2"] / 400)
    rows = run(*fem).stdout.splitlines()
    assert rows[0] == "col,row,x_mm,y_mm,partial,dies,dose_mJcm2,focus_um,expose_ms"
    assert len(rows) - 1 == len(d["sites"])
    r = run(*fem)
    assert "focus-energy matrix: " in r.stderr and "at 400 mW/cm^2" in r.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, needle",
    [
        (["--die-scribe", "0.1mm"], "a die scribe needs a die size"),
        (["--die", "12mm"], "die 12 x 12 mm does not fit in the 10 x 10 mm field"),
        (["--die", "5ss"], "unknown unit 'ss'"),
        (["--expose", "50ms", "--dwell", "1s"], "give --expose"),
        (["--expose", "0ms"], "the shutter must open"),
        (["--dwell", "-1s"], "must be zero or a positive finite time"),
        (["--dwell", "1s", "--fem-focus=0um:0.1um"], "a fixed dwell has no exposure"),
        (["--fem-dose", "20mJ:2mJ"], "'20mJ' is not an energy per area"),
        (["--fem-dose", "20mJ/cm^2"], "give START:STEP, e.g. 20mJ/cm^2:2mJ/cm^2"),
        (["--fem-dose", "0mJ/cm^2:1mJ/cm^2"], "the starting dose must be positive"),
        (["--fem-dose", "20mJ/cm^2:-5mJ/cm^2"], "the FEM dose is 0 mJ/cm^2 in column 4"),
        (["--fem-focus=-0.3um"], "give START:STEP, e.g. -0.3um:0.1um"),
        (["--fem-focus=-60um:1um"], "outside the stage's vertical travel"),
        (["--irradiance", "400mW"], "is not a power per area"),
        (["--irradiance", "400mW/cm^2", "--fem-dose", "20mJ/cm^2:1mJ/cm^2", "--expose", "1s"], "drop --expose"),
        (["--marks", "9mm,0mm"], "mark M1 at 9, 0 mm from the field centre lies outside the 10 x 10 mm field"),
        (["--marks", "1mm,0mm@7:7"], "the mark field col 7 row 7 is not exposed"),
        (["--marks", "1mm,0mm@left"], "the fields after @ are all, global or COL:ROW cells"),
        (["--marks", "1mm@all"], "a mark position must be two lengths separated by ','"),
        (["--list", "dies", "--format", "json"], "--list picks what a csv lists"),
        (["--list", "marks"], "--list marks needs --marks"),
        (["--partial", "some"], "'some' is not one of 'skip', 'expose'"),
    ],
)
def test_bad_job_options_are_usage_errors(args, needle):
    r = run("--wafer", "100mm", "--field", "10mm", *args)
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output


def test_layout_options_need_wafer_and_field_or_a_map(tmp_path):
    r = run("--field", "10mm")
    assert r.exit_code == 2 and "give --wafer and --field" in r.output
    r = run("--from", str(tmp_path / "m.xml"), "--field", "10mm")
    assert r.exit_code == 2 and "the map gives the layout; drop --field" in r.output



def test_help_shows_the_library_default_exposure():
    from maglevctl.grid.fem import DEFAULT_EXPOSE_S

    assert f"[default: {DEFAULT_EXPOSE_S * 1e3:g}ms]" in " ".join(run("--help").output.split())


@pytest.mark.slow
def test_bare_ramp_starts_take_the_unit_of_the_step():
    a = json.loads(run("--wafer", "100mm", "--field", "10mm", "--fem-dose", "20:2mJ/cm^2", "--fem-focus=-0.3:0.1um",
                       "--format", "json").stdout)
    b = json.loads(run("--wafer", "100mm", "--field", "10mm", "--fem-dose", "20mJ/cm^2:2mJ/cm^2",
                       "--fem-focus=-0.3um:0.1um", "--format", "json").stdout)
    assert a["sites"] == b["sites"] and a["fem"]["focus_start_m"] == pytest.approx(-3e-7)
