"""Benchmark: what the control gives the stepper, move plus settle per site (issue 10).

    PYTHONPATH=. python benchmarks/bench_control.py [PROGRAM] [--learn N] [--seed S]

Runs PROGRAM (default programs/wafer.prog) on the simulated loop, noise on, once per way of
controlling it, and prints per site the move (end of the previous exposure to the end of
the planned move), the settle (end of move to shutter open, the hold included) and their
sum, side by side:

- the move alone: the planned move with no wait at all, the limit;
- the linear model (what ``check`` predicts with M a feedforward): its residual settle;
- feedback only (the paper's loop), M a feedforward, M a plus the commutation-lag term
  (``--feedforward``), and predicted commutation with M a;
- a plant 2 % heavier than the controller's model (examples/heavy.toml's mass alone): the
  compensated feedforward, then after N learning trials (``run --learn N``).

The figures are the stage's own (simulated seconds), not the machine's speed; every row
comes from the same run of this script. The last column is sites per hour counting move,
settle and exposure.

Then, without noise (``--ideal``), the tracking error of programs/circle.prog and
programs/backforth.prog for each way, beside the linear model's with M a feedforward (no
commutation at all: what is left is the loop's own residual).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from maglevctl.api import load  # noqa: E402
from maglevctl.check.predict import predict  # noqa: E402
from maglevctl.run.learn import learn  # noqa: E402
from maglevctl.run.runner import execute  # noqa: E402
from maglevctl.stage import load_stage  # noqa: E402
from maglevctl.stage.description import from_dict, to_dict  # noqa: E402


def _heavier(stage, factor: float):
    d = to_dict(stage)
    d["mass"]["mass_kg"] = stage.mass.mass_kg * factor
    return from_dict(d, f"mass x {factor:g}")


def _row(name: str, sites, expose_s: np.ndarray) -> str:
    """One line: mean and max of move, settle and their sum (ms), and sites per hour."""
    move = np.array([s.move_s for s in sites])
    settle = np.array([np.nan if s.settle_s is None else s.settle_s for s in sites])
    total = move + settle
    per_site = np.nanmean(total + expose_s)
    missing = int(np.isnan(settle).sum())
    note = f"  ({missing} never settled)" if missing else ""
    return (f"  {name:<44} {1e3 * np.nanmean(move):8.1f} {1e3 * np.nanmean(settle):9.2f} "
            f"{1e3 * np.nanmax(settle):9.2f} {1e3 * np.nanmean(total):9.1f} {3600 / per_site:8.0f}{note}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program", nargs="?", default=str(ROOT / "programs" / "wafer.prog"))
    ap.add_argument("--learn", type=int, default=5, help="learning trials under the mismatch")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    stage = load_stage()
    heavy = _heavier(stage, 1.02)
    sp = load(args.program, stage).stream
    exposures = [e for e in sp.exposures if not e.fixed]
    if not exposures:
        print(f"{args.program}: no site waits for in-position (expose=); nothing to settle")
        return 2
    expose_s = np.array([e.n_expose * sp.sample_period_s for e in exposures])
    t0 = time.perf_counter()
    rows = []
    lin = predict(stage, sp, feedforward=True)
    runs = {
        "feedback only (the paper's loop)": dict(feedforward=False),
        "feedforward M a": dict(feedforward="ma"),
        "feedforward M a + lag term (--feedforward)": dict(feedforward="full"),
        "predicted commutation + M a": dict(feedforward="ma", commutation="predicted"),
        "plant 2 % heavier, --feedforward": dict(feedforward="full", plant=heavy),
    }
    results = {name: execute(stage, sp, seed=args.seed, **kw).sites for name, kw in runs.items()}
    learned = learn(stage, sp, args.learn, plant=heavy, seed=args.seed, feedforward="full")
    wall = time.perf_counter() - t0
    print(f"{Path(args.program).name}: {len(exposures)} sites, window +-50 nm, noise on (seed {args.seed}); "
          f"move and settle per site in simulated ms")
    print(f"  {'':<44} {'move':>8} {'settle':>9} {'max':>9} {'total':>9} {'sites/h':>8}")
    move = np.array([s.move_s for s in lin.sites])
    per = np.mean(move + expose_s)
    rows.append(f"  {'move alone (the limit)':<44} {1e3 * move.mean():8.1f} {0.0:9.2f} {0.0:9.2f} "
                f"{1e3 * move.mean():9.1f} {3600 / per:8.0f}")
    rows.append(_row("linear model, M a (check's prediction)", lin.sites, expose_s))
    for name, sites in results.items():
        rows.append(_row(name, sites, expose_s))
    rows.append(_row(f"plant 2 % heavier, after {args.learn} learning trials", learned.trials[-1].result.sites, expose_s))
    print("\n".join(rows))
    per_trial = [np.mean([s.settle_s for s in t.result.sites if s.settle_s is not None]) for t in learned.trials]
    print("  learning, mean settle per trial (ms): " + ", ".join(f"{1e3 * v:.2f}" for v in per_trial))
    print(f"  ({len(runs) + len(learned.trials)} runs in {wall:.1f} s wall)")
    for prog in ("circle.prog", "backforth.prog"):
        _paths(stage, ROOT / "programs" / prog)
    return 0


def _paths(stage, program: Path) -> None:
    """Max and rms planar tracking error (true pose minus setpoint) of an ideal run per mode."""
    from maglevctl.physics.feedforward import aligned_feedforward
    from maglevctl.physics.model import Model
    from maglevctl.sim import simulate

    sp = load(program, stage).stream
    modes = {"feedback only": dict(feedforward=False), "M a": dict(feedforward="ma"),
             "M a + lag term": dict(feedforward="full"),
             "predicted commutation + M a": dict(feedforward="ma", commutation="predicted")}
    print(f"{program.name}, ideal: tracking error in nm (max over x and y; rms of the planar error)")
    print(f"  {'':<44} {'max':>10} {'rms':>10}")
    ma = aligned_feedforward(sp.acc, stage.controllers.computation_delay_samples) @ Model.of(stage).mass.T
    e = simulate(stage, sp.pos, linear=True, feedforward=True, ref_wrench=ma).true - sp.pos
    print(f"  {'linear model, M a':<44} {1e9 * np.abs(e[:, :2]).max():10.3f} "
          f"{1e9 * np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1))):10.3f}")
    for name, kw in modes.items():
        o = execute(stage, sp, ideal=True, **kw).overall
        mx = max(o.max[0], o.max[1])
        rms = float(np.hypot(o.rms[0], o.rms[1]))
        print(f"  {name:<44} {1e9 * mx:10.3f} {1e9 * rms:10.3f}")


if __name__ == "__main__":
    sys.exit(main())
