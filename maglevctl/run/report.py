"""The run report: JSON for machines, a text table for people. Pure formatting of a RunResult
(run/result.py); the signal analysis it shows is in run/analysis.py (standstill noise) and
run/exposure.py (the sites' totals)."""

from __future__ import annotations

import math


from maglevctl.run.analysis import PEAK_FROM_HZ, standstill_noise
from maglevctl.run.exposure import PERCENTILE, summarise, verdict
from maglevctl.run.result import RunResult
from maglevctl.stage.description import AXES
from maglevctl.units import fmt_length

LINEAR = ("x", "y", "z")


def _track(stats) -> dict:
    """run.result.ErrorStats as the report's tracking block."""
    out = {}
    for i, a in enumerate(AXES):
        u = "m" if a in LINEAR else "rad"
        out[a] = {f"rms_{u}": stats.rms[i], f"max_{u}": stats.max[i]}
    return out


def _num(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


def _seconds(n, period_s: float) -> float:
    """n periods in seconds, as n / rate: 3500 periods of 0.2 ms are 0.7 s, not the
    0.7000000000000001 of 3500 * 0.0002."""
    return n / (1.0 / period_s)


def to_json(r: RunResult, program: str | None = None, stage_source: str | None = None) -> dict:
    T = r.period_s
    statements = []
    for stmt in sorted(k for k in set(r.by_statement) | set(r.by_approach) if k >= 0):
        st = r.statements[stmt]
        s = r.by_statement.get(stmt)
        row = {"line": st.span.line, "file": st.span.file, "text": st.text, "duration_s": _seconds(s.n, T) if s else 0.0,
               "tracking": _track(s) if s else {}, "power": {"mean_W": s.mean_W, "peak_W": s.peak_W} if s else {}}
        if stmt in r.by_approach:  # a pattern's automatic approach move, reported apart
            ap = r.by_approach[stmt]
            row["approach"] = {"duration_s": _seconds(ap.n, T), "tracking": _track(ap),
                               "power": {"mean_W": ap.mean_W, "peak_W": ap.peak_W}}
        iters = sorted(it for (k, it) in r.by_iteration if k == stmt and it >= 0)
        if iters:
            row["iterations"] = [{"iteration": it, "duration_s": _seconds(r.by_iteration[(stmt, it)].n, T),
                                  "tracking": _track(r.by_iteration[(stmt, it)])} for it in iters]
        statements.append(row)
    if -1 in r.by_statement:  # samples that belong to no statement (the final hold)
        s = r.by_statement[-1]
        statements.append({"line": None, "text": "(end of program hold)", "duration_s": _seconds(s.n, T),
                           "tracking": _track(s), "power": {"mean_W": s.mean_W, "peak_W": s.peak_W}})
    sites = [site_json(s) for s in r.sites]
    ex = summarise(r.sites, T)
    out = {
        "ok": r.ok,
        "program": program,
        "stage": stage_source,
        # the run's own length: the plan's plus the waits for in-position (t of the last sample,
        # as check predicts it); planned_s is the plan alone, as compile writes it
        "duration_s": _seconds(max(r.n_run - 1, 0), T) if not r.faults else None,
        "planned_s": _seconds(max(r.n_samples - 1, 0), T),
        "simulated_s": _seconds(r.n_run, T),
        "samples": r.n_run,
        "planned_samples": r.n_samples,
        "seed": r.seed,
        "ideal": r.ideal,
        "feedforward": r.feedforward,
        "feedforward_mode": r.feedforward_mode,
        "commutation": r.commutation,
        "plant": r.plant,
        "error_definition": "actual (true) pose minus setpoint",
        "tracking": _track(r.overall) if r.overall else {},
        "power": r.power.as_dict(),
        "statements": statements,
        "sites": sites,
        "exposure": exposure_json(ex),
        "verdict": verdict_text(r),
        "settle_window_m": r.settle_window_m,
        "standstill_noise": standstill_noise(r),
        "faults": [f.as_dict() for f in r.faults],
        "soft_range": soft_range_json(r),
    }
    return out


def soft_range_json(r: RunResult) -> list:
    """Each excursion of the true pose past the soft range (by more than the noise margin):
    {"quantity", "side", "line", "t_s", "value", "limit", "excess", "past_hard"} (SI)."""
    from maglevctl.sim.excursions import NAMES

    out = []
    for x in r.excursions:
        st = r.statements[x.stmt] if 0 <= x.stmt < len(r.statements) else None
        out.append({"quantity": NAMES[x.quantity], "side": x.side, "line": st.span.line if st and st.span else None,
                    "t_s": _seconds(x.sample, r.period_s), "value": x.value, "limit": x.soft, "excess": x.excess,
                    "past_hard": x.faults})
    return out


def soft_range_lines(r: RunResult) -> list[str]:
    """The text of the soft-range excursions (none without them)."""
    from maglevctl.sim.excursions import describe

    if not r.excursions:
        return []
    L = ["", "SOFT RANGE (the true pose past a soft limit by more than the noise margin)"]
    for x, j in zip(r.excursions, soft_range_json(r)):
        L.append(f"  t = {j['t_s']:.4f} s  {where_line(j['line'], 'line')}: {describe(x, 'true')}")
    return L


def _axes(v) -> dict | None:
    return None if v is None else {a: float(v[i]) for i, a in enumerate(AXES)}


def site_json(s) -> dict:
    """One site of ``sites`` in --json (README: the run report's keys)."""
    return {"index": s.index, "line": s.line, "x_m": s.x_m, "y_m": s.y_m, "move_s": s.move_s,
            "settle_s": s.settle_s, "wait_s": s.wait_s, "expose_start_s": s.expose_start_s, "expose_s": s.expose_s,
            "status": s.status, "mode": s.mode, "ma": _axes(s.ma), "msd": _axes(s.msd), "window_m": _num(s.window_m),
            "dose_mJcm2": None if s.dose_Jm2 is None else s.dose_Jm2 / 10.0, "focus_m": s.focus_m,
            "beyond_spec": [{"figure": f, "axis": AXES[i], "value": v, "limit": lim} for f, i, v, lim in s.beyond]}


def exposure_json(ex) -> dict | None:
    if ex is None:
        return None
    stats = (lambda d: None if d is None else
             {a: {"mean": v.mean, "max": v.max, f"p{PERCENTILE:g}": v.p997} for a, v in d.items()})
    return {"sites": ex.sites, "exposed": ex.exposed, "out_of_spec": ex.out_of_spec, "timed_out": ex.timed_out,
            "visited": ex.visited, "wafer_time_s": ex.wafer_time_s, "move_s": ex.move_s, "settle_s": ex.settle_s,
            "expose_s": ex.expose_s, "sites_per_hour": ex.sites_per_hour, "wafers_per_hour": ex.wafers_per_hour,
            "ma_abs": stats(ex.ma), "msd": stats(ex.msd),
            "timed_out_sites": list(ex.timed_out_sites), "out_of_spec_sites": list(ex.out_of_spec_sites)}


def loop_text(r: RunResult) -> str:
    """'feedback only (paper loop)', or the feedforward and the commutation in use."""
    ff = {None: "feedback only", "ma": "feedforward M a",
          "full": "feedforward M a and the commutation-lag term"}[r.feedforward_mode]
    comm = "commutation at the measured pose" if r.commutation == "measured" else "commutation at the predicted pose"
    if r.feedforward_mode is None and r.commutation == "measured":
        return "feedback only (paper loop)"
    return f"{ff}, {comm}"


def verdict_text(r: RunResult) -> str:
    """The line that leads the report: a fault, then the exposures, else ok."""
    parts = []
    if r.faults:
        f = r.faults[0]
        parts.append(f"STOPPED by a {f.what} fault at t = {f.t_s:.4f} s, {where_line(f.line, 'line')}")
    if r.excursions:
        x = r.excursions[0]
        parts.append(f"LEFT THE SOFT RANGE {len(r.excursions)} time{'s' if len(r.excursions) != 1 else ''} "
                     f"(first at t = {x.sample * r.period_s:.4f} s)")
    v = verdict(summarise(r.sites, r.period_s))
    if v:
        parts.append(v)
    return "; ".join(parts) if parts else "ok: the program ran to its end"


# ---------------------------------------------------------------------------------------
# Text


def _nm(v: float) -> str:
    return f"{v * 1e9:9.1f}"


def _urad(v: float) -> str:
    return f"{v * 1e6:8.3f}"


def where_line(line: int | None, word: str = "from line") -> str:
    """'from line 4' (or 'line 4'), or 'no source line' for a stream that carries none (-1)."""
    return f"{word} {line}" if line is not None and line >= 0 else "no source line"


def _fault_value(f: dict, key: str) -> str:
    v = f[key]
    if f["what"] == "overcurrent":
        return f"{v:.4g} A"
    if f["what"] in ("travel", "vertical_range") and f.get("axis") in (None, "x", "y", "z"):
        return f"{v * 1e3:.6f} mm" if abs(v) >= 1e-3 else f"{v * 1e6:.4f} um"
    if f["what"] in ("travel", "vertical_range"):
        return f"{v * 1e6:.4f} urad"
    return f"{v:.6g}"


def _power_lines(p: dict) -> list[str]:
    return [f"  mean {p['mean_W']:.2f} W, peak {p['peak_W']:.2f} W, energy {p['energy_J']:.2f} J, "
            f"{p['w_per_n']:.4f} W/N of levitated weight",
            "  per motor  " + ", ".join(f"{m}: mean {v['mean_W']:.2f} W peak {v['peak_W']:.2f} W"
                                        for m, v in p["per_motor"].items()),
            f"  phase current: peak {p['peak_phase_A']:.3f} A (limit {p['max_phase_A']:.2f} A), "
            f"rms {p['rms_phase_A']:.3f} A in the most loaded phase (nominal {p['nominal_phase_A']:.2f} A); "
            f"DAC saturations {p['dac_saturations']}, current saturations {p['current_saturations']}"]


def to_text(r: RunResult, program: str | None = None, stage_source: str | None = None) -> str:
    j = to_json(r, program, stage_source)
    L = []
    mode = "ideal (no noise, no quantisation)" if r.ideal else f"noise on, seed {r.seed}"
    L.append(f"maglevctl run {program or ''}: {j['verdict']}")
    L.append(f"  stage {stage_source}" + (f", plant {r.plant}" if r.plant else "") + f"; {mode}; {loop_text(r)}")
    waited = r.n_run - r.n_samples if not r.faults else None
    L.append(f"  ran {r.n_run * r.period_s:.4f} s, {r.n_run} period{'' if r.n_run == 1 else 's'} at {1 / r.period_s:.0f} Hz"
             + (f" (STOPPED; the plan is {r.n_samples * r.period_s:.4f} s)" if r.faults else
                f": the plan's {r.n_samples * r.period_s:.4f} s" + (f" and {waited * r.period_s:.4f} s waiting for in-position"
                                                                    if waited else "")))
    L.append(f"  tracking error = {j['error_definition']}")
    L.append("")
    if r.overall:
        L.append("Tracking error           x nm      y nm      z nm  theta urad  psi urad  phi urad")
        L.append("  rms            " + "".join(_nm(r.overall.rms[i]) + " " for i in range(3))
                 + "".join(_urad(r.overall.rms[i]) + "   " for i in range(3, 6)))
        L.append("  max            " + "".join(_nm(r.overall.max[i]) + " " for i in range(3))
                 + "".join(_urad(r.overall.max[i]) + "   " for i in range(3, 6)))
        L.append("")
    p = j["power"]
    L.append("Coil power")
    if p["mean_W"] is None:
        L.append("  none: the run stopped before its first sample")
    else:
        L.extend(_power_lines(p))
    L.append("")
    L.append("Per statement (repeat iterations summarised: max over all iterations, rms over all;"
             " a pattern's approach move on its own row)")
    L.append(f"  {'line':>4}  {'statement':<38} {'dur s':>8} {'x max':>8} {'x rms':>8} {'y max':>8} {'y rms':>8}"
             f" {'z max':>8} {'mean W':>7}   (nm)")
    def table_row(line, text, dur, t, mean_w):
        return (f"  {line:>4}  {text:<38} {dur:8.3f} {t['x']['max_m'] * 1e9:8.1f} {t['x']['rms_m'] * 1e9:8.1f}"
                f" {t['y']['max_m'] * 1e9:8.1f} {t['y']['rms_m'] * 1e9:8.1f} {t['z']['max_m'] * 1e9:8.1f} {mean_w:7.2f}")

    for row in j["statements"]:
        line = row["line"] if row["line"] is not None else ""
        if "approach" in row:
            a = row["approach"]
            L.append(table_row(line, "(approach to the first point)", a["duration_s"], a["tracking"], a["power"]["mean_W"]))
        if not row["tracking"]:
            continue
        text = row["text"] if len(row["text"]) <= 38 else row["text"][:35] + "..."
        it = f" x{len(row['iterations'])}" if row.get("iterations") else ""
        L.append(table_row(line, text + it, row["duration_s"], row["tracking"], row["power"]["mean_W"]))
    if r.sites:
        L.extend(_site_lines(r, j))
    ns = j["standstill_noise"]
    if ns:
        L.append("")
        tr = ns["true_rms"]
        L.append(f"Standstill noise (measured error at rest, second half, {ns['duration_s']:.3f} s {where_line(ns['line'])};"
                 f" cubic trend removed, x {ns['trend_rms']['x'] * 1e9:.1f} nm rms of settling tail): "
                 f"x {ns['measured_rms']['x'] * 1e9:.2f} nm rms, y {ns['measured_rms']['y'] * 1e9:.2f} nm, "
                 f"z {ns['measured_rms']['z'] * 1e9:.2f} nm measured"
                 + (f" (true motion x {tr['x'] * 1e9:.2f}, y {tr['y'] * 1e9:.2f}, z {tr['z'] * 1e9:.2f} nm)" if tr else "")
                 + "; "
                 + (f"x spectrum peak {ns['x_peak_hz']:.0f} Hz above {PEAK_FROM_HZ:.0f} Hz" if ns["x_peak_hz"] is not None
                    else "no spectrum peak (no noise)")
                 + " (paper: 10 nm rms, ~150 Hz)")
    L.extend(soft_range_lines(r))
    if r.faults:
        L.append("")
        L.append("FAULTS")
        for f in (f.as_dict() for f in r.faults):
            where = f.get("axis") or (f"motor {f['motor']}" if f.get("motor") else "")
            if f["what"] == "vertical_range" and f.get("motor"):  # a sensor's reading, not the z of the platen
                where = f"the vertical sensor at motor {f['motor']} reads"
            past = ""
            if f["what"] in ("travel", "vertical_range"):
                over = abs(f["value"] - f["limit"])
                linear = f.get("axis") in (None, "x", "y", "z")
                past = f", {fmt_length(over) if linear else f'{over:.3g} rad'} past it"
            L.append(f"  t = {f['t_s']:.4f} s  {where_line(f['line'], 'line')}: {f['what']} fault, {where}"
                     f" {_fault_value(f, 'value')} against the limit {_fault_value(f, 'limit')}{past}")
    return "\n".join(L) + "\n"


def _site_lines(r: RunResult, j: dict) -> list[str]:
    """The step-and-repeat table and its totals."""
    L = [""]
    own = any(s.window_m != r.settle_window_m for s in r.sites if s.mode)  # some statement gives settle=
    win = (f"+-{r.settle_window_m * 1e9:.0f} nm unless the program's settle= gives another (column 'window')"
           if own else f"+-{r.settle_window_m * 1e9:.0f} nm")
    L.append(f"Step and repeat (in-position window {win} on x and y, measured error; settle: end of move to shutter "
             "open; MA, MSD: mean and std of the true error over the exposure)")
    L.append(f"  {'site':>4} {'x mm':>9} {'y mm':>9} {'move ms':>8} {'settle ms':>9} {'expose ms':>9} "
             f"{'MA x nm':>8} {'MA y nm':>8} {'MSD x':>6} {'MSD y':>6} {'MA z':>6} {'MSD z':>6}  status"
             + (f" {'window nm':>9}" if own else ""))
    for s in r.sites:
        st = "-" if s.settle_s is None else f"{s.settle_s * 1e3:.1f}"
        if s.ma is None:
            figs = f"{'-':>8} {'-':>8} {'-':>6} {'-':>6} {'-':>6} {'-':>6}"
        else:
            figs = (f"{s.ma[0] * 1e9:8.2f} {s.ma[1] * 1e9:8.2f} {s.msd[0] * 1e9:6.2f} {s.msd[1] * 1e9:6.2f}"
                    f" {s.ma[2] * 1e9:6.2f} {s.msd[2] * 1e9:6.2f}")
        L.append(f"  {s.index:>4} {s.x_m * 1e3:9.3f} {s.y_m * 1e3:9.3f} {s.move_s * 1e3:8.1f} {st:>9}"
                 f" {s.expose_s * 1e3:9.1f} {figs}  {s.status}" + (f" {s.window_m * 1e9:9.0f}" if own and s.mode else ""))
    ex = j["exposure"]
    if ex["sites"]:
        L.append(f"  {ex['sites']} sites: exposed in spec {ex['exposed']}, out of spec {ex['out_of_spec']}, "
                 f"timed out {ex['timed_out']}" + (f"; {ex['visited']} only visited" if ex["visited"] else ""))
        L.append(f"  wafer time {ex['wafer_time_s']:.3f} s: moves {ex['move_s']:.3f} s, settling {ex['settle_s']:.3f} s, "
                 f"exposure {ex['expose_s']:.3f} s; "
                 + (f"{ex['sites_per_hour']:.0f} sites/h, {ex['wafers_per_hour']:.2f} wafers/h (in spec only)"
                    if ex["sites_per_hour"] is not None else "no throughput (no time)"))
        if ex["ma_abs"]:
            p = f"p{PERCENTILE:g}"
            L.append("  over the exposed sites (mean / max / " + p + "): "
                     + ", ".join(f"|MA {a}| {ex['ma_abs'][a]['mean'] * 1e9:.2f} / {ex['ma_abs'][a]['max'] * 1e9:.2f} / "
                                 f"{ex['ma_abs'][a][p] * 1e9:.2f} nm" for a in ("x", "y", "z"))
                     + "; " + ", ".join(f"MSD {a} {ex['msd'][a]['mean'] * 1e9:.2f} / {ex['msd'][a]['max'] * 1e9:.2f} / "
                                        f"{ex['msd'][a][p] * 1e9:.2f} nm" for a in ("x", "y", "z")))
        bad = [s for s in r.sites if s.beyond][:5]
        for s in bad:
            L.append(f"  site {s.index} out of spec: " + ", ".join(
                f"{'|MA|' if f == 'ma' else 'MSD'} {AXES[i]} {_fig(abs(v), i)} > {_fig(lim, i)}" for f, i, v, lim in s.beyond))
    else:
        L.append(f"  {ex['visited']} sites visited, none asks for an exposure; moves {ex['move_s']:.3f} s")
    return L


def _fig(v: float, axis: int) -> str:
    return f"{v * 1e9:.2f} nm" if axis < 3 else f"{v * 1e6:.3f} urad"


def learning_json(learned) -> dict:
    """The ``learning`` block of run --json: the law and every trial's figures."""
    L = learned.learning
    trials = []
    for t in learned.trials:
        r = t.result
        ex = summarise(r.sites, r.period_s)
        settles = [s.settle_s for s in r.sites if s.settle_s is not None]
        trials.append({"trial": t.index, "error_rms": {a: t.error_rms[i] for i, a in enumerate(AXES)},
                       "tracking": _track(r.overall) if r.overall else {},
                       "settle_mean_s": sum(settles) / len(settles) if settles else None,
                       "settle_max_s": max(settles) if settles else None,
                       "duration_s": _seconds(max(r.n_run - 1, 0), r.period_s) if not r.faults else None,
                       "exposure": exposure_json(ex), "faults": [f.as_dict() for f in r.faults]})
    return {"alpha": L.alpha, "cutoff_hz": L.cutoff_hz, "low_hz": L.low_hz, "order": L.order, "floor": L.floor,
            "convergence": None if learned.convergence is None
            else {a: learned.convergence[i] for i, a in enumerate(AXES)},
            "trials": trials}


def learning_text(learned) -> str:
    """The trials, one line each, before the last trial's report."""
    L = learned.learning
    conv = ("" if learned.convergence is None else
            "; convergence factor max|Q(1 - alpha L SP_plant)| x " + f"{learned.convergence[0]:.3f}, y "
            f"{learned.convergence[1]:.3f}, z {learned.convergence[2]:.3f} (< 1 converges)")
    lines = [f"Learning control: {len(learned.trials)} trials, alpha {L.alpha:g}, Q band {L.low_hz:g}-{L.cutoff_hz:g} Hz{conv}",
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
