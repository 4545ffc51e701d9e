"""Buffers for the 5 kHz streams: several arrays cut from one allocation."""

from __future__ import annotations

import numpy as np


def carve(rows, shapes) -> tuple[np.ndarray, ...]:
    """C-contiguous float64 arrays of shape (rows[i], *shapes[i]), cut from one allocation.

    numpy marks a block of 4 MiB and more for transparent huge pages, so the first touch of
    the buffers costs a few 2 MiB faults instead of a thousand 4 KiB ones (the simulator's
    records for 50,000 samples are 5.2 MB; apart, each array stays under 4 MiB). Measured in
    the loop's thread: 2,672 -> 1,139 page faults for the first run of wafer.prog.
    """
    sizes = [int(r) * int(np.prod(sh, dtype=np.int64)) for r, sh in zip(rows, shapes)]
    flat = np.empty(sum(sizes))
    out, at = [], 0
    for size, r, sh in zip(sizes, rows, shapes):
        out.append(flat[at:at + size].reshape((r, *sh)))
        at += size
    return tuple(out)
