"""Step experiments: position against time with the step, rise and settle marked (paper
Figs. 8-10), and the amplitude spectrum of the error at rest (Fig. 10b)."""

from __future__ import annotations

import numpy as np

from maglevctl.plots.axes import AXIS_NAMES, length_unit, mark_fault
from maglevctl.plots.metrics import SMOOTH_S, moving_mean, step_response

MOST_NOTED = 4
"""Steps per axis that get their figures written beside them; the rest are marked only."""

VIEW_MIN_S = 0.1
"""The time axis shows each step for at least this long, and two and a half times its settle
beyond that: a 50 nm step is not lost in the 2 s rest after it."""


def moves_on(vel: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample of each stretch where ``vel`` (n,) of one axis is not zero."""
    moving = np.r_[False, vel != 0, False]
    edges = np.flatnonzero(np.diff(moving.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def step_axes(trace: dict, mask) -> list[int]:
    """The axes (0 x, 1 y, 2 z) the setpoint moves on inside ``mask``, largest move first."""
    span = np.ptp(trace["ref"][mask, :3], axis=0) if np.any(mask) else np.zeros(3)
    return [int(i) for i in np.argsort(-span) if span[i] > 0]


def draw_steps(ax, r, mask, axis: int) -> None:
    """Setpoint and actual position of ``axis`` against time, each step's start, its 10-90 %
    rise (shaded) and its settle into the band (a solid vertical), with the figures beside."""
    tr = r.trace
    t, ref, act = tr["t"][mask], tr["ref"][mask, axis], tr["true"][mask, axis]
    k, unit = length_unit(max(float(np.ptp(ref)), 1e-9))
    dt = float(np.median(np.diff(t))) if len(t) > 1 else r.period_s
    ax.plot(t, ref * k, color="0.3", lw=1.2, ls="--", label="setpoint", zorder=3)
    ax.plot(t, act * k, color="C0", lw=0.6, alpha=0.45, label="actual")
    ax.plot(t, moving_mean(act, max(1, int(round(SMOOTH_S / dt)))) * k, color="C0", lw=1.3,
            label=f"actual, {SMOOTH_S * 1e3:.0f} ms mean")
    moves = moves_on(tr["vel"][mask, axis])
    starts = [t[a] for a, _ in moves] + [t[-1]]
    shown_to = t[0]
    for j, (a, _) in enumerate(moves):
        s = step_response(t, ref, act, t[a], starts[j + 1])
        shown_to = max(shown_to, s.t0 + max(2.5 * (s.settle_s or s.rise_s or 0.0), VIEW_MIN_S))
        ax.axvline(s.t0, color="0.3", lw=0.8, ls=":")
        if s.rise_s is not None:
            lo = s.t0 + s.rise_from_s
            ax.axvspan(lo, lo + s.rise_s, color="C1", alpha=0.25, lw=0)
        if s.settle_s is not None:
            ax.axvline(s.t0 + s.settle_s, color="C2", lw=1.0)
        if j < MOST_NOTED and s.size:
            ks, us = length_unit(abs(s.size))
            note = (f"{s.size * ks:+.3g} {us}: rise {_ms(s.rise_s)}, settle {_ms(s.settle_s)} "
                    f"(±{s.band * ks:.2g} {us})" + (f", overshoot {100 * s.overshoot:.0f} %" if s.overshoot >= 0.005 else ""))
            ax.text(0.99, 0.04 + 0.08 * j, note, transform=ax.transAxes, ha="right", va="bottom", fontsize=7.5,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.8", alpha=0.85))
    mark_fault(ax, r)
    ax.set_xlim(t[0], min(t[-1], shown_to))
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{AXIS_NAMES[axis]} ({unit})")
    ax.set_title(f"Step response in {AXIS_NAMES[axis]} (dotted: step; shaded: 10–90 % rise; green: settled)",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)


def _ms(x: float | None) -> str:
    return "never" if x is None else f"{x * 1e3:.1f} ms"


def draw_spectrum(ax, r) -> None:
    """Amplitude spectrum of the measured error at the longest rest (Fig. 10b)."""
    from maglevctl.run.analysis import detrend, spectrum, standstill_tail
    from maglevctl.run.report import where_line

    e = detrend(standstill_tail(r))
    for i, a in enumerate(("x", "y")):
        f, P = spectrum(e[:, i], r.period_s)
        ax.semilogy(f[1:], P[1:] * 1e9, lw=0.8, label=f"{a} ({np.std(e[:, i]) * 1e9:.1f} nm rms)", color=f"C{i}")
    ax.set_xlim(0, 0.25 / r.period_s)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude, Hann window (nm)")
    ax.set_title(f"FFT of the measured error at rest, {len(e) * r.period_s:.2f} s {where_line(r.standstill.line)} "
                 "(Fig. 10b)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
