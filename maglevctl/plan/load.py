"""Read a setpoint stream written by ``maglevctl compile`` (the inverse of plan/export.py),
or made by hand with the same keys, checking every array before anything runs on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from maglevctl.diagnostics import Diagnostic, DiagnosticError, Span
from maglevctl.npzio import NpzError, all_finite, read_npz
from maglevctl.plan.compile import MAX_SAMPLES
from maglevctl.plan.streamformat import EXPOSURE_TABLE, KINEMATICS, MEMBER_CAPS, REQUIRED, STATEMENT_TABLE
from maglevctl.text import escape


def load_stream(path: str | Path, stage):
    """Setpoints from an ``.npz`` written by ``maglevctl compile`` (or by hand, same keys).

    Checks shapes, finiteness and the 5 kHz sample clock; raises DiagnosticError otherwise.
    Per-sample ``stmt``, ``iteration`` and ``site`` are used when present, and so is the
    program's exposure table (plan/streamformat.py: EXPOSURE_TABLE), so the sites wait and expose as
    in the program.
    """
    import zipfile

    from maglevctl.plan.sample import Setpoints

    name = str(path)

    def fail(msg):
        err = DiagnosticError([Diagnostic("error", "E-stream", f"{name}: {msg}", None)])
        err.sources = {}  # type: ignore[attr-defined]
        raise err

    # np.load reads anything that is not a zip as a pickle and then refuses it, which says
    # "pickled data" about a text file: tell what the file is not instead
    if not zipfile.is_zipfile(path):
        fail("not an .npz archive of arrays (maglevctl compile -o FILE.npz writes one)")
    try:  # only the members of the format, each with its cap; pos..jerk are read by rows on demand
        data = read_npz(path, MEMBER_CAPS, lazy=KINEMATICS)
    except NpzError as exc:
        fail(str(exc))
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        fail(f"missing array(s) {', '.join(missing)} (need t, pos; vel, acc, line optional)")
    T = stage.sample_period_s
    t, arrs = _kinematics(data, T, fail)
    n = len(t)
    # the bounds keep every index usable: -1 is "none"; a run key packs statement and
    # iteration (run.runner, iterations below 2^20); a stream cannot hold more sites or
    # statements than it has samples
    line = _column(data, "line", n, -1, 2**31 - 1, fail)
    extra = {"stmt": _column(data, "stmt", n, -1, n - 1, fail),
             "iteration": _column(data, "iteration", n, -1, 2**20 - 2, fail),
             "site": _column(data, "site", n, -1, n - 1, fail)}
    statements, extra["stmt"] = _statements(data, name, line, extra["stmt"], fail)
    approach = _approach(data, n, fail)
    exposures = _exposures(data, n, extra["site"], len(statements), fail)
    return Setpoints(t, arrs["pos"], arrs["vel"], arrs["acc"], arrs["jerk"], extra["stmt"], line,
                     extra["iteration"], extra["site"], statements, T, approach, exposures)


def _real(k: str, a, fail):
    """``a`` as float, refused unless it holds finite real numbers."""
    if a.dtype.kind not in "biuf":  # strings, objects, complex: not a setpoint
        fail(f"{k} must hold real numbers, got {a.dtype} values")
    a = a.astype(float, copy=False)
    if not all_finite(a):
        fail(f"{k} holds NaN or infinite values")
    return a


def _kinematics(data: dict, T: float, fail) -> tuple[np.ndarray, dict]:
    """t (N,) checked to lie on the clock of period ``T`` and to fit the planner's cap, and
    pos, vel, acc, jerk (N, 6), zeros where absent."""
    t = _real("t", data["t"], fail)
    n = t.shape[0] if t.ndim == 1 else -1
    if n < 1:
        fail(f"t must be a non-empty 1-D array, got shape {data['t'].shape}")
    if n > MAX_SAMPLES + 1:
        fail(f"holds {n:,} samples; a stream holds at most {MAX_SAMPLES + 1:,} (the planner's cap)")
    arrs = {}
    for k in KINEMATICS:
        a = _real(k, data[k], fail) if k in data else np.zeros((n, 6))
        if a.shape != (n, 6):
            fail(f"{k} must have shape ({n}, 6), got {a.shape}")
        arrs[k] = a
    if n > 1:
        dt = np.diff(t)
        off = np.flatnonzero(np.abs(dt - T) > 1e-9)
        if off.size:
            i = int(off[0])
            fail(f"samples are not on the {1 / T:.0f} Hz clock: t must step by {T} s, "
                 f"but steps by {dt[i]:.9g} s after sample {i}")
    return t, arrs


def _column(data: dict, k: str, n: int, lo: int, hi: int, fail) -> np.ndarray:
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


def _statement_table(data: dict, present: list, fail):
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


def _statements(data: dict, name: str, line: np.ndarray, stmt: np.ndarray, fail) -> tuple[tuple, np.ndarray]:
    """(the statements, the per-sample stmt index): the stream's own table when it has one
    (written by ``maglevctl compile``), else one pseudo-statement per source line or per
    statement index."""
    from maglevctl import ir

    table = [k for k in STATEMENT_TABLE if k in data]
    if table and "stmt" in data:  # written by `maglevctl compile`
        files, lines_, texts = _statement_table(data, table, fail)
        statements = tuple(ir.Statement(Span(escape(str(f)), int(ln), 1), escape(str(tx)))
                           for f, ln, tx in zip(files, lines_, texts))
        if stmt.max(initial=-1) >= len(statements):
            fail("stmt indexes past the statement table")
        return statements, stmt
    if "stmt" not in data:  # one pseudo-statement per source line
        lines = sorted(set(np.unique(line).tolist()) - {-1})
        if lines:
            lut = np.searchsorted(np.array(lines), line)
            stmt = np.where(line >= 0, lut, -1).astype(np.int32)
        return tuple(ir.Statement(Span(name, ln, 1), f"(stream, line {ln})") for ln in lines), stmt
    k = int(stmt.max()) + 1
    seen, at = np.unique(stmt, return_index=True)  # each statement's first sample
    first = dict(zip(seen.tolist(), at.tolist()))
    return tuple(ir.Statement(Span(name, int(line[first[i]]) if i in first else -1, 1),
                              f"(stream, statement {i})") for i in range(k)), stmt


def _approach(data: dict, n: int, fail):
    """The per-sample approach flags (N,) bool, or None when the stream has none."""
    if "approach" not in data:
        return None
    ap = np.asarray(data["approach"])
    if ap.shape != (n,) or ap.dtype.kind not in "biu" or (ap.dtype.kind != "b" and not np.isin(ap, (0, 1)).all()):
        fail(f"approach must be one flag per sample, shape ({n},), of booleans, got {ap.dtype} {ap.shape}")
    return ap.astype(bool)


def _exposures(data: dict, n: int, site: np.ndarray, n_stmt: int, fail) -> tuple:
    """The exposure table of a stream, checked: every column present (or none), one row per
    site of the stream, in plan order, inside the stream, with valid windows and limits."""
    from maglevctl.plan.exposure import from_table

    have = [k for k in EXPOSURE_TABLE if k in data]
    if not have:
        return ()
    if len(have) != len(EXPOSURE_TABLE):
        fail("the exposure table is incomplete: missing " + ", ".join(k for k in EXPOSURE_TABLE if k not in data))
    cols = {k: np.asarray(data[k]) for k in EXPOSURE_TABLE}
    k = cols["exposure_site"].shape[0] if cols["exposure_site"].ndim == 1 else -1
    for key, a in cols.items():
        want = (k, 6) if key.startswith("exposure_spec") else (k,)
        if a.shape != want or a.dtype.kind not in "biuf":
            fail(f"{key} must be a numeric array of shape {want}, got {a.dtype} {a.shape}")
    ints = {key: cols[key] for key in EXPOSURE_TABLE[:7]}
    for key, a in ints.items():
        if a.dtype.kind == "f" and not np.all(np.isfinite(a) & (a == np.round(a))):
            fail(f"{key} must hold whole numbers")
    top = int(site.max(initial=-1))
    checks = (
        (ints["exposure_site"], 0, top, "name sites of the stream"),
        (ints["exposure_stmt"], -1, n_stmt - 1, "index the statement table"),
        (ints["exposure_sample"], 0, n - 1, "lie inside the stream"),
        (ints["exposure_n_expose"], 1, n, "be at least 1 period and fit the stream"),
        (ints["exposure_fixed"], 0, 1, "be 0 or 1"),
        (ints["exposure_n_hold"], 1, MAX_SAMPLES, "be at least 1 period"),
        (ints["exposure_n_timeout"], 1, MAX_SAMPLES, f"be 1 to {MAX_SAMPLES} periods"),
    )
    for a, lo, hi, what in checks:
        if k and (a.min() < lo or a.max() > hi):
            name = next(key for key, v in ints.items() if v is a)
            fail(f"{name} must {what} ([{lo}, {hi}]), got values from {a.min():.0f} to {a.max():.0f}")
    start, end = ints["exposure_sample"].astype(np.int64), ints["exposure_sample"].astype(np.int64) + ints["exposure_n_expose"]
    if np.any(end > n) or np.any(start[1:] < end[:-1]) or len(np.unique(ints["exposure_site"])) != k:
        fail("exposures must be one per site, in order, inside the stream and not overlapping")
    wxy, wz = cols["exposure_window_xy_m"].astype(float), cols["exposure_window_z_m"].astype(float)
    if np.any(~np.isnan(wxy) & ~(np.isfinite(wxy) & (wxy > 0))) or np.any(~(wz > 0)):
        fail("exposure windows must be positive lengths (NaN: the default window; inf: z not tested)")
    for key in ("exposure_spec_ma", "exposure_spec_msd"):
        if np.any(~(cols[key].astype(float) > 0)):
            fail(f"{key} must hold positive limits (inf: no limit)")
    fixed = ints["exposure_fixed"].astype(bool)
    if np.any(fixed & (ints["exposure_n_hold"] >= ints["exposure_n_expose"])) or \
            np.any(~fixed & (ints["exposure_n_timeout"] < ints["exposure_n_hold"])):
        fail("an exposure's hold must be shorter than its dwell, and its timeout at least the hold")
    for key in ("exposure_dose_Jm2", "exposure_focus_m", "exposure_x_m", "exposure_y_m"):
        a = cols[key].astype(float)
        if np.any(np.isinf(a)) or (key != "exposure_dose_Jm2" and np.any(np.isnan(a))):
            fail(f"{key} must be finite")
    return from_table(cols)
