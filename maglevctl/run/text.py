"""The run report for people: the verdict first, then tracking, power, the statements and a
summary of the sites; the per-site table on request. Pure formatting of the JSON form
(run/report.py), so the text and ``--json`` show the same figures.

Layout rules (README, "What `maglevctl run programs/wafer.prog` reports"): lines stay within
``WIDTH`` characters and carry no trailing spaces; lengths are in nm (errors), µm or mm,
angles in µrad; every column names its unit in its own header cell. ``µ`` is written as is:
the command line turns it into ``u`` where the output's encoding cannot show it
(maglevctl.text.ascii_fallback).
"""

from __future__ import annotations

import numpy as np

from maglevctl.run.analysis import PEAK_FROM_HZ
from maglevctl.run.exposure import PERCENTILE, summarise, verdict
from maglevctl.run.report import loop_text, soft_range_json, to_json, where_line
from maglevctl.run.result import RunResult
from maglevctl.stage.description import AXES
from maglevctl.units import fmt_length

WIDTH = 120
"""The widest line of the report (a test holds every shipped program's report to it)."""

STATEMENT_TEXT = 38
"""Characters of a statement's source shown in the per-statement table."""

MOST_OUT_OF_SPEC = 5
"""Sites out of spec listed one per line in the summary (--sites shows them all)."""


def to_text(r: RunResult, program: str | None = None, stage_source: str | None = None, *,
            sites: bool = False) -> str:
    """The report of ``r`` (program and stage_source already escaped for the terminal);
    ``sites``: add the per-site table (run --sites)."""
    j = to_json(r, program, stage_source)
    blocks = [_header(r, j, program, stage_source)]
    if r.faults:
        blocks.append(_fault_lines(j["faults"]))
    if r.excursions:
        blocks.append(_soft_range_lines(r))
    if r.overall:
        blocks.append(_tracking_lines(r))
    blocks.append(_power_lines(j["power"]))
    if any(row["tracking"] or "approach" in row for row in j["statements"]):
        blocks.append(_statement_lines(j["statements"]))
    if r.sites:
        blocks.append(_site_summary_lines(r, j))
        if sites:
            blocks.append(site_table_lines(r))
    if j["standstill_noise"]:
        blocks.append(_noise_lines(j["standstill_noise"]))
    return "\n\n".join("\n".join(line.rstrip() for line in b) for b in blocks if b) + "\n"


def verdict_line(program: str | None, j: dict) -> str:
    """The first line of the report, and all that --quiet prints."""
    return f"maglevctl run {program}: {j['verdict']}" if program else f"maglevctl run: {j['verdict']}"


def run_parts(plan_s: float, waited_s: float, ran_s: float, digits: int) -> tuple[str, str | None]:
    """What a run's length is made of: the plan and the waits for in-position, and (the second
    part, None when there are none) the exposures skipped after timed-out sites, so that
    plan + waits - skipped is the run."""
    text = f"the plan's {plan_s:.{digits}f} s"
    if waited_s > 0:
        text += f" and {waited_s:.{digits}f} s waiting for in-position"
    skipped = plan_s + waited_s - ran_s
    if skipped > 0.5 * 10 ** -digits:
        return text + ",", f"less {skipped:.{digits}f} s of exposures skipped after timeouts"
    return text, None


def _header(r: RunResult, j: dict, program, stage_source) -> list[str]:
    mode = "ideal (no noise, no quantisation)" if r.ideal else f"noise on, seed {r.seed}"
    T = r.period_s
    ran = f"  ran {r.n_run * T:.3f} s ({r.n_run} periods at {1 / T:.0f} Hz)"
    if r.faults:
        ran += f", STOPPED; the plan is {r.n_samples * T:.3f} s"
    else:
        parts, skipped = run_parts(r.n_samples * T, sum(s.wait_s for s in r.sites if s.mode == "expose"),
                                   r.n_run * T, 3)
        ran += ": " + parts + (f"\n    {skipped}" if skipped else "")
    setup = f"  stage {stage_source}" + (f", plant {r.plant}" if r.plant else "") + f"; {mode}"
    loop = f"; {loop_text(r)}"
    lines = [setup + loop] if len(setup + loop) <= WIDTH else [setup, f"  loop: {loop_text(r)}"]
    return [verdict_line(program, j), *lines, ran]


