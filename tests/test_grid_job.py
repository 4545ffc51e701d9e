"""The stepper job: FEM doses and focus per field, exposure times, alignment marks; prog output."""

import re

import pytest

from maglevctl.grid import formats
from maglevctl.grid.fem import Exposure, Ramp, plan_exposures
from maglevctl.grid.job import as_job, make_job
from maglevctl.grid.layout import GridError, Site, plan_wafer
from maglevctl.grid.marks import Mark, MarkSpec

mm = 1e-3
MJCM2 = 10.0  # J/m^2 per mJ/cm^2
MWCM2 = 10.0  # W/m^2 per mW/cm^2


@pytest.fixture(scope="module")
def lay(stage):
    return plan_wafer(stage, 100 * mm, 10 * mm, die_m=4.95 * mm, die_scribe_m=0.1 * mm, partial="expose",
                      order="serpentine", wafer_offset_m=(1 * mm, -2 * mm))


def test_fem_dose_along_columns_focus_along_rows(stage, lay):
    job = make_job(lay, dose=Ramp(20 * MJCM2, 2 * MJCM2), focus=Ramp(-0.3e-6, 0.1e-6), irradiance_Wm2=400 * MWCM2,
                   stage=stage)
    col0 = min(s.col for s in lay.exposed)
    row0 = min(s.row for s in lay.exposed)
    for s in lay.exposed:
        e = job.exposure(s)
        dose = 20 + 2 * (s.col - col0)  # mJ/cm^2
        focus = -0.3 + 0.1 * (s.row - row0)  # um
        assert e.dose_Jm2 / MJCM2 == pytest.approx(dose)
        assert e.focus_m * 1e6 == pytest.approx(focus, abs=1e-9)
        assert e.expose_s == pytest.approx(dose / 400)  # (mJ/cm^2) / (mW/cm^2) = s
        assert (e.fem_col, e.fem_row) == (s.col - col0, s.row - row0)
    # the row through focus 0 is exactly 0, not 5e-23 m
    assert any(job.exposure(s).focus_m == 0.0 for s in lay.exposed)


def test_exposure_without_fem(stage, lay):
    job = as_job(lay)
    assert {job.exposure(s) for s in lay.exposed} == {Exposure(None, 0.0, 0.05)}
    job = make_job(lay, expose_s=0.2, irradiance_Wm2=300 * MWCM2)  # a dose: irradiance x time
    assert {round(job.exposure(s).dose_Jm2 / MJCM2, 9) for s in lay.exposed} == {60.0}


@pytest.mark.parametrize("kw, needle", [
    ({"dose": Ramp(20 * MJCM2, -5 * MJCM2)}, r"the FEM dose is 0 mJ/cm\^2 in column 4"),
    ({"irradiance_Wm2": 0.0}, "irradiance must be positive"),
    ({"expose_s": 0.0}, "exposure time must be a positive time"),
    ({"focus": Ramp(float("nan"), 0.0)}, "the focus ramp must be finite"),
])
def test_bad_exposures(lay, kw, needle):
    with pytest.raises(GridError, match=needle):
        make_job(lay, **kw)


def test_focus_must_stay_in_the_vertical_travel(stage, lay):
    # home z is 50 um, travel 0..100 um: a -60 um focus is below the range
    with pytest.raises(GridError, match=r"focus -60 um at col -?\d+ row -?\d+ puts z at -10 um, outside"):
        make_job(lay, focus=Ramp(-60e-6, 1e-6), stage=stage)


def test_plan_exposures_on_bare_cells():
    cells = [Site(c, r, 0.0, 0.0) for c in (3, 4, 5) for r in (-1, 0)]
    ex = plan_exposures(cells, 0.1, Ramp(100.0, 50.0), None, None)
    assert {k: e.dose_Jm2 for k, e in ex.items()} == {(c, r): 100.0 + 50.0 * (c - 3) for c in (3, 4, 5) for r in (-1, 0)}
    assert all(e.expose_s == 0.1 and e.fem_row is None for e in ex.values())


