"""Compile a motion program to its 5 kHz setpoint stream and check it against the stage.

Run:  python examples/compile_program.py [PROGRAM]   (default: programs/circle.prog)
"""

import sys
from pathlib import Path

import numpy as np

from maglevctl.pipeline import build
from maglevctl.stage import load_stage

ROOT = Path(__file__).resolve().parent.parent


def main(path: str = str(ROOT / "programs" / "circle.prog")) -> int:
    stage = load_stage()  # the paper's stage; load_stage("my.toml") lays a file over it
    b = build(path, stage)  # source -> AST -> IR -> trajectory -> setpoints -> check
    sp = b.setpoints
    print(f"{path}: {len(sp)} samples, {b.check.duration_s:.3f} s, check {'ok' if b.check.ok else 'FAILED'}")
    speed = np.hypot(sp.vel[:, 0], sp.vel[:, 1])
    print(f"  peak planar speed {speed.max() * 1e3:.3f} mm/s (limit {stage.limits.planar_speed_mps * 1e3:.1f} mm/s)")
    print(f"  peak phase current {b.check.phase_current_A:.3f} A (limit {stage.coils.max_current_A} A)")
    # the trajectory is piecewise and can be evaluated anywhere, not only on the 5 kHz grid
    pos, vel, acc, jerk = b.trajectory.evaluate(np.array([0.5 * b.check.duration_s]))
    print(f"  pose at half time: x = {pos[0, 0] * 1e3:.4f} mm, y = {pos[0, 1] * 1e3:.4f} mm")
    return 0 if b.check.ok else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
