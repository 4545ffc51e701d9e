"""The run report as JSON, for machines (run/text.py formats it for people). Pure formatting
of a RunResult (run/result.py); the signal analysis it shows is in run/analysis.py (standstill
noise) and run/exposure.py (the sites' totals)."""

from __future__ import annotations

import math


from maglevctl.run.analysis import standstill_noise
from maglevctl.run.exposure import PERCENTILE, summarise, verdict
from maglevctl.run.result import RunResult
from maglevctl.stage.description import AXES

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
        # the run's own length: the plan's plus the waits for in-position, less the exposures
        # skipped after timed-out sites (t of the last sample, as check predicts it); planned_s
        # is the plan alone, as compile writes it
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
    """The line that leads the report: ``ok: ...``, ``FAULT: ...`` (the first fault, its time
    and source line) or ``FAIL: ...`` (excursions past the soft range, sites that timed out or
    were exposed out of spec)."""
    parts = []
    if r.excursions:
        first = soft_range_json(r)[0]
        parts.append(f"left the soft range {len(r.excursions)} time{'s' if len(r.excursions) != 1 else ''} "
                     f"(first at t = {first['t_s']:.4f} s, {where_line(first['line'], 'line')})")
    v = verdict(summarise(r.sites, r.period_s))
    if v:
        parts.append(v)
    if r.faults:
        f = r.faults[0]
        return (f"FAULT: a {f.what} fault stopped the run at t = {f.t_s:.4f} s, {where_line(f.line, 'line')}"
                + "".join(f"; {p}" for p in parts))
    if not r.ok:
        return "FAIL: " + "; ".join(parts)
    return "ok: " + ("; ".join(parts) if parts else "the program ran to its end")


def where_line(line: int | None, word: str = "from line") -> str:
    """'from line 4' (or 'line 4'), or 'no source line' for a stream that carries none (-1)."""
    return f"{word} {line}" if line is not None and line >= 0 else "no source line"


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
