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


ASCII_FALLBACK = {"µ": "u", "μ": "u", "±": "+-", "×": "x", "°": " deg", "−": "-", "–": "-", "—": "-", "·": "*",
                  "²": "^2", "³": "^3", "≤": "<=", "≥": ">=", "≈": "~", "→": "->", "θ": "theta", "ψ": "psi",
                  "φ": "phi", "α": "alpha", "ω": "omega", "γ": "gamma", "Δ": "d", "Σ": "sum", "\u00a0": " "}
"""What the report's few non-ASCII characters become where the output cannot show them."""

FALLBACK_ERRORS = "maglevctl-ascii"
"""The codec error handler (and, for an ASCII stream, the codec) that applies ASCII_FALLBACK;
anything else unencodable is written as a ``\\xNN`` / ``\\uNNNN`` escape."""


def _fallback(exc: UnicodeError):
    if not isinstance(exc, UnicodeEncodeError):
        raise exc
    bad = exc.object[exc.start:exc.end]
    return "".join(ASCII_FALLBACK.get(c) or c.encode("ascii", "backslashreplace").decode() for c in bad), exc.end


def _ascii_codec(name: str):
    import codecs

    if name.replace("-", "_") != FALLBACK_ERRORS.replace("-", "_"):
        return None
    ascii_info = codecs.lookup("ascii")

    def encode(text, errors="strict"):
        return ascii_info.encode(text, FALLBACK_ERRORS)

    class Writer(codecs.StreamWriter):
        def encode(self, text, errors="strict"):
            return encode(text)

    class Incremental(codecs.IncrementalEncoder):
        def encode(self, text, final=False):
            return encode(text)[0]

    return codecs.CodecInfo(encode, ascii_info.decode, name=FALLBACK_ERRORS, incrementalencoder=Incremental,
                            incrementaldecoder=ascii_info.incrementaldecoder, streamwriter=Writer,
                            streamreader=ascii_info.streamreader)


def register_ascii_fallback() -> None:
    """Make FALLBACK_ERRORS known to ``codecs`` (an error handler and an ASCII codec); idempotent."""
    import codecs

    try:
        codecs.lookup_error(FALLBACK_ERRORS)
    except LookupError:
        codecs.register_error(FALLBACK_ERRORS, _fallback)
        codecs.register(_ascii_codec)


def fit_stream(stream) -> None:
    """Write µ as u (ASCII_FALLBACK) on ``stream`` when its encoding cannot encode it.

    An ASCII stream gets the fallback codec (click would otherwise swap it for UTF-8, which the
    terminal then shows as mojibake); any other encoding keeps its codec with the fallback as
    its error handler. Streams that encode µ, or cannot be reconfigured, are left alone.
    """
    import codecs

    enc = getattr(stream, "encoding", None)
    if not enc or not hasattr(stream, "reconfigure"):
        return
    try:
        "µ".encode(enc)
        return
    except UnicodeEncodeError:
        pass
    except LookupError:
        return
    register_ascii_fallback()
    if codecs.lookup(enc).name == "ascii":
        stream.reconfigure(encoding=FALLBACK_ERRORS, errors="strict")
    else:
        stream.reconfigure(errors=FALLBACK_ERRORS)
