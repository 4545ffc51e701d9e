"""Stream fuzzing (issue 14): whatever a .npz holds, `run` reads it as a setpoint stream or
refuses it with E-stream diagnostics; a stream it reads runs, and reports strict JSON."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzing import fuzz
from maglevctl import strictjson
from maglevctl.diagnostics import DiagnosticError
from maglevctl.plan.exposure import table as exposure_table
from maglevctl.plan.load import MEMBER_CAPS, load_stream
from maglevctl.run import execute, to_json

T = 2e-4
HOME = np.array([0.0, 0.0, 50e-6, 0.0, 0.0, 0.0])
MEMBERS = sorted(MEMBER_CAPS)


def compiled_like(n: int) -> dict[str, np.ndarray]:
    """What `maglevctl compile` writes for a hold of n samples: every member, valid."""
    return {"t": np.arange(n) * T, "pos": np.tile(HOME, (n, 1)), "vel": np.zeros((n, 6)), "acc": np.zeros((n, 6)),
            "jerk": np.zeros((n, 6)), "line": np.ones(n, np.int32), "stmt": np.zeros(n, np.int32),
            "iteration": np.full(n, -1, np.int32), "site": np.full(n, -1, np.int32), "approach": np.zeros(n, bool),
            "statement_file": np.array(["p.prog"]), "statement_line": np.array([1], np.int32),
            "statement_text": np.array(["dwell 1s"]), **exposure_table(())}


ODD_ARRAYS = st.sampled_from([
    np.array([]), np.array(3.0), np.array([np.nan]), np.array([np.inf, 1.0]), np.array(["x", "y"]),
    np.array([1 + 2j]), np.array([object()], dtype=object), np.zeros((2, 3, 4)), np.array([2**62], np.int64),
    np.array([-(2**31)], np.int32), np.array([True, False]), np.array([1e308, -1e308]), np.zeros((0, 6)),
])


@st.composite
def streams(draw) -> dict[str, np.ndarray]:
    n = draw(st.integers(1, 60))
    d = compiled_like(n)
    for _ in range(draw(st.integers(0, 4))):
        key = draw(st.sampled_from(MEMBERS + ["junk", "t.extra"]))
        kind = draw(st.sampled_from(["drop", "odd", "cast", "poison", "reshape", "fortran", "shift"]))
        if kind == "drop":
            d.pop(key, None)
        elif kind == "odd" or key not in d:
            d[key] = draw(ODD_ARRAYS)
        elif kind == "cast" and d[key].dtype.kind in "biuf":
            d[key] = d[key].astype(draw(st.sampled_from([np.float32, np.int64, np.uint8, np.bool_, np.float16, "U4"])))
        elif kind == "poison" and d[key].size and d[key].dtype.kind == "f":
            a = d[key].copy()
            a.flat[draw(st.integers(0, a.size - 1))] = draw(st.sampled_from([math.nan, math.inf, -math.inf, 1e300]))
            d[key] = a
        elif kind == "reshape" and d[key].size:
            d[key] = d[key].reshape(-1)[: draw(st.integers(0, d[key].size))]
        elif kind == "fortran" and d[key].ndim == 2:
            d[key] = np.asfortranarray(d[key])
        elif kind == "shift" and d[key].dtype.kind in "iuf":
            shift = np.asarray(draw(st.sampled_from([1, -2, 10**6, 0.5]))).astype(d[key].dtype)  # wraps, no error
            d[key] = d[key] + shift
    return d


def _check(path, stage) -> None:
    try:
        sp = load_stream(path, stage)
    except DiagnosticError as err:
        assert err.diagnostics and all(d.code == "E-stream" for d in err.diagnostics)
        return
    assert len(sp) >= 1 and sp.chunk(0, len(sp)).pos.shape == (len(sp), 6)
    r = execute(stage, sp, seed=1, threads=False)
    strictjson.loads(strictjson.dumps(to_json(r)))


def _write(d: dict, compressed: bool) -> bytes:
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **d)
    return buf.getvalue()


@pytest.mark.slow
@fuzz(40)
@given(d=streams(), compressed=st.booleans())
def test_mutated_members_are_read_or_refused(stage, tmp_path_factory, d, compressed):
    p = tmp_path_factory.mktemp("stream") / "s.npz"
    p.write_bytes(_write(d, compressed))
    _check(p, stage)


@pytest.mark.slow
@fuzz(40)
@given(n=st.integers(1, 40), compressed=st.booleans(),
       edits=st.lists(st.tuples(st.floats(0, 1), st.sampled_from(["flip", "cut", "insert", "zero"]),
                                st.integers(0, 255)), min_size=1, max_size=6))
def test_damaged_bytes_are_read_or_refused(stage, tmp_path_factory, n, compressed, edits):
    data = bytearray(_write(compiled_like(n), compressed))
    for where, kind, byte in edits:
        i = min(int(where * len(data)), max(len(data) - 1, 0))
        if kind == "flip" and data:
            data[i] ^= 1 << (byte % 8)
        elif kind == "cut":
            del data[i:]
        elif kind == "insert":
            data[i:i] = bytes([byte]) * (1 + byte % 7)
        elif data:
            data[i:i + 8] = bytes(len(data[i:i + 8]))
    p = tmp_path_factory.mktemp("stream") / "s.npz"
    p.write_bytes(bytes(data))
    _check(p, stage)


@pytest.mark.slow
@fuzz(30)
@given(files=st.lists(st.text(max_size=8), max_size=3), lines=st.one_of(
    st.lists(st.integers(-2**40, 2**40), max_size=3).map(lambda v: np.array(v, np.int64)),
    st.lists(st.text(max_size=3), max_size=3).map(np.array), st.just(np.zeros((2, 2)))),
    texts=st.lists(st.text(max_size=12), max_size=3), drop=st.sets(st.sampled_from(["file", "line", "text", "stmt"])))
def test_tampered_statement_tables_are_read_or_refused(stage, tmp_path_factory, files, lines, texts, drop):
    d = compiled_like(20)
    d["statement_file"], d["statement_line"], d["statement_text"] = np.array(files, dtype=str), lines, np.array(
        texts, dtype=str)
    for k in drop:
        d.pop(f"statement_{k}" if k != "stmt" else "stmt", None)
    p = tmp_path_factory.mktemp("stream") / "s.npz"
    p.write_bytes(_write(d, False))
    _check(p, stage)
