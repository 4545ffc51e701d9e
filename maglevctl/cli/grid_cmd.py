"""`maglevctl grid`: exposure sites of a wafer for a stepper recipe."""

from __future__ import annotations

import sys

import click

from maglevctl.cli.common import (PLOT_FORMATS, LengthParam, check_outputs, load_stage_or_exit, messages_to_stderr,
                                  stage_option)

FORMATS = ("csv", "json", "prog", "g85")
UNREACHABLE_LISTED = 10  # the summary names this many unreachable sites; json lists them all


LENGTH = LengthParam()  # signs and sizes are checked by the layout, whose messages name them


def _field(ctx, param, value):
    if value is None:
        return None
    if "x" in value.lower():  # no length unit contains an x
        return LENGTH.parse_pair(value.lower(), "x", "--field", param, ctx)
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


def _dwell(ctx, param, value):
    from maglevctl.units import TIME, UnitError, parse_quantity

    try:
        v = parse_quantity(value, TIME)
    except UnitError as exc:
        raise click.BadParameter(str(exc)) from None
    if v < 0:
        raise click.BadParameter(f"dwell must not be negative, got '{value}'")
    return v


def summary_text(layout) -> str:
    """The human report: counts, estimate, offset, move time of each order, reachability."""
    wf = layout.wafer
    mm = 1e3
    shape = f"{wf.flat_m * mm:g} mm flat" if wf.flat_m else ("notch" if wf.notch else "no flat")
    d_use = 2 * wf.usable_radius_m * mm
    s = layout.pitch_m[0] * layout.pitch_m[1] * mm * mm
    tried = ", ".join(f"{k} {v}" for k, v in layout.offset_counts.items())
    lines = [
        f"wafer {wf.diameter_m * mm:g} mm ({shape}), edge exclusion {wf.edge_m * mm:g} mm; "
        f"field {layout.field_m[0] * mm:g} x {layout.field_m[1] * mm:g} mm, scribe {layout.scribe_m * mm:g} mm, "
        f"pitch {layout.pitch_m[0] * mm:g} x {layout.pitch_m[1] * mm:g} mm",
        f"complete fields: {layout.count}  (gross-die estimate {layout.dpw_estimate:.1f} = "
        f"pi d^2/4S - pi d/sqrt(2S), d = {d_use:g} mm usable, S = {s:g} mm^2 incl. scribe)",
        f"partial fields:  {len(layout.partial)}",
        f"grid offset:     {layout.offset_m[0] * mm:.4f}, {layout.offset_m[1] * mm:.4f} mm "
        f"({layout.offset_mode}; complete fields per offset: {tried})",
    ]
    serp = layout.move_times_s.get("serpentine")
    for name, t in layout.move_times_s.items():
        mark = "  <- chosen" if name == layout.order else ""
        gain = f"  ({100.0 * (t - serp) / serp:+.1f} % vs serpentine)" if serp and name != "serpentine" else ""
        lines.append(f"move time {name + ':':12s}{t:9.4f} s{gain}{mark}")
    if layout.solver:
        lines.append(f"fastest order:   {layout.solver}")
    (x0, x1), (y0, y1) = layout.travel_m
    lines.append(
        f"unreachable:     {len(layout.unreachable)} of {layout.count} "
        f"(stage travel x [{x0 * mm:g}, {x1 * mm:g}] mm, y [{y0 * mm:g}, {y1 * mm:g}] mm, "
        f"wafer centre at {layout.wafer_offset_m[0] * mm:g}, {layout.wafer_offset_m[1] * mm:g} mm)"
        + ("; not in the order or the move times" if layout.unreachable else "")
    )
    shown = layout.unreachable[:UNREACHABLE_LISTED]
    for u in shown:
        lines.append(f"  unreachable col {u.col:>3} row {u.row:>3} at x {u.x_m * mm:9.4f} mm, y {u.y_m * mm:9.4f} mm")
    if len(layout.unreachable) > len(shown):
        lines.append(f"  ... and {len(layout.unreachable) - len(shown)} more (all of them in --format json, "
                     "'unreachable_sites')")
    return "\n".join(lines)


@click.command("grid")
@click.option("--wafer", "wafer", required=True, metavar="LEN", type=LENGTH, help="Wafer diameter, e.g. 100mm.")
@click.option("--field", "field", required=True, metavar="W[xH]", callback=_field, help="Field size, e.g. 10mm or 10mmx12mm.")
@click.option("--scribe", default="0mm", show_default=True, metavar="LEN", type=LENGTH, help="Scribe lane: pitch = field + scribe.")
@click.option("--edge", default="3mm", show_default=True, metavar="LEN", type=LENGTH, help="Edge exclusion.")
@click.option("--flat", default="auto", show_default=True, metavar="auto|none|LEN", callback=_flat,
              help="Primary flat length; auto = SEMI M1 (50-150 mm wafers), a notch for 200/300 mm, else none.")
