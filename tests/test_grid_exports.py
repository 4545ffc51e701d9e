"""E142, G85 and ASML exports against the structure their descriptions give.

E142: the element names, the order of each element's children and the required attributes
are transcribed below from the E142.1 XML schema E142-1-V0211-Schema.xsd (xs:sequence order,
use="required"), with its enumerations and identity constraints (LayoutKey, ChildLayoutRef,
SubstrateMapKey, OverlayKey). G85: the Device attributes that secsgem's G85 reader
(G85_map.py) treats as mandatory. ASML: the section and key layout of ASML_JobCreator's
exportlib.py and example jobs.
"""

import re
import xml.etree.ElementTree as ET

import pytest

from maglevctl.grid.asml import to_asml
from maglevctl.grid.bins import DIE_BINS, FIELD_BINS
from maglevctl.grid.dies import die_mask
from maglevctl.grid.e142 import to_e142
from maglevctl.grid.fem import Ramp
from maglevctl.grid.g85 import to_g85
from maglevctl.grid.job import make_job
from maglevctl.grid.layout import plan_wafer
from maglevctl.grid.marks import Mark, MarkSpec

mm = 1e-3
NS = "{urn:semi-org:xsd.E142-1.V0211.SubstrateMap}"

# element: (children in xs:sequence order, required attributes, optional attributes)
E142_SCHEMA = {
    "MapData": (["Layouts", "Substrates", "SubstrateMaps"], [], []),
    "Layouts": (["Layout"], [], []),
    "Layout": (["Dimension", "LowerLeft", "DeviceSize", "StepSize", "Z", "TopImage", "BottomImage", "ProductId",
                "ChildLayouts"], ["LayoutId", "DefaultUnits"], ["TopLevel"]),
    "ChildLayouts": (["ChildLayout"], [], []),
    "ChildLayout": ([], [], ["LayoutId"]),
    "Substrates": (["Substrate"], [], []),
    "Substrate": (["LotId", "AliasIds", "CarrierType", "CarrierId", "SlotNumber", "SubstrateNumber", "GoodDevices",
                   "SupplierName", "Status"], ["SubstrateType", "SubstrateId"], []),
    "SubstrateMaps": (["SubstrateMap"], [], []),
    "SubstrateMap": (["Overlay"], ["SubstrateType", "SubstrateId", "LayoutSpecifier"],
                     ["SubstrateSide", "Orientation", "OriginLocation", "AxisDirection"]),
    "Overlay": (["ReferenceDevices", "BinCodeMap"], ["MapName"], ["MapVersion"]),
    "ReferenceDevices": (["ReferenceDevice"], [], []),
    "ReferenceDevice": (["Coordinates", "Position"], [], ["Name"]),
    "BinCodeMap": (["BinDefinitions", "BinCode"], ["BinType", "NullBin"], ["MapType"]),
    "BinDefinitions": (["BinDefinition"], [], []),
    "BinDefinition": ([], ["BinCode"], ["BinCount", "BinQuality", "BinDescription", "Pick"]),
    "BinCode": ([], [], ["X", "Y", "Number"]),
}
LOGICAL = ["X", "Y"]  # LogicalCoordinatesType (both required), PhysicalCoordinatesType adds Units
for tag in ("Dimension", "Coordinates"):
    E142_SCHEMA[tag] = ([], LOGICAL, [])
for tag in ("LowerLeft", "DeviceSize", "StepSize", "Position"):
    E142_SCHEMA[tag] = ([], LOGICAL, ["Units"])
TEXT_ONLY = {"GoodDevices", "SupplierName", "BinCode", "LotId"}
for tag in TEXT_ONLY - {"BinCode"}:  # simple-content elements of SubstrateType
    E142_SCHEMA[tag] = ([], [], [])
ENUMS = {
    ("SubstrateMap", "SubstrateType"): {"Wafer", "Frame", "Strip", "Tray"},
    ("Substrate", "SubstrateType"): {"Wafer", "Frame", "Strip", "Tray"},
    ("SubstrateMap", "SubstrateSide"): {"TopSide", "BottomSide"},
    ("SubstrateMap", "OriginLocation"): {"LowerLeft", "UpperLeft", "LowerRight", "UpperRight", "Center"},
    ("SubstrateMap", "AxisDirection"): {"UpRight", "DownRight", "UpLeft", "DownLeft"},
    ("BinCodeMap", "BinType"): {"Ascii", "Decimal", "HexaDecimal", "Integer2"},
    ("BinCodeMap", "MapType"): {"2DArray", "Row/Column", "Array", "Coordinate"},
    ("Layout", "TopLevel"): {"true", "false"},
    ("BinDefinition", "Pick"): {"true", "false"},
}


