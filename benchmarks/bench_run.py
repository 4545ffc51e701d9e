"""End-to-end `maglevctl run` figures (issue 4): wall time of the main job, simulation speed
inside run, and the peak memory of a one-hour program.

Run:  python benchmarks/bench_run.py [--hour]

Prints, for `maglevctl run programs/wafer.prog` in a fresh process, the wall time (start-up,
JIT cache load, compile, check, simulation, report) against `maglevctl check` on the same
program, the ratio, and the simulated-to-wall speed. With --hour it also runs a one-hour
step-and-repeat program and prints the peak resident memory against a plain `import
maglevctl.sim` process.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed(args: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "maglevctl", *args], cwd=ROOT, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if out.returncode not in (0, 1):
        raise SystemExit(out.stderr)
    return dt, out.stdout


def peak_rss_mb(code: str) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(after, before) / 1024.0


def main() -> None:
    prog = "programs/wafer.prog"
    timed(["run", prog])  # warm the JIT cache and the OS file cache
    run_s = min(timed(["run", prog])[0] for _ in range(3))
    check_s = min(timed(["check", prog])[0] for _ in range(3))
    _, js = timed(["run", prog, "--json"])
    j = json.loads(js)
    print(f"maglevctl run {prog}: {run_s:.3f} s wall end to end (best of 3; target <= 2 s)")
    print(f"maglevctl check {prog}: {check_s:.3f} s wall; run / check = {run_s / check_s:.2f}x")
    print(f"  simulated {j['duration_s']:.1f} s of stage time; in-process run {j['wall_s']:.3f} s "
          f"= {j['duration_s'] / j['wall_s']:.0f}x real time")
    if "--hour" in sys.argv:
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "hour.prog"
            # 10 x 10 sites, 8 s dwell each plus moves: about one hour of stage time
            p.write_text("repeat 4 {\n grid cols=10 rows=10 pitch=5mm origin=(-25mm,-25mm) order=serpentine dwell=8s\n}\n")
            base = peak_rss_mb("import maglevctl.sim, maglevctl.run, maglevctl.pipeline")
            code = ("import sys; from maglevctl.cli import main; sys.argv=['maglevctl','run','%s','--json']; "
                    "main()" % p)
            t0 = time.perf_counter()
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
            peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
            dt = time.perf_counter() - t0
            jh = json.loads(out.stdout)
            print(f"one-hour program: {jh['duration_s']:.0f} s of stage time, {jh['samples']:,} samples, "
                  f"{dt:.1f} s wall; peak RSS {peak:.0f} MB (imports alone {base:.0f} MB; "
                  f"whole stream in memory would be {jh['samples'] * 216 / 1e6:.0f} MB of setpoints)")
            _ = before


if __name__ == "__main__":
    main()
