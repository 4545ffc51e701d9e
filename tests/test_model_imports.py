"""The physics layers import one way: (io, text, units) <- stage <- physics <- sim (lazy imports inside
functions count too). io, text and units are the base every layer may use: reading files with caps,
escaping what is shown, SI formatting, and compiled: the kernels' dispatch between the install's
compiled code and numba (it names the kernel modules, and imports them only to build); they import
nothing else of the package."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "maglevctl"

BASE = {"io", "text", "units", "compiled"}

ALLOWED = {
    "stage": {"stage"} | BASE,
    "physics": {"stage", "physics"} | BASE,
    "sim": {"stage", "physics", "sim"} | BASE,
}


def _imports(path: Path) -> set[str]:
    """Subpackages of maglevctl that ``path`` imports anywhere in it."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for n in names:
            parts = n.split(".")
            if parts[0] == "maglevctl" and len(parts) > 1:
                out.add(parts[1])
    return out


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_below_it(package):
    bad = {f.name: sorted(_imports(f) - ALLOWED[package]) for f in sorted((PKG / package).glob("*.py"))}
    assert not {k: v for k, v in bad.items() if v}, f"maglevctl.{package} imports outside {sorted(ALLOWED[package])}"


@pytest.mark.parametrize("module", sorted(BASE))
def test_the_base_modules_import_only_each_other(module):
    assert _imports(PKG / f"{module}.py") <= BASE


def test_the_scan_sees_lazy_imports(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def g():\n    from maglevctl.sim import simulate\n    import maglevctl.run.runner\n")
    assert _imports(f) == {"sim", "run"}
