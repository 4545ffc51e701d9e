"""The sweep report for people: the distribution of every figure, then what moves it."""

from __future__ import annotations

from maglevctl.sweep.figures import SCALARS, display_unit
from maglevctl.sweep.stats import ALPHA, PERCENTILE

P = f"p{PERCENTILE:g}"


def _fmt(v, scale: float) -> str:
    if v is None:
        return "-"
    x = v * scale
    return f"{x:.5g}" if abs(x) < 1e5 else f"{x:.0f}"  # 5 digits, no exponent above 1e-5


def report(data: dict) -> str:
    """The text of ``data`` (the --json document of cli/sweep_cmd.py)."""
    L = [f"maglevctl sweep {data['program']}: {data['verdict']}"]
    nw = data.get("workers")
    L.append(f"  stage {data['stage']}; {data['loop']}; --seed {data['seed']}; executor {data['executor']}"
             + (f", {nw} workers" if nw and nw > 1 else ""))
    for v in data["vary"]:
        L.append(f"  {v['key']}: {v['distribution']}")
    L.append("")
    L.append(f"Distribution over the samples ({data['samples']} asked, {len(data['rows'])} with a row)")
    L.append(f"  {'figure':<22} {'unit':>7} {'mean':>10} {'sd':>10} {P:>10} {'min':>10} {'max':>10} {'n':>5}")
    for name in SCALARS:
        s = data["summary"][name]
        if not s["n"]:
            continue
        k, unit = display_unit(name)
        L.append(f"  {name:<22} {unit:>7} {_fmt(s['mean'], k):>10} {_fmt(s['sd'], k):>10} {_fmt(s[P], k):>10}"
                 f" {_fmt(s['min'], k):>10} {_fmt(s['max'], k):>10} {s['n']:>5}")
    L.extend(_sensitivity_lines(data["sensitivity"]))
    faulted = [r for r in data["rows"] if r["faults"]]
    if faulted:
        from maglevctl.run.exposure import site_list

        kinds = sorted({r["fault"] for r in faulted})
        L.append("")
        L.append(f"FAULTS in {len(faulted)} sample{'s' if len(faulted) != 1 else ''} ({', '.join(kinds)}): "
                 f"samples {site_list(r['sample'] for r in faulted)}")
    if data["failed"]:
        L.append("")
    for idx, msg in ((f["sample"], f["error"]) for f in data["failed"]):
        L.append(f"FAILED sample {idx}: {msg}")
    return "\n".join(L) + "\n"


def _sensitivity_lines(sens: dict) -> list[str]:
    L = [""]
    params = sens["parameters"]
    if not params:
        L.append("Sensitivity: no ordered parameter varies"
                 + (f" ({', '.join(sens['unordered'])} has no order to rank): the spread above is theirs"
                    if sens["unordered"] else ""))
        return L
    L.append(f"Sensitivity: Spearman rank correlation rho of each figure with each parameter (* p < {ALPHA:g}),"
             " then what one sd of the parameter moves the figure by, in % of its mean;")
    L.append("  r2: the share of the figure's rank variance the parameters explain together")
    width = max(16, *(len(p) for p in params))
    L.append(f"  {'figure':<22} " + " ".join(f"{p:>{width}}" for p in params) + f" {'r2':>6}")
    for name in SCALARS:
        f = sens["figures"][name]
        if all(f["rho"].get(p) is None for p in params):
            continue
        cells = []
        for p in params:
            rho, pv, rel = f["rho"].get(p), f["p"].get(p), f["effect_rel"].get(p)
            cells.append("-" if rho is None else f"{rho:+.2f}" + ("*" if pv is not None and pv < ALPHA else " ")
                         + ("" if rel is None else f" {100 * rel:+8.3g}%"))
        r2 = "-" if f["r2_rank"] is None else f"{f['r2_rank']:.2f}"
        L.append(f"  {name:<22} " + " ".join(f"{c:>{width}}" for c in cells) + f" {r2:>6}")
    L.append("")
    top = sens["ranking"][0] if sens["ranking"] else None
    if top is None or not top["leads"]:
        L.append(f"Matters most: no parameter moves any figure beyond chance (p < {ALPHA:g})")
    else:
        n = sum(1 for f in sens["figures"].values() if f["top"] is not None)
        L.append(f"Matters most: {top['parameter']}, the strongest on {top['leads']} of the {n} figures a parameter "
                 f"moves (|rho| up to {top['max_abs_rho']:.2f}, on {top['max_on']})")
        for e in sens["ranking"][1:]:
            L.append(f"  then {e['parameter']}: strongest on {e['leads']}, mean |rho| "
                     + ("-" if e["mean_abs_rho"] is None else f"{e['mean_abs_rho']:.2f}"))
    if sens["unordered"]:
        un = sens["unordered"]
        L.append(f"  {', '.join(un)}: no order to rank; {'its' if len(un) == 1 else 'their'} effect is in 1 - r2")
    return L
