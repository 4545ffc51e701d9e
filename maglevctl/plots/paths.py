"""Planar paths: the XY path with the contour error magnified (paper Figs. 11, 12, 14), a
full-rate inset at the largest contour error, and the contour error against time."""

from __future__ import annotations

import numpy as np

from maglevctl.plots.axes import error_axis, length_unit, mark_fault, nice_length, xy_limits
from maglevctl.plots.metrics import contour_error, minmax

INSET = 0.34
"""The inset's side as a fraction of the XY axes."""

INSET_SAMPLES = 250
"""Trace samples either side of the largest error in the inset (50 ms at 5 kHz)."""


def contour(r, mask) -> tuple[np.ndarray, np.ndarray]:
    """(n,) contour error (m) and (n, 2) nearest path points of the part's actual path."""
    tr = r.trace
    return contour_error(tr["ref"][mask, :2], tr["true"][mask, :2])


def magnification(emax: float, extent: float) -> float:
    """A round factor (1, 2 or 5 times a power of ten) that draws ``emax`` as about 4 % of
    the path's ``extent``; 1 when the error shows unmagnified."""
    if not emax > 0 or extent <= 0:
        return 1.0
    raw = 0.04 * extent / emax
    if raw <= 1:
        return 1.0
    p = 10.0 ** np.floor(np.log10(raw))
    return float(max(m * p for m in (1, 2, 5) if m * p <= raw))


STEADY_SAMPLES = 100
"""Samples (20 ms at the full rate) the contour error must stay low for the path to count as
drawn in: a single dip of the approach's tail through the level does not."""


def steady_from(err: np.ndarray) -> int:
    """The first sample after the pattern has drawn in: the stage arrives from the approach
    move still settling (the paper's loop has a slow tail), and its error there is the
    approach's, not the path's. Steady from the first sample that starts STEADY_SAMPLES in a
    row within three times the median error (0 when there is no such stretch)."""
    if not len(err):
        return 0
    low = err <= 3.0 * float(np.median(err))
    w = min(STEADY_SAMPLES, len(err))
    runs = np.convolve(low.astype(np.int32), np.ones(w, np.int32), mode="valid")  # lows in each window
    full = np.flatnonzero(runs == w)
    return int(full[0]) if len(full) else 0


def largest(err: np.ndarray, s0: int) -> int:
    """The sample of the largest contour error of the steady path (from ``s0`` on): the inset's."""
    return s0 + int(np.argmax(err[s0:]))


def draw_xy(ax, r, mask, travel=None, title: str = "XY path") -> None:
    """Setpoint path and actual path, the actual's distance from the path magnified, in the
    part's own window (kept to the stage's ``travel``). The magnification and the inset are
    those of the steady path: the part's own samples (no approach move) after its error from
    the approach has died down (``steady_from``), which is drawn unmagnified."""
    tr = r.trace
    ref, act = tr["ref"][mask, :2], tr["true"][mask, :2]
    err, near = contour(r, mask)
    s0 = steady_from(err)
    extent = float(np.ptp(ref, axis=0).max())
    k, unit = length_unit(extent)
    m = magnification(float(err[s0:].max()), extent)
    shown = near + m * (act - near)
    ax.plot(ref[:, 0] * k, ref[:, 1] * k, color="0.6", lw=2.5, label="setpoint")
    if s0:
        ax.plot(act[:s0 + 1, 0] * k, act[:s0 + 1, 1] * k, color="C1", lw=1.0,
                label=f"settling from the approach ({tr['t'][mask][s0] - tr['t'][mask][0]:.2f} s, unmagnified)")
    ax.plot(shown[s0:, 0] * k, shown[s0:, 1] * k, color="C0", lw=0.8,
            label="actual" + (f", contour error ×{m:,.0f}" if m > 1 else ""))
    xy_limits(ax, ref[:, 0], ref[:, 1], k, travel)
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    steady = err[s0:]
    ax.set_title(f"{title}: contour error max {nice_length(steady.max())}, rms {nice_length(np.sqrt(np.mean(steady ** 2)))}",
                 fontsize=10)
    ax.grid(alpha=0.3)
    corners = _corners(ax, ref, k)
    _inset(ax, corners[0], ref, act, err, near, tr["t"][mask], s0)
    row = corners[0].split()[0]  # the legend is wide: it goes to the other row, not beside the inset
    ax.legend(loc=next(c for c in corners if not c.startswith(row)), fontsize=7.5)


def _corners(ax, ref, k: float) -> list[str]:
    """The corners of ``ax`` by how little of the path (ref (n, 2) m, drawn times ``k``) an
    inset there would hide, least first."""
    ax.apply_aspect()
    frac = ax.transLimits.transform(ref * k)
    lo = {"lower right": (1 - INSET, 0.0), "upper right": (1 - INSET, 1 - INSET), "lower left": (0.0, 0.0),
          "upper left": (0.0, 1 - INSET)}

    def hidden(c):
        x0, y0 = lo[c]
        return np.count_nonzero((frac[:, 0] > x0) & (frac[:, 0] < x0 + INSET) & (frac[:, 1] > y0) & (frac[:, 1] < y0 + INSET))

    return sorted(lo, key=hidden)


def _inset(ax, loc: str, ref, act, err, near, t, s0: int) -> None:
    """Setpoint and actual around the largest contour error of the steady path (from sample
    ``s0``), unmagnified and at equal scale, the error drawn as an arrow from the nearest
    point of the path."""
    from mpl_toolkits.axes_grid1.inset_locator import inset_axes

    i = largest(err, s0)
    emax = float(err[i])
    if not emax > 0:
        return
    ins = inset_axes(ax, width=f"{100 * INSET:.0f}%", height=f"{100 * INSET:.0f}%", loc=loc, borderpad=0.8)
    half = 3.0 * emax
    s, u = length_unit(half)
    c = near[i]
    lo, hi = max(0, i - INSET_SAMPLES), min(len(ref), i + INSET_SAMPLES + 1)
    ins.plot((ref[lo:hi, 0] - c[0]) * s, (ref[lo:hi, 1] - c[1]) * s, ".-", color="0.55", lw=2, ms=3)
    ins.plot((act[lo:hi, 0] - c[0]) * s, (act[lo:hi, 1] - c[1]) * s, ".-", color="C0", lw=0.8, ms=2)
    ins.annotate("", xy=(act[i] - c) * s, xytext=(0, 0), arrowprops=dict(arrowstyle="->", color="C3", lw=1.2))
    ins.set_xlim(-half * s, half * s)
    ins.set_ylim(-half * s, half * s)
    ins.set_aspect("equal")
    ins.set_title(f"largest: {nice_length(emax)} at t = {t[i]:.3f} s ({u})", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.grid(alpha=0.3)


def draw_contour_error(ax, r, mask) -> None:
    """The contour error (distance from the path, nm) against time."""
    t = r.trace["t"][mask]
    err, _ = contour(r, mask)
    ax.plot(*minmax(t, err * 1e9, 2000), lw=0.7, color="C0")
    top = float(err.max()) * 1e9 if len(err) else 1.0
    error_axis(ax, top, "contour error (nm)")
    ax.set_ylim(0, top * 1.15) if ax.get_yscale() == "linear" else ax.set_ylim(0, top * 1.5)
    mark_fault(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_title("Contour error: the actual path's distance from the planned one", fontsize=10)
    ax.grid(alpha=0.3)
