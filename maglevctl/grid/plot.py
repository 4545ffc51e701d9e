"""PNG wafer map: wafer outline with flat or notch, edge exclusion, complete and partial
fields, unreachable sites, the stage travel and the exposure order. Stage coordinates, mm.

Unreachable sites (outside the stage travel) are grey fields with a grey cross at the centre;
the exposure path joins only the reachable sites, as the order does.

matplotlib is imported inside :func:`layout_figure` (Agg backend), never at import time.
"""

from __future__ import annotations

import math

import numpy as np

from maglevctl.grid.layout import WaferLayout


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


UNREACHABLE_GID = "unreachable"  # gid of the cross markers, so tests can find them
PATH_GID = "exposure-order"


def plot_layout(layout: WaferLayout, path, dpi: int = 130) -> None:
    """Write the wafer map of ``layout`` as a PNG to ``path``."""
    fig = layout_figure(layout)  # first: it selects the Agg backend before pyplot is imported
    import matplotlib.pyplot as plt

    try:
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)


def layout_figure(layout: WaferLayout):
    """The wafer map of ``layout`` as a matplotlib Figure (the caller closes it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Patch, Rectangle

    mm = 1e3
    wx, wy = layout.wafer_offset_m
    w, h = layout.field_m
    fig, ax = plt.subplots(figsize=(7.6, 8.0))

    (tx0, tx1), (ty0, ty1) = layout.travel_m
    ax.add_patch(Rectangle((tx0 * mm, ty0 * mm), (tx1 - tx0) * mm, (ty1 - ty0) * mm, fill=False,
                           ec="tab:purple", lw=1.2, ls=(0, (6, 3)), zorder=4))

    ox, oy = _outline(layout, 0.0)
    ax.fill((ox + wx) * mm, (oy + wy) * mm, fc="#eef1f5", ec="none", zorder=0)
    ax.plot((ox + wx) * mm, (oy + wy) * mm, color="#222222", lw=1.5, zorder=4)
    ex, ey = _outline(layout, layout.wafer.edge_m)
    ax.plot((ex + wx) * mm, (ey + wy) * mm, color="tab:orange", lw=1.0, ls="--", zorder=4)

    def rects(sites, **kw):
        return PatchCollection([Rectangle(((s.x_m - w / 2) * mm, (s.y_m - h / 2) * mm), w * mm, h * mm) for s in sites], **kw)

    ax.add_collection(rects(layout.partial, fc="#e4e4e4", ec="#a8a8a8", lw=0.5, hatch="//", zorder=2))
    ax.add_collection(rects(layout.sites, fc="#9cc3e6", ec="#2b5d8a", lw=0.6, zorder=2))
    if layout.unreachable:  # complete but never visited: grey, crossed, off the path
        ax.add_collection(rects(layout.unreachable, fc="#d0d0d0", ec="#6e6e6e", lw=0.6, zorder=2))
        ux = [u.x_m * mm for u in layout.unreachable]
        uy = [u.y_m * mm for u in layout.unreachable]
        ax.plot(ux, uy, ls="none", marker="x", ms=6, mew=1.4, color="#5a5a5a", zorder=6, gid=UNREACHABLE_GID)

    xs = np.array([s.x_m for s in layout.sites]) * mm
    ys = np.array([s.y_m for s in layout.sites]) * mm
    if len(xs) > 1:
        seg = np.stack([np.column_stack([xs[:-1], ys[:-1]]), np.column_stack([xs[1:], ys[1:]])], axis=1)
        lc = LineCollection(seg, cmap="viridis", lw=1.6, zorder=5)
        lc.set_array(np.arange(len(seg)))
        lc.set_gid(PATH_GID)
        ax.add_collection(lc)
    ax.plot(xs[:1], ys[:1], marker="o", ms=8, color="tab:green", mec="k", zorder=6, ls="none")
    ax.plot(xs[-1:], ys[-1:], marker="s", ms=7, color="tab:red", mec="k", zorder=6, ls="none")
    if len(xs) <= 150:
        fs = max(4.5, min(7.0, 0.9 * min(w, h) * mm * 60.0 / (layout.wafer.diameter_m * mm)))
        for i, (x, y) in enumerate(zip(xs, ys)):
            ax.text(x - 0.42 * w * mm, y + 0.42 * h * mm, str(i), fontsize=fs, ha="left", va="top", color="#17324d", zorder=7)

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

    wf = layout.wafer
    shape = f"{wf.flat_m * mm:g} mm flat" if wf.flat_m else ("notch" if wf.notch else "no flat")
    times = ", ".join(f"{k} {v:.2f} s" for k, v in layout.move_times_s.items())
    ax.set_title(
        f"{wf.diameter_m * mm:g} mm wafer ({shape}), {w * mm:g} x {h * mm:g} mm fields, scribe {layout.scribe_m * mm:g} mm\n"
        f"{layout.count} complete (DPW estimate {layout.dpw_estimate:.1f}), {len(layout.partial)} partial, "
        f"{len(layout.unreachable)} unreachable (not in the order); offset {layout.offset_m[0] * mm:.3g}, {layout.offset_m[1] * mm:.3g} mm ({layout.offset_mode})\n"
        f"order {layout.order}: move time {layout.move_time_s:.2f} s  [{times}]",
        fontsize=9,
    )
    handles = [
        Patch(fc="#9cc3e6", ec="#2b5d8a", label="complete field"),
        Patch(fc="#e4e4e4", ec="#a8a8a8", hatch="//", label="partial field"),
        plt.Line2D([], [], ls="none", marker="x", mew=1.4, color="#5a5a5a", mfc="#d0d0d0",
                   label="outside stage travel (not visited)"),
        plt.Line2D([], [], color="#222222", lw=1.5, label="wafer"),
        plt.Line2D([], [], color="tab:orange", ls="--", label=f"edge exclusion {wf.edge_m * mm:g} mm"),
        plt.Line2D([], [], color="tab:purple", ls=(0, (6, 3)), label="stage travel"),
        plt.Line2D([], [], color=plt.get_cmap("viridis")(0.5), lw=1.6, label="exposure order"),
        plt.Line2D([], [], marker="o", color="tab:green", mec="k", ls="none", label="first site"),
        plt.Line2D([], [], marker="s", color="tab:red", mec="k", ls="none", label="last site"),
    ]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=5, fontsize=7.5, frameon=False)
    fig.tight_layout()
    return fig
