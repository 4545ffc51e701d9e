"""``run --html``: one self-contained HTML file (bokeh's JavaScript inlined, no network).

It holds the verdict and the report's tables, the tracking error and the main axis's
position against time (every kept sample is in the page; what is drawn is min/max per
pixel bucket of the visible range, html_js.DECIMATE, so a peak one sample wide shows at any
zoom), and for step-and-repeat programs the site map: selecting a site shows its settle
trace and zooms the time plots to it.
"""

from __future__ import annotations

import html as _html

import numpy as np

from maglevctl.plots import html_js
from maglevctl.plots.metrics import minmax
from maglevctl.plots.series import main_axis
from maglevctl.plots.wafer import worst_site

BUCKETS = 1200
"""Min/max pairs drawn across a time plot: about one per pixel column."""

SITE_LEAD_S = 0.02
"""The site trace starts this long before the site's move ends."""


def _sources(r):
    """(full, view): every kept sample (t s; ex, ey, ez nm; pos mm of the main axis) and its
    min/max decimation over the whole run."""
    from bokeh.models import ColumnDataSource

    tr = r.trace
    a = main_axis(tr, np.ones(len(tr["t"]), bool))
    cols = {"ex": tr["err"][:, 0] * 1e9, "ey": tr["err"][:, 1] * 1e9, "ez": tr["err"][:, 2] * 1e9,
            "pos": tr["ref"][:, a] * 1e3}
    full = {"t": np.asarray(tr["t"], float)} | {k: v.astype(np.float32) for k, v in cols.items()}
    xs, ys = minmax(full["t"], np.column_stack([full[k] for k in cols]), BUCKETS)
    view = {"t": xs} | {k: ys[:, j] for j, k in enumerate(cols)}
    return ColumnDataSource(full), ColumnDataSource(view), a


def _time_plots(r, full, view, axis: int):
    """The error and position figures (sharing their time axis) and the decimating callback."""
    from bokeh.models import CustomJS
    from bokeh.plotting import figure

    err = figure(height=300, sizing_mode="stretch_width", title="Tracking error, actual − setpoint (nm)",
                 x_axis_label="t (s)", y_axis_label="nm", tools="xpan,xwheel_zoom,box_zoom,reset,save",
                 active_scroll="xwheel_zoom")
    for c, color, name in (("ex", "#1f77b4", "x"), ("ey", "#ff7f0e", "y"), ("ez", "#2ca02c", "z")):
        err.line("t", c, source=view, color=color, line_width=1, legend_label=name)
    err.legend.click_policy = "hide"
    pos = figure(height=220, sizing_mode="stretch_width", x_range=err.x_range, x_axis_label="t (s)",
                 y_axis_label=f"{'xyz'[axis]} (mm)", title=f"Setpoint in {'xyz'[axis]}",
                 tools="xpan,xwheel_zoom,box_zoom,reset,save", active_scroll="xwheel_zoom")
    pos.line("t", "pos", source=view, color="#555555", line_width=1.5)
    cb = CustomJS(args=dict(full=full, view=view, xr=err.x_range, chans=["ex", "ey", "ez", "pos"], buckets=BUCKETS),
                  code=html_js.DECIMATE)
    err.x_range.js_on_change("start", cb)
    err.x_range.js_on_change("end", cb)
    return err, pos


def _site_plots(r, full, xr):
    """The site map and the selected site's trace; (map source, worst row, layout) or None."""
    from bokeh.layouts import column, row
    from bokeh.models import BoxAnnotation, ColumnDataSource, CustomJS, Div, Span, TapTool
    from bokeh.plotting import figure
    from bokeh.transform import linear_cmap

    sites = [s for s in r.sites if s.mode is not None]
    if not sites:
        return None
    t = full.data["t"]
    rows = {k: [] for k in ("index", "x", "y", "settle", "what", "i0", "i1", "tend")}
    for s in sites:
        sel = np.flatnonzero(r.trace["site"] == s.index)
        if not len(sel):
            continue
        moving = sel[np.any(r.trace["vel"][sel, :2] != 0, axis=1)]
        tend = float(t[moving[-1]]) if len(moving) else float(t[sel[0]])
        i0 = int(np.searchsorted(t, tend - SITE_LEAD_S))
        rows["index"].append(s.index)
        rows["x"].append(s.x_m * 1e3)
        rows["y"].append(s.y_m * 1e3)
        rows["settle"].append(np.nan if s.settle_s is None else s.settle_s * 1e3)
        rows["what"].append(_what(s))
        rows["i0"].append(i0)
        rows["i1"].append(int(sel[-1]) + 1)
        rows["tend"].append(tend)
    src = ColumnDataSource(rows)
    settle = [v for v in rows["settle"] if v == v]
    cmap = linear_cmap("settle", "Viridis256", min(settle, default=0), max(settle, default=1), nan_color="black")
    m = figure(width=520, height=420, match_aspect=True, title="Sites by settle time (ms): select one",
               x_axis_label="x (mm)", y_axis_label="y (mm)", tools="tap,pan,wheel_zoom,reset")
    dots = m.scatter("x", "y", source=src, size=14, marker="square", color=cmap, line_color="white",
                     nonselection_fill_alpha=0.6, nonselection_line_alpha=0.6)
    m.add_layout(dots.construct_color_bar(title="settle (ms)", width=10), "right")
    m.select_one(TapTool).mode = "replace"
    site = ColumnDataSource({"t": [], "ex": [], "ey": []})
    tr = figure(height=420, sizing_mode="stretch_width", title="Selected site: |error| from the end of its move",
                x_axis_label="time since the move ended (ms)", y_axis_label="|error| (nm)", y_axis_type="log")
    tr.line("t", "ex", source=site, color="#1f77b4", legend_label="x")
    tr.line("t", "ey", source=site, color="#ff7f0e", legend_label="y")
    w = sites[0].window_m * 1e9
    tr.add_layout(BoxAnnotation(top=w, fill_alpha=0.12, fill_color="green"))
    tr.add_layout(Span(location=w, dimension="width", line_color="green", line_dash="dashed"))
    shutter = Span(location=-1e9, dimension="height", line_color="darkorange", line_width=2)
    tr.add_layout(shutter)
    info = Div(text="select a site on the map")
    src.selected.js_on_change("indices", CustomJS(args=dict(map=src, full=full, site=site, info=info, xr=xr,
                                                            shutter=shutter), code=html_js.SITE))
    worst = worst_site(sites)
    k = rows["index"].index(worst.index) if worst is not None and worst.index in rows["index"] else -1
    return src, k, column(row(m, tr, sizing_mode="stretch_width"), info, sizing_mode="stretch_width")


