"""``check --plot`` and ``compile --plot``: the planned path and its speed, acceleration and
jerk against the limits in force at each sample, source lines marked. Nothing is simulated:
this is the setpoint stream the planner made, drawn before it runs. Its time is the plan's:
the waits for in-position at the sites take none (check predicts them; run measures them).
"""

from __future__ import annotations

import numpy as np

from maglevctl.plots.axes import AXIS_NAMES, length_unit, mark_lines, travel_of, xy_limits

BUCKETS = 3000
"""Buckets across the time axis: each keeps its largest |v|, |a|, |j|, so no peak is lost."""

BLOCK = 250_000
"""Samples read at a time from a long stream."""


def profiles(traj, stream, stage=None) -> dict:
    """Per bucket of the stream: t (s), pos (m, 3), the largest |vel| |acc| |jerk| (3 each) and
    planar speed, the limits in force there (from the op that made the sample: ``limits``
    statements tighten the stage's; a compiled stream, ``traj`` None, has only ``stage``'s),
    and the source line. Read block by block."""
    n = len(stream)
    k = max(1, -(-n // BUCKETS))
    lim = _segment_limits(traj, stage)
    out = {key: [] for key in ("t", "pos", "vel", "acc", "jerk", "speed", "line", "seg")}
    for a in range(0, n, BLOCK):
        c = stream.chunk(a, min(n, a + BLOCK))
        edges = np.arange(0, len(c), k)
        out["t"].append(c.t[edges])
        out["pos"].append(c.pos[edges, :3])
        out["line"].append(c.line[edges])
        out["seg"].append(np.zeros(len(edges), int) if traj is None else
                          np.clip(np.searchsorted(traj.start_cycle, a + edges, side="right") - 1, 0, None))
        for key in ("vel", "acc", "jerk"):
            out[key].append(np.maximum.reduceat(np.abs(getattr(c, key)[:, :3]), edges, axis=0))
        out["speed"].append(np.maximum.reduceat(np.hypot(c.vel[:, 0], c.vel[:, 1]), edges))
    prof = {key: np.concatenate(v) for key, v in out.items()}
    seg = np.minimum(prof.pop("seg"), max(len(lim["speed"]) - 1, 0))
    for key in ("speed", "vel", "acc", "jerk"):
        prof[f"{key}_limit"] = lim[key][seg] if len(lim[key]) else np.full_like(prof[key], np.nan)
    return prof


def _segment_limits(traj, stage) -> dict:
    """(S,) planar speed and (S, 3) vel, acc, jerk limits per segment (NaN where none); one
    row of ``stage``'s limits without a trajectory."""
    if traj is None:
        from types import SimpleNamespace

        ax = [stage.limits.axis(a) for a in ("x", "y", "z")] if stage is not None else None
        rows = [None if ax is None else SimpleNamespace(
            planar_speed_mps=stage.limits.planar_speed_mps, vel=[a.vel for a in ax], acc=[a.acc for a in ax],
            jerk=[a.jerk for a in ax])]
    else:
        rows = list(traj.limits)
    nan3 = (np.nan,) * 3
    return {"speed": np.array([np.nan if r is None else r.planar_speed_mps for r in rows]),
            "vel": np.array([nan3 if r is None else r.vel[:3] for r in rows]).reshape(-1, 3),
            "acc": np.array([nan3 if r is None else r.acc[:3] for r in rows]).reshape(-1, 3),
            "jerk": np.array([nan3 if r is None else r.jerk[:3] for r in rows]).reshape(-1, 3)}


def plot_preview(traj, stream, path, title: str, fmt: str = "png", stage=None) -> None:
    """Write the preview of the planned ``stream`` (of ``traj``) to ``path`` in ``fmt``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = profiles(traj, stream, stage) if len(stream) else None
    fig, axs = plt.subplots(2, 2, figsize=(13.2, 9.0), constrained_layout=True)
    fig.suptitle(title + " (planned, not simulated)", fontsize=12)
    if p is None:
        for ax in axs.ravel():
            ax.set_axis_off()
        axs[0, 0].text(0.5, 0.5, "the program plans no motion", ha="center", va="center", transform=axs[0, 0].transAxes)
    else:
        _path(axs[0, 0], p, travel_of(stage), _site_points(stream))
        moving = [i for i in range(3) if np.nanmax(p["vel"][:, i]) > 0] or [0]
        _profile(axs[0, 1], p, "vel", moving, 1e3, "mm/s", "Speed", speed=True)
        _profile(axs[1, 0], p, "acc", moving, 1.0, "m/s²", "Acceleration")
        _profile(axs[1, 1], p, "jerk", moving, 1.0, "m/s³", "Jerk")
    fig.savefig(path, dpi=120, format=fmt)
    plt.close(fig)


def _site_points(stream) -> np.ndarray:
    """(n, 2) m: where each site exposes (its first exposure sample's setpoint)."""
    ex = getattr(stream, "exposures", ()) or ()
    pts = [stream.chunk(e.sample, e.sample + 1).pos[0, :2] for e in ex if e.sample < len(stream)]
    return np.array(pts).reshape(-1, 2)


def _path(ax, p, travel, sites) -> None:
    """The planned XY path, each statement's start numbered, the sites dotted; z against
    time when the program does not move in the plane."""
    pos, line, t = p["pos"], p["line"], p["t"]
    extent = float(np.ptp(pos[:, :2], axis=0).max())
    if extent <= 0:
        k, unit = length_unit(max(float(np.ptp(pos[:, 2])), 1e-9))
        ax.plot(t, pos[:, 2] * k, color="C0")
        mark_lines(ax, t, line)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"z ({unit})")
        ax.set_title("Planned z (no planar motion)", fontsize=10)
        ax.grid(alpha=0.3)
        return
    k, unit = length_unit(extent)
    ax.plot(pos[:, 0] * k, pos[:, 1] * k, color="C0", lw=1.0)
    starts = np.flatnonzero(np.r_[True, np.diff(line) != 0])
    for j in starts[:40]:
        if line[j] >= 0:
            ax.plot(pos[j, 0] * k, pos[j, 1] * k, "o", color="C3", ms=3)
            ax.annotate(f"{int(line[j])}", (pos[j, 0] * k, pos[j, 1] * k), xytext=(3, 3), textcoords="offset points",
                        fontsize=7, color="C3")
    if len(sites):
        ax.plot(sites[:, 0] * k, sites[:, 1] * k, "s", color="C2", ms=4, label=f"{len(sites)} sites")
        ax.legend(fontsize=8, loc="upper left")
    xs, ys = pos[:, 0], pos[:, 1]
    wide = travel is not None and extent >= 0.1 * (travel[0][1] - travel[0][0])
    if wide:  # a path across a good part of the stage is seen on the whole stage
        (x0, x1), (y0, y1) = travel
        ax.plot(np.array([x0, x1, x1, x0, x0]) * k, np.array([y0, y0, y1, y1, y0]) * k, color="0.5", lw=0.8, ls="--")
        xs, ys = np.r_[xs, x0, x1], np.r_[ys, y0, y1]
    xy_limits(ax, xs, ys, k, travel, margin=0.05 if wide else 0.2)
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.set_title("Planned XY path (red: where each source line starts" + ("; dashed: the travel)" if wide else ")"),
                 fontsize=10)
    ax.grid(alpha=0.3)


def _profile(ax, p, key: str, axes, scale: float, unit: str, name: str, speed: bool = False) -> None:
    """The largest |key| per bucket of each moving axis, its limit in force dashed in the
    same colour, samples over the limit in red."""
    t = p["t"]
    for i in axes:
        v, lim = p[key][:, i] * scale, p[f"{key}_limit"][:, i] * scale
        ax.plot(t, v, lw=0.9, color=f"C{i}", label=f"|{key[0]}{AXIS_NAMES[i]}|")
        ax.plot(t, lim, lw=0.8, ls="--", color=f"C{i}", alpha=0.8)
        over = v > lim * (1 + 1e-9)
        if np.any(over):
            ax.plot(t[over], v[over], "o", color="C3", ms=3, label=f"over the {AXIS_NAMES[i]} limit")
    if speed:
        ax.plot(t, p["speed"] * scale, lw=1.2, color="k", label="planar speed")
        ax.plot(t, p["speed_limit"] * scale, lw=0.8, ls="--", color="k", alpha=0.8)
    top = max(float(np.nanmax(p[key][:, list(axes)])) * scale, 1e-12)
    ax.set_ylim(0, 1.25 * max(top, float(np.nanmin(p[f"{key}_limit"][:, list(axes)])) * scale if speed else top))
    mark_lines(ax, t, p["line"])
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{name.lower()} ({unit})")
    ax.set_title(f"{name} (largest per bucket; dashed: the limit in force)", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
