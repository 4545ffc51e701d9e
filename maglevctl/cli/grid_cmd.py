"""`maglevctl grid`: exposure sites of a wafer for a stepper recipe."""

from __future__ import annotations

import sys

import click
from click.core import ParameterSource

from maglevctl.cli.common import (JSON_INDENT, PLOT_FORMATS, LengthParam, check_outputs, load_stage_or_exit,
                                  messages_to_stderr, stage_option)

FORMATS = ("csv", "json", "prog", "g85", "e142", "asml")
LISTS = ("fields", "dies", "marks")
# the layout options a map replaces (grid --from): giving one with --from is a usage error
LAYOUT_OPTIONS = ("wafer", "field", "die", "die_scribe", "scribe", "edge", "flat", "notch", "offset", "partial")

LENGTH = LengthParam()  # signs and sizes are checked by the layout, whose messages name them


def _pair_or_square(ctx, param, value):
    """W or WxH (lengths) -> (w, h) in m; None stays None."""
    if value is None:
        return None
    if "x" in value.lower():  # no length unit contains an x
        return LENGTH.parse_pair(value.lower(), "x", "--" + param.name.replace("_", "-"), param, ctx)
    w = LENGTH.parse(value, param, ctx)
    return (w, w)


def _flat(ctx, param, value):
    if value in ("auto", "none"):
        return value
    return LENGTH.parse(value, param, ctx)


def _offset(ctx, param, value):
    if value in ("auto", "center", "half", "half-x", "half-y"):
        return value
    if "," not in value:
        raise click.BadParameter(f"use auto, center, half, half-x, half-y or DX,DY (e.g. 2.5mm,0mm); got '{value}'")
    return LENGTH.parse_pair(value, ",", "--offset", param, ctx)


def _wafer_offset(ctx, param, value):
    return LENGTH.parse_pair(value, ",", "--wafer-offset", param, ctx)


def _time(ctx, param, value):
    if value is None:
        return None
    from maglevctl.units import TIME, UnitError, parse_quantity

    try:
        v = parse_quantity(value, TIME)
    except UnitError as exc:
        raise click.BadParameter(str(exc)) from None
    if v < 0 or v != v or v == float("inf"):
        raise click.BadParameter(f"must be zero or a positive finite time, got '{value}'")
    if param.name == "expose" and v == 0:
        raise click.BadParameter(f"the shutter must open: give a positive time, got '{value}'")
    return v


def _ramp(ctx, param, value):
    """START:STEP -> fem.Ramp in SI (dose in J/m^2, focus in m)."""
    if value is None:
        return None
    import re

    from maglevctl.grid.fem import Ramp
    from maglevctl.grid.quantities import parse_dose, unit_of
    from maglevctl.units import UnitError

    parts = value.split(":")
    example = "20mJ/cm^2:2mJ/cm^2" if param.name == "fem_dose" else "-0.3um:0.1um"
    if len(parts) != 2:
        raise click.BadParameter(f"give START:STEP, e.g. {example}; got '{value}'")
    if param.name == "fem_dose":
        # a bare START takes the unit of STEP, as in --field 10x12mm: 20:2mJ/cm^2
        if re.fullmatch(r"\s*[-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?\s*", parts[0]) and unit_of(parts[1]):
            parts[0] = parts[0].strip() + unit_of(parts[1])
        try:
            start, step = (parse_dose(p) for p in parts)
        except UnitError as exc:
            raise click.BadParameter(str(exc)) from None
        if not start > 0:
            raise click.BadParameter(f"the starting dose must be positive, got '{parts[0]}'")
    else:
        start, step = LENGTH.parse_pair(value, ":", "--fem-focus", param, ctx)
    return Ramp(start, step)


def _irradiance(ctx, param, value):
    if value is None:
        return None
    from maglevctl.grid.quantities import parse_irradiance
    from maglevctl.units import UnitError

    try:
        v = parse_irradiance(value)
    except UnitError as exc:
        raise click.BadParameter(str(exc)) from None
    if not v > 0:
        raise click.BadParameter(f"must be positive, got '{value}'")
    return v


def _marks(ctx, param, value):
    """[NAME=]DX,DY[;...][@all|global|COL:ROW,...] -> marks.MarkSpec."""
    if value is None:
        return None
    from maglevctl.grid.marks import SELECTIONS, Mark, MarkSpec

    spots, _, where = value.partition("@")
    marks = []
    for k, spot in enumerate(s for s in spots.split(";") if s.strip()):
        name, eq, at = spot.rpartition("=")
        dx, dy = LENGTH.parse_pair(at, ",", "a mark position", param, ctx)
        marks.append(Mark(name.strip() if eq else f"M{k + 1}", dx, dy))
    if not marks:
        raise click.BadParameter(f"give at least one mark position DX,DY, e.g. -4.8mm,0mm@global; got '{value}'")
    where = where.strip() or "all"
    if where in SELECTIONS:
        return MarkSpec(tuple(marks), where)
    cells = []
    for cell in where.split(","):
        c, colon, r = cell.partition(":")
        try:
            if not colon:
                raise ValueError
            cells.append((int(c), int(r)))
        except ValueError:
            raise click.BadParameter(f"the fields after @ are all, global or COL:ROW cells separated by ',' "
                                     f"(e.g. @-3:0,3:0); got '{cell}'") from None
    return MarkSpec(tuple(marks), tuple(cells))


