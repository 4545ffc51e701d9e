"""Execute a setpoint stream on the simulated closed loop, chunk by chunk, and reduce it.

``execute`` drives :class:`maglevctl.sim.Simulator` with chunks of ``chunk_samples`` samples
(default 50,000 = 10 s of stage time; growing from at most 5,000 by doubling at the start
and shrinking the same way at the end, plan/exposure.chunk_bounds), sampled from the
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
from typing import Callable

import numpy as np

from maglevctl.physics.feedforward import aligned_feedforward
from maglevctl.plan.sample import Setpoints
from maglevctl.run.accumulate import Decimator, GroupStats
from maglevctl.run.overlap import LoopThread, Machine, NoiseFeed, PlanJob, Serial, Step, WaitJob
from maglevctl.sim.excursions import ExcursionTracker
from maglevctl.run.result import ErrorStats, FaultReport, MotorPower, Power, RunResult, Standstill, Zoom
from maglevctl.stage.description import MOTORS, Stage

DEFAULT_SETTLE_M = 50e-9
"""Default settle window: +-50 nm on x and y, five times the paper's 10 nm rms noise."""

SPECTRUM_MAX = 1 << 15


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
    max_samples: int | None = None,
    plant: Stage | None = None,
    commutation: str | None = None,
    learned: np.ndarray | None = None,
    plan_error: bool = False,
) -> RunResult:
    """Run ``sp`` on the stage starting levitated at rest at the stream's first pose.

    Sites with ``expose=`` wait for in-position before their exposure, as the machine does
    (plan/exposure.py): the wait is run on the loop until the measured error has held inside
    the window, so everything after a site depends on when it settled. ``save_every`` keeps
    a full-rate (1) or decimated (k) time series in ``extra["series"]``. ``threads``: run the
    loop in a worker thread, overlapped with the reductions (default: when the machine has
    more than one core); the results are the same either way. ``max_samples``: the run stops
    there (default the planner's cap, plan.MAX_SAMPLES), however long its sites wait.

    ``stage`` is the nominal model (the controller, the allocation, the feedforward) and
    ``plant`` the true one the simulator integrates (default: the stage). ``feedforward``:
    False (feedback only), "ma" (M a of the nominal mass, aligned with the delay), or True /
    "full" (M a and, with the measured-pose commutation, the wrench that cancels its lag:
    physics.feedforward.commutation_lag). ``commutation``: "measured" or "predicted" (default
    the stage's). ``learned``: a run.learn.Signal, the wrench added to the feedforward at each
    plan sample and after each site's move (feedforward must be on). ``plan_error``: keep the
    measured error (setpoint minus sensors) in the same shape, ``result.plan_error`` (a
    run.learn.Signal; for learning).
    """
    from maglevctl.plan.compile import MAX_SAMPLES

    ff_mode = {False: None, None: None, True: "full", "full": "full", "ma": "ma"}.get(feedforward, "?")
    if ff_mode == "?":
        raise ValueError(f"feedforward must be False, 'ma' or 'full' (True), got {feedforward!r}")
    if learned is not None and ff_mode is None:
        raise ValueError("a learned feedforward needs feedforward on ('ma' or 'full')")
    real = stage if plant is None else plant
    run = _Execution(stage, sp, plant, ff_mode, learned,
                     commutation=getattr(stage.controllers, "commutation", "measured") if commutation is None
                     else commutation,
                     seed=real.noise.seed if seed is None else int(seed), settle_m=settle_m,
                     chunk_samples=chunk_samples, plan_error=plan_error)
    run.start(ideal, save_every, trace_points)
    use_threads = (os.cpu_count() or 1) > 1 if threads is None else bool(threads)
    run.loop(use_threads and len(sp) > chunk_samples // 10, MAX_SAMPLES if max_samples is None else int(max_samples),
             feedforward, progress)
    return run.result(ideal)


