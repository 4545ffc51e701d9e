"""Wafer maps read back as site lists: SEMI G85 and SEMI E142 XML -> :class:`SiteMap`.

A *site* of a map is a cell whose bin has quality ``Pass`` (what :mod:`g85` and :mod:`e142`
write for an exposed field). Its position is the centre of the map's first reference device
plus whole steps: in G85 ``RefDevicePosX/Y`` (um) and ``StepSizeX/Y`` (um, else
``DeviceSizeX/Y``); in E142 the reference device's ``Position`` and the layout's ``StepSize``
(units from ``Units`` or the layout's ``DefaultUnits``). Positions are wafer coordinates
(from the wafer centre, +y away from the flat). The cells are read as the map says:
G85 ``OriginLocation`` 1-4 (which corner is array position (0, 0)) and E142
``OriginLocation``/``AxisDirection`` pairs that put the origin in a corner. An E142 map is the
field level when it has one (the shortest ``LayoutSpecifier`` with a bin map); its die map
(``LayoutSpecifier`` one level deeper) gives the complete dies of each field.

Sites come in map order: from the top row down, left to right. Each carries the line of the
XML row it came from, so a problem (a site outside the travel) points at that line.

:func:`read_map` is what ``sites "map.xml"`` (through ``maglevctl.lang.sitefile``) and
``grid --from`` use; :func:`layout_from_map` turns a map into a WaferLayout to order and write.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import xml.parsers.expat
from dataclasses import dataclass
from pathlib import Path

MAX_MAP_BYTES = 20_000_000
_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "micron": 1e-6, "microns": 1e-6, "nm": 1e-9}


class MapError(ValueError):
    """A map that cannot be read as a site list; ``line`` is the XML line, when known."""

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message)
        self.line = line


@dataclass(frozen=True, slots=True)
class MapSite:
    """A Pass cell: its (col, row) (cell (0, 0) is the reference device), centre (m, wafer
    coordinates), whether the map marks it partial, its complete dies (None: not stated) and
    the XML line of its row."""

    col: int
    row: int
    x_m: float
    y_m: float
    partial: bool = False
    dies: int | None = None
    line: int | None = None


@dataclass(frozen=True)
class SiteMap:
    """The sites of a map and the geometry it states (None where it states none), in m."""

    kind: str  # "g85" or "e142"
    sites: list[MapSite]
    pitch_m: tuple[float, float]
    offset_m: tuple[float, float]  # centre of cell (0, 0), wafer coordinates
    field_m: tuple[float, float] | None = None
    diameter_m: float | None = None
    die_m: tuple[float, float] | None = None
    die_pitch_m: tuple[float, float] | None = None
    dies_xy: tuple[int, int] | None = None


# --- parsing helpers ---------------------------------------------------------------------


def _parse(text: str):
    """(root, {element: line}) with namespaces stripped from the tags; raises MapError."""
    if "<!ENTITY" in text:
        raise MapError("entity declarations are not accepted in a map")
    lines: list[int] = []
    p = xml.parsers.expat.ParserCreate()
    p.StartElementHandler = lambda name, attrs: lines.append(p.CurrentLineNumber)
    try:
        p.Parse(text, True)
        root = ET.fromstring(text)
    except (xml.parsers.expat.ExpatError, ET.ParseError) as exc:
        raise MapError(f"not well-formed XML: {exc}", getattr(exc, "lineno", None)) from None
    where = {}
    for el, line in zip(root.iter(), lines):  # both walk the elements in document order
        el.tag = el.tag.split("}", 1)[-1]  # E142 is namespaced (any schema version), G85 may be
        where[el] = line
    return root, where


def _num(el, attr: str, kind=float, where=None, what: str = ""):
    v = el.get(attr)
    line = where.get(el) if where else None
    if v is None:
        raise MapError(f"{what or el.tag} has no {attr} attribute", line)
    try:
        x = kind(v)
    except ValueError:
        raise MapError(f"{what or el.tag} {attr}={v!r} is not {'an integer' if kind is int else 'a number'}", line) from None
    if kind is float and not math.isfinite(x):
        raise MapError(f"{what or el.tag} {attr}={v!r} is not finite", line)
    return x


def _tokens(text: str | None, bin_type: str, line, ncols: int | None = None) -> list[str]:
    t = (text or "").strip()
    if bin_type.lower() == "decimal":
        return t.split()
    width = {"ascii": 1, "hexadecimal": 2, "integer2": 4}.get(bin_type.lower())
    if width is None:
        raise MapError(f"BinType {bin_type!r} is not read (Decimal, Ascii, HexaDecimal, Integer2 are)", line)
    t = t.replace(" ", "") if width > 1 else t
    return [t[i:i + width] for i in range(0, len(t), width)]


def _same(code: str, key: str, bin_type: str) -> bool:
    if bin_type.lower() in ("decimal",):
        try:
            return int(code) == int(key)
        except ValueError:
            return code == key
    if bin_type.lower() in ("hexadecimal", "integer2"):
        return code.upper() == key.upper()
    return code == key


# --- G85 ---------------------------------------------------------------------------------


_G85_ORIGIN = {1: (+1, -1), 2: (+1, +1), 3: (-1, +1), 4: (-1, -1)}
"""G85 OriginLocation -> (x step of the array's columns, y step of its rows) on the wafer:
1 lower left, 2 upper left, 3 upper right, 4 lower right (array (0, 0) in that corner)."""


def parse_g85(text: str) -> SiteMap:
    """The exposure Map of a G85 file (``Data MapName="exposure"``, else the first Map)."""
    from maglevctl.grid.bins import FIELD_BINS

    root, where = _parse(text)
    devs = [d for d in root.iter("Device")]
    if not devs:
        raise MapError("no Map/Device element: not a G85 map")
    dev = next((d for d in devs if d.find("Data") is not None and d.find("Data").get("MapName") == "exposure"), devs[0])
    bin_type = dev.get("BinType", "Ascii")
    null = dev.get("NullBin")
    ref = dev.find("ReferenceDevice")
    if ref is None:
        raise MapError("the Device has no ReferenceDevice: the map gives no position", where.get(dev))
    if ref.get("RefDevicePosX") in (None, "") or ref.get("RefDevicePosY") in (None, ""):
        raise MapError("the ReferenceDevice has no RefDevicePosX/RefDevicePosY: the map gives no position to place "
                       "its sites by", where.get(ref))
    rx, ry = _num(ref, "ReferenceDeviceX", int, where), _num(ref, "ReferenceDeviceY", int, where)
    pos = (_num(ref, "RefDevicePosX", float, where) * 1e-6, _num(ref, "RefDevicePosY", float, where) * 1e-6)
    sx = dev.get("StepSizeX") and _num(dev, "StepSizeX", float, where)
    sy = dev.get("StepSizeY") and _num(dev, "StepSizeY", float, where)
    dx = dev.get("DeviceSizeX") and _num(dev, "DeviceSizeX", float, where)
    dy = dev.get("DeviceSizeY") and _num(dev, "DeviceSizeY", float, where)
    step = (sx or dx, sy or dy)
    if not (step[0] and step[1] and step[0] > 0 and step[1] > 0):
        raise MapError("the Device gives no positive StepSizeX/Y or DeviceSizeX/Y: cannot space its sites", where.get(dev))
    origin = _num(dev, "OriginLocation", int, where) if dev.get("OriginLocation") else 2
    if origin not in _G85_ORIGIN:
        raise MapError(f"OriginLocation {origin} is not read (1 to 4 are)", where.get(dev))
    ux, uy = _G85_ORIGIN[origin]
    passing = {b.get("BinCode"): b.get("BinDescription", "") for b in dev.findall("Bin")
               if (b.get("BinQuality") or "").lower() == "pass"}
    if not dev.findall("Bin"):
        raise MapError("the Device has no Bin elements: cannot tell which cells are sites", where.get(dev))
    rows = dev.findall("Data/Row")
    if dev.get("Rows") and int(dev.get("Rows")) != len(rows):
        raise MapError(f"the Device says Rows={dev.get('Rows')}, its Data has {len(rows)}", where.get(dev))
    sites = []
    for y, row in enumerate(rows):
        codes = _tokens(row.text, bin_type, where.get(row))
        if dev.get("Columns") and len(codes) != int(dev.get("Columns")):
            raise MapError(f"this row has {len(codes)} cells, the Device says Columns={dev.get('Columns')}", where.get(row))
        for x, code in enumerate(codes):
            if null is not None and _same(code, null, bin_type):
                continue
            hit = next((desc for key, desc in passing.items() if _same(code, key, bin_type)), None)
            if hit is None:
                continue
            col, r = ux * (x - rx), uy * (ry - y)
            sites.append(MapSite(col, r, pos[0] + col * step[0] * 1e-6, pos[1] + r * step[1] * 1e-6,
                                 hit == FIELD_BINS[4][1], None, where.get(row)))
    size = (dx * 1e-6, dy * 1e-6) if dx and dy else None
    dia = float(dev.get("WaferSize")) * 1e-3 if dev.get("WaferSize") else None
    return SiteMap("g85", _top_down(sites), (step[0] * 1e-6, step[1] * 1e-6), pos, size, dia)


def _top_down(sites: list[MapSite]) -> list[MapSite]:
    return sorted(sites, key=lambda s: (-s.row, s.col))


# --- E142 --------------------------------------------------------------------------------


_E142_AXES = {  # (OriginLocation, AxisDirection) -> wafer x step per array column, y step per array row
    ("UpperLeft", "DownRight"): (+1, -1),
    ("LowerLeft", "UpRight"): (+1, +1),
    ("UpperRight", "DownLeft"): (-1, -1),
    ("LowerRight", "UpLeft"): (-1, +1),
}


def _length(el, where, layout) -> tuple[float, float]:
    units = el.get("Units") or layout.get("DefaultUnits") or "mm"
    f = _UNITS.get(units.strip().lower())
    if f is None:
        raise MapError(f"unit {units!r} is not read (use mm, um, micron or nm)", where.get(el))
    return _num(el, "X", float, where) * f, _num(el, "Y", float, where) * f


def _e142_grid(sm, where, layouts):
    """(layout, bin map, rows, reference, unit steps, bin type) of one SubstrateMap."""
    spec = sm.get("LayoutSpecifier", "")
    lay = layouts.get(spec.split("/")[-1])
    if lay is None:
        raise MapError(f"LayoutSpecifier {spec!r} names no Layout", where.get(sm))
    bcm = sm.find("Overlay/BinCodeMap")
    key = (sm.get("OriginLocation", "LowerLeft"), sm.get("AxisDirection", "UpRight"))
    if key not in _E142_AXES:
        raise MapError(f"OriginLocation {key[0]} with AxisDirection {key[1]} is not read (the origin must be a corner, "
                       "the axes pointing into the map)", where.get(sm))
    if bcm.get("MapType", "2DArray") != "2DArray":
        raise MapError(f"MapType {bcm.get('MapType')!r} is not read (2DArray is)", where.get(bcm))
    ref = next((r for r in sm.iter("ReferenceDevice") if r.find("Position") is not None), None)
    if ref is None:
        raise MapError("no ReferenceDevice with a Position: the map gives no position to place its sites by",
                       where.get(sm))
    return lay, bcm, bcm.findall("BinCode"), ref, _E142_AXES[key], bcm.get("BinType", "Decimal")


def _cells(sm, where, layouts):
    """{(col, row): (code, line)} of one SubstrateMap, (col, row) from its reference device,
    plus the bin map's (bin type, pass codes, null, layout, reference position, step)."""
    lay, bcm, rows, ref, (ux, uy), bin_type = _e142_grid(sm, where, layouts)
    coord = ref.find("Coordinates")
    if coord is None:
        raise MapError("the ReferenceDevice has no Coordinates", where.get(ref))
    rx, ry = _num(coord, "X", int, where), _num(coord, "Y", int, where)
    # a map of a nested layout (Wafer/Field/Die) spans the product of the Dimensions on its path
    nx = ny = 1
    for lid in sm.get("LayoutSpecifier", "").split("/"):
        dim = layouts[lid].find("Dimension") if lid in layouts else None
        if dim is not None:
            nx, ny = nx * _num(dim, "X", int, where), ny * _num(dim, "Y", int, where)
    spec = sm.get("LayoutSpecifier", "")
    if ny != len(rows):
        raise MapError(f"the Dimensions along {spec!r} give {ny} rows, its map has {len(rows)}", where.get(bcm))
    null = bcm.get("NullBin")
    cells = {}
    for y, row in enumerate(rows):
        codes = _tokens(row.text, bin_type, where.get(row))
        if len(codes) != nx:
            raise MapError(f"this BinCode row has {len(codes)} cells, the Dimensions along {spec!r} give {nx}",
                           where.get(row))
        for x, code in enumerate(codes):
            if null is None or not _same(code, null, bin_type):
                cells[(ux * (x - rx), uy * (y - ry))] = (code, where.get(row))
    defs = {d.get("BinCode"): d for d in bcm.iter("BinDefinition")}
    if not defs:
        raise MapError("the BinCodeMap has no BinDefinitions: cannot tell which cells are sites", where.get(bcm))
    step_el = lay.find("StepSize") if lay.find("StepSize") is not None else lay.find("DeviceSize")
    if step_el is None:
        raise MapError(f"Layout {lay.get('LayoutId')!r} has no StepSize or DeviceSize: cannot space its sites",
                       where.get(lay))
    step = _length(step_el, where, lay)
    pos = _length(ref.find("Position"), where, lay)
    return cells, defs, bin_type, lay, pos, step


def _passes(code: str, defs: dict, bin_type: str):
    d = next((v for k, v in defs.items() if _same(code, k, bin_type)), None)
    return d if d is not None and (d.get("BinQuality") or "").lower() == "pass" else None


def parse_e142(text: str) -> SiteMap:
    from maglevctl.grid.bins import FIELD_BINS

    root, where = _parse(text)
    if root.tag != "MapData":
        raise MapError(f"the root element is {root.tag}, not MapData: not an E142 map", where.get(root))
    layouts = {l.get("LayoutId"): l for l in root.iter("Layout")}
    maps = [sm for sm in root.iter("SubstrateMap") if sm.find("Overlay/BinCodeMap") is not None]
    if not maps:
        raise MapError("no SubstrateMap with a BinCodeMap", where.get(root))
    top = min(maps, key=lambda sm: len(sm.get("LayoutSpecifier", "").split("/")))
    cells, defs, bin_type, lay, pos, step = _cells(top, where, layouts)
    spec = top.get("LayoutSpecifier", "")
    sub = next((sm for sm in maps if sm.get("LayoutSpecifier", "").rsplit("/", 1)[0] == spec), None)
    die_lay = held = None
    if sub is not None:
        die_lay = layouts.get(sub.get("LayoutSpecifier").split("/")[-1])
        dim = die_lay.find("Dimension")
        nx, ny = _num(dim, "X", int, where), _num(dim, "Y", int, where)
        dcells, ddefs, dtype, *_ = _cells(sub, where, layouts)
        held = {}
        for (x, y), (code, _) in dcells.items():
            if _passes(code, ddefs, dtype) is not None:
                held[(x // nx, y // ny)] = held.get((x // nx, y // ny), 0) + 1
    sites = []
    for (c, r), (code, line) in cells.items():
        d = _passes(code, defs, bin_type)
        if d is not None:
            sites.append(MapSite(c, r, pos[0] + c * step[0], pos[1] + r * step[1],
                                 d.get("BinDescription") == FIELD_BINS[4][1],
                                 None if held is None else held.get((c, r), 0), line))
    size = lay.find("DeviceSize")
    wafer = next((l for l in layouts.values() if l.get("TopLevel", "").lower() == "true"), None)
    dia = None
    if wafer is not None and wafer.find("DeviceSize") is not None and wafer is not lay:
        dia = _length(wafer.find("DeviceSize"), where, wafer)[0]
    die = {}
    if die_lay is not None:
        d = die_lay.find("DeviceSize")
        s = die_lay.find("StepSize")
        die = {"die_m": _length(d, where, die_lay) if d is not None else None,
               "die_pitch_m": _length(s, where, die_lay) if s is not None else None,
               "dies_xy": (nx, ny)}
    return SiteMap("e142", _top_down(sites), step, pos, _length(size, where, lay) if size is not None else None,
                   dia, **die)


# --- entry points ------------------------------------------------------------------------


def read_map_text(text: str) -> SiteMap:
    """A G85 (root ``Maps`` or ``Map``) or E142 (root ``MapData``) map; raises MapError."""
    head = re.search(r"<\s*(?:[A-Za-z_][\w.-]*:)?(Maps|Map|MapData)\b", text)
    if head is None:
        raise MapError("neither a G85 map (root element Maps) nor an E142 map (root element MapData)")
    sm = parse_e142(text) if head.group(1) == "MapData" else parse_g85(text)
    if not sm.sites:
        raise MapError("the map has no site: no cell has a bin of quality Pass")
    return sm


def read_map(path) -> SiteMap:
    """Read the map at ``path``; raises MapError (also for a file that is too large or not
    UTF-8) and OSError for a file that cannot be opened."""
    path = Path(path)
    size = path.stat().st_size
    if size > MAX_MAP_BYTES:
        raise MapError(f"the map is {size:,} bytes; the limit is {MAX_MAP_BYTES:,}")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MapError(f"not UTF-8 text (byte {exc.start})") from None
    return read_map_text(text)


def layout_from_map(stage, site_map: SiteMap, order: str = "serpentine", wafer_offset_m=(0.0, 0.0), *,
                    compare: bool = False, cost=None, time_limit_s: float = 2.0):
    """A WaferLayout of the map's sites (stage coordinates = wafer coordinates + wafer offset),
    ordered and timed like :func:`~maglevctl.grid.layout.plan_wafer`'s.

    The map states no edge exclusion, flat or partial fields that are not sites: the wafer is a
    plain disc with no edge exclusion, and ``partial`` holds only the sites the map marks partial.
    """
    from maglevctl.grid.dies import DieGrid
    from maglevctl.grid.layout import Site, Wafer, WaferLayout, dpw_estimate, order_for_stage

    wox, woy = (float(v) for v in wafer_offset_m)
    field = site_map.field_m or site_map.pitch_m
    if site_map.dies_xy and site_map.die_m:
        die_pitch = site_map.die_pitch_m or site_map.die_m
        dies = DieGrid(site_map.die_m, max(0.0, die_pitch[0] - site_map.die_m[0]), *site_map.dies_xy,
                       is_field=site_map.dies_xy == (1, 1) and site_map.die_m == field)
    else:
        dies = DieGrid.of_field(field)
    sites = [Site(s.col, s.row, s.x_m + wox, s.y_m + woy, s.partial,
                  s.dies if s.dies is not None else (0 if s.partial else dies.per_field)) for s in site_map.sites]
    far = max(math.hypot(s.x_m - wox, s.y_m - woy) + math.hypot(*field) / 2 for s in sites)
    dia = site_map.diameter_m or 2 * far
    travel, unreachable, result = order_for_stage(stage, sites, order, compare=compare, cost=cost,
                                                  time_limit_s=time_limit_s)
    pitch = dies.pitch_m if not dies.is_field else site_map.pitch_m
    return WaferLayout(
        wafer=Wafer(dia, 0.0, None, False), field_m=field, scribe_m=max(0.0, site_map.pitch_m[0] - field[0]),
        pitch_m=site_map.pitch_m, offset_m=site_map.offset_m, offset_mode="map", offset_counts={},
        wafer_offset_m=(wox, woy), sites=result.paths[order], partial=[s for s in sites if s.partial],
        unreachable=unreachable, order=order,
        move_time_s=result.times_s[order], move_times_s=dict(result.times_s),
        dpw_estimate=dpw_estimate(dia, pitch[0] * pitch[1]), travel_m=travel, dies=dies, partial_policy="map",
        offset_metric="fields", offset_steps=0, dpw_pitch_m=pitch, solver=result.solver)
