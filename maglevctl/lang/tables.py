"""The LALR parser of one line (``grammar.lark``), with its tables cached per user.

Building the tables takes about a tenth of a ``check``; loading them a few milliseconds. So
the first process builds them and saves them in the user's cache directory
(``platformdirs.user_cache_dir("maglevctl")``, or ``$MAGLEVCTL_CACHE_DIR``), in a file named by
everything they depend on (the grammar, the options, the lark and Python versions). The
installed package is never written: a read-only install works the same. A cache that is
missing, damaged, unreadable or not writable only costs the build.
"""

from __future__ import annotations

import hashlib
import os
import sys
from functools import lru_cache
from importlib import resources
from pathlib import Path

from maglevctl.io import atomic_path

LARK_OPTIONS = {"parser": "lalr", "start": "line", "lexer": "contextual", "maybe_placeholders": False}


def cache_dir() -> Path | None:
    """Where the tables are cached, or None when no user cache directory can be named."""
    env = os.environ.get("MAGLEVCTL_CACHE_DIR")
    if env:
        return Path(env)
    try:
        import platformdirs

        return Path(platformdirs.user_cache_dir("maglevctl"))
    except Exception:  # noqa: BLE001 - no home directory, say: parse without a cache
        return None


def tables_path(text: str) -> Path | None:
    """The cache file for the grammar ``text``, or None without a cache directory."""
    import lark

    base = cache_dir()
    if base is None:
        return None
    key = hashlib.sha256(f"{text}{LARK_OPTIONS}{lark.__version__}{sys.version}".encode()).hexdigest()[:16]
    return base / f"grammar-{key}.lark-tables"


@lru_cache(maxsize=1)
def line_parser():
    """The LALR parser for one line, reused for the process (the grammar is constant)."""
    from lark import Lark

    text = resources.files("maglevctl.lang").joinpath("grammar.lark").read_text(encoding="utf-8")
    path = tables_path(text)
    if path is not None:
        try:
            with open(path, "rb") as fh:
                return Lark.load(fh)
        except Exception:  # noqa: BLE001 - no cache, or a damaged one: build the tables again
            pass
    parser = Lark(text, **LARK_OPTIONS)
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)  # the user's own, like the rest of the cache
            with atomic_path(path) as tmp, open(tmp, "wb") as fh:
                parser.save(fh)
        except OSError:
            pass  # an unwritable cache parses the same, only starts slower
    return parser
