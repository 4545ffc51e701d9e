"""PNG wafer map of a stepper job: wafer outline with flat or notch, edge exclusion, exposed
and skipped partial fields, dies by bin, alignment marks, FEM values, unreachable sites, the
stage travel and the exposure order. Stage coordinates, mm.

Fields and dies are drawn as one PolyCollection each (vertices built with numpy), so a
300 mm wafer of 0.55 mm fields (about 230 000 cells) draws in seconds. Unreachable sites
(outside the stage travel) are grey fields with a grey cross at the centre; the exposure path
joins only the reachable sites, as the order does. With a FEM the exposed fields are coloured
by dose (or by focus without a dose ramp), and each column's dose and each row's focus are
written along the top and the left. Dies are drawn when at most MAX_DRAWN_DIES are on the
wafer; edges are left out of collections of more than MANY_CELLS cells (they would be below a
pixel).

matplotlib is imported inside :func:`layout_figure` (Agg backend), never at import time.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.grid.job import StepperJob, as_job
from maglevctl.grid.layout import WaferLayout

UNREACHABLE_GID = "unreachable"  # gids of the artists, so tests can find them
PATH_GID = "exposure-order"
MARKS_GID = "marks"
DIES_GID = "dies"
FIELDS_GID = "fields"
MAX_DRAWN_DIES = 20_000
MANY_CELLS = 5_000

def _outline(layout: WaferLayout, inset: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed outline (wafer coordinates, m) of the wafer eroded by ``inset`` (0 = the wafer)."""
    wf = layout.wafer
    r = wf.radius_m - inset
    a = np.linspace(0.0, 2.0 * math.pi, 3601)
    x, y = r * np.cos(a), r * np.sin(a)
    if wf.flat_y_m is not None:
        # points of the circle below the flat line project onto the chord
        y = np.maximum(y, wf.flat_y_m + inset)
    if wf.notch:
        ax, ay = wf.notch_apex
        ax_ = np.abs(x - ax)
        vee = ay - ax_ + inset * math.sqrt(2.0)
        if inset > 0.0:  # the eroded notch has a round cap of radius ``inset`` at the tip
            cap = ax_ <= inset / math.sqrt(2.0)
            vee = np.where(cap, ay + np.sqrt(np.maximum(inset * inset - ax_ * ax_, 0.0)), vee)
        low = y < 0.0
        y = np.where(low, np.maximum(y, vee), y)
    return x, y


def _rects(cx, cy, w: float, h: float) -> np.ndarray:
    """(n, 4, 2) corners of w x h rectangles centred at (cx, cy), for a PolyCollection."""
    cx, cy = np.asarray(cx, float), np.asarray(cy, float)
    dx = np.array([-0.5, 0.5, 0.5, -0.5]) * w
    dy = np.array([-0.5, -0.5, 0.5, 0.5]) * h
    return np.stack([cx[:, None] + dx, cy[:, None] + dy], axis=-1)


def plot_layout(layout: WaferLayout | StepperJob, path, dpi: int = 130) -> None:
    """Write the wafer map of ``layout`` as a PNG to ``path``."""
    fig = layout_figure(layout)  # first: it selects the Agg backend before pyplot is imported
    import matplotlib.pyplot as plt

    try:
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)


COLORS = {  # face, edge
    "complete": ("#9cc3e6", "#2b5d8a"),
    "partial_exposed": ("#c9e4c5", "#3f7f3a"),
    "partial_skipped": ("#e4e4e4", "#a8a8a8"),
    "unreachable": ("#d0d0d0", "#6e6e6e"),
}
DIE_COLORS = {1: "none", 2: "#f4b6b6", 3: "none", 4: "none"}  # by die bin (maglevctl.grid.bins)


