"""`maglevctl model --plot`: Bode plots of the loops and the step responses (cf. paper Figs. 7-9).

One PNG: the open loops L = C P of z, theta, psi, x = y and phi (continuous design solid,
5 kHz loop with ZOH and computation delay dashed), the closed loop of z (Fig. 7b), and the
paper's three steps (Figs. 8-9). matplotlib (Agg) is imported here only, inside the function.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from maglevctl.io import atomic_path
from maglevctl.physics import loops
from maglevctl.paper.compare import ModelReport

C_CONT = "#1f4e9c"
C_DISC = "#d1495b"
C_NL = "#222222"
C_NOISY = "#9aa5b1"
C_REF = "#2a9d8f"

LABEL = {"x": "x (= y)", "z": "z", "theta": "θ", "psi": "ψ", "phi": "φ"}


def _bode(ax_m, ax_p, rep: ModelReport, axis: str, f_hz: np.ndarray) -> None:
    s = rep.stage
    w = 2 * math.pi * f_hz
    lc = loops.s_response(*loops.continuous_loop(s, axis))(w)
    ld = loops.discrete_response(s, axis, w, controller=rep.controllers[axis])
    c, d = rep.continuous[axis], rep.discrete[axis]
    for L, col, ls, lab in ((lc, C_CONT, "-", "continuous"),
                            (ld, C_DISC, "--", f"5 kHz (ZOH, {d.delay_samples}-sample delay)")):
        ax_m.semilogx(f_hz, 20 * np.log10(np.abs(L)), color=col, ls=ls, lw=1.4, label=lab)
        ph = np.degrees(np.unwrap(np.angle(L)))
        # put the phase on the branch where it lies in (-360, 0] at crossover
        fc = c.crossover_hz if col == C_CONT else d.crossover_hz
        k = np.interp(fc, f_hz, ph)
        ph -= 360 * math.floor((k + 360) / 360)  # k -> (-360, 0]
        ax_p.semilogx(f_hz, ph, color=col, ls=ls, lw=1.4)
    for ax in (ax_m, ax_p):
        ax.axvline(c.crossover_hz, color=C_CONT, lw=0.6, alpha=0.5)
        ax.grid(True, which="both", lw=0.3, alpha=0.6)
    ax_m.axhline(0, color="k", lw=0.6)
    ax_p.axhline(-180, color="k", lw=0.6)
    ax_m.set_ylim(-80, 120)
    ax_p.set_ylim(-300, 15)  # x, y, phi start at -270 deg: integrator and pure mass
    ax_p.set_yticks([-270, -225, -180, -135, -90, -45, 0])
    ax_m.set_title(f"{LABEL[axis]}: open loop L = C P", fontsize=10)
    ax_p.text(0.03, 0.06, f"PM {c.phase_margin_deg:.1f}° @ {c.crossover_hz:.1f} Hz (continuous)\n"
              f"PM {d.phase_margin_deg:.1f}° @ {d.crossover_hz:.1f} Hz (5 kHz)",
              transform=ax_p.transAxes, fontsize=7.5, va="bottom",
              bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="0.8", alpha=0.9))
    ax_m.set_ylabel("|L| (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")


def _closed_loop(ax_m, ax_p, rep: ModelReport, f_hz: np.ndarray) -> None:
    s = rep.stage
    w = 2 * math.pi * f_hz
    lc = loops.s_response(*loops.continuous_loop(s, "z"))(w)
    ld = loops.discrete_response(s, "z", w, controller=rep.controllers["z"])
    for L, col, ls in ((lc, C_CONT, "-"), (ld, C_DISC, "--")):
        T = L / (1 + L)
        ax_m.semilogx(f_hz, 20 * np.log10(np.abs(T)), color=col, ls=ls, lw=1.4)
        ax_p.semilogx(f_hz, np.degrees(np.unwrap(np.angle(T))), color=col, ls=ls, lw=1.4)
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", lw=0.3, alpha=0.6)
    ax_m.axhline(-3, color="k", lw=0.6, ls=":")
    ax_m.set_ylim(-40, 10)
    ax_p.set_ylim(-370, 15)
    ax_p.set_yticks([-360, -270, -180, -90, 0])
    ax_m.set_title("z: closed loop T = L / (1 + L)  (cf. Fig. 7b)", fontsize=10)
    ax_m.set_ylabel("|T| (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")


def _step(ax, rep: ModelReport, axis: str) -> None:
    run = rep.steps[axis]
    e = run.experiment
    x0 = run.linear.initial_m
    um = 1e6
    t_lin = run.linear_t * 1e3
    ax.plot(t_lin, run.linear_y * um, color=C_DISC, ls="--", lw=1.3, label="linear 5 kHz loop")
    if run.noisy is not None:
        ax.plot(run.noisy.t * 1e3, run.noisy.measured * um, color=C_NOISY, lw=0.7, label="nonlinear, noise on (measured)")
    if run.nonlinear is not None:
        ax.plot(run.nonlinear.t * 1e3, run.nonlinear.true * um, color=C_NL, lw=1.3, label="nonlinear, ideal")
    tr = np.array([-20.0, 0.0, 0.0, t_lin[-1]])
    ax.plot(tr, np.array([x0, x0, x0 + e.size_m, x0 + e.size_m]) * um, color=C_REF, lw=1.0, ls=":", label="command")
    kind, m = run.headline
    band = m.band_frac * abs(e.size_m)
    for sgn in (-1, 1):
        ax.axhline((x0 + e.size_m + sgn * band) * um, color="0.5", lw=0.5, ls="-.")
    ax.set_xlim(-20, min(300, t_lin[-1]))
    ax.set_title(f"{e.size_m * um:g} µm step in {axis}  (cf. {e.figure})", fontsize=10)
    ax.set_xlabel("time from the step (ms)")
    ax.set_ylabel(f"{axis} (µm)")
    ax.grid(True, lw=0.3, alpha=0.6)
    txt = (f"{kind}: rise {m.rise_s * 1e3:.2f} ms, overshoot {m.overshoot_pct:.0f} %\n"
           f"settling ({m.band_frac * 100:g} %) "
           + (f"{m.settling_s * 1e3:.0f} ms" if m.settling_s is not None else "not within record"))
    ax.text(0.97, 0.06, txt, transform=ax.transAxes, ha="right", va="bottom", fontsize=7.5,
            bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="0.8", alpha=0.9))


def plot(rep: ModelReport, path: str) -> None:
    """Write the figure to ``path`` (atomically) in the format its suffix names (png, svg, pdf)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f_hz = np.logspace(-1, math.log10(0.999 / (2 * rep.stage.sample_period_s)), 1200)
    fig = plt.figure(figsize=(15, 17.5), dpi=130)
    gs = fig.add_gridspec(5, 3, height_ratios=[1.0, 0.8, 1.0, 0.8, 1.15], hspace=0.42, wspace=0.26)
    top = ["z", "theta", "psi"]
    mid = ["x", "phi"]
    for j, a in enumerate(top):
        axm = fig.add_subplot(gs[0, j])
        axp = fig.add_subplot(gs[1, j], sharex=axm)
        _bode(axm, axp, rep, a, f_hz)
        if j == 0:
            axm.legend(fontsize=8, loc="upper right")
    for j, a in enumerate(mid):
        axm = fig.add_subplot(gs[2, j])
        axp = fig.add_subplot(gs[3, j], sharex=axm)
        _bode(axm, axp, rep, a, f_hz)
    axm = fig.add_subplot(gs[2, 2])
    axp = fig.add_subplot(gs[3, 2], sharex=axm)
    _closed_loop(axm, axp, rep, f_hz)
    for j, a in enumerate(["x", "y", "z"]):
        ax = fig.add_subplot(gs[4, j])
        _step(ax, rep, a)
        if j == 0:
            ax.legend(fontsize=7.5, loc="center right")
    fig.subplots_adjust(top=0.95, bottom=0.04, left=0.06, right=0.98)
    fig.suptitle(f"maglevctl model: {rep.stage.name}   (stage {rep.stage.source})\n"
                 "open loops L = C P: continuous design (solid) and the 5 kHz loop as implemented (dashed); "
                 "steps of paper §5.2", fontsize=11, y=0.985)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lower()[1:] or "png", bbox_inches="tight")
    plt.close(fig)
