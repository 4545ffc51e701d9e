"""ASML PAS 5500 text job (the input of ASML's Job Creator import), from a stepper job.

The form is the one the open-source ASML_JobCreator project writes (``exportlib.py``, with the
example jobs in ``tests/examplejob0*.txt``): ``START_SECTION NAME`` ... ``END_SECTION`` blocks of
``KEY value`` lines, the key indented 3 spaces and the value starting at column 50, strings
quoted, numbers with 6 decimals, cell indices as quoted integers. All lengths in mm at wafer
scale, energies in mJ/cm^2, focus in um. What maglevctl writes:

* ``GENERAL``: wafer diameter and notch, ``CELL_SIZE`` = the field step (the field plus its
  scribe: one cell per field, so cells tile the wafer as the fields do), the edge exclusion as
  ``ROUND_EDGE_CLEARANCE``, ``FLAT_EDGE_CLEARANCE`` and ``EDGE_EXCLUSION``, ``NUMBER_DIES`` per
  cell, ``MIN_NUMBER_DIES`` (all dies with ``--partial skip``; 1 with ``expose``: ASML's form of
  the partial-field policy), ``MATRIX_SHIFT`` = the centre of cell (0, 0).
* ``ALIGNMENT_MARK``: one per printed mark, ``MARK_LOCATION`` its wafer position; the mark is
  part of the field image, so its ``IMAGE_ID`` is the field's.
* ``IMAGE_DEFINITION``: the field image (``IMAGE_SIZE`` = the field); with a FEM one image per
  dose and focus pair, all of the same reticle image.
* ``IMAGE_DISTRIBUTION``: one per exposed cell (every field the policy exposes, in exposure
  order, then those outside this stage's travel: the stepper has its own), ``CELL_SELECTION``
  its column and row.
* ``LAYER_DEFINITION`` and ``PROCESS_DATA``: one layer; ``IMAGE_ORDER_OPTIMISATION "N"`` so the
  stepper keeps maglevctl's order.
* ``RETICLE_DATA``: per image, ``ENERGY_ACTUAL`` (the dose; ASML_JobCreator's default
  20 mJ/cm^2 when the job states none) and ``FOCUS_ACTUAL`` (the focus offset).

ASML_JobCreator writes many more PROCESS_DATA and RETICLE_DATA keys with machine defaults
(alignment strategy, lens heating, illumination); they are left out here, to be taken from
the machine's defaults or added at import.
"""

from __future__ import annotations

from maglevctl.grid.fem import J_M2_PER_MJ_CM2
from maglevctl.grid.formats import header_lines
from maglevctl.grid.job import StepperJob, as_job
from maglevctl.grid.layout import WaferLayout

DEFAULT_ENERGY_MJCM2 = 20.0  # ASML_JobCreator Defaults.py: ReticleData_ENERGY_ACTUAL
LAYER_ID = "LAYER1"
FIELD_IMAGE = "FIELD"
RETICLE_ID = "MAGLEVCTL"
_KEY_COLUMN = 50  # the value starts here (ASML_JobCreator's col1)


def _value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        raise TypeError("no booleans in a job file")
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.6f}"
    if isinstance(v, tuple) and v and isinstance(v[0], str):
        return " ".join(f'"{x}"' for x in v)
    return " ".join(_value(x) for x in v)


def _section(name: str, items: list[tuple[str, object]]) -> str:
    lines = [f"START_SECTION {name}"]
    for key, v in items:
        head = "   " + key
        lines.append(head + " " * max(1, _KEY_COLUMN - len(head)) + _value(v))
    lines.append("END_SECTION")
    return "\n".join(lines) + "\n\n"


def _images(job: StepperJob) -> dict[str, tuple[float, float, list]]:
    """image id -> (energy mJ/cm^2, focus um, exposed fields), in the order of first use."""
    out: dict[str, tuple[float, float, list]] = {}
    for s in job.layout.exposed:
        e = job.exposure(s)
        energy = DEFAULT_ENERGY_MJCM2 if e.dose_Jm2 is None else e.dose_Jm2 / J_M2_PER_MJ_CM2
        focus = e.focus_m * 1e6
        name = FIELD_IMAGE if not job.fem else f"F{e.fem_col or 0:02d}_{e.fem_row or 0:02d}"
        out.setdefault(name, (energy, focus, []))[2].append(s)
    return out


