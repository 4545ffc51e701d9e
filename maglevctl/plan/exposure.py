"""Exposures in the plan: where each site waits for in-position and where it exposes.

The planner lays a site out in plan samples (one per control period): its move, then from
``sample`` on the stage rests at the site. An :class:`Exposure` says what happens there:

* ``fixed`` False (``expose=``): before plan sample ``sample`` the stage waits, at the site's
  pose, until the measured error has been inside the window for ``n_hold`` periods in a row
  (at most ``n_timeout`` periods); then plan samples [sample, sample + n_expose) run with
  the shutter open. The wait has no plan samples: its length is decided while the loop runs
  (``maglevctl run``) or predicted by a linear model of it (``maglevctl check``). After a
  timeout the exposure's samples are skipped.
* ``fixed`` True (``dwell=``): plan samples [sample, sample + n_expose) are the dwell; the
  shutter opens once the stage has been in position for ``n_hold`` periods inside it and
  closes at its end.

``table`` / ``from_table`` give the arrays a compiled stream stores (plan/export.py,
plan/load.py), so ``run STREAM.npz`` applies the same triggers as the program.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maglevctl import ir


@dataclass(frozen=True, slots=True)
class Exposure:
    """One site's exposure, in plan samples. Windows in m (NaN xy: the run's default window;
    inf z: z not tested); spec_ma, spec_msd (6,) in AXES order, m or rad, inf: no limit;
    dose in J/m^2 (NaN: none given); focus and the site's x, y in m."""

    site: int
    stmt: int
    sample: int
    n_expose: int
    fixed: bool
    n_hold: int
    n_timeout: int
    window_xy_m: float
    window_z_m: float
    spec_ma: tuple[float, ...]
    spec_msd: tuple[float, ...]
    dose_Jm2: float
    focus_m: float
    x_m: float
    y_m: float

    def window(self, default_xy_m: float) -> np.ndarray:
        """(6,) in-position window per axis (m, rad): x, y from the site or ``default_xy_m``,
        z where the site gives settle_z=, the angles untested (inf)."""
        xy = default_xy_m if math.isnan(self.window_xy_m) else self.window_xy_m
        return np.array([xy, xy, self.window_z_m, math.inf, math.inf, math.inf])

    @property
    def end(self) -> int:
        """The first plan sample after the exposure (or the dwell)."""
        return self.sample + self.n_expose


def periods(duration_s: float, period_s: float) -> int:
    """Whole control periods covering ``duration_s`` (rounded up; 1e-9 absorbs the float
    error of a duration that is a whole number of periods)."""
    return max(0, math.ceil(duration_s / period_s - 1e-9))


def from_op(op: ir.Expose, sample: int, pose, period_s: float) -> Exposure:
    """The Exposure of ``op`` at a site whose move ended at plan sample ``sample``, at ``pose``."""
    n = periods(op.duration_s, period_s)
    ma, msd = op.spec.per_axis()
    return Exposure(
        site=op.origin.site, stmt=op.origin.stmt, sample=int(sample), n_expose=n, fixed=op.fixed,
        n_hold=max(1, periods(op.hold_s, period_s)),
        n_timeout=n if op.fixed else max(1, periods(op.timeout_s, period_s)),
        window_xy_m=math.nan if op.window_xy_m is None else op.window_xy_m,
        window_z_m=math.inf if op.window_z_m is None else op.window_z_m,
        spec_ma=ma, spec_msd=msd, dose_Jm2=math.nan if op.dose_Jm2 is None else op.dose_Jm2,
        focus_m=op.focus_m, x_m=float(pose[0]), y_m=float(pose[1]))


_INT_COLS = ("site", "stmt", "sample", "n_expose", "fixed", "n_hold", "n_timeout")
_FLOAT_COLS = ("window_xy_m", "window_z_m", "dose_Jm2", "focus_m", "x_m", "y_m")
TABLE_KEYS = tuple(f"exposure_{c}" for c in _INT_COLS + _FLOAT_COLS) + ("exposure_spec_ma", "exposure_spec_msd")
"""The .npz members of the exposure table: (K,) int64 / float64 columns, spec (K, 6)."""


