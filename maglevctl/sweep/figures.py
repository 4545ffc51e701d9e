"""The figures of one run, flat: one sweep row from the run report (run.report.to_json).

Names carry their SI unit (``_m``, ``_rad``, ``_s``, ``_W``, ``_A``); a figure a run does not
have (settle times of a program without sites, |MA| when nothing was exposed) is None.

- ``track_rms_<axis>_<u>``, ``track_max_<axis>_<u>``: tracking error over the whole run,
  true pose minus setpoint, per axis (x, y, z in m; theta, psi, phi in rad);
- ``power_mean_W``, ``power_peak_W``, ``w_per_n`` (mean power per newton levitated),
  ``peak_phase_A``;
- ``settle_mean_s``, ``settle_max_s``: end of move to shutter open, over the sites that
  got in position; ``sites``, ``sites_exposed`` (in spec), ``sites_out_of_spec``,
  ``sites_timed_out``; ``wafer_time_s``, ``sites_per_hour`` (in spec only);
- ``ma_abs_max_<axis>_<u>``, ``msd_max_<axis>_<u>``: the worst |MA| and MSD over the
  exposed sites;
- ``duration_s`` (the run's length; None when a fault stopped it), ``faults`` (how many),
  ``fault`` (what the first was, e.g. "overcurrent"), ``ok`` (as run's exit status: no
  fault, no site timed out or out of spec);
- per site, in site order: ``site_settle_s``, ``site_status``, ``site_ma_<x|y>_m``,
  ``site_msd_<x|y>_m`` (lists; the MA/MSD scatter of --plot).
"""

from __future__ import annotations

import math

from maglevctl.stage.description import AXES

UNIT = {a: ("m" if a in ("x", "y", "z") else "rad") for a in AXES}
SITE_AXES = ("x", "y")

SCALARS: tuple[str, ...] = (
    *(f"track_rms_{a}_{UNIT[a]}" for a in AXES), *(f"track_max_{a}_{UNIT[a]}" for a in AXES),
    "power_mean_W", "power_peak_W", "w_per_n", "peak_phase_A",
    "settle_mean_s", "settle_max_s", "sites", "sites_exposed", "sites_out_of_spec", "sites_timed_out",
    "wafer_time_s", "sites_per_hour",
    *(f"ma_abs_max_{a}_{UNIT[a]}" for a in AXES), *(f"msd_max_{a}_{UNIT[a]}" for a in AXES),
    "duration_s", "faults",
)
"""The numeric figures: summarised and correlated with the parameters."""

INTEGERS = frozenset({"sites", "sites_exposed", "sites_out_of_spec", "sites_timed_out", "faults"})
LISTS: tuple[str, ...] = ("site_settle_s", *(f"site_ma_{a}_m" for a in SITE_AXES),
                          *(f"site_msd_{a}_m" for a in SITE_AXES))
OTHERS: tuple[str, ...] = ("fault", "ok", "site_status")


def _num(v):
    """A finite float, else None (strict JSON: no NaN or Infinity)."""
    return None if v is None or not math.isfinite(v) else float(v)


def figures(report: dict) -> dict:
    """The row figures of one run report (the dict of run.report.to_json)."""
    out: dict = {}
    tr = report["tracking"]
    for stat in ("rms", "max"):
        for a in AXES:
            out[f"track_{stat}_{a}_{UNIT[a]}"] = _num(tr[a][f"{stat}_{UNIT[a]}"]) if tr else None
    p = report["power"]
    out["power_mean_W"], out["power_peak_W"] = _num(p["mean_W"]), _num(p["peak_W"])
    out["w_per_n"], out["peak_phase_A"] = _num(p["w_per_n"]), _num(p["peak_phase_A"])
    asked = [s for s in report["sites"] if s["status"] != "visited"]
    settled = [s["settle_s"] for s in asked if s["settle_s"] is not None]
    out["settle_mean_s"] = _num(sum(settled) / len(settled)) if settled else None
    out["settle_max_s"] = _num(max(settled)) if settled else None
    ex = report["exposure"]
    for name, k in (("sites", "sites"), ("sites_exposed", "exposed"), ("sites_out_of_spec", "out_of_spec"),
                    ("sites_timed_out", "timed_out")):
        out[name] = int(ex[k]) if ex else None
    out["wafer_time_s"] = _num(ex["wafer_time_s"]) if ex else None
    out["sites_per_hour"] = _num(ex["sites_per_hour"]) if ex and ex["sites_per_hour"] is not None else None
    for fig, block in (("ma_abs_max", "ma_abs"), ("msd_max", "msd")):
        stats = ex[block] if ex else None
        for a in AXES:
            out[f"{fig}_{a}_{UNIT[a]}"] = _num(stats[a]["max"]) if stats else None
    out["duration_s"] = _num(report["duration_s"]) if report["duration_s"] is not None else None
    out["faults"] = len(report["faults"])
    out["fault"] = report["faults"][0]["what"] if report["faults"] else None
    out["ok"] = bool(report["ok"])
    out["site_settle_s"] = [_num(s["settle_s"]) if s["settle_s"] is not None else None for s in report["sites"]]
    out["site_status"] = [s["status"] for s in report["sites"]]
    for a in SITE_AXES:
        out[f"site_ma_{a}_m"] = [_num(s["ma"][a]) if s["ma"] else None for s in report["sites"]]
        out[f"site_msd_{a}_m"] = [_num(s["msd"][a]) if s["msd"] else None for s in report["sites"]]
    return out


# how a figure reads in the text report, first match wins: (name ends with, scale from SI, unit)
_DISPLAY = (("_m", 1e9, "nm"), ("_rad", 1e6, "µrad"), ("settle_mean_s", 1e3, "ms"), ("settle_max_s", 1e3, "ms"),
            ("_s", 1.0, "s"), ("_W", 1.0, "W"), ("_A", 1.0, "A"), ("w_per_n", 1.0, "W/N"),
            ("sites_per_hour", 1.0, "sites/h"))


def display_unit(name: str) -> tuple[float, str]:
    """The scale and unit a figure is shown in: nm for errors, µrad for angles, ms for settle."""
    return next(((k, u) for end, k, u in _DISPLAY if name.endswith(end)), (1.0, ""))