def test_marks_are_placed_on_their_fields(lay):
    spec = MarkSpec((Mark("L", -4.9 * mm, 0.0), Mark("R", 4.9 * mm, 1 * mm)), "all")
    job = make_job(lay, marks=spec)
    assert len(job.marks) == 2 * len(lay.exposed)
    at = {(s.col, s.row): s for s in lay.exposed}
    for m in job.marks:
        s = at[(m.col, m.row)]
        d = {"L": (-4.9 * mm, 0.0), "R": (4.9 * mm, 1 * mm)}[m.name]
        assert (m.x_m, m.y_m) == pytest.approx((s.x_m + d[0], s.y_m + d[1]), abs=1e-12)


def test_global_marks_sit_on_the_four_outermost_fields(lay):
    job = make_job(lay, marks=MarkSpec((Mark("P", 0.0, 0.0),), "global"))
    full = [s for s in lay.exposed if not s.partial]
    # independently: the row and column of complete fields whose centres lie nearest the wafer centre
    wx, wy = lay.wafer_offset_m
    row = min(full, key=lambda s: abs(s.y_m - wy)).row
    col = min(full, key=lambda s: abs(s.x_m - wx)).col
    on_row = [s.col for s in full if s.row == row]
    on_col = [s.row for s in full if s.col == col]
    want = {(min(on_row), row), (max(on_row), row), (col, min(on_col)), (col, max(on_col))}
    assert {(m.col, m.row) for m in job.marks} == want and len(job.marks) == 4


@pytest.mark.parametrize("spec, needle", [
    (MarkSpec((Mark("A", 5.1 * mm, 0.0),)), r"mark A at 5.1, 0 mm from the field centre lies outside the 10 x 10 mm"),
    (MarkSpec((Mark("A", 0.0, 0.0),), ((40, 40),)), "the mark field col 40 row 40 is not exposed"),
    (MarkSpec((Mark("A", 0.0, 0.0), Mark("A", 1 * mm, 0.0))), "mark name 'A' is given twice"),
    (MarkSpec((Mark("1x", 0.0, 0.0),)), "mark name '1x': use a letter"),
    (MarkSpec((Mark("A", 0.0, 0.0),), "some"), "mark fields must be one of all, global"),
])
def test_bad_marks(lay, spec, needle):
    with pytest.raises(GridError, match=needle):
        make_job(lay, marks=spec)


def test_prog_lines_carry_expose_focus_and_dose(stage, lay):
    job = make_job(lay, dose=Ramp(20 * MJCM2, 2 * MJCM2), focus=Ramp(-0.3e-6, 0.1e-6), irradiance_Wm2=400 * MWCM2)
    text = formats.to_prog(job)
    pat = re.compile(r"^site x=(-?\d+\.\d{6})mm y=(-?\d+\.\d{6})mm expose=([\d.]+)ms focus=(-?[\d.e-]+)um "
                     r"dose=([\d.]+)mJ/cm\^2   # (\d+): col (-?\d+) row (-?\d+)", re.M)
    lines = pat.findall(text)
    assert len(lines) == len(lay.sites) == text.count("\nsite ")
    for (x, y, t, f, d, i, c, r), s in zip(lines, lay.sites):
        e = job.exposure(s)
        assert (float(x), float(y)) == pytest.approx((s.x_m / mm, s.y_m / mm), abs=1e-6)
        assert float(t) == pytest.approx(e.expose_s * 1e3) and float(d) == pytest.approx(e.dose_Jm2 / MJCM2)
        assert float(f) == pytest.approx(e.focus_m * 1e6, abs=1e-9) and (int(c), int(r)) == (s.col, s.row)
    assert "# focus-energy matrix: dose 20 + 2 mJ/cm^2 per column, focus -0.3 + 0.1 um per row" in text
    assert ", partial field, " in text  # the exposed partial fields say so, with their dies


def test_prog_default_is_exposure_and_dwell_is_the_alternative(lay):
    assert all(" expose=50ms   #" in ln for ln in formats.to_prog(lay).splitlines() if ln.startswith("site "))
    assert all(" dwell=800ms   #" in ln for ln in formats.to_prog(lay, dwell_s=0.8).splitlines() if ln.startswith("site "))
    with pytest.raises(GridError, match="a fixed dwell has no exposure"):
        formats.to_prog(make_job(lay, focus=Ramp(0.0, 1e-7)), dwell_s=0.8)
