"""``--vary KEY=SPEC``: what a sweep varies and how, parsed and checked before anything runs.

SPEC forms (values in the key's unit, see keys.py):

- ``5.91kg±2%``, ``5.91kg±0.1kg``, ``±2%``, ``±0.1kg``: normal, the tolerance its standard
  deviation; without a value in front the mean is the nominal (the stage, with --stage);
  ``+-`` is accepted for ``±``;
- ``normal(MEAN,SD)``, ``uniform(LO,HI)``;
- ``LO..HI``: integers from LO to HI inclusive, uniformly (integer keys only);
- ``[a,b,c]``: a grid axis: sample i takes point i mod G of the product of every list
  (G points; the last list runs fastest);
- a single value: every sample takes it.

Drawing (:func:`draw`) depends on ``--seed``, the sample index and the key alone: sample i
is the same whatever N, the executor, or which other keys vary.
"""

from __future__ import annotations

import math
import re
import zlib
from dataclasses import dataclass

from maglevctl.sweep.keys import Key, SpecError, lookup, set_value
from maglevctl.units import UnitError, parse_quantity

_FUNC_RE = re.compile(r"^([A-Za-z_]+)\s*\((.*)\)$", re.S)
_RANGE_RE = re.compile(r"^([-+]?[0-9]+)\s*\.\.\s*([-+]?[0-9]+)$")
_INT_RE = re.compile(r"^[-+]?[0-9]+$")
_NUM_RE = re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?$")
DISTRIBUTIONS = ("normal", "uniform")


@dataclass(frozen=True)
class Vary:
    """One --vary: ``kind`` "normal" (a = mean, b = sd), "uniform" (a = lo, b = hi, floats),
    "range" (a = lo, b = hi, integers, inclusive) or "list" (``values``), all in SI."""

    key: Key
    kind: str
    a: float | int | None = None
    b: float | int | None = None
    values: tuple = ()
    text: str = ""

    @property
    def is_grid(self) -> bool:
        return self.kind == "list"

    def draw(self, rng):
        """One value from ``rng`` (numpy Generator) as a plain Python number."""
        if self.kind == "normal":
            return float(rng.normal(self.a, self.b))
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "range":
            return int(rng.integers(self.a, self.b, endpoint=True))
        raise AssertionError(self.kind)  # lists are grid axes, not draws

    def describe(self) -> str:
        """'normal(mean 5.91 kg, sd 0.1182 kg)', '[1, 2, 3]', 'integers 0..1000'."""
        u = f" {self.key.unit}" if self.key.unit else ""
        if self.kind == "normal":
            return f"normal(mean {self.a:.6g}{u}, sd {self.b:.6g}{u})"
        if self.kind == "uniform":
            return f"uniform({self.a:.6g}{u} to {self.b:.6g}{u})"
        if self.kind == "range":
            return f"integers {self.a}..{self.b}"
        return "[" + ", ".join(_show(v, u) for v in self.values) + "]"


def _show(v, u: str) -> str:
    return f"{v:.6g}{u}" if isinstance(v, float) else str(v).lower() if isinstance(v, bool) else str(v)


def parse(arg: str, nominal: dict) -> Vary:
    """``KEY=SPEC`` -> Vary; ``nominal`` is the stage dict (stage.description.to_dict) that a
    tolerance without a value is taken around. Raises SpecError naming the key."""
    if "=" not in arg:
        raise SpecError(f"'{arg}' must be KEY=SPEC, e.g. mass.mass_kg=5.91kg±2% or noise.seed=0..1000")
    name, spec = (s.strip() for s in arg.split("=", 1))
    key = lookup(name)
    if not spec:
        raise SpecError(f"{key.text}: the SPEC after '=' is empty")
    try:
        vary = _parse_spec(key, spec, nominal)
    except SpecError as exc:
        raise SpecError(f"{key.text}={spec}: {exc}") from None
    return Vary(vary.key, vary.kind, vary.a, vary.b, vary.values, f"{key.text}={spec}")


