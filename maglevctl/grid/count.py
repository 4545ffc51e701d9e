"""Counting complete fields (or dies) for many grid offsets at once: the offset search's cost.

A cell range that covers every offset in [0, pitch) is laid over the wafer once
(:func:`_cells`). Fields alone are counted row by row (:func:`_count_by_rows`): in a row of
cells the complete ones are one run of columns, found from the half-chord of the usable
circle at the row's far edge, and only the cells at the two ends of the run (where rounding
may decide) go through :func:`~maglevctl.grid.geometry.complete_mask`, together with whole
rows within reach of a notch. Dies are counted through the full mask per cell
(:func:`maglevctl.grid.dies.exposed_die_counts`). Both agree with the full mask exactly.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.grid.dies import DieGrid, exposed_die_counts
from maglevctl.grid.geometry import Wafer, complete_mask


def _cell_range(radius: float, offset: float, pitch: float, size: float) -> np.ndarray:
    """Every cell index whose field could touch [-radius, radius] along one axis."""
    lo = math.floor((-radius - 0.5 * size - offset) / pitch) - 1
    hi = math.ceil((radius + 0.5 * size - offset) / pitch) + 1
    return np.arange(lo, hi + 1)


def _cells(wafer: Wafer, offset, pitch, field_wh):
    cols = _cell_range(wafer.radius_m, offset[0], pitch[0], field_wh[0])
    rows = _cell_range(wafer.radius_m, offset[1], pitch[1], field_wh[1])
    c, r = np.meshgrid(cols, rows, indexing="xy")
    return c.ravel(), r.ravel()


_COUNT_BLOCK = 1 << 21
"""Offsets x cells evaluated at once by count_complete (2 M: about 16 MB per temporary)."""


def count_complete(wafer: Wafer, offsets: np.ndarray, pitch, field_wh, dies: DieGrid | None = None,
                   partial: str = "skip") -> np.ndarray:
    """Complete-field count for each (dx, dy) row of ``offsets`` (k, 2), all in [0, pitch).

    With ``dies`` it is the count of complete dies on the fields that ``partial`` exposes
    (:func:`maglevctl.grid.dies.exposed_die_counts`), which ``--offset auto`` then maximises.

    Offsets go in blocks of at most _COUNT_BLOCK offset-cell pairs: all 1024 search offsets
    against the 1e5 cells of a narrow field at once would need gigabytes.
    """
    if dies is None:
        return _count_by_rows(wafer, offsets, pitch, field_wh)
    # one cell range that covers every offset in [0, pitch)
    c, r = _cells(wafer, (0.0, 0.0), pitch, field_wh)
    out = np.empty(len(offsets), dtype=np.int64)
    step = max(1, _COUNT_BLOCK // max(1, len(c)))
    for a in range(0, len(offsets), step):
        o = offsets[a:a + step]
        cx = o[:, :1] + c[None, :] * pitch[0]
        cy = o[:, 1:] + r[None, :] * pitch[1]
        out[a:a + step] = exposed_die_counts(wafer, cx, cy, field_wh, dies, partial)
    return out


def _count_by_rows(wafer: Wafer, offsets: np.ndarray, pitch, field_wh) -> np.ndarray:
    """Complete fields per offset (k, 2), as ``complete_mask`` over every cell would count them.

    Per row the run of complete columns is ``lo..hi`` from the half-chord X at the row's far
    edge: the interior ``lo+1..hi-1`` clears the circle by a pitch and more, so it is counted
    without a test; ``lo-1, lo, hi, hi+1`` are tested (rounding at a tie decides only there).
    A row below the flat line holds none (the same comparison as the mask); rows within reach
    of the notch are tested cell by cell.
    """
    w, h = field_wh
    px, py = pitch
    rows = _cell_range(wafer.radius_m, 0.0, py, h)
    cols = _cell_range(wafer.radius_m, 0.0, px, w)
    ru2 = wafer.fit_radius_sq
    if wafer.notch:  # rows whose bottom comes within the edge exclusion of the notch tip
        reach = wafer.notch_apex[1] + wafer.edge_m
        notch_rows = rows[(rows * py - 0.5 * h) < reach]
    else:
        notch_rows = rows[:0]
    out = np.empty(len(offsets), dtype=np.int64)
    step = max(1, _COUNT_BLOCK // max(1, len(rows) * 4 + len(notch_rows) * len(cols)))
    for a in range(0, len(offsets), step):
        o = offsets[a:a + step]
        ox, oy = o[:, :1], o[:, 1:]
        cy = oy + rows[None, :] * py  # the same arithmetic as the mask's cell centres
        y0, y1 = cy - 0.5 * h, cy + 0.5 * h
        far_y = np.maximum(np.abs(y0), np.abs(y1))
        half = np.sqrt(np.maximum(ru2 - far_y * far_y, 0.0))
        lo = np.ceil((-half + 0.5 * w - ox) / px)
        hi = np.floor((half - 0.5 * w - ox) / px)
        free = np.ones(cy.shape, dtype=bool)  # rows counted by the run, not cell by cell
        if len(notch_rows):
            free &= ~np.isin(rows, notch_rows)[None, :]
        ok = free.copy()
        if wafer.flat_y_m is not None:
            ok &= y0 >= wafer.fit_flat_y_m
        n = (np.maximum(hi - lo - 1, 0) * ok).sum(axis=1)
        cand = np.stack([lo - 1, lo, hi, hi + 1], axis=-1)  # (k, rows, 4)
        fresh = np.ones(cand.shape, dtype=bool)  # each column once, when the run is short
        for j in range(1, 4):
            for i in range(j):
                fresh[..., j] &= cand[..., j] != cand[..., i]
        m = complete_mask(wafer, ox[:, :, None] + cand * px, cy[:, :, None], w, h)
        n = n + (m & fresh & free[:, :, None]).sum(axis=(1, 2))
        if len(notch_rows):
            ncy = oy + notch_rows[None, :] * py
            ncx = ox + cols[None, :] * px
            n = n + complete_mask(wafer, ncx[:, None, :], ncy[:, :, None], w, h).sum(axis=(1, 2))
        out[a:a + step] = n
    return out
