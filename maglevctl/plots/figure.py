"""``run --plot``: one figure holding the panels of every part of the run (plots/parts.py),
each drawn the way the paper draws that experiment."""

from __future__ import annotations

import math

import numpy as np

from maglevctl.plots import paths, series, steps, wafer
from maglevctl.plots.axes import travel_of
from maglevctl.plots.parts import Part, parts_of
from maglevctl.run.analysis import has_standstill

PANEL_W, PANEL_H = 6.6, 4.4
"""One panel's size (inches)."""


def panels_of(part: Part, r, travel) -> list[tuple[str, object]]:
    """(name, draw(ax)) for each panel of ``part``; the names are what tests look for."""
    m = part.mask
    if part.kind == "steps":
        out = [(f"step {'xyz'[i]}", lambda ax, i=i: steps.draw_steps(ax, r, m, i)) for i in steps.step_axes(r.trace, m)[:2]]
        if has_standstill(r):
            out.append(("fft", lambda ax: steps.draw_spectrum(ax, r)))
        return out
    if part.kind in ("circle", "star"):
        return [(f"{part.kind} xy", lambda ax: paths.draw_xy(ax, r, m, travel, f"{part.kind.capitalize()} (Fig. 11)")),
                ("contour error", lambda ax: paths.draw_contour_error(ax, r, m))]
    if part.kind == "helix":
        return [("helix xy", lambda ax: paths.draw_xy(ax, r, m, travel, "Helix seen from above (Fig. 14)")),
                ("helix z", lambda ax: series.draw_position(ax, r, m, 2, "Helix: z against time (Fig. 14)")),
                ("contour error", lambda ax: paths.draw_contour_error(ax, r, m))]
    if part.kind == "sine":
        a = series.main_axis(r.trace, m)
        return [("sine position", lambda ax: series.draw_position(ax, r, m, a, "Sinusoid: position (Fig. 13)")),
                ("sine error", lambda ax: series.draw_error(ax, r, m, (a,), "Sinusoid: tracking error"))]
    if part.kind == "moves":
        a = series.main_axis(r.trace, m)
        return [("moves position", lambda ax: series.draw_position(ax, r, m, a, f"Position in {'xyz'[a]}")),
                ("moves velocity", lambda ax: series.draw_velocity(ax, r, m, a)),
                ("moves error", lambda ax: series.draw_error(ax, r, m)),
                ("power", lambda ax: series.draw_power(ax, r, m))]
    if part.kind == "sites":
        return [("wafer map", lambda ax: wafer.draw_map(ax, r, travel)),
                ("worst site", lambda ax: wafer.draw_worst_site(ax, r))]
    return []


def panel_names(r, stage=None) -> list[str]:
    """The names of the panels ``plot_run`` draws for ``r``."""
    return [name for name, _ in _panels(r, stage)]


def _panels(r, stage) -> list[tuple[str, object]]:
    travel = travel_of(stage)
    out = [p for part in parts_of(r.statements, r.trace) for p in panels_of(part, r, travel)]
    if len(out) % 2 or not out:  # an empty cell of the grid (or a program that only rests): the whole run's error
        every = np.ones(len(r.trace["t"]), bool)
        out.append(("run error", lambda ax: series.draw_error(ax, r, every, title="Tracking error over the whole run")))
    return out


def plot_run(r, path, title: str = "", fmt: str = "png", stage=None) -> None:
    """Write the figure of run ``r`` to ``path`` in ``fmt`` (png, svg or pdf: given, since an
    atomic write's temporary name has no telling suffix). ``stage`` keeps XY axes to its
    travel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maglevctl.run.report import where_line

    title = title or "maglevctl run"
    if r.faults:  # a run that stopped must not look like a finished one
        f = r.faults[0].as_dict()
        title += (f"\nSTOPPED by a {f['what']} fault ({f['axis'] or 'motor ' + str(f['motor'])}) "
                  f"at t = {f['t_s']:.4f} s, {where_line(f['line'], 'line')}")
    panels = _panels(r, stage) if r.trace and len(r.trace.get("t", ())) else []
    cols = 2 if len(panels) > 1 else 1
    rows = max(1, math.ceil(len(panels) / cols))
    fig, axs = plt.subplots(rows, cols, figsize=(PANEL_W * cols, PANEL_H * rows + 0.5), constrained_layout=True,
                            squeeze=False)
    fig.suptitle(title, fontsize=12, color="C3" if r.faults else "k")
    if not panels:
        axs[0, 0].text(0.5, 0.5, "no samples were run, so there is nothing to draw", ha="center", va="center",
                       transform=axs[0, 0].transAxes)
        axs[0, 0].set_axis_off()
    for ax, (_, draw) in zip(axs.ravel(), panels):
        draw(ax)
    for ax in axs.ravel()[max(1, len(panels)):]:
        ax.set_axis_off()
    fig.savefig(path, dpi=120, format=fmt)
    plt.close(fig)