def check_e142_structure(text: str) -> ET.Element:
    root = ET.fromstring(text)
    assert root.tag == NS + "MapData"

    def walk(el):
        tag = el.tag.removeprefix(NS)
        assert el.tag.startswith(NS), f"{el.tag} is not in the E142 namespace"
        assert tag in E142_SCHEMA, f"{tag} is no element of the schema"
        children, required, optional = E142_SCHEMA[tag]
        for a in required:
            assert el.get(a) not in (None, ""), f"{tag} lacks its required attribute {a}"
        assert set(el.attrib) <= set(required) | set(optional), f"{tag} has attributes {set(el.attrib)}"
        for (t, a), allowed in ENUMS.items():
            if t == tag and a in el.attrib:
                assert el.get(a) in allowed, f"{tag} {a}={el.get(a)!r}"
        kids = [c.tag.removeprefix(NS) for c in el]
        assert [k for k in kids if k not in children] == [], f"{tag} may not hold {kids}"
        order = [children.index(k) for k in kids]
        assert order == sorted(order), f"{tag}: children out of sequence order: {kids}"
        if tag in TEXT_ONLY:
            assert (el.text or "").strip(), f"{tag} is empty"
        for c in el:
            walk(c)

    walk(root)
    # identity constraints: LayoutKey, ChildLayoutRef, SubstrateMapKey, OverlayKey (per map)
    ids = [lay.get("LayoutId") for lay in root.iter(NS + "Layout")]
    assert len(ids) == len(set(ids))
    assert all(c.get("LayoutId") in ids for c in root.iter(NS + "ChildLayout"))
    keys = [(m.get("SubstrateType"), m.get("SubstrateId"), m.get("LayoutSpecifier")) for m in root.iter(NS + "SubstrateMap")]
    assert len(keys) == len(set(keys))
    for m in root.iter(NS + "SubstrateMap"):
        ov = [(o.get("MapName"), o.get("MapVersion", "")) for o in m.iter(NS + "Overlay")]
        assert len(ov) == len(set(ov))
    assert all(len(s.get("SubstrateId")) <= 32 for s in root.iter(NS + "Substrate"))  # MaterialIdType
    return root


def layouts(root):
    return {lay.get("LayoutId"): lay for lay in root.iter(NS + "Layout")}


def test_e142_layout_hierarchy_and_bin_maps(stage):
    lay = plan_wafer(stage, 100 * mm, (10 * mm, 12 * mm), scribe_m=0.2 * mm, die_m=(4.9 * mm, 3.8 * mm),
                     die_scribe_m=0.2 * mm, partial="expose")
    job = make_job(lay, marks=MarkSpec((Mark("L", -4.8 * mm, 0.0),), "global"))
    root = check_e142_structure(to_e142(job))
    L = layouts(root)
    # wafer -> field -> die, each child named by its parent, and the LayoutSpecifiers follow that path
    assert L["Wafer"].get("TopLevel") == "true"
    assert L["Wafer"].find(f"{NS}ChildLayouts/{NS}ChildLayout").get("LayoutId") == "Field"
    assert L["Field"].find(f"{NS}ChildLayouts/{NS}ChildLayout").get("LayoutId") == "Die"
    specs = {m.get("LayoutSpecifier"): m for m in root.iter(NS + "SubstrateMap")}
    assert set(specs) == {"Wafer/Field", "Wafer/Field/Die"}
    dim = lambda lid: tuple(int(L[lid].find(NS + "Dimension").get(k)) for k in "XY")
    assert dim("Die") == (2, 3) and dim("Wafer") == (1, 1)
    size = lambda lid, t: tuple(float(L[lid].find(NS + t).get(k)) for k in "XY")
    assert size("Field", "DeviceSize") == (10, 12) and size("Field", "StepSize") == pytest.approx((10.2, 12.2))
    assert size("Die", "DeviceSize") == (4.9, 3.8) and size("Die", "StepSize") == pytest.approx((5.1, 4.0))
    for spec, table, name in (("Wafer/Field", FIELD_BINS, "Exposure"), ("Wafer/Field/Die", DIE_BINS, "Dies")):
        sm = specs[spec]
        bcm = sm.find(f"{NS}Overlay/{NS}BinCodeMap")
        assert sm.find(NS + "Overlay").get("MapName") == name
        rows = [r.text.split() for r in bcm.findall(NS + "BinCode")]
        nx = ny = 1
        for lid in spec.split("/"):
            nx, ny = nx * dim(lid)[0], ny * dim(lid)[1]
        assert len(rows) == ny and all(len(r) == nx for r in rows)  # the nested layout's extent
        assert all(re.fullmatch(r"\d{3}", c) for r in rows for c in r)  # Decimal: three digits, spaces
        defs = {d.get("BinCode"): d for d in bcm.iter(NS + "BinDefinition")}
        cells = [int(c) for r in rows for c in r if c != bcm.get("NullBin")]
        for code, d in defs.items():
            assert int(d.get("BinCount")) == cells.count(int(code))
            assert (d.get("BinQuality"), d.get("BinDescription")) == table[int(code)]
    # the die map: complete dies on the sites = GoodDevices, and it holds edge and skipped dies
    die_rows = [r.text.split() for r in specs["Wafer/Field/Die"].iter(NS + "BinCode")]
    flat = [int(c) for r in die_rows for c in r]
    assert flat.count(1) == sum(s.dies for s in lay.exposed) == int(root.find(f"{NS}Substrates/{NS}Substrate/{NS}GoodDevices").text)
    assert flat.count(2) > 0 and flat.count(3) > 0  # edge dies of exposed partial fields; dies of skipped ones
    marks = [r for r in specs["Wafer/Field"].iter(NS + "ReferenceDevice") if r.get("Name").startswith("Mark")]
    assert len(marks) == len(job.marks) == 4


