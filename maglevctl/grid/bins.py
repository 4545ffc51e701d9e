"""Bin codes of the wafer maps (G85, E142): one per field, and one per die of the die lattice.

Field bins (the exposure map; ``Pass`` = a site the stage exposes):

=====  =======  ==========================================================
code   quality  meaning
=====  =======  ==========================================================
001    Pass     complete field, exposed
002    Fail     partial field, not exposed
003    Fail     exposed field outside the stage travel, not exposed here
004    Pass     partial field holding complete dies, exposed (--partial expose)
=====  =======  ==========================================================

Die bins (dies of every field that touches the wafer; a die wholly off the wafer is null):

=====  =======  ==========================================================
001    Pass     complete die on an exposed field
002    Fail     edge die: on an exposed field, not wholly inside the edge exclusion
003    Fail     skipped: on a partial field that is not exposed
004    Fail     on an exposed field outside the stage travel, not exposed here
=====  =======  ==========================================================

Die lattice: die (i, j) of field (col, row) is cell ``(col * nx + i, row * ny + j)``; it is a
regular lattice of dies only when the field pitch is ``nx`` die pitches (then ``uniform``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl.grid.dies import die_mask
from maglevctl.grid.geometry import touches_wafer_mask

NULL_BIN = 255
FIELD_BINS = {
    1: ("Pass", "complete field, exposed"),
    2: ("Fail", "partial field, not exposed"),
    3: ("Fail", "exposed field outside the stage travel, not exposed"),
    4: ("Pass", "partial field holding complete dies, exposed"),
}
DIE_BINS = {
    1: ("Pass", "complete die on an exposed field"),
    2: ("Fail", "edge die: on an exposed field, not wholly inside the edge exclusion"),
    3: ("Fail", "skipped: on a partial field that is not exposed"),
    4: ("Fail", "on an exposed field outside the stage travel, not exposed"),
}
PASS_QUALITY = "Pass"


@dataclass(frozen=True)
class CodeGrid:
    """Bin codes on a lattice: ``codes[(x, y)]`` in lattice indices (x right, y up), and the
    index box. Cells absent from ``codes`` are null."""

    codes: dict[tuple[int, int], int]
    x0: int
    x1: int
    y0: int
    y1: int

    @property
    def columns(self) -> int:
        return self.x1 - self.x0 + 1

    @property
    def rows(self) -> int:
        return self.y1 - self.y0 + 1

    def rows_from_top(self) -> list[list[int]]:
        """The codes row by row from the top (highest y), left to right, nulls included."""
        return [[self.codes.get((x, y), NULL_BIN) for x in range(self.x0, self.x1 + 1)]
                for y in range(self.y1, self.y0 - 1, -1)]

    def counts(self, table) -> dict[int, int]:
        return {b: sum(1 for v in self.codes.values() if v == b) for b in table}


def _grid(codes: dict, always=((0, 0),)) -> CodeGrid:
    xs = [x for x, _ in codes] + [x for x, _ in always]
    ys = [y for _, y in codes] + [y for _, y in always]
    return CodeGrid(codes, min(xs), max(xs), min(ys), max(ys))


def field_codes(layout) -> CodeGrid:
    """The field bin of every field that touches the wafer; the box always holds cell (0, 0),
    the reference device of the maps."""
    codes: dict[tuple[int, int], int] = {}
    for s in layout.partial:
        codes[(s.col, s.row)] = 2
    for s in layout.sites:
        codes[(s.col, s.row)] = 4 if s.partial else 1
    for s in layout.unreachable:
        codes[(s.col, s.row)] = 3
    return _grid(codes)


def die_codes(layout) -> CodeGrid:
    """The die bin of every die (of a field touching the wafer) that touches the wafer, on the box
    of :func:`field_codes` times the dies per field."""
    dies = layout.dies
    fgrid = field_codes(layout)
    fields = fgrid.codes
    wx, wy = layout.wafer_offset_m
    cells = list(fields)
    cx = np.array([layout.offset_m[0] + c * layout.pitch_m[0] for c, _ in cells])
    cy = np.array([layout.offset_m[1] + r * layout.pitch_m[1] for _, r in cells])
    complete = die_mask(layout.wafer, cx, cy, dies)
    off = dies.offsets_m
    touch = touches_wafer_mask(layout.wafer, cx[:, None] + off[None, :, 0], cy[:, None] + off[None, :, 1], *dies.die_m)
    codes = {}
    for k, (c, r) in enumerate(cells):
        f = fields[(c, r)]
        for d, (i, j) in enumerate(dies.index):
            if not touch[k, d]:
                continue
            if f == 2:
                code = 3
            elif f == 3:
                code = 4
            else:
                code = 1 if complete[k, d] else 2
            codes[(c * dies.nx + i, r * dies.ny + j)] = code
    # the box of the field map times the dies of a field, as the nested E142 layout says
    nx, ny = dies.nx, dies.ny
    return CodeGrid(codes, fgrid.x0 * nx, fgrid.x1 * nx + nx - 1, fgrid.y0 * ny, fgrid.y1 * ny + ny - 1)


def uniform_die_lattice(layout) -> bool:
    """Whether the dies of all fields form one regular lattice (field pitch = n die pitches)."""
    d = layout.dies
    return all(abs(p - n * q) <= 1e-9 * p for p, n, q in zip(layout.pitch_m, (d.nx, d.ny), d.pitch_m))
