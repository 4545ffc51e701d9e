"""`maglevctl run --plot`: XY path, tracking error, coil power and standstill noise spectrum."""

from __future__ import annotations

import numpy as np

from maglevctl.run.analysis import MIN_STANDSTILL_TAIL_S, detrend, has_standstill, spectrum, standstill_tail
from maglevctl.run.report import where_line
from maglevctl.run.result import RunResult


def plot_run(r: RunResult, path, title: str = "", fmt: str = "png") -> None:
    """Write a 2x2 figure to ``path`` in ``fmt`` (png, svg or pdf: given, since an atomic
    write's temporary name has no telling suffix). Uses the decimated trace and the
    standstill segment."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.axes_grid1.inset_locator import inset_axes

    tr = r.trace
    title = title or "maglevctl run"
    if r.faults:  # a run that stopped must not look like a finished one
        f = r.faults[0].as_dict()
        title += (f"\nFAULT: a {f['what']} fault ({f['axis'] or 'motor ' + str(f['motor'])}) stopped the run "
                  f"at t = {f['t_s']:.4f} s, {where_line(f['line'], 'line')}")
    if not tr or not len(tr["t"]):  # it stopped before the first sample was kept
        fig, ax = plt.subplots(figsize=(8, 3), constrained_layout=True)
        fig.suptitle(title, fontsize=12, color="C3" if r.faults else "k")
        ax.text(0.5, 0.5, "no samples were run, so there is nothing to draw", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_axis_off()
        fig.savefig(path, dpi=130, format=fmt)
        plt.close(fig)
        return
    t = tr["t"]
    fig, axs = plt.subplots(2, 2, figsize=(13, 9), constrained_layout=True)
    fig.suptitle(title, fontsize=13, color="C3" if r.faults else "k")

    ax = axs[0, 0]
    extent = float(np.ptp(tr["ref"][:, :2], axis=0).max()) if len(t) else 0.0
    k_xy = _xy_scale(extent)
    u_xy = {1e3: "mm", 1e6: "µm", 1e9: "nm"}[k_xy]
    ax.plot(tr["ref"][:, 0] * k_xy, tr["ref"][:, 1] * k_xy, color="0.6", lw=2.5, label="setpoint")
    ax.plot(tr["true"][:, 0] * k_xy, tr["true"][:, 1] * k_xy, color="C0", lw=0.9, label="actual")
    ax.set_xlabel(f"x ({u_xy})")
    ax.set_ylabel(f"y ({u_xy})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("XY path")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    _zoom_inset(ax, r, extent, inset_axes)

    ax = axs[0, 1]
    for i, a in enumerate(("x", "y", "z")):
        ax.plot(t, tr["err"][:, i] * 1e9, lw=0.7, label=a, color=f"C{i}")
    numbered = _mark_lines(ax, t, tr["line"], label=True)
    _mark_fault(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_yscale("symlog", linthresh=20.0)  # nm: linear inside +-20 nm, the noise band
    top = 1.5 * float(np.abs(tr["err"][:, :3]).max()) * 1e9 if len(t) else 1.0
    ax.set_ylim(-max(top, 30.0), max(top, 30.0))
    ax.set_ylabel("actual - setpoint (nm, symlog)")
    ax.set_title("Tracking error (dotted: where the program line changes" + (", numbered)" if numbered else ")"))
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))  # beside the axes: the data fill them
    ax.grid(alpha=0.3)

    ax = axs[1, 0]
    ax.plot(t, tr["power"], lw=0.8, color="C2")
    ax.axhline(r.power.mean_W, color="k", ls="--", lw=0.8, label=f"mean {r.power.mean_W:.2f} W")
    _mark_lines(ax, t, tr["line"])
    _mark_fault(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("coil power (W)")
    ax.set_title(f"Coil power ({r.power.w_per_n:.4f} W/N)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    ax = axs[1, 1]
    if has_standstill(r):
        e = detrend(standstill_tail(r))
        for i, a in enumerate(("x", "y")):
            f, P = spectrum(e[:, i], r.period_s)
            ax.semilogy(f[1:], P[1:] * 1e9, lw=0.8, label=f"{a} ({np.std(e[:, i]) * 1e9:.1f} nm rms)", color=f"C{i}")
        ax.set_xlim(0, 0.5 / r.period_s / 2)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("amplitude spectrum, Hann window (nm)")
        ax.set_title(f"Measured error at rest, {len(e) * r.period_s:.3f} s {where_line(r.standstill.line)},"
                     " second half, trend removed (cf. Fig. 10b)", fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, which="both")
    else:
        why = ("no stretch at rest in this program" if not r.standstill else
               f"the longest rest, {len(r.standstill.err) * r.period_s:.3f} s {where_line(r.standstill.line)},"
               f"\nis too short for a noise spectrum (its second half must last {MIN_STANDSTILL_TAIL_S * 1e3:.0f} ms)")
        ax.text(0.5, 0.5, why, ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
    fig.savefig(path, dpi=130, format=fmt)
    plt.close(fig)


# inset boxes in axes fractions (36 % of the axes, inside a small border) by location name
_CORNERS = {"lower right": (0.62, 0.02), "lower left": (0.02, 0.02), "upper right": (0.62, 0.62)}


def _zoom_inset(ax, r: RunResult, extent: float, inset_axes) -> None:
    """The error vector at the largest planar error: setpoint and actual path around it at the
    full 5 kHz rate (runner keeps them), in the corner of the XY axes that hides the least of
    the path (the legend holds the upper left)."""
    z = r.zoom
    if z is None or not z.emax > 0 or 10 * z.emax >= extent:  # an inset helps only for errors small against the path
        return
    emax, k = z.emax, z.k
    c = z.ref[k]
    half = 2.5 * emax
    ax.apply_aspect()
    tr = r.trace
    frac = ax.transLimits.transform(np.c_[tr["ref"][:, 0], tr["ref"][:, 1]] * _xy_scale(extent))

    def covered(x0, y0):
        return int(np.count_nonzero((frac[:, 0] > x0) & (frac[:, 0] < x0 + 0.36)
                                    & (frac[:, 1] > y0) & (frac[:, 1] < y0 + 0.36)))

    loc = min(_CORNERS, key=lambda name: covered(*_CORNERS[name]))
    if covered(*_CORNERS[loc]):
        # the path fills every corner: widen the view to the right so the path keeps the left
        # 55 % and the inset sits beside it, not over it
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        right = float(np.max(tr["ref"][:, 0])) * _xy_scale(extent)
        w = (right - x0) / 0.55
        h = w * (y1 - y0) / (x1 - x0)  # the same box, so equal aspect needs no further change
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(x0, x0 + w)
        ax.set_ylim(0.5 * (y0 + y1) - 0.5 * h, 0.5 * (y0 + y1) + 0.5 * h)
        loc = "lower right"
    ins = inset_axes(ax, width="36%", height="36%", loc=loc, borderpad=1.2)
    scale, unit = (1e6, "µm") if emax > 1e-6 else (1e9, "nm")
    ref = (z.ref - c) * scale
    act = (z.true - c) * scale
    ins.plot(ref[:, 0], ref[:, 1], "-", color="0.55", lw=2.5, label="setpoint")
    ins.plot(act[:, 0], act[:, 1], "-", color="C0", lw=1.0, label="actual")
    ins.annotate("", xy=act[k], xytext=ref[k], arrowprops=dict(arrowstyle="->", color="C3", lw=1.2))
    ins.plot(*ref[k], "o", color="0.3", ms=3)
    ins.plot(*act[k], "o", color="C0", ms=3)
    ins.set_xlim(-half * scale, half * scale)
    ins.set_ylim(-half * scale, half * scale)
    ins.set_aspect("equal")
    t_k = z.sample * r.period_s
    ins.set_title(f"largest error {emax * scale:.3g} {unit} at t = {t_k:.4f} s\n"
                  f"(red: setpoint -> actual at that instant; axes in {unit})", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.legend(fontsize=6, loc="lower left", frameon=False)
    ins.grid(alpha=0.3)


def _xy_scale(extent: float) -> float:
    """The XY panel's unit factor (m -> mm, µm or nm), as plot_run picks it."""
    return 1e3 if extent >= 1e-3 else (1e6 if extent >= 1e-6 else 1e9)


