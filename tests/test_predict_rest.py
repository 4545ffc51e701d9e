"""The prediction folds a loop at rest instead of running it (issue 11: a cost that follows the
statements): with and without the folding it gives the same sites, extremes, excursions and
currents, and the weighted site pass folds n equal rows as the n rows themselves would."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maglevctl.check.predict import REST_EPS, predict
from maglevctl.pipeline import build
from maglevctl.plan.exposure import Exposure
from maglevctl.run.sites import SiteTracker
from maglevctl.stage import load_stage

PROGRAMS = {
    # long dwells after each site's move: most of each dwell is at rest
    "dwell_sites": "grid cols=3 rows=2 pitch=5mm origin=(-5mm,-5mm) order=serpentine dwell=6s\n",
    # expose= sites, whose waits come before their plan samples, and a long dwell after them
    "expose_sites": "grid cols=2 rows=2 pitch=8mm expose=50ms settle=50nm\ndwell 5s\nmove x=1mm\n",
    # an overshoot past the soft range at the start of a long dwell (run would fault there)
    "excursion": "move x=59.99mm\ndwell 5s\nmove x=0mm\ndwell 5s\n",
    # z and a tilt, so the vertical readings and the angular axes come to rest as well
    "vertical": "move z=80um theta=0.05mrad\ndwell 5s\nmove z=20um\ndwell 4s\n",
    # an in-position window far below the rest test's 1e-13: the rest test tightens below it
    "tiny_window": "move x=1mm\nsite x=2mm y=0mm dwell=5s settle=0.00001nm\nmove z=60um\n"
                   "site x=0mm y=0mm dwell=5s settle_z=0.00001nm\n",
}


def _same(a, b, tol):
    return all(abs(x - y) <= tol for x, y in zip(a, b))


@pytest.mark.slow
@pytest.mark.parametrize("ff", [False, True], ids=["feedback", "feedforward"])
@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_folding_the_rest_changes_nothing(tmp_path, name, ff):
    stage = load_stage()
    p = tmp_path / f"{name}.prog"
    p.write_text(PROGRAMS[name])
    sp = build(p, stage, lazy=True).stream
    fast = predict(stage, sp, feedforward=ff)
    full = predict(stage, sp, feedforward=ff, skip_rest=False)
    assert fast.simulated < 0.7 * full.simulated  # the folding did happen
    assert full.simulated == full.samples
    assert (fast.samples, fast.waited) == (full.samples, full.waited)
    assert len(fast.sites) == len(full.sites)
    for a, b in zip(fast.sites, full.sites):
        assert (a.index, a.status, a.move_s, a.settle_s, a.wait_s, a.expose_start_s, a.expose_s) == \
            (b.index, b.status, b.move_s, b.settle_s, b.wait_s, b.expose_start_s, b.expose_s)
        if b.ma is not None:
            assert _same(a.ma, b.ma, 1e-12) and _same(a.msd, b.msd, 1e-12), (a, b)
    for k, (lo, hi) in full.extremes.items():
        assert _same(fast.extremes[k], (lo, hi), 10 * REST_EPS), k
    assert [(x.quantity, x.side, x.stmt, x.sample) for x in fast.excursions] == \
        [(x.quantity, x.side, x.stmt, x.sample) for x in full.excursions]
    assert _same([x.value for x in fast.excursions], [x.value for x in full.excursions], 10 * REST_EPS)
    assert name != "excursion" or ff or full.excursions  # feedback only, the case holds what it is named for
    # (the peak's sample is not compared: at rest the current is the same, to rounding, for seconds)
    assert math.isclose(fast.current_peak[0], full.current_peak[0], rel_tol=1e-9)


def test_a_stream_whose_acceleration_moves_in_a_dwell_is_not_folded(tmp_path):
    """A stream is its own columns: a still pose with a nonzero acc (the feedforward reads it)
    is not at rest. From a hand-edited stream, the case that found it in review."""
    from dataclasses import replace

    stage = load_stage()
    p = tmp_path / "edge.prog"
    p.write_text("limits x.vel=2mm/s x.acc=0.05m/s^2\nmove x=59.99mm\ndwell 6s\n")
    sp = build(p, stage).setpoints
    acc = sp.acc.copy()
    k = len(sp) - 15_000
    acc[k:k + 500, 0] = 0.3
    sp = replace(sp, acc=acc)
    fast = predict(stage, sp, feedforward=True)
    full = predict(stage, sp, feedforward=True, skip_rest=False)
    assert full.extremes["x"][1] > 60.01e-3  # the kick carries the pose past the soft range
    assert fast.extremes["x"] == pytest.approx(full.extremes["x"], abs=1e-12)
    assert [(x.quantity, x.side, x.stmt) for x in fast.excursions] == [(x.quantity, x.side, x.stmt) for x in full.excursions]


def _exposure(site, sample, n_expose, fixed, hold):
    inf = (math.inf,) * 6
    return Exposure(site=site, stmt=0, sample=sample, n_expose=n_expose, fixed=fixed, n_hold=hold,
                    n_timeout=n_expose, window_xy_m=50e-9, window_z_m=math.inf, spec_ma=inf, spec_msd=inf,
                    dose_Jm2=math.nan, focus_m=0.0, x_m=0.0, y_m=0.0)


@settings(max_examples=80, deadline=None)
@given(pre=st.integers(0, 15), n=st.integers(1, 60), x=st.integers(0, 80), n_exp=st.integers(1, 40),
       hold=st.integers(1, 12), fixed=st.booleans(), pre_inside=st.booleans(), inside=st.booleans(),
       err=st.floats(-40e-9, 40e-9))
def test_a_weighted_row_folds_like_its_rows(pre, n, x, n_exp, hold, fixed, pre_inside, inside, err):
    """add_still(n) against add of the same n rows. Plan samples [0, pre) come first, one by
    one (an in-position count may be running), then the stretch [pre, pre + n); the exposure
    starts at sample x, so the stretch may cross the move, the exposure and what follows."""
    e = _exposure(0, x % (pre + n), n_exp, fixed, hold)
    ref = np.array([1e-3, 2e-3, 5e-5, 0.0, 0.0, 0.0])
    pre_err = np.zeros((1, 6))
    pre_err[0, 0] = 10e-9 if pre_inside else 1e-6
    e_row = np.zeros(6)
    e_row[0] = err if inside else 1e-6
    one = np.zeros(1, np.int32)
    results = []
    for weighted in (False, True):
        t = SiteTracker((e,), 50e-9, 2e-4, 1)
        for k in range(pre):
            t.add(one, one, ref[None], pre_err, pre_err, k, k)
        if weighted:
            t.add_still(0, 0, ref, e_row, n, pre, pre)
        else:
            rows = np.repeat(e_row[None], n, axis=0)
            t.add(np.zeros(n, np.int32), np.zeros(n, np.int32), np.repeat(ref[None], n, axis=0), rows, rows, pre,
                  pre)
        t.close()
        results.append(t.sites)
    (a,), (b,) = results
    assert (a.status, a.move_s, a.settle_s, a.wait_s, a.expose_start_s, a.expose_s) == \
        (b.status, b.move_s, b.settle_s, b.wait_s, b.expose_start_s, b.expose_s)
    if b.ma is not None:
        assert _same(a.ma, b.ma, 1e-18) and _same(a.msd, b.msd, 1e-15), (a, b)
