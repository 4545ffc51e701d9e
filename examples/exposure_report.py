"""Step-and-repeat on the model: what check predicts against what run measures, per site.

Run:  python examples/exposure_report.py [PROGRAM]   (default: programs/wafer.prog)

For the program's sites it prints the mean and largest settle time (end of move to shutter
open) and the program's length, as predicted by the linear closed loop (check/predict.py),
as run on the full model without noise (--ideal), and with noise (seed 0); each without and
with the acceleration feedforward; then MA and MSD over the exposures of the noisy runs.
"""

import sys
from pathlib import Path

import numpy as np

from maglevctl.api import load, run_program
from maglevctl.check.predict import predict
from maglevctl.diagnostics import DiagnosticError
from maglevctl.run.exposure import summarise
from maglevctl.stage import load_stage

ROOT = Path(__file__).resolve().parent.parent


def settle_ms(sites) -> tuple[float, float]:
    s = [x.settle_s for x in sites if x.settle_s is not None]
    return (1e3 * float(np.mean(s)), 1e3 * float(np.max(s))) if s else (float("nan"), float("nan"))


def main(path: str = str(ROOT / "programs" / "wafer.prog")) -> int:
    stage = load_stage()
    try:
        prog = load(path, stage)  # compiled and checked once, run four times below
    except DiagnosticError:
        print("program violates a limit; run `maglevctl check` for the diagnostics")
        return 1
    T = stage.sample_period_s
    print(f"{path}: {len(prog.stream.exposures)} exposures")
    print(f"  {'':40} {'settle mean ms':>14} {'max ms':>8} {'length s':>9} {'in spec':>8}")
    for ff in (False, True):
        tag = "feedforward" if ff else "feedback only"
        p = predict(stage, prog.stream, feedforward=ff)
        rows = [("check's linear prediction", p.sites, p.samples),
                ("run --ideal", *_run(stage, prog, ff, ideal=True)),
                ("run (noise, seed 0)", *_run(stage, prog, ff, ideal=False))]
        for name, sites, n in rows:
            mean, top = settle_ms(sites)
            ex = summarise(sites, T)
            print(f"  {name + ', ' + tag:40} {mean:14.1f} {top:8.1f} {(n - 1) * T:9.3f} {ex.exposed:>4}/{ex.sites}")
        ex = summarise(rows[-1][1], T)
        print(f"    noisy run, {tag}: |MA x| mean {ex.ma['x'].mean * 1e9:.2f} nm, max {ex.ma['x'].max * 1e9:.2f} nm; "
              f"MSD x mean {ex.msd['x'].mean * 1e9:.2f} nm; {ex.sites_per_hour:.0f} sites/h")
    return 0


def _run(stage, prog, ff, ideal):
    r = run_program(prog, stage, seed=0, ideal=ideal, feedforward=ff).result
    return r.sites, r.n_run


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
