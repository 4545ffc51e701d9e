"""The package's shape, read from its source: a one-way import graph and short functions (issue 13).

Imports are read with ``ast`` from every module, those inside functions too, since a lazy
import still ties the two modules together. Importing ``a.b.c`` runs ``a/__init__`` and
``a/b/__init__`` first, so it is also an edge to those. The imports inside a package's PEP 562
``__getattr__`` (``maglevctl/__init__.py``'s run_program, ``maglevctl/grid/__init__.py``'s
plan_wafer) run only when one of its names is asked for: they are edges of a module that
imports a name from that package (``from maglevctl import run_program``), not of every module
below it. :func:`test_lang_loads_no_planner` checks the same by running the front end.

Packages are ``maglevctl.X`` for every folder X and every top-level module (``ir``,
``units``, ``pipeline``, ...).
"""

from __future__ import annotations

import ast
import functools
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "maglevctl"
KNOWN_EDGES: dict = {}
"""The known package cycles, each by the edge that closes it (none left)."""


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _lazy_getattr(tree: ast.Module):
    """The module-level ``def __getattr__`` of a package, or None."""
    return next((n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "__getattr__"), None)


def _targets(name: str, path: Path, node) -> list[str]:
    here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = node.module or ""
    if node.level:
        base = ".".join(here[:len(here) - node.level + 1] + ([node.module] if node.module else []))
    names = [f"{base}.{a.name}" for a in node.names]
    lazy = [m for n in names if n not in MODULES for m in LAZY.get(base, ())]  # a name a __getattr__ loads
    return [base] + [n for n in names if n in MODULES] + lazy


def _imports(name: str, path: Path):
    """(imported module, line) for every import in the module ``name``, with its parent packages."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = {id(n) for n in ast.walk(_lazy_getattr(tree))} if _lazy_getattr(tree) else set()
    for node in ast.walk(tree):
        if id(node) in skip or not isinstance(node, (ast.Import, ast.ImportFrom)):
            continue
        for t in _targets(name, path, node):
            parts = t.split(".")
            for k in range(1, len(parts) + 1):  # the parents' __init__ run first
                m = ".".join(parts[:k])
                if m in MODULES and m != name:
                    yield m, node.lineno


def _lazy() -> dict[str, list[str]]:
    """package -> the modules its ``__getattr__`` imports."""
    out = {}
    for name, path in MODULES.items():
        fn = _lazy_getattr(ast.parse(path.read_text(encoding="utf-8"))) if path.name == "__init__.py" else None
        if fn is not None:
            nodes = [n for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom))]
            out[name] = sorted({t for n in nodes for t in _targets(name, path, n) if t in MODULES and t != name})
    return out


LAZY = _lazy()


@functools.cache
def edges() -> dict[str, dict[str, int]]:
    """module -> {imported module: first line}; parsed on first use, not at collection."""
    out: dict[str, dict[str, int]] = {}
    for name, path in MODULES.items():
        out[name] = {}
        for m, line in _imports(name, path):
            out[name].setdefault(m, line)
    return out



def package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "maglevctl"


def package_edges() -> dict[tuple[str, str], list[str]]:
    """(package, package) -> the module imports that make that edge, as 'file:line imports module'."""
    out: dict[tuple[str, str], list[str]] = defaultdict(list)
    for a, targets in edges().items():
        for b, line in targets.items():
            pa, pb = package(a), package(b)
            if pa != pb and "maglevctl" not in (pa, pb):
                out[(pa, pb)].append(f"{MODULES[a].relative_to(ROOT)}:{line} imports {b}")
    return out


def _cycles(edges) -> list[list[str]]:
    """Every strongly connected group of more than one package (Tarjan)."""
    graph = defaultdict(set)
    for a, b in edges:
        graph[a].add(b)
    index, low, stack, on, groups = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for v in list(graph):
        if v not in index:
            visit(v)
    return groups


def test_the_package_graph_has_no_cycle_but_the_known_ones():
    edges = package_edges()
    groups = _cycles(e for e in edges if e not in KNOWN_EDGES)
    detail = [f"{a} -> {b}: " + "; ".join(edges[(a, b)]) for g in groups for (a, b) in edges
              if a in g and b in g and (a, b) not in KNOWN_EDGES]
    assert not groups, "package cycles " + str(groups) + ":\n" + "\n".join(detail)


@pytest.mark.parametrize("edge", sorted(KNOWN_EDGES), ids=lambda e: f"{e[0]}->{e[1]}")
def test_known_cycle_edges(edge, request):
    """Each known cycle's closing edge, xfail(strict): it flips when the import goes."""
    request.applymarker(pytest.mark.xfail(strict=True, reason=KNOWN_EDGES[edge]))
    edges = package_edges()
    assert edge not in edges or edge[::-1] not in edges, "\n".join(edges[edge])


