"""Quantities against time: position, velocity, tracking error, coil power (the sine of
Fig. 13, the back-and-forth of Fig. 15, the scans of Fig. 12, and every run's error)."""

from __future__ import annotations

import numpy as np

from maglevctl.plots.axes import AXIS_NAMES, error_axis, length_unit, mark_fault, mark_lines
from maglevctl.plots.metrics import minmax

BUCKETS = 2000
"""Min/max buckets across a panel: about one per pixel column at the figure's size."""


def main_axis(trace: dict, mask) -> int:
    """The axis (0 x, 1 y, 2 z) whose setpoint moves most inside ``mask``."""
    return int(np.argmax(np.ptp(trace["ref"][mask, :3], axis=0)))


def draw_position(ax, r, mask, axis: int, title: str) -> None:
    """Setpoint and actual position of ``axis`` against time."""
    tr = r.trace
    t = tr["t"][mask]
    ref, act = tr["ref"][mask, axis], tr["true"][mask, axis]
    k, unit = length_unit(max(float(np.ptp(ref)), 1e-9))
    ax.plot(t, ref * k, color="0.55", lw=2.2, label="setpoint")
    ax.plot(*minmax(t, act * k, BUCKETS), color="C0", lw=0.8, label="actual")
    mark_lines(ax, t, tr["line"][mask])
    mark_fault(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{AXIS_NAMES[axis]} ({unit})")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)


def draw_velocity(ax, r, mask, axis: int) -> None:
    """Planned velocity and the actual one (the derivative of the true position, over 1 ms)."""
    tr = r.trace
    t, vel = tr["t"][mask], tr["vel"][mask, axis]
    act = tr["true"][mask, axis]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else r.period_s
    n = max(1, int(round(1e-3 / dt)))
    v_act = (act[n:] - act[:-n]) / (t[n:] - t[:-n]) if len(t) > n else np.zeros(0)
    ax.plot(t, vel * 1e3, color="0.55", lw=2.2, label="setpoint")
    ax.plot(*minmax(0.5 * (t[n:] + t[:-n]), v_act * 1e3, BUCKETS), color="C0", lw=0.8,
            label="actual (position difference over 1 ms)")
    peak = float(np.max(np.abs(vel))) if len(vel) else 0.0
    if peak:
        at = peak * 1e3 * np.sign(vel[np.argmax(np.abs(vel))])
        ax.axhline(at, color="C3", lw=0.7, ls="--")
        ax.annotate(f"peak planned {peak * 1e3:.3g} mm/s", (0.01, at), xycoords=("axes fraction", "data"),
                    xytext=(0, -3 if at > 0 else 3), textcoords="offset points", va="top" if at > 0 else "bottom",
                    fontsize=8, color="C3")
    mark_fault(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"v{AXIS_NAMES[axis]} (mm/s)")
    ax.set_title(f"Velocity in {AXIS_NAMES[axis]} (Fig. 15)", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)


def draw_error(ax, r, mask, axes=(0, 1, 2), title: str = "Tracking error (actual − setpoint)") -> None:
    """The tracking error of ``axes`` in nm against time, min/max per bucket so no peak is
    lost, on an axis that keeps its ticks (axes.error_axis)."""
    tr = r.trace
    t = tr["t"][mask]
    e = tr["err"][mask][:, list(axes)] * 1e9
    xs, es = minmax(t, e, BUCKETS)
    for j, i in enumerate(axes):
        ax.plot(xs, es[:, j], lw=0.6, color=f"C{i}", label=AXIS_NAMES[i])
    error_axis(ax, float(np.abs(e).max()) if e.size else 1.0)
    mark_lines(ax, t, tr["line"][mask])
    mark_fault(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper right", ncol=len(axes))
    ax.grid(alpha=0.3, which="major")


def draw_power(ax, r, mask) -> None:
    """Coil power against time with its mean."""
    tr = r.trace
    t = tr["t"][mask]
    ax.plot(*minmax(t, tr["power"][mask], BUCKETS), lw=0.7, color="C2")
    if r.power.mean_W is not None:
        ax.axhline(r.power.mean_W, color="k", ls="--", lw=0.8, label=f"mean {r.power.mean_W:.2f} W")
        ax.legend(fontsize=8)
    mark_fault(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("coil power (W)")
    ax.set_title("Coil power", fontsize=10)
    ax.grid(alpha=0.3)