def _fault_lines(faults: list[dict]) -> list[str]:
    L = ["Faults"]
    for f in faults:
        where = f.get("axis") or (f"motor {f['motor']}" if f.get("motor") else "")
        if f["what"] == "vertical_range" and f.get("motor"):  # a sensor's reading, not the z of the platen
            where = f"the vertical sensor at motor {f['motor']} reads"
        past = ""
        if f["what"] in ("travel", "vertical_range"):
            over = abs(f["value"] - f["limit"])
            linear = f.get("axis") in (None, "x", "y", "z")
            past = f", {fmt_length(over) if linear else f'{over * 1e6:.4g} µrad'} past it"
        L.append(f"  t = {f['t_s']:.4f} s  {where_line(f['line'], 'line')}: {f['what']} fault, {where}"
                 f" {_fault_value(f, 'value')} against the limit {_fault_value(f, 'limit')}{past}")
    return L


def _soft_range_lines(r: RunResult) -> list[str]:
    """Each excursion of the true pose past the soft range, with its time and source line."""
    from maglevctl.run.excursion_text import describe

    return ["Soft range (the true pose past a soft limit by more than the noise margin)"] + [
        f"  t = {j['t_s']:.4f} s  {where_line(j['line'], 'line')}: {describe(x, 'true')}"
        for x, j in zip(r.excursions, soft_range_json(r))]


def _fault_value(f: dict, key: str) -> str:
    v = f[key]
    if f["what"] == "overcurrent":
        return f"{v:.4g} A"
    if f["what"] in ("travel", "vertical_range") and f.get("axis") in (None, "x", "y", "z"):
        return f"{v * 1e3:.6f} mm" if abs(v) >= 1e-3 else f"{v * 1e6:.4f} µm"
    if f["what"] in ("travel", "vertical_range"):
        return f"{v * 1e6:.4f} µrad"
    return f"{v:.6g}"


def _cells(values, widths, fmts) -> str:
    return "".join(f"{v:>{w}{f}}" if isinstance(v, float) else f"{v:>{w}}" for v, w, f in zip(values, widths, fmts))


AXIS_HEADS = ("x nm", "y nm", "z nm", "theta µrad", "psi µrad", "phi µrad")


def _tracking_lines(r: RunResult) -> list[str]:
    widths = (10, 10, 10, 12, 10, 10)
    fmts = (".1f", ".1f", ".1f", ".3f", ".3f", ".3f")
    scale = (1e9, 1e9, 1e9, 1e6, 1e6, 1e6)
    rows = [("rms", r.overall.rms), ("max", r.overall.max)]
    return ["Tracking error (true pose minus setpoint)",
            f"  {'':<6}" + _cells(AXIS_HEADS, widths, [""] * 6)] + [
        f"  {name:<6}" + _cells([float(v[i] * scale[i]) for i in range(6)], widths, fmts) for name, v in rows]


def _power_lines(p: dict) -> list[str]:
    if p["mean_W"] is None:
        return ["Coil power: none, the run stopped before its first sample"]
    return [f"Coil power: mean {p['mean_W']:.2f} W, peak {p['peak_W']:.2f} W, energy {p['energy_J']:.2f} J, "
            f"{p['w_per_n']:.4f} W/N of levitated weight",
            "  per motor: " + "; ".join(f"{m} mean {v['mean_W']:.2f} W, peak {v['peak_W']:.2f} W"
                                        for m, v in p["per_motor"].items()),
            f"  phase current: peak {p['peak_phase_A']:.3f} A (limit {p['max_phase_A']:.2f} A), most loaded phase "
            f"{p['rms_phase_A']:.3f} A rms (nominal {p['nominal_phase_A']:.2f} A)",
            f"  saturations: DAC {p['dac_saturations']}, current {p['current_saturations']}"]


_STMT_HEADS = ("dur s", "x max nm", "x rms nm", "y max nm", "y rms nm", "z max nm", "mean W")
_STMT_WIDTHS = (8, 10, 10, 10, 10, 10, 8)


def _statement_row(line, text: str, dur: float, t: dict, mean_w) -> str:
    nm = [t[a][k] * 1e9 for a, k in (("x", "max_m"), ("x", "rms_m"), ("y", "max_m"), ("y", "rms_m"), ("z", "max_m"))]
    cells = _cells([dur, *nm, float(mean_w)], _STMT_WIDTHS, (".3f", *[".1f"] * 5, ".2f"))
    return f"  {line:>4}  {text:<{STATEMENT_TEXT}}{cells}"


