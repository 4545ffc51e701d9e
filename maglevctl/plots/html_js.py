"""The JavaScript of the HTML report, run by bokeh's CustomJS in the browser.

DECIMATE keeps the plotted series at most ``buckets`` min/max pairs over the visible time
range, from the full series kept in the page: zooming in shows every sample once few enough
are in view. SITE fills the site trace from the full series when a site of the map is
selected, zooms the time plots to it (when picked by hand) and writes what it shows into #site-status. READY runs
both once the document is up and writes #render-status, which the browser test reads.
"""

DECIMATE = """
const t = full.data.t, n = t.length;
function lb(v) { let lo = 0, hi = n; while (lo < hi) { const m = (lo + hi) >> 1; if (t[m] < v) lo = m + 1; else hi = m; } return lo; }
const x0 = (xr.start == null || isNaN(xr.start)) ? t[0] : xr.start;
const x1 = (xr.end == null || isNaN(xr.end)) ? t[n - 1] : xr.end;
const a = Math.max(0, lb(x0) - 1), b = Math.min(n, lb(x1) + 1), len = b - a;
const out = {t: []};
for (const c of chans) out[c] = [];
if (len <= 2 * buckets) {
  for (let i = a; i < b; i++) { out.t.push(t[i]); for (const c of chans) out[c].push(full.data[c][i]); }
} else {
  for (let k = 0; k < buckets; k++) {
    const s = a + Math.floor(k * len / buckets), e = a + Math.floor((k + 1) * len / buckets);
    out.t.push(t[s], t[e - 1]);
    for (const c of chans) {
      const y = full.data[c]; let lo = Infinity, hi = -Infinity;
      for (let i = s; i < e; i++) { const v = y[i]; if (v < lo) lo = v; if (v > hi) hi = v; }
      out[c].push(lo, hi);
    }
  }
}
view.data = out;
window.maglevctl_points = out.t.length;
"""

SITE = """
const i = map.selected.indices[0];
if (i === undefined) return;
const d = map.data, i0 = d.i0[i], i1 = d.i1[i], t0 = d.tend[i];
const tt = [], ex = [], ey = [];
// |error| on a log axis: the settle tail is seen down to the window and through it
for (let k = i0; k < i1; k++) {
  tt.push((full.data.t[k] - t0) * 1e3);
  ex.push(Math.max(Math.abs(full.data.ex[k]), 0.1)); ey.push(Math.max(Math.abs(full.data.ey[k]), 0.1));
}
site.data = {t: tt, ex: ex, ey: ey};
shutter.location = isNaN(d.settle[i]) ? -1e9 : d.settle[i];  // the shutter opens there (ms)
const text = `site ${d.index[i]} at (${d.x[i].toFixed(1)}, ${d.y[i].toFixed(1)}) mm: ${d.what[i]}`;
info.text = text;
const el = document.getElementById("site-status");
if (el) el.textContent = text + ` (${tt.length} samples)`;
// a site picked by hand zooms the time plots to it; the one shown on load does not
if (window.maglevctl_ready && i1 > i0) { xr.start = full.data.t[i0]; xr.end = full.data.t[i1 - 1]; }
"""

READY = """
const el = document.getElementById("render-status");
const doc = Bokeh.documents[Bokeh.documents.length - 1];
if (map !== null && worst >= 0) map.selected.indices = [worst];
window.maglevctl_ready = true;
if (el) el.textContent = `rendered ${doc.roots().length} plot groups, ${full.data.t.length} samples kept, ` +
  `${window.maglevctl_points || 0} drawn`;
"""
