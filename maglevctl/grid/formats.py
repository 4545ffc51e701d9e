"""Text outputs of a :class:`~maglevctl.grid.layout.WaferLayout`: csv, json and prog.

Positions are stage coordinates in mm with 6 decimals (1 nm). Sites are listed in exposure
order; sites outside the stage travel are in no order: csv leaves them out, json lists them
apart (``unreachable_sites``). ``prog`` is a motion program in the maglevctl language: one
``site`` statement per site; it refuses a layout with unreachable sites.
"""

from __future__ import annotations

import csv
import io
import json

from maglevctl.grid.layout import GridError, WaferLayout, unreachable_message

CSV_COLUMNS = ("col", "row", "x_mm", "y_mm")

DEFAULT_DWELL_S = 0.8
"""Default dwell per site in ``prog`` output (s): long enough for the paper loop to settle.

Measured with ``maglevctl run`` (built-in stage, feedback only, noise on, the default
+-50 nm window). The settle time after a move grows with the move and saturates once the
move reaches the planar speed limit:

* ``maglevctl grid --wafer 50mm --field 10mm --format prog --dwell 2s -o g.prog`` then
  ``maglevctl run g.prog --seed 0|1``: 9 sites settle in 0.61-0.65 s;
* ``maglevctl grid --wafer 100mm --field 10mm --format prog -o g100.prog`` (this default)
  then ``maglevctl run g100.prog --seed 0|1|2``: all 54 sites settle with each seed, in
  0.61-0.67 s (worst 668 ms);
* single x steps of 1, 2, 5 mm settle in 0.53, 0.56-0.59, 0.62-0.63 s (seeds 0, 1).

0.8 s leaves at least 130 ms (20 %) of each dwell settled for the exposure. The former 20 ms
default never settled. With ``run --feedforward`` the 9 sites above settle in 0.18-0.28 s, so
a shorter ``--dwell`` suits that loop.
"""


def _mm(v_m: float) -> float:
    return round(v_m * 1e3, 6)


def to_csv(layout: WaferLayout) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for s in layout.sites:
        w.writerow((s.col, s.row, f"{s.x_m * 1e3:.6f}", f"{s.y_m * 1e3:.6f}"))
    return buf.getvalue()


def summary_dict(layout: WaferLayout) -> dict:
    """Everything the report and the json carry, in mm and s."""
    wf = layout.wafer
    return {
        "count": layout.count,
        "offset_mm": [_mm(layout.offset_m[0]), _mm(layout.offset_m[1])],
        "offset_mode": layout.offset_mode,
        "offset_counts": dict(layout.offset_counts),
        "dpw_estimate": round(layout.dpw_estimate, 3),
        "dpw_formula": "pi d^2/(4 S) - pi d/sqrt(2 S), d = diameter - 2 edge, S = pitch_x * pitch_y",
        "order": layout.order,
        "move_time_s": round(layout.move_time_s, 6),
        "move_times_s": {k: round(v, 6) for k, v in layout.move_times_s.items()},
        "unreachable": len(layout.unreachable),  # complete fields outside the travel: not in "sites"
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
    }


def to_json(layout: WaferLayout) -> str:
    d = summary_dict(layout)
    d["sites"] = [{"col": s.col, "row": s.row, "x_mm": _mm(s.x_m), "y_mm": _mm(s.y_m)} for s in layout.sites]
    d["unreachable_sites"] = [{"col": s.col, "row": s.row, "x_mm": _mm(s.x_m), "y_mm": _mm(s.y_m)}
                              for s in layout.unreachable]
    return json.dumps(d, indent=1) + "\n"


def to_prog(layout: WaferLayout, dwell_s: float = DEFAULT_DWELL_S) -> str:
    """A motion program visiting every site in order: one ``site`` statement per site.

    ``site x= y= dwell=`` moves there and dwells, and `maglevctl run` reports each one
    (move time, settle, MA/MSD).

    Raises GridError when a site lies outside the stage travel: such a program cannot run.
    """
    if layout.unreachable:
        raise GridError(unreachable_message(layout))
    wf = layout.wafer
    shape = f"{wf.flat_m * 1e3:g} mm flat" if wf.flat_m else ("notch" if wf.notch else "no flat")
    lines = [
        f"# maglevctl grid: {wf.diameter_m * 1e3:g} mm wafer ({shape}), edge {wf.edge_m * 1e3:g} mm",
        f"# field {layout.field_m[0] * 1e3:g} x {layout.field_m[1] * 1e3:g} mm, scribe {layout.scribe_m * 1e3:g} mm,"
        f" grid offset {layout.offset_m[0] * 1e3:.6g}, {layout.offset_m[1] * 1e3:.6g} mm ({layout.offset_mode})",
        f"# {layout.count} complete fields, order {layout.order}, move time {layout.move_time_s:.4f} s",
    ]
    dwell = f" dwell={dwell_s * 1e3:.12g}ms" if dwell_s > 0 else ""  # 0: visit without a dwell
    for i, s in enumerate(layout.sites):
        lines.append(f"site x={s.x_m * 1e3:.6f}mm y={s.y_m * 1e3:.6f}mm{dwell}   # {i}: col {s.col} row {s.row}")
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