def _reach(start: str) -> dict[str, str]:
    """Every module reachable from ``start``, each with the module that first imports it."""
    seen = {start: ""}
    todo = [start]
    while todo:
        m = todo.pop()
        for n in edges()[m]:
            if n not in seen:
                seen[n] = m
                todo.append(n)
    return seen


def _path(seen: dict[str, str], end: str) -> str:
    out = [end]
    while seen[out[-1]]:
        out.append(seen[out[-1]])
    return " -> ".join(reversed(out))


@pytest.mark.parametrize("front", [m for m in MODULES if package(m) == "lang"])
def test_the_front_end_does_not_reach_the_planner(front):
    """No lang module imports plan, nor any module that does, however indirectly."""
    seen = _reach(front)
    far = [m for m in seen if package(m) in ("plan", "check", "sim", "run", "cli", "pipeline")]
    assert not far, "\n".join(_path(seen, m) for m in far)


@pytest.mark.slow
def test_lang_loads_no_planner():
    """Lowering every statement, wafers with every order and a site map among them, loads no
    planner, checker, simulator, route solver or trajectory library."""
    code = """
import sys
from maglevctl.stage import load_stage
from maglevctl.lang import compile_text
text = '''limits accel=0.5m/s^2
move x=1mm
circle center=(0mm,0mm) radius=1mm omega=0.5rad/s
wafer diameter=50mm field=10mm edge=3mm order=fastest expose=10ms
wafer diameter=100mm field=10mm edge=3mm die=4.95mm partial=expose order=raster dwell=5ms
'''
compile_text(text, 'a.prog', load_stage())
bad = sorted(m for m in sys.modules if m.split('.')[0] in ('ruckig', 'ortools', 'numba', 'toppra', 'control')
             or m.startswith(('maglevctl.plan', 'maglevctl.check', 'maglevctl.sim', 'maglevctl.run',
                              'maglevctl.grid.order', 'maglevctl.grid.layout')))
print(' '.join(bad))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ""


# --- function length ---------------------------------------------------------------------

MAX_LINES = 80
EXEMPT = {"maglevctl/sim/kernel.py"}  # the kernel's step helpers are judged by their own rule (one screen)
KNOWN_LONG = {  # files others are changing now; the entry goes when its functions are short
}


def long_functions(path: Path) -> list[str]:
    """'file:line name (n lines)' for every function of ``path`` longer than MAX_LINES, from its
    ``def`` to its last line (the docstring counts; decorators, such as click's options, do not)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if n > MAX_LINES:
                out.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n} lines)")
    return out


@pytest.mark.slow
def test_functions_are_short():
    rel = {str(p.relative_to(ROOT)): p for p in MODULES.values()}
    long = [f for r, p in rel.items() if r not in EXEMPT and r not in KNOWN_LONG for f in long_functions(p)]
    assert not long, f"functions over {MAX_LINES} lines:\n" + "\n".join(long)


@pytest.mark.parametrize("file", sorted(KNOWN_LONG))
def test_known_long_functions(file, request):
    request.applymarker(pytest.mark.xfail(strict=True, reason=f"{file}: {KNOWN_LONG[file]}"))
    assert not long_functions(ROOT / file)
