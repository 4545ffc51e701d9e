"""Writing programs/wafer.prog's stream as CSV: `maglevctl compile -o wafer.csv` against the
writer it replaced (np.savetxt of every value to 17 significant digits, float64's repr),
measured in the same run on the same stream: the best of 3 wall times, the file sizes, and
the largest difference between the two files' values (at CSV_DIGITS significant digits).

Run: PYTHONPATH=. python benchmarks/bench_csv.py
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from maglevctl.pipeline import build
from maglevctl.plan.export import CSV_DIGITS, _exposure_column, csv_header, write_stream
from maglevctl.stage import load_stage

ROOT = Path(__file__).resolve().parent.parent


def repr_writer(sp, path) -> None:
    """The CSV writer before: np.savetxt, %.17g on every float."""
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(csv_header()) + "\n")
        fmt = ",".join(["%.17g"] * 25) + ",%d,%d,%d"
        for a in range(0, len(sp), 250_000):
            c = sp.chunk(a, a + 250_000)
            np.savetxt(fh, np.column_stack([c.t, c.pos, c.vel, c.acc, c.jerk, c.line.astype(float),
                                            c.site.astype(float), _exposure_column(sp.exposures, a, len(c))]), fmt=fmt)


def best_of(fn, n=3) -> float:
    best = math.inf
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    sp = build(str(ROOT / "programs" / "wafer.prog"), load_stage()).stream
    with tempfile.TemporaryDirectory() as d:
        old, new = Path(d) / "repr.csv", Path(d) / "wafer.csv"
        t_old = best_of(lambda: repr_writer(sp, old))
        t_new = best_of(lambda: write_stream(sp, new))
        a = np.loadtxt(old, delimiter=",", skiprows=1)
        b = np.loadtxt(new, delimiter=",", skiprows=1)
        rel = np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300), where=a != 0, initial=0.0)
        print(f"wafer.prog stream: {len(sp)} samples")
        print(f"repr writer (%.17g, np.savetxt): {t_old:.2f} s, {os.path.getsize(old) / 1e6:.1f} MB")
        print(f"write_stream ({CSV_DIGITS} digits):      {t_new:.2f} s, {os.path.getsize(new) / 1e6:.1f} MB")
        print(f"ratio repr / write_stream: {t_old / t_new:.1f}x time, "
              f"{os.path.getsize(old) / os.path.getsize(new):.2f}x size; largest relative difference {rel:.1e}")


if __name__ == "__main__":
    main()
