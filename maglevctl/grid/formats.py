"""Text outputs of a stepper job (:class:`~maglevctl.grid.job.StepperJob`, or a bare
:class:`~maglevctl.grid.layout.WaferLayout` for the default job): csv, json and prog.

Positions are stage coordinates in mm with 6 decimals (1 nm). Sites (the exposed fields the
stage reaches) are listed in exposure order; exposed fields outside the stage travel are in no
order: csv and prog leave them out (prog refuses the layout), json lists them apart
(``unreachable_sites``).

* ``csv`` lists the sites (``list_="fields"``, the ``sites`` statement reads it), the complete
  dies on them (``"dies"``) or the printed alignment marks (``"marks"``).
* ``json`` carries everything: counts, dies, partial fields with their dies, exposures, marks.
* ``prog`` is a motion program: one ``site`` statement per site, with exposure semantics
  (``expose=`` the shutter time, and with a FEM ``focus=`` and ``dose=``) or, with
  ``dwell_s``, the fixed dwell of before.
"""

from __future__ import annotations

import csv
import io
import json

from maglevctl.grid.fem import J_M2_PER_MJ_CM2, W_M2_PER_MW_CM2
from maglevctl.grid.job import StepperJob, as_job
from maglevctl.grid.layout import GridError, Site, WaferLayout, unreachable_message

CSV_COLUMNS = ("col", "row", "x_mm", "y_mm")
LISTS = ("fields", "dies", "marks")

DEFAULT_DWELL_S = 0.8
"""A fixed dwell per site that the paper loop settles in (s), for ``--dwell`` (prog output writes
exposure semantics by default: ``expose=``, which waits for the stage to be in position first).

Measured with ``maglevctl run`` (built-in stage, feedback only, noise on, the default
+-50 nm window). The settle time after a move grows with the move and saturates once the
move reaches the planar speed limit:

* ``maglevctl grid --wafer 50mm --field 10mm --format prog --dwell 2s -o g.prog`` then
  ``maglevctl run g.prog --seed 0|1``: 9 sites settle in 0.61-0.65 s;
* ``maglevctl grid --wafer 100mm --field 10mm --format prog --dwell 800ms -o g100.prog``
  then ``maglevctl run g100.prog --seed 0|1|2``: all 54 sites settle with each seed, in
  0.61-0.67 s (worst 668 ms);
* single x steps of 1, 2, 5 mm settle in 0.53, 0.56-0.59, 0.62-0.63 s (seeds 0, 1).

0.8 s leaves at least 130 ms (20 %) of each dwell settled for the exposure. The 20 ms dwell of
the first versions never settled. With ``run --feedforward`` the 9 sites above settle in 0.18-0.28 s, so
a shorter ``--dwell`` suits that loop.
"""


def _mm(v_m: float) -> float:
    return round(v_m * 1e3, 6)


def _xy(x_m: float, y_m: float) -> tuple[str, str]:
    return f"{x_m * 1e3:.6f}", f"{y_m * 1e3:.6f}"


def _mJcm2(d_Jm2: float | None) -> float | None:
    return None if d_Jm2 is None else round(d_Jm2 / J_M2_PER_MJ_CM2, 9)


def die_sites(job: StepperJob) -> list[tuple[Site, int, int, float, float]]:
    """(field, die i, die j, x_m, y_m) of every complete die on the reachable sites, in exposure
    order and, within a field, from the top row of dies down, left to right."""
    from maglevctl.grid.dies import die_mask

    lay = job.layout
    if not lay.sites:
        return []
    wx, wy = lay.wafer_offset_m
    ok = die_mask(lay.wafer, [s.x_m - wx for s in lay.sites], [s.y_m - wy for s in lay.sites], lay.dies)
    off = lay.dies.offsets_m
    order = sorted(range(len(off)), key=lambda k: (-lay.dies.index[k][1], lay.dies.index[k][0]))
    out = []
    for s, row in zip(lay.sites, ok):
        for k in order:
            if row[k]:
                i, j = lay.dies.index[k]
                out.append((s, i, j, s.x_m + off[k, 0], s.y_m + off[k, 1]))
    return out


