"""`maglevctl check`'s cost against the per-sample check it replaced (issue 11), in one run.

Three programs: 1000 s of moves and dwells (repeat 1000 of two 5 mm moves and two 250 ms
dwells: 4000 statements run, 5.3 million samples), a one-hour step-and-repeat (4 x 100
sites, 8 s dwell each: 18.6 million samples) and programs/wafer.prog. For each:

1. the limit check alone on the planned trajectory, best of 3: the analytic one
   (``check_trajectory``: the points where each segment's extrema lie) beside the per-sample
   one (``check_trajectory(dense=True)``: every 5 kHz sample and the between-sample extrema,
   the issue-3 check), and the ratio; both must find the same violations (none here);
2. the closed-loop prediction ``check`` adds (check/predict.py), best of 3: as check runs it
   (a loop at rest in a dwell is folded, not run) beside the same prediction run at every
   sample (``skip_rest=False``, the peer), the ratio, and the share of periods it ran;
3. the whole command, ``python -m maglevctl check PROGRAM`` in a fresh process (imports,
   the compiled kernels, plan, check, prediction), best of 3, beside the same pipeline with the
   per-sample check in place of the analytic one (``dense`` in the child below): wall time
   and the child's CPU time (the machine may be shared: the CPU time is the command's own);
   and the command with ``--feedforward``, best of 3;

4. the start-up every command pays: ``check`` of a one-line program, beside a bare Python
   script that imports numpy and numba and calls one cached compiled function, best of 3.

Run: PYTHONPATH=. python benchmarks/bench_check.py [--quick]   (--quick: the wafer program only)
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MOVES_1000S = "repeat 1000 {\n  move rel x=5mm\n  dwell 250ms\n  move rel x=-5mm\n  dwell 250ms\n}\n"
HOUR = "repeat 4 {\n grid cols=10 rows=10 pitch=5mm origin=(-25mm,-25mm) order=serpentine dwell=8s\n}\n"
ROOT = Path(__file__).resolve().parent.parent

CHILD = """
import sys, time
t0 = time.perf_counter()
if sys.argv[2] == "dense":  # the same command with the per-sample check (the peer)
    import maglevctl.check.limits as L
    plain = L.check_trajectory
    L.check_trajectory = lambda traj, stage, sp=None, dense=False: plain(traj, stage, sp, dense=True)
    import maglevctl.check as C
    C.check_trajectory = L.check_trajectory
from maglevctl.cli import cli
try:
    cli(["check", sys.argv[1]] + (["--feedforward"] if sys.argv[2] == "ff" else []), prog_name="maglevctl",
        standalone_mode=True)
except SystemExit as e:
    code = e.code
print(f"WALL {time.perf_counter() - t0:.4f} EXIT {code}", file=sys.stderr)
"""


def best_of(fn, n=3):
    best, out = math.inf, None
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def command(path: str, mode: str, n: int = 3) -> tuple[float, float]:
    """(best wall time, best CPU time) (s) of the check command in a fresh child. On a shared
    machine the wall time carries the other processes' load; the CPU time (user + system of
    the child) is the command's own."""
    import resource

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    best, cpu = math.inf, math.inf
    for _ in range(n):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", CHILD, path, mode], env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if "EXIT 0" not in r.stderr:
            raise RuntimeError(r.stderr[-2000:])
        best = min(best, wall)
        cpu = min(cpu, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
    return best, cpu


NUMBA_ONLY = """
import numpy
from numba import njit

@njit(cache=True)
def f(x):
    return x + 1

f(1)
"""


def startup(d: str) -> None:
    """The fixed cost of a fresh process: check of one move, and numba's import and first call."""
    p = Path(d) / "one.prog"
    p.write_text("move x=1mm\n")
    check = command(str(p), "analytic")
    script = Path(d) / "numba_only.py"
    script.write_text(NUMBA_ONLY)
    subprocess.run([sys.executable, str(script)], check=True)  # fills its cache
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        subprocess.run([sys.executable, str(script)], check=True)
        best = min(best, time.perf_counter() - t)
    print(f"start-up: `maglevctl check` of one move {check[0]:.2f} s wall ({check[1]:.2f} s CPU); "
          f"python importing numba and calling one cached function {best:.2f} s wall")


def bench(name: str, path: str, stage) -> None:
    from maglevctl.check import check_trajectory
    from maglevctl.pipeline import build, load
    from maglevctl.plan import plan
    from maglevctl.plan.sample import LazySetpoints

    traj = plan(load(path, stage), stage)
    t_new, new = best_of(lambda: check_trajectory(traj, stage))
    t_old, old = best_of(lambda: check_trajectory(traj, stage, dense=True))
    assert new.ok == old.ok and len(new.diagnostics) == len(old.diagnostics)
    from maglevctl.check.predict import predict

    lazy = LazySetpoints(traj, stage)
    t_pred, fast = best_of(lambda: predict(stage, lazy))
    t_full, full = best_of(lambda: predict(stage, lazy, skip_rest=False))
    assert [s.status for s in fast.sites] == [s.status for s in full.sites] and fast.samples == full.samples
    c_new, c_old, c_ff = command(path, "analytic"), command(path, "dense"), command(path, "ff")
    b = build(path, stage)
    print(f"{name}: {traj.duration_s:.0f} s, {len(traj.segments)} segments, {b.check.samples:,} samples")
    print(f"  limit check: analytic {t_new:.3f} s, per-sample {t_old:.3f} s: {t_old / t_new:.0f}x")
    print(f"  closed-loop prediction: {t_pred:.3f} s, at every sample {t_full:.3f} s: {t_full / t_pred:.1f}x "
          f"(ran {fast.simulated:,} of {full.simulated:,} periods, {fast.simulated / full.simulated:.0%})")
    print(f"  `maglevctl check` (fresh process, best of 3): {c_new[0]:.2f} s wall, {c_new[1]:.2f} s CPU; "
          f"with the per-sample check {c_old[0]:.2f} s wall, {c_old[1]:.2f} s CPU: {c_old[1] / c_new[1]:.1f}x in CPU")
    print(f"  `maglevctl check --feedforward` (fresh process, best of 3): {c_ff[0]:.2f} s wall, {c_ff[1]:.2f} s CPU")


def main() -> None:
    from maglevctl.stage import load_stage

    stage = load_stage()
    quick = "--quick" in sys.argv
    with tempfile.TemporaryDirectory() as d:
        progs = [("programs/wafer.prog", str(ROOT / "programs" / "wafer.prog"))]
        if not quick:
            for name, text in (("1000 s of moves and dwells", MOVES_1000S), ("one-hour step-and-repeat", HOUR)):
                p = Path(d) / (name.split()[0] + ".prog")
                p.write_text(text)
                progs.append((name, str(p)))
        from maglevctl.pipeline import build

        build(progs[0][1], stage, predict=True)  # warm: numba's cache, the parser's tables
        for name, path in progs:
            bench(name, path, stage)
        startup(d)


if __name__ == "__main__":
    main()
