"""Drive the simulated closed loop with a 5 um step in x and measure the response.

Run:  python examples/simulate_step.py
Uses the library directly: any (N, 6) reference at 5 kHz can drive the loop.
"""

import numpy as np

from maglevctl.sim import simulate
from maglevctl.stage import load_stage


def main() -> None:
    stage = load_stage()
    T = stage.sample_period_s
    n = int(0.3 / T)  # 300 ms
    ref = np.tile(np.array(stage.home.pose), (n, 1))
    ref[int(0.01 / T):, 0] += 5e-6  # the paper's 5 um step in x at t = 10 ms
    for ideal in (True, False):
        res = simulate(stage, ref, ideal=ideal, seed=1)
        x = res.true[:, 0] - stage.home.pose[0]
        k0 = int(0.01 / T)
        over = (x[k0:].max() - 5e-6) / 5e-6 * 100
        rise = np.argmax(x[k0:] >= 0.9 * 5e-6) - np.argmax(x[k0:] >= 0.1 * 5e-6)
        print(f"{'ideal' if ideal else 'noisy'}: rise {rise * T * 1e3:.2f} ms, overshoot {over:.1f} %, "
              f"hover power {res.power[:k0].mean():.2f} W, final error {(x[-1] - 5e-6) * 1e9:+.1f} nm")


if __name__ == "__main__":
    main()