def test_e142_die_bins_against_an_independent_count(stage):
    # skip: every die of an exposed field is complete (bin 1); the dies of partial fields are skipped (3)
    lay = plan_wafer(stage, 100 * mm, 10 * mm, die_m=4.95 * mm, partial="skip")
    root = check_e142_structure(to_e142(lay))
    sm = next(m for m in root.iter(NS + "SubstrateMap") if m.get("LayoutSpecifier").endswith("Die"))
    flat = [int(c) for r in sm.iter(NS + "BinCode") for c in r.text.split()]
    assert flat.count(1) == 4 * lay.count and flat.count(2) == 0
    ok = die_mask(lay.wafer, [s.x_m for s in lay.partial], [s.y_m for s in lay.partial], lay.dies)
    assert sum(s.dies for s in lay.partial) == int(ok.sum())  # the complete dies a skip loses
    assert flat.count(3) >= ok.sum() > 0


def check_g85_structure(text: str):
    root = ET.fromstring(text)
    assert root.tag == "Maps"
    for m in root.findall("Map"):
        assert m.get("SubstrateType") == "Wafer" and m.get("SubstrateId")
        dev = m.find("Device")
        for a in ("BinType", "OriginLocation", "Orientation", "NullBin"):  # mandatory in G85_map.py
            assert dev.get(a) not in (None, ""), a
        refs = dev.findall("ReferenceDevice")
        assert refs and all(r.get("ReferenceDeviceX") and r.get("ReferenceDeviceY") for r in refs)
        rows = dev.findall("Data/Row")
        assert len(rows) == int(dev.get("Rows"))
        assert all(len(r.text.split()) == int(dev.get("Columns")) for r in rows)
        cells = [int(c) for r in rows for c in r.text.split() if int(c) != int(dev.get("NullBin"))]
        for b in dev.findall("Bin"):
            assert int(b.get("BinCount")) == cells.count(int(b.get("BinCode")))
        assert int(dev.get("GoodDevices")) == sum(int(b.get("BinCount")) for b in dev.findall("Bin")
                                                 if b.get("BinQuality") == "Pass")
    return root


def test_g85_has_an_exposure_map_and_a_die_map(stage):
    lay = plan_wafer(stage, 100 * mm, 10 * mm, die_m=4.95 * mm, die_scribe_m=0.1 * mm, partial="expose")
    root = check_g85_structure(to_g85(lay))
    maps = {m.find("Device/Data").get("MapName"): m.find("Device") for m in root.findall("Map")}
    assert set(maps) == {"exposure", "dies"}
    assert int(maps["dies"].get("GoodDevices")) == lay.die_count
    assert maps["dies"].get("StepSizeX") is None  # 2 dies at 5.05 mm are 10.1 mm, not the 10 mm field pitch
    uniform = check_g85_structure(to_g85(plan_wafer(stage, 100 * mm, 10 * mm, scribe_m=0.1 * mm, die_m=4.95 * mm,
                                                    die_scribe_m=0.1 * mm)))
    assert uniform.findall("Map")[1].find("Device").get("StepSizeX") == "5050"  # now one lattice of dies
    assert int(maps["exposure"].get("GoodDevices")) == len(lay.sites)
    plain = check_g85_structure(to_g85(plan_wafer(stage, 100 * mm, 10 * mm)))
    assert len(plain.findall("Map")) == 1  # without dies only the exposure map


