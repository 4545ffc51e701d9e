"""`maglevctl run --plot`: XY path, tracking error, coil power and standstill noise spectrum."""

from __future__ import annotations

import numpy as np

from maglevctl.run.report import detrend, spectrum, standstill_tail
from maglevctl.run.runner import RunResult


def plot_run(r: RunResult, path, title: str = "") -> None:
    """Write a 2x2 figure (PNG) to ``path``. Uses the decimated trace and the standstill segment."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.axes_grid1.inset_locator import inset_axes

    tr = r.trace
    t = tr["t"]
    fig, axs = plt.subplots(2, 2, figsize=(13, 9), constrained_layout=True)
    fig.suptitle(title or "maglevctl run", fontsize=13)

    ax = axs[0, 0]
    extent = float(np.ptp(tr["ref"][:, :2], axis=0).max()) if len(t) else 0.0
    k_xy, u_xy = (1e3, "mm") if extent >= 1e-3 else ((1e6, "µm") if extent >= 1e-6 else (1e9, "nm"))
    ax.plot(tr["ref"][:, 0] * k_xy, tr["ref"][:, 1] * k_xy, color="0.6", lw=2.5, label="setpoint")
    ax.plot(tr["true"][:, 0] * k_xy, tr["true"][:, 1] * k_xy, color="C0", lw=0.9, label="actual")
    ax.set_xlabel(f"x ({u_xy})")
    ax.set_ylabel(f"y ({u_xy})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("XY path")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    # zoomed inset: setpoint and actual path around the sample of largest planar error
    ep = np.hypot(tr["err"][:, 0], tr["err"][:, 1])
    k = int(np.argmax(ep))
    emax = float(ep[k])
    if emax > 0 and 10 * emax < extent:  # an inset only helps when the error is small against the path
        half = 2.5 * emax
        c = tr["ref"][k, :2]
        near = np.flatnonzero(np.max(np.abs(tr["ref"][:, :2] - c), axis=1) < half)
        ins = inset_axes(ax, width="36%", height="36%", loc="lower right", borderpad=1.2)
        scale, unit = (1e6, "um") if emax > 1e-6 else (1e9, "nm")
        ins.plot((tr["ref"][near, 0] - c[0]) * scale, (tr["ref"][near, 1] - c[1]) * scale, ".", color="0.5", ms=2)
        ins.plot((tr["true"][near, 0] - c[0]) * scale, (tr["true"][near, 1] - c[1]) * scale, ".", color="C0", ms=2)
        ins.plot([0], [0], "x", color="C3", ms=6)
        ins.set_xlim(-half * scale, half * scale)
        ins.set_ylim(-half * scale, half * scale)
        ins.set_aspect("equal")
        ins.set_title(f"zoom at the largest error, {emax * scale:.3g} {unit}\n(axes in {unit} about x marker)", fontsize=7)
        ins.tick_params(labelsize=6)
        ins.grid(alpha=0.3)

    ax = axs[0, 1]
    for i, a in enumerate(("x", "y", "z")):
        ax.plot(t, tr["err"][:, i] * 1e9, lw=0.7, label=a, color=f"C{i}")
    _mark_lines(ax, t, tr["line"])
    ax.set_xlabel("t (s)")
    ax.set_yscale("symlog", linthresh=20.0)  # nm: linear inside +-20 nm, the noise band
    top = 1.5 * float(np.abs(tr["err"][:, :3]).max()) * 1e9 if len(t) else 1.0
    ax.set_ylim(-max(top, 30.0), max(top, 30.0))
    ax.set_ylabel("actual - setpoint (nm, symlog)")
    ax.set_title("Tracking error (dotted: program lines)")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)

    ax = axs[1, 0]
    ax.plot(t, tr["power"], lw=0.8, color="C2")
    ax.axhline(r.power["mean_W"], color="k", ls="--", lw=0.8, label=f"mean {r.power['mean_W']:.2f} W")
    _mark_lines(ax, t, tr["line"])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("coil power (W)")
    ax.set_title(f"Coil power ({r.power['w_per_n']:.3f} W/N)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    ax = axs[1, 1]
    if r.standstill is not None and len(r.standstill["err"]) >= 128:
        e = detrend(standstill_tail(r))
        for i, a in enumerate(("x", "y")):
            f, P = spectrum(e[:, i], r.period_s)
            ax.semilogy(f[1:], P[1:] * 1e9, lw=0.8, label=f"{a} ({np.std(e[:, i]) * 1e9:.1f} nm rms)", color=f"C{i}")
        ax.set_xlim(0, 0.5 / r.period_s / 2)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("amplitude spectrum, Hann window (nm)")
        ax.set_title(f"Measured error at rest, {len(e) * r.period_s:.2f} s from line {r.standstill['line']},"
                     " second half, trend removed (cf. Fig. 10b)", fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, which="both")
    else:
        ax.text(0.5, 0.5, "no standstill segment in this program", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _mark_lines(ax, t, line):
    change = np.flatnonzero(np.diff(line) != 0) + 1
    if len(change) > 60:  # too many to read: mark only the first of each run of distinct lines
        change = change[:: max(1, len(change) // 60)]
    for k in change:
        ax.axvline(t[k], color="0.7", lw=0.5, ls=":")
