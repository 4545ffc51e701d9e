"""Dose and irradiance values with units, for the grid options: ``20mJ/cm^2``, ``400mW/cm^2``.

``maglevctl.units`` knows lengths, angles and times; a dose (energy per area) and an
irradiance (power per area) need a mass dimension it does not have, so the two are parsed
here, for the CLI of ``grid`` only. Values come back in SI: J/m^2 and W/m^2.
"""

from __future__ import annotations

import math
import re

from maglevctl.units import UnitError

_PREFIX = {"": 1.0, "k": 1e3, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "μ": 1e-6}
_AREA = {"m^2": 1.0, "cm^2": 1e-4, "mm^2": 1e-6}
_NUMBER = r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_QTY = re.compile(rf"^\s*({_NUMBER})\s*([A-Za-zµμ]+)/([A-Za-z]+\^2)\s*$")


def _parse(text: str, base: str, what: str, example: str) -> float:
    m = _QTY.match(text)
    if m:
        num, top, area = m.groups()
        if top.endswith(base) and top[: -len(base)] in _PREFIX and area in _AREA:
            v = float(num) * _PREFIX[top[: -len(base)]] / _AREA[area]
            if not math.isfinite(v):
                raise UnitError(f"'{text}' is not finite")
            return v
    raise UnitError(f"'{text}' is not {what}: use a value with a unit such as {example} "
                    f"({base} with an optional k, m or u prefix, per m^2, cm^2 or mm^2)")


def unit_of(text: str) -> str | None:
    """The unit of a dose or irradiance text ('2mJ/cm^2' -> 'mJ/cm^2'), or None."""
    m = re.search(r"[A-Za-zµμ]+/[A-Za-z]+\^2\s*$", text)
    return m.group(0).strip() if m else None


def parse_dose(text: str) -> float:
    """'20mJ/cm^2' -> 200.0 (J/m^2). Raises UnitError naming the text."""
    return _parse(text, "J", "an energy per area (a dose)", "20mJ/cm^2")


def parse_irradiance(text: str) -> float:
    """'400mW/cm^2' -> 4000.0 (W/m^2). Raises UnitError naming the text."""
    return _parse(text, "W", "a power per area (an irradiance)", "400mW/cm^2")