def _statement_lines(statements: list[dict]) -> list[str]:
    repeats = any(row.get("iterations") for row in statements)
    L = ["Per statement" + (" (xN: a repeat of N iterations, max and rms over all of them)" if repeats else ""),
         f"  {'line':>4}  {'statement':<{STATEMENT_TEXT}}" + _cells(_STMT_HEADS, _STMT_WIDTHS, [""] * 7)]
    for row in statements:
        line = row["line"] if row["line"] is not None else ""
        if "approach" in row:
            a = row["approach"]
            L.append(_statement_row(line, "(approach to the first point)", a["duration_s"], a["tracking"],
                                    a["power"]["mean_W"]))
        if not row["tracking"]:
            continue
        it = f" x{len(row['iterations'])}" if row.get("iterations") else ""
        room = STATEMENT_TEXT - len(it)
        text = row["text"] if len(row["text"]) <= room else row["text"][:room - 3] + "..."
        L.append(_statement_row(line, text + it, row["duration_s"], row["tracking"], row["power"]["mean_W"]))
    return L


def _window_text(r: RunResult) -> str:
    """'±50 nm', or '±50 nm (settle= of line 2: ±1 nm; line 3: ±200 nm)' where statements give their own."""
    own = {}
    for s in r.sites:
        if s.mode and s.window_m != r.settle_window_m:
            own.setdefault(s.line, s.window_m)
    base = f"±{r.settle_window_m * 1e9:.0f} nm"
    if not own:
        return base
    shown = "; ".join(f"line {line}: ±{w * 1e9:.0f} nm" for line, w in list(own.items())[:3])
    more = "; ..." if len(own) > 3 else ""
    if all(s.window_m != r.settle_window_m for s in r.sites if s.mode):
        return f"the program's settle= ({shown}{more})"
    return f"{base} (settle= of {shown}{more})"


def _site_summary_lines(r: RunResult, j: dict) -> list[str]:
    ex = j["exposure"]
    if not ex["sites"]:
        return [f"Sites: {ex['visited']} sites visited, none asks for an exposure; moves {ex['move_s']:.3f} s"]
    L = [f"Sites: {ex['exposed']} of {ex['sites']} exposed in spec, {ex['out_of_spec']} out of spec, "
         f"{ex['timed_out']} timed out" + (f", {ex['visited']} only visited" if ex["visited"] else "")
         + " (run --sites for each site)",
         f"  in position: the measured x, y error inside {_window_text(r)}; settle: end of move to shutter open",
         f"  wafer time {ex['wafer_time_s']:.3f} s: moves {ex['move_s']:.3f} s, settling {ex['settle_s']:.3f} s, "
         f"exposure {ex['expose_s']:.3f} s; " + (
             f"{ex['sites_per_hour']:.0f} sites/h, {ex['wafers_per_hour']:.2f} wafers/h (in spec)"
             if ex["sites_per_hour"] is not None else "no throughput (no time)")]
    if ex["ma_abs"]:
        L.extend(_site_stats_lines(r, ex))
    bad = [s for s in r.sites if s.beyond]
    for s in bad[:MOST_OUT_OF_SPEC]:
        L.append(f"  site {s.index} out of spec: " + ", ".join(
            f"{'|MA|' if f == 'ma' else 'MSD'} {AXES[i]} {_fig(abs(v), i)} > {_fig(lim, i)}" for f, i, v, lim in s.beyond))
    if len(bad) > MOST_OUT_OF_SPEC:
        L.append(f"  ... and {len(bad) - MOST_OUT_OF_SPEC} more sites out of spec")
    return L


_STAT_HEADS = ("settle ms", "|MA| x nm", "|MA| y nm", "|MA| z nm", "MSD x nm", "MSD y nm", "MSD z nm")


def _site_stats_lines(r: RunResult, ex: dict) -> list[str]:
    """mean, max and the high percentile over the exposed sites: settle, |MA| and MSD (x, y, z)."""
    p = f"p{PERCENTILE:g}"
    settles = np.array([s.settle_s for s in r.sites if s.ma is not None and s.settle_s is not None]) * 1e3
    lit = sum(s.ma is not None for s in r.sites)
    widths = (11, 11, 11, 11, 10, 10, 10)
    L = [f"  {f'{lit} exposed':<10}" + _cells(_STAT_HEADS, widths, [""] * 7)]
    for k, name in (("mean", "mean"), ("max", "max"), (p, p)):
        if len(settles):
            st = {"mean": float(settles.mean()), "max": float(settles.max()),
                  p: float(np.percentile(settles, PERCENTILE))}[k]
        else:
            st = "-"
        figs = [ex["ma_abs"][a][k] * 1e9 for a in ("x", "y", "z")] + [ex["msd"][a][k] * 1e9 for a in ("x", "y", "z")]
        L.append(f"  {name:<10}" + _cells([st, *figs], widths, (".1f", *[".2f"] * 6)))
    return L


def _fig(v: float, axis: int) -> str:
    return f"{v * 1e9:.2f} nm" if axis < 3 else f"{v * 1e6:.3f} µrad"