def table(exposures) -> dict[str, np.ndarray]:
    """The exposures as plain arrays (no pickle): TABLE_KEYS -> (K,) or (K, 6)."""
    out = {f"exposure_{c}": np.array([int(getattr(e, c)) for e in exposures], dtype=np.int64) for c in _INT_COLS}
    out.update({f"exposure_{c}": np.array([getattr(e, c) for e in exposures], dtype=np.float64) for c in _FLOAT_COLS})
    out["exposure_spec_ma"] = np.array([e.spec_ma for e in exposures], dtype=np.float64).reshape(-1, 6)
    out["exposure_spec_msd"] = np.array([e.spec_msd for e in exposures], dtype=np.float64).reshape(-1, 6)
    return out


def from_table(data: dict[str, np.ndarray]) -> tuple[Exposure, ...]:
    """Inverse of ``table``; the caller has checked shapes and values (plan/load.py)."""
    k = len(data["exposure_site"])
    rows = []
    for j in range(k):
        ints = {c: int(data[f"exposure_{c}"][j]) for c in _INT_COLS}
        floats = {c: float(data[f"exposure_{c}"][j]) for c in _FLOAT_COLS}
        ints["fixed"] = bool(ints["fixed"])
        rows.append(Exposure(**ints, **floats, spec_ma=tuple(float(v) for v in data["exposure_spec_ma"][j]),
                             spec_msd=tuple(float(v) for v in data["exposure_spec_msd"][j])))
    return tuple(rows)


class Schedule:
    """The order in which a stream runs: plan pieces [a, b) of at most ``chunk`` samples
    (growing and shrinking by doubling, chunk_bounds below) between the waits for
    in-position, each wait just before its exposure's first sample.

    Iterating yields ``("plan", a, b, end)`` (``end``: where the piece's stretch ends, at the
    next wait or the stream's end) and ``("wait", exposure)``. After a wait timed out, call
    ``skip(exposure.end)``: the exposure's plan samples are then not yielded.
    """

    def __init__(self, n: int, exposures, chunk: int):
        self.n = int(n)
        self.waits = [e for e in exposures if not e.fixed]
        self.chunk = int(chunk)
        self.skip_to = 0

    def skip(self, to: int) -> None:
        self.skip_to = max(self.skip_to, int(to))

    def __iter__(self):
        cuts = [0] + [e.sample for e in self.waits] + [self.n]
        for k in range(len(cuts) - 1):
            s0, s1 = cuts[k], cuts[k + 1]
            if k > 0:
                yield ("wait", self.waits[k - 1])
            for a, b in chunk_bounds(s1 - s0, self.chunk):
                a, b = s0 + a, s0 + b
                if b > self.skip_to:
                    yield ("plan", max(a, self.skip_to), b, s1)


def chunk_bounds(n: int, chunk: int, edge: int | None = None) -> list[tuple[int, int]]:
    """[start, stop) chunks over n samples, at most ``chunk`` long, growing from at most
    ``edge`` (default chunk // 10) by doubling at the start and shrinking the same way at the end.

    Only the first chunk's preparation and the last one's reduction cannot overlap the loop,
    so those are short. While the loop runs chunk i, the main thread reduces chunk i-1 and
    prepares chunk i+1, each about a quarter of the loop's time per sample; so neighbours are
    kept within a factor of two and the loop never waits (a 5,000-sample chunk followed by a
    50,000-sample one left it idle).

    The sizes follow the profile min(chunk, edge*2**i, edge*2**(m-1-i)) for the fewest m pieces
    that hold n, scaled down to sum to n (uniform scaling keeps the ratios, up to rounding).
    """
    if n <= 0:
        return []
    chunk = max(1, int(chunk))
    edge = max(1, min(chunk, chunk // 10 if edge is None else int(edge)))

    ramp = []  # edge, 2 edge, 4 edge, ... below chunk
    while (edge << len(ramp)) < chunk:
        ramp.append(edge << len(ramp))
    if n <= 2 * sum(ramp):  # all ramp: the fewest pieces whose profile holds n
        m = 1
        while sum(min(chunk, edge << min(i, m - 1 - i)) for i in range(m)) < n:
            m += 1
        prof = [min(chunk, edge << min(i, m - 1 - i)) for i in range(m)]
    else:
        prof = ramp + [chunk] * -(-(n - 2 * sum(ramp)) // chunk) + ramp[::-1]
    total = sum(prof)
    cuts, acc = [0], 0
    for size in prof:
        acc += size
        cuts.append((n * acc + total // 2) // total)  # cumulative rounding: exact tiling
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]
