"""The wafer map: dies by bin, partial fields, marks and FEM values, fields as one collection each."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from maglevctl.grid.bins import die_codes  # noqa: E402
from maglevctl.grid.fem import Ramp  # noqa: E402
from maglevctl.grid.job import make_job  # noqa: E402
from maglevctl.grid.layout import plan_wafer  # noqa: E402
from maglevctl.grid.marks import Mark, MarkSpec  # noqa: E402
from maglevctl.grid.plot import DIES_GID, FIELDS_GID, MARKS_GID, layout_figure, plot_layout  # noqa: E402

mm = 1e-3


@pytest.fixture()
def figure():
    figs = []
    yield lambda job: figs.append(layout_figure(job)) or figs[-1]
    for f in figs:
        plt.close(f)


def _by_gid(ax, gid):
    return [a for a in ax.collections + ax.lines if (a.get_gid() or "") == gid]


@pytest.mark.slow
def test_dies_partial_fields_and_marks_are_drawn(stage, figure):
    lay = plan_wafer(stage, 100 * mm, 10 * mm, die_m=4.95 * mm, die_scribe_m=0.1 * mm, partial="expose")
    job = make_job(lay, marks=MarkSpec((Mark("L", -4.9 * mm, 0.0), Mark("R", 4.9 * mm, 0.0)), "global"))
    ax = figure(job).axes[0]
    (dies,) = _by_gid(ax, DIES_GID)
    codes = die_codes(lay).codes
    assert len(dies.get_paths()) == len(codes)  # every die touching the wafer, one polygon each
    edge = sum(1 for v in codes.values() if v == 2)
    assert edge > 0 and sum(fc[3] > 0 for fc in dies.get_facecolors()) == edge  # only edge dies are filled
    (exposed,) = _by_gid(ax, f"{FIELDS_GID}:partial_exposed")
    assert len(exposed.get_paths()) == len(lay.exposed_partial) > 0
    (skipped,) = _by_gid(ax, f"{FIELDS_GID}:partial_skipped")
    assert len(skipped.get_paths()) == len(lay.partial) - len(lay.exposed_partial)
    (marks,) = _by_gid(ax, MARKS_GID)
    got = sorted(zip(marks.get_xdata(), marks.get_ydata()))
    assert np.allclose(got, sorted((m.x_m / mm, m.y_m / mm) for m in job.marks))


@pytest.mark.slow
def test_fem_values_are_written_per_column_and_row(stage, figure):
    lay = plan_wafer(stage, 100 * mm, 10 * mm)
    job = make_job(lay, dose=Ramp(200.0, 20.0), focus=Ramp(-0.3e-6, 0.1e-6))
    fig = figure(job)
    texts = {t.get_text() for t in fig.axes[0].texts}
    cols = sorted({s.col for s in lay.exposed})
    rows = sorted({s.row for s in lay.exposed})
    assert {f"{20 + 2 * k:g}" for k in range(len(cols))} <= texts  # dose (mJ/cm^2) of each column
    assert {f"{round(-0.3 + 0.1 * k, 9):+g}" for k in range(len(rows))} <= texts  # focus (um) of each row
    assert len(fig.axes) == 2  # the colour bar


@pytest.mark.slow
def test_many_fields_draw_as_a_few_collections(stage, figure, tmp_path):
    lay = plan_wafer(stage, 200 * mm, 1 * mm, order="raster")
    assert len(lay.exposed) > 20_000
    ax = figure(lay).axes[0]
    polys = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(polys) <= 4 and sum(len(c.get_paths()) for c in polys) == len(lay.exposed) + len(lay.partial)
    plot_layout(lay, tmp_path / "big.png", dpi=60)
    assert (tmp_path / "big.png").read_bytes()[:4] == b"\x89PNG"
