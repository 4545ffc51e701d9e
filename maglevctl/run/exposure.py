"""The step-and-repeat figures a recipe engineer asks for: is every exposure in spec, and
how many wafers an hour (the analysis; report.py formats it).

Counts per status, the time per wafer split into moves, settling and exposure, and the
throughput counted on the sites exposed in spec only. The "wafer" is every site of the
program: its time runs from the start of the first site's move to the end of the last
site's exposure (or wait), the sum of the sites' move, settle and exposure times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl.stage.description import AXES

PERCENTILE = 99.7
"""The high percentile of MA and MSD across the exposed sites (three sigma of a normal)."""


@dataclass(frozen=True)
class AxisStats:
    """mean, max and the PERCENTILE-th percentile of one figure over the exposed sites."""

    mean: float
    max: float
    p997: float


@dataclass(frozen=True)
class ExposureSummary:
    """sites: those that ask for an exposure; exposed (in spec), out_of_spec, timed_out;
    visited: sites without one. Times in s; ma / msd: axis -> AxisStats of |MA| and MSD
    over the exposed sites (in spec or not), None when none was exposed."""

    sites: int
    exposed: int
    out_of_spec: int
    timed_out: int
    visited: int
    move_s: float
    settle_s: float
    expose_s: float
    wafer_time_s: float
    sites_per_hour: float | None
    wafers_per_hour: float | None
    ma: dict | None
    msd: dict | None
    timed_out_sites: tuple[int, ...]
    out_of_spec_sites: tuple[int, ...]

    @property
    def ok(self) -> bool:
        return self.timed_out == 0 and self.out_of_spec == 0


def summarise(sites, period_s: float) -> ExposureSummary | None:
    """The summary of a run's SiteResults; None for a program without sites."""
    if not sites:
        return None
    rate = 1.0 / period_s

    def total(f) -> float:  # summed as period counts: each site's figure is a whole number of periods
        return sum(round(f(s) * rate) for s in sites) / rate

    asked = [s for s in sites if s.status != "visited"]
    good = [s for s in asked if s.status == "exposed"]
    lit = [s for s in asked if s.ma is not None]
    move, settle, expose = total(lambda s: s.move_s), total(lambda s: s.wait_s), total(lambda s: s.expose_s)
    wafer = move + settle + expose
    ma = msd = None
    if lit:
        A = np.abs(np.array([s.ma for s in lit]))
        S = np.array([s.msd for s in lit])
        ma = {a: _stats(A[:, i]) for i, a in enumerate(AXES)}
        msd = {a: _stats(S[:, i]) for i, a in enumerate(AXES)}
    per_h = 3600.0 / wafer if wafer > 0 else None
    return ExposureSummary(
        sites=len(asked), exposed=len(good), out_of_spec=sum(s.status == "out_of_spec" for s in asked),
        timed_out=sum(s.status == "timeout" for s in asked), visited=len(sites) - len(asked),
        move_s=move, settle_s=settle, expose_s=expose, wafer_time_s=wafer,
        sites_per_hour=len(good) * per_h if per_h is not None else None,
        wafers_per_hour=per_h * len(good) / len(asked) if per_h is not None and asked else None,
        ma=ma, msd=msd,
        timed_out_sites=tuple(s.index for s in asked if s.status == "timeout"),
        out_of_spec_sites=tuple(s.index for s in asked if s.status == "out_of_spec"))


def _stats(v: np.ndarray) -> AxisStats:
    return AxisStats(float(np.mean(v)), float(np.max(v)), float(np.percentile(v, PERCENTILE)))


def site_list(ix, most: int = 8) -> str:
    """'3, 7, 12' or '3, 7, 12, ... (40 in all)'."""
    ix = list(ix)
    shown = ", ".join(str(i) for i in ix[:most])
    return shown + (f", ... ({len(ix)} in all)" if len(ix) > most else "")


def verdict(summary: ExposureSummary | None) -> str | None:
    """The exposure verdict that leads the report, or None without sites that expose."""
    if summary is None or summary.sites == 0:
        return None
    s = summary
    if s.timed_out == s.sites:
        return f"0 of {s.sites} sites settled: nothing exposed (timed out: sites {site_list(s.timed_out_sites)})"
    text = f"{s.exposed} of {s.sites} sites exposed in spec"
    bad = []
    if s.timed_out:
        bad.append(f"{s.timed_out} timed out, nothing exposed there (sites {site_list(s.timed_out_sites)})")
    if s.out_of_spec:
        bad.append(f"{s.out_of_spec} exposed out of spec (sites {site_list(s.out_of_spec_sites)})")
    return text + ("; " + "; ".join(bad) if bad else "")
