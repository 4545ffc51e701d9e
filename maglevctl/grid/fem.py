"""Dose, focus and shutter time of each exposed field, and the focus-energy matrix (FEM).

A FEM varies the dose along the columns and the focus along the rows: the leftmost exposed
column gets the dose ramp's start, each column to the right one step more; the bottom exposed
row gets the focus ramp's start, each row up one step more (columns and rows of the exposed
fields, reachable or not, so the matrix does not depend on the stage). Units are SI: dose in
J/m^2 (1 mJ/cm^2 = 10 J/m^2), focus in m (a z offset of the stage during the exposure),
irradiance in W/m^2 (1 mW/cm^2 = 10 W/m^2), times in s.

The shutter time of a field is its dose over the irradiance when both are known, else the
job's ``expose_s``; a dose is stated when the FEM gives one or, without a FEM dose, when an
irradiance is given (dose = irradiance x ``expose_s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from maglevctl.grid.geometry import GridError

DEFAULT_EXPOSE_S = 0.050
"""Default shutter-open time per field (s): the 20 mJ/cm^2 that ASML_JobCreator writes as
its default ENERGY_ACTUAL (``Defaults.py``, ``ReticleData_ENERGY_ACTUAL``) at the 400 mW/cm^2
irradiance of issue 15's example. The stage waits until it is in position before the
shutter opens, so this time is exposure only, not settling."""

J_M2_PER_MJ_CM2 = 10.0  # 1 mJ/cm^2 = 1e-3 J / 1e-4 m^2
W_M2_PER_MW_CM2 = 10.0


@dataclass(frozen=True, slots=True)
class Ramp:
    """``start + k * step`` for k = 0, 1, ... (SI units)."""

    start: float
    step: float

    def at(self, k: int) -> float:
        # rounded to 12 significant digits: -0.3 um + 3 x 0.1 um is 0, not 5.3e-23 m
        return float(f"{self.start + k * self.step:.12g}")


@dataclass(frozen=True, slots=True)
class Exposure:
    """What one field receives: dose (J/m^2, None when none is stated), focus (m, a z offset),
    shutter time (s), and its FEM column and row (None without a dose or focus ramp)."""

    dose_Jm2: float | None
    focus_m: float
    expose_s: float
    fem_col: int | None = None
    fem_row: int | None = None


def _mJcm2(v: float) -> str:
    return f"{v / J_M2_PER_MJ_CM2:.6g} mJ/cm^2"


def plan_exposures(fields: Sequence, expose_s: float = DEFAULT_EXPOSE_S, dose: Ramp | None = None,
                   focus: Ramp | None = None, irradiance_Wm2: float | None = None) -> dict[tuple[int, int], Exposure]:
    """The :class:`Exposure` of each field of ``fields`` (anything with ``col`` and ``row``),
    keyed by (col, row).

    Raises GridError naming the value: a shutter time or an irradiance that is not positive and
    finite, or a FEM dose that is not positive in some column.
    """
    if not (isinstance(expose_s, (int, float)) and math.isfinite(expose_s) and expose_s > 0.0):
        raise GridError(f"exposure time must be a positive time, got {expose_s!r} s")
    if irradiance_Wm2 is not None and not (math.isfinite(irradiance_Wm2) and irradiance_Wm2 > 0.0):
        raise GridError(f"irradiance must be positive, got {irradiance_Wm2 / W_M2_PER_MW_CM2:g} mW/cm^2")
    for name, r in (("dose", dose), ("focus", focus)):
        if r is not None and not (math.isfinite(r.start) and math.isfinite(r.step)):
            raise GridError(f"the {name} ramp must be finite, got start {r.start!r}, step {r.step!r}")
    if not fields:
        return {}
    col0 = min(f.col for f in fields)
    row0 = min(f.row for f in fields)
    out = {}
    for f in fields:
        k, j = f.col - col0, f.row - row0
        d = dose.at(k) if dose is not None else None
        if d is not None and not d > 0.0:
            raise GridError(f"the FEM dose is {_mJcm2(d)} in column {k} (col {f.col}): every dose must be "
                            f"positive (start {_mJcm2(dose.start)}, step {_mJcm2(dose.step)})")
        t = expose_s
        if irradiance_Wm2 is not None:
            if d is None:
                d = irradiance_Wm2 * expose_s
            else:
                t = d / irradiance_Wm2
        out[(f.col, f.row)] = Exposure(d, focus.at(j) if focus is not None else 0.0, t,
                                       k if dose is not None else None, j if focus is not None else None)
    return out


def check_focus(exposures: dict[tuple[int, int], Exposure], stage) -> None:
    """Raise GridError when a focus offset moves z out of the stage's vertical travel (from the
    home z the exposures run at); the message names the worst field and how many are out."""
    z0 = stage.home.pose[2]
    lo, hi = stage.limits.z.min, stage.limits.z.max
    out = {k: max(lo - (z0 + e.focus_m), (z0 + e.focus_m) - hi) for k, e in exposures.items()}
    bad = [k for k, v in out.items() if v > 0.0]
    if bad:
        c, r = max(bad, key=out.get)
        f = exposures[(c, r)].focus_m
        raise GridError(f"focus {f * 1e6:g} um at col {c} row {r} puts z at {(z0 + f) * 1e6:g} um, outside the "
                        f"stage's vertical travel [{lo * 1e6:g}, {hi * 1e6:g}] um (home z {z0 * 1e6:g} um); "
                        f"{len(bad)} of {len(exposures)} fields are out")
