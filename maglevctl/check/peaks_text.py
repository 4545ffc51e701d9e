"""The peak lines of ``maglevctl check``'s text: each peak with its line and time, beside
the limit in force where it lies (and the stage's, where a ``limits`` statement tightened
it), in SI with a fitting prefix (a 50 nm step reads 50 nm) and the digits that keep a
value from reading as its limit (19.991 mm/s under 20 mm/s)."""

from __future__ import annotations

from maglevctl.stage.description import AXES
from maglevctl.units import ACCEL, ANG_ACCEL, ANG_JERK, ANG_SPEED, ANGLE, JERK, LENGTH, SPEED, apart, fmt

_DIMS = {"pos": (LENGTH, ANGLE), "vel": (SPEED, ANG_SPEED), "acc": (ACCEL, ANG_ACCEL), "jerk": (JERK, ANG_JERK)}
_WORDS = {"vel": "|vel| ", "acc": "|acc| ", "jerk": "|jerk|"}


def _where(at) -> str:
    if at is None:
        return ""
    line = "" if at.line is None else f"{'approach of ' if at.approach else ''}line {at.line}, "
    return f" ({line}{at.t_s:.4f} s)"


def _val(v: float, dim, limit: float, prefix: str | None = None) -> str:
    """5 digits; past its limit, the digits that tell the two apart."""
    if v > limit * (1 + 1e-9):
        return apart(lambda x, digits: fmt(x, dim, digits or 5, scale=limit, prefix=prefix), v, limit)
    return fmt(v, dim, 5, prefix=prefix)


def _lim(v: float, dim, prefix: str | None = None) -> str:
    return fmt(v, dim, 5, prefix=prefix)


def _axis_lines(rep, i: int, a: str) -> list[str]:
    p, ax = rep.peaks[a], rep.stage.limits.axis(a)
    at = rep.peak_at.get(a, {})
    lin = i < 3
    dpos = _DIMS["pos"][0 if lin else 1]
    rng = f"soft range [{fmt(ax.min, dpos) if ax.min else '0'}, {fmt(ax.max, dpos)}]"
    if p.max == p.min and p.vel == 0.0:
        return [f"{a:<6} {fmt(p.min, dpos)} throughout, {rng}"]
    span = max(abs(p.max - p.min), 1e-300)
    lo = apart(lambda x, digits: fmt(x, dpos, digits, scale=span if abs(p.min) < span else None), p.min, p.max)
    hi = apart(lambda x, digits: fmt(x, dpos, digits, scale=span if abs(p.max) < span else None), p.max, p.min)
    out = [f"{a:<6} {lo}{_where(at.get('min'))} to {hi}{_where(at.get('max'))}, {rng}"]
    force = rep.in_force.get(a, {})
    for f in ("vel", "acc", "jerk"):
        dim = _DIMS[f][0 if lin else 1]
        stage_lim = getattr(ax, f)
        lim = force.get(f, stage_lim)
        pre = None if f == "vel" else ""  # accelerations and jerks in m/s^2, m/s^3 (rad/s^2, rad/s^3)
        both = "" if lim == stage_lim else f" (stage {_lim(stage_lim, dim, pre)})"
        out.append(f"{'':6} {_WORDS[f]} {_val(getattr(p, f), dim, lim, pre)}{_where(at.get(f))}, "
                   f"limit {_lim(lim, dim, pre)}{both}")
    return out


def peak_lines(rep) -> list[str]:
    """The text lines of the peaks of a CheckReport."""
    out = ["peaks (line and plan time where each lies; the limit in force there):"]
    for i, a in enumerate(AXES):
        out.extend(_axis_lines(rep, i, a))
    lims = rep.stage.limits
    lim = rep.in_force.get("planar_speed_mps", lims.planar_speed_mps)
    both = "" if lim == lims.planar_speed_mps else f" (stage {_lim(lims.planar_speed_mps, SPEED)})"
    out.append(f"planar speed {_val(rep.planar_speed_mps, SPEED, lim)}{_where(rep.peak_at.get('planar_speed_mps'))}, "
               f"limit {_lim(lim, SPEED)}{both}")
    imax = rep.stage.coils.max_current_A
    out.append(f"peak phase current amplitude {rep.phase_current_A:.4g} A{_where(rep.peak_at.get('phase_current_A'))}, "
               f"limit {imax:.4g} A")
    return out