def _mark_fault(ax, r: RunResult) -> None:
    """A red vertical where the first fault stopped the run."""
    if r.faults:
        ax.axvline(r.faults[0].t_s, color="C3", lw=1.2, zorder=4)


def _mark_lines(ax, t, line, label: bool = False):
    """Dotted verticals where the program line changes; with ``label``, the line number at the
    top when there are few enough changes to read. Returns whether numbers were drawn."""
    change = np.flatnonzero(np.diff(line) != 0) + 1
    if len(change) > 60:  # too many to read: mark only the first of each run of distinct lines
        change = change[:: max(1, len(change) // 60)]
    gap = 0.03 * (t[-1] - t[0]) if len(t) > 1 else 0.0  # labels closer than this would overlap
    for k in change:
        ax.axvline(t[k], color="0.25", lw=0.8, ls=":", zorder=3)
    if not (label and len(change) <= 15):
        return False
    last, row = -np.inf, 0
    for k in ([0] if len(line) else []) + list(change):  # the first line has no change mark
        if line[k] < 0:
            continue
        row = (row + 1) % 3 if t[k] - last < gap else 0  # close labels step down, not vanish
        ax.text(t[k], 1.0 - 0.05 * row, f" {int(line[k])}", transform=ax.get_xaxis_transform(), fontsize=7,
                va="top", ha="left", color="0.25")
        last = t[k]
    return True
