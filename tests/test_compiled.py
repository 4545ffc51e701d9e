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


IMPORT_PROBE = ("import sys\nfrom maglevctl.cli import cli\n"
                "try:\n    cli(sys.argv[1:], standalone_mode=True)\n"
                "except SystemExit as e:\n    assert e.code == 0, e.code\n"
                "print(sorted(m for m in ('numba', 'scipy', 'llvmlite') if m in sys.modules))")


@pytest.mark.parametrize("args", [
    ["check", "programs/wafer.prog", "--feedforward"],
    pytest.param(["check", "programs/circle.prog", "--json", "--feedforward=ma"], marks=pytest.mark.slow),
    pytest.param(["check", "programs/step_z.prog", "--plant", "examples/heavy.toml"], marks=pytest.mark.slow),
])
def test_check_imports_neither_numba_nor_scipy(args):
    r = subprocess.run([sys.executable, "-c", IMPORT_PROBE, *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]"


@pytest.mark.slow
def test_check_of_a_stream_imports_no_numba(tmp_path):
    out = tmp_path / "circle.npz"
    r = subprocess.run([sys.executable, "-m", "maglevctl", "compile", "programs/circle.prog", "-o", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    test_check_imports_neither_numba_nor_scipy(["check", str(out)])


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

    assert all(k.compiled for k in C.kernels())  # else both sides below run the JIT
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


def test_a_read_only_array_where_the_kernel_writes_goes_to_the_jit():
    """The JIT refuses to write a read-only array; the compiled code would write it (or, for
    a read-only mapping, crash). Read-only inputs the kernel only reads are fine."""
    from maglevctl.check.current import _amp_of_acc

    rng = np.random.default_rng(2)
    AT, TM, tg = rng.normal(size=(6, 8)), rng.normal(size=(6, 6)), rng.normal(size=6)
    out = np.zeros(8)
    out.flags.writeable = False
    with pytest.raises(Exception, match="(?i)read-?only|immutable|writ"):
        _amp_of_acc(AT, TM, tg, 0.5, out)
    assert not out.any()
    TM.flags.writeable = False
    fine = np.empty(8)
    _amp_of_acc(AT, TM, tg, 0.5, fine)  # a read-only input: the compiled function takes it
    assert np.isfinite(fine).all()


def test_the_parameters_a_kernel_may_write_are_found_in_its_source():
    from maglevctl.physics.linear import _axis_still, _loop
    from maglevctl.run.sites import _finish, _site_pass

    def names(k):
        code = k.py_func.__code__
        return [code.co_varnames[i] for i in sorted(C._written(k))]

    assert names(_loop) == ["xs", "ce", "cu", "dbuf", "step", "out_true", "ips", "out_w"]
    assert names(_axis_still) == []
    assert names(_finish) == ["out"]
    assert names(_site_pass) == ["st", "out"]  # out only through _finish


def test_a_changed_module_constant_changes_the_stamp():
    """numba compiles a kernel's module constants in: the installed code of another value must
    not be taken (_finish writes the site table's columns by them)."""
    import types

    from maglevctl.run import sites

    fn = sites._finish.py_func
    moved = types.FunctionType(fn.__code__, {**fn.__globals__, "_O_MA": fn.__globals__["_O_MA"] + 1}, fn.__name__)
    k = Kernel(moved, sites._finish.signature)
    k.export_name = sites._finish.export_name
    assert k.stamp() != sites._finish.stamp()
    assert sites._finish.compiled and not k.compiled


def test_the_stamp_does_not_follow_line_numbers():
    src = "def f(a, out):\n    out[0] = a[0] + 1.0\n"
    g1, g2 = {"__name__": "x"}, {"__name__": "x"}
    exec(compile(src, "x.py", "exec"), g1)
    exec(compile("\n" * 40 + src, "x.py", "exec"), g2)
    assert Kernel(g1["f"], "void(f8[::1], f8[::1])").stamp() == Kernel(g2["f"], "void(f8[::1], f8[::1])").stamp()
    g3 = {"__name__": "x"}
    exec(compile(src.replace("1.0", "2.0"), "x.py", "exec"), g3)
    assert Kernel(g3["f"], "void(f8[::1], f8[::1])").stamp() != Kernel(g1["f"], "void(f8[::1], f8[::1])").stamp()


@pytest.mark.filterwarnings("ignore:.*pycc")  # numba marks its pycc module for deprecation (maglevctl/compiled.py)
def test_without_numba_or_a_compiler_the_install_builds_no_extension(monkeypatch, capsys):
    """numba's toolchain refuses at once where there is no C compiler (RuntimeError); the
    install must go on without the extension, the kernels then on the JIT."""
    import numba.pycc

    def no_compiler(*a, **k):
        raise RuntimeError("Attempted to compile AOT function without the compiler used by numpy.distutils present")

    monkeypatch.setattr(numba.pycc, "CC", no_compiler)
    assert C.extension() is None
    assert "numba's JIT" in capsys.readouterr().err


SYNTHETIC = '''
def w0(a):
    a[0] = 1.0


def by_slice(out, x):
    w0(out[1:])


def by_alias(out, x):
    row = out
    row[0] = x[0]


def by_method(out, x):
    out.fill(x[0])


def by_keyword(out, x):
    w0(a=out)


def by_rows(out, x):
    for r in out:
        r[0] = x[0]


def by_view(out, x):
    out.reshape(-1)[0] = x[0]


def reads_only(out, x):
    w0(out)
    return x[0] + x.shape[0]
'''


def test_a_parameter_used_other_than_element_by_element_counts_as_written(tmp_path):
    """A read-only array may reach the compiled code only where the kernel cannot write it
    (QA found these ways through a scan that looked for writes instead)."""
    import importlib.util

    path = tmp_path / "synthetic_kernels.py"
    path.write_text(SYNTHETIC)
    spec = importlib.util.spec_from_file_location("synthetic_kernels", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.w0 = Kernel(mod.w0, "void(f8[::1])")
    sig = "void(f8[::1], f8[::1])"
    for name in ("by_slice", "by_alias", "by_method", "by_keyword", "by_rows", "by_view"):
        assert C._written(Kernel(getattr(mod, name), sig)) == {0}, name
    assert C._written(Kernel(mod.reads_only, sig)) == {0}  # out goes to a writing kernel; x is only read
