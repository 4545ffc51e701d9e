"""The kernels compiled at install (maglevctl/compiled.py): there, used by check, and the same
as numba's JIT of the same source, bit for bit."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from maglevctl import compiled as C
from maglevctl.compiled import Kernel, _split, kernel

ROOT = Path(__file__).resolve().parent.parent


def test_signatures_split_at_the_top_level_commas():
    assert _split("i8(f8[:, ::1], i8, b1[::1])") == ("i8", ["f8[:, ::1]", "i8", "b1[::1]"])
    assert _split("void()") == ("void", [])


def test_a_signature_outside_the_supported_types_is_refused():
    with pytest.raises(ValueError, match="f8\\[:, :\\]"):
        Kernel(lambda a: None, "void(f8[:, :])")  # A layout: the compiled code would not check the strides


def test_the_install_compiled_every_kernel():
    """setup.py builds maglevctl._aot; a kernel not in it (or stale) runs on the JIT, slower to
    start. Reinstall (pip install -e .) after editing a kernel."""
    missing = [k.export_name for k in C.kernels() if not k.compiled]
    assert not missing, f"not compiled at install (or edited since): {missing}"


def test_check_imports_neither_numba_nor_scipy():
    code = ("import sys\nfrom maglevctl.cli import cli\n"
            "try:\n    cli(['check', 'programs/wafer.prog', '--feedforward'], standalone_mode=True)\n"
            "except SystemExit as e:\n    assert e.code == 0, e.code\n"
            "print(sorted(m for m in ('numba', 'scipy', 'llvmlite') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]"


def _forced_jit(monkeypatch):
    for k in C.kernels():
        monkeypatch.setattr(k, "_aot", None)
        monkeypatch.setattr(k, "_resolved", True)


@pytest.mark.slow
@pytest.mark.parametrize("prog,ff", [("wafer.prog", False), ("wafer.prog", True), ("circle.prog", True),
                                     ("step_z.prog", False)])
def test_the_compiled_prediction_is_the_jit_one_bit_for_bit(prog, ff, monkeypatch):
    from maglevctl.pipeline import build
    from maglevctl.stage.description import load_stage

    stage = load_stage(None)

    def predicted():
        b = build(ROOT / "programs" / prog, stage, predict=True, feedforward=ff, lazy=True)
        return b.check

    aot = predicted()
    _forced_jit(monkeypatch)
    jit = predicted()
    assert aot.prediction == jit.prediction
    assert aot.peaks == jit.peaks


def test_arguments_off_the_signature_go_to_the_jit():
    """The compiled function reads its arguments unchecked: a float32 array, a strided view or
    a missing argument must not reach it."""
    from maglevctl.check.current import _amp_of_acc

    rng = np.random.default_rng(1)
    AT, TM, tg = rng.normal(size=(6, 40)), rng.normal(size=(6, 6)), rng.normal(size=6)
    want = np.empty(40)
    _amp_of_acc(AT, TM, tg, 0.5, want)
    strided = np.empty(80)[::2]
    _amp_of_acc(np.asfortranarray(AT), TM, tg, 0.5, strided)
    single = np.empty(40, dtype=np.float32)
    _amp_of_acc(AT, TM, tg, np.float32(0.5), single)
    assert np.array_equal(strided, want)
    assert np.allclose(single, want, rtol=1e-6)
    with pytest.raises(TypeError):
        _amp_of_acc(AT, TM, tg, 0.5)


def test_a_kernel_whose_source_changed_is_not_taken_from_the_install():
    from maglevctl.check import current

    def _amp_of_acc(AT, TM, tg, scale, out):  # the same name and signature, another body
        out[:] = 0.0

    k = kernel(current._amp_of_acc.signature)(_amp_of_acc)
    k.__module__ = current.__name__
    k.export_name = current._amp_of_acc.export_name
    assert current._amp_of_acc.compiled and not k.compiled
    out = np.ones(3)
    k(np.ones((6, 3)), np.ones((6, 6)), np.ones(6), 1.0, out)
    assert not out.any()  # its own body ran (on the JIT), not the installed one
