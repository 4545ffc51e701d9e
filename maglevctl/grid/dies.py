"""Dies inside the reticle field, and which of them are complete on the wafer.

A field (the reticle image, ``w x h``) holds ``nx x ny`` dies of ``die_m = (dw, dh)`` at the
die pitch ``(dw + s, dh + s)``, ``s`` the die scribe: as many as fit, ``n = floor((w + s) /
(dw + s))`` per axis, and the array is centred in the field. Die ``(i, j)`` (i from the left,
j from the bottom, like columns and rows) has its centre at the field centre plus
``((i - (nx - 1) / 2) * pitch_x, (j - (ny - 1) / 2) * pitch_y)``.

Without a die size the field is its own single die (``DieGrid.of_field``), so a die count is
then a complete-field count and every rule below reads the same for both.

A die is *complete* under the test of :mod:`maglevctl.grid.geometry` (wholly inside the
edge exclusion, above the flat, clear of the notch). A complete field holds only complete
dies (each die lies inside it); a partial field holds from zero to ``nx * ny - 1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maglevctl.grid.geometry import GridError, Wafer, complete_mask, reaches_radius

PARTIAL_POLICIES = ("skip", "expose")
"""``skip``: only complete fields are exposed. ``expose``: also every partial field that holds
at least one complete die (ASML's cover mode with a minimum of one die per cell)."""

_FIT_TOL = 1e-9  # relative: a die array that fills the field exactly (n * pitch - s = w) still fits


@dataclass(frozen=True, slots=True)
class DieGrid:
    """``nx x ny`` dies of ``die_m`` (m) at ``pitch_m`` (m), centred in the field."""

    die_m: tuple[float, float]
    scribe_m: float
    nx: int
    ny: int
    is_field: bool = False  # no die size was given: the die is the field

    @property
    def pitch_m(self) -> tuple[float, float]:
        return (self.die_m[0] + self.scribe_m, self.die_m[1] + self.scribe_m)

    @property
    def per_field(self) -> int:
        return self.nx * self.ny

    @property
    def offsets_m(self) -> np.ndarray:
        """(nx * ny, 2) die centres relative to the field centre (m), in die order: j (bottom
        up) outer, i (left to right) inner."""
        px, py = self.pitch_m
        i = (np.arange(self.nx) - 0.5 * (self.nx - 1)) * px
        j = (np.arange(self.ny) - 0.5 * (self.ny - 1)) * py
        gx, gy = np.meshgrid(i, j, indexing="xy")
        return np.column_stack([gx.ravel(), gy.ravel()])

    @property
    def index(self) -> list[tuple[int, int]]:
        """(i, j) of each row of :attr:`offsets_m`."""
        return [(i, j) for j in range(self.ny) for i in range(self.nx)]

    @classmethod
    def of_field(cls, field_wh) -> "DieGrid":
        return cls((float(field_wh[0]), float(field_wh[1])), 0.0, 1, 1, is_field=True)


def _mm(v: float) -> str:
    return f"{v * 1e3:g} mm"


def die_grid(field_wh, die_m=None, scribe_m: float = 0.0) -> DieGrid:
    """The dies of a ``field_wh`` (m) field; ``die_m`` is (w, h), one length, or None.

    Raises GridError naming the value: a size that is not positive, a negative scribe, a die
    scribe without a die, or a die that does not fit in the field.
    """
    if not isinstance(scribe_m, (int, float)) or not math.isfinite(scribe_m) or scribe_m < 0.0:
        raise GridError(f"die scribe must be zero or a positive length, got {_mm(scribe_m)}")
    if die_m is None:
        if scribe_m > 0.0:
            raise GridError(f"a die scribe ({_mm(scribe_m)}) needs a die size")
        return DieGrid.of_field(field_wh)
    if isinstance(die_m, (int, float)):
        die_m = (die_m, die_m)
    try:
        dw, dh = (float(v) for v in die_m)
    except (TypeError, ValueError):
        raise GridError(f"die must be a length or a (width, height) pair, got {die_m!r}") from None
    for name, v in (("die width", dw), ("die height", dh)):
        if not math.isfinite(v) or v <= 0.0:
            raise GridError(f"{name} must be a positive length, got {_mm(v)}")
    w, h = field_wh
    nx = math.floor((w + scribe_m) / (dw + scribe_m) * (1 + _FIT_TOL))
    ny = math.floor((h + scribe_m) / (dh + scribe_m) * (1 + _FIT_TOL))
    if nx < 1 or ny < 1:
        raise GridError(f"die {dw * 1e3:g} x {dh * 1e3:g} mm does not fit in the {w * 1e3:g} x {h * 1e3:g} mm field")
    return DieGrid((dw, dh), float(scribe_m), nx, ny)


def die_mask(wafer: Wafer, cx, cy, dies: DieGrid) -> np.ndarray:
    """(n, nx * ny) True where a die of the field centred at (cx[k], cy[k]) is complete."""
    d = dies.offsets_m
    x = np.asarray(cx, dtype=float).reshape(-1, 1) + d[None, :, 0]
    y = np.asarray(cy, dtype=float).reshape(-1, 1) + d[None, :, 1]
    return complete_mask(wafer, x, y, *dies.die_m)


_DIE_BLOCK = 1 << 21
"""Field-die pairs tested at once (2 M: about 16 MB per temporary)."""


def complete_dies(wafer: Wafer, cx, cy, dies: DieGrid) -> np.ndarray:
    """(n,) complete dies in each field centred at (cx, cy) (wafer coordinates, m), in blocks of
    at most _DIE_BLOCK field-die pairs."""
    cx, cy = np.ravel(cx), np.ravel(cy)
    out = np.empty(len(cx), dtype=np.int64)
    step = max(1, _DIE_BLOCK // dies.per_field)
    for a in range(0, len(cx), step):
        out[a:a + step] = die_mask(wafer, cx[a:a + step], cy[a:a + step], dies).sum(axis=1)
    return out


def exposed_die_counts(wafer: Wafer, cx: np.ndarray, cy: np.ndarray, field_wh, dies: DieGrid,
                       partial: str) -> np.ndarray:
    """Complete dies on the exposed fields, per row of the (k, n) cell-centre arrays (m).

    The offset search calls this for k offsets at once. A complete field counts
    ``dies.per_field`` (all its dies are complete); with ``partial="expose"`` each partial field
    adds its complete dies, since it is exposed exactly when it holds one. Only fields that
    reach into the usable disc can hold a complete die, so only those are tested die by die.
    """
    comp = complete_mask(wafer, cx, cy, *field_wh)
    n = comp.sum(axis=1) * dies.per_field
    if partial != "expose" or dies.is_field:
        return n  # a field that is its own die holds no complete die unless it is complete
    near = ~comp & reaches_radius(cx, cy, *field_wh, wafer.usable_radius_m)
    k, _ = np.nonzero(near)
    if len(k):
        held = complete_dies(wafer, cx[near], cy[near], dies)
        n = n + np.bincount(k, weights=held, minlength=cx.shape[0]).astype(np.int64)
    return n