def layout_figure(layout: WaferLayout | StepperJob):
    """The wafer map of ``layout`` as a matplotlib Figure (the caller closes it)."""
    job = as_job(layout)
    layout = job.layout
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.patches import Patch, Rectangle

    mm = 1e3
    wx, wy = layout.wafer_offset_m
    w, h = layout.field_m
    fig, ax = plt.subplots(figsize=(7.6, 8.4))

    (tx0, tx1), (ty0, ty1) = layout.travel_m
    ax.add_patch(Rectangle((tx0 * mm, ty0 * mm), (tx1 - tx0) * mm, (ty1 - ty0) * mm, fill=False,
                           ec="tab:purple", lw=1.2, ls=(0, (6, 3)), zorder=4))
    ox, oy = _outline(layout, 0.0)
    ax.fill((ox + wx) * mm, (oy + wy) * mm, fc="#eef1f5", ec="none", zorder=0)
    ax.plot((ox + wx) * mm, (oy + wy) * mm, color="#222222", lw=1.5, zorder=4)
    ex, ey = _outline(layout, layout.wafer.edge_m)
    ax.plot((ex + wx) * mm, (ey + wy) * mm, color="tab:orange", lw=1.0, ls="--", zorder=4)

    exposed = {(s.col, s.row) for s in layout.exposed}
    groups = {
        "complete": [s for s in layout.sites if not s.partial],
        "partial_exposed": [s for s in layout.sites if s.partial],
        "partial_skipped": [s for s in layout.partial if (s.col, s.row) not in exposed],
        "unreachable": layout.unreachable,
    }
    many = sum(len(g) for g in groups.values()) > MANY_CELLS
    fem_norm = _fem_colours(job)
    for name, sites in groups.items():
        if not sites:
            continue
        fc, ec = COLORS[name]
        pc = PolyCollection(_rects([s.x_m * mm for s in sites], [s.y_m * mm for s in sites], w * mm, h * mm),
                            closed=True, facecolors=fc, edgecolors="none" if many else ec,
                            linewidths=0.0 if many else 0.6, zorder=2,
                            hatch=None if many or name != "partial_skipped" else "//")
        pc.set_gid(f"{FIELDS_GID}:{name}")
        if fem_norm is not None and name != "partial_skipped":
            values, cmap, norm = fem_norm
            pc.set_facecolors(cmap(norm([values[(s.col, s.row)] for s in sites])))
        ax.add_collection(pc)
    if 0 < len(layout.unreachable) <= MANY_CELLS:  # exposed but never visited: grey, crossed, off the path
        ux = [u.x_m * mm for u in layout.unreachable]
        uy = [u.y_m * mm for u in layout.unreachable]
        ax.plot(ux, uy, ls="none", marker="x", ms=6, mew=1.4, color="#5a5a5a", zorder=6, gid=UNREACHABLE_GID)
    n_dies = _draw_dies(ax, layout, PolyCollection, mm)

    xs = np.array([s.x_m for s in layout.sites]) * mm
    ys = np.array([s.y_m for s in layout.sites]) * mm
    if len(xs) > 1:
        seg = np.stack([np.column_stack([xs[:-1], ys[:-1]]), np.column_stack([xs[1:], ys[1:]])], axis=1)
        lc = LineCollection(seg, cmap="viridis", lw=1.6 if not many else 0.4, zorder=5)
        lc.set_array(np.arange(len(seg)))
        lc.set_gid(PATH_GID)
        ax.add_collection(lc)
    ax.plot(xs[:1], ys[:1], marker="o", ms=8, color="tab:green", mec="k", zorder=6, ls="none")
    ax.plot(xs[-1:], ys[-1:], marker="s", ms=7, color="tab:red", mec="k", zorder=6, ls="none")
    if len(xs) <= 150 and not job.fem:
        fs = max(4.5, min(7.0, 0.9 * min(w, h) * mm * 60.0 / (layout.wafer.diameter_m * mm)))
        for i, (x, y) in enumerate(zip(xs, ys)):
            ax.text(x - 0.42 * w * mm, y + 0.42 * h * mm, str(i), fontsize=fs, ha="left", va="top", color="#17324d", zorder=7)
    if job.marks:
        ax.plot([m.x_m * mm for m in job.marks], [m.y_m * mm for m in job.marks], ls="none", marker="+", ms=7,
                mew=1.5, color="#c2185b", zorder=8, gid=MARKS_GID)

    r = layout.wafer.radius_m * mm
    lo = min(wx * mm - r, tx0 * mm) - 4
    hi_x = max(wx * mm + r, tx1 * mm) + 4
    lo_y = min(wy * mm - r, ty0 * mm) - 4
    hi_y = max(wy * mm + r, ty1 * mm) + 4
    ax.set_xlim(lo, hi_x)
    ax.set_ylim(lo_y, hi_y)
    ax.set_aspect("equal")
    ax.set_xlabel("stage x (mm)")
    ax.set_ylabel("stage y (mm)")
    ax.grid(True, lw=0.3, alpha=0.5)
    if fem_norm is not None:
        _fem_labels(ax, job, mm, fem_norm, fig)

    ax.set_title(_title(job, n_dies), fontsize=8)
    ax.legend(handles=_legend(job, layout, plt, Patch, n_dies), loc="upper center", bbox_to_anchor=(0.5, -0.08),
              ncol=4, fontsize=7.2, frameon=False)
    fig.tight_layout()
    return fig


