"""The stream ``.npz`` format: which members a compiled stream holds, their dtypes and the
most bytes of each. plan/export.py writes exactly these, plan/load.py reads only these (with
npzio.read_npz, which adds its archive-wide caps: members, directory, inflated bytes).

Members, each a ``.npy`` file of the zip archive, never pickled:

* per sample, N rows (``PER_SAMPLE``): ``t`` (N,) float64 s on the stage's sample clock;
  ``pos``, ``vel``, ``acc``, ``jerk`` (N, 6) float64 in SI units, axis order x y z theta psi
  phi; ``line``, ``stmt``, ``iteration``, ``site`` (N,) int32, -1 for none; ``approach`` (N,)
  bool. ``t`` and ``pos`` are required (``REQUIRED``), the rest optional when made by hand.
* the statement table (``STATEMENT_TABLE``), one entry per ``stmt`` index:
  ``statement_file`` and ``statement_text`` unicode, ``statement_line`` int32. All three or
  none.
* the exposure table (``EXPOSURE_TABLE``, plan/exposure.py's TABLE_KEYS), one row per site:
  (K,) int64 / float64 columns and the MA, MSD specs (K, 6) float64. All or none.

A new member is added here, and export.py and load.py follow.
"""

from __future__ import annotations

import numpy as np

from maglevctl.plan.compile import MAX_SAMPLES
from maglevctl.plan.exposure import TABLE_KEYS as EXPOSURE_TABLE

_F8, _I4 = np.dtype(np.float64), np.dtype(np.int32)

PER_SAMPLE: dict[str, tuple[tuple, np.dtype]] = {
    "t": ((), _F8), "pos": ((6,), _F8), "vel": ((6,), _F8), "acc": ((6,), _F8), "jerk": ((6,), _F8),
    "line": ((), _I4), "stmt": ((), _I4), "iteration": ((), _I4), "site": ((), _I4),
    "approach": ((), np.dtype(bool)),
}
"""name -> (shape after the N samples, dtype written)."""

REQUIRED = ("t", "pos")
KINEMATICS = ("pos", "vel", "acc", "jerk")
"""The (N, 6) members, read by row blocks on demand (npzio.StoredRows), never whole."""

STATEMENT_TABLE: dict[str, np.dtype] = {"statement_file": np.dtype(str), "statement_line": _I4,
                                        "statement_text": np.dtype(str)}

TABLE_CAP_BYTES = 64 << 20
MEMBER_CAPS: dict[str, int] = {**{k: (MAX_SAMPLES + 1) * 6 * 8 + 4096 for k in PER_SAMPLE},
                               **{k: TABLE_CAP_BYTES for k in (*STATEMENT_TABLE, *EXPOSURE_TABLE)}}
"""The most bytes of each member: a sample row of (N, 6) float64 at the planner's cap
(MAX_SAMPLES + 1 samples) for the per-sample members, 64 MB for the statement and exposure
tables. A member not named here is never read."""
