"""Benchmark: `maglevctl sweep` on each executor, in the same run (issue 16).

    PYTHONPATH=. python benchmarks/bench_sweep.py [--samples 64] [--workers 2] [PROGRAM]

64 samples (mass.mass_kg=5.91kg±2%, noise.seed=0..1000, --feedforward) of a short
step-and-repeat program (a 3 x 3 grid at 2 mm pitch, 20 ms exposures; or PROGRAM) on
serial, processes and a dask LocalCluster (loopback, single-threaded workers), one after
another in this process, each writing its Parquet file as the CLI does. Serial is the peer:
the others are printed as ratios against it, and their rows are checked equal to its rows.

Per executor:
- wall: from the call to the last row, including starting the workers (processes,
  cluster), each worker compiling the program and loading the compiled loop;
- first row: how long until the first sample came back (start-up);
- sample: the mean time a worker spent in one sample (run_sample: simulation, report,
  figures), from the rows' wall_s;
- overhead per sample: wall x workers / N - sample: the worker time per sample that went
  to anything but samples (start-up, scheduling, transfer, idle workers at the end, the
  Parquet writes), amortised over the N samples;
- steady overhead: the same after the first row, (wall - first row) x workers / (N - 1)
  - sample: what each further sample costs beyond its own run once the workers are up.
On a shared machine the absolute figures move from run to run (docs/performance.md); the
ratios in one run are what to compare.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SHORT = """# 3 x 3 step and repeat at 2 mm pitch, 20 ms exposures
spec ma_xy=60nm msd_xy=25nm
grid cols=3 rows=3 pitch=2mm origin=(-2mm,-2mm) order=serpentine expose=20ms settle=50nm
"""
VARY = ["mass.mass_kg=5.91kg±2%", "noise.seed=0..1000"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program", nargs="?", default=None)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv)

    from maglevctl.pipeline import build
    from maglevctl.stage import load_stage
    from maglevctl.stage.description import to_dict
    from maglevctl.sweep import driver
    from maglevctl.sweep.sample import RunOptions
    from maglevctl.sweep.spec import parse_all
    from maglevctl.sweep.worker import Job, file_sha256
    from maglevctl.units import LENGTH, parse_quantity

    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep."))
    prog = Path(args.program) if args.program else tmp / "short.prog"
    if not args.program:
        prog.write_text(SHORT)
    stage = load_stage()
    b = build(prog, stage)
    assert b.check.ok, "the program does not pass its check"
    nominal = to_dict(stage)
    job = Job(str(prog.resolve()), file_sha256(prog), nominal, stage.source,
              RunOptions(feedforward=True, settle_m=parse_quantity("50nm", LENGTH)))
    sweep = driver.Sweep(job, parse_all(VARY, nominal), args.samples, 0)
    plan_s = len(b.stream) * stage.sample_period_s
    print(f"bench_sweep: {args.samples} samples of {prog.name} ({plan_s:.2f} s of plan per sample, "
          f"{len(b.stream.exposures)} sites), --vary {' --vary '.join(VARY)} --feedforward; {os.cpu_count()} cores")

    results = {}
    for executor in ("serial", "processes", "dask"):
        first: list[float] = []
        t0 = time.perf_counter()

        def on_row(row, t0=t0, first=first):
            if not first:
                first.append(time.perf_counter() - t0)

        out = driver.run(sweep, executor, workers=None if executor == "serial" else args.workers,
                         out=tmp / f"{executor}.parquet", stream=b.stream if executor == "serial" else None,
                         on_row=on_row)
        wall = time.perf_counter() - t0
        assert not out.failed, out.failed
        w = 1 if executor == "serial" else args.workers
        sample = sum(r["wall_s"] for r in out.rows) / len(out.rows)
        results[executor] = {"wall": wall, "first": first[0], "sample": sample, "workers": w,
                             "overhead": wall * w / args.samples - sample,
                             "steady": (wall - first[0]) * w / max(args.samples - 1, 1) - sample, "rows": out.results(),
                             "worker_names": len({r["worker"] for r in out.rows})}
    ref = results["serial"]
    print(f"  {'executor':<10} {'workers':>7} {'wall s':>7} {'first row s':>11} {'sample ms':>9} "
          f"{'overhead ms':>11} {'steady ms':>9} {'speed-up':>8} {'overhead':>8} {'steady':>7}  rows")
    print(f"  {'':<10} {'':>7} {'':>7} {'':>11} {'':>9} {'per sample':>11} {'per sample':>9} "
          f"{'(wall)':>8} {'ratio':>8} {'ratio':>7}")

    def ratio(a: float, b: float) -> str:
        return f"{a / b:.2f}x" if b > 0 else "-"

    for name, r in results.items():
        same = "peer" if name == "serial" else ("same" if r["rows"] == ref["rows"] else "DIFFER")
        print(f"  {name:<10} {r['workers']:>7} {r['wall']:>7.2f} {r['first']:>11.2f} {r['sample'] * 1e3:>9.1f} "
              f"{r['overhead'] * 1e3:>11.1f} {r['steady'] * 1e3:>9.1f} {ref['wall'] / r['wall']:>7.2f}x "
              f"{ratio(r['overhead'], ref['overhead']):>8} {ratio(r['steady'], ref['steady']):>7}  {same}"
              + (f" ({r['worker_names']} workers ran samples)" if name != "serial" else ""))
    return 0 if all(r["rows"] == ref["rows"] for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
