"""Outputs parse back: csv, json, G85 XML, prog; the PNG is written; the example runs."""

import json
import re
import runpy
from pathlib import Path

import pytest

from maglevctl.grid import formats
from maglevctl.grid.g85 import read_g85, to_g85
from maglevctl.grid.layout import GridError, plan_wafer

mm = 1e-3


@pytest.fixture(scope="module")
def lay(stage):
    return plan_wafer(stage, 100 * mm, (10 * mm, 12 * mm), scribe_m=0.1 * mm, order="serpentine",
                      wafer_offset_m=(1 * mm, -2 * mm))


@pytest.fixture(scope="module")
def far(stage):
    return plan_wafer(stage, 150 * mm, (10 * mm, 10 * mm), order="raster")


def test_csv_round_trip(lay):
    rows = formats.read_csv(formats.to_csv(lay))
    assert [(c, r) for c, r, _, _ in rows] == [(s.col, s.row) for s in lay.sites]
    for (_, _, x, y), s in zip(rows, lay.sites):
        assert (x, y) == pytest.approx((s.x_m / mm, s.y_m / mm), abs=1e-6)


def test_csv_reader_names_the_line():
    with pytest.raises(ValueError, match="line 1: missing column y_mm"):
        formats.read_csv("col,row,x_mm\n1,2,3\n")
    with pytest.raises(ValueError, match="line 3: bad row"):
        formats.read_csv("col,row,x_mm,y_mm\n1,2,3,4\n1,two,3,4\n")


def test_json_round_trip(lay, far):
    d = json.loads(formats.to_json(lay))
    for key in ("count", "offset_mm", "dpw_estimate", "order", "move_time_s", "unreachable", "sites", "move_times_s"):
        assert key in d
    assert d["count"] == lay.count == len(d["sites"])
    assert d["order"] == "serpentine" and d["unreachable"] == 0
    assert d["move_time_s"] == pytest.approx(lay.move_time_s, abs=1e-6)
    assert d["offset_mm"] == pytest.approx([lay.offset_m[0] / mm, lay.offset_m[1] / mm], abs=1e-6)
    assert [(s["col"], s["row"]) for s in d["sites"]] == [(s.col, s.row) for s in lay.sites]
    assert d["sites"][0]["x_mm"] == pytest.approx(lay.sites[0].x_m / mm, abs=1e-6)
    f = json.loads(formats.to_json(far))
    assert f["unreachable"] == len(far.unreachable) > 0


def test_g85_round_trip(lay, far):
    for L in (lay, far):
        m = read_g85(to_g85(L))
        cells = m["cells"]
        bad = {(s.col, s.row) for s in L.unreachable}
        assert {k for k, v in cells.items() if v == 1} == {(s.col, s.row) for s in L.sites} - bad
        assert {k for k, v in cells.items() if v == 3} == bad
        assert {k for k, v in cells.items() if v == 2} == {(s.col, s.row) for s in L.partial}
        assert m["bins"][1] == L.count - len(bad)
        assert sum(m["bins"].values()) == len(cells)


def test_g85_header(lay):
    import xml.etree.ElementTree as ET

    dev = ET.fromstring(to_g85(lay)).find("Map/Device")
    assert dev.get("WaferSize") == "100" and dev.get("Orientation") == "0" and dev.get("OriginLocation") == "2"
    assert dev.get("DeviceSizeX") == "10000" and dev.get("DeviceSizeY") == "12000"  # field in um
    assert dev.get("StepSizeX") == "10100" and dev.get("StepSizeY") == "12100"  # pitch in um
    rows = dev.findall("Data/Row")
    assert len(rows) == int(dev.get("Rows"))
    assert all(len(r.text.split()) == int(dev.get("Columns")) for r in rows)


def test_prog_lists_every_site(lay):
    text = formats.to_prog(lay, dwell_s=20e-3)
    sites = re.findall(r"^site x=(-?\d+\.\d+)mm y=(-?\d+\.\d+)mm dwell=20ms\s+# \d+: col -?\d+ row -?\d+$",
                       text, flags=re.M)
    assert len(sites) == lay.count
    for (x, y), s in zip(sites, lay.sites):
        assert (float(x), float(y)) == pytest.approx((s.x_m / mm, s.y_m / mm), abs=1e-6)
    assert all(line.startswith(("#", "site ")) for line in text.splitlines())


def test_prog_refuses_unreachable_sites(far):
    with pytest.raises(GridError, match=rf"{len(far.unreachable)} of {far.count} complete fields lie outside"):
        formats.to_prog(far)


@pytest.mark.slow
def test_plot_writes_png(lay, far, tmp_path):
    from maglevctl.grid.plot import plot_layout

    for i, L in enumerate((lay, far)):
        p = tmp_path / f"w{i}.png"
        plot_layout(L, p, dpi=60)
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_example_script_runs(tmp_path, capsys):
    script = Path(__file__).resolve().parents[1] / "examples" / "wafer_grid.py"
    mod = runpy.run_path(str(script))
    mod["main"](str(tmp_path))
    out = capsys.readouterr().out
    assert "complete fields" in out and "fastest" in out
    rows = formats.read_csv((tmp_path / "wafer_grid.csv").read_text())
    assert len(rows) == int(out.split()[0])
    assert (tmp_path / "wafer_grid.prog").read_text().count("\nsite ") == len(rows)


@pytest.mark.slow
def test_plot_draws_unreachable_sites_as_crosses_off_the_path(far):
    import matplotlib.pyplot as plt
    import numpy as np

    from maglevctl.grid.plot import PATH_GID, UNREACHABLE_GID, layout_figure

    fig = layout_figure(far)
    try:
        ax = fig.axes[0]
        crosses = [ln for ln in ax.lines if ln.get_gid() == UNREACHABLE_GID]
        assert len(crosses) == 1 and crosses[0].get_marker() == "x"
        got = np.array(sorted(zip(crosses[0].get_xdata(), crosses[0].get_ydata())))
        want = np.array(sorted((s.x_m / mm, s.y_m / mm) for s in far.unreachable))
        assert len(want) > 0 and np.allclose(got, want, atol=1e-9)
        (path,) = [c for c in ax.collections if c.get_gid() == PATH_GID]
        ends = np.concatenate(path.get_segments())  # every vertex of the drawn exposure path
        assert len(path.get_segments()) == len(far.sites) - 1
        for u in far.unreachable:
            assert np.min(np.hypot(ends[:, 0] - u.x_m / mm, ends[:, 1] - u.y_m / mm)) > 1.0
    finally:
        plt.close(fig)