@click.option("--notch", is_flag=True, help="Orientation notch (1 mm deep, 90 deg) instead of a flat.")
@click.option("--offset", default="auto", show_default=True, metavar="MODE|DX,DY", callback=_offset,
              help="Grid offset: auto (most complete fields), center, half, half-x, half-y, or DX,DY of cell (0,0).")
@click.option("--order", type=click.Choice(["raster", "serpentine", "fastest"]), default="serpentine", show_default=True,
              help="Exposure order; fastest minimises the compiler's total move time.")
@click.option("--wafer-offset", default="0mm,0mm", show_default=True, metavar="DX,DY", callback=_wafer_offset,
              help="Wafer centre on the stage (stage coordinates).")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="csv", show_default=True, help="Output format.")
# the default is maglevctl.grid.formats.DEFAULT_DWELL_S (not imported here: --help stays light)
@click.option("--dwell", default="800ms", show_default=True, metavar="TIME", callback=_dwell,
              help="Dwell per site in prog output (settling plus exposure), e.g. 300ms.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, metavar="FILE",
              help="Write the output here (atomically); the summary then goes to stdout.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None, metavar="FILE.png",
              help="Also draw the wafer map (fields, flat/notch, edge exclusion, exposure order; .png, .svg or .pdf).")
@stage_option
def grid(wafer, field, scribe, edge, flat, notch, offset, order, wafer_offset, fmt, dwell, output, plot, stage_path):
    """Lay out the complete exposure fields of a wafer and order them for the stage.

    A field is complete when it lies wholly inside the usable wafer (radius D/2 - edge,
    above the flat moved in by the edge, clear of the notch by the edge). The origin is the
    wafer centre, +y away from the flat or notch (SEMI G85); sites are printed in stage
    coordinates and exposure order. The summary gives the count beside the gross-die
    estimate and the compiler's total move time of every order. A site outside the stage
    travel is listed as unreachable and left out of the order and the move times; in prog
    output it is an error (exit 1).

    The default --dwell of 800 ms is the paper loop's settle time plus margin, measured by
    `maglevctl grid --wafer 100mm --field 10mm --format prog -o g.prog` and
    `maglevctl run g.prog --seed 0|1|2`: all 54 sites settle into run's default +-50 nm
    window in 0.61-0.67 s (feedback only, as in the paper; under 0.3 s with --feedforward,
    where a shorter --dwell will do).

    \b
    Example:
      maglevctl grid --wafer 100mm --field 10mm --order fastest
      maglevctl grid --wafer 100mm --field 10mmx12mm --scribe 0.1mm --format prog -o wafer.prog
      maglevctl grid --wafer 75mm --field 5mm --notch --format g85 -o map.xml --plot wafer.png
    """
    from maglevctl import strictjson
    from maglevctl.grid import formats
    from maglevctl.grid.layout import GridError, plan_wafer
    from maglevctl.io import write_text_atomic
    from maglevctl.text import escape

    check_outputs([("-o", output, None), ("--plot", plot, PLOT_FORMATS)], inputs=(stage_path,))
    stage = load_stage_or_exit(stage_path)
    try:
        layout = plan_wafer(stage, wafer, field, scribe_m=scribe, edge_m=edge, flat=flat, notch=notch,
                            offset=offset, order=order, wafer_offset_m=wafer_offset, compare=True)
    except GridError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)

    report = summary_text(layout)
    if fmt == "prog" and layout.unreachable:
        click.echo(report, err=True)
        click.echo(f"error: {formats.unreachable_message(layout)}; no program written", err=True)
        sys.exit(1)
    if fmt == "csv":
        text = formats.to_csv(layout)
    elif fmt == "json":
        text = strictjson.restrict(formats.to_json(layout), indent=1) + "\n"  # --wafer-offset 1e308m gave Infinity
    elif fmt == "prog":
        text = formats.to_prog(layout, dwell_s=dwell)
        # what is written must pass `check`: the language's caps (ops, 4000 s) apply to it too
        from maglevctl.diagnostics import Diagnostic, DiagnosticError
        from maglevctl.lang import MAX_PROGRAM_BYTES, compile_text

        try:
            compile_text(text, output or "<grid>", stage)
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
    else:
        from maglevctl.grid.g85 import to_g85

        text = to_g85(layout)

    if plot:
        from maglevctl.grid.plot import plot_layout
        from maglevctl.io import atomic_path

        with atomic_path(plot) as tmp:  # the temporary file's suffix sets the format
            plot_layout(layout, tmp)
    if output:
        write_text_atomic(output, text)
        to_stderr = messages_to_stderr(output, plot)
        click.echo(report, err=to_stderr)
        n = f"{layout.count} fields" if fmt == "g85" else f"{len(layout.sites)} sites"
        click.echo(f"wrote {escape(output)} ({fmt}, {n})" + (f" and {escape(plot)}" if plot else ""), err=to_stderr)
    else:
        click.echo(text, nl=False)
        click.echo(report, err=True)
    if layout.unreachable:
        click.echo(f"warning: {formats.unreachable_message(layout)}; they are left out of the exposure order "
                   "and the move times", err=True)
