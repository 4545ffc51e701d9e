"""SEMI E142 substrate map (XML, E142.1 schema V0211), written and read with xml.etree.

The element names, their order and the required attributes follow the E142.1 XML schema
``E142-1-V0211-Schema.xsd`` (as vendored by the open-source CNM_UIControls.Semi.Substratemap
project, ``src/hmi/SubstrateMap/Schema/E142/``). What maglevctl writes:

    <MapData xmlns="urn:semi-org:xsd.E142-1.V0211.SubstrateMap">
      <Layouts>
        <Layout LayoutId="Wafer" DefaultUnits="mm" TopLevel="true">   Dimension 1 x 1, DeviceSize = diameter
          <ChildLayouts><ChildLayout LayoutId="Field"/></ChildLayouts>
        <Layout LayoutId="Field" DefaultUnits="mm">   Dimension = field columns x rows, LowerLeft,
          DeviceSize = field, StepSize = pitch; <ChildLayouts><ChildLayout LayoutId="Die"/>
        <Layout LayoutId="Die" DefaultUnits="mm">     Dimension = dies per field, LowerLeft,
          DeviceSize = die, StepSize = die pitch (without --die: the field, 1 x 1)
      <Substrates><Substrate SubstrateType="Wafer" SubstrateId>: GoodDevices (complete dies on
        the sites), SupplierName
      <SubstrateMaps>
        <SubstrateMap ... LayoutSpecifier="Wafer/Field" Orientation="0" OriginLocation="UpperLeft"
                      AxisDirection="DownRight">   the exposure map, one cell per field
          <Overlay MapName="Exposure"> ReferenceDevices (OriginField; one per printed mark),
            <BinCodeMap BinType="Decimal" NullBin="255" MapType="2DArray">: BinDefinitions, one
            BinCode per row from the top
        <SubstrateMap ... LayoutSpecifier="Wafer/Field/Die">   the die map, one cell per die
          <Overlay MapName="Dies"> ReferenceDevice OriginDie, BinCodeMap of the die bins

Readings where the standard's text was not available: ``LowerLeft`` is the lower-left corner
of a layout's first device relative to the lower-left corner of its parent device (the wafer's
is at (-R, -R) from the centre); a ``ReferenceDevice`` ``Position`` is the centre of that
device in wafer coordinates (from the wafer centre, +y away from the flat), which is what
:func:`parse_e142` places sites by. ``Orientation="0"``: flat or notch at the bottom, as in the
G85 output. Bin codes: :mod:`maglevctl.grid.bins` (``Pass`` = exposed / complete die).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from maglevctl.grid.bins import DIE_BINS, FIELD_BINS, NULL_BIN, PASS_QUALITY, CodeGrid, die_codes, field_codes
from maglevctl.grid.job import StepperJob, as_job
from maglevctl.grid.layout import WaferLayout

NAMESPACE = "urn:semi-org:xsd.E142-1.V0211.SubstrateMap"
LAYOUT_IDS = ("Wafer", "Field", "Die")


def _mm(v_m: float) -> str:
    return f"{v_m * 1e3:.12g}"


def _xy(parent, tag: str, xy, units: bool = False, fmt=_mm) -> None:
    a = {"X": fmt(xy[0]), "Y": fmt(xy[1])}
    if units:
        a["Units"] = "mm"
    ET.SubElement(parent, tag, a)


def _layout(parent, lid: str, dim, lower_left=None, size=None, step=None, child=None, top=False) -> None:
    a = {"LayoutId": lid, "DefaultUnits": "mm"}
    if top:
        a["TopLevel"] = "true"
    el = ET.SubElement(parent, "Layout", a)
    _xy(el, "Dimension", dim, fmt=str)
    for tag, v in (("LowerLeft", lower_left), ("DeviceSize", size), ("StepSize", step)):
        if v is not None:
            _xy(el, tag, v)
    if child:
        ET.SubElement(ET.SubElement(el, "ChildLayouts"), "ChildLayout", {"LayoutId": child})


def _substrate_map(parent, wafer_id: str, spec: str, name: str, grid: CodeGrid, table: dict, refs) -> None:
    sm = ET.SubElement(parent, "SubstrateMap", {
        "SubstrateType": "Wafer", "SubstrateId": wafer_id, "LayoutSpecifier": spec, "SubstrateSide": "TopSide",
        "Orientation": "0", "OriginLocation": "UpperLeft", "AxisDirection": "DownRight"})
    ov = ET.SubElement(sm, "Overlay", {"MapName": name, "MapVersion": "1"})
    rd = ET.SubElement(ov, "ReferenceDevices")
    for ref_name, (x, y), pos in refs:
        r = ET.SubElement(rd, "ReferenceDevice", {"Name": ref_name})
        _xy(r, "Coordinates", (x - grid.x0, grid.y1 - y), fmt=str)
        _xy(r, "Position", pos, units=True)
    bcm = ET.SubElement(ov, "BinCodeMap", {"BinType": "Decimal", "NullBin": str(NULL_BIN), "MapType": "2DArray"})
    defs = ET.SubElement(bcm, "BinDefinitions")
    counts = grid.counts(table)
    for b, (quality, desc) in table.items():
        ET.SubElement(defs, "BinDefinition", {"BinCode": f"{b:03d}", "BinCount": str(counts[b]), "BinQuality": quality,
                                              "BinDescription": desc, "Pick": "true" if quality == PASS_QUALITY else "false"})
    for codes in grid.rows_from_top():
        ET.SubElement(bcm, "BinCode").text = " ".join(f"{c:03d}" for c in codes)


def to_e142(layout: WaferLayout | StepperJob, wafer_id: str = "maglevctl-grid") -> str:
    """The layout as an E142 map: the wafer -> field -> die layouts, the exposure map (field bins)
    and the die map (die bins, skipped and edge dies included)."""
    job = as_job(layout)
    lay = job.layout
    d = lay.dies
    R = lay.wafer.radius_m
    fields, dies = field_codes(lay), die_codes(lay)
    (w, h), (px, py), (ox, oy) = lay.field_m, lay.pitch_m, lay.offset_m
    root = ET.Element("MapData", {"xmlns": NAMESPACE})
    lays = ET.SubElement(root, "Layouts")
    _layout(lays, "Wafer", (1, 1), size=(2 * R, 2 * R), child="Field", top=True)
    field_ll = (ox + fields.x0 * px - w / 2 + R, oy + fields.y0 * py - h / 2 + R)
    _layout(lays, "Field", (fields.columns, fields.rows), field_ll, (w, h), (px, py), child="Die")
    k0 = d.index.index((0, 0))
    die0 = d.offsets_m[k0]
    _layout(lays, "Die", (d.nx, d.ny), (die0[0] - d.die_m[0] / 2 + w / 2, die0[1] - d.die_m[1] / 2 + h / 2),
            d.die_m, d.pitch_m)
    sub = ET.SubElement(ET.SubElement(root, "Substrates"), "Substrate", {"SubstrateType": "Wafer", "SubstrateId": wafer_id})
    ET.SubElement(sub, "GoodDevices").text = str(sum(s.dies for s in lay.sites))
    ET.SubElement(sub, "SupplierName").text = "maglevctl"
    maps = ET.SubElement(root, "SubstrateMaps")
    wx, wy = lay.wafer_offset_m
    refs = [("OriginField", (0, 0), (ox, oy))]
    refs += [(f"Mark {m.name}", (m.col, m.row), (m.x_m - wx, m.y_m - wy)) for m in job.marks]
    _substrate_map(maps, wafer_id, "Wafer/Field", "Exposure", fields, FIELD_BINS, refs)
    _substrate_map(maps, wafer_id, "Wafer/Field/Die", "Dies", dies, DIE_BINS,
                   [("OriginDie", (0, 0), (ox + die0[0], oy + die0[1]))])
    ET.indent(root, space=" ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
