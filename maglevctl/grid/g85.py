"""SEMI G85 wafer map (XML form), written and read with xml.etree.

The one PyPI package for G85 (``g85``) is a one-author project and not a dependency of
maglevctl; the subset written here is small enough to keep in hand. The attribute names
follow the G85 reader ``G85_map.py`` of secsgem (B. Parzella), which lists the Device
attributes (``BinType``, ``OriginLocation``, ``Orientation``, ``NullBin`` mandatory;
``StepSizeX/Y`` and the ``RefDevicePosX/Y`` of a ``ReferenceDevice`` optional). Layout:

    <Maps>
      <Map xmlns:semi="http://www.semi.org" WaferId SubstrateType="Wafer" SubstrateId FormatRevision>
        <Device ProductId LotId WaferSize DeviceSizeX DeviceSizeY StepSizeX StepSizeY Rows Columns
                Orientation OriginLocation BinType NullBin SupplierName GoodDevices>
          <ReferenceDevice ReferenceDeviceX ReferenceDeviceY RefDevicePosX RefDevicePosY/>
          <ReferenceDevice .../>      one per printed alignment mark (exposure map only)
          <Bin BinCode BinCount BinQuality BinDescription/>   one per bin used
          <Data MapName MapVersion> <Row>001 001 255 ...</Row> ... </Data>
      <Map ...>                       with --die: the die map of the same wafer (MapName "dies")

Field meanings as written by maglevctl:

* The first Map is the exposure map, one cell per field (``Data MapName="exposure"``); with
  dies a second Map holds one cell per die (``MapName="dies"``). G85 has no hierarchy, so the
  two are separate maps of one wafer; SEMI E142 (:mod:`e142`) nests them.
* ``WaferSize``: wafer diameter in mm. ``DeviceSizeX/Y``: the field (or die) in um;
  ``StepSizeX/Y``: the step pitch in um (field + scribe; die + die scribe, written only when
  the dies form one regular lattice).
* ``Orientation="0"``: the flat or notch is at the bottom of the map (our -y).
* ``OriginLocation="2"``: array position (0, 0) is the upper-left cell; rows are written from
  the top (highest ``row``) down and columns left to right.
* The first ``ReferenceDevice`` is cell (col 0, row 0) (die 0, 0 of it in the die map):
  array x = col - min_col, array y = max_row - row; ``RefDevicePosX/Y`` is its centre in um
  from the wafer centre (wafer coordinates: +y away from the flat). The alignment-mark
  reference devices that follow give the carrying field's array position and the mark's
  position.
* ``BinType="Decimal"``, three digits per cell, single spaces between cells; ``NullBin="255"``
  marks cells off the wafer. Bins: :mod:`maglevctl.grid.bins` (``Pass`` = exposed);
  ``GoodDevices`` counts the Pass cells.
* No ``CreateDate``: the same layout always gives the same file.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from maglevctl.grid.bins import DIE_BINS, FIELD_BINS, NULL_BIN, CodeGrid, die_codes, field_codes, uniform_die_lattice
from maglevctl.grid.job import StepperJob, as_job
from maglevctl.grid.layout import WaferLayout

BINS = FIELD_BINS  # the exposure map's bins (kept under the old name)


def _um(v_m: float) -> str:
    return f"{v_m * 1e6:.12g}"


def _map(maps, wafer_id: str, layout, grid: CodeGrid, table: dict, size, step, ref_pos, name: str,
         marks=()) -> None:
    m = ET.SubElement(maps, "Map", {"xmlns:semi": "http://www.semi.org", "WaferId": wafer_id, "SubstrateType": "Wafer",
                                    "SubstrateId": wafer_id, "FormatRevision": "G85-1101"})
    counts = grid.counts(table)
    attrs = {"ProductId": "", "LotId": "", "WaferSize": f"{layout.wafer.diameter_m * 1e3:g}",
             "DeviceSizeX": _um(size[0]), "DeviceSizeY": _um(size[1])}
    if step is not None:
        attrs |= {"StepSizeX": _um(step[0]), "StepSizeY": _um(step[1])}
    attrs |= {"Rows": str(grid.rows), "Columns": str(grid.columns), "Orientation": "0", "OriginLocation": "2",
              "BinType": "Decimal", "NullBin": str(NULL_BIN), "SupplierName": "maglevctl",
              "GoodDevices": str(sum(n for b, n in counts.items() if table[b][0] == "Pass"))}
    dev = ET.SubElement(m, "Device", attrs)
    ref = lambda x, y, pos: ET.SubElement(dev, "ReferenceDevice", {
        "ReferenceDeviceX": str(x - grid.x0), "ReferenceDeviceY": str(grid.y1 - y),
        "RefDevicePosX": _um(pos[0]), "RefDevicePosY": _um(pos[1])})
    ref(0, 0, ref_pos)
    for col, row, pos in marks:
        ref(col, row, pos)
    for b, (quality, desc) in table.items():
        if counts[b]:
            ET.SubElement(dev, "Bin", {"BinCode": f"{b:03d}", "BinCount": str(counts[b]), "BinQuality": quality,
                                       "BinDescription": desc})
    data = ET.SubElement(dev, "Data", {"MapName": name, "MapVersion": "1"})
    for codes in grid.rows_from_top():
        ET.SubElement(data, "Row").text = " ".join(f"{c:03d}" for c in codes)


def to_g85(layout: WaferLayout | StepperJob, wafer_id: str = "maglevctl-grid") -> str:
    job = as_job(layout)
    lay = job.layout
    wx, wy = lay.wafer_offset_m
    maps = ET.Element("Maps")
    marks = [(m.col, m.row, (m.x_m - wx, m.y_m - wy)) for m in job.marks]
    _map(maps, wafer_id, lay, field_codes(lay), FIELD_BINS, lay.field_m, lay.pitch_m, lay.offset_m, "exposure", marks)
    d = lay.dies
    if not d.is_field:
        k = d.index.index((0, 0))
        ref = (lay.offset_m[0] + d.offsets_m[k, 0], lay.offset_m[1] + d.offsets_m[k, 1])
        _map(maps, wafer_id, lay, die_codes(lay), DIE_BINS, d.die_m, d.pitch_m if uniform_die_lattice(lay) else None,
             ref, "dies")
    ET.indent(maps, space=" ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(maps, encoding="unicode") + "\n"


def read_g85(text: str, map_name: str = "exposure") -> dict:
    """Parse a G85 map as written by :func:`to_g85` (the Map whose Data is ``map_name``, else
    the first).

    Returns {"rows", "columns", "bins": {code: count}, "cells": {(col, row): code}} with
    (col, row) in maglevctl's cell indices, recovered through the reference device.
    Raises ValueError on a map whose rows or columns disagree with its header.
    """
    root = ET.fromstring(text)
    devs = root.findall("Map/Device")
    if not devs:
        raise ValueError("no Maps/Map/Device element")
    dev = next((d for d in devs if (d.find("Data") is not None and d.find("Data").get("MapName") == map_name)), devs[0])
    nrows, ncols, null = int(dev.get("Rows")), int(dev.get("Columns")), int(dev.get("NullBin"))
    ref = dev.find("ReferenceDevice")
    rx, ry = int(ref.get("ReferenceDeviceX")), int(ref.get("ReferenceDeviceY"))
    rows = dev.findall("Data/Row")
    if len(rows) != nrows:
        raise ValueError(f"header says {nrows} rows, data has {len(rows)}")
    cells = {}
    for y, row in enumerate(rows):
        codes = [int(t) for t in (row.text or "").split()]
        if len(codes) != ncols:
            raise ValueError(f"row {y}: header says {ncols} columns, data has {len(codes)}")
        for x, code in enumerate(codes):
            if code != null:
                cells[(x - rx, ry - y)] = code
    bins = {int(b.get("BinCode")): int(b.get("BinCount")) for b in dev.findall("Bin")}
    return {"rows": nrows, "columns": ncols, "bins": bins, "cells": cells}
