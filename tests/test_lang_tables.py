"""lang/tables.py: the parser's cached tables parse exactly as freshly built ones; the cache is
the user's, never the package's; a missing, damaged or unwritable cache only costs the build."""

from pathlib import Path

import pytest

from maglevctl.lang import tables
from maglevctl.lang.parser import parse_partial

PROGRAM = "let p = 10mm\nmove x=p y=-2mm\nrepeat 2 {\n  move rel x=1mm\n}\nmove x=1mm y\ncircle radius=5mm ?\n"


def _report(text):
    prog, diags = parse_partial(text, "t.prog")
    return repr(prog), [(d.code, d.message, d.span) for d in diags]


def _cached_files(folder: Path):
    return sorted(folder.glob("grammar-*.lark-tables")) if folder.is_dir() else []


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("MAGLEVCTL_CACHE_DIR", str(folder))
    tables.line_parser.cache_clear()
    yield folder
    tables.line_parser.cache_clear()


def test_cached_tables_parse_as_built_ones(cache):
    built = _report(PROGRAM)  # builds and writes the cache
    (path,) = _cached_files(cache)
    tables.line_parser.cache_clear()
    assert _report(PROGRAM) == built  # loaded from it
    assert built[1], "the program has errors, so their messages are compared too"
    assert path.stat().st_mtime_ns == _cached_files(cache)[0].stat().st_mtime_ns  # read, not written again


def test_damaged_cache_is_rebuilt(cache):
    built = _report(PROGRAM)
    (path,) = _cached_files(cache)
    path.write_bytes(b"not a parser")
    tables.line_parser.cache_clear()
    assert _report(PROGRAM) == built
    assert path.read_bytes() != b"not a parser"  # rewritten


def test_unwritable_cache_still_parses(cache):
    cache.parent.mkdir(exist_ok=True)
    cache.write_text("a file where the cache folder would be")  # mkdir and the write fail
    assert _report(PROGRAM)[1]
    assert cache.is_file()


def test_no_cache_directory_still_parses(monkeypatch):
    monkeypatch.setattr(tables, "cache_dir", lambda: None)
    tables.line_parser.cache_clear()
    try:
        assert _report(PROGRAM)[1]
    finally:
        tables.line_parser.cache_clear()


def test_the_cache_is_the_users_not_the_packages(monkeypatch):
    """A read-only install: the tables go to the user's cache directory, never into the package."""
    monkeypatch.delenv("MAGLEVCTL_CACHE_DIR", raising=False)
    import platformdirs

    path = tables.tables_path("grammar")
    package = Path(tables.__file__).resolve().parent.parent
    assert path.parent == Path(platformdirs.user_cache_dir("maglevctl"))
    assert package not in path.resolve().parents