_SITE_HEADS = ("site", "x mm", "y mm", "move ms", "settle ms", "expose ms", "MA x nm", "MA y nm", "MSD x nm",
               "MSD y nm", "MA z nm", "MSD z nm")
_SITE_WIDTHS = (6, 9, 9, 9, 10, 10, 9, 9, 9, 9, 9, 9)


def site_table_lines(r: RunResult) -> list[str]:
    """One row per site (run --sites): where, how long, MA and MSD of the exposure, status;
    with the dose and focus of each shot when the job sets them (a focus-energy matrix).
    The in-position window is the summary's (per statement, not per site)."""
    shots = any(s.dose_Jm2 is not None or s.focus_m for s in r.sites)
    title = "Sites, one by one (MA, MSD: mean and standard deviation of the true error over the exposure"
    L = [title + ("; dose in mJ/cm^2, focus in µm)" if shots else ")"),
         _cells(_SITE_HEADS, _SITE_WIDTHS, [""] * 12) + ("   dose  focus" if shots else "") + "  status"]
    for s in r.sites:
        st = "-" if s.settle_s is None else s.settle_s * 1e3
        figs = ["-"] * 6 if s.ma is None else [s.ma[0] * 1e9, s.ma[1] * 1e9, s.msd[0] * 1e9, s.msd[1] * 1e9,
                                               s.ma[2] * 1e9, s.msd[2] * 1e9]
        row = _cells([str(s.index), s.x_m * 1e3, s.y_m * 1e3, s.move_s * 1e3, st, s.expose_s * 1e3, *figs],
                     _SITE_WIDTHS, ("", ".3f", ".3f", ".1f", ".1f", ".1f", *[".2f"] * 6))
        if shots:  # J/m^2 -> mJ/cm^2 is a factor 0.1
            dose = "-" if s.dose_Jm2 is None else s.dose_Jm2 * 0.1
            row += _cells([dose, s.focus_m * 1e6], (7, 7), (".2f", ".3f"))
        L.append(f"{row}  {s.status}")
    return L


def _noise_lines(ns: dict) -> list[str]:
    m, tr = ns["measured_rms"], ns["true_rms"]
    peak = (f"x spectrum peak {ns['x_peak_hz']:.0f} Hz (sought above {PEAK_FROM_HZ:.0f} Hz)"
            if ns["x_peak_hz"] is not None else "no spectrum peak (no noise)")
    return [f"Standstill noise: the measured error over {ns['duration_s']:.3f} s at rest {where_line(ns['line'])}"
            f" (a cubic trend of x {ns['trend_rms']['x'] * 1e9:.1f} nm rms removed)",
            f"  measured x {m['x'] * 1e9:.2f}, y {m['y'] * 1e9:.2f}, z {m['z'] * 1e9:.2f} nm rms"
            + (f"; true motion x {tr['x'] * 1e9:.2f}, y {tr['y'] * 1e9:.2f}, z {tr['z'] * 1e9:.2f} nm rms" if tr else ""),
            f"  {peak}; the paper: 10 nm rms, a peak near 150 Hz (Fig. 10)"]


def learning_text(learned) -> str:
    """The trials, one line each, before the last trial's report."""
    L = learned.learning
    conv = ("" if learned.convergence is None else
            "; convergence factor max|Q(1 - alpha L SP_plant)| x " + f"{learned.convergence[0]:.3f}, y "
            f"{learned.convergence[1]:.3f}, z {learned.convergence[2]:.3f} (< 1 converges)")
    lines = [f"Learning control: {len(learned.trials)} trials, alpha {L.alpha:g}, Q band {L.low_hz:g}-{L.cutoff_hz:g} Hz",
             *([f"  {conv[2:]}"] if conv else []),
             f"  {'trial':>5} {'err x nm':>9} {'err y nm':>9} {'settle ms':>10} {'max ms':>8} {'length s':>9}  exposures"]
    for t in learned.trials:
        r = t.result
        settles = [s.settle_s for s in r.sites if s.settle_s is not None]
        ex = summarise(r.sites, r.period_s)
        st = f"{1e3 * sum(settles) / len(settles):10.1f} {1e3 * max(settles):8.1f}" if settles else f"{'-':>10} {'-':>8}"
        lines.append(f"  {t.index:>5} {t.error_rms[0] * 1e9:9.2f} {t.error_rms[1] * 1e9:9.2f} {st} "
                     f"{(r.n_run - 1) * r.period_s:9.3f}  " + (verdict(ex) or "no sites")
                     + (f"; STOPPED by a {r.faults[0].what} fault" if r.faults else ""))
    lines.append("  (the report below is the last trial's)")
    return "\n".join(lines) + "\n"
