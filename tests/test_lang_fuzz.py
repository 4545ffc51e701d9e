"""No input may crash the front end: parse + lower raise only DiagnosticError, and every
diagnostic renders."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzing import fuzz

from maglevctl.diagnostics import DiagnosticError, render_all
from maglevctl.ir import MotionProgram
from maglevctl.lang import compile_text, lower, parse

VALID = """\
let pitch = 10mm
limits speed=20mm/s accel=0.5m/s^2 jerk=20m/s^3
move x=-40mm y=-40mm
move rel y=10mm theta=0.1mrad
dwell 50ms
grid cols=3 rows=3 pitch=(pitch,pitch) origin=(-40mm,-40mm) order=serpentine dwell=20ms
circle center=(0mm,0mm) radius=5mm omega=0.5rad/s turns=1
star center=(0mm,0mm) points=5 outer=10mm inner=4mm speed=2.5mm/s
move z=10um
helix center=(0mm,0mm) radius=500um turns=7 rise=70um omega=2.3rad/s
sine axis=y amplitude=1um freq=5Hz cycles=10
repeat 2 {
  move rel y=10mm
  repeat 2 {
    move rel y=-5mm
  }
}
wafer diameter=100mm field=(10mm,10mm) edge=3mm dwell=20ms
"""

ALPHABET = st.sampled_from(list("abcdefgmnorstuxyz0123456789.-+=(){},\"# \n\t^/µ") +
                           ["move ", "rel ", "repeat ", "let ", "mm", "um", "rad/s", "deg", "Hz", "{\n", "}\n",
                            "nan", "inf", "1e999", "circle ", "grid ", "x=", "\u2028", "\x00"])
FAST = fuzz(150)


def _run(stage, text: str) -> None:
    try:
        prog = compile_text(text, "fuzz.prog", stage)
    except DiagnosticError as err:
        assert err.diagnostics
        assert all(d.code.startswith("E-") for d in err.diagnostics)
        render_all(err.diagnostics, err.sources)
        return
    assert isinstance(prog, MotionProgram)
    # the strict API agrees with the one-pass API on a clean program
    assert len(lower(parse(text, "fuzz.prog"), stage).ops) == len(prog.ops)


@pytest.mark.slow
@FAST
@given(text=st.lists(ALPHABET, max_size=80).map("".join))
def test_random_text_never_crashes(stage, text):
    _run(stage, text)


@pytest.mark.slow
@FAST
@given(text=st.text(max_size=200))
def test_arbitrary_unicode_never_crashes(stage, text):
    _run(stage, text)


@st.composite
def mutated(draw):
    text = VALID
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["delete", "insert", "replace", "dupline", "dropline"]))
        i = draw(st.integers(0, len(text)))
        if kind == "delete":
            j = draw(st.integers(i, min(len(text), i + 8)))
            text = text[:i] + text[j:]
        elif kind == "insert":
            text = text[:i] + draw(ALPHABET) + text[i:]
        elif kind == "replace":
            text = text[:i] + draw(ALPHABET) + text[i + 1:]
        else:
            lines = text.split("\n")
            k = draw(st.integers(0, len(lines) - 1))
            if kind == "dupline":
                lines.insert(k, lines[k])
            else:
                del lines[k]
            text = "\n".join(lines)
    return text


@pytest.mark.slow
@fuzz(250)
@given(text=mutated())
def test_mutated_valid_program_never_crashes(stage, text):
    _run(stage, text)


@fuzz(30)
@given(n=st.one_of(st.integers(-1, 3), st.sampled_from([10**9, 10**30])), depth=st.integers(1, 10),
       body=st.sampled_from(["move rel x=1nm", "", "let a = 1mm", "dwell 1ms", "grid cols=30 rows=30 pitch=1um"]))
@pytest.mark.slow
def test_nested_repeats_fail_fast(stage, n, depth, body):
    text = "".join(f"repeat {n} {{\n" for _ in range(depth)) + body + "\n" + "}\n" * depth
    _run(stage, text)
