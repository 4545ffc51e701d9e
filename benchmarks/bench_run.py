"""Benchmark: `maglevctl run PROGRAM` end to end (issue 4: at most 2 s for programs/wafer.prog).

    PYTHONPATH=. python benchmarks/bench_run.py [PROGRAM] [--repeat K]

1. The whole command in a fresh interpreter (start-up, imports, numba cache load, compile,
   plan, check, simulation, report), best of K wall times. Run it once first so the numba
   cache exists; the first line says whether that run compiled.
2. The same steps timed one by one in this process, so the total can be read as a sum.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program", nargs="?", default=str(ROOT / "programs" / "wafer.prog"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "maglevctl", "run", args.program]
    walls = []
    for i in range(max(1, args.repeat) + 1):
        t = time.perf_counter()
        p = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        walls.append(time.perf_counter() - t)
        if p.returncode not in (0, 1):
            print(p.stderr, file=sys.stderr)
            return 2
    print(f"maglevctl run {Path(args.program).name}: first {walls[0]:.2f} s (may compile), "
          f"best of {len(walls) - 1} warm {min(walls[1:]):.2f} s wall (exit {p.returncode})")

    # ---- 2. the steps in one process -----------------------------------------------------
    marks = []
    t0 = last = time.perf_counter()

    def mark(name):
        nonlocal last
        now = time.perf_counter()
        marks.append((name, now - last))
        last = now

    from maglevctl.stage import load_stage

    stage = load_stage()
    mark("import + load stage")
    from maglevctl.pipeline import build

    b = build(args.program, stage)
    mark("compile, plan, check")
    from maglevctl.sim import Simulator

    mark("import numba + kernel module")
    Simulator(stage).run(b.setpoints.pos[:2])
    mark("numba cache load (first call)")
    from maglevctl.run.runner import execute

    r = execute(stage, b.setpoints)
    mark(f"simulate + reduce ({len(b.setpoints)} samples)")
    from maglevctl.run.report import to_text

    to_text(r)
    mark("report")
    for name, dt in marks:
        print(f"  {name:40s} {dt:6.3f} s")
    print(f"  {'total in process':40s} {time.perf_counter() - t0:6.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
