"""The hostile corpus (tests/hostile/cases.py), each case through the CLI in a process of its
own: within 120 s and 1 GB of address space it ends with its exact exit code, its message and
no traceback (issue 14).

The cases run two at a time in the background from the first test on, so the corpus costs
about half its sum; each test waits for its own case. The guards are generous on purpose:
they catch hangs and unbounded memory, not speed. The slowest case, `repeat 200000` at the
op cap, is pure-Python work per statement: its check took 9-13 s on one 2-core VM and 37 s
on another (docs/performance.md), so the time guard is a few times that.
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "hostile"))
from cases import CASES, PROGRAMS, Case  # noqa: E402
import make  # noqa: E402

HOSTILE = Path(__file__).parent / "hostile"
TIME_GUARD_S = 120
MEMORY_GUARD_BYTES = 1 << 30
WORKERS = 2

# the guard is set in the child before it becomes maglevctl (no preexec_fn: this process has threads)
LAUNCH = ("import os, resource, sys; resource.setrlimit(resource.RLIMIT_AS, ({0}, {0})); "
          "os.execv(sys.executable, [sys.executable, '-m', 'maglevctl', *sys.argv[1:]])").format(MEMORY_GUARD_BYTES)


@pytest.fixture(scope="session")
def corpus(tmp_path_factory):
    """case id -> Future of (returncode, stdout, stderr, fields)."""
    gen = tmp_path_factory.mktemp("hostile-gen")
    make.make_all(gen)
    pool = ThreadPoolExecutor(WORKERS)
    futures = {c.id: pool.submit(_run, c, gen, tmp_path_factory.mktemp(c.id)) for c in CASES}
    yield futures
    pool.shutdown(cancel_futures=True)


def _run(case: Case, gen: Path, tmp: Path):
    fields = {"h": HOSTILE, "gen": gen, "tmp": tmp, "programs": PROGRAMS}
    if case.setup:
        case.setup(tmp, gen)
    args = [a.format(**fields) for a in case.args]
    try:
        r = subprocess.run([sys.executable, "-c", LAUNCH, *args], capture_output=True, timeout=TIME_GUARD_S,
                           cwd=tmp, env={**os.environ, "PYTHONIOENCODING": "utf-8", "PYTHONPATH": _path()})
    except subprocess.TimeoutExpired:
        return None, "", f"killed by the {TIME_GUARD_S} s time guard", fields
    return r.returncode, r.stdout.decode("utf-8", "replace"), r.stderr.decode("utf-8", "replace"), fields


def _path() -> str:
    """This checkout first on the child's path: it runs in the case's folder, where ``-m
    maglevctl`` would otherwise import whichever maglevctl is installed."""
    root = str(Path(__file__).resolve().parent.parent)
    return os.pathsep.join([root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])


@pytest.mark.slow  # every case is a fresh interpreter, with a time guard
@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in CASES])
def test_hostile_input(corpus, case):
    code, out, err, fields = corpus[case.id].result()
    both = out + err
    assert code is not None, err
    assert "Traceback" not in both, err[-3000:]
    assert code == case.code, f"exit {code}, wanted {case.code}\n{err[-2000:]}"
    assert case.message.format(**fields) in both, both[-2000:]
    for s in case.absent:
        assert s not in both, f"{s!r} was echoed"


def test_the_corpus_holds_every_kind():
    """Programs, stage files, streams and output paths, and the other part's examples."""
    kinds = {c.id.split("-")[0] for c in CASES}
    assert {"check", "stage", "stream", "output"} <= kinds
    assert sum(c.lowering for c in CASES) >= 10
    assert len({c.id for c in CASES}) == len(CASES)
