"""Execute a setpoint stream on the simulated closed loop, chunk by chunk, and reduce it.

``execute`` drives :class:`maglevctl.sim.Simulator` with chunks of ``chunk_samples`` samples
(default 50,000 = 10 s of stage time; growing from at most 5,000 by doubling at the start
and shrinking the same way at the end, run/overlap.chunk_bounds), sampled from the
trajectory block by block when the stream is long (plan.sample.LazySetpoints), and feeds
each chunk to the streaming accumulators.

Two stages overlap on two cores (run/overlap.py). A worker thread runs the loop (kernel.run
releases the GIL) on chunk k while this thread reduces chunk k - 1 and prepares chunk k + 1:
its setpoints, feedforward and measurement-noise block (noise.draw_block, also GIL-free). The
results do not depend on the overlap (``threads=False`` runs the same steps one after
another; tests/test_run.py compares the two). On one core it is the same work, serially.

What it holds is two chunks of setpoints, noise and simulation output (about
2 x 50,000 x 66 float64 = 53 MB), the decimated trace kept for plots (at most
``trace_points`` samples) and the standstill tail kept for the noise spectrum (at most
2^15 samples), whatever the program's length; sites are reduced on the fly (run/sites.py). The
check before it walks 250,000-sample blocks. ``python benchmarks/bench_run.py --hour``
measures the peak resident memory of a one-hour program (16.6 million samples).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from maglevctl.plan.sample import Setpoints
from maglevctl.run.accumulate import Decimator, GroupStats
from maglevctl.run.overlap import Chunk, LoopThread, Serial, chunk_bounds
from maglevctl.stage.description import AXES, MOTORS, Stage

DEFAULT_SETTLE_M = 50e-9
"""Default settle window: +-50 nm on x and y, five times the paper's 10 nm rms noise."""

SPECTRUM_MAX = 1 << 15

RECORD_HUGE_SAMPLES = 40_331
"""Periods whose pose records (measured, true: 6 each, power: 1; float64) fill 4 MiB, the
size numpy marks for transparent huge pages (maglevctl.arrays): the record sets are at
least this long, so their first touch is a few 2 MiB faults."""


@dataclass
class RunResult:
    """Everything a report needs; arrays are decimated traces, figures are exact reductions."""

    n_samples: int
    n_run: int  # samples executed (< n_samples when a fault stopped the run)
    period_s: float
    seed: int
    ideal: bool
    feedforward: bool
    settle_window_m: float
    overall: dict  # GroupStats.summary of all samples
    by_statement: dict  # stmt -> summary of the statement itself (its approach move apart)
    by_iteration: dict  # (stmt, iteration) -> summary, without approach moves
    by_approach: dict  # stmt -> summary of the automatic approach move of a pattern statement
    sites: list  # run.sites.SiteResult, in time order
    power: dict
    faults: list[dict]
    trace: dict[str, np.ndarray]
    standstill: dict | None  # {"t0_s", "err": (n, 6) measured error at rest, "line"}
    statements: tuple = ()
    extra: dict = field(default_factory=dict)


