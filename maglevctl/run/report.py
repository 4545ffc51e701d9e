"""The run report: JSON for machines, a text table for people. Pure formatting of RunResult."""

from __future__ import annotations

import math

import numpy as np

from maglevctl.run.exposure import PERCENTILE, summarise, verdict
from maglevctl.run.runner import RunResult
from maglevctl.stage.description import AXES
from maglevctl.units import fmt_length

LINEAR = ("x", "y", "z")


def _track(summary: dict) -> dict:
    out = {}
    for i, a in enumerate(AXES):
        u = "m" if a in LINEAR else "rad"
        out[a] = {f"rms_{u}": float(summary["rms"][i]), f"max_{u}": float(summary["max"][i])}
    return out


def _num(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


_MEASURED_POWER = ("mean_W", "peak_W", "energy_J", "w_per_n", "peak_phase_A", "rms_phase_A")


def _no_power(p: dict) -> dict:
    """The power block of a run that stopped before its first sample: null figures (not 0 W),
    the limits kept."""
    return {**p, **dict.fromkeys(_MEASURED_POWER), "per_motor": {m: dict.fromkeys(v) for m, v in p["per_motor"].items()}}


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
        row = {"line": st.span.line, "file": st.span.file, "text": st.text, "duration_s": _seconds(s["n"], T) if s else 0.0,
               "tracking": _track(s) if s else {}, "power": {"mean_W": s["mean_W"], "peak_W": s["peak_W"]} if s else {}}
        if stmt in r.by_approach:  # a pattern's automatic approach move, reported apart
            ap = r.by_approach[stmt]
            row["approach"] = {"duration_s": _seconds(ap["n"], T), "tracking": _track(ap),
                               "power": {"mean_W": ap["mean_W"], "peak_W": ap["peak_W"]}}
        iters = sorted(it for (k, it) in r.by_iteration if k == stmt and it >= 0)
        if iters:
            row["iterations"] = [{"iteration": it, "duration_s": _seconds(r.by_iteration[(stmt, it)]["n"], T),
                                  "tracking": _track(r.by_iteration[(stmt, it)])} for it in iters]
        statements.append(row)
    if -1 in r.by_statement:  # samples that belong to no statement (the final hold)
        s = r.by_statement[-1]
        statements.append({"line": None, "text": "(end of program hold)", "duration_s": _seconds(s["n"], T),
                           "tracking": _track(s), "power": {"mean_W": s["mean_W"], "peak_W": s["peak_W"]}})
    sites = [site_json(s) for s in r.sites]
    ex = summarise(r.sites, T)
    out = {
        "ok": not r.faults and (ex is None or ex.ok),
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
        "error_definition": "actual (true) pose minus setpoint",
        "tracking": _track(r.overall) if r.overall else {},
        "power": r.power if r.n_run else _no_power(r.power),
        "statements": statements,
        "sites": sites,
        "exposure": exposure_json(ex),
        "verdict": verdict_text(r),
        "settle_window_m": r.settle_window_m,
        "standstill_noise": standstill_noise(r),
        "faults": r.faults,
    }
    return out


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


def verdict_text(r: RunResult) -> str:
    """The line that leads the report: a fault, then the exposures, else ok."""
    parts = []
    if r.faults:
        f = r.faults[0]
        parts.append(f"STOPPED by a {f['what']} fault at t = {f['t_s']:.4f} s, {where_line(f['line'], 'line')}")
    v = verdict(summarise(r.sites, r.period_s))
    if v:
        parts.append(v)
    return "; ".join(parts) if parts else "ok: the program ran to its end"


MIN_STANDSTILL_TAIL_S = 0.1
"""Shortest analysed rest (the second half of the longest one) for a noise figure: 10 Hz
bins. A shorter rest, e.g. the 50 ms dwell of backforth.prog, is mostly the settling tail."""

PEAK_FROM_HZ = 20.0
"""The spectrum peak is sought above this: below it the slow settling tail (the pole near
-10 rad/s) still shows through the detrend."""

NOISE_FLOOR_M = 1e-12
"""Below this rms (1 pm, far under the 0.6 nm sensor resolution) a rest has no noise to
find a spectrum peak in: --ideal leaves about 1e-15 m of rounding."""

DETREND_DEGREE = 3
"""Polynomial removed from a rest before its noise figure. In ``maglevctl run
programs/wafer.prog`` the second half of a 700 ms dwell after a 10 mm step still carries a
156 nm rms settling tail: a quadratic left x at 20.2 nm rms, a cubic gives 11.97 nm. Over
rests of seconds the degree moves the figure by under 0.01 nm: 12.12 nm for
programs/step_50nm.prog, 11.45 nm for a program of ``dwell 5s``."""


def has_standstill(r: RunResult) -> bool:
    """True when the longest rest is long enough for the noise figures and spectrum."""
    return bool(r.standstill) and len(r.standstill["err"]) // 2 * r.period_s >= MIN_STANDSTILL_TAIL_S


def standstill_noise(r: RunResult) -> dict | None:
    """rms of the *measured* error over the longest stretch at rest (what the paper's Fig. 10
    shows): its second half, with a cubic trend (the settling tail) removed; ``trend_rms`` is
    the rms of what was removed about its mean, so the tail's size stays visible."""
    if not has_standstill(r):
        return None
    tail = standstill_tail(r)
    e = detrend(tail)
    rms = np.sqrt(np.mean(e * e, axis=0))
    trend = tail - e
    trend_rms = np.sqrt(np.mean((trend - trend.mean(axis=0)) ** 2, axis=0))
    f, P = spectrum(e[:, 0], r.period_s)
    hi = f >= PEAK_FROM_HZ
    t0 = r.standstill["t0_s"] + (len(r.standstill["err"]) - len(e)) * r.period_s
    return {"t0_s": t0, "duration_s": len(e) * r.period_s, "line": r.standstill["line"],
            "measured_rms": {a: float(rms[i]) for i, a in enumerate(AXES)},
            "trend_rms": {a: float(trend_rms[i]) for i, a in enumerate(AXES)},
            # with --ideal the rest is still to 1e-15 m: its "peak" would be rounding noise
            "x_peak_hz": float(f[hi][np.argmax(P[hi])]) if hi.any() and rms[0] > NOISE_FLOOR_M else None}


def standstill_tail(r: RunResult) -> np.ndarray:
    """The second half of the longest stretch at rest: the first half still settles."""
    e = r.standstill["err"]
    return e[len(e) // 2:]


def detrend(e: np.ndarray, degree: int = DETREND_DEGREE) -> np.ndarray:
    """(n, k) with a least-squares polynomial of ``degree`` removed per column.

    A stretch at rest often still carries the slow settling tail of the move before it
    (the loop's pole near -10 rad/s); removing a cubic leaves the noise (DETREND_DEGREE).
    """
    t = np.linspace(-1.0, 1.0, len(e))
    V = np.vander(t, degree + 1)
    coef, *_ = np.linalg.lstsq(V, e, rcond=None)
    return e - V @ coef


def spectrum(x: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum (Hann window) of x: (f Hz, amplitude in x's unit)."""
    n = len(x)
    w = np.hanning(n)
    X = np.fft.rfft((x - x.mean()) * w)
    return np.fft.rfftfreq(n, T), 2.0 * np.abs(X) / w.sum()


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
    L.append(f"  stage {stage_source}; {mode}; {'acceleration feedforward' if r.feedforward else 'feedback only (paper loop)'}")
    waited = r.n_run - r.n_samples if not r.faults else None
    L.append(f"  ran {r.n_run * r.period_s:.4f} s, {r.n_run} period{'' if r.n_run == 1 else 's'} at {1 / r.period_s:.0f} Hz"
             + (f" (STOPPED; the plan is {r.n_samples * r.period_s:.4f} s)" if r.faults else
                f": the plan's {r.n_samples * r.period_s:.4f} s" + (f" and {waited * r.period_s:.4f} s waiting for in-position"
                                                                    if waited else "")))
    L.append(f"  tracking error = {j['error_definition']}")
    L.append("")
    if r.overall:
        L.append("Tracking error           x nm      y nm      z nm  theta urad  psi urad  phi urad")
        L.append("  rms            " + "".join(_nm(r.overall["rms"][i]) + " " for i in range(3))
                 + "".join(_urad(r.overall["rms"][i]) + "   " for i in range(3, 6)))
        L.append("  max            " + "".join(_nm(r.overall["max"][i]) + " " for i in range(3))
                 + "".join(_urad(r.overall["max"][i]) + "   " for i in range(3, 6)))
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
        L.append(f"Standstill noise (measured error at rest, second half, {ns['duration_s']:.3f} s {where_line(ns['line'])};"
                 f" cubic trend removed, x {ns['trend_rms']['x'] * 1e9:.1f} nm rms of settling tail): "
                 f"x {ns['measured_rms']['x'] * 1e9:.2f} nm rms, y {ns['measured_rms']['y'] * 1e9:.2f} nm, "
                 f"z {ns['measured_rms']['z'] * 1e9:.2f} nm; "
                 + (f"x spectrum peak {ns['x_peak_hz']:.0f} Hz above {PEAK_FROM_HZ:.0f} Hz" if ns["x_peak_hz"] is not None
                    else "no spectrum peak (no noise)")
                 + " (paper: 10 nm rms, ~150 Hz)")
    if r.faults:
        L.append("")
        L.append("FAULTS")
        for f in r.faults:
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
