"""Text as maglevctl reads and echoes it: where lines end, and how untrusted text is shown.

* Only ``\\n``, ``\\r\\n`` and ``\\r`` end a line (:func:`split_lines`), in the parser, the
  site files, the diagnostics and every line number. ``str.splitlines`` also breaks at VT,
  FF, FS/GS/RS, NEL, U+2028 and U+2029, which editors do not: a vertical tab would end a
  comment and every line number after it would be off by one.
* Text that came from a user (file names, program lines, values) is echoed through
  :func:`escape`: control characters, line and paragraph separators and the bidirectional
  overrides become ``\\xNN`` / ``\\uNNNN``, so a file name cannot start a new line of output
  or move the terminal's cursor.
"""

from __future__ import annotations

import re

_EOL = re.compile(r"\r\n|\r|\n")


def split_lines(text: str) -> list[str]:
    """The lines of ``text`` without their ends; a final line end adds no empty line."""
    lines = _EOL.split(text)
    if lines[-1] == "":
        lines.pop()
    return lines


def line_col(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of ``text``, lines as split_lines ends them."""
    lines = split_lines(text[:index] + "\0")  # the sentinel stands for the character at index
    return len(lines), len(lines[-1])


def _unsafe() -> dict[int, str]:
    cps = [*range(0x00, 0x20), *range(0x7F, 0xA0), 0x2028, 0x2029, *range(0x202A, 0x202F), *range(0x2066, 0x206A)]
    return {c: (f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}") for c in cps}


_ESCAPES = _unsafe()


def escape(text: str) -> str:
    """``text`` with every control, separator and bidi-override character written as an escape."""
    return text.translate(_ESCAPES)
