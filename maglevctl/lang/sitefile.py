"""Site lists for the ``sites`` statement: a CSV with header ``col,row,x_mm,y_mm``, or a wafer map.

A file whose name ends in ``.xml`` is a SEMI G85 or E142 map: its sites are the cells with a
``Pass`` bin, placed by the map's reference device (``maglevctl.grid.maps``; positions from the
wafer centre, so the wafer sits at the stage origin), each spanning the XML line of its row.

Plain comma-separated values, one site per line, no quoting. ``x_mm`` and ``y_mm`` are
required; ``col`` and ``row`` are optional integers; other columns are ignored. Blank lines
and lines starting with ``#`` are skipped. Every problem is a diagnostic whose span names
the CSV file, its line and the column of the offending field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from maglevctl.diagnostics import Diagnostic, Span
from maglevctl.io import InputTooLarge, read_capped
from maglevctl.text import split_lines

MAX_SITE_FILE_BYTES = 20_000_000
"""Longest site file read (docs/language.md, caps), whatever its st_size says."""
REQUIRED = ("x_mm", "y_mm")
OPTIONAL = ("col", "row")


@dataclass(frozen=True, slots=True)
class SiteRow:
    x_m: float
    y_m: float
    span: Span  # the CSV line
    col: int | None = None
    row: int | None = None

    def label(self) -> str:
        if self.col is not None and self.row is not None:
            return f"(col {self.col}, row {self.row})"
        return f"on line {self.span.line}"


@dataclass
class SiteFile:
    rows: list[SiteRow] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    text: str | None = None  # the file's text when it could be read, for caret lines


def read_sites(path: Path, display: str) -> SiteFile:
    """Read and check the site CSV at ``path``; spans use ``display`` as the file name.

    A file that cannot be read gives one diagnostic with span None (the caller points it at
    the statement's file-name argument).
    """
    out = SiteFile()
    bad = _reporter(out, display)
    try:
        if path.is_dir():
            bad("E-file", f"cannot read site file '{display}': it is a directory")
            return out
        text = read_capped(path, MAX_SITE_FILE_BYTES, "site file", display).decode("utf-8-sig")
    except InputTooLarge as exc:
        bad("E-too-large", str(exc))
        return out
    except UnicodeDecodeError as exc:
        bad("E-file", f"cannot read site file '{display}': not UTF-8 text (byte {exc.start})")
        return out
    except OSError as exc:
        bad("E-file", f"cannot read site file '{display}': {exc.strerror or exc}")
        return out
    if path.suffix.lower() == ".xml":
        return _read_map(text, display, out)
    return _read_csv(text, display, out)


def _reporter(out: SiteFile, display: str):
    def bad(code: str, msg: str, line: int | None = None, col: int = 1, end: int | None = None):
        span = Span(display, line, col, line, end if end is not None else col + 1) if line else None
        out.diagnostics.append(Diagnostic("error", code, msg, span))

    return bad


def _read_csv(text: str, display: str, out: SiteFile) -> SiteFile:
    """The rows of a site CSV's text into ``out``, with a diagnostic for every bad one."""
    bad = _reporter(out, display)
    header: dict[str, int] | None = None
    ncols = 0
    for lineno, line in enumerate(split_lines(text), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields, starts = _split(line)
        if header is None:
            names = [f.strip().lower() for f in fields]
            header, ncols, header_line = {}, len(names), lineno
            for i, n in enumerate(names):
                if n in header and n in REQUIRED + OPTIONAL:
                    bad("E-file", f"column '{n}' appears twice in the header", lineno, starts[i] + 1,
                        starts[i] + 1 + len(fields[i]))
                header.setdefault(n, i)
            missing = [c for c in REQUIRED if c not in header]
            if missing:  # not a site list: nothing of the file is echoed (it may be /etc/shadow)
                bad("E-file", "missing column" + ("s " if len(missing) > 1 else " ")
                    + ", ".join(f"'{m}'" for m in missing) + " in the header; the header must name "
                    "col,row,x_mm,y_mm (col and row optional)", lineno, 1, 2)
                return out
            out.text = text  # a site list: its lines may be shown under its diagnostics
            continue
        if len(fields) != ncols:
            bad("E-file", f"this row has {len(fields)} field{'s' if len(fields) != 1 else ''}, the header has {ncols}",
                lineno, 1, len(line) + 1)
            continue
        vals = _row_values(header, fields, starts, lineno, bad)
        if vals is not None:
            out.rows.append(SiteRow(vals["x_mm"] * 1e-3, vals["y_mm"] * 1e-3, Span(display, lineno, 1, lineno,
                                    len(line) + 1), vals.get("col"), vals.get("row")))
    if header is None:
        bad("E-file", f"site file '{display}' is empty: it needs a header col,row,x_mm,y_mm and one line per site")
    elif not out.rows and not out.diagnostics:
        bad("E-file", "the file has a header but no sites", header_line, 1, 2)
    return out


def _row_values(header: dict[str, int], fields: list[str], starts: list[int], lineno: int, bad):
    """The named values of one row (x_mm, y_mm, col, row), or None after reporting each bad one."""
    vals: dict[str, float | int] = {}
    ok = True
    for name in REQUIRED + OPTIONAL:
        if name not in header:
            continue
        i = header[name]
        raw = fields[i].strip()
        c0 = starts[i] + 1 + (len(fields[i]) - len(fields[i].lstrip()))
        c1 = c0 + max(1, len(raw))
        try:
            v = int(raw) if name in OPTIONAL else float(raw)
        except ValueError:
            kind = "an integer" if name in OPTIONAL else "a number (millimetres)"
            bad("E-file", f"{name} {raw!r} is not {kind}", lineno, c0, c1)
            ok = False
            continue
        if name in REQUIRED and not math.isfinite(v):
            bad("E-nonfinite", f"{name} {raw!r} is not a finite number", lineno, c0, c1)
            ok = False
            continue
        vals[name] = v
    return vals if ok else None


def _split(line: str) -> tuple[list[str], list[int]]:
    """Fields of a comma-separated line and the 0-based column where each starts."""
    fields, starts, pos = [], [], 0
    for f in line.split(","):
        fields.append(f)
        starts.append(pos)
        pos += len(f) + 1
    return fields, starts


def _read_map(text: str, display: str, out: SiteFile) -> SiteFile:
    """The sites of a G85 or E142 map (``maglevctl.grid.maps``) as rows spanning their XML lines."""
    from maglevctl.grid.maps import MapError, read_map_text

    lines = split_lines(text)
    span = lambda line: Span(display, line, 1, line, len(lines[line - 1]) + 1 if 0 < line <= len(lines) else 2)
    try:
        site_map = read_map_text(text)
    except MapError as exc:  # not a map: none of its lines is shown
        out.diagnostics.append(Diagnostic("error", "E-file", f"map '{display}': {exc}",
                                          span(exc.line) if exc.line else None))
        return out
    out.text = text  # a site list: its lines may be shown under its diagnostics
    for s in site_map.sites:
        out.rows.append(SiteRow(s.x_m, s.y_m, span(s.line or 1), s.col, s.row))
    return out
