"""Maps read back as site lists: G85 -> sites and E142 -> sites give the layout's sites; the
`sites "map.xml"` statement and `grid --from`; maps written by other tools."""

import json

import pytest
from click.testing import CliRunner

from maglevctl.cli import cli
from maglevctl.diagnostics import DiagnosticError
from maglevctl.grid import order as ordering
from maglevctl.grid.e142 import to_e142
from maglevctl.grid.g85 import to_g85
from maglevctl.grid.job import make_job
from maglevctl.grid.layout import plan_wafer
from maglevctl.grid.maps import MapError, read_map_text
from maglevctl.grid.marks import Mark, MarkSpec
from maglevctl.lang import compile_text

mm = 1e-3
LAYOUTS = {
    "plain": dict(diameter_m=100 * mm, field_m=10 * mm),
    "scribe+offset": dict(diameter_m=100 * mm, field_m=(10 * mm, 12 * mm), scribe_m=0.1 * mm,
                          wafer_offset_m=(1.5 * mm, -2.5 * mm), offset=(1.25 * mm, -0.75 * mm)),
    "dies-expose": dict(diameter_m=100 * mm, field_m=10 * mm, die_m=4.95 * mm, die_scribe_m=0.1 * mm, partial="expose"),
    "dies-skip-flat": dict(diameter_m=75 * mm, field_m=(8 * mm, 6 * mm), die_m=(2.5 * mm, 2.9 * mm), edge_m=1 * mm),
    "notch-unreachable": dict(diameter_m=200 * mm, field_m=15 * mm, die_m=7 * mm, partial="expose"),
}


def wafer_sites(lay):
    """(col, row, x_mm, y_mm, partial) of the layout's sites, in wafer coordinates."""
    wx, wy = lay.wafer_offset_m
    return sorted((s.col, s.row, round((s.x_m - wx) / mm, 6), round((s.y_m - wy) / mm, 6), s.partial) for s in lay.sites)


def map_sites(sm):
    return sorted((s.col, s.row, round(s.x_m / mm, 6), round(s.y_m / mm, 6), s.partial) for s in sm.sites)


@pytest.mark.parametrize("name", LAYOUTS)
@pytest.mark.parametrize("write", [to_g85, to_e142], ids=["g85", "e142"])
def test_map_round_trip_gives_the_layout_sites(stage, name, write):
    lay = plan_wafer(stage, **LAYOUTS[name])
    job = make_job(lay, marks=MarkSpec((Mark("A", 1 * mm, 1 * mm),), "global"))
    sm = read_map_text(write(job))
    assert map_sites(sm) == wafer_sites(lay) and len(sm.sites) == len(lay.sites) > 0
    # in map order: the raster of the layout (rows from the top, left to right)
    assert [(s.col, s.row) for s in sm.sites] == [(s.col, s.row) for s in ordering.raster(lay.sites)]
    assert sm.pitch_m == pytest.approx(lay.pitch_m) and sm.offset_m == pytest.approx(lay.offset_m)
    assert sm.field_m == pytest.approx(lay.field_m) and sm.diameter_m == pytest.approx(lay.wafer.diameter_m)
    if write is to_e142:  # E142 nests the dies: each site comes back with its complete dies
        assert {(s.col, s.row): s.dies for s in sm.sites} == {(s.col, s.row): s.dies for s in lay.sites}
        assert sm.dies_xy == (lay.dies.nx, lay.dies.ny)


def test_the_sites_statement_reads_maps(stage, tmp_path):
    lay = plan_wafer(stage, 100 * mm, 10 * mm, die_m=4.95 * mm, partial="expose", order="raster")
    for name, write in (("m142.xml", to_e142), ("m85.xml", to_g85)):
        (tmp_path / name).write_text(write(lay))
        prog = compile_text(f'sites "{name}" dwell=10ms\n', str(tmp_path / "p.prog"), stage, base_dir=tmp_path)
        moves = [op for op in prog.ops if type(op).__name__ == "Move"]
        got = [tuple(round(v / mm, 6) for v in m.target[:2]) for m in moves]
        assert got == [(round(s.x_m / mm, 6), round(s.y_m / mm, 6)) for s in lay.sites]


def test_a_map_site_outside_the_travel_points_at_its_xml_row(stage, tmp_path):
    # a 200 mm wafer: the fields beyond +-60 mm are bin 003 (not sites); call them Pass
    lay = plan_wafer(stage, 200 * mm, 15 * mm)
    text = to_g85(lay).replace('BinCode="003" BinCount', 'BinCode="003" BinQuality="Pass" BinCount').replace(
        'BinQuality="Fail" BinDescription="exposed field outside', 'BinDescription="exposed field outside')
    (tmp_path / "far.xml").write_text(text)
    with pytest.raises(DiagnosticError) as exc:
        compile_text('sites "far.xml" dwell=10ms\n', str(tmp_path / "p.prog"), stage, base_dir=tmp_path)
    d = exc.value.diagnostics[0]
    assert d.span.file.endswith("far.xml") and "site (col" in d.message
    assert "<Row>" in text.splitlines()[d.span.line - 1]  # the line of the row that holds the site


