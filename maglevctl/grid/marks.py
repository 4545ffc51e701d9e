"""Alignment marks: where they sit in the field, and which exposed fields carry them.

A mark is a point of the reticle image, ``(dx, dy)`` from the field centre (m), so it is
printed wherever a field that carries it is exposed. The carrying fields are

* ``"all"``: every exposed field;
* ``"global"``: the four fields for a global alignment: the leftmost and rightmost complete
  field of the row through the wafer centre and the lowest and highest of the column through
  it (the row and column whose centres are nearest the wafer centre), far apart as global
  alignment wants;
* a tuple of (col, row) cells, each of which must be exposed.

A placed mark is in stage coordinates (m), like the sites.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from maglevctl.grid.geometry import GridError

SELECTIONS = ("all", "global")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,15}$")


@dataclass(frozen=True, slots=True)
class Mark:
    """A mark of the reticle: its name and position from the field centre (m)."""

    name: str
    dx_m: float
    dy_m: float


@dataclass(frozen=True, slots=True)
class MarkSpec:
    """Marks and the fields that carry them: "all", "global" or a tuple of (col, row)."""

    marks: tuple[Mark, ...]
    fields: str | tuple[tuple[int, int], ...] = "all"


@dataclass(frozen=True, slots=True)
class PlacedMark:
    """One printed mark: its name, the carrying field and its position (m, stage coordinates)."""

    name: str
    col: int
    row: int
    x_m: float
    y_m: float


def _global_fields(layout) -> list[tuple[int, int]]:
    full = [s for s in layout.exposed if not s.partial] or layout.exposed
    row = min({s.row for s in full}, key=lambda r: (abs(layout.offset_m[1] + r * layout.pitch_m[1]), r))
    col = min({s.col for s in full}, key=lambda c: (abs(layout.offset_m[0] + c * layout.pitch_m[0]), c))
    on_row = sorted(s.col for s in full if s.row == row)
    on_col = sorted(s.row for s in full if s.col == col)
    picks = [(on_row[0], row), (on_row[-1], row), (col, on_col[0]), (col, on_col[-1])]
    return list(dict.fromkeys(picks))  # a narrow wafer may give the same field twice


def carriers(layout, fields) -> list[tuple[int, int]]:
    """The (col, row) cells that carry marks, in the order of ``layout.exposed`` for "all"."""
    if fields == "all":
        return [(s.col, s.row) for s in layout.exposed]
    if fields == "global":
        return _global_fields(layout)
    if isinstance(fields, str):
        raise GridError(f"mark fields must be one of {', '.join(SELECTIONS)} or a list of COL:ROW cells, got {fields!r}")
    exposed = {(s.col, s.row) for s in layout.exposed}
    out = []
    for c, r in fields:
        if (c, r) not in exposed:
            raise GridError(f"the mark field col {c} row {r} is not exposed (marks print only on exposed fields)")
        out.append((int(c), int(r)))
    return list(dict.fromkeys(out))


def place_marks(layout, spec: MarkSpec) -> list[PlacedMark]:
    """Every printed mark, carrier by carrier and, within one, in the order of ``spec.marks``.

    Raises GridError naming the mark: a bad or repeated name, a position outside the field, or
    a carrying field that is not exposed.
    """
    w, h = layout.field_m
    seen = set()
    for m in spec.marks:
        if not _NAME.match(m.name):
            raise GridError(f"mark name {m.name!r}: use a letter, then up to 15 letters, digits or _")
        if m.name in seen:
            raise GridError(f"mark name {m.name!r} is given twice")
        seen.add(m.name)
        if abs(m.dx_m) > 0.5 * w or abs(m.dy_m) > 0.5 * h:
            raise GridError(f"mark {m.name} at {m.dx_m * 1e3:g}, {m.dy_m * 1e3:g} mm from the field centre lies outside "
                            f"the {w * 1e3:g} x {h * 1e3:g} mm field (|dx| <= {0.5 * w * 1e3:g}, |dy| <= {0.5 * h * 1e3:g} mm)")
    at = {(s.col, s.row): s for s in layout.exposed}
    out = []
    for c, r in carriers(layout, spec.fields):
        s = at[(c, r)]
        out += [PlacedMark(m.name, c, r, s.x_m + m.dx_m, s.y_m + m.dy_m) for m in spec.marks]
    return out
