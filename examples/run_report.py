"""Run a program on the simulated stage and read the report as data.

Run:  python examples/run_report.py [PROGRAM]   (default: programs/wafer.prog)
"""

import sys
from pathlib import Path

from maglevctl.pipeline import build
from maglevctl.run import execute, to_json
from maglevctl.stage import load_stage

ROOT = Path(__file__).resolve().parent.parent


def main(path: str = str(ROOT / "programs" / "wafer.prog")) -> int:
    stage = load_stage()
    b = build(path, stage)
    if not b.check.ok:
        print("program violates a limit; run `maglevctl check` for the diagnostics")
        return 1
    result = execute(stage, b.setpoints, seed=0)
    report = to_json(result, path, stage.source)
    tx = report["tracking"]["x"]
    print(f"{path}: {report['duration_s']:.3f} s, x error rms {tx['rms_m'] * 1e9:.1f} nm, max {tx['max_m'] * 1e9:.1f} nm")
    print(f"  coil power mean {report['power']['mean_W']:.2f} W = {report['power']['w_per_n']:.3f} W/N")
    worst = max(report["statements"], key=lambda s: s["tracking"]["y"]["max_m"])
    print(f"  worst y error on line {worst['line']}: {worst['text']!r}, {worst['tracking']['y']['max_m'] * 1e9:.1f} nm")
    ex = report["exposure"]
    if ex and ex["sites"]:
        print(f"  {report['verdict']}; {ex['sites_per_hour']:.0f} sites/h in spec, "
              f"wafer time {ex['wafer_time_s']:.2f} s")
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