def _draw_dies(ax, layout, PolyCollection, mm) -> int:
    """Die outlines coloured by die bin, when few enough; returns how many were drawn (0: none)."""
    d = layout.dies
    if d.is_field:
        return 0
    n_cells = len(layout.exposed) + len(layout.partial) - len(layout.exposed_partial)
    if n_cells * d.per_field > MAX_DRAWN_DIES:
        return -n_cells * d.per_field  # not drawn: the caller says so
    from maglevctl.grid.bins import die_codes

    codes = die_codes(layout).codes
    wx, wy = layout.wafer_offset_m
    px, py = d.pitch_m
    ci = lambda x, n: (x // n, x % n)  # lattice index -> (field, die) index
    keys = list(codes)
    cx, cy = [], []
    off = {ij: o for ij, o in zip(d.index, d.offsets_m)}
    for X, Y in keys:
        (c, i), (r, j) = ci(X, d.nx), ci(Y, d.ny)
        o = off[(i, j)]
        cx.append(wx + layout.offset_m[0] + c * layout.pitch_m[0] + o[0])
        cy.append(wy + layout.offset_m[1] + r * layout.pitch_m[1] + o[1])
    faces = [DIE_COLORS[codes[k]] for k in keys]
    pc = PolyCollection(_rects(np.array(cx) * mm, np.array(cy) * mm, d.die_m[0] * mm, d.die_m[1] * mm), closed=True,
                        facecolors=faces, edgecolors="#4a4a4a", linewidths=0.25, zorder=3)
    pc.set_gid(DIES_GID)
    ax.add_collection(pc)
    return len(keys)


def _fem_colours(job):
    """(value per exposed (col, row), cmap, norm) of the FEM colouring, or None without a FEM."""
    if not job.fem:
        return None
    import matplotlib
    from matplotlib.colors import Normalize

    if job.dose is not None:
        values = {k: e.dose_Jm2 / 10.0 for k, e in job.exposures.items()}  # mJ/cm^2
    else:
        values = {k: e.focus_m * 1e6 for k, e in job.exposures.items()}  # um
    lo, hi = min(values.values()), max(values.values())
    return values, matplotlib.colormaps["plasma"], Normalize(lo, hi if hi > lo else lo + 1.0)


def _fem_labels(ax, job, mm, fem_norm, fig) -> None:
    """Each column's dose along the top of the exposed fields, each row's focus along the left,
    and a colour bar."""
    lay = job.layout
    values, cmap, norm = fem_norm
    cols, rows = {}, {}
    for s in lay.exposed:
        e = job.exposure(s)
        cols.setdefault(s.col, (s.x_m, e))
        rows.setdefault(s.row, (s.y_m, e))
    # outside the wafer, where no field hides them
    top = lay.wafer_offset_m[1] + lay.wafer.radius_m + 0.01 * lay.wafer.diameter_m
    left = lay.wafer_offset_m[0] - lay.wafer.radius_m - 0.01 * lay.wafer.diameter_m
    fs = 6.0 if len(cols) < 16 else 4.5
    if job.dose is not None and len(cols) <= 40:
        for c, (x, e) in sorted(cols.items()):
            ax.text(x * mm, top * mm, f"{e.dose_Jm2 / 10.0:g}", fontsize=fs, ha="center", va="bottom",
                    rotation=90, color="#5b1a66", zorder=8)
    if job.focus is not None and len(rows) <= 40:
        for r, (y, e) in sorted(rows.items()):
            ax.text(left * mm, y * mm, f"{e.focus_m * 1e6:+g}", fontsize=fs, ha="right", va="center",
                    color="#1a4d66", zorder=8)
    import matplotlib.cm as cm

    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    what = "dose (mJ/cm^2), per column" if job.dose is not None else "focus (um), per row"
    cb = fig.colorbar(sm, ax=ax, shrink=0.6, pad=0.02)
    cb.set_label(what + ("; focus (um) per row at the left" if job.dose is not None and job.focus is not None else ""),
                 fontsize=7)
    cb.ax.tick_params(labelsize=6)


def _title(job, n_dies: int) -> str:
    lay = job.layout
    wf = lay.wafer
    mm = 1e3
    w, h = lay.field_m
    shape = f"{wf.flat_m * mm:g} mm flat" if wf.flat_m else ("notch" if wf.notch else "no flat")
    d = lay.dies
    dies = "" if d.is_field else (f"; {d.nx} x {d.ny} dies of {d.die_m[0] * mm:g} x {d.die_m[1] * mm:g} mm, "
                                  f"{lay.die_count} complete dies exposed"
                                  + ("" if n_dies >= 0 else f" (die outlines not drawn: {-n_dies:,} dies)"))
    lines = [
        f"{wf.diameter_m * mm:g} mm wafer ({shape}), {w * mm:g} x {h * mm:g} mm fields, scribe {lay.scribe_m * mm:g} mm",
        f"{lay.count} complete fields (DPW estimate {lay.dpw_estimate:.1f}), {len(lay.partial)} partial "
        f"({len(lay.exposed_partial)} exposed: --partial {lay.partial_policy}), {len(lay.unreachable)} unreachable",
        f"offset {lay.offset_m[0] * mm:.3g}, {lay.offset_m[1] * mm:.3g} mm ({lay.offset_mode}); order {lay.order}: "
        f"move time {lay.move_time_s:.2f} s" + (f" (serpentine {lay.move_times_s['serpentine']:.2f} s)"
                                                if lay.order != "serpentine" and "serpentine" in lay.move_times_s else ""),
    ]
    if dies:
        lines.insert(1, dies.lstrip("; "))
    if job.marks:
        lines.append(f"{len(job.marks)} alignment marks on {len({(m.col, m.row) for m in job.marks})} fields")
    return "\n".join(lines)


def _legend(job, layout, plt, Patch, n_dies: int) -> list:
    wf = layout.wafer
    mm = 1e3
    h = [Patch(fc=COLORS["complete"][0], ec=COLORS["complete"][1], label="complete field")]
    if layout.exposed_partial:
        h.append(Patch(fc=COLORS["partial_exposed"][0], ec=COLORS["partial_exposed"][1], label="partial field, exposed"))
    h.append(Patch(fc=COLORS["partial_skipped"][0], ec=COLORS["partial_skipped"][1], hatch="//",
                   label="partial field, skipped"))
    if n_dies > 0:
        h.append(Patch(fc="white", ec="#4a4a4a", lw=0.5, label="die"))
        if layout.exposed_partial:
            h.append(Patch(fc=DIE_COLORS[2], ec="#4a4a4a", lw=0.5, label="edge die (exposed, not complete)"))
    h += [
        plt.Line2D([], [], ls="none", marker="x", mew=1.4, color="#5a5a5a", label="outside stage travel (not visited)"),
        plt.Line2D([], [], color="#222222", lw=1.5, label="wafer"),
        plt.Line2D([], [], color="tab:orange", ls="--", label=f"edge exclusion {wf.edge_m * mm:g} mm"),
        plt.Line2D([], [], color="tab:purple", ls=(0, (6, 3)), label="stage travel"),
        plt.Line2D([], [], color=plt.get_cmap("viridis")(0.5), lw=1.6, label="exposure order"),
        plt.Line2D([], [], marker="o", color="tab:green", mec="k", ls="none", label="first site"),
        plt.Line2D([], [], marker="s", color="tab:red", mec="k", ls="none", label="last site"),
    ]
    if job.marks:
        h.append(plt.Line2D([], [], marker="+", ms=7, mew=1.5, color="#c2185b", ls="none", label="alignment mark"))
    return h
