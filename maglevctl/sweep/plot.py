"""`maglevctl sweep --plot`: histograms of the headline figures, a tornado chart of the
rank correlations, and |MA| against MSD for every exposed site of every sample."""

from __future__ import annotations

import numpy as np

from maglevctl.sweep.figures import display_unit
from maglevctl.sweep.stats import ALPHA

HEADLINE = ("settle_mean_s", "settle_max_s", "wafer_time_s", "sites_exposed",
            "track_rms_x_m", "track_rms_y_m", "track_max_x_m", "track_max_y_m",
            "ma_abs_max_x_m", "ma_abs_max_y_m", "msd_max_x_m", "msd_max_y_m",
            "power_mean_W", "peak_phase_A", "track_rms_z_m", "track_rms_phi_rad")
"""Figures drawn as histograms, in this order, where they exist and vary (at most MAX_HIST)."""
MAX_HIST = 12
MAX_BARS = 16


def plot_sweep(doc: dict, path, fmt: str = "png") -> None:
    """Write the figure for ``doc`` (the --json document) to ``path`` in ``fmt``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = doc["rows"]
    hist = [n for n in HEADLINE if _varies(doc["summary"].get(n))][:MAX_HIST]
    if not hist:  # nothing varies: still draw what there is, so the file says so
        hist = [n for n in HEADLINE if doc["summary"].get(n, {}).get("n")][:4]
    has_sites = any(r.get("site_ma_x_m") and any(v is not None for v in r["site_ma_x_m"]) for r in rows)
    ncol = 4
    nrow = max(1, -(-len(hist) // ncol))
    heights = [1.0] * nrow + [1.6] + ([1.4] if has_sites else [])
    fig = plt.figure(figsize=(15, 3.1 * sum(heights)), constrained_layout=True)
    gs = fig.add_gridspec(len(heights), ncol, height_ratios=heights)
    fig.suptitle(f"maglevctl sweep {doc['program']}: {doc['verdict']}\n"
                 + "; ".join(f"{v['key']} {v['distribution']}" for v in doc["vary"])
                 + f"; {doc['loop']}\nhistograms: red line the mean, dashed the 99.7th percentile", fontsize=11)
    for k, name in enumerate(hist):
        ax = fig.add_subplot(gs[k // ncol, k % ncol])
        _histogram(ax, name, [r.get(name) for r in rows], doc["summary"][name])
    _tornado(fig.add_subplot(gs[nrow, :]), doc["sensitivity"])
    if has_sites:
        for j, a in enumerate(("x", "y")):
            _scatter(fig.add_subplot(gs[nrow + 1, 2 * j:2 * j + 2]), rows, a)
    fig.savefig(path, dpi=110, format=fmt)
    plt.close(fig)


def _varies(s: dict | None) -> bool:
    return bool(s and s["n"] and s["sd"])


def _histogram(ax, name: str, values, s: dict) -> None:
    k, unit = display_unit(name)
    v = np.array([x for x in values if x is not None], dtype=float) * k
    ints = name.startswith("sites")
    bins = (np.arange(v.min() - 0.5, v.max() + 1.5) if ints and len(v) else min(30, max(5, len(v) // 3)))
    ax.hist(v, bins=bins, color="C0", alpha=0.8)
    for x, style in ((s["mean"], "-"), (s["p99.7"], "--")):
        if x is not None:
            ax.axvline(x * k, color="C3", ls=style, lw=1)
    ax.set_title(f"{name}\nmean {_g(s['mean'], k)}, sd {_g(s['sd'], k)}, p99.7 {_g(s['p99.7'], k)} {unit}",
                 fontsize=8.5)
    ax.set_xlabel(unit or "count", fontsize=8)
    ax.tick_params(labelsize=7.5)
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    # 37933.5 nm, not 2.5 with an offset of +3.793e4; few ticks, so long numbers do not collide
    ax.xaxis.set_major_locator(MaxNLocator(4, integer=ints))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:.7g}"))
    ax.grid(alpha=0.3)


def _g(v, k: float) -> str:
    return "-" if v is None else f"{v * k:.4g}"


def _tornado(ax, sens: dict) -> None:
    """The largest |rho| (parameter, figure) pairs, one bar each, coloured by parameter."""
    params = sens["parameters"]
    pairs = [(f["rho"][p], p, name, f["p"][p], f["effect_rel"][p]) for name, f in sens["figures"].items()
             for p in params if f["rho"].get(p) is not None]
    pairs.sort(key=lambda t: abs(t[0]), reverse=True)
    pairs = pairs[:MAX_BARS][::-1]  # the largest on top
    if not pairs:
        why = (f"only {', '.join(sens['unordered'])} varies: no order to rank" if sens["unordered"]
               else "no parameter and figure vary together")
        ax.text(0.5, 0.5, f"no rank correlations to draw ({why})", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return
    colour = {p: f"C{i}" for i, p in enumerate(params)}
    y = np.arange(len(pairs))
    for yi, (rho, p, name, pv, rel) in zip(y, pairs):
        real = pv is not None and pv < ALPHA
        ax.barh(yi, rho, color=colour[p], alpha=0.9 if real else 0.35, hatch=None if real else "//",
                edgecolor=colour[p])
        if rel is not None:  # how far, beside how reliably
            ax.text(rho + (0.01 if rho >= 0 else -0.01), yi, f"1 sd: {100 * rel:+.3g}%", va="center", fontsize=7,
                    ha="left" if rho >= 0 else "right")
    ax.set_yticks(y, [f"{name}" + ("" if len(params) == 1 else f"  ({p})") for _, p, name, _, _ in pairs], fontsize=8)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlim(-1.3, 1.3)
    ax.set_xlabel("Spearman rank correlation rho (solid: p < %g; hatched: not distinguishable from none); "
                  "beside each bar what one sd of the parameter moves the figure by, in %% of its mean" % ALPHA)
    handles = [matplotlib_patch(colour[p], p) for p in params]
    ax.legend(handles=handles, loc="lower right", fontsize=8)
    extra = f"; {', '.join(sens['unordered'])} not ranked (no order)" if sens["unordered"] else ""
    ax.set_title(f"Which parameter moves which figure: the {len(pairs)} strongest{extra}", fontsize=10)
    ax.grid(alpha=0.3, axis="x")


def matplotlib_patch(colour: str, label: str):
    from matplotlib.patches import Patch

    return Patch(color=colour, label=label)


def _scatter(ax, rows: list[dict], axis: str) -> None:
    """|MA| against MSD on ``axis`` for each exposed site of each sample, coloured by site."""
    ma, msd, site = [], [], []
    for r in rows:
        for i, (a, s) in enumerate(zip(r.get(f"site_ma_{axis}_m") or (), r.get(f"site_msd_{axis}_m") or ())):
            if a is not None and s is not None:
                ma.append(abs(a) * 1e9)
                msd.append(s * 1e9)
                site.append(i)
    from matplotlib.ticker import MaxNLocator

    sc = ax.scatter(ma, msd, c=site, cmap="viridis", s=9, alpha=0.7)
    ax.figure.colorbar(sc, ax=ax, label="site", ticks=MaxNLocator(integer=True))
    ax.set_xlabel(f"|MA {axis}| (nm)")
    ax.set_ylabel(f"MSD {axis} (nm)")
    ax.set_title(f"Exposures: |MA {axis}| and MSD {axis}, every site of every sample ({len(ma)} points)", fontsize=10)
    ax.grid(alpha=0.3)