def _what(s) -> str:
    if s.settle_s is None:
        return f"{s.status.replace('_', ' ')} after {s.wait_s * 1e3:.0f} ms"
    ma = "" if s.ma is None else f", MA x {s.ma[0] * 1e9:.1f} nm, y {s.ma[1] * 1e9:.1f} nm"
    return f"settled in {s.settle_s * 1e3:.0f} ms, {s.status.replace('_', ' ')}{ma}"


def write_html(r, path, title: str, report_text: str) -> None:
    """Write the report of run ``r`` to ``path``: ``report_text`` (the text report) as its
    tables, the interactive plots below it."""
    from bokeh.document import Document
    from bokeh.embed import components
    from bokeh.layouts import column
    from bokeh.models import CustomJS
    from bokeh.resources import INLINE

    body = ""
    if r.trace and len(r.trace.get("t", ())):
        full, view, axis = _sources(r)
        err, pos = _time_plots(r, full, view, axis)
        sites = _site_plots(r, full, err.x_range)
        items = [err, pos] + ([sites[2]] if sites else [])
        layout = column(*items, sizing_mode="stretch_width")
        doc = Document()
        doc.add_root(layout)
        doc.js_on_event("document_ready", CustomJS(
            args=dict(full=full, view=view, xr=err.x_range, chans=["ex", "ey", "ez", "pos"], buckets=BUCKETS,
                      map=sites[0] if sites else None, worst=sites[1] if sites else -1),
            code=html_js.DECIMATE + html_js.READY))
        script, div = components(layout)
        body = div + script
    page = PAGE.format(title=_html.escape(title), js=INLINE.render_js(), css=INLINE.render_css(),
                       verdict=_html.escape(report_text.splitlines()[0] if report_text else ""),
                       report=_html.escape(report_text), plots=body or "<p>no samples were run</p>",
                       sites=sites_table(r.sites))
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(page)


MOST_ROWS = 5000
"""Site rows written into the page's table (the map and the JSON report hold every site)."""


def sites_table(sites) -> str:
    """The sites as an HTML table: index, place, status, settle, MA and MSD on x and y."""
    if not sites:
        return ""
    head = ("site", "x mm", "y mm", "status", "settle ms", "MA x nm", "MA y nm", "MSD x nm", "MSD y nm")
    rows = []
    for s in sites[:MOST_ROWS]:
        nm = ["" if v is None else f"{v * 1e9:.1f}" for v in ((s.ma or (None,) * 2)[:2] + (s.msd or (None,) * 2)[:2])]
        cells = [str(s.index), f"{s.x_m * 1e3:.3f}", f"{s.y_m * 1e3:.3f}", s.status.replace("_", " "),
                 "" if s.settle_s is None else f"{s.settle_s * 1e3:.1f}", *nm]
        rows.append("<tr>" + "".join(f"<td>{_html.escape(c)}</td>" for c in cells) + "</tr>")
    more = f"<p>the first {MOST_ROWS} of {len(sites)} sites</p>" if len(sites) > MOST_ROWS else ""
    return ("<h2>Sites</h2><table id=\"sites\"><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"
            + "".join(rows) + "</table>" + more)


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
{js}
{css}
<style>body {{ font-family: sans-serif; margin: 1.5em; }} pre {{ font-size: 12px; background: #f6f6f6;
padding: 0.8em; overflow-x: auto; }} #render-errors {{ color: #b00; }} #render-errors:empty {{ display: none; }}
table {{ border-collapse: collapse; font-size: 12px; }} td, th {{ padding: 2px 8px; text-align: right; }}</style>
<script>window.addEventListener("error", function (e) {{
  var el = document.getElementById("render-errors"); if (el) el.textContent += "script error: " + e.message + "\\n"; }});
</script></head>
<body><h1>{title}</h1>
<p id="verdict"><b>{verdict}</b></p>
<p id="render-status">not rendered</p><pre id="render-errors"></pre>
<p id="site-status"></p>
{plots}
<h2>Report</h2><pre id="report">{report}</pre>
{sites}
</body></html>
"""
