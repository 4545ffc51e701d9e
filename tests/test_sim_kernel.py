"""The kernel's parameter records and its build: named fields, where the model puts them."""

import dataclasses
import math

import numpy as np
import pytest
from numba import njit

from maglevctl.physics.model import Model
from maglevctl.sim import kernel, noise, records
from maglevctl.sim.params import Mode, pack


def test_kernel_cache_records_the_laws_it_inlines():
    """numba reuses the kernel's cache by kernel.py's own source; the laws it compiles in from
    physics/laws.py are pinned by their digest, so a change to them comes with a change to
    kernel.py, and so with a fresh compile."""
    assert kernel.laws_sha256() == kernel.LAWS_SHA256, (
        f"physics/laws.py changed: set LAWS_SHA256 in sim/kernel.py to {kernel.laws_sha256()!r}")
    assert kernel.CACHE


def test_packed_matrices_are_the_models_by_name(stage):
    """Each 3 x 3 sensor matrix and its inverse sits in its own named field: the controller
    inverts the geometry the sensors have (a swap of any two would break these products)."""
    m = Model.of(stage)
    par = pack(stage, Mode(), feedforward=False, decimate=1).params[0]
    c, s, p = par["controller"], par["sensors"], par["plant"]
    assert c["lateral_inv"] @ s["lateral"] == pytest.approx(np.eye(3), abs=1e-12)
    assert c["vertical_inv"] @ s["vertical"] == pytest.approx(np.eye(3), abs=1e-12)
    assert np.array_equal(s["lateral"], m.lateral_sensors) and np.array_equal(s["vertical"], m.vertical_sensors)
    assert c["allocation_inv"] @ p["allocation"] == pytest.approx(np.eye(6), abs=1e-12)
    assert np.array_equal(c["biquad"], m.biquads)
    assert p["clarke"] @ c["clarke_inv"] == pytest.approx(np.eye(2), abs=1e-12)


def test_parameters_are_read_only_and_not_shared(stage):
    a = pack(stage, Mode(), feedforward=False, decimate=1)
    b = pack(stage, Mode(), feedforward=False, decimate=1)
    assert not a.params.flags.writeable
    assert a.params is not b.params
    with pytest.raises(ValueError):
        a.params["plant"]["Ad"][0, 0, 0] = 2.0
    for v in vars(Model.of(stage)).values():
        if isinstance(v, np.ndarray):
            assert not v.flags.writeable
    # the ziggurat tables are computed once per process and shared by every noise generator
    assert all(not t.flags.writeable for t in noise.ziggurat_tables())


def test_record_takes_every_field_once_in_its_shape():
    with pytest.raises(ValueError, match="missing"):
        records.record(records.TRAVEL, x_min=0.0, x_max=1.0, y_min=0.0)
    with pytest.raises(ValueError, match="shape"):
        records.record(records.COMMUTATION, angle=np.zeros(3), cos=np.zeros(3), sin=np.zeros((3, 1)))
    r = records.record(records.TRAVEL, x_min=-1.0, x_max=1.0, y_min=-2.0, y_max=2.0)
    assert r.shape == (1,) and r["y_max"][0] == 2.0


@njit
def _plant_step(params, x, f):
    kernel.plant_step(params[0].plant, x, f, np.empty(12))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["axis", "vblock", "dense"])
def test_plant_step_is_the_models_zoh(stage, kind):
    """The kernel's plant step, which leaves out the exact zeros of (Ad, Bd) by structure,
    equals Ad x + Bd f with the model's full matrices for each structure."""
    if kind == "axis":
        stage = dataclasses.replace(stage, force_law=dataclasses.replace(stage.force_law, gap_dependence=False))
    if kind == "dense":
        stage = dataclasses.replace(stage, mass=dataclasses.replace(stage.mass, use_products=True))
    want = {"axis": records.PLANT_AXIS, "vblock": records.PLANT_VBLOCK, "dense": records.PLANT_DENSE}[kind]
    par = pack(stage, Mode(), feedforward=False, decimate=1).params
    assert par["plant"]["structure"][0] == want
    Ad, Bd, _ = Model.of(stage).zoh(stage.sample_period_s, gap_law=kind != "axis")
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.normal(size=12) * np.r_[np.full(6, 1e-4), np.full(6, 1e-2)]
        f = rng.normal(size=6)
        expect = Ad @ x + Bd @ f
        _plant_step(par, x, f)
        assert x == pytest.approx(expect, rel=1e-12, abs=1e-18)


def test_series_agree_with_libm_to_an_ulp():
    """The loop's sin/cos of small angles and its gap exponential are series; over every
    branch they agree with math's to about an ulp (the terms left out are below 1e-17)."""
    rng = np.random.default_rng(3)
    for hi in (2.0**-8, 0.05, 1.0):
        for a in rng.uniform(-hi, hi, 2000):
            s, c = kernel.sincos(a)
            assert abs(s - math.sin(a)) <= 2.3e-16 * max(abs(a), 1e-300) and abs(c - math.cos(a)) <= 2.3e-16
    for hi in (2.0**-10, 0.02, 0.5):
        for x in rng.uniform(-hi, hi, 2000):
            assert abs(kernel.exp_small(x) - math.exp(x)) <= 2.3e-16 * math.exp(x)
