"""Comparing reports with saved ones across machines.

A noisy run is bit-reproducible on one machine (tests/test_sim_determinism.py), but not across
machines: the last bits of the compiled loop's arithmetic depend on the CPU (fused multiply-adds,
the maths library), and the DAC's quantisation turns a last-bit difference into another
realisation of the same noise. So a saved report is compared in two ways:

* ``same_figures``: a deterministic report (``check``, a run with ``--ideal``): every number to
  ``REL`` relative, everything else exactly. A physics change moves these figures.
* ``same_shape``: a noisy run: the same keys, list lengths, types and strings (the verdict,
  statuses, units), numbers not compared. Their statistics are tested elsewhere
  (tests/test_sim_noise.py, tests/test_run.py).
"""

from __future__ import annotations

import math
import re

REL = 1e-9
ABS = 1e-18  # below a femtometre: a figure that is zero to rounding
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _walk(a, b, path: str, numbers: bool, out: list) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            out.append(f"{path}: keys {sorted(set(a) ^ set(b))} in one only")
        for k in sorted(set(a) & set(b)):
            _walk(a[k], b[k], f"{path}.{k}", numbers, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: {len(a)} items, saved {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _walk(x, y, f"{path}[{i}]", numbers, out)
    elif isinstance(a, bool) or isinstance(b, bool) or a is None or b is None or isinstance(a, str):
        if a != b:
            out.append(f"{path}: {a!r}, saved {b!r}")
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if not numbers:
            return
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
            return
        if not math.isclose(a, b, rel_tol=REL, abs_tol=ABS):
            out.append(f"{path}: {a!r}, saved {b!r}")
    else:
        out.append(f"{path}: {type(a).__name__} {a!r}, saved {type(b).__name__} {b!r}")


def differences(got, saved, numbers: bool) -> list[str]:
    """Where ``got`` differs from ``saved`` (parsed JSON); numbers compared only with ``numbers``."""
    out: list[str] = []
    _walk(got, saved, "", numbers, out)
    return out


def mask_numbers(text: str) -> str:
    """``text`` with every number replaced by '#' and runs of spaces by one: its lines, words
    and units (a figure one digit longer moves its column's padding)."""
    return re.sub(r" +", " ", NUMBER.sub("#", text))
