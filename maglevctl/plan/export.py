"""Write a :class:`~maglevctl.plan.sample.Setpoints` stream to .npz or .csv, atomically.

* ``.npz``: the members of plan/streamformat.py: per sample t, pos, vel, acc, jerk (SI,
  axis order x y z theta psi phi), line, stmt, iteration, site, approach; the statement
  table (so `maglevctl run` reports a stream by statement) and the exposure table (where
  each site waits for in-position and exposes).
* ``.csv``: header ``t_s, x_m, y_m, z_m, theta_rad, psi_rad, phi_rad, vx_mps, ...,
  jphi_radps3, line, site, exposure``, then one row per sample (17 significant digits).
  ``site`` is the exposure site index (-1 none); ``exposure`` is 1 on the samples of an
  ``expose=`` exposure (the stage waits for in-position before the first of them, for as
  long as it takes: the plan has no samples for that wait), 2 on those of a fixed ``dwell=``
  (the shutter opens inside it), 0 elsewhere.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from maglevctl.io import atomic_path
from maglevctl.plan.exposure import table as exposure_table
from maglevctl.plan.streamformat import PER_SAMPLE, STATEMENT_TABLE
from maglevctl.stage.description import AXES

_LIN = ("x", "y", "z")


def csv_header() -> list[str]:
    cols = ["t_s"]
    for prefix, unit_l, unit_a in (("", "m", "rad"), ("v", "mps", "radps"), ("a", "mps2", "radps2"),
                                   ("j", "mps3", "radps3")):
        cols += [f"{prefix}{a}_{unit_l if a in _LIN else unit_a}" for a in AXES]
    return cols + ["line", "site", "exposure"]


def statement_table(statements) -> dict[str, np.ndarray]:
    """Unicode/int arrays naming each statement (streamformat.STATEMENT_TABLE); loadable without pickle."""
    values = {"statement_file": [s.span.file for s in statements], "statement_line": [s.span.line for s in statements],
              "statement_text": [s.text for s in statements]}
    return {k: np.array(values[k], dtype=dt) for k, dt in STATEMENT_TABLE.items()}


BLOCK = 250_000  # samples written per block: long streams never sit in memory whole


def _block_arrays(c) -> dict[str, np.ndarray]:
    n = len(c.t)
    return {"t": c.t, "pos": c.pos, "vel": c.vel, "acc": c.acc, "jerk": c.jerk, "line": c.line, "stmt": c.stmt,
            "iteration": c.iteration, "site": c.site,
            "approach": c.approach if c.approach is not None else np.zeros(n, bool)}


def _exposure_column(exposures, a: int, n: int) -> np.ndarray:
    """(n,) the csv's ``exposure`` code of samples a .. a + n - 1 (module docstring)."""
    out = np.zeros(n)
    for e in exposures:
        lo, hi = max(e.sample, a), min(e.end, a + n)
        if lo < hi:
            out[lo - a:hi - a] = 2.0 if e.fixed else 1.0
    return out


def write_stream(sp, path) -> None:
    """Write ``sp`` (Setpoints, or LazySetpoints for long programs) atomically.

    The stream is sampled and written block by block: each .npz member is a .npy file in
    the zip archive, appended to a scratch file block by block, so memory stays at one block.
    """
    import tempfile
    import zipfile

    path = Path(path)
    N = len(sp)
    if path.suffix.lower() == ".npz":
        cols = PER_SAMPLE
        with tempfile.TemporaryDirectory(dir=path.parent or ".") as scratch:
            files = {k: open(Path(scratch) / f"{k}.npy", "wb") for k in cols}
            try:
                for k, (sh, dt) in cols.items():
                    np.lib.format.write_array_header_1_0(
                        files[k], {"descr": np.lib.format.dtype_to_descr(dt), "fortran_order": False, "shape": (N, *sh)})
                for a in range(0, N, BLOCK):  # appended in order: plain writes, no mapping
                    for k, v in _block_arrays(sp.chunk(a, a + BLOCK)).items():
                        files[k].write(np.ascontiguousarray(v, dtype=cols[k][1]).tobytes())
            finally:
                for fh in files.values():
                    fh.close()
            table = statement_table(sp.statements)
            table.update(exposure_table(sp.exposures))  # the sites' triggers travel with the stream
            with atomic_path(path) as tmp:
                with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
                    for k in cols:
                        zf.write(Path(scratch) / f"{k}.npy", arcname=f"{k}.npy")
                    for k, v in table.items():
                        with zf.open(f"{k}.npy", "w", force_zip64=True) as fh:
                            np.lib.format.write_array(fh, v, allow_pickle=False)
        return
    if path.suffix.lower() == ".csv":
        with atomic_path(path) as tmp:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(",".join(csv_header()) + "\n")
                fmt = ",".join(["%.17g"] * 25) + ",%d,%d,%d"
                for a in range(0, N, BLOCK):
                    c = sp.chunk(a, a + BLOCK)
                    full = np.column_stack([c.t, c.pos, c.vel, c.acc, c.jerk, c.line.astype(np.float64),
                                            c.site.astype(np.float64), _exposure_column(sp.exposures, a, len(c))])
                    np.savetxt(fh, full, fmt=fmt)
        return
    raise ValueError(f"unknown stream format '{path.suffix}' (use .npz or .csv)")
