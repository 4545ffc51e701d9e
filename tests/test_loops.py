"""Loop figures against docs/model.md §Controllers' table and against independent computations."""

import math

import numpy as np
import pytest

from maglevctl.physics import controllers, loops

# docs/model.md §Controllers: (PM deg, crossover Hz, dominant upper pole or None)
MODEL_MD = {
    "z": (48.5, 60.0, (-289.3, 192.1)),
    "x": (57.6, 22.8, None),
    "y": (57.6, 22.8, None),
    "phi": (62.6, 37.8, None),
    "theta": (47.5, 37.5, (-150.0, 128.0)),
    "psi": (47.6, 38.7, None),
}


@pytest.fixture(scope="module")
def cont(stage):
    return {a: loops.continuous_figures(stage, a) for a in MODEL_MD}


@pytest.fixture(scope="module")
def disc(stage):
    ctrl = {a: controllers.discrete(stage, a) for a in MODEL_MD}
    return ({a: loops.discrete_figures(stage, a, delay=0, controller=ctrl[a]) for a in MODEL_MD},
            {a: loops.discrete_figures(stage, a, delay=1, controller=ctrl[a]) for a in MODEL_MD})


@pytest.mark.parametrize("axis", list(MODEL_MD))
def test_continuous_matches_model_md(cont, axis):
    pm, fc, dom = MODEL_MD[axis]
    f = cont[axis]
    assert f.phase_margin_deg == pytest.approx(pm, abs=0.06)
    assert f.crossover_hz == pytest.approx(fc, abs=0.06)
    assert f.stable
    if dom is not None:
        assert f.dominant[0].real == pytest.approx(dom[0], abs=0.5)
        assert abs(f.dominant[0].imag) == pytest.approx(dom[1], abs=0.5)
        assert f.dominant[1] == pytest.approx(np.conj(f.dominant[0]))


def test_crossover_agrees_with_controllers_module(stage, cont):
    for a, f in cont.items():
        assert f.crossover_rad_s == pytest.approx(controllers.continuous_crossover(stage, a), rel=1e-6)


def test_dominant_pair_skips_the_cancelled_integrator_pole(cont):
    # z: poles -447, -289 +- 192j, -9.9 (next to the zero at -10): the pair is dominant
    z = cont["z"]
    assert any(abs(p + 9.9) < 0.1 for p in z.poles)
    assert all(abs(p.imag) > 100 for p in z.dominant)
    # phi has only real poles left: the two slowest after -9.9
    phi = cont["phi"]
    assert np.all(np.abs(phi.dominant.imag) < 1e-9)
    assert sorted(phi.dominant.real) == pytest.approx([-188.9, -94.6], abs=0.1)


def test_phase_margin_against_python_control(stage, cont):
    import control

    for a in ("z", "theta", "x"):
        num, den = loops.continuous_loop(stage, a)
        gm, pm, wg, wc = control.margin(control.tf(num, den))
        assert cont[a].phase_margin_deg == pytest.approx(pm, abs=1e-3)
        assert cont[a].crossover_rad_s == pytest.approx(wc, rel=1e-4)


def test_zoh_plant_matches_scipy(stage):
    from scipy.signal import cont2discrete

    T = stage.sample_period_s
    for a in ("x", "z", "theta"):
        pn, pd = loops.zoh_plant_tf(stage, a)
        from maglevctl.physics.plant import plant_tf

        n, d = plant_tf(stage, a)
        nd, dd, _ = cont2discrete((n, d), T, method="zoh")
        nd = np.trim_zeros(np.ravel(nd), "f")
        assert pd == pytest.approx(dd / dd[0], rel=1e-9)
        assert pn == pytest.approx(nd / dd[0], rel=1e-7)


def test_discrete_loses_margin_for_zoh_and_delay(cont, disc):
    zoh, delayed = disc
    for a in MODEL_MD:
        c, z, d = cont[a].phase_margin_deg, zoh[a].phase_margin_deg, delayed[a].phase_margin_deg
        # docs/model.md §Controllers: ZOH loses about 1-2 deg, a one-sample delay another 2-4 deg
        assert 0.5 < c - z < 2.5, a
        assert 1.3 < z - d < 4.5, a
        assert zoh[a].crossover_hz == pytest.approx(cont[a].crossover_hz, rel=0.01)
        assert delayed[a].stable
        assert delayed[a].gain_margin_db is not None and delayed[a].gain_margin_db > 10


def test_discrete_delay_phase_is_wT_per_sample(stage, disc):
    zoh, delayed = disc
    T = stage.sample_period_s
    for a in ("x", "z"):
        # at the (shared) crossover a one-sample delay subtracts w T rad of phase
        w = delayed[a].crossover_rad_s
        l0 = loops.discrete_response(stage, a, np.array([w]), delay=0)[0]
        l1 = loops.discrete_response(stage, a, np.array([w]), delay=1)[0]
        assert np.angle(l1 / l0) == pytest.approx(-w * T, abs=1e-12)
        assert abs(l1) == pytest.approx(abs(l0), rel=1e-12)


def test_discrete_poles_are_roots_of_the_characteristic_polynomial(stage, disc):
    _, delayed = disc
    T = stage.sample_period_s
    num, den = loops.discrete_loop(stage, "z", delay=1)
    for s in delayed["z"].poles:
        z = np.exp(s * T)
        assert abs(np.polyval(np.polyadd(den, num), z)) < 1e-9 * np.sum(np.abs(den))


def test_root_mapping_shows_the_two_printed_exceptions(stage):
    rows = {(r.axis, r.root): r for r in loops.root_mapping(stage)}
    assert rows["z", "zero"].mapped == pytest.approx(0.9729, abs=5e-5)
    assert rows["z", "zero"].paper == 0.9754
    assert rows["theta", "zero"].mapped == pytest.approx(0.9819, abs=5e-5)
    assert rows["theta", "zero"].paper == 0.983
    # every other printed root is exp(sT) to four digits
    for (a, r), row in rows.items():
        if row.paper is None or r in ("gain",) or (a, r) in {("z", "zero"), ("theta", "zero"), ("psi", "zero")}:
            continue
        assert row.paper == pytest.approx(row.mapped, abs=1e-4), (a, r)
    assert rows["x", "zero"].paper is None
    for a in ("x", "z"):
        ll = stage.controllers.axis(a)
        assert rows[a, "pole"].mapped == pytest.approx(math.exp(-ll.pole * stage.sample_period_s))


def test_paper_coefficients_loop_is_analysable(stage):
    f = loops.discrete_figures(stage, "z", source="paper")
    assert f.controller == "paper" and f.stable
    with pytest.raises(loops.LoopError, match="prints no discrete controller for x"):
        loops.discrete_figures(stage, "x", source="paper")


def test_wrap_margin():
    assert loops._wrap_margin(math.radians(-130)) == pytest.approx(50)
    assert loops._wrap_margin(math.radians(170)) == pytest.approx(-10)  # i.e. -190 deg: unstable


def test_no_crossover_is_a_loop_error():
    with pytest.raises(loops.LoopError):
        loops.margins(lambda w: 1e-3 / (1j * np.asarray(w)), 1.0, 100.0)
