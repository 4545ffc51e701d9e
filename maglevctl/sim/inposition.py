"""The in-position test the loop stops on (Simulator.advance) and the linear loop of
``check`` applies (physics/linear.py): numpy only, so that ``check`` loads no simulator."""

from __future__ import annotations

import numpy as np


class InPosition:
    """An in-position test for ``Simulator.advance``: stop after the period in which the
    measured error |ref - measured| has been inside ``window`` (6,) (m, rad; inf: that axis
    is not tested) for ``hold`` periods in a row. The count carries over between calls with
    the same object, so a wait may run in pieces; ``reached`` says whether it stopped so."""

    def __init__(self, window, hold: int):
        w = np.array(window, dtype=float)
        if w.shape != (6,) or np.any(np.isnan(w)) or np.any(w <= 0):
            raise ValueError(f"window must be 6 positive values (inf: not tested), got {window!r}")
        if int(hold) != hold or hold < 1:
            raise ValueError(f"hold must be a whole number of periods >= 1, got {hold!r}")
        self.window = w
        self.state = np.array([int(hold), 0, 0], dtype=np.int64)  # hold, count, reached

    @property
    def reached(self) -> bool:
        return bool(self.state[2])

    @property
    def count(self) -> int:
        """Periods in a row inside the window so far."""
        return int(self.state[1])