def _usage(ctx, message: str, hint: str | None = None):
    raise click.BadParameter(message, ctx=ctx, param_hint=hint)


def _check_combinations(ctx, p) -> None:
    """Options that exclude or need each other: a usage error (exit 2) naming them."""
    given = lambda name: ctx.get_parameter_source(name) != ParameterSource.DEFAULT
    if p["map_path"]:
        clash = [n for n in LAYOUT_OPTIONS if given(n)]
        if clash:
            _usage(ctx, f"the map gives the layout; drop {', '.join('--' + n.replace('_', '-') for n in clash)}",
                   "--from")
    elif p["wafer"] is None or p["field"] is None:
        _usage(ctx, "give --wafer and --field (e.g. --wafer 100mm --field 10mm), or --from MAP.xml",
               "--wafer" if p["wafer"] is None else "--field")
    if given("die_scribe") and p["die"] is None:
        _usage(ctx, "a die scribe needs a die size (--die WxH)", "--die-scribe")
    if p["expose"] is not None and p["dwell"] is not None:
        _usage(ctx, "give --expose (the shutter time after the stage is in position) or --dwell (a fixed "
                    "dwell), not both", "--dwell")
    if p["dwell"] is not None and (p["fem_dose"] or p["fem_focus"] or p["irradiance"]):
        _usage(ctx, "a fixed dwell has no exposure to carry a dose or focus; drop --dwell", "--dwell")
    if p["expose"] is not None and p["irradiance"] and p["fem_dose"]:
        _usage(ctx, "with --irradiance each FEM dose sets its own exposure time; drop --expose", "--expose")
    if p["list_"] is not None and p["fmt"] != "csv":
        _usage(ctx, f"--list picks what a csv lists; it does not apply to --format {p['fmt']}", "--list")
    if p["list_"] == "marks" and p["marks"] is None:
        _usage(ctx, "--list marks needs --marks", "--list")
    from maglevctl.grid.fields import range_problem

    bad = range_problem(p["wafer"], None if p["map_path"] else p["offset"], p["wafer_offset"])
    if bad:
        _usage(ctx, bad[1], "--" + bad[0].replace("_", "-"))


@click.command("grid")
@click.option("--wafer", "wafer", default=None, metavar="LEN", type=LENGTH, help="Wafer diameter, e.g. 100mm.")
@click.option("--field", "field", default=None, metavar="W[xH]", callback=_pair_or_square,
              help="Field (reticle image) size, e.g. 10mm or 10mmx12mm.")
@click.option("--die", "die", default=None, metavar="W[xH]", callback=_pair_or_square,
              help="Die size inside the field, e.g. 4.95mm; as many as fit, centred in the field.")
@click.option("--die-scribe", default="0mm", show_default=True, metavar="LEN", type=LENGTH,
              help="Scribe lane between the dies of a field.")
@click.option("--scribe", default="0mm", show_default=True, metavar="LEN", type=LENGTH, help="Scribe lane: pitch = field + scribe.")
@click.option("--edge", default="3mm", show_default=True, metavar="LEN", type=LENGTH, help="Edge exclusion.")
@click.option("--flat", default="auto", show_default=True, metavar="auto|none|LEN", callback=_flat,
              help="Primary flat length; auto = SEMI M1 (50-150 mm wafers), a notch for 200/300 mm, else none.")
@click.option("--notch", is_flag=True, help="Orientation notch (1 mm deep, 90 deg) instead of a flat.")
@click.option("--offset", default="auto", show_default=True, metavar="MODE|DX,DY", callback=_offset,
              help="Grid offset: auto (most complete dies, or fields without --die), center, half, half-x, half-y, "
                   "or DX,DY of cell (0,0).")
@click.option("--partial", type=click.Choice(["skip", "expose"]), default="skip", show_default=True,
              help="Partial fields at the edge: skip them, or expose every one that holds a complete die.")
@click.option("--order", type=click.Choice(["raster", "serpentine", "fastest"]), default="serpentine", show_default=True,
              help="Exposure order; fastest minimises the compiler's total move time.")
