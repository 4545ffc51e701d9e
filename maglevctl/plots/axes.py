"""Axis habits every panel shares: units, the error axis, line and fault marks, travel."""

from __future__ import annotations

import numpy as np

AXIS_NAMES = ("x", "y", "z")
SYMLOG_FROM_NM = 20.0
"""Error axes that reach past 1 µm are linear inside +-20 nm, the noise band, and logarithmic
beyond it; smaller errors get a linear axis."""


def length_unit(extent_m: float) -> tuple[float, str]:
    """(factor from m, unit) that shows ``extent_m`` with a few digits: mm, µm or nm."""
    if extent_m >= 1e-3:
        return 1e3, "mm"
    return (1e6, "µm") if extent_m >= 1e-6 else (1e9, "nm")


def nice_length(m: float) -> str:
    """``m`` metres with three significant digits in its own unit: 22.7 µm, 41.3 nm."""
    k, unit = length_unit(abs(m))
    return f"{m * k:.3g} {unit}"


def error_axis(ax, top_nm: float, label: str = "error (nm)") -> None:
    """An error axis in nm that keeps its ticks: linear while the errors stay within a few
    times the noise band, symlog with decade ticks (and their minor ticks) beyond it."""
    from matplotlib.ticker import NullFormatter, SymmetricalLogLocator

    top = max(float(top_nm), 1.0) * 1.15
    if top < 50 * SYMLOG_FROM_NM:  # up to about 1 µm a linear axis reads better
        ax.set_ylim(-top, top)
        ax.set_ylabel(label)
        return
    ax.set_yscale("symlog", linthresh=SYMLOG_FROM_NM, linscale=0.6)
    ax.set_ylim(-top, top)
    ax.yaxis.set_major_locator(SymmetricalLogLocator(base=10, linthresh=SYMLOG_FROM_NM))
    ax.yaxis.set_minor_locator(SymmetricalLogLocator(base=10, linthresh=SYMLOG_FROM_NM, subs=np.arange(2, 10)))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_ylabel(label.replace("(nm)", "(nm, symlog)"))


def mark_fault(ax, r) -> None:
    """A red vertical where the first fault stopped the run."""
    if r.faults:
        ax.axvline(r.faults[0].t_s, color="C3", lw=1.2, zorder=4)


def mark_lines(ax, t, line, most: int = 15) -> None:
    """Dotted verticals where the program line changes, numbered at the top when there are
    at most ``most`` of them (more would not be read)."""
    change = np.flatnonzero(np.diff(line) != 0) + 1
    if len(change) > 60:
        change = change[:: max(1, len(change) // 60)]
    for k in change:
        ax.axvline(t[k], color="0.35", lw=0.7, ls=":", zorder=3)
    if len(change) > most:
        return
    last, row, gap = -np.inf, 0, 0.04 * (t[-1] - t[0]) if len(t) > 1 else 0.0
    for k in [0] + list(change):
        if line[k] < 0:
            continue
        row = (row + 1) % 3 if t[k] - last < gap else 0  # close labels step down, not overlap
        ax.text(t[k], 1.0 - 0.06 * row, f" line {int(line[k])}", transform=ax.get_xaxis_transform(), fontsize=7,
                va="top", ha="left", color="0.3")
        last = t[k]


def xy_limits(ax, x, y, k: float, travel=None, margin: float = 0.2) -> None:
    """Equal-aspect limits around the drawn path (x, y in m, drawn times ``k``), a margin
    each side, never past the stage's travel ``travel`` ((xmin, xmax), (ymin, ymax) in m)
    by more than the margin: a path near an edge shows the edge, not empty space beyond it."""
    x0, x1, y0, y1 = float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y))
    half = 0.5 * max(x1 - x0, y1 - y0, 1e-12) * (1 + 2 * margin)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    lims = [[cx - half, cx + half], [cy - half, cy + half]]
    if travel is not None:
        for lim, (lo, hi) in zip(lims, travel):
            pad = margin * (hi - lo) / 2
            shift = max(0.0, (lo - pad) - lim[0]) - max(0.0, lim[1] - (hi + pad))
            lim[0], lim[1] = max(lim[0] + shift, lo - pad), min(lim[1] + shift, hi + pad)
    ax.set_xlim(lims[0][0] * k, lims[0][1] * k)
    ax.set_ylim(lims[1][0] * k, lims[1][1] * k)
    ax.set_aspect("equal", adjustable="box")


def travel_of(stage) -> tuple | None:
    """((xmin, xmax), (ymin, ymax)) in m of ``stage``, or None without one."""
    if stage is None:
        return None
    lim = stage.limits
    return (lim.x.min, lim.x.max), (lim.y.min, lim.y.max)


def window(t, mask) -> tuple[float, float]:
    """First and last time of the samples in ``mask``."""
    ts = t[mask]
    return float(ts[0]), float(ts[-1])
