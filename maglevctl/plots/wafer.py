"""Step-and-repeat: the site map coloured by settle time, and the worst site's settle
inside its in-position window."""

from __future__ import annotations

import numpy as np

from maglevctl.plots.axes import error_axis, xy_limits

MARK = {"timeout": ("X", "k"), "out_of_spec": ("o", "C3")}


def worst_site(sites):
    """The site to look at first: one that timed out (the longest wait), else the longest
    settle; None without sites that settle."""
    timed = [s for s in sites if s.status == "timeout"]
    if timed:
        return max(timed, key=lambda s: s.wait_s)
    settled = [s for s in sites if s.settle_s is not None]
    return max(settled, key=lambda s: s.settle_s) if settled else None


def draw_map(ax, r, travel=None) -> None:
    """Each site at its (x, y), coloured by its settle time; timed-out sites as black
    crosses, sites exposed out of spec ringed in red; the worst site labelled."""
    sites = [s for s in r.sites if s.mode is not None] or list(r.sites)
    x = np.array([s.x_m for s in sites])
    y = np.array([s.y_m for s in sites])
    settle = np.array([np.nan if s.settle_s is None else s.settle_s * 1e3 for s in sites])
    pitch = _pitch(x, y)
    size = max(8.0, min(220.0, (pitch * 1e3 * 3.2) ** 2 if pitch else 60.0))
    ok = ~np.isnan(settle)
    sc = ax.scatter(x[ok] * 1e3, y[ok] * 1e3, c=settle[ok], cmap="viridis", s=size, marker="s", edgecolors="none")
    ax.figure.colorbar(sc, ax=ax, label="settle time (ms)", shrink=0.85)
    for status, (marker, color) in MARK.items():
        sel = [i for i, s in enumerate(sites) if s.status == status]
        if sel:
            face = color if marker == "X" else "none"
            ax.scatter(x[sel] * 1e3, y[sel] * 1e3, marker=marker, s=size * 0.8, facecolors=face, edgecolors=color,
                       linewidths=1.2, label=f"{status.replace('_', ' ')} ({len(sel)})")
    w = worst_site(sites)
    if w is not None:
        ax.annotate(f"site {w.index}", (w.x_m * 1e3, w.y_m * 1e3), xytext=(6, 6), textcoords="offset points",
                    fontsize=8, color="C3", weight="bold")
    xy_limits(ax, x, y, 1e3, travel, margin=0.08)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    n_exp = sum(s.status == "exposed" for s in sites)
    ax.set_title(f"{len(sites)} sites, {n_exp} exposed in spec: settle time per site", fontsize=10)
    if any(s.status in MARK for s in sites):
        ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)


def _pitch(x, y) -> float:
    """The smallest spacing between distinct sites (m), 0 for one site."""
    if len(x) < 2:
        return 0.0
    d = np.hypot(np.diff(x), np.diff(y))
    d = d[d > 0]
    return float(d.min()) if len(d) else 0.0


def draw_worst_site(ax, r) -> None:
    """The x and y error of the worst site from its move's end: into the window, then the
    exposure (shaded) with the shutter open."""
    w = worst_site(r.sites)
    tr = r.trace
    if w is None or not len(tr.get("t", ())):
        ax.text(0.5, 0.5, "no site waited for in-position", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return
    sel = tr["site"] == w.index
    t = tr["t"][sel]
    moving = np.any(tr["vel"][sel, :2] != 0, axis=1)
    t_end = float(t[moving][-1]) if np.any(moving) else float(t[0])
    keep = t >= t_end - 0.02
    tt = (t[keep] - t_end) * 1e3
    e = tr["err"][sel][keep][:, :2] * 1e9
    for i, a in enumerate("xy"):
        ax.plot(tt, e[:, i], lw=0.7, color=f"C{i}", label=a)
    win = w.window_m * 1e9
    ax.axhspan(-win, win, color="C2", alpha=0.12, lw=0, label=f"window ±{win:.3g} nm")
    if w.settle_s is not None:
        ax.axvspan(w.settle_s * 1e3, (w.settle_s + w.expose_s) * 1e3, color="C1", alpha=0.2, lw=0,
                   label=f"shutter open {w.expose_s * 1e3:.0f} ms")
        ax.axvline(w.settle_s * 1e3, color="C1", lw=1.0)
    error_axis(ax, float(np.abs(e).max()) if e.size else win)
    ax.set_xlabel("time since the move ended (ms)")
    what = f"settle {w.settle_s * 1e3:.0f} ms" if w.settle_s is not None else f"timed out after {w.wait_s * 1e3:.0f} ms"
    ms = "" if w.ma is None else f", MA x {w.ma[0] * 1e9:.1f} / y {w.ma[1] * 1e9:.1f} nm"
    ax.set_title(f"Worst site {w.index} at ({w.x_m * 1e3:.1f}, {w.y_m * 1e3:.1f}) mm: {what}{ms}", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