def _parse_spec(key: Key, spec: str, nominal: dict) -> Vary:
    if spec.startswith("[") or spec.endswith("]"):
        if not (spec.startswith("[") and spec.endswith("]")):
            raise SpecError("a list is written [a,b,c]")
        items = [t.strip() for t in spec[1:-1].split(",")]
        if items == [""]:
            raise SpecError("the list is empty")
        if "" in items:
            raise SpecError("the list has an empty entry")
        return Vary(key, "list", values=tuple(value(key, t) for t in items))
    m = _FUNC_RE.match(spec)
    if m:
        fn, args = m.group(1), [t.strip() for t in m.group(2).split(",")]
        if fn not in DISTRIBUTIONS:
            raise SpecError(f"unknown distribution '{fn}' (known: normal(MEAN,SD), uniform(LO,HI))")
        if len(args) != 2 or "" in args:
            raise SpecError(f"{fn} takes two values: {'normal(MEAN,SD)' if fn == 'normal' else 'uniform(LO,HI)'}")
        _need_float(key, f"{fn}()")
        a, b = value(key, args[0]), value(key, args[1])
        if fn == "normal":
            if b < 0:
                raise SpecError(f"the standard deviation must not be negative, got {args[1]}")
            return Vary(key, "normal", a, b)
        if not a < b:
            raise SpecError(f"uniform(LO,HI) needs LO below HI, got {args[0]} and {args[1]}")
        return Vary(key, "uniform", a, b)
    m = _RANGE_RE.match(spec)
    if m or ".." in spec:
        if key.kind != "int":
            raise SpecError(f"LO..HI is a range of integers, but {key.text} is "
                            + ("a number: use uniform(LO,HI)" + (f" with units, e.g. uniform(1{key.unit},2{key.unit})"
                                                                 if key.unit else "") if key.kind == "float"
                               else f"{_kind_name(key)}: give a list [a,b]"))
        if not m:
            raise SpecError("an integer range is written LO..HI, e.g. 0..1000")
        lo, hi = int(m.group(1)), int(m.group(2))
        if lo > hi:
            raise SpecError(f"the range {lo}..{hi} is empty: LO must not exceed HI")
        return Vary(key, "range", lo, hi)
    if "±" in spec or "+-" in spec:
        sep = "±" if "±" in spec else "+-"
        left, tol = (s.strip() for s in spec.split(sep, 1))
        _need_float(key, "a tolerance ±")
        mean = value(key, left) if left else key.nominal(nominal)
        if not tol:
            raise SpecError("nothing after ±: give the standard deviation, e.g. ±2% or ±0.1" + key.unit)
        if tol.endswith("%"):
            pct = tol[:-1].strip()
            if not _NUM_RE.match(pct):
                raise SpecError(f"'{tol}' is not a percentage")
            if float(pct) < 0:
                raise SpecError(f"the tolerance must not be negative, got {tol}")
            if mean == 0 and float(pct) > 0:
                raise SpecError(f"{tol} of a nominal 0 is 0: give the tolerance in units"
                                + (f", e.g. ±1{key.unit}" if key.unit else ""))
            sd = abs(mean) * float(pct) / 100.0
        else:
            sd = value(key, tol)
            if sd < 0:
                raise SpecError(f"the tolerance must not be negative, got {tol}")
        return Vary(key, "normal", mean, sd)
    return Vary(key, "list", values=(value(key, spec),))


def _kind_name(key: Key) -> str:
    return {"int": "an integer", "float": "a number", "bool": "true or false", "str": "a string"}[key.kind]


def _need_float(key: Key, what: str) -> None:
    if key.kind == "int":
        raise SpecError(f"{what} draws real numbers, but {key.text} is an integer: give a range LO..HI or a list [a,b]")
    if key.kind != "float":
        raise SpecError(f"{what} draws numbers, but {key.text} is {_kind_name(key)}: give a list [a,b]")


def value(key: Key, text: str):
    """One value of ``key`` from ``text``, in SI; raises SpecError saying what was expected."""
    t = text.strip()
    if key.kind == "int":
        if not _INT_RE.match(t):
            raise SpecError(f"'{t}' is not an integer ({key.text} is an integer key)")
        return int(t)
    if key.kind == "bool":
        if t.lower() not in ("true", "false"):
            raise SpecError(f"'{t}' is not true or false ({key.text} is a switch)")
        return t.lower() == "true"
    if key.kind == "str":
        return t[1:-1] if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'" else t
    if key.dim is not None:
        try:
            v = parse_quantity(t, key.dim)
        except UnitError as exc:
            raise SpecError(f"{exc} ({key.text} is in {key.unit})") from None
    else:
        num = t[: -len(key.suffix)].strip() if key.suffix and t.endswith(key.suffix) else t
        if not _NUM_RE.match(num):
            raise SpecError(f"'{t}' is not a number"
                            + (f" in {key.unit}: {key.text} takes a bare number (or one ending in {key.suffix})"
                               if key.unit else f": {key.text} takes a plain number"))
        v = float(num)
    if not math.isfinite(v):
        raise SpecError(f"'{t}' is not finite")
    return v


def grid_size(varies: list[Vary]) -> int:
    """G, the number of points of the grid the lists span (1 without lists)."""
    n = 1
    for v in varies:
        if v.is_grid:
            n *= len(v.values)
    return n


def draw(varies: list[Vary], seed: int, index: int, nominal: dict) -> tuple[dict, dict]:
    """Sample ``index``: (params {key text: value}, overrides in stage-file shape).

    Each random key draws from ``numpy.random.default_rng([seed, index, crc32(key)])``, so a
    sample does not depend on N, the executor, or the other keys; grid keys take point
    ``index mod G`` of the product of the lists (the last list runs fastest).
    """
    import numpy as np

    params: dict = {}
    overrides: dict = {}
    point = index % grid_size(varies)
    radix = 1
    for v in reversed(varies):  # the last list runs fastest
        if v.is_grid:
            params[v.key.text] = v.values[point // radix % len(v.values)]
            radix *= len(v.values)
    for v in varies:
        if not v.is_grid:
            rng = np.random.default_rng([seed, index, zlib.crc32(v.key.text.encode())])
            params[v.key.text] = v.draw(rng)
    params = {v.key.text: params[v.key.text] for v in varies}  # in --vary order
    for v in varies:
        set_value(overrides, v.key, params[v.key.text], nominal)
    return params, overrides


def parse_all(args: list[str], nominal: dict) -> list[Vary]:
    """Every --vary; a key given twice is an error."""
    out: list[Vary] = []
    for arg in args:
        v = parse(arg, nominal)
        if any(o.key.text == v.key.text for o in out):
            raise SpecError(f"{v.key.text} is varied twice: give one --vary per key")
        out.append(v)
    return out
