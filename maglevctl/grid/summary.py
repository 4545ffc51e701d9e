"""The human report of a stepper job: counts, dies, partial fields, offset, move times, FEM,
marks and reachability (what ``maglevctl grid`` prints beside its output)."""

from __future__ import annotations

from maglevctl.grid.fem import J_M2_PER_MJ_CM2, W_M2_PER_MW_CM2
from maglevctl.grid.job import StepperJob

LISTED = 10  # the report names this many unreachable and partial fields; json lists them all


def _n(k: int, word: str) -> str:
    """'1 column', '3 columns'."""
    return f"{k} {word}" if k == 1 else f"{k} {word}s"


def _span(values, fmt) -> str:
    lo, hi = min(values), max(values)
    return fmt(lo) if lo == hi else f"{fmt(lo)} to {fmt(hi)}"


def _more(n_shown: int, n: int, key: str) -> list[str]:
    if n > n_shown:
        return [f"  ... and {n - n_shown} more (all of them in --format json, '{key}')"]
    return []


def summary_text(job: StepperJob, dwell_s: float | None = None) -> str:
    """The report; ``dwell_s`` when prog output dwells instead of exposing (``--dwell``)."""
    layout = job.layout
    wf = layout.wafer
    mm = 1e3
    shape = f"{wf.flat_m * mm:g} mm flat" if wf.flat_m else ("notch" if wf.notch else "no flat")
    d_use = 2 * wf.usable_radius_m * mm
    s = layout.dpw_pitch_m[0] * layout.dpw_pitch_m[1] * mm * mm
    dies = layout.dies
    per = "dies" if layout.offset_metric == "dies" else "complete fields"
    tried = ", ".join(f"{k} {v}" for k, v in layout.offset_counts.items())
    steps = f", {layout.offset_steps} x {layout.offset_steps} search grid" if 0 < layout.offset_steps < 32 else ""
    lines = [
        f"wafer {wf.diameter_m * mm:g} mm ({shape}), edge exclusion {wf.edge_m * mm:g} mm; "
        f"field {layout.field_m[0] * mm:g} x {layout.field_m[1] * mm:g} mm, scribe {layout.scribe_m * mm:g} mm, "
        f"pitch {layout.pitch_m[0] * mm:g} x {layout.pitch_m[1] * mm:g} mm",
        f"complete fields: {layout.count}  (gross-die estimate {layout.dpw_estimate:.1f} = "
        f"pi d^2/4S - pi d/sqrt(2S), d = {d_use:g} mm usable, S = {s:g} mm^2 incl. scribe"
        + ("" if dies.is_field else ", of one die") + ")",
    ]
    if not dies.is_field:
        lines.append(f"dies per field:  {dies.nx} x {dies.ny} = {dies.per_field} ({dies.die_m[0] * mm:g} x "
                     f"{dies.die_m[1] * mm:g} mm, die scribe {dies.scribe_m * mm:g} mm); complete dies on the "
                     f"exposed fields: {layout.die_count}")
    held = [p for p in layout.partial if p.dies > 0] if layout.partial_policy != "map" else []
    exposed = {(p.col, p.row) for p in layout.exposed_partial}
    text = f"partial fields:  {len(layout.partial)}"
    if layout.partial_policy == "map":
        text += " exposed (the partial fields among the map's sites)"
    elif layout.partial_policy == "expose":
        text += (f" (--partial expose: {len(exposed)} exposed, holding {sum(p.dies for p in layout.exposed_partial)} "
                 "complete dies)" if not dies.is_field else
                 " (--partial expose: without --die a field is one die, complete only when the field is, "
                 "so none is exposed)")
    elif held:
        text += f" ({len(held)} of them hold {sum(p.dies for p in held)} complete dies, not exposed: --partial skip)"
    lines.append(text)
    for p in held[:LISTED]:
        state = "exposed" if (p.col, p.row) in exposed else "skipped"
        lines.append(f"  partial col {p.col:>3} row {p.row:>3} at x {p.x_m * mm:9.4f} mm, y {p.y_m * mm:9.4f} mm: "
                     f"{_n(p.dies, 'complete die')} ({state})")
    lines += _more(min(LISTED, len(held)), len(held), "partial_sites")
    how = (f"{layout.offset_mode}; {per} per offset: {tried}{steps}" if layout.offset_mode != "map"
           else "the centre of the map's reference device, cell 0, 0")
    lines.append(f"grid offset:     {layout.offset_m[0] * mm:.4f}, {layout.offset_m[1] * mm:.4f} mm ({how})")
    serp = layout.move_times_s.get("serpentine")
    for name, t in layout.move_times_s.items():
        mark = "  <- chosen" if name == layout.order else ""
        gain = f"  ({100.0 * (t - serp) / serp:+.1f} % vs serpentine)" if serp and name != "serpentine" else ""
        lines.append(f"move time {name + ':':12s}{t:9.4f} s{gain}{mark}")
    if layout.solver:
        lines.append(f"fastest order:   {layout.solver}")
    if dwell_s is None:
        lines += _exposure_lines(job)
    else:
        lines.append(f"dwell:           {dwell_s * 1e3:g} ms per site (--dwell: a fixed dwell, no exposure semantics)")
    if job.mark_spec:
        names = ", ".join(m.name for m in job.mark_spec.marks)
        fields = len({(m.col, m.row) for m in job.marks})
        how = job.mark_spec.fields if isinstance(job.mark_spec.fields, str) else "given"
        lines.append(f"alignment marks: {len(job.mark_spec.marks)} per field ({names}) on {fields} fields ({how}): "
                     f"{len(job.marks)} marks")
    (x0, x1), (y0, y1) = layout.travel_m
    n = len(layout.exposed)
    lines.append(
        f"unreachable:     {len(layout.unreachable)} of {n} "
        f"(stage travel x [{x0 * mm:g}, {x1 * mm:g}] mm, y [{y0 * mm:g}, {y1 * mm:g}] mm, "
        f"wafer centre at {layout.wafer_offset_m[0] * mm:g}, {layout.wafer_offset_m[1] * mm:g} mm)"
        + ("; not in the order or the move times" if layout.unreachable else "")
    )
    shown = layout.unreachable[:LISTED]
    for u in shown:
        lines.append(f"  unreachable col {u.col:>3} row {u.row:>3} at x {u.x_m * mm:9.4f} mm, y {u.y_m * mm:9.4f} mm")
    lines += _more(len(shown), len(layout.unreachable), "unreachable_sites")
    return "\n".join(lines)