def to_asml(layout: WaferLayout | StepperJob) -> str:
    job = as_job(layout)
    lay = job.layout
    w, h = (v * 1e3 for v in lay.field_m)
    wx, wy = lay.wafer_offset_m
    comment = header_lines(job)[:3]
    comment += [""] * (3 - len(comment))
    general = [("COMMENT", comment[0]), ("", comment[1]), ("", comment[2]),
               ("MACHINE_TYPE", "PAS5500/300"), ("RETICLE_SIZE", 6),
               ("WFR_DIAMETER", lay.wafer.diameter_m * 1e3), ("WFR_NOTCH", "Y" if lay.wafer.notch else "N"),
               ("CELL_SIZE", (lay.pitch_m[0] * 1e3, lay.pitch_m[1] * 1e3)),
               ("ROUND_EDGE_CLEARANCE", lay.wafer.edge_m * 1e3), ("FLAT_EDGE_CLEARANCE", lay.wafer.edge_m * 1e3),
               ("EDGE_EXCLUSION", lay.wafer.edge_m * 1e3), ("COVER_MODE", "W"),
               ("NUMBER_DIES", (lay.dies.nx, lay.dies.ny)),
               ("MIN_NUMBER_DIES", 1 if lay.partial_policy == "expose" else lay.dies.per_field),
               ("PLACEMENT_MODE", "O"), ("MATRIX_SHIFT", (lay.offset_m[0] * 1e3, lay.offset_m[1] * 1e3)),
               ("PREALIGN_METHOD", "STANDARD"), ("WAFER_ROTATION", 0.0), ("MATCHING_SET_ID", "DEFAULT")]
    out = ["\n\n", _section("GENERAL", general)]
    images = _images(job)
    for k, m in enumerate(job.marks):
        mark_image = FIELD_IMAGE if not job.fem else next(i for i, (_, _, f) in images.items()
                                                           if any((s.col, s.row) == (m.col, m.row) for s in f))
        out.append(_section("ALIGNMENT_MARK", [
            ("MARK_ID", f"{m.name}_{k + 1}"), ("IMAGE_ID", mark_image), ("MARK_EDGE_CLEARANCE", "L"),
            ("WAFER_SIDE", "A"), ("MARK_LOCATION", ((m.x_m - wx) * 1e3, (m.y_m - wy) * 1e3))]))
    for name in images:
        out.append(_section("IMAGE_DEFINITION", [
            ("IMAGE_ID", name), ("RETICLE_ID", RETICLE_ID), ("IMAGE_SIZE", (w, h)), ("IMAGE_SHIFT", (0.0, 0.0)),
            ("MASK_SIZE", (w, h)), ("MASK_SHIFT", (0.0, 0.0)), ("VARIANT_ID", "")]))
    for name, (_, _, fields) in images.items():
        for s in fields:
            out.append(_section("IMAGE_DISTRIBUTION", [
                ("IMAGE_ID", name), ("CELL_SELECTION", (str(s.col), str(s.row))), ("DISTRIBUTION_ACTION", "I"),
                ("OPTIMIZE_ROUTE", "N"), ("IMAGE_CELL_SHIFT", (0.0, 0.0))]))
    out.append(_section("LAYER_DEFINITION", [("LAYER_NO", 0), ("LAYER_ID", LAYER_ID), ("WAFER_SIDE", "A")]))
    out.append(_section("PROCESS_DATA", [
        ("LAYER_ID", LAYER_ID), ("LENS_REDUCTION", 4), ("CALIBRATION", "N"), ("OPTICAL_PREALIGNMENT", "N"),
        ("GLBL_WFR_ALIGNMENT", "N"), ("LAYER_SHIFT", (0.0, 0.0)), ("IMAGE_ORDER_OPTIMISATION", "N"),
        ("FOCUS_EDGE_CLEARANCE", lay.wafer.edge_m * 1e3)]))
    for name, (energy, focus, _) in images.items():
        out.append(_section("RETICLE_DATA", [
            ("LAYER_ID", LAYER_ID), ("IMAGE_ID", name), ("IMAGE_USAGE", "Y"), ("RETICLE_ID", RETICLE_ID),
            ("IMAGE_SIZE", (w, h)), ("IMAGE_SHIFT", (0.0, 0.0)), ("MASK_SIZE", (w, h)), ("MASK_SHIFT", (0.0, 0.0)),
            ("ENERGY_ACTUAL", float(energy)), ("FOCUS_ACTUAL", float(focus)), ("FOCUS_TILT", (0.0, 0.0)),
            ("IMAGE_EXPOSURE_ORDER", 0)]))
    return "".join(out)