def to_csv(layout: WaferLayout | StepperJob, list_: str = "fields") -> str:
    """The sites (``"fields"``), the complete dies on them (``"dies"``) or the printed marks
    (``"marks"``) as csv; every list has ``x_mm, y_mm`` so ``sites`` can visit it."""
    job = as_job(layout)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if list_ == "dies":
        w.writerow(("col", "row", "die_i", "die_j", "x_mm", "y_mm"))
        for s, i, j, x, y in die_sites(job):
            w.writerow((s.col, s.row, i, j, *_xy(x, y)))
        return buf.getvalue()
    if list_ == "marks":
        w.writerow(("mark", "col", "row", "x_mm", "y_mm"))
        reach = {(s.col, s.row) for s in job.layout.sites}
        for m in job.marks:
            if (m.col, m.row) in reach:
                w.writerow((m.name, m.col, m.row, *_xy(m.x_m, m.y_m)))
        return buf.getvalue()
    if list_ != "fields":
        raise GridError(f"list must be one of {', '.join(LISTS)}, got {list_!r}")
    extra = ["partial", "dies"] + (["marks"] if job.mark_spec else [])
    exposure = job.fem or job.states_dose
    if exposure:
        extra += ["dose_mJcm2", "focus_um", "expose_ms"]
    w.writerow(CSV_COLUMNS + tuple(extra))
    for s in job.layout.sites:
        row = [s.col, s.row, *_xy(s.x_m, s.y_m), int(s.partial), s.dies]
        if job.mark_spec:
            row.append(len(job.marks_of(s)))
        if exposure:
            e = job.exposure(s)
            row += ["" if e.dose_Jm2 is None else f"{e.dose_Jm2 / J_M2_PER_MJ_CM2:.9g}", f"{e.focus_m * 1e6:.9g}",
                    f"{e.expose_s * 1e3:.9g}"]
        w.writerow(row)
    return buf.getvalue()


def summary_dict(layout: WaferLayout | StepperJob) -> dict:
    """Everything the report and the json carry, in mm and s (focus in m, dose in mJ/cm^2)."""
    job = as_job(layout)
    layout = job.layout
    wf = layout.wafer
    dies = layout.dies
    return {
        "count": layout.count,
        "exposed": len(layout.exposed),
        "exposed_partial": len(layout.exposed_partial),
        "partial_policy": layout.partial_policy,
        "die_count": layout.die_count,
        "dies_per_field": dies.per_field,
        "dies_xy": [dies.nx, dies.ny],
        "die_mm": None if dies.is_field else [_mm(dies.die_m[0]), _mm(dies.die_m[1])],
        "die_scribe_mm": _mm(dies.scribe_m),
        "offset_mm": [_mm(layout.offset_m[0]), _mm(layout.offset_m[1])],
        "offset_mode": layout.offset_mode,
        "offset_metric": layout.offset_metric,
        "offset_steps": layout.offset_steps,
        "offset_counts": dict(layout.offset_counts),
        "dpw_estimate": round(layout.dpw_estimate, 3),
        "dpw_formula": "pi d^2/(4 S) - pi d/sqrt(2 S), d = diameter - 2 edge, S = pitch_x * pitch_y"
                       + ("" if dies.is_field else " of the die (die + die scribe)"),
        "order": layout.order,
        "move_time_s": round(layout.move_time_s, 6),
        "move_times_s": {k: round(v, 6) for k, v in layout.move_times_s.items()},
        "unreachable": len(layout.unreachable),  # exposed fields outside the travel: not in "sites"
        "reachable": len(layout.sites),
        "partial": len(layout.partial),
        "wafer": {
            "diameter_mm": _mm(wf.diameter_m),
            "edge_mm": _mm(wf.edge_m),
            "flat_mm": None if wf.flat_m is None else _mm(wf.flat_m),
            "notch": wf.notch,
        },
        "field_mm": [_mm(layout.field_m[0]), _mm(layout.field_m[1])],
        "scribe_mm": _mm(layout.scribe_m),
        "pitch_mm": [_mm(layout.pitch_m[0]), _mm(layout.pitch_m[1])],
        "wafer_offset_mm": [_mm(layout.wafer_offset_m[0]), _mm(layout.wafer_offset_m[1])],
        "expose_s": job.expose_s,
        "irradiance_mWcm2": None if job.irradiance_Wm2 is None else job.irradiance_Wm2 / W_M2_PER_MW_CM2,
        "fem": None if not job.fem else {
            "dose_start_mJcm2": _mJcm2(job.dose.start) if job.dose else None,
            "dose_step_mJcm2": _mJcm2(job.dose.step) if job.dose else None,
            "focus_start_m": job.focus.start if job.focus else None,
            "focus_step_m": job.focus.step if job.focus else None,
            "columns": 1 + max((e.fem_col or 0) for e in job.exposures.values()),
            "rows": 1 + max((e.fem_row or 0) for e in job.exposures.values()),
        },
        "marks": [] if not job.mark_spec else [{"name": m.name, "dx_mm": _mm(m.dx_m), "dy_mm": _mm(m.dy_m)}
                                              for m in job.mark_spec.marks],
        "mark_fields": None if not job.mark_spec else (
            job.mark_spec.fields if isinstance(job.mark_spec.fields, str) else [list(c) for c in job.mark_spec.fields]),
    }


