"""Benchmark: the maglevctl 5 kHz loop against scipy.signal.dlsim, 1,000,000 periods each.

    PYTHONPATH=. python benchmarks/bench_sim.py [--steps N] [--repeat K]

1. Linear mode (exactly LTI) vs dlsim on the same closed loop (six axes, block-diagonal
   state space built from controllers.biquads, the delay and plant.zoh_axis): both times,
   the ratio, and the agreement (max error / max response per axis). The maglevctl figure is
   the best of 3 after one untimed run of the same size: the first touch of the 256 MB of
   records costs this VM ~0.6 s of page faults, which is not the loop's time.
2. The full nonlinear loop with noise: recording every sample (decimate=1; cold = first run
   of its kind, then best of 3) and with decimate=N (summaries only, best of N). Wall and
   process CPU time: on a shared machine the CPU time is the fairer figure. Last, the loop
   alone as `maglevctl run` drives it, with its thread's CPU time per period (the figure
   docs/performance.md compares kernel versions by) and its ratio to dlsim in the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy import signal
from scipy.linalg import block_diag

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from sim_helpers import closed_loop_ss  # noqa: E402

from maglevctl.sim import Simulator  # noqa: E402
from maglevctl.stage import load_stage  # noqa: E402
from maglevctl.stage.description import AXES  # noqa: E402


def reference(stage, n: int) -> np.ndarray:
    """(n, 6): a 24.8 mm/s-class y sweep with small steps and sines on every axis."""
    T = stage.sample_period_s
    t = np.arange(n) * T
    ref = np.tile(np.asarray(stage.home.pose, dtype=float), (n, 1))
    ref[:, 0] += 5e-6 * np.sign(np.sin(2 * np.pi * 0.5 * t))
    ref[:, 1] += 0.04 * np.sin(2 * np.pi * t / 10.0)  # peak 25 mm/s
    ref[:, 2] += 10e-6 * np.sin(2 * np.pi * 2.0 * t)
    ref[:, 3] += 50e-6 * np.sin(2 * np.pi * 1.3 * t)
    ref[:, 4] += 40e-6 * np.sin(2 * np.pi * 0.7 * t)
    ref[:, 5] += 100e-6 * np.sin(2 * np.pi * 0.3 * t)
    return ref


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def best_of(k: int, fn):
    """(last result, best wall, best cpu) of k timed calls."""
    best_w = best_c = float("inf")
    out = None
    for _ in range(k):
        out = None  # free the previous result before the next run
        out, w, c = timed(fn)
        best_w, best_c = min(best_w, w), min(best_c, c)
    return out, best_w, best_c


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5, help="best of N for the summaries-only run")
    args = ap.parse_args(argv)
    n = args.steps
    stage = load_stage()
    ref = reference(stage, n)
    home = np.asarray(stage.home.pose)
    real_s = n * stage.sample_period_s

    t0 = time.perf_counter()
    Simulator(stage).run(ref[:10])  # compile or load the cache
    Simulator(stage, linear=True).run(ref[:10])
    print(f"kernel load/compile: {time.perf_counter() - t0:.2f} s")

    # ---- 1. linear mode vs dlsim ---------------------------------------------------------
    Simulator(stage, linear=True).run(ref)  # untimed: first touch of the record memory
    res, w_sim, c_sim = best_of(3, lambda: Simulator(stage, linear=True).run(ref))
    blocks = [closed_loop_ss(stage, a) for a in AXES]
    A = block_diag(*[b[0] for b in blocks])
    B = block_diag(*[b[1] for b in blocks])
    C = block_diag(*[b[2][:1] for b in blocks])  # position outputs
    D = np.zeros((6, 6))
    (_, y, _), w_ds, c_ds = timed(lambda: signal.dlsim((A, B, C, D, stage.sample_period_s), ref - home))
    q = res.true - home
    rel = np.max(np.abs(q - y), axis=0) / np.max(np.abs(y), axis=0)
    print(f"linear closed loop, {n} periods ({real_s:.0f} s of stage time):")
    print(f"  maglevctl (linear mode, best of 3) wall {w_sim:.3f} s  cpu {c_sim:.3f} s")
    print(f"  scipy.signal.dlsim      wall {w_ds:.3f} s  cpu {c_ds:.3f} s")
    print(f"  ratio dlsim / maglevctl wall {w_ds / w_sim:.1f}x  cpu {c_ds / c_sim:.1f}x")
    print("  agreement max|dq| / max|q| per axis: " + "  ".join(f"{a} {r:.1e}" for a, r in zip(AXES, rel)))
    ok = bool(np.all(rel < 1e-9))
    print(f"  agree to 1e-9: {'yes' if ok else 'NO'}")

    # ---- 2. full nonlinear loop with noise -------------------------------------------------
    del res, y
    print(f"full nonlinear loop with noise, {n} periods:")
    r_cold, w_cold, c_cold = timed(lambda: Simulator(stage).run(ref))
    print(f"  recording every sample, cold memory  wall {w_cold:.3f} s  cpu {c_cold:.3f} s"
          f"  ({real_s / w_cold:.0f}x real time)")
    del r_cold
    r, w_rec, c_rec = best_of(3, lambda: Simulator(stage).run(ref))
    print(f"  recording every sample, best of 3    wall {w_rec:.3f} s  cpu {c_rec:.3f} s"
          f"  ({real_s / w_rec:.0f}x real time)")
    print(f"    tracking error rms (true - ref): y {r.summary.true_err_rms[1] * 1e9:.0f} nm,"
          f" x {r.summary.true_err_rms[0] * 1e9:.1f} nm; mean power {r.summary.power_mean_W:.2f} W,"
          f" faults {len(r.faults)}")
    del r
    k = max(1, args.repeat)
    _, best_w, best_c = best_of(k, lambda: Simulator(stage, decimate=n).run(ref))
    print(f"  decimate={n} (summaries only), best of {k}  wall {best_w:.3f} s  cpu {best_c:.3f} s"
          f"  ({real_s / best_w:.0f}x real time)")
    # as `maglevctl run` drives it: the noise drawn ahead (on the other core), error sums left
    # to the caller (the runner reduces the recorded error per statement)
    loop_w = loop_c = noise_w = float("inf")
    for _ in range(k):
        sim = Simulator(stage, decimate=n, error_summary=False)
        t = time.perf_counter()
        nz = sim.draw_noise(n)
        noise_w = min(noise_w, time.perf_counter() - t)
        t, c = time.perf_counter(), time.thread_time()
        sim.run(ref, noise=nz)
        loop_w = min(loop_w, time.perf_counter() - t)
        loop_c = min(loop_c, time.thread_time() - c)
    print(f"  loop alone (noise drawn ahead, no error sums), best of {k}  wall {loop_w:.3f} s"
          f"  ({real_s / loop_w:.0f}x real time), thread cpu {loop_c:.3f} s = {loop_c / n * 1e9:.0f} ns/period;"
          f" the noise block alone {noise_w:.3f} s")
    print(f"  loop alone against scipy's dlsim on the linear loop: {w_ds / loop_w:.1f}x (wall)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
