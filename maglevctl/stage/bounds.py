"""Sane ranges of every numeric stage key, checked at load before anything is derived.

A stage file may describe another stage than the paper's, so the ranges are wide: about
three orders of magnitude around the paper's values where the physics allows it, tighter
where a value past them would leave the model (small-angle kinematics, a noise peak above
Nyquist, a DAC of more than 24 bits). What they keep out are the values no stage has and
that break the arithmetic downstream: ``pitch_m = 1e-300`` makes the force constant 0 and
hover a division by zero, ``mass_kg = 1e-300`` or a gain of 1e300 overflow the simulator,
``quality = 1e300`` the noise filter, a seed of -1 numpy's generator. docs/model.md lists
the table (a test keeps it in step with ``BOUNDS``).

Patterns are dotted keys where ``*`` stands for one motor or axis name and ``[xyz]`` for
one of x, y, z (fnmatch); the first pattern that matches a key gives its range. A list
value (``inertia_kgm2``) has each element checked against its key's range.
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Range:
    lo: float
    hi: float
    unit: str = ""

    def show(self) -> str:
        u = f" {self.unit}" if self.unit else ""
        fmt = "{}" if isinstance(self.lo, int) and isinstance(self.hi, int) else "{:g}"
        return f"[{fmt.format(self.lo)}, {fmt.format(self.hi)}]{u}"


BOUNDS: dict[str, Range] = {
    "mass.mass_kg": Range(0.01, 1000.0, "kg"),
    "mass.gravity_mps2": Range(0.1, 100.0, "m/s^2"),
    "mass.inertia_kgm2": Range(1e-6, 100.0, "kg*m^2"),
    "mass.products_kgm2": Range(-100.0, 100.0, "kg*m^2"),
    "motors.*.[xy]_m": Range(-1.0, 1.0, "m"),
    "force_law.remanence_T": Range(0.01, 3.0, "T"),
    "force_law.turn_density_per_m2": Range(100.0, 1e10, "1/m^2"),
    "force_law.n_pitches": Range(1, 100),
    "force_law.G_m3": Range(1e-12, 1.0, "m^3"),
    "force_law.pitch_m": Range(1e-3, 1.0, "m"),
    "force_law.nominal_gap_m": Range(1e-6, 0.1, "m"),
    "force_law.paper_force_constant_NpA": Range(0.0, 1e6, "N/A"),
    "coils.resistance_ohm": Range(1e-3, 1e4, "ohm"),
    "coils.*_current_A": Range(1e-3, 1e4, "A"),
    "coils.trip_saturated_s": Range(1e-4, 1e4, "s"),
    "dac.bits": Range(1, 24),
    "dac.span_A": Range(1e-3, 1e4, "A"),
    "springs.kz_Npm": Range(0.0, 1e8, "N/m"),
    "springs.k*_Nmprad": Range(0.0, 1e6, "N*m/rad"),
    "sensors.*_resolution_m": Range(0.0, 1e-3, "m"),
    "sensors.x_beam_y_m": Range(-1.0, 1.0, "m"),
    "sensors.y_beam_baseline_m": Range(1e-3, 2.0, "m"),
    "sensors.[xy]_range_m": Range(-1.0, 1.0, "m"),
    "sensors.vertical_range_m": Range(-0.1, 0.1, "m"),
    "noise.*_rms_m": Range(0.0, 1e-5, "m"),
    "noise.angular_rms_rad": Range(0.0, 1e-4, "rad"),
    "noise.peak_hz": Range(0.01, 1e5, "Hz"),  # and below Nyquist (description._validate)
    "noise.quality": Range(0.5, 1e4),  # and above 0.5
    "noise.white_fraction": Range(0.0, 1.0),
    "noise.seed": Range(0, 2**63 - 1),  # run --seed's range
    "disturbance.lateral_N": Range(0.0, 1e3, "N"),
    "disturbance.vertical_N": Range(0.0, 1e3, "N"),
    "disturbance.angular_Nm": Range(0.0, 1e2, "N*m"),
    "disturbance.peak_hz": Range(0.01, 1e5, "Hz"),  # and below Nyquist (description._validate)
    "disturbance.quality": Range(0.5, 1e4),  # and above 0.5
    "controllers.computation_delay_samples": Range(0, 10),
    "controllers.sample_period_s": Range(1e-5, 1e-2, "s"),
    "controllers.*.gain": Range(1e-3, 1e12, "N/m or N*m/rad"),
    "controllers.*.zero": Range(1e-3, 1e6, "rad/s"),
    "controllers.*.pole": Range(1e-3, 1e6, "rad/s"),  # and below Nyquist
    "controllers.*.integrator_zero": Range(0.0, 1e6, "rad/s"),
    "controllers.*.paper_gain": Range(0.0, 1e12),  # 0: no printed discrete form
    "controllers.*.paper_*": Range(-1.0, 1.0),  # inside the unit circle where given
    "limits.planar_speed_mps": Range(1e-6, 10.0, "m/s"),
    "limits.noise_margin_m": Range(0.0, 1e-3, "m"),
    "limits.noise_margin_rad": Range(0.0, 1e-3, "rad"),
    "limits.[xy].min": Range(-1.0, 1.0, "m"),
    "limits.[xy].max": Range(-1.0, 1.0, "m"),
    "limits.z.min": Range(-0.1, 0.1, "m"),
    "limits.z.max": Range(-0.1, 0.1, "m"),
    "limits.*.min": Range(-0.1, 0.1, "rad"),  # small-angle kinematics
    "limits.*.max": Range(-0.1, 0.1, "rad"),
    "limits.[xyz].vel": Range(1e-6, 10.0, "m/s"),
    "limits.[xyz].acc": Range(1e-6, 1e3, "m/s^2"),
    "limits.[xyz].jerk": Range(1e-6, 1e6, "m/s^3"),
    "limits.*.vel": Range(1e-6, 100.0, "rad/s"),
    "limits.*.acc": Range(1e-6, 1e4, "rad/s^2"),
    "limits.*.jerk": Range(1e-6, 1e7, "rad/s^3"),
    "home.pose": Range(-1.0, 1.0, "m or rad"),  # and inside the limits
}

MAX_NAME_CHARS = 200


def bound_for(key: str) -> Range | None:
    """The range of a dotted key, None for a key without one (strings and flags)."""
    for pattern, rng in BOUNDS.items():
        if fnmatch.fnmatchcase(key, pattern):
            return rng
    return None


def leaves(data: dict, prefix: str = ""):
    """(dotted key, value) of every leaf of a nested dict; lists are one leaf."""
    for k, v in data.items():
        if isinstance(v, dict):
            yield from leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


ELEMENTS = {"mass.inertia_kgm2": ("Ixx", "Iyy", "Izz"), "mass.products_kgm2": ("Ixy", "Ixz", "Iyz"),
            "sensors.vertical_range_m": ("low", "high"),
            "sensors.x_range_m": ("low", "high"), "sensors.y_range_m": ("low", "high"), "home.pose": ("x", "y", "z", "theta", "psi", "phi")}
"""Names of the elements of list keys, for messages."""


def out_of_bounds(key: str, value) -> str | None:
    """None when ``value`` (a number or a list of them) lies in the key's range, else why not:
    the text that follows "key 'KEY'" in the message (" must be positive, got 0")."""
    rng = bound_for(key)
    if rng is None:
        return None
    is_list = isinstance(value, (list, tuple))
    names = ELEMENTS.get(key, ())
    for i, v in enumerate(value if is_list else [value]):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue  # the schema's own check names the type
        tag = (f" {names[i]}" if i < len(names) else f"[{i}]") if is_list else ""
        if isinstance(v, float) and not math.isfinite(v):
            return f"{tag} must be finite, got {v!r}"
        if rng.lo > 0 >= v:
            return f"{tag} must be positive, got {show_number(v)}"
        if not rng.lo <= v <= rng.hi:
            return f"{tag} = {show_number(v)} lies outside the sane range {rng.show()}"
    return None


def show_number(v) -> str:
    """A number for a message: a huge integer by its size, not its 5000 digits (str() of an
    integer past 4300 digits raises)."""
    if isinstance(v, int) and abs(v) >= 10**15:
        digits = int(abs(v).bit_length() * math.log10(2)) + 1
        digits -= 10 ** (digits - 1) > abs(v)
        return f"{'-' if v < 0 else ''}an integer of {digits} digits"
    return f"{v:g}" if isinstance(v, float) else str(v)