def _site_dict(job: StepperJob, s: Site) -> dict:
    e = job.exposure(s)
    return {"col": s.col, "row": s.row, "x_mm": _mm(s.x_m), "y_mm": _mm(s.y_m), "partial": s.partial,
            "dies": s.dies, "expose_s": e.expose_s, "dose_mJcm2": _mJcm2(e.dose_Jm2), "focus_m": e.focus_m,
            "marks": [m.name for m in job.marks_of(s)]}


def to_json(layout: WaferLayout | StepperJob) -> str:
    job = as_job(layout)
    lay = job.layout
    d = summary_dict(job)
    d["sites"] = [_site_dict(job, s) for s in lay.sites]
    d["unreachable_sites"] = [_site_dict(job, s) for s in lay.unreachable]
    exposed = {(s.col, s.row) for s in lay.exposed}
    d["partial_sites"] = [{"col": s.col, "row": s.row, "x_mm": _mm(s.x_m), "y_mm": _mm(s.y_m), "dies": s.dies,
                           "exposed": (s.col, s.row) in exposed} for s in lay.partial]
    d["mark_sites"] = [{"name": m.name, "col": m.col, "row": m.row, "x_mm": _mm(m.x_m), "y_mm": _mm(m.y_m)}
                       for m in job.marks]
    return json.dumps(d, indent=2) + "\n"


def _site_args(job: StepperJob, s: Site) -> str:
    """The exposure arguments of one ``site`` line: ``expose=``, then ``focus=`` with a focus
    ramp and ``dose=`` when a dose is stated (the language of issue 9)."""
    e = job.exposure(s)
    out = f" expose={e.expose_s * 1e3:.12g}ms"
    if job.focus is not None:
        out += f" focus={e.focus_m * 1e6:.12g}um"
    if e.dose_Jm2 is not None:
        out += f" dose={e.dose_Jm2 / J_M2_PER_MJ_CM2:.12g}mJ/cm^2"
    return out


