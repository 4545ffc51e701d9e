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


def test_g85_and_prog(tmp_path):
    r = run("--wafer", "75mm", "--field", "5mm", "--notch", "--format", "g85")
    assert r.exit_code == 0, r.output
    assert read_g85(r.stdout)["bins"][1] > 0
    p = tmp_path / "w.prog"
    r = run("--wafer", "100mm", "--field", "10mm", "--format", "prog", "--dwell", "50ms", "-o", str(p))
    assert r.exit_code == 0, r.output
    assert "dwell=50ms" in p.read_text()


def test_prog_with_unreachable_sites_is_an_error(tmp_path):
    p = tmp_path / "w.prog"
    r = run("--wafer", "150mm", "--field", "10mm", "--format", "prog", "-o", str(p))
    assert r.exit_code == 1
    assert "error: wafer too big for the stage:" in r.stderr and "complete fields lie outside" in r.stderr
    assert not p.exists()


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


def test_json_lists_unreachable_sites_apart():
    r = run("--wafer", "150mm", "--field", "10mm", "--offset", "half-x", "--order", "fastest", "--format", "json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert (d["count"], d["reachable"], d["unreachable"]) == (138, 132, 6)
    assert len(d["sites"]) == 132 and all(abs(s["x_mm"]) <= 60 for s in d["sites"])
    assert sorted((u["col"], u["row"], u["x_mm"]) for u in d["unreachable_sites"]) == sorted(
        (c, r_, 65.0 if c > 0 else -65.0) for c in (-7, 6) for r_ in (-1, 0, 1))
    assert not {(u["col"], u["row"]) for u in d["unreachable_sites"]} & {(s["col"], s["row"]) for s in d["sites"]}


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
