"""Benchmark: `maglevctl run PROGRAM` end to end (issue 4: at most 2 s for programs/wafer.prog).

    PYTHONPATH=. python benchmarks/bench_run.py [PROGRAM] [--repeat K] [--hour]

1. The whole command in a fresh interpreter (start-up, imports, numba cache load, compile,
   plan, check, simulation, report), best of K wall times. Run it once first so the numba
   cache exists; the first line says whether that run compiled.
   Beside it, `maglevctl check` on the same program (the peer: everything but the
   simulation), and the ratio.
2. The same steps timed one by one in this process, so the total can be read as a sum.
3. Exposures against fixed dwells, in this process, alternating: the program's sites wait
   for in-position before they expose (an event-driven run: a wait and a piece of the plan
   per site), against the same sites with a fixed dwell of the same mean length (the plan
   alone, as every run was before exposure semantics). Both print their simulation speed;
   the ratio is what the waits cost.
4. With --hour: a one-hour step-and-repeat program run in a child process, its peak
   resident memory against a child that only imports the same modules.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program", nargs="?", default=str(ROOT / "programs" / "wafer.prog"))
    ap.add_argument("--repeat", type=int, default=8)
    ap.add_argument("--hour", action="store_true", help="also measure the memory of a one-hour program")
    args = ap.parse_args(argv)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "maglevctl", "run", args.program]
    walls, speeds = [], []
    for i in range(max(1, args.repeat) + 1):
        t = time.perf_counter()
        p = subprocess.run(cmd + ["--json"], env=env, capture_output=True, text=True)
        walls.append(time.perf_counter() - t)
        if p.returncode not in (0, 1):
            print(p.stderr, file=sys.stderr)
            return 2
        j = json.loads(p.stdout)
        speeds.append(j["simulated_s"] / j["wall_s"])  # the speed `run` prints: its timed execute only
    print(f"maglevctl run {Path(args.program).name}: first {walls[0]:.2f} s (may compile), "
          f"best of {len(walls) - 1} warm {min(walls[1:]):.2f} s wall (exit {p.returncode})")
    sp = sorted(speeds)
    print(f"  its simulation speed over {len(sp)} fresh processes: min {sp[0]:.0f}x, median "
          f"{sp[len(sp) // 2]:.0f}x, max {sp[-1]:.0f}x real time")
    checks = []
    for _ in range(max(1, args.repeat)):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "maglevctl", "check", args.program], env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        checks.append(time.perf_counter() - t)
    print(f"maglevctl check {Path(args.program).name}: best {min(checks):.2f} s wall; "
          f"run / check = {min(walls[1:]) / min(checks):.2f}x")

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
    from maglevctl.run.text import to_text

    to_text(r)
    mark("report")
    for name, dt in marks:
        print(f"  {name:40s} {dt:6.3f} s")
    print(f"  {'total in process':40s} {time.perf_counter() - t0:6.3f} s")
    # issue 4: the simulation at >= 1000x real time, warm (numba loaded, as in a long run);
    # the peer is the same execute with the loop and the reductions one after another
    stage_s = r.n_run * stage.sample_period_s
    best = {}
    for threads in (True, False):
        walls, cpus = [], []
        for _ in range(max(1, args.repeat)):
            t, c = time.perf_counter(), time.process_time()
            execute(stage, b.setpoints, threads=threads)
            walls.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
        best[threads] = min(walls)
        print(f"execute warm, {'loop overlapped (default)' if threads else 'serial (threads=False)   '}, "
              f"best of {len(walls)}: {min(walls):.3f} s wall, {min(cpus):.3f} s cpu for {stage_s:.1f} s of "
              f"stage time = {stage_s / min(walls):.0f}x real time")
    print(f"  overlapped / serial speed-up {best[False] / best[True]:.2f}x on {os.cpu_count()} cores")
    exposure_peer(stage, b, args.repeat)
    if args.hour:
        hour_memory(env)
    return 0


def exposure_peer(stage, b, repeat: int) -> None:
    """Section 3: the sites' waits against fixed dwells of the same mean length."""
    import re

    from maglevctl.pipeline import build
    from maglevctl.run.runner import execute

    sp = b.setpoints
    waits = [e for e in sp.exposures if not e.fixed]
    if not waits:
        print("exposures: the program has no expose= sites (nothing to compare)")
        return
    r = execute(stage, sp, seed=0)
    mean_s = (r.n_run - len(sp)) / len(waits) * stage.sample_period_s + waits[0].n_expose * stage.sample_period_s
    text = Path(b.program.statements[0].span.file).read_text(encoding="utf-8")
    dwell_text = re.sub(r"expose=[^ \n]+", f"dwell={mean_s * 1e3:.1f}ms", text)
    dwell_text = re.sub(r" (timeout|hold)=[^ \n]+", "", dwell_text)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "dwell.prog"
        p.write_text(dwell_text, encoding="utf-8")
        peer = build(p, stage).setpoints
    best = {"expose": 1e9, "dwell": 1e9}
    for _ in range(max(1, repeat)):
        for name, stream in (("expose", sp), ("dwell", peer)):
            t = time.perf_counter()
            res = execute(stage, stream, seed=0)
            best[name] = min(best[name], (time.perf_counter() - t) / (res.n_run * stage.sample_period_s))
    print(f"exposures: {len(waits)} sites waiting for in-position: {1 / best['expose']:.0f}x real time; the same sites "
          f"with a fixed {mean_s * 1e3:.1f} ms dwell: {1 / best['dwell']:.0f}x; "
          f"waits / dwells speed = {best['dwell'] / best['expose']:.2f}")


def _child_peak_mb(code: str, env) -> tuple[float, str]:
    """Peak RSS (MB) of a fresh child running ``code``, and its stdout."""
    out = subprocess.run([sys.executable, "-c", code + "\nimport resource, sys\n"
                          "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)"],
                         env=env, capture_output=True, text=True, check=True)
    return int(out.stderr.strip().splitlines()[-1]) / 1024.0, out.stdout


def hour_memory(env) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "hour.prog"
        # 4 x 100 sites at 5 mm pitch, 8 s dwell each: about one hour of stage time
        p.write_text("repeat 4 {\n grid cols=10 rows=10 pitch=5mm origin=(-25mm,-25mm) order=serpentine dwell=8s\n}\n")
        base, _ = _child_peak_mb("import maglevctl.sim, maglevctl.run.runner, maglevctl.pipeline", env)
        t = time.perf_counter()
        peak, out = _child_peak_mb(
            "import sys\nfrom maglevctl.cli import cli\n"
            f"try:\n    cli(['run', {str(p)!r}, '--json'], prog_name='maglevctl')\nexcept SystemExit:\n    pass", env)
        dt = time.perf_counter() - t
        j = json.loads(out)
        print(f"one-hour program: {j['duration_s']:.0f} s of stage time, {j['samples']:,} samples, {dt:.1f} s wall "
              f"({j['duration_s'] / dt:.0f}x real time)")
        print(f"  peak RSS {peak:.0f} MB, against {base:.0f} MB for the imports alone "
              f"(the whole stream as Setpoints would be {j['samples'] * 216 / 1e6:.0f} MB)")


if __name__ == "__main__":
    raise SystemExit(main())
