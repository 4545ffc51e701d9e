"""Line ends, escaping and diagnostics rendering on hostile text (issue 14, text)."""

from __future__ import annotations

import time

import pytest

from maglevctl.diagnostics import SHOWN_COLUMNS, Diagnostic, DiagnosticError, Span, render, render_all
from maglevctl.lang import compile_text
from maglevctl.lang.parser import parse_partial
from maglevctl.text import escape, line_col, split_lines


@pytest.mark.parametrize("sep", ["\v", "\f", "\x1c", "\x1d", "\x1e", "\x85", "\u2028", "\u2029"])
def test_only_newlines_end_lines(sep):
    assert split_lines(f"a{sep}b\nc") == [f"a{sep}b", "c"]
    assert f"a{sep}b\nc".splitlines() != [f"a{sep}b", "c"]  # what str.splitlines would do


def test_split_lines_ends():
    assert split_lines("") == []
    assert split_lines("a\r\nb\rc\n") == ["a", "b", "c"]
    assert split_lines("a\n\n") == ["a", ""]
    assert line_col("ab\r\ncd\ref", 7) == (3, 1)
    assert line_col("ab\u2028cd", 4) == (1, 5)


def test_vertical_tab_does_not_end_a_comment(stage):
    # with str.splitlines the VT ended the comment and 'move x=99mm' was a statement
    prog = compile_text("move x=1mm # a comment\vmove x=99mm\n", "vt.prog", stage)
    assert len(prog.ops) == 1


@pytest.mark.parametrize("sep", ["\v", "\f", "\u2028", "\x85"])
def test_line_numbers_do_not_shift(sep):
    _, diags = parse_partial(f"# one{sep}still one\nmove x=1qq\n", "f.prog")
    assert [d.span.line for d in diags] == [2]


def test_vertical_tab_in_code_is_a_syntax_error():
    _, diags = parse_partial("move x=1mm\vy=2mm\n", "f.prog")
    assert [(d.code, d.span.line) for d in diags] == [("E-syntax", 1)]
    assert "'\\x0b'" in diags[0].message


def test_escape_controls_separators_and_bidi():
    assert escape("a\nb\x1b[2J\u2028\u202e\x7f\t") == "a\\x0ab\\x1b[2J\\u2028\\u202e\\x7f\\x09"
    assert escape("plain µm ü 日本") == "plain µm ü 日本"


def test_render_escapes_file_message_and_line():
    d = Diagnostic("error", "E-x", "bad \x1b[31mvalue\n", Span("a\nb.prog", 1, 6, 1, 7))
    out = render(d, {"a\nb.prog": "move\x1bx=1\n"})
    assert out.count("\n") == 2  # head, source line, caret line
    head, src, caret = out.split("\n")
    assert head.startswith("a\\x0ab.prog:1:6: ") and "\\x1b[31mvalue\\x0a" in head
    assert src.endswith("move\\x1bx=1")
    # the caret stands under 'x', past the four characters of the escape
    assert caret.index("^") - caret.index("|") - 2 == len("move\\x1b")


def test_long_line_is_shown_around_the_caret():
    line = "a" * 5000 + "X" + "b" * 5000
    d = Diagnostic("error", "E-x", "m", Span("f", 1, 5001, 1, 5002))
    _, src, caret = render(d, {"f": line}).split("\n")
    body = src.split("| ", 1)[1]
    assert len(body) <= SHOWN_COLUMNS + 6 and body.startswith("...") and body.endswith("...")
    assert body[caret.index("^") - caret.index("|") - 2] == "X"


@pytest.mark.slow
def test_render_all_is_linear_and_limited():
    n = 100_000
    text = "move x=1qq\n" * n
    diags = [Diagnostic("error", "E-unit", "unknown unit", Span("f", i + 1, 8, i + 1, 10)) for i in range(n)]
    t0 = time.perf_counter()
    out = render_all(diags, {"f": text})
    assert time.perf_counter() - t0 < 20  # a generous guard: it was quadratic (hours)
    assert out.count("\n") == 3 * n - 1
    short = render_all(diags, {"f": text}, limit=10)
    assert short.endswith(f"... and {n - 10} more diagnostics, not shown")


@pytest.mark.slow
def test_every_bad_line_keeps_its_number(stage):
    with pytest.raises(DiagnosticError) as ei:
        compile_text("move x=1qq\v\n" * 10_000, "qq.prog", stage)
    assert [d.span.line for d in ei.value.diagnostics] == list(range(1, 10_001))


def test_a_statement_of_too_many_words_is_refused_before_parsing():
    from maglevctl.lang.parser import MAX_WORDS

    _, diags = parse_partial("move " + "1 " * 4900 + "\nmove x=1qq\n", "f.prog")
    assert [(d.code, d.span.line) for d in diags] == [("E-too-large", 1), ("E-unit", 2)]
    assert diags[0].message == f"statement of 4901 words; the limit is {MAX_WORDS}"


def test_programs_are_read_with_a_cap(stage):
    from maglevctl.lang import MAX_PROGRAM_BYTES, load_program

    with pytest.raises(DiagnosticError) as ei:
        load_program("/dev/zero", stage)
    (d,) = ei.value.diagnostics
    assert d.code == "E-too-large" and f"{MAX_PROGRAM_BYTES:,} bytes" in d.message


def test_grid_refuses_a_program_check_could_not_read(tmp_path, monkeypatch):
    from click.testing import CliRunner

    import maglevctl.lang
    from maglevctl.cli import cli

    monkeypatch.setattr(maglevctl.lang, "MAX_PROGRAM_BYTES", 100)
    r = CliRunner().invoke(cli, ["grid", "--wafer", "50mm", "--field", "10mm", "--format", "prog", "-o",
                                 str(tmp_path / "g.prog")])
    assert r.exit_code == 1 and "past the 100-byte cap for programs" in r.stderr
    assert not (tmp_path / "g.prog").exists()
