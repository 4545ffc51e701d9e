"""Every diagnostic code the package can emit is explained in docs/language.md's code table."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parent.parent


def test_every_emitted_code_is_in_the_language_doc():
    emitted = set()
    for src in (ROOT / "maglevctl").rglob("*.py"):
        emitted |= set(re.findall(r'"([EW]-[a-z][a-z-]*)"', src.read_text(encoding="utf-8")))
    doc = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    table = {c for row in re.findall(r"^\| (`[EW]-.*?) \|", doc, flags=re.M)
             for c in re.findall(r"`([EW]-[a-z-]+)`", row)}
    assert emitted, "no codes found in the sources"
    assert sorted(emitted - table) == []