def _exposure_lines(job: StepperJob) -> list[str]:
    ex = list(job.exposures.values())
    times = _span([e.expose_s for e in ex], lambda v: f"{v * 1e3:g} ms")
    out = []
    if job.fem:
        cols = 1 + max(e.fem_col or 0 for e in ex)
        rows = 1 + max(e.fem_row or 0 for e in ex)
        parts = [f"{_n(cols, 'column')} x {_n(rows, 'row')}"]
        if job.dose:
            parts.append("dose " + _span([e.dose_Jm2 for e in ex], lambda v: f"{v / J_M2_PER_MJ_CM2:g}") + " mJ/cm^2")
        if job.focus:
            parts.append("focus " + _span([e.focus_m for e in ex], lambda v: f"{v * 1e6:g}") + " um")
        out.append("focus-energy matrix: " + ", ".join(parts))
    if job.irradiance_Wm2 is not None:
        dose = _span([e.dose_Jm2 for e in ex], lambda v: f"{v / J_M2_PER_MJ_CM2:g}")
        out.append(f"exposure:        {times} per field at {job.irradiance_Wm2 / W_M2_PER_MW_CM2:g} mW/cm^2 "
                   f"(dose {dose} mJ/cm^2)")
    else:
        out.append(f"exposure:        {times} per field (--expose)")
    return out