def execute(
    stage: Stage,
    sp: Setpoints,
    *,
    seed: int | None = None,
    ideal: bool = False,
    feedforward: bool = False,
    settle_m: float = DEFAULT_SETTLE_M,
    chunk_samples: int = 50_000,
    trace_points: int = 20_000,
    save_every: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    threads: bool | None = None,
) -> RunResult:
    """Run ``sp`` on the stage starting levitated at rest at the stream's first pose.

    ``save_every`` keeps a full-rate (1) or decimated (k) time series in ``extra["series"]``.
    ``threads``: run the loop in a worker thread, overlapped with the reductions (default:
    when the machine has more than one core); the results are the same either way.
    """
    from maglevctl.run.fused import ChunkReducer  # numba: imported when a run starts, as the kernel is
    from maglevctl.run.sites import SiteTracker
    from maglevctl.sim import Simulator
    from maglevctl.sim.loop import _as_stream

    seed = stage.noise.seed if seed is None else int(seed)
    N = len(sp)
    delay = stage.controllers.computation_delay_samples
    T = sp.sample_period_s
    bounds = chunk_bounds(N, chunk_samples)
    sim = Simulator(stage, ideal=ideal, seed=seed, feedforward=feedforward, initial_pose=tuple(sp.chunk(0, 1).pos[0]),
                    # two buffer sets: chunk k is reduced (what is kept, copied) while k + 1 runs
                    reuse_buffers=2,
                    # sized for the longest chunk to come, and at least 4 MiB so it gets huge pages
                    buffer_samples=max(RECORD_HUGE_SAMPLES, max((b - a for a, b in bounds), default=0)),
                    record="all" if save_every else "pose",  # the rest comes from the kernel's summary
                    error_summary=False)  # the reducer takes the error per statement from the records
    n_iter = 1 << 20  # key = stmt * n_iter + iteration + 1; iterations stay far below 2^20 (lang caps ops at 2e5)
    stats_iter = GroupStats()  # by statement x iteration; statements and the whole run derive from it
    reducer = ChunkReducer(n_iter)  # one compiled pass per chunk for err, key runs, power sums
    sites = SiteTracker(settle_m, T, getattr(sp, "site_settle_m", None))  # a program's settle= wins for its sites
    trace = Decimator(max(1, math.ceil(N / trace_points)))
    series = Decimator(save_every) if save_every else None
    weight = stage.mass.weight_N
    R = stage.coils.resistance_ohm
    acc_p = {"sum": 0.0, "peak": 0.0, "peak_motor": np.zeros(3),
             "peak_phase": 0.0, "sum_i2": np.zeros(9), "dac_sat": 0, "cur_sat": 0}
    faults: list[dict] = []
    best_still: dict | None = None
    zoom: dict | None = None  # full-rate xy around the largest planar error, for the plot's inset
    run_still = None  # the still stretch open at the end of the last chunk
    done = 0
    # block k in k % 2; one allocation, so at 50,000 samples (4.8 MB) it gets huge pages (maglevctl.arrays)
    noise_bufs = list(np.empty((2, min(N, chunk_samples), 6)))

    def prepare(k: int) -> Chunk:
        """Chunk k's setpoints, feedforward and noise block, checked (this thread, while the
        loop runs earlier chunks)."""
        a, b = bounds[k]
        look = sp.chunk(a, b + delay + 1)  # the feedforward looks `delay` + 1 samples ahead
        ff = aligned_feedforward(look.acc, delay, end=N - a)[: b - a] if feedforward else None
        c = look.chunk(0, b - a)
        noise = sim.draw_noise(b - a, noise_bufs[k % 2][: b - a])
        # the loop wants C-contiguous (n, 6); a stream's columns may be strided: copy here, not
        # in the worker. ref_vel is unused by the loop; reducer.reduce checks it
        pos = np.ascontiguousarray(c.pos, dtype=float)
        return Chunk(a, b, look, c, sim.inputs(pos, None, ff, noise=noise))

    use_threads = (os.cpu_count() or 1) > 1 if threads is None else bool(threads)
    worker = LoopThread(sim) if use_threads and len(bounds) > 1 else Serial(sim)
    # two chunks in flight: chunk k + 2 is prepared (into k's noise block) and sent once the
    # loop is done with k and k is reduced (the loop then writes k + 2 into k's record buffers)
    prepared = {}
    try:
        for k in range(min(2, len(bounds))):
            prepared[k] = prepare(k)
            worker.send(prepared[k])
        for k in range(len(bounds)):
            res = worker.receive()
            cur = prepared.pop(k)
            a, b = cur.a, cur.b
            n = res.n_steps
            stop = bool(res.faults) or n < b - a
            look, c = cur.look, cur.sp
            if n < b - a:  # a fault: the reducer sees only the samples run, so check all of ref_vel here
                _as_stream("ref_vel", c.vel, None)
            if n:
                c = c.chunk(0, n)
                p = res.power[:n]
                # the setpoints as C arrays (the loop's own copy, and one of vel): a stream's columns
                # are F or strided by chunk, and each layout is another compiled version to load
                ref = cur.inputs[0][:n]
                r = reducer.reduce(res.true[:n], res.measured[:n], ref, np.ascontiguousarray(c.vel), c.stmt,
                                   c.iteration, c.approach, p)
                err, meas_err, moving = r.err, r.meas_err, r.moving
                for j, key in enumerate(r.keys.tolist()):
                    stats_iter.merge(key, int(r.counts[j]), r.sum_e2[j], r.max_e[j], float(r.sum_p[j]), float(r.max_p[j]))
                sites.add(c.site, c.line, ref, moving, err)
                summ = res.summary  # the kernel's own reductions over every sample of the chunk
                acc_p["sum"] += summ.power_mean_W * summ.n
                acc_p["peak"] = max(acc_p["peak"], summ.power_peak_W)
                acc_p["peak_phase"] = max(acc_p["peak_phase"], float(summ.phase_peak_A.max()))
                acc_p["peak_motor"] = np.maximum(acc_p["peak_motor"], summ.motor_power_peak_W)
                acc_p["sum_i2"] += summ.phase_sum_sq_A2  # this chunk's sum, sample by sample
                acc_p["dac_sat"] += int(res.dac_saturations)
                acc_p["cur_sat"] += int(res.current_saturations)
                trace.add(t=c.t, ref=c.pos, true=res.true[:n], err=err, meas_err=meas_err, power=p, line=c.line)
                if series is not None:
                    series.add(t=c.t, ref=c.pos, measured=res.measured[:n], true=res.true[:n],
                               control=res.control[:n], phase_currents=res.phase_currents[:n], power=p, line=c.line)
                best_still, run_still = _track_standstill(best_still, run_still, a, moving, meas_err, c, T)
                zoom = _track_zoom(zoom, a, err, c.pos, res.true[:n])
            done = a + n
            if progress:
                progress(done, N)
            for f in res.faults:
                i = min(max(int(f.sample) - a, 0), len(look) - 1)  # Fault.sample counts from the run's start
                faults.append({"t_s": float(look.t[i]), "what": f.what, "axis": f.axis, "motor": f.motor,
                               "value": float(f.value), "limit": float(f.limit), "line": int(look.line[i])})
            if stop:
                break
            if k + 2 < len(bounds):
                prepared[k + 2] = prepare(k + 2)
                worker.send(prepared[k + 2])
    finally:
        worker.close()
    best_still, _ = _track_standstill(best_still, run_still, done, np.ones(1, bool), None, None, T, flush=True)
    sites.close()
    n_run = max(done, 1)
    power = {
        "mean_W": acc_p["sum"] / n_run,
        "peak_W": acc_p["peak"],
        "energy_J": acc_p["sum"] * T,
        "w_per_n": acc_p["sum"] / n_run / weight,
        "peak_phase_A": acc_p["peak_phase"],
        "rms_phase_A": float(np.sqrt(acc_p["sum_i2"].max() / n_run)),
        "max_phase_A": stage.coils.max_current_A,
        "nominal_phase_A": stage.coils.nominal_current_A,
        "dac_saturations": acc_p["dac_sat"],
        "current_saturations": acc_p["cur_sat"],
        "per_motor": {m: {"mean_W": float(R * acc_p["sum_i2"][3 * k:3 * k + 3].sum() / n_run),
                          "peak_W": float(acc_p["peak_motor"][k]),
                          "rms_phase_A": float(np.sqrt(acc_p["sum_i2"][3 * k:3 * k + 3].max() / n_run))}
                      for k, m in enumerate(MOTORS)},
    }
    # key = ((stmt + 1) * n_iter + iteration + 1) * 2 + approach
    def stmt_of(k):
        return k // 2 // n_iter - 1

    main = stats_iter.regroup(lambda k: k, keep=lambda k: k % 2 == 0)  # without approach moves
    stats_stmt = main.regroup(stmt_of)
    approach = stats_iter.regroup(stmt_of, keep=lambda k: k % 2 == 1)
    stats_all = stats_iter.regroup(lambda k: 0)
    by_iter = {}
    for key in main.n:
        by_iter[(stmt_of(key), key // 2 % n_iter - 1)] = main.summary(key)
    return RunResult(
        n_samples=N, n_run=done, period_s=T, seed=seed, ideal=ideal, feedforward=feedforward,
        settle_window_m=settle_m,
        overall=stats_all.summary(0) if stats_all.n else {},
        by_statement={k: stats_stmt.summary(k) for k in stats_stmt.n},
        by_approach={k: approach.summary(k) for k in approach.n},
        by_iteration=by_iter, sites=sites.sites, power=power, faults=faults,
        trace=trace.arrays() if trace.parts else {}, standstill=best_still, statements=sp.statements,
        extra={**({"series": series.arrays()} if series is not None and series.parts else {}),
               **({"zoom": zoom} if zoom is not None else {})},
    )


def aligned_feedforward(acc: np.ndarray, delay: int, end: int | None = None) -> np.ndarray:
    """(n, 6) acceleration feedforward aligned with when its force acts.

    The command computed at sample k reaches the coils ``delay`` samples later and is held
    for one period, so the force it should carry is the mean planned acceleration over
    [t_(k+d), t_(k+d+1)]; for the piecewise-linear acceleration of a jerk-limited plan that is
    (a[k+d] + a[k+d+1]) / 2 exactly. ``acc`` may run ahead of the samples wanted; past
    ``end`` (the stream's end) the last acceleration is held. Without this alignment the
    feedforward lags by 1.5 samples and leaves more error (tests/test_run.py measures both).
    """
    end = len(acc) if end is None else min(end, len(acc))
    acc = acc[:end]
    n = len(acc)
    pad = np.vstack([acc, np.repeat(acc[-1:], delay + 1, axis=0)])
    return 0.5 * (pad[delay:delay + n] + pad[delay + 1:delay + 1 + n])


ZOOM_HALF = 500
"""Samples kept either side of the largest planar error (0.1 s at 5 kHz) for the plot's zoom."""


def _track_zoom(best: dict | None, offset: int, err, ref, true) -> dict | None:
    """Keep the full-rate setpoint and actual (x, y) around the largest planar error so far:
    {"emax", "sample", "k" (its row), "ref", "true" ((m, 2) m)}. The decimated trace is too
    sparse at speed (a point every few ms) to show the error vector itself."""
    if not len(err):
        return best
    ep = np.hypot(err[:, 0], err[:, 1])
    k = int(np.argmax(ep))
    if best is not None and not ep[k] > best["emax"]:
        return best
    lo, hi = max(0, k - ZOOM_HALF), min(len(ep), k + ZOOM_HALF + 1)
    return {"emax": float(ep[k]), "sample": offset + k, "k": k - lo,
            "ref": np.array(ref[lo:hi, :2]), "true": np.array(true[lo:hi, :2])}


def _track_standstill(best, run, offset, moving, meas_err, block, T, flush=False):
    """Keep the longest stretch at rest (setpoint velocity zero) for the noise spectrum.

    ``run`` is the still stretch still open at the end of the previous chunk, as
    ``{"start": sample, "n": samples, "blocks": [err blocks]}`` (or None); a moving sample
    closes it. The last SPECTRUM_MAX samples of a stretch are kept.
    """

    def close(run, best):
        if run is None:
            return best
        if best is None or run["n"] > best["n"]:
            err = np.concatenate(run["blocks"])[-SPECTRUM_MAX:]
            k0 = run["start"] + run["n"] - len(err)
            best = {"t0_s": k0 * T, "n": run["n"], "err": err, "line": run["line"]}
        return best

    if flush:
        return close(run, best), None
    still = ~moving
    edges = np.flatnonzero(np.diff(np.r_[False, still, False].astype(np.int8)))
    starts, ends = edges[::2], edges[1::2]
    if run is not None and (len(starts) == 0 or starts[0] > 0):
        best, run = close(run, best), None
    for s, e in zip(starts, ends):
        if run is None:
            run = {"start": offset + int(s), "n": 0, "blocks": [], "line": int(block.line[s])}
        # keep the stretch's tail: its start still carries the settling of the last move
        run["blocks"].append(meas_err[s:e][-SPECTRUM_MAX:].copy())  # not a view: chunks must be freed
        while sum(len(x) for x in run["blocks"]) - len(run["blocks"][0]) >= SPECTRUM_MAX:
            run["blocks"].pop(0)
        run["n"] += int(e - s)
        if e < len(still):
            best, run = close(run, best), None
    return best, run
