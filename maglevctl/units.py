"""Physical quantities with units: ``10mm``, ``2.5mm/s``, ``0.5m/s^2``, ``20nm``.

A :class:`Dim` holds the exponents of (length, angle, time, mass). Values are converted to SI
on parse (m, rad, s, kg). Used by the motion language and by CLI options such as
``--settle 20nm``. Mass enters through exposure doses (``20mJ/cm^2`` is 200 J/m^2 =
200 kg/s^2), irradiances (``400mW/cm^2``) and the platen masses of ``sweep --vary``
(``5.91kg``, ``120g``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Dim:
    length: int = 0
    angle: int = 0
    time: int = 0
    mass: int = 0

    def __mul__(self, o: "Dim") -> "Dim":
        return Dim(self.length + o.length, self.angle + o.angle, self.time + o.time, self.mass + o.mass)

    def __truediv__(self, o: "Dim") -> "Dim":
        return Dim(self.length - o.length, self.angle - o.angle, self.time - o.time, self.mass - o.mass)

    def __pow__(self, n: int) -> "Dim":
        return Dim(self.length * n, self.angle * n, self.time * n, self.mass * n)

    def describe(self) -> str:
        return DIM_NAMES.get(self, self.si_unit())

    def si_unit(self) -> str:
        exps = (("kg", self.mass), ("m", self.length), ("rad", self.angle), ("s", self.time))
        num = [u + (f"^{e}" if e != 1 else "") for u, e in exps if e > 0]
        den = [u + (f"^{-e}" if e != -1 else "") for u, e in exps if e < 0]
        s = "*".join(num) or "1"
        return s + ("/" + "/".join(den) if den else "")


DIMENSIONLESS = Dim()
LENGTH = Dim(length=1)
ANGLE = Dim(angle=1)
TIME = Dim(time=1)
FREQUENCY = Dim(time=-1)
SPEED = Dim(length=1, time=-1)
ACCEL = Dim(length=1, time=-2)
JERK = Dim(length=1, time=-3)
ANG_SPEED = Dim(angle=1, time=-1)
ANG_ACCEL = Dim(angle=1, time=-2)
ANG_JERK = Dim(angle=1, time=-3)
DOSE = Dim(mass=1, time=-2)  # energy per area, J/m^2
IRRADIANCE = Dim(mass=1, time=-3)  # power per area, W/m^2
MASS = Dim(mass=1)

DIM_NAMES = {
    DIMENSIONLESS: "a plain number",
    LENGTH: "a length",
    ANGLE: "an angle",
    TIME: "a time",
    FREQUENCY: "a frequency",
    SPEED: "a speed",
    ACCEL: "an acceleration",
    JERK: "a jerk",
    ANG_SPEED: "an angular speed",
    ANG_ACCEL: "an angular acceleration",
    ANG_JERK: "an angular jerk",
    DOSE: "an exposure dose (energy per area)",
    IRRADIANCE: "an irradiance (power per area)",
    MASS: "a mass",
}

# unit symbol -> (factor to SI, dimension)
BASE_UNITS: dict[str, tuple[float, Dim]] = {
    "m": (1.0, LENGTH),
    "mm": (1e-3, LENGTH),
    "um": (1e-6, LENGTH),
    "µm": (1e-6, LENGTH),
    "μm": (1e-6, LENGTH),  # Greek mu as well as the micro sign
    "nm": (1e-9, LENGTH),
    "rad": (1.0, ANGLE),
    "mrad": (1e-3, ANGLE),
    "urad": (1e-6, ANGLE),
    "µrad": (1e-6, ANGLE),
    "μrad": (1e-6, ANGLE),
    "deg": (math.pi / 180.0, ANGLE),
    "s": (1.0, TIME),
    "ms": (1e-3, TIME),
    "us": (1e-6, TIME),
    "µs": (1e-6, TIME),
    "μs": (1e-6, TIME),
    "Hz": (1.0, FREQUENCY),
    "kHz": (1e3, FREQUENCY),
    # energy and power, for doses (mJ/cm^2) and irradiances (mW/cm^2) only
    "cm": (1e-2, LENGTH),
    "J": (1.0, Dim(length=2, time=-2, mass=1)),
    "mJ": (1e-3, Dim(length=2, time=-2, mass=1)),
    "W": (1.0, Dim(length=2, time=-3, mass=1)),
    "mW": (1e-3, Dim(length=2, time=-3, mass=1)),
    # masses, for sweep --vary mass.mass_kg=5.91kg±2%
    "kg": (1.0, MASS),
    "g": (1e-3, MASS),
}

_UNIT_RE = re.compile(r"^([A-Za-zµμ]+)(?:\^(-?[0-9]+))?$")


class UnitError(ValueError):
    """A unit string is unknown or malformed; the message names it."""


def parse_unit(text: str) -> tuple[float, Dim]:
    """'mm/s^2' -> (1e-3, ACCEL). Factors multiply to SI. Raises UnitError."""
    if not text:
        return 1.0, DIMENSIONLESS
    parts = text.split("/")
    factor, dim = 1.0, DIMENSIONLESS
    for i, part in enumerate(parts):
        m = _UNIT_RE.match(part)
        if not m or m.group(1) not in BASE_UNITS:
            name = m.group(1) if m else part
            raise UnitError(f"unknown unit '{name}'" + _suggest(name))
        f, d = BASE_UNITS[m.group(1)]
        e = int(m.group(2)) if m.group(2) else 1
        if i == 0:
            factor, dim = factor * f**e, dim * d**e
        else:
            factor, dim = factor / f**e, dim / d**e
    return factor, dim


def _suggest(name: str) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(BASE_UNITS), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


_QTY_RE = re.compile(r"^\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)\s*([A-Za-zµμ][A-Za-zµμ0-9^/\-]*)?\s*$")


def scale(value: float, factor: float) -> float:
    """value * factor, dividing by 10**k for decimal prefixes, so that 50nm is exactly 5e-08
    (50 * 1e-9 is 5.0000000000000004e-08), as the language reads it."""
    if 0.0 < factor < 1.0:
        inv = 1.0 / factor
        k = round(inv)
        if abs(inv - k) <= 1e-9 * inv:
            return value / k
    return value * factor


def parse_quantity(text: str, want: Dim | None = None) -> float:
    """'20nm' -> 2e-8. With ``want``, a value of another dimension raises UnitError."""
    m = _QTY_RE.match(text)
    if not m:
        raise UnitError(f"'{text}' is not a number with a unit, e.g. 20nm or 2.5mm/s")
    value = float(m.group(1))
    factor, dim = parse_unit(m.group(2) or "")
    if want is not None and dim != want:
        raise UnitError(f"'{text}' is {dim.describe()}, expected {want.describe()}")
    return scale(value, factor)


def fmt_length(v_m: float, digits: int | None = None) -> str:
    """Human length with a fitting unit: 2e-8 -> '20 nm' (4 significant digits by default)."""
    a = abs(v_m)
    if a == 0:
        return "0 m"
    for unit, f in (("m", 1.0), ("mm", 1e-3), ("µm", 1e-6), ("nm", 1e-9)):
        if a >= f:
            return f"{v_m / f:.{digits or 4}g} {unit}"
    return f"{v_m / 1e-9:.{digits or 3}g} nm"


def apart(fmt, value: float, limit: float) -> str:
    """``fmt(value)``, with more significant digits where the default would read the same as
    ``fmt(limit)``: '60.001 mm' past a 60 mm limit, not '60 mm'. ``fmt`` takes ``digits``."""
    for digits in (None, *range(5, 13)):
        text = fmt(value, digits=digits)
        if text != fmt(limit, digits=digits):
            return text
    return text