@click.option("--wafer-offset", default="0mm,0mm", show_default=True, metavar="DX,DY", callback=_wafer_offset,
              help="Wafer centre on the stage (stage coordinates).")
@click.option("--fem-dose", default=None, metavar="START:STEP", callback=_ramp,
              help="Focus-energy matrix: dose of the first column and the step per column, e.g. 20mJ/cm^2:2mJ/cm^2.")
@click.option("--fem-focus", default=None, metavar="START:STEP", callback=_ramp,
              help="Focus of the bottom row and the step per row (a z offset), e.g. --fem-focus=-0.3um:0.1um.")
@click.option("--irradiance", default=None, metavar="P/AREA", callback=_irradiance,
              help="Irradiance at the wafer, e.g. 400mW/cm^2: exposure time = dose / irradiance.")
# the default is maglevctl.grid.fem.DEFAULT_EXPOSE_S (not imported here: --help stays light)
@click.option("--expose", default=None, metavar="TIME", callback=_time,
              help="Shutter time per site after the stage is in position [default: 50ms].")
@click.option("--dwell", default=None, metavar="TIME", callback=_time,
              help="Instead of --expose: a fixed dwell per site in prog output (settling plus exposure), e.g. 800ms.")
@click.option("--marks", default=None, metavar="SPEC", callback=_marks,
              help="Alignment marks: [NAME=]DX,DY[;...] from the field centre, then @all (default), @global "
                   "or @COL:ROW,..., e.g. 'L=-4.9mm,0mm;R=4.9mm,0mm@global'.")
@click.option("--from", "map_path", default=None, metavar="MAP.xml", type=click.Path(dir_okay=False),
              help="Take the sites from a SEMI G85 or E142 map (its exposed fields) instead of laying them out.")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="csv", show_default=True, help="Output format.")
@click.option("--list", "list_", type=click.Choice(LISTS), default=None,
              help="What --format csv lists: the sites (fields, the default), the complete dies on them, or the marks.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, metavar="FILE",
              help="Write the output here (atomically); the summary then goes to stdout.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None, metavar="FILE.png",
              help="Also draw the wafer map (fields, dies, partial fields, marks, FEM values, exposure order; "
                   ".png, .svg or .pdf).")
@stage_option
@click.pass_context
def grid(ctx, **p):
    """Lay out the exposure fields of a wafer, with their dies, and order them for the stage.

    A field is complete when it lies wholly inside the usable wafer (radius D/2 - edge,
    above the flat moved in by the edge, clear of the notch by the edge); a die likewise.
    With --partial expose every partial field holding a complete die is exposed too. The
    origin is the wafer centre, +y away from the flat or notch (SEMI G85); sites are printed
    in stage coordinates and exposure order. The summary gives the counts beside the
    gross-die estimate and the compiler's total move time of every order. A site outside the
    stage travel is listed as unreachable and left out of the order and the move times; in
    prog output it is an error (exit 1).

    Prog output exposes each site: the stage waits until it is in position, then the shutter
    opens for --expose (default 50 ms: 20 mJ/cm^2 at 400 mW/cm^2), or per site with
    --fem-dose and --irradiance. --dwell writes the fixed dwell of before instead.

    \b
    Example:
      maglevctl grid --wafer 100mm --field 10mm --order fastest
      maglevctl grid --wafer 100mm --field 10mm --die 4.95mm --die-scribe 0.1mm --partial expose --format json
      maglevctl grid --wafer 100mm --field 10mm --fem-dose 20mJ/cm^2:2mJ/cm^2 --fem-focus=-0.3um:0.1um \\
          --irradiance 400mW/cm^2 --format prog -o fem.prog
      maglevctl grid --wafer 75mm --field 5mm --notch --format e142 -o map.xml --plot wafer.png
      maglevctl grid --from map.xml --order fastest --format prog -o wafer.prog
    """
    _check_combinations(ctx, p)
    check_outputs([("-o", p["output"], None), ("--plot", p["plot"], PLOT_FORMATS)],
                  inputs=(p["stage_path"], p["map_path"]))
    stage = load_stage_or_exit(p["stage_path"])
    job = _job_or_exit(stage, p)
    text = _render_or_exit(job, p, stage)
    _write(job, text, p)


