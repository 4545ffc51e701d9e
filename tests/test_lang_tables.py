"""lang/parser.py: the parser's cached tables parse exactly as freshly built ones, and a
missing, damaged or unwritable cache only costs the build."""

import pytest

from maglevctl.lang import parser
from maglevctl.lang.parser import parse_partial

PROGRAM = "let p = 10mm\nmove x=p y=-2mm\nrepeat 2 {\n  move rel x=1mm\n}\nmove x=1mm y\ncircle radius=5mm ?\n"


def _report(text):
    prog, diags = parse_partial(text, "t.prog")
    return repr(prog), [(d.code, d.message, d.span) for d in diags]


@pytest.fixture
def tables(tmp_path, monkeypatch):
    path = tmp_path / "cache" / "grammar.lark-tables"
    monkeypatch.setattr(parser, "_tables_path", lambda text: path)
    parser._lark.cache_clear()
    yield path
    parser._lark.cache_clear()


def test_cached_tables_parse_as_built_ones(tables):
    built = _report(PROGRAM)  # builds and writes the cache
    assert tables.is_file()
    parser._lark.cache_clear()
    assert _report(PROGRAM) == built  # loaded from it
    assert built[1], "the program has errors, so their messages are compared too"


def test_damaged_cache_is_rebuilt(tables):
    built = _report(PROGRAM)
    tables.write_bytes(b"not a parser")
    parser._lark.cache_clear()
    assert _report(PROGRAM) == built
    assert tables.read_bytes() != b"not a parser"  # rewritten


def test_unwritable_cache_still_parses(tables):
    tables.parent.write_text("a file where the cache folder would be")  # mkdir and the write fail
    assert _report(PROGRAM)[1]
    assert tables.parent.is_file()
