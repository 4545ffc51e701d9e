"""SEMI G85 wafer map (XML form), written and read with xml.etree.

The one PyPI package for G85 (``g85``) is a one-author project and not a dependency of
maglevctl; the subset written here is small enough to keep in hand. Layout of the file:

    <Maps>
      <Map xmlns:semi="http://www.semi.org" WaferId=".." FormatRevision="G85-1101">
        <Device ProductId LotId WaferSize DeviceSizeX DeviceSizeY Rows Columns
                Orientation OriginLocation BinType NullBin SupplierName>
          <ReferenceDevice ReferenceDeviceX=".." ReferenceDeviceY=".."/>
          <Bin BinCode BinCount BinQuality BinDescription/>   one per bin used
          <Data MapName MapVersion> <Row>001 001 255 ...</Row> ... </Data>

Field meanings as written by maglevctl:

* ``WaferSize``: wafer diameter in mm. ``DeviceSizeX/Y``: the step pitch (field + scribe) in um.
* ``Orientation="0"``: the flat or notch is at the bottom of the map (our -y).
* ``OriginLocation="2"``: array position (0, 0) is the upper-left cell; rows are written from
  the top (highest ``row``) down and columns left to right.
* ``ReferenceDeviceX/Y``: the array position of cell (col 0, row 0), whose centre is
  ``offset_mm`` from the wafer centre; array x = col - min_col, array y = max_row - row.
* ``BinType="Decimal"``, three digits per cell, single spaces between cells; ``NullBin="255"``
  marks cells off the wafer. Bins: 001 complete field (Pass), 002 partial field (Fail, not
  exposed), 003 complete field outside the stage travel (Fail, not exposed).
* No ``CreateDate``: the same layout always gives the same file.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from maglevctl.grid.layout import WaferLayout

NULL_BIN = 255
BINS = {
    1: ("Pass", "complete field, exposed"),
    2: ("Fail", "partial field, not exposed"),
    3: ("Fail", "complete field outside the stage travel, not exposed"),
}


def to_g85(layout: WaferLayout, wafer_id: str = "maglevctl-grid") -> str:
    cells: dict[tuple[int, int], int] = {}
    for s in layout.sites:
        cells[(s.col, s.row)] = 1
    for s in layout.unreachable:
        cells[(s.col, s.row)] = 3
    for s in layout.partial:
        cells[(s.col, s.row)] = 2
    cols = [c for c, _ in cells] + [0]
    rows = [r for _, r in cells] + [0]
    c0, c1, r0, r1 = min(cols), max(cols), min(rows), max(rows)

    maps = ET.Element("Maps")
    m = ET.SubElement(maps, "Map", {"xmlns:semi": "http://www.semi.org", "WaferId": wafer_id, "FormatRevision": "G85-1101"})
    dev = ET.SubElement(
        m,
        "Device",
        {
            "ProductId": "",
            "LotId": "",
            "WaferSize": f"{layout.wafer.diameter_m * 1e3:g}",
            "DeviceSizeX": f"{layout.pitch_m[0] * 1e6:g}",
            "DeviceSizeY": f"{layout.pitch_m[1] * 1e6:g}",
            "Rows": str(r1 - r0 + 1),
            "Columns": str(c1 - c0 + 1),
            "Orientation": "0",
            "OriginLocation": "2",
            "BinType": "Decimal",
            "NullBin": str(NULL_BIN),
            "SupplierName": "maglevctl",
        },
    )
    ET.SubElement(dev, "ReferenceDevice", {"ReferenceDeviceX": str(0 - c0), "ReferenceDeviceY": str(r1 - 0)})
    counts = {b: sum(1 for v in cells.values() if v == b) for b in BINS}
    for b, (quality, desc) in BINS.items():
        if counts[b]:
            ET.SubElement(dev, "Bin", {"BinCode": f"{b:03d}", "BinCount": str(counts[b]), "BinQuality": quality, "BinDescription": desc})
    data = ET.SubElement(dev, "Data", {"MapName": "exposure", "MapVersion": "1"})
    for r in range(r1, r0 - 1, -1):
        row = ET.SubElement(data, "Row")
        row.text = " ".join(f"{cells.get((c, r), NULL_BIN):03d}" for c in range(c0, c1 + 1))
    ET.indent(maps, space=" ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(maps, encoding="unicode") + "\n"


def read_g85(text: str) -> dict:
    """Parse a G85 map as written by :func:`to_g85`.

    Returns {"rows", "columns", "bins": {code: count}, "cells": {(col, row): code}} with
    (col, row) in maglevctl's cell indices, recovered through the reference device.
    Raises ValueError on a map whose rows or columns disagree with its header.
    """
    root = ET.fromstring(text)
    dev = root.find("Map/Device")
    if dev is None:
        raise ValueError("no Maps/Map/Device element")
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