def _job_or_exit(stage, p):
    """The stepper job of the options; a bad value of the layout, FEM or marks is a usage error."""
    from maglevctl.grid.fem import DEFAULT_EXPOSE_S
    from maglevctl.grid.job import make_job
    from maglevctl.grid.layout import GridError, plan_wafer

    try:
        if p["map_path"]:
            from maglevctl.cli.common import readable_file_or_exit
            from maglevctl.grid.layout import layout_from_map
            from maglevctl.grid.maps import MapError, read_map
            from maglevctl.text import escape

            readable_file_or_exit(p["map_path"], "map")
            try:
                site_map = read_map(p["map_path"])
            except MapError as exc:
                click.echo(f"error: {escape(p['map_path'])}: {escape(str(exc))}", err=True)
                sys.exit(1)
            layout = layout_from_map(stage, site_map, order=p["order"], wafer_offset_m=p["wafer_offset"],
                                     compare=True)
        else:
            layout = plan_wafer(stage, p["wafer"], p["field"], scribe_m=p["scribe"], edge_m=p["edge"], flat=p["flat"],
                                notch=p["notch"], offset=p["offset"], order=p["order"],
                                wafer_offset_m=p["wafer_offset"], die_m=p["die"], die_scribe_m=p["die_scribe"],
                                partial=p["partial"], compare=True)
        return make_job(layout, expose_s=p["expose"] or DEFAULT_EXPOSE_S, dose=p["fem_dose"], focus=p["fem_focus"],
                        irradiance_Wm2=p["irradiance"], marks=p["marks"], stage=stage)
    except GridError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)


def _render_or_exit(job, p, stage) -> str:
    from maglevctl.grid import formats
    from maglevctl.grid.summary import summary_text

    fmt, layout = p["fmt"], job.layout
    if fmt == "csv":
        return formats.to_csv(job, p["list_"] or "fields")
    if fmt == "json":  # strict: --wafer-offset 1e308m gave Infinity
        from maglevctl import strictjson

        return strictjson.restrict(formats.to_json(job), indent=JSON_INDENT) + "\n"
    if fmt == "g85":
        from maglevctl.grid.g85 import to_g85

        return to_g85(job)
    if fmt == "e142":
        from maglevctl.grid.e142 import to_e142

        return to_e142(job)
    if fmt == "asml":
        from maglevctl.grid.asml import to_asml

        return to_asml(job)
    report = summary_text(job, p["dwell"])
    if layout.unreachable:
        click.echo(report, err=True)
        click.echo(f"error: {formats.unreachable_message(layout)}; no program written", err=True)
        sys.exit(1)
    text = formats.to_prog(job, dwell_s=p["dwell"])
    # what is written must pass `check`: the language's caps (ops, 4000 s) apply to it too
    from maglevctl.diagnostics import Diagnostic, DiagnosticError
    from maglevctl.lang import MAX_PROGRAM_BYTES, compile_text

    from maglevctl.plan import plan

    try:
        # lowered, then planned: the sample cap is the planner's, and the lowering's lower
        # bound of the time (dwells plus moves at full speed) can pass under it (--dwell 73.6s)
        plan(compile_text(text, p["output"] or "<grid>", stage), stage)
        errors = []
    except DiagnosticError as err:
        errors = [d for d in err.diagnostics if d.severity == "error"]
    size = len(text.encode())
    if size > MAX_PROGRAM_BYTES:  # check reads a program up to this size
        errors.insert(0, Diagnostic("error", "E-too-large", f"it is {size:,} bytes, past the "
                                    f"{MAX_PROGRAM_BYTES:,}-byte cap for programs"))
    if errors:
        click.echo(report, err=True)
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        click.echo(f"error: the program would not pass check: {errors[0].message}{more}; no program written",
                   err=True)
        sys.exit(1)
    return text


def _write(job, text: str, p) -> None:
    from maglevctl.grid import formats
    from maglevctl.grid.summary import summary_text
    from maglevctl.io import atomic_path, write_text_atomic
    from maglevctl.text import escape

    layout, fmt, out = job.layout, p["fmt"], p["output"]
    report = summary_text(job, p["dwell"] if fmt == "prog" else None)
    if p["plot"]:
        from maglevctl.grid.plot import plot_layout

        with atomic_path(p["plot"]) as tmp:  # the temporary file's suffix sets the format
            plot_layout(job, tmp)
    if out:
        write_text_atomic(out, text)
        to_stderr = messages_to_stderr(out, p["plot"])  # -o /dev/stdout: the report must not land inside
        click.echo(report, err=to_stderr)
        if fmt == "csv" and p["list_"] in ("dies", "marks"):
            n = f"{text.count(chr(10)) - 1} {p['list_']}"
        elif fmt in ("g85", "e142", "asml"):
            n = f"{len(layout.exposed)} exposed fields"
        else:
            n = f"{len(layout.sites)} sites"
        click.echo(f"wrote {escape(out)} ({fmt}, {n})" + (f" and {escape(p['plot'])}" if p["plot"] else ""),
                   err=to_stderr)
    else:
        click.echo(text, nl=False)
        click.echo(report, err=True)
    if layout.unreachable:
        click.echo(f"warning: {formats.unreachable_message(layout)}; they are left out of the exposure order "
                   "and the move times", err=True)