def sections(text: str) -> list[tuple[str, dict]]:
    """ASML text job -> [(section, {key: [tokens]})], continuation lines appended to the key before."""
    out, cur, key = [], None, None
    for line in text.splitlines():
        if line.startswith("START_SECTION "):
            cur = (line.split()[1], {})
            out.append(cur)
        elif line == "END_SECTION":
            cur = None
        elif cur is not None and line.strip():
            # the key after 3 spaces, the value from index 50 (exportlib.py's col1)
            assert line.startswith("   ") and len(line) > 50 and line[50] != " " and line[49] == " ", line
            k, v = line[:50].strip(), line[50:]
            toks = re.findall(r'"[^"]*"|\S+', v)
            if k:
                key = k
                cur[1][key] = toks
            else:
                cur[1][key] = cur[1][key] + toks
        else:
            assert not line.strip(), f"text outside a section: {line!r}"
    return out


def test_asml_job_lists_the_exposed_cells_with_energy_and_focus(stage):
    lay = plan_wafer(stage, 100 * mm, 10 * mm, scribe_m=0.1 * mm, die_m=4.95 * mm, partial="expose")
    job = make_job(lay, dose=Ramp(200.0, 20.0), focus=Ramp(-0.3e-6, 0.1e-6),
                   marks=MarkSpec((Mark("P", 0.0, 4.9 * mm),), ((0, 0),)))
    secs = sections(to_asml(job))
    names = [n for n, _ in secs]
    order = ["GENERAL", "ALIGNMENT_MARK", "IMAGE_DEFINITION", "IMAGE_DISTRIBUTION", "LAYER_DEFINITION",
             "PROCESS_DATA", "RETICLE_DATA"]
    assert [n for n in dict.fromkeys(names)] == order  # ASML_JobCreator's section order
    gen = secs[0][1]
    assert gen["CELL_SIZE"] == ["10.100000", "10.100000"] and gen["NUMBER_DIES"] == ["2", "2"]
    assert gen["MIN_NUMBER_DIES"] == ["1"] and gen["EDGE_EXCLUSION"] == ["3.000000"]
    assert [float(v) for v in gen["MATRIX_SHIFT"]] == pytest.approx([lay.offset_m[0] / mm, lay.offset_m[1] / mm], abs=1e-6)
    assert len(gen["COMMENT"]) == 3
    dist = [s for n, s in secs if n == "IMAGE_DISTRIBUTION"]
    cells = [tuple(int(t.strip('"')) for t in d["CELL_SELECTION"]) for d in dist]
    assert sorted(cells) == sorted((s.col, s.row) for s in lay.exposed) and len(cells) == len(set(cells))
    data = {s["IMAGE_ID"][0]: s for n, s in secs if n == "RETICLE_DATA"}
    defs = {s["IMAGE_ID"][0] for n, s in secs if n == "IMAGE_DEFINITION"}
    assert set(data) == defs
    for d in dist:
        c, r = (int(t.strip('"')) for t in d["CELL_SELECTION"])
        e = job.exposures[(c, r)]
        rd = data[d["IMAGE_ID"][0]]
        assert float(rd["ENERGY_ACTUAL"][0]) == pytest.approx(e.dose_Jm2 / 10.0, abs=1e-6)  # mJ/cm^2
        assert float(rd["FOCUS_ACTUAL"][0]) == pytest.approx(e.focus_m * 1e6, abs=1e-6)  # um
    (mark,) = [s for n, s in secs if n == "ALIGNMENT_MARK"]
    s00 = next(s for s in lay.exposed if (s.col, s.row) == (0, 0))
    assert [float(v) for v in mark["MARK_LOCATION"]] == pytest.approx([s00.x_m / mm, (s00.y_m + 4.9 * mm) / mm], abs=1e-6)


def test_asml_without_fem_has_one_image_at_the_default_energy(stage):
    lay = plan_wafer(stage, 100 * mm, 10 * mm)
    secs = sections(to_asml(lay))
    (rd,) = [s for n, s in secs if n == "RETICLE_DATA"]
    assert rd["IMAGE_ID"] == ['"FIELD"'] and rd["ENERGY_ACTUAL"] == ["20.000000"] and rd["FOCUS_ACTUAL"] == ["0.000000"]
    assert secs[0][1]["MIN_NUMBER_DIES"] == ["1"] and secs[0][1]["CELL_SIZE"] == ["10.000000", "10.000000"]
    assert sum(n == "IMAGE_DISTRIBUTION" for n, _ in secs) == lay.count
