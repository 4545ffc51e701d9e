"""Golden diagnostics: every bad program in tests/golden/lang/*.prog renders exactly as its
.expected file (its errors, or the warnings of a program that compiles). Regenerate after a
deliberate change with

    MAGLEVCTL_UPDATE_GOLDEN=1 PYTHONPATH=$PWD python -m pytest tests/test_lang_golden.py

and review the diff before committing it.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from maglevctl.diagnostics import DiagnosticError, render_all
from maglevctl.lang import compile_text

GOLDEN = Path(__file__).parent / "golden" / "lang"
PROGRAMS = sorted(GOLDEN.glob("*.prog"))


def render_program(path: Path, stage) -> str:
    """What a user sees for the program at ``path`` (file names relative to the golden dir)."""
    text = path.read_text(encoding="utf-8")
    try:
        program = compile_text(text, path.name, stage, base_dir=path.parent)
    except DiagnosticError as err:
        return render_all(err.diagnostics, err.sources) + "\n"
    if program.diagnostics:  # warnings only
        return render_all(program.diagnostics, program.sources) + "\n"
    return "(no diagnostics)\n"


@pytest.mark.parametrize("path", PROGRAMS, ids=[p.stem for p in PROGRAMS])
def test_golden_diagnostics(path, stage):
    got = render_program(path, stage)
    expected = path.with_suffix(".expected")
    if os.environ.get("MAGLEVCTL_UPDATE_GOLDEN"):
        expected.write_text(got, encoding="utf-8")
    assert expected.exists(), f"no golden file {expected.name}; run with MAGLEVCTL_UPDATE_GOLDEN=1"
    assert got == expected.read_text(encoding="utf-8")


def test_every_bad_line_is_reported(stage):
    """One diagnostic per bad line of syntax.prog: recovery is per line."""
    text = (GOLDEN / "syntax.prog").read_text(encoding="utf-8")
    with pytest.raises(DiagnosticError) as ei:
        compile_text(text, "syntax.prog", stage)
    lines = [d.span.line for d in ei.value.diagnostics]
    assert lines == sorted(lines)
    assert set(lines) == {2, 3, 4, 5, 6, 7, 8, 9, 10}
