"""Stage-file fuzzing (issue 14): whatever a stage file holds, loading it gives a Stage or one
StageError that names the file, and a stage that loads is one the simulator, the loop
analysis and `maglevctl stage` can use."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzing import fuzz
from maglevctl.stage.bounds import bound_for, leaves
from maglevctl.stage.description import builtin_dict, builtin_text
from test_stage_bounds import corner_text, corners, loads_and_runs_or_is_refused, toml_value

KEYS = [k for k, _ in leaves(builtin_dict())]
CORNERS = list(corners())


def toml_of(v) -> str:
    """Any value the strategies make, as TOML (strings JSON-escaped, which TOML reads alike)."""
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_of(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_of(x)}" for k, x in v.items()) + "}"
    return toml_value(v)


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, 5e-324, 1.7976931348623157e308, -1.0]),
    st.integers(-2**70, 2**70), st.sampled_from([10**300, -10**300, 2**63, 2**64, -1]),
)
VALUES = st.recursive(
    st.one_of(NUMBERS, st.booleans(), st.text(max_size=20)),
    lambda inner: st.one_of(st.lists(inner, max_size=8), st.dictionaries(st.sampled_from(["a", "x_m", "gain"]),
                                                                        inner, max_size=3)),
    max_leaves=12,
)


@st.composite
def in_range(draw, key: str):
    """A value inside the key's sane range, log-uniform where the range spans decades."""
    rng = bound_for(key)
    if isinstance(rng.lo, int) and isinstance(rng.hi, int):
        return draw(st.integers(rng.lo, rng.hi))
    if rng.lo > 0:
        return 10 ** draw(st.floats(math.log10(rng.lo), math.log10(rng.hi)))
    return draw(st.floats(rng.lo, rng.hi))


@st.composite
def overrides(draw) -> str:
    """TOML text setting 1 to 4 keys: hostile values, values inside the bounds, or corners."""
    lines = []
    for key in draw(st.lists(st.sampled_from(KEYS), min_size=1, max_size=4, unique=True)):
        table, _, leaf = key.rpartition(".")
        kind = draw(st.sampled_from(["hostile", "inside", "corner"]))
        base = builtin_dict()
        for part in key.split("."):
            base = base[part]
        if kind == "inside" and bound_for(key) is not None:
            n = len(base) if isinstance(base, list) else 0
            v = [draw(in_range(key)) for _ in range(n)] if n else draw(in_range(key))
            lines.append(f"[{table}]\n{leaf} = {toml_of(v)}\n" if table else f"{leaf} = {toml_of(v)}\n")
        elif kind == "corner":
            k, v = draw(st.sampled_from(CORNERS))
            lines.append(corner_text(k, v))
        else:
            v = draw(VALUES)
            lines.append(f"[{table}]\n{leaf} = {toml_of(v)}\n" if table else f"{leaf} = {toml_of(v)}\n")
    return "".join(lines)


@pytest.mark.slow
@fuzz(25)
@given(text=overrides())
def test_overridden_keys_load_and_run_or_are_refused(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("stage") / "s.toml"
    p.write_text(text, encoding="utf-8")
    loads_and_runs_or_is_refused(p)


@st.composite
def mutated_builtin(draw) -> bytes:
    """The built-in stage file with bytes deleted, inserted, replaced or lines duplicated."""
    data = bytearray(builtin_text().encode())
    for _ in range(draw(st.integers(1, 6))):
        i = draw(st.integers(0, len(data)))
        kind = draw(st.sampled_from(["delete", "insert", "replace", "dupline"]))
        if kind == "delete":
            del data[i:i + draw(st.integers(1, 12))]
        elif kind == "insert":
            data[i:i] = draw(st.sampled_from([b"[", b"]", b"=", b"\"", b"e300", b"-", b"0", b"\x00", b"\xff",
                                              b"\n[mass]\n", b"1" * 40, b"{", b"}", b",", b"\v", b"nan", b"inf"]))
        elif kind == "replace" and i < len(data):
            data[i] = draw(st.integers(0, 255))
        else:
            start = data.rfind(b"\n", 0, i) + 1
            end = data.find(b"\n", i)
            data[start:start] = data[start:end + 1 if end >= 0 else len(data)]
    return bytes(data)


@pytest.mark.slow
@fuzz(25)
@given(data=mutated_builtin())
def test_mutated_stage_files_load_and_run_or_are_refused(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("stage") / "s.toml"
    p.write_bytes(data)
    loads_and_runs_or_is_refused(p)
