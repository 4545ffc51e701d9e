"""Read a setpoint stream written by ``maglevctl compile`` (the inverse of plan/export.py),
or made by hand with the same keys, checking every array before anything runs on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from maglevctl.diagnostics import Diagnostic, DiagnosticError, Span
from maglevctl.npzio import NpzError, all_finite, read_npz
from maglevctl.plan.compile import MAX_SAMPLES
from maglevctl.text import escape

STATEMENT_TABLE = ("statement_file", "statement_line", "statement_text")
PER_SAMPLE = ("t", "pos", "vel", "acc", "jerk", "line", "stmt", "iteration", "site", "approach")
MEMBER_CAPS = {**{k: (MAX_SAMPLES + 1) * 6 * 8 + 4096 for k in PER_SAMPLE},
               **{k: 64 << 20 for k in (*STATEMENT_TABLE, "site_settle_index", "site_settle_m")}}
"""The members a stream is read with, and the most bytes of each (a sample row of (N, 6)
float64 at the planner's cap; 64 MB for the tables); any other member is never read."""


def load_stream(path: str | Path, stage):
    """Setpoints from an ``.npz`` written by ``maglevctl compile`` (or by hand, same keys).

    Checks shapes, finiteness and the 5 kHz sample clock; raises DiagnosticError otherwise.
    Per-sample ``stmt``, ``iteration`` and ``site`` are used when present, and so are the
    program's settle windows (``site_settle_index``, ``site_settle_m``).
    """
    from maglevctl import ir
    from maglevctl.plan.sample import Setpoints

    name = str(path)

    def fail(msg):
        err = DiagnosticError([Diagnostic("error", "E-stream", f"{name}: {msg}", None)])
        err.sources = {}  # type: ignore[attr-defined]
        raise err

    import zipfile

    # np.load reads anything that is not a zip as a pickle and then refuses it, which says
    # "pickled data" about a text file: tell what the file is not instead
    if not zipfile.is_zipfile(path):
        fail("not an .npz archive of arrays (maglevctl compile -o FILE.npz writes one)")
    try:  # only the members named here, each with its cap; pos..jerk are read by rows on demand
        data = read_npz(path, MEMBER_CAPS, lazy=("pos", "vel", "acc", "jerk"))
    except NpzError as exc:
        fail(str(exc))
    missing = [k for k in ("t", "pos") if k not in data]
    if missing:
        fail(f"missing array(s) {', '.join(missing)} (need t, pos; vel, acc, line optional)")

    def real(k, a):
        if a.dtype.kind not in "biuf":  # strings, objects, complex: not a setpoint
            fail(f"{k} must hold real numbers, got {a.dtype} values")
        a = a.astype(float, copy=False)
        if not all_finite(a):
            fail(f"{k} holds NaN or infinite values")
        return a

    t = real("t", data["t"])
    n = t.shape[0] if t.ndim == 1 else -1
    if n < 1:
        fail(f"t must be a non-empty 1-D array, got shape {data['t'].shape}")
    if n > MAX_SAMPLES + 1:
        fail(f"holds {n:,} samples; a stream holds at most {MAX_SAMPLES + 1:,} (the planner's cap)")
    arrs = {}
    for k in ("pos", "vel", "acc", "jerk"):
        a = real(k, data[k]) if k in data else np.zeros((n, 6))
        if a.shape != (n, 6):
            fail(f"{k} must have shape ({n}, 6), got {a.shape}")
        arrs[k] = a
    T = stage.sample_period_s
    if n > 1:
        dt = np.diff(t)
        off = np.flatnonzero(np.abs(dt - T) > 1e-9)
        if off.size:
            i = int(off[0])
            fail(f"samples are not on the {1 / T:.0f} Hz clock: t must step by {T} s, "
                 f"but steps by {dt[i]:.9g} s after sample {i}")

    def column(k, lo, hi):
        """A per-sample whole-number column in [lo, hi] (int32); absent: all -1."""
        if k not in data:
            return np.full(n, -1, np.int32)
        a = np.asarray(data[k])
        if a.shape != (n,):
            fail(f"{k} must have one value per sample, shape ({n},), got {a.shape}")
        if a.dtype.kind not in "biuf" or (a.dtype.kind == "f" and not np.all(np.isfinite(a) & (a == np.round(a)))):
            fail(f"{k} must hold whole numbers, got {a.dtype} values")
        if n and (a.min() < lo or a.max() > hi):
            fail(f"{k} must lie in [{lo}, {hi}], got values from {a.min():.0f} to {a.max():.0f}")
        return a.astype(np.int32, copy=False)

    def statement_table(present):
        """The statement table, checked: all three arrays or none, 1-D, of one length, file
        and text as text, line as whole numbers (a tampered table gave KeyError, TypeError)."""
        if len(present) != len(STATEMENT_TABLE):
            fail(f"{', '.join(STATEMENT_TABLE)} come together; this stream has only {', '.join(present)}")
        files, lines_, texts = (np.asarray(data[k]) for k in STATEMENT_TABLE)
        if not (files.ndim == lines_.ndim == texts.ndim == 1 and len(files) == len(lines_) == len(texts)):
            fail(f"{', '.join(STATEMENT_TABLE)} must be 1-D arrays of one length")
        if files.dtype.kind != "U" or texts.dtype.kind != "U" or lines_.dtype.kind not in "iu":
            fail("statement_file and statement_text must hold text, statement_line whole numbers, got "
                 f"{files.dtype}, {texts.dtype}, {lines_.dtype}")
        return files, lines_, texts

    # the bounds keep every index usable: -1 is "none"; a run key packs statement and
    # iteration (run.runner, iterations below 2^20); a stream cannot hold more sites or
    # statements than it has samples
    line = column("line", -1, 2**31 - 1)
    extra = {"stmt": column("stmt", -1, n - 1), "iteration": column("iteration", -1, 2**20 - 2),
             "site": column("site", -1, n - 1)}
    table = [k for k in STATEMENT_TABLE if k in data]
    if table and "stmt" in data:  # written by `maglevctl compile`
        files, lines_, texts = statement_table(table)
        statements = tuple(ir.Statement(Span(escape(str(f)), int(ln), 1), escape(str(tx)))
                           for f, ln, tx in zip(files, lines_, texts))
        if extra["stmt"].max(initial=-1) >= len(statements):
            fail("stmt indexes past the statement table")
    elif "stmt" not in data:  # one pseudo-statement per source line
        lines = sorted(set(np.unique(line).tolist()) - {-1})
        if lines:
            lut = np.searchsorted(np.array(lines), line)
            extra["stmt"] = np.where(line >= 0, lut, -1).astype(np.int32)
        statements = tuple(ir.Statement(Span(name, ln, 1), f"(stream, line {ln})") for ln in lines)
    else:
        k = int(extra["stmt"].max()) + 1
        seen, at = np.unique(extra["stmt"], return_index=True)  # each statement's first sample
        first = dict(zip(seen.tolist(), at.tolist()))
        statements = tuple(ir.Statement(Span(name, int(line[first[i]]) if i in first else -1, 1),
                                        f"(stream, statement {i})") for i in range(k))
    approach = None
    if "approach" in data:
        ap = np.asarray(data["approach"])
        if ap.shape != (n,) or ap.dtype.kind not in "biu" or (ap.dtype.kind != "b" and not np.isin(ap, (0, 1)).all()):
            fail(f"approach must be one flag per sample, shape ({n},), of booleans, got {ap.dtype} {ap.shape}")
        approach = ap.astype(bool)
    settle = None
    if "site_settle_index" in data and "site_settle_m" in data:  # the program's settle= per site
        idx, win = np.asarray(data["site_settle_index"]).ravel(), np.asarray(data["site_settle_m"]).ravel()
        if (idx.shape != win.shape or idx.dtype.kind not in "iu" or win.dtype.kind not in "iuf"
                or not np.all(np.isfinite(win)) or np.any(win <= 0)):
            fail("site_settle_index and site_settle_m must pair site indices with positive windows")
        top = int(extra["site"].max(initial=-1))
        if idx.size and (idx.min() < 0 or idx.max() > top):
            fail(f"site_settle_index must name sites of the stream (0 to {top}), got {idx.min()} to {idx.max()}")
        settle = {int(i): float(w) for i, w in zip(idx, win)}
    return Setpoints(t, arrs["pos"], arrs["vel"], arrs["acc"], arrs["jerk"], extra["stmt"], line,
                     extra["iteration"], extra["site"], statements, T, approach, settle)