class _Execution:
    """The state of one ``execute``: the simulator, the schedule of plan stretches and site
    waits, and the streaming accumulators that each step of the loop is folded into."""

    AHEAD = 2
    """Steps the loop may run ahead of the reductions."""

    N_ITER = 1 << 20
    """key = stmt * N_ITER + iteration + 1; iterations stay far below 2^20 (lang caps ops at 2e5)."""

    def __init__(self, stage: Stage, sp, plant, ff_mode, learned, *, commutation: str, seed: int, settle_m: float,
                 chunk_samples: int, plan_error: bool):
        from maglevctl.physics.model import Model
        from maglevctl.plan.exposure import Schedule
        from maglevctl.run.learn import Signal

        self.stage, self.sp, self.plant, self.real = stage, sp, plant, stage if plant is None else plant
        self.ff_mode, self.learned, self.commutation, self.seed = ff_mode, learned, commutation, seed
        self.settle_m, self.chunk_samples = settle_m, chunk_samples
        self.nominal = Model.of(stage)
        self.lag = ff_mode == "full" and commutation == "measured"  # predicted commutation has no lag to cancel
        self.N = N = len(sp)
        self.delay = stage.controllers.computation_delay_samples
        self.T = sp.sample_period_s
        # a stream cut short (Setpoints.chunk keeps the whole table) holds only its own sites' waits
        self.exposures = tuple(e for e in getattr(sp, "exposures", ()) or () if e.sample < N)
        self.schedule = Schedule(N, self.exposures, chunk_samples)
        self.n_sites = max(max((e.site for e in self.exposures), default=-1) + 1, sp.n_sites)
        waits = [e for e in self.exposures if not e.fixed]
        if learned is not None and (np.shape(learned.plan) != (N, 6) or len(learned.after) != len(waits)
                                    or any(a.shape != (e.n_timeout + e.n_expose, 6)
                                           for a, e in zip(learned.after, waits))):
            raise ValueError("the learned wrench is not of this stream (its plan samples or its sites differ)")
        self.errors = Signal.zeros(sp) if plan_error else None
        self.wait_index = {id(e): k for k, e in enumerate(waits)}
        self.waited_at = {}  # wait index -> periods it waited (known once its last step is reduced)
        self.exposing = [(e.sample, e.end, self.wait_index[id(e)]) for e in waits]

    def start(self, ideal: bool, save_every: int | None, trace_points: int) -> None:
        """The simulator, levitated at rest at the stream's first pose, and empty accumulators."""
        from maglevctl.run.fused import ChunkReducer  # numba: imported when a run starts, as the kernel is
        from maglevctl.run.sites import SiteTracker
        from maglevctl.sim import Simulator

        self.sim = Simulator(self.stage, ideal=ideal, seed=self.seed, feedforward=self.ff_mode is not None,
                             plant=self.plant, commutation=self.commutation,
                             initial_pose=tuple(self.sp.chunk(0, 1).pos[0]),
                             # a step is reduced (what is kept, copied) while up to AHEAD more wait and one runs
                             reuse_buffers=self.AHEAD + 2,
                             # sized once for the longest piece to come (a wait may be longer than the plan)
                             buffer_samples=self.chunk_samples,
                             record="all" if save_every else "pose",  # the rest comes from the kernel's summary
                             error_summary=False)  # the reducer takes the error per statement from the records
        self.stats_iter = GroupStats()  # by statement x iteration; statements and the whole run derive from it
        self.reducer = ChunkReducer(self.N_ITER)  # one compiled pass per chunk for err, key runs, power sums
        self.sites = SiteTracker(self.exposures, self.settle_m, self.T, self.n_sites)
        # the true pose past the soft range (sim/excursions.py)
        self.soft = ExcursionTracker(self.stage, len(self.sp.statements))
        self.trace = Decimator(max(1, math.ceil(self.N / trace_points)))
        self.series = Decimator(save_every) if save_every else None
        self.acc_p = {"sum": 0.0, "peak": 0.0, "peak_motor": np.zeros(3),
                      "peak_phase": 0.0, "sum_i2": np.zeros(9), "dac_sat": 0, "cur_sat": 0}
        self.faults: list = []
        self.best_still: dict | None = None
        self.zoom: dict | None = None  # full-rate xy around the largest planar error, for the plot's inset
        self.run_still = None  # the still stretch open at the end of the last chunk
        self.g_done = 0  # run samples done
        self.p_done = 0  # plan samples done
        self.disagree: list = []  # sites where the loop's in-position stop and the tracker's rule differ

    def prepare(self, item):
        """A schedule item as a job: plan samples [a, b) of the stretch that ends at s1 (a
        wait, or the stream's end), with setpoints and the feedforward; or a wait."""
        from maglevctl.sim.loop import _as_stream

        sp = self.sp
        if item[0] == "wait":
            e = item[1]
            c = sp.chunk(e.sample, e.sample + 1)
            k = self.wait_index[id(e)]
            return WaitJob(e, np.array(c.pos[0], dtype=float), e.window(self.settle_m), c,
                           None if self.learned is None else self.learned.after[k], k)
        _, a, b, s1 = item
        c = sp.chunk(a, b)
        ff = _as_stream("ref_wrench", self.feedforward(a, b, s1), b - a) if self.ff_mode else None
        # the loop wants C-contiguous (n, 6); a stream's columns may be strided: copy here, not
        # in the worker. ref_vel is unused by the loop; reducer.reduce checks it
        ref = _as_stream("ref_pos", np.ascontiguousarray(c.pos, dtype=float), None)
        return PlanJob(a, b, c, ref, ff)

    def feedforward(self, a: int, b: int, s1: int) -> np.ndarray:
        """(b - a, 6) the feedforward wrench of plan samples [a, b). It looks ahead only inside
        the stretch that ends at s1 (what follows a wait depends on when the stage settles; at
        a wait it rests: zero acceleration)."""
        from maglevctl.physics.feedforward import commutation_lag

        N, delay = self.N, self.delay
        look = self.sp.chunk(a, min(b + delay + 1, s1))
        acc, pos = look.acc, look.pos
        short = b - a + delay + 1 - len(acc)
        if short > 0:  # a wait or the stream's end follows: at rest there
            acc = np.vstack([acc, np.zeros((short, 6))]) if s1 < N else acc
            pos = np.vstack([pos, np.repeat(pos[-1:], short, axis=0)])
        w = aligned_feedforward(acc, delay, end=N - a, rows=b - a) @ self.nominal.mass.T
        if self.lag:
            need = w.copy()
            need[:, 2] += self.stage.mass.weight_N  # the motor forces carry the hover bias too
            w += commutation_lag(self.nominal, pos, need, delay)
        if self.learned is not None:
            w += self.learned.plan[a:b]
        return w

    def reduce(self, step: Step, g0: int) -> None:
        """Fold one step of the loop into the accumulators; g0 is its first run sample."""
        from maglevctl.sim.loop import _as_stream

        res, job = step.result, step.job
        n = res.n_steps
        if isinstance(job, WaitJob):
            c = _rest_block(job.block, n, self.exposures)
            if self.errors is not None and n:
                after = self.errors.after[job.index]
                e = step.ref[:n] - res.measured[:n]
                after[step.offset:step.offset + n] = e[:max(0, len(after) - step.offset)]
                if step.final:
                    self.waited_at[job.index] = step.offset + n
        else:
            c = job.block.chunk(step.offset, len(job.block))
            if n < len(step.ref):  # a fault: the reducer sees only the samples run
                _as_stream("ref_vel", c.vel, None)
            c = c.chunk(0, n)
            if self.errors is not None:
                _file_plan_error(self.errors, self.exposing, self.waited_at, job.a + step.offset,
                                 step.ref[:n] - res.measured[:n])
        if not n:
            return
        t = (g0 + np.arange(n)) * self.T  # run time: the waits so far shift the plan
        p = res.power[:n]
        ref = step.ref[:n]
        r = self.reducer.reduce(res.true[:n], res.measured[:n], ref, np.ascontiguousarray(c.vel), c.stmt,
                                c.iteration, c.approach, p)
        err, meas_err = r.err, r.meas_err
        for j, key in enumerate(r.keys.tolist()):
            self.stats_iter.merge(key, int(r.counts[j]), r.sum_e2[j], r.max_e[j], float(r.sum_p[j]),
                                  float(r.max_p[j]))
        self.sites.add(c.site, c.line, ref, err, meas_err, g0, -1 if isinstance(job, WaitJob) else job.a + step.offset)
        self.soft.add(res.true[:n], c.stmt, g0)
        self._fold_power(res)
        self.trace.add(t=t, ref=c.pos, true=res.true[:n], err=err, meas_err=meas_err, power=p, line=c.line,
                       vel=c.vel, stmt=c.stmt, site=c.site,  # the plots find each part of the program by these
                       approach=np.zeros(n, bool) if c.approach is None else c.approach)
        if self.series is not None:
            self.series.add(t=t, pos=c.pos, measured=res.measured[:n], true=res.true[:n],
                            control=res.control[:n], phase_currents=res.phase_currents[:n], power=p, line=c.line)
        self.best_still, self.run_still = _track_standstill(self.best_still, self.run_still, g0, r.moving, meas_err,
                                                            c, self.T, err)
        self.zoom = _track_zoom(self.zoom, g0, r.planar_max, r.planar_at, c.pos, res.true[:n])

    def _fold_power(self, res) -> None:
        """Add the kernel's own reductions over every sample of a step (res.summary)."""
        acc_p, summ = self.acc_p, res.summary
        acc_p["sum"] += summ.power_mean_W * summ.n
        acc_p["peak"] = max(acc_p["peak"], summ.power_peak_W)
        acc_p["peak_phase"] = max(acc_p["peak_phase"], float(summ.phase_peak_A.max()))
        acc_p["peak_motor"] = np.maximum(acc_p["peak_motor"], summ.motor_power_peak_W)
        acc_p["sum_i2"] += summ.phase_sum_sq_A2  # this chunk's sum, sample by sample
        acc_p["dac_sat"] += int(res.dac_saturations)
        acc_p["cur_sat"] += int(res.current_saturations)

    def loop(self, threaded: bool, cap: int, feedforward, progress) -> None:
        """Run the schedule on the machine (in a worker thread when ``threaded``), folding each
        step in as it comes back, until the stream ends, a fault stops it or ``cap`` samples."""
        block = min(max(self.N, 1), self.chunk_samples)
        machine = Machine(self.sim, block, cap, feedforward, NoiseFeed(self.sim, block) if threaded else None)
        worker = LoopThread(machine, self.AHEAD) if threaded else Serial(machine)
        items = iter(self.schedule)
        outstanding = 0  # jobs sent whose last step has not come back
        try:
            while True:
                # keep the machine fed: it runs ahead while this thread reduces
                while outstanding < self.AHEAD + 1:
                    item = next(items, None)
                    if item is None:
                        break
                    worker.send(self.prepare(item))
                    outstanding += 1
                if not outstanding:
                    break
                step = worker.receive()
                outstanding -= step.final
                if step.capped:
                    self.faults.append(_cap_fault(cap, self.T, step.job.block))
                    break
                if step.result is None:  # skipped: inside a timed-out site's exposure
                    continue
                if self._take(step):
                    break
                if progress:
                    progress(self.p_done, self.N)
        finally:
            worker.close()
        self.best_still, _ = _track_standstill(self.best_still, self.run_still, self.g_done, np.ones(1, bool), None,
                                               None, self.T, flush=True)
        self.sites.close()
        if self.disagree:  # pragma: no cover - a bug, not a user error
            raise RuntimeError(f"in-position stop and site tracker disagree at sites {self.disagree}")

    def _take(self, step: Step) -> bool:
        """Fold a step in and record its faults; True when it stopped the run."""
        g0, n = self.g_done, step.result.n_steps
        self.g_done += n
        self.reduce(step, g0)
        if isinstance(step.job, PlanJob):
            self.p_done = step.job.a + step.offset + n
        elif step.reached and self.sites.open_count < step.job.exposure.n_hold:  # the tracker's rule agrees?
            self.disagree.append(step.job.exposure.site)
        for f in step.result.faults:
            i = min(max(int(f.sample) - g0, 0), max(n - 1, 0))
            line = step.job.block.line
            self.faults.append(FaultReport(_secs(int(f.sample), self.T), f.what, f.axis, f.motor, float(f.value),
                                           float(f.limit),
                                           int(line[min(step.offset + i, len(line) - 1)]
                                               if isinstance(step.job, PlanJob) else line[0]) if len(line) else -1))
        return step.stopped

    def power(self) -> Power:
        """The coil power of the run, from the folded kernel summaries."""
        acc_p, real, T = self.acc_p, self.real, self.T
        R = real.coils.resistance_ohm
        n_run = max(self.g_done, 1)
        power = Power(
            mean_W=acc_p["sum"] / n_run, peak_W=acc_p["peak"], energy_J=acc_p["sum"] * T,
            w_per_n=acc_p["sum"] / n_run / real.mass.weight_N, peak_phase_A=acc_p["peak_phase"],
            rms_phase_A=float(np.sqrt(acc_p["sum_i2"].max() / n_run)), max_phase_A=real.coils.max_current_A,
            nominal_phase_A=real.coils.nominal_current_A, dac_saturations=acc_p["dac_sat"],
            current_saturations=acc_p["cur_sat"],
            per_motor={m: MotorPower(float(R * acc_p["sum_i2"][3 * k:3 * k + 3].sum() / n_run),
                                     float(acc_p["peak_motor"][k]),
                                     float(np.sqrt(acc_p["sum_i2"][3 * k:3 * k + 3].max() / n_run)))
                       for k, m in enumerate(MOTORS)})
        if not self.g_done:  # stopped before its first sample: no power figures at all
            power = power.without_samples()
        return power

    def result(self, ideal: bool) -> RunResult:
        """The RunResult: the error statistics regrouped by statement, iteration and approach."""
        n_iter, stats_iter = self.N_ITER, self.stats_iter

        # key = ((stmt + 1) * n_iter + iteration + 1) * 2 + approach
        def stmt_of(k):
            return k // 2 // n_iter - 1

        main = stats_iter.regroup(lambda k: k, keep=lambda k: k % 2 == 0)  # without approach moves
        stats_stmt = main.regroup(stmt_of)
        approach = stats_iter.regroup(stmt_of, keep=lambda k: k % 2 == 1)
        stats_all = stats_iter.regroup(lambda k: 0)
        by_iter = {}
        for key in main.n:
            by_iter[(stmt_of(key), key // 2 % n_iter - 1)] = ErrorStats.of(main.summary(key))
        still, zoom, series = self.best_still, self.zoom, self.series
        return RunResult(
            n_samples=self.N, n_run=self.g_done, period_s=self.T, seed=self.seed, ideal=ideal,
            feedforward=self.ff_mode is not None, settle_window_m=self.settle_m,
            overall=ErrorStats.of(stats_all.summary(0)) if stats_all.n else None,
            by_statement={k: ErrorStats.of(stats_stmt.summary(k)) for k in stats_stmt.n},
            by_approach={k: ErrorStats.of(approach.summary(k)) for k in approach.n},
            by_iteration=by_iter, sites=tuple(self.sites.sites), power=self.power(), faults=tuple(self.faults),
            trace=self.trace.arrays() if self.trace.parts else {},
            standstill=None if still is None else Standstill(still["t0_s"], still["n"], still["err"],
                                                             still["line"], still["true_err"]),
            statements=self.sp.statements,
            series=series.arrays() if series is not None and series.parts else None,
            zoom=None if zoom is None else Zoom(zoom["emax"], zoom["sample"], zoom["k"], zoom["ref"], zoom["true"]),
            plan_error=self.errors, feedforward_mode=self.ff_mode, commutation=self.commutation,
            plant=None if self.plant is None else self.plant.source, excursions=tuple(self.soft.excursions()),
        )


def _file_plan_error(errors, exposing, waited_at: dict, a0: int, e: np.ndarray) -> None:
    """Store the measured error e (n, 6) of plan samples a0 .. in ``errors`` (run.learn.Signal):
    in its plan, except over the exposure of a site that waited, which goes by period since
    its move ended (after the periods it waited) into its ``after``."""
    n = len(e)
    errors.plan[a0:a0 + n] = e
    for lo, hi, k in exposing:
        if hi <= a0 or lo >= a0 + n:
            continue
        s0, s1 = max(lo, a0), min(hi, a0 + n)
        errors.plan[s0:s1] = 0.0
        if k in waited_at:  # the wait reached in-position (after a timeout nothing is exposed)
            i0 = waited_at[k] + s0 - lo
            after = errors.after[k]
            after[i0:i0 + s1 - s0] = e[s0 - a0:s1 - a0][:max(0, len(after) - i0)]


def _rest_block(site_block: Setpoints, n: int, exposures) -> Setpoints:
    """n samples at rest with the tags of ``site_block``'s one sample (a wait for in-position)."""
    c = site_block
    pos = np.repeat(c.pos, n, axis=0)
    z = np.zeros((n, 6))
    return Setpoints(np.zeros(n), pos, z, z, z, np.repeat(c.stmt, n), np.repeat(c.line, n), np.repeat(c.iteration, n),
                     np.repeat(c.site, n), c.statements, c.sample_period_s, np.zeros(n, bool), exposures)


def _secs(n: int, T: float) -> float:
    return n / (1.0 / T)


def _cap_fault(cap: int, T: float, block) -> FaultReport:
    """The run reached the duration cap (its sites waited too long in all)."""
    return FaultReport(_secs(cap, T), "duration_cap", None, None, _secs(cap, T), _secs(cap, T),
                       int(block.line[0]) if len(block) else -1)


ZOOM_HALF = 500
"""Samples kept either side of the largest planar error (0.1 s at 5 kHz) for the plot's zoom."""


def _track_zoom(best: dict | None, offset: int, emax: float, k: int, ref, true) -> dict | None:
    """Keep the full-rate setpoint and actual (x, y) around the largest planar error so far
    (``emax`` at row ``k`` of this chunk): {"emax", "sample", "k" (its row), "ref", "true"
    ((m, 2) m)}. The decimated trace is too sparse at speed (a point every few ms) to show
    the error vector itself."""
    if not len(ref) or (best is not None and not emax > best["emax"]):
        return best
    lo, hi = max(0, k - ZOOM_HALF), min(len(ref), k + ZOOM_HALF + 1)
    return {"emax": emax, "sample": offset + k, "k": k - lo,
            "ref": np.array(ref[lo:hi, :2]), "true": np.array(true[lo:hi, :2])}


def _track_standstill(best, run, offset, moving, meas_err, block, T, true_err=None, flush=False):
    """Keep the longest stretch at rest (setpoint velocity zero) for the noise spectrum: its
    measured error and, beside it, its true error (the platen's own motion).

    ``run`` is the still stretch still open at the end of the previous chunk, as
    ``{"start": sample, "n": samples, "blocks": [(n, 12) blocks: measured | true]}`` (or
    None); a moving sample closes it. The last SPECTRUM_MAX samples of a stretch are kept.
    """

    def close(run, best):
        if run is None:
            return best
        if best is None or run["n"] > best["n"]:
            both = np.concatenate(run["blocks"])[-SPECTRUM_MAX:]
            k0 = run["start"] + run["n"] - len(both)
            best = {"t0_s": k0 * T, "n": run["n"], "err": both[:, :6], "true_err": both[:, 6:], "line": run["line"]}
        return best

    if flush:
        return close(run, best), None
    still = ~moving
    edges = np.flatnonzero(np.diff(np.concatenate(([False], still, [False])).astype(np.int8)))
    starts, ends = edges[::2], edges[1::2]
    if run is not None and (len(starts) == 0 or starts[0] > 0):
        best, run = close(run, best), None
    for s, e in zip(starts, ends):
        if run is None:
            run = {"start": offset + int(s), "n": 0, "blocks": [], "line": int(block.line[s])}
        # keep the stretch's tail: its start still carries the settling of the last move
        # not a view: chunks must be freed
        run["blocks"].append(np.hstack([meas_err[s:e][-SPECTRUM_MAX:], true_err[s:e][-SPECTRUM_MAX:]]))
        while sum(len(x) for x in run["blocks"]) - len(run["blocks"][0]) >= SPECTRUM_MAX:
            run["blocks"].pop(0)
        run["n"] += int(e - s)
        if e < len(still):
            best, run = close(run, best), None
    return best, run
