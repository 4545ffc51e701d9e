"""The site statements ``site``, ``grid`` and ``sites``, and :func:`expand`, which every
site statement (``wafer`` too) ends in: a move to each site, then its exposure."""

from __future__ import annotations

from pathlib import Path, PurePath

from maglevctl import ir
from maglevctl.lang import ast, values
from maglevctl.lang.bind import Args
from maglevctl.lang.caps import emit, room_for
from maglevctl.lang.checks import EPS_POS, in_travel, move_time
from maglevctl.lang.context import Lowering
from maglevctl.lang.exposure import EXPOSURE, SiteRequest, expose_op, request
from maglevctl.lang.schema import Schema, count, custom, pair, quantity, word
from maglevctl.lang.sitefile import read_sites
from maglevctl.units import LENGTH, fmt


def _site_file(cx: Lowering, a: ast.Arg | None):
    f = values.resolve(cx, a.value)
    if f is None:
        return None
    if not isinstance(f, ast.Str):
        cx.err("E-dim", "the site file must be a quoted file name, e.g. \"sites.csv\"", f.span)
        return None
    return f


SITE = Schema(params=(quantity("x", LENGTH), quantity("y", LENGTH)) + EXPOSURE, required=("x", "y"))
GRID = Schema(params=(count("cols"), count("rows"), pair("pitch", LENGTH, scalar_ok=True, positive=True),
                      pair("origin", LENGTH, default=lambda cx: (cx.pose[0], cx.pose[1])),
                      word("order", ("raster", "serpentine"), default="raster")) + EXPOSURE,
              required=("cols", "rows", "pitch"))
SITES = Schema(params=EXPOSURE, positional=custom("file", _site_file),
               missing="'sites' needs a CSV file name, e.g. sites \"sites.csv\" dwell=20ms")


def expand(cx: Lowering, xy: list[tuple[float, float]], req: SiteRequest | None) -> None:
    """A move to each (x, y) with the other axes kept (z at the focus plane), then the
    exposure ``req`` asks for; each site gets the next exposure index."""
    n = len(xy)
    if not room_for(cx, n * (2 if req else 1), f"'{cx.stmt.name}' with {n:,} site{'' if n == 1 else 's'}"):
        return
    focus = req.expose.focus_m if req else 0.0
    z = cx.pose[2] - cx.focus_offset + focus
    if req and req.focus_arg is not None:
        if not in_travel(cx, 2, z, req.focus_arg.span, f"focus={fmt(focus, LENGTH)} puts the exposure at "):
            return
    for x, y in xy:
        target = list(cx.pose)
        target[0], target[1], target[2] = x, y, z
        org = cx.origin(site=cx.n_sites)
        cx.n_sites += 1
        emit(cx, ir.Move(tuple(target), cx.mlimits, org), move_time(cx, target, None))
        if req:
            emit(cx, *expose_op(cx, req, org))
        cx.focus_offset = focus


def lower_site(cx: Lowering, node: ast.Command, args: Args) -> None:
    """One exposure site: a move to x, y, then an optional exposure, reported per site by run."""
    req, ok = request(cx, args)
    if not args.ok or not ok:
        return
    x, y = args["x"], args["y"]
    if not (in_travel(cx, 0, x, args.span("x"), "site ") & in_travel(cx, 1, y, args.span("y"), "site ")):
        return
    expand(cx, [(x, y)], req)


def lower_grid(cx: Lowering, node: ast.Command, args: Args) -> None:
    req, ok = request(cx, args)
    if not args.ok or not ok:
        return
    cols, rows, pitch, origin = args["cols"], args["rows"], args["pitch"], args["origin"]
    n = cols * rows
    if not room_for(cx, n * (2 if req else 1), f"a {cols} x {rows} grid"):
        return
    xy = []
    for r in range(rows):
        cs = range(cols - 1, -1, -1) if (args["order"] == "serpentine" and r % 2) else range(cols)
        xy.extend((origin[0] + c * pitch[0], origin[1] + r * pitch[1]) for c in cs)
    lim = cx.stage.limits
    bad = [(x, y) for x, y in xy if not (lim.x.min - EPS_POS <= x <= lim.x.max + EPS_POS
                                         and lim.y.min - EPS_POS <= y <= lim.y.max + EPS_POS)]
    if bad:
        xr = f"[{fmt(lim.x.min, LENGTH)}, {fmt(lim.x.max, LENGTH)}]"
        yr = f"[{fmt(lim.y.min, LENGTH)}, {fmt(lim.y.max, LENGTH)}]"
        travel = f"x, y in {xr}" if xr == yr else f"x in {xr}, y in {yr}"
        cx.err("E-range", f"{len(bad)} of {n} grid sites are outside the travel {travel}", node.span,
               f"the grid spans x {fmt(min(p[0] for p in xy), LENGTH)} to {fmt(max(p[0] for p in xy), LENGTH)}, "
               f"y {fmt(min(p[1] for p in xy), LENGTH)} to {fmt(max(p[1] for p in xy), LENGTH)}")
        return
    expand(cx, xy, req)


def lower_sites(cx: Lowering, node: ast.Command, args: Args) -> None:
    """The sites of a CSV file or a wafer map, in file order."""
    req, ok = request(cx, args)
    f = args["file"]
    if f is None or not ok:
        return
    display = f.value if PurePath(f.value).is_absolute() else str(PurePath(cx.prog.file).parent / f.value)
    path = Path(f.value) if PurePath(f.value).is_absolute() else cx.base_dir / f.value
    if display not in cx.site_cache:
        cx.site_cache[display] = read_sites(path, display)
    res = cx.site_cache[display]
    if res.text is not None:
        cx.sources[display] = res.text
    for d in res.diagnostics:
        cx.err(d.code, d.message, d.span if d.span is not None else f.span, *d.notes)
    # the rows that did parse are still checked against the travel, so that one pass
    # reports every problem of the file; nothing is expanded when any row is bad
    ok = not res.diagnostics
    for row in res.rows:
        for i, v in ((0, row.x_m), (1, row.y_m)):
            ok &= in_travel(cx, i, v, row.span, f"site {row.label()} at ")
    if ok:
        expand(cx, [(r.x_m, r.y_m) for r in res.rows], req)
