"""Run a program on the simulated stage and read the report as data.

Run:  python examples/run_report.py [PROGRAM]   (default: programs/wafer.prog)
"""

import sys
from pathlib import Path

from maglevctl import run_program
from maglevctl.diagnostics import DiagnosticError

ROOT = Path(__file__).resolve().parent.parent


def main(path: str = str(ROOT / "programs" / "wafer.prog")) -> int:
    try:
        run = run_program(path, seed=0)
    except DiagnosticError:
        print("program violates a limit; run `maglevctl check` for the diagnostics")
        return 1
    r = run.result
    rms, mx = r.overall.rms, r.overall.max
    print(f"{path}: {(r.n_run - 1) * r.period_s:.3f} s, x error rms {rms[0] * 1e9:.1f} nm, max {mx[0] * 1e9:.1f} nm")
    print(f"  coil power mean {r.power.mean_W:.2f} W = {r.power.w_per_n:.3f} W/N")
    worst = max(r.by_statement.items(), key=lambda kv: kv[1].max[1])
    st = r.statements[worst[0]] if worst[0] >= 0 else None
    print(f"  worst y error on line {st.span.line if st else '-'}: {st.text if st else '(end hold)'!r}, "
          f"{worst[1].max[1] * 1e9:.1f} nm")
    ex = r.exposure
    if ex and ex.sites:
        report = run.report()  # the same figures as data, as `maglevctl run --json` prints them
        print(f"  {report['verdict']}; {ex.sites_per_hour:.0f} sites/h in spec, wafer time {ex.wafer_time_s:.2f} s")
    return 0 if run.ok else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