@pytest.mark.parametrize("text, needle", [
    ("<Maps><Map><Device/></Map></Maps>", "the Device has no ReferenceDevice"),
    ('<Maps><Map><Device><ReferenceDevice ReferenceDeviceX="0" ReferenceDeviceY="0"/></Device></Map></Maps>',
     "has no RefDevicePosX/RefDevicePosY"),
    ("<MapData><Layouts/></MapData>", "no SubstrateMap with a BinCodeMap"),
    ("<Wafer/>", "neither a G85 map"),
    ("<Maps><Map>", "not well-formed XML"),
    ('<!DOCTYPE m [<!ENTITY a "x">]><Maps/>', "entity declarations are not accepted"),
])
def test_bad_maps_say_why(text, needle):
    with pytest.raises(MapError, match=needle):
        read_map_text(text)


def test_bad_map_in_a_program_is_a_diagnostic_on_its_line(stage, tmp_path):
    (tmp_path / "bad.xml").write_text("<Maps>\n<Map>\n<Device/>\n</Map>\n</Maps>\n")
    with pytest.raises(DiagnosticError) as exc:
        compile_text('sites "bad.xml"\n', str(tmp_path / "p.prog"), stage, base_dir=tmp_path)
    d = exc.value.diagnostics[0]
    assert d.code == "E-file" and d.span.line == 3 and "map '" in d.message and "no ReferenceDevice" in d.message


def test_an_e142_map_of_another_tool(stage):
    """Origin at the lower left (E142's default), Ascii bins, um units, one flat layout."""
    text = """<?xml version="1.0"?>
<MapData xmlns="urn:semi-org:xsd.E142-1.V1005.SubstrateMap">
  <Layouts><Layout LayoutId="Dev" DefaultUnits="um"><Dimension X="3" Y="2"/><StepSize X="2000" Y="1000"/></Layout></Layouts>
  <SubstrateMaps><SubstrateMap SubstrateType="Wafer" SubstrateId="W" LayoutSpecifier="Dev">
    <Overlay MapName="Sort"><ReferenceDevices><ReferenceDevice><Coordinates X="0" Y="0"/>
      <Position X="-2000" Y="500"/></ReferenceDevice></ReferenceDevices>
      <BinCodeMap BinType="Ascii" NullBin=".">
        <BinDefinitions><BinDefinition BinCode="1" BinQuality="Pass"/><BinDefinition BinCode="X" BinQuality="Fail"/></BinDefinitions>
        <BinCode>1X.</BinCode><BinCode>.11</BinCode>
      </BinCodeMap></Overlay></SubstrateMap></SubstrateMaps></MapData>"""
    sm = read_map_text(text)
    # array row 0 is the bottom row (LowerLeft, UpRight): (0,0) -> (-2, 0.5) mm, (1,1) and (2,1) one row up
    assert map_sites(sm) == [(0, 0, -2.0, 0.5, False), (1, 1, 0.0, 1.5, False), (2, 1, 2.0, 1.5, False)]


def test_a_g85_map_with_its_origin_at_the_lower_left():
    text = """<Maps><Map><Device BinType="Decimal" OriginLocation="1" Orientation="0" NullBin="255" Rows="2" Columns="2"
        StepSizeX="1000" StepSizeY="2000"><ReferenceDevice ReferenceDeviceX="0" ReferenceDeviceY="0" RefDevicePosX="0"
        RefDevicePosY="0"/><Bin BinCode="001" BinQuality="Pass"/>
        <Data><Row>001 255</Row><Row>255 001</Row></Data></Device></Map></Maps>"""
    # OriginLocation 1: array (0, 0) is the lower-left cell, so the first Row is the bottom one
    # and the second lies one step (2 mm) above it
    assert map_sites(read_map_text(text)) == [(0, 0, 0.0, 0.0, False), (1, 1, 1.0, 2.0, False)]


def grid(*args):
    return CliRunner().invoke(cli, ["grid", *args])


def test_grid_from_a_map_orders_its_sites(tmp_path):
    src = ["--wafer", "100mm", "--field", "10mm", "--die", "4.95mm", "--partial", "expose", "--order", "fastest"]
    for fmt in ("e142", "g85"):
        m = tmp_path / f"m.{fmt}.xml"
        assert grid(*src, "--format", fmt, "-o", str(m)).exit_code == 0
        want = json.loads(grid(*src, "--format", "json").stdout)
        r = grid("--from", str(m), "--order", "fastest", "--format", "json")
        assert r.exit_code == 0, r.output
        got = json.loads(r.stdout)
        key = lambda s: (s["col"], s["row"], s["x_mm"], s["y_mm"], s["partial"])
        assert sorted(map(key, got["sites"])) == sorted(map(key, want["sites"]))
        assert got["move_time_s"] == pytest.approx(want["move_time_s"], abs=1e-6)  # the same sites, the same order
        if fmt == "e142":
            assert got["die_count"] == want["die_count"] and got["dies_per_field"] == 4
        assert "the centre of the map's reference device" in r.stderr
    r = grid("--from", str(tmp_path / "m.e142.xml"), "--wafer-offset", "3mm,0mm", "--format", "json")
    shifted = json.loads(r.stdout)["sites"]
    assert min(s["x_mm"] for s in shifted) == pytest.approx(min(s["x_mm"] for s in want["sites"]) + 3.0)


def test_grid_from_a_bad_or_missing_map(tmp_path):
    r = grid("--from", str(tmp_path / "none.xml"))
    assert r.exit_code == 2 and "cannot read map" in r.output
    (tmp_path / "bad.xml").write_text("<Maps/>")
    r = grid("--from", str(tmp_path / "bad.xml"))
    assert r.exit_code == 1 and "no Map/Device element" in r.output and "Traceback" not in r.output
