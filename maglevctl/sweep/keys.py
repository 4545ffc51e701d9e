"""Which stage-file keys a sweep may vary, their types and the units their values take.

A key is a dotted stage-file key of the plant, ``mass.mass_kg``, with an index for a list
value: ``mass.inertia_kgm2[2]`` (Izz), ``sensors.vertical_range_m[1]``. Its type comes from
the stage schema (maglevctl/stage/description.py), its unit from the suffix of its name, the
same convention the stage file uses (``_kg``, ``_m``, ``_rad``, ``_s``, ``_hz``, ``_mps2``):
values of those keys must carry a unit of that dimension (``5.91kg``, ``10nm``). Keys in
units :mod:`maglevctl.units` does not parse (``_A``, ``_ohm``, ``_Npm``, ...) take a bare
number in the unit of their name, or that unit written as in the name (``19.44ohm``).

Refused, each with the reason: ``limits.*`` and ``home.*`` (they are compiled into the plan,
which a sweep compiles once per worker), ``controllers.*`` (the controller stays nominal;
the sweep varies the plant) and ``name``.
"""

from __future__ import annotations

import dataclasses
import re
import typing
from dataclasses import dataclass

from maglevctl.stage.description import Stage
from maglevctl.units import ACCEL, ANGLE, FREQUENCY, LENGTH, MASS, TIME, Dim


class SpecError(ValueError):
    """A --vary argument is malformed or names a key a sweep cannot vary; the message names it."""


# suffix of a key's name -> the dimension its values carry (parsed with maglevctl.units)
PARSED_UNITS: dict[str, Dim] = {"kg": MASS, "m": LENGTH, "rad": ANGLE, "s": TIME, "hz": FREQUENCY, "mps2": ACCEL}
# suffix -> how the unit reads; values are bare numbers in it (or carry the suffix itself)
NAMED_UNITS: dict[str, str] = {"kgm2": "kg m^2", "T": "T", "m2": "1/m^2", "m3": "m^3", "NpA": "N/A",
                               "ohm": "ohm", "H": "H", "A": "A", "Npm": "N/m", "Nmprad": "N m/rad"}

REFUSED: dict[str, str] = {
    "limits": "is a limit of the plan: limits and the home pose are compiled into the setpoints, which a sweep "
              "compiles once; give another value with --stage (one sweep per value)",
    "home": "is the home pose, where the plan starts: it is compiled into the setpoints, which a sweep compiles "
            "once; give another value with --stage (one sweep per value)",
    "controllers": "belongs to the controller, which stays nominal while the sweep varies the plant; "
                   "give another value with --stage",
    "name": "is the stage's name, not a property of the plant",
}

_KEY_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)(?:\[([0-9]+)\])?$")


@dataclass(frozen=True)
class Key:
    """One variable leaf of the stage: ``path`` to the value, ``index`` into a list value.

    ``kind`` is "float", "int", "bool" or "str"; ``dim`` the dimension values must carry
    (None: a bare number); ``unit`` the SI unit as it reads ("kg", "N/m", "" for none).
    """

    text: str
    path: tuple[str, ...]
    index: int | None
    kind: str
    dim: Dim | None
    unit: str
    suffix: str  # the unit as the name spells it ("Npm"), accepted after a bare number

    @property
    def ordered(self) -> bool:
        """Whether values have an order a rank correlation can use (a seed's has none)."""
        return self.kind in ("float", "int") and self.path[-1] != "seed"

    def nominal(self, stage_dict: dict):
        """The key's value in a stage dict (stage.description.to_dict)."""
        v = stage_dict
        for p in self.path:
            v = v[p]
        return v if self.index is None else v[self.index]


def lookup(text: str) -> Key:
    """The Key for ``text`` ("mass.mass_kg", "mass.inertia_kgm2[0]"); raises SpecError."""
    m = _KEY_RE.match(text.strip())
    if not m:
        raise SpecError(f"'{text}' is not a stage key: write it as in the stage file, e.g. mass.mass_kg or "
                        "mass.inertia_kgm2[2]")
    path = tuple(m.group(1).split("."))
    index = None if m.group(2) is None else int(m.group(2))
    if path[0] in REFUSED:
        raise SpecError(f"'{text}' {REFUSED[path[0]]}")
    tp: typing.Any = Stage
    for depth, name in enumerate(path):
        if not (dataclasses.is_dataclass(tp) and isinstance(tp, type)):
            raise SpecError(f"'{text}': '{'.'.join(path[:depth])}' is a value, not a table")
        hints = {f.name: typing.get_type_hints(tp)[f.name] for f in dataclasses.fields(tp) if f.name != "source"}
        if name not in hints:
            where = ".".join(path[:depth]) or "the stage"
            close = _did_you_mean(name, hints)
            hint = f" (did you mean '{'.'.join(path[:depth] + (close,))}'?)" if close else f" (keys of {where}: {', '.join(hints)})"
            raise SpecError(f"unknown stage key '{'.'.join(path[:depth + 1])}'{hint}")
        tp = hints[name]
    if dataclasses.is_dataclass(tp):
        raise SpecError(f"'{text}' is a table; vary one of its keys, e.g. {text}.{dataclasses.fields(tp)[0].name}")
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if index is None:
            raise SpecError(f"'{text}' is a list of {len(args)}: vary one entry, e.g. {text}[0]")
        if index >= len(args):
            raise SpecError(f"'{text}': index {index} is past the end of a list of {len(args)} (0..{len(args) - 1})")
        tp = args[index]
    elif index is not None:
        raise SpecError(f"'{text}': '{'.'.join(path)}' is not a list; leave out the [{index}]")
    kind = {float: "float", int: "int", bool: "bool", str: "str"}[tp]
    suffix = path[-1].rsplit("_", 1)[-1] if "_" in path[-1] else ""
    dim = PARSED_UNITS.get(suffix) if kind == "float" else None
    unit = (dim and _si_unit(suffix)) or (NAMED_UNITS.get(suffix, "") if kind == "float" else "")
    return Key(text.strip(), path, index, kind, dim, unit, suffix if kind == "float" and not dim and unit else "")


def _si_unit(suffix: str) -> str:
    return {"kg": "kg", "m": "m", "rad": "rad", "s": "s", "hz": "Hz", "mps2": "m/s^2"}[suffix]


def _did_you_mean(word: str, options) -> str | None:
    import difflib

    close = difflib.get_close_matches(word, list(options), n=1)
    return close[0] if close else None


def set_value(overrides: dict, key: Key, value, stage_dict: dict) -> None:
    """Put ``value`` at ``key`` into the nested ``overrides`` (stage-file shape).

    A list key is written whole: the other entries from ``overrides`` when an earlier key
    set them, else from ``stage_dict``.
    """
    node = overrides
    for p in key.path[:-1]:
        node = node.setdefault(p, {})
    last = key.path[-1]
    if key.index is None:
        node[last] = value
        return
    if last not in node:
        whole = stage_dict
        for p in key.path:
            whole = whole[p]
        node[last] = list(whole)
    node[last][key.index] = value
