"""Write a :class:`~maglevctl.plan.sample.Setpoints` stream to .npz or .csv, atomically.

* ``.npz``: arrays t (N,), pos, vel, acc, jerk (N, 6) in SI units, axis order
  x y z theta psi phi, line (N,) the source line per sample, plus stmt, iteration, site,
  and the statement table (statement_file, statement_line, statement_text: one entry per
  stmt index, plain unicode arrays, so `maglevctl run` reports a stream by statement).
* ``.csv``: header ``t_s, x_m, y_m, z_m, theta_rad, psi_rad, phi_rad, vx_mps, ...,
  jphi_radps3, line``, then one row per sample (17 significant digits).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from maglevctl.io import atomic_path
from maglevctl.stage.description import AXES

_LIN = ("x", "y", "z")


def csv_header() -> list[str]:
    cols = ["t_s"]
    for prefix, unit_l, unit_a in (("", "m", "rad"), ("v", "mps", "radps"), ("a", "mps2", "radps2"),
                                   ("j", "mps3", "radps3")):
        cols += [f"{prefix}{a}_{unit_l if a in _LIN else unit_a}" for a in AXES]
    return cols + ["line"]


def statement_table(statements) -> dict[str, np.ndarray]:
    """Unicode/int arrays naming each statement; loadable without pickle."""
    return {
        "statement_file": np.array([s.span.file for s in statements], dtype=str),
        "statement_line": np.array([s.span.line for s in statements], dtype=np.int32),
        "statement_text": np.array([s.text for s in statements], dtype=str),
    }


def write_stream(sp, path) -> None:
    path = Path(path)
    if path.suffix.lower() == ".npz":
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, t=sp.t, pos=np.ascontiguousarray(sp.pos), vel=np.ascontiguousarray(sp.vel),
                         acc=np.ascontiguousarray(sp.acc), jerk=np.ascontiguousarray(sp.jerk),
                         line=sp.line, stmt=sp.stmt, iteration=sp.iteration, site=sp.site,
                         approach=sp.approach if sp.approach is not None else np.zeros(len(sp.t), bool),
                         **statement_table(sp.statements))
        return
    if path.suffix.lower() == ".csv":
        data = np.column_stack([sp.t, sp.pos, sp.vel, sp.acc, sp.jerk])
        with atomic_path(path) as tmp:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(",".join(csv_header()) + "\n")
                fmt = ",".join(["%.17g"] * data.shape[1]) + ",%d"
                full = np.column_stack([data, sp.line.astype(np.float64)])
                np.savetxt(fh, full, fmt=fmt)
        return
    raise ValueError(f"unknown stream format '{path.suffix}' (use .npz or .csv)")
