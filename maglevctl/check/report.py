"""The result of a check: :class:`CheckReport`, its JSON form and its text summary.

JSON (issue 3, issue 11), SI units::

    {"ok": bool, "duration_s": float, "samples": int,
     "diagnostics": [{"severity", "file", "line", "column", "code", "message"}, ...],
     "limits": {"planar_speed_mps": .., "x": {"min", "max", "vel", "acc", "jerk"}, ...},
     "program_limits": {"planar_speed_mps": .., "x": {"vel", "acc", "jerk"}, ...},
     "peaks":  {"planar_speed_mps": .., "x": {"min", "max", "vel", "acc", "jerk"}, ...,
                "phase_current_A": ..},
     "peak_at": the shape of "peaks", each figure {"line": int | null, "t_s": float},
     "limit_at_peak": {"planar_speed_mps": .., "x": {"vel", "acc", "jerk"}, ...},
     "predicted": {..., "pose": {"x": {"min", "max"}, ...}, "phase_current_A": ..} | null}

``limits`` are the stage's; a program's ``limits`` statements only tighten them, and
``program_limits`` gives the tightest value in force of each one they tighten ({} if none).
``limit_at_peak`` is the limit in force where each peak lies (the program's or the stage's).
``phase_current_A`` is the phase current amplitude (check/current.py): no phase exceeds it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from maglevctl.diagnostics import Diagnostic
from maglevctl.stage.description import AXES


@dataclass(frozen=True, slots=True)
class AxisPeaks:
    min: float  # m or rad
    max: float
    vel: float  # max |v|
    acc: float
    jerk: float


@dataclass(frozen=True, slots=True)
class PeakAt:
    """Where a peak lies: the source line of its statement (None outside any) and the plan time."""

    line: int | None
    t_s: float
    approach: bool = False  # in the automatic approach move of a pattern at that line


@dataclass(frozen=True, slots=True)
class CheckReport:
    duration_s: float
    samples: int
    diagnostics: tuple[Diagnostic, ...]
    peaks: dict[str, AxisPeaks]
    planar_speed_mps: float
    phase_current_A: float
    stage: object  # the Stage checked against
    tightened: dict = field(default_factory=dict)  # tightest limits in force below the stage's (limits statements)
    prediction: object = None  # check.predict.Prediction, for a program that passed (pipeline.build)
    peak_at: dict = field(default_factory=dict)  # figure -> PeakAt, shaped like the peaks ({"x": {"min": ..}})
    in_force: dict = field(default_factory=dict)  # the limit in force at each peak: {"x": {"vel": ..}, "planar_speed_mps"}

    @property
    def ok(self) -> bool:
        return not any(d.severity == "error" for d in self.diagnostics)

    def limits_json(self) -> dict:
        return stage_limits_json(self.stage)

    def to_json(self) -> dict:
        peaks: dict = {"planar_speed_mps": self.planar_speed_mps}
        for a in AXES:
            peaks[a] = asdict(self.peaks[a])
        peaks["phase_current_A"] = self.phase_current_A
        return {
            "ok": self.ok,
            # with a prediction, the program's predicted length: the plan plus the predicted waits
            "duration_s": self.predicted_duration_s,
            "planned_s": self.duration_s,
            "samples": self.samples,
            "diagnostics": [diagnostic_json(d) for d in self.diagnostics],
            "limits": self.limits_json(),
            "program_limits": self.tightened,
            "peaks": peaks,
            "peak_at": {k: ({f: asdict(p) for f, p in v.items()} if isinstance(v, dict) else asdict(v))
                        for k, v in self.peak_at.items()},
            "limit_at_peak": self.in_force,
            "predicted": prediction_json(self.prediction, self.stage.sample_period_s),
        }

    @property
    def predicted_duration_s(self) -> float:
        """The plan's duration plus the predicted waits for in-position (the plan's alone
        without a prediction)."""
        p = self.prediction
        if p is None:
            return self.duration_s
        return max(p.samples - 1, 0) / (1.0 / self.stage.sample_period_s)

    def summary(self) -> str:
        """Text: duration, samples, the prediction, then each peak with its line and time
        beside the limit in force there (and the stage's where a ``limits`` statement
        tightened it); an axis that never moves is one line."""
        from maglevctl.check.peaks_text import peak_lines

        lines = [f"duration {self.duration_s:.4f} s, {self.samples} sample{'' if self.samples == 1 else 's'} at "
                 f"{1 / self.stage.sample_period_s:.0f} Hz"]
        lines.extend(prediction_lines(self.prediction, self.stage.sample_period_s, self.duration_s))
        lines.extend(peak_lines(self))
        if self.tightened:
            lines.extend(wrap_parts("tightest limits in force from `limits` statements: ", _tight_text(self.tightened),
                                    "  "))
        n = sum(d.severity == "error" for d in self.diagnostics)
        w = sum(d.severity == "warning" for d in self.diagnostics)
        warned = f" ({w} warning{'s' if w != 1 else ''})" if w else ""
        lines.append(("ok" if self.ok else f"{n} limit violation{'s' if n != 1 else ''}") + warned)
        return "\n".join(lines)


def _tight_text(t: dict) -> list[str]:
    units = {"vel": ("mm/s", "mrad/s"), "acc": ("m/s^2", "rad/s^2"), "jerk": ("m/s^3", "rad/s^3")}
    parts = [f"planar speed {t['planar_speed_mps'] * 1e3:.5g} mm/s"] if "planar_speed_mps" in t else []
    for a in AXES:
        for f, v in t.get(a, {}).items():
            lin = a in ("x", "y", "z")
            k = 1e3 if f == "vel" else 1.0
            parts.append(f"{a} {f} {v * k:.4g} {units[f][0 if lin else 1]}")
    return parts


def stage_limits_json(stage) -> dict:
    """The stage's limits in the check JSON's shape (SI units)."""
    lims = stage.limits
    out: dict = {"planar_speed_mps": lims.planar_speed_mps}
    for a in AXES:
        ax = lims.axis(a)
        out[a] = {"min": ax.min, "max": ax.max, "vel": ax.vel, "acc": ax.acc, "jerk": ax.jerk}
    return out


def diagnostic_json(d: Diagnostic) -> dict:
    s = d.span
    return {"severity": d.severity, "file": s.file if s else None, "line": s.line if s else None,
            "column": s.col if s else None, "code": d.code, "message": d.message, "notes": list(d.notes)}


MODEL_TEXT = "linear closed loop at 5 kHz (controllers, computation delay, ZOH plant; no noise)"


def prediction_json(pred, period_s: float) -> dict | None:
    """The ``predicted`` block of check --json: what the linear loop predicts run will do."""
    if pred is None:
        return None
    from maglevctl.run.exposure import summarise
    from maglevctl.run.report import exposure_json, site_json

    rate = 1.0 / period_s
    from maglevctl.stage.description import AXES

    ext = pred.extremes
    pose = {a: {"min": ext[a][0], "max": ext[a][1]} for a in AXES if a in ext}
    readings = [{"min": v[0], "max": v[1]} for k, v in ext.items() if k not in AXES]
    return {"model": MODEL_TEXT, "feedforward": pred.feedforward,
            "pose": pose, "vertical_readings": readings, "phase_current_A": pred.current_peak[0],
            "duration_s": max(pred.samples - 1, 0) / rate, "samples": pred.samples, "waiting_s": pred.waited / rate,
            "exposure": exposure_json(summarise(pred.sites, period_s)),
            "sites": [site_json(s) for s in pred.sites]}


def _predicted_range_lines(pred) -> list[str]:
    """The predicted true pose of the axes that move, wrapped to the report's width, and the
    peak phase current amplitude."""
    from maglevctl.stage.description import AXES
    from maglevctl.units import ANGLE, LENGTH, fmt

    parts = []
    for i, a in enumerate(AXES):
        lo, hi = pred.extremes.get(a, (0.0, 0.0))
        if hi - lo > 1e-12:
            d = LENGTH if i < 3 else ANGLE
            parts.append(f"{a} {fmt(lo, d, 7)} to {fmt(hi, d, 7)}")
    lines = wrap_parts("  true pose ", parts or ["at rest"], "    ")
    return lines + [f"  peak phase current amplitude {pred.current_peak[0]:.4g} A"]


def wrap_parts(head: str, parts: list[str], indent: str) -> list[str]:
    """``head`` and ``parts`` joined by ", ", in lines of the report's width that break only
    between parts (continuation lines start with ``indent``)."""
    from maglevctl.run.text import WIDTH

    lines, line = [], head
    for i, p in enumerate(parts):
        piece = p + ("," if i < len(parts) - 1 else "")
        if line != head and len(line) + 1 + len(piece) > WIDTH:
            lines.append(line)
            line = indent + piece
        else:
            line = line + ("" if line == head else " ") + piece
    return lines + [line]


def prediction_lines(pred, period_s: float, planned_s: float) -> list[str]:
    """The text lines of a prediction (none without one): a heading naming the model, then
    the predicted pose and current, and with waits or sites the duration and the sites."""
    if pred is None:
        return []
    import textwrap

    from maglevctl.run.exposure import summarise, verdict
    from maglevctl.run.text import WIDTH, run_parts

    rate = 1.0 / period_s
    ex = summarise(pred.sites, period_s)
    ff = "feedforward" if pred.feedforward else "feedback only"
    out = [f"predicted by the {MODEL_TEXT}, {ff}:"] + _predicted_range_lines(pred)
    if ex is None and not pred.waited:
        return out
    duration = max(pred.samples - 1, 0) / rate
    parts, skipped = run_parts(planned_s, pred.waited / rate, duration, 4)
    out.append(f"  duration {duration:.4f} s: {parts}")
    if skipped:
        out.append(f"    {skipped}")
    if ex is not None and ex.sites:
        settles = [s.settle_s for s in pred.sites if s.settle_s is not None]
        st = (f"; settle mean {np.mean(settles) * 1e3:.1f} ms, max {np.max(settles) * 1e3:.1f} ms" if settles else "")
        out.extend(textwrap.wrap(f"sites: {verdict(ex)}{st}", WIDTH, initial_indent="  ", subsequent_indent="    ",
                                 break_long_words=False, break_on_hyphens=False))
        out.append(f"  wafer time {ex.wafer_time_s:.3f} s, "
                   + (f"{ex.sites_per_hour:.0f} sites/h, {ex.wafers_per_hour:.2f} wafers/h"
                      if ex.sites_per_hour is not None else "no throughput"))
    return out