def header_lines(job: StepperJob) -> list[str]:
    """The job in words, for the head of prog output (and the COMMENT of other formats)."""
    lay = job.layout
    wf = lay.wafer
    shape = f"{wf.flat_m * 1e3:g} mm flat" if wf.flat_m else ("notch" if wf.notch else "no flat")
    lines = [
        f"maglevctl grid: {wf.diameter_m * 1e3:g} mm wafer ({shape}), edge {wf.edge_m * 1e3:g} mm",
        f"field {lay.field_m[0] * 1e3:g} x {lay.field_m[1] * 1e3:g} mm, scribe {lay.scribe_m * 1e3:g} mm,"
        f" grid offset {lay.offset_m[0] * 1e3:.6g}, {lay.offset_m[1] * 1e3:.6g} mm ({lay.offset_mode})",
    ]
    d = lay.dies
    if not d.is_field:
        lines.append(f"dies {d.nx} x {d.ny} per field ({d.die_m[0] * 1e3:g} x {d.die_m[1] * 1e3:g} mm, "
                     f"scribe {d.scribe_m * 1e3:g} mm); {lay.die_count} complete dies on the exposed fields")
    part = f", {len(lay.exposed_partial)} partial fields exposed" if lay.partial_policy == "expose" else ""
    lines.append(f"{lay.count} complete fields{part}, order {lay.order}, move time {lay.move_time_s:.4f} s")
    if job.fem:
        dose = (f"dose {job.dose.start / J_M2_PER_MJ_CM2:g} + {job.dose.step / J_M2_PER_MJ_CM2:g} mJ/cm^2 per column"
                if job.dose else "no dose ramp")
        focus = (f"focus {job.focus.start * 1e6:g} + {job.focus.step * 1e6:g} um per row" if job.focus
                 else "no focus ramp")
        lines.append(f"focus-energy matrix: {dose}, {focus}")
    if job.irradiance_Wm2 is not None:
        lines.append(f"irradiance {job.irradiance_Wm2 / W_M2_PER_MW_CM2:g} mW/cm^2: exposure time = dose / irradiance")
    if job.mark_spec:
        names = ", ".join(f"{m.name} ({m.dx_m * 1e3:g}, {m.dy_m * 1e3:g} mm)" for m in job.mark_spec.marks)
        lines.append(f"alignment marks {names} on {len({(m.col, m.row) for m in job.marks})} fields "
                     f"({job.mark_spec.fields if isinstance(job.mark_spec.fields, str) else 'given'})")
    return lines


def to_prog(layout: WaferLayout | StepperJob, dwell_s: float | None = None) -> str:
    """A motion program visiting every site in order: one ``site`` statement per site.

    Without ``dwell_s`` each site is an exposure: ``expose=`` (the stage waits until it is in
    position, then the shutter opens for that long), plus ``focus=`` and ``dose=`` from the job.
    With ``dwell_s`` each site dwells that long instead (0: visit without a dwell), as before
    exposure semantics; a job with a FEM or a dose has no fixed-dwell form.

    Raises GridError when a site lies outside the stage travel (such a program cannot run) or
    a dwell is asked for a job with a FEM or a dose.
    """
    job = as_job(layout)
    lay = job.layout
    if lay.unreachable:
        raise GridError(unreachable_message(lay))
    if dwell_s is not None and (job.fem or job.states_dose):
        raise GridError("a fixed dwell has no exposure, so it cannot carry a FEM dose or focus: "
                        "use the exposure time (--expose, or --irradiance with --fem-dose) instead of --dwell")
    lines = ["# " + t for t in header_lines(job)]
    if dwell_s is None:
        args = lambda s: _site_args(job, s)
    else:
        fixed = f" dwell={dwell_s * 1e3:.12g}ms" if dwell_s > 0 else ""  # 0: visit without a dwell
        args = lambda s: fixed
    for i, s in enumerate(lay.sites):
        note = f"   # {i}: col {s.col} row {s.row}"
        if s.partial:
            note += f", partial field, {s.dies} complete die{'s' if s.dies != 1 else ''}"
        marks = job.marks_of(s)
        if marks:
            note += ", marks " + " ".join(m.name for m in marks)
        lines.append(f"site x={s.x_m * 1e3:.6f}mm y={s.y_m * 1e3:.6f}mm{args(s)}{note}")
    return "\n".join(lines) + "\n"


def read_csv(text: str) -> list[tuple[int, int, float, float]]:
    """Parse :func:`to_csv` output back to (col, row, x_mm, y_mm); raises ValueError naming the line."""
    reader = csv.DictReader(io.StringIO(text))
    missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or ())]
    if missing:
        raise ValueError(f"line 1: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    out = []
    for rec in reader:
        try:
            out.append((int(rec["col"]), int(rec["row"]), float(rec["x_mm"]), float(rec["y_mm"])))
        except (TypeError, ValueError):
            raise ValueError(f"line {reader.line_num}: bad row {rec}") from None
    return out
