"""Python API of the closed-loop simulation: Simulator (stateful, chunkable) and simulate().

A Simulator keeps the loop state (plant, controllers, delay line, noise generator) between
``run`` calls, so running a reference in chunks gives bit-identical results to one call;
memory for long runs is bounded by the chunk size the caller chooses.
"""

from __future__ import annotations

import numpy as np

from maglevctl.sim import kernel as K
from maglevctl.sim import records as R
from maglevctl.sim.noise import draw_block
from maglevctl.physics.model import Model
from maglevctl.sim.params import Mode, initial_state, pack
from maglevctl.sim.inposition import InPosition  # noqa: F401  (the loop's API: Simulator.advance takes one)
from maglevctl.sim.result import FAULT_KINDS, Fault, SimResult, Summary
from maglevctl.stage.description import AXES, MOTORS, Stage


def _arrays(rows, shapes) -> tuple[np.ndarray, ...]:
    return tuple(np.empty((int(r), *sh)) for r, sh in zip(rows, shapes))


from maglevctl.sim.noise import CHANNELS

_NO_NOISE = np.zeros((0, CHANNELS))  # the kernel reads no noise rows when the noise is off
_NO_FF = np.zeros((1, 6))  # nor feedforward rows without feedforward
_NO_WINDOW = np.full(6, np.inf)


class SimulatorHalted(RuntimeError):
    """run() was called again after a fault stopped the simulator."""


def _as_stream(name: str, a, n: int | None) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(a, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise ValueError(f"{name} must have shape (N, 6) in AXES order {AXES}, got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} has {arr.shape[0]} rows but ref_pos has {n}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name} is not finite at sample {bad[0]}, axis {AXES[bad[1]]}")
    return arr


class Simulator:
    """The stage under its six controllers at 5 kHz; see kernel.py for the loop.

    stage: the nominal Stage (what the controller, the allocation and the feedforward believe);
    plant: the true Stage the simulator integrates (default: the stage itself, no mismatch).
    ideal: no noise, no sensor or DAC quantisation. linear: ideal plus no gap dependence, no
    commutation error, no saturation (exactly LTI). seed: noise seed (default the plant's
    noise.seed). feedforward: add the feedforward wrench, M ref_acc (the nominal mass matrix)
    plus ref_wrench, to the controller output. commutation: "measured" (the paper's loop) or
    "predicted" (at the pose predicted for when the force acts; kernel.py); default the
    stage's controllers.commutation.
    initial_pose (6,): start at rest there (default stage.home.pose). decimate: record every
    k-th sample (counts, summaries and faults cover every sample). substeps: plant steps per
    period with the force re-evaluated at each (1 = once per period, the default).
    reuse_buffers: k > 0 records into k sets of arrays used in turn, so a result's arrays are
    overwritten k calls later (True = 1: for streaming callers that reduce each chunk at once;
    2 lets a caller reduce one chunk while the next one runs). 0 / False: fresh arrays.
    buffer_samples: with reuse_buffers, size each set for at least this many periods at once
    (a caller whose stretches grow would otherwise get a fresh, page-faulting set for each).
    record: "all" (default) or "pose": measured, true and power only; t, control,
    phase_currents and motor_power then have no rows (the summary still covers them).
    error_summary: False leaves the summary's error fields None (the loop then skips them;
    for callers that reduce the recorded error themselves).

    The measurement noise is one stream independent of the loop: ``draw_noise(n)`` gives the
    next n periods of it, and ``run(..., noise=block)`` consumes a block drawn so (run draws
    it itself when not given). Drawing ahead changes nothing in the results.
    """

    def __init__(self, stage: Stage, *, ideal: bool = False, linear: bool = False,
                 seed: int | None = None, feedforward: bool = False, initial_pose=None,
                 decimate: int = 1, substeps: int = 1, reuse_buffers: int = 0,
                 record: str = "all", error_summary: bool = True, buffer_samples: int = 0,
                 plant: Stage | None = None, commutation: str | None = None):
        if int(decimate) != decimate or decimate < 1:
            raise ValueError(f"decimate must be a positive integer, got {decimate!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        self.stage = stage
        self.plant = stage if plant is None else plant
        self.mode = Mode(ideal=ideal, linear=linear)
        self.seed = self.plant.noise.seed if seed is None else int(seed)
        self.commutation = getattr(stage.controllers, "commutation", "measured") if commutation is None else commutation
        self.feedforward = bool(feedforward)
        self.decimate = int(decimate)
        pose0 = np.array(stage.home.pose if initial_pose is None else initial_pose, dtype=float)
        if pose0.shape != (6,) or not np.all(np.isfinite(pose0)):
            raise ValueError(f"initial_pose must be 6 finite numbers in AXES order, got {initial_pose!r}")
        self.error_summary = bool(error_summary)
        self.params = pack(stage, self.mode, feedforward=self.feedforward, decimate=self.decimate,
                           substeps=int(substeps), error_summary=self.error_summary, plant=plant,
                           commutation=self.commutation)
        self.mass = Model.of(stage).mass  # the nominal M of the feedforward M a
        self.state = initial_state(stage, self.params, pose0, self.seed, plant)
        self.fault: Fault | None = None
        if int(reuse_buffers) != reuse_buffers or reuse_buffers < 0:
            raise ValueError(f"reuse_buffers must be a count >= 0, got {reuse_buffers!r}")
        self.reuse_buffers = int(reuse_buffers)
        if int(buffer_samples) != buffer_samples or buffer_samples < 0:
            raise ValueError(f"buffer_samples must be a count >= 0, got {buffer_samples!r}")
        self.buffer_samples = int(buffer_samples)
        # the sensor noise and the disturbance come in one block (sim/noise.py: CHANNELS)
        self._noise_on = bool(self.params.options["noise"] or self.params.options["disturbance"])
        self._noise_drawn = 0  # periods of noise drawn so far (>= self.step)
        if record not in ("all", "pose"):
            raise ValueError(f"record must be 'all' or 'pose', got {record!r}")
        self.record = record
        self._bufs: list = []
        self._next_buf = 0

    @property
    def step(self) -> int:
        """Global index of the next sample."""
        return self.state.step

    def draw_noise(self, n: int, out: np.ndarray | None = None) -> np.ndarray:
        """(n, CHANNELS) the sensor noise (m, rad, in pose space) and the force disturbance (N,
        N m) of the next n periods not yet drawn (zeros without them), into ``out`` (n,
        CHANNELS) float64 when given. Pass the
        blocks to ``run`` in the order drawn."""
        n = int(n)
        if out is None:
            out = np.empty((n, CHANNELS))
        elif out.shape != (n, CHANNELS) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 ({n}, 6) array, got {out.shape}")
        if self._noise_on:
            draw_block(self.state.rng, self.state.ar, out, *self.params.noise)
        else:
            out[:] = 0.0
        self._noise_drawn += n
        return out

    def run(self, ref_pos, ref_vel=None, ref_acc=None, *, noise=None, ref_wrench=None) -> SimResult:
        """Advance by len(ref_pos) periods. ref_pos (N, 6) absolute poses at 5 kHz; ref_vel is
        checked but unused; with feedforward, ref_acc (N, 6) (times the nominal mass matrix)
        and/or ref_wrench (N, 6) (N, N m) make the feedforward wrench. noise (N, 6): this
        stretch's block from ``draw_noise`` (drawn here when None)."""
        if self.fault is not None:
            raise SimulatorHalted(f"the simulator stopped on a fault: {self.fault.message()}")
        return self.advance(self.inputs(ref_pos, ref_vel, ref_acc, noise=noise, ref_wrench=ref_wrench))

    def inputs(self, ref_pos, ref_vel=None, ref_acc=None, *, noise=None, ref_wrench=None) -> tuple:
        """The checks of ``run``: (ref, feedforward wrench, noise) arrays as the loop reads them,
        for ``advance``. With ``noise`` given this reads no loop state, so a caller may check
        the next stretch while another thread advances the current one (run.runner)."""
        ref = _as_stream("ref_pos", ref_pos, None)
        n = ref.shape[0]
        if ref_vel is not None:
            _as_stream("ref_vel", ref_vel, n)
        acc = None if ref_acc is None else _as_stream("ref_acc", ref_acc, n)
        extra = None if ref_wrench is None else _as_stream("ref_wrench", ref_wrench, n)
        if self.feedforward:
            if acc is None and extra is None:
                raise ValueError("feedforward=True needs ref_acc or ref_wrench (N, 6)")
            ff = np.zeros((n, 6)) if acc is None else np.ascontiguousarray(acc @ self.mass.T)
            if extra is not None:
                ff += extra
        else:
            ff = _NO_FF
        if noise is None:
            g0 = self.step
            if self._noise_drawn != g0:
                raise ValueError(f"noise for samples {g0}..{self._noise_drawn - 1} was drawn ahead: pass it to run()")
            nzs = self.draw_noise(n) if self._noise_on else _NO_NOISE
            self._noise_drawn = g0 + n
        else:
            nzs = np.asarray(noise)
            if nzs.shape != (n, CHANNELS) or nzs.dtype != np.float64 or not nzs.flags.c_contiguous:
                raise ValueError(f"noise must be a C-contiguous float64 ({n}, {CHANNELS}) block from draw_noise, got {nzs.shape}")
        return ref, ff, nzs

    def advance(self, inputs: tuple, in_position: InPosition | None = None) -> SimResult:
        """Advance by the stretch ``inputs`` (from ``inputs``; the noise blocks in the order
        drawn). With ``in_position``, stop early once the stage is in position (InPosition);
        the result then has fewer than len(ref) steps and ``in_position.reached`` is set."""
        if self.fault is not None:
            raise SimulatorHalted(f"the simulator stopped on a fault: {self.fault.message()}")
        ref, ff, nzs = inputs
        n = ref.shape[0]
        g0 = self.step
        d = self.decimate
        first = -(-g0 // d) * d  # first recorded global index >= g0
        n_rec = max(0, -(-(g0 + n - first) // d))
        trace = R.Trace(*self._buffers(n_rec))
        summ = np.zeros(1, R.SUMMARY)
        fault = np.zeros(1, R.FAULT)
        if in_position is None:
            ipw, ips = _NO_WINDOW, np.zeros(3, dtype=np.int64)
        else:
            ipw, ips = in_position.window, in_position.state
        done = K.run(ref, ff, nzs, self.params.params, self.state.state, self.state.line, trace, summ, fault,
                     ipw, ips)
        faults = []
        if fault["code"][0] != 0:
            f = self._fault(fault[0])
            self.fault = f
            faults.append(f)
        kept = max(0, -(-(g0 + done - first) // d))
        nn = max(done, 1)
        es = self.error_summary
        s = summ[0]
        summary = Summary(
            n=done, err_max=s["err_max"].copy() if es else None,
            err_rms=np.sqrt(s["err_sq"] / nn) if es else None,
            true_err_max=s["true_err_max"].copy() if es else None,
            true_err_rms=np.sqrt(s["true_err_sq"] / nn) if es else None,
            power_mean_W=float(s["power_sum"] / nn), power_peak_W=float(s["power_peak"]),
            phase_peak_A=s["phase_peak"].copy(), phase_sum_sq_A2=s["phase_sq"].copy(),
            motor_power_peak_W=s["motor_peak"].copy())
        return SimResult(
            **{name: a[:kept] for name, a in trace._asdict().items()}, dac_saturations=int(s["clipped_periods"]),
            current_saturations=int(s["clipped_phases"]), faults=faults, n_steps=int(done), decimate=d,
            summary=summary, seed=self.seed, mode=self.mode.name)

    def _buffers(self, n_rec: int):
        """Record arrays for n_rec samples: fresh ones, or with ``reuse_buffers`` = k the next
        of k sets in turn (first-touch page faults on fresh arrays cost about a third of the
        loop's time)."""
        shapes = ((), (6,), (6,), (6,), (9,), (), (3,))
        # with record="pose" t, control, phase currents and motor power get no rows
        rows = (n_rec,) * 7 if self.record == "all" else (0, n_rec, n_rec, 0, 0, n_rec, 0)
        if not self.reuse_buffers:
            return _arrays(rows, shapes)
        i = self._next_buf
        self._next_buf = (i + 1) % self.reuse_buffers
        if i == len(self._bufs):
            self._bufs.append(None)
        if self._bufs[i] is None or len(self._bufs[i][1]) < n_rec:
            # sized once for the longest stretch to come (buffer_samples), not regrown per stretch
            size = max(n_rec, -(-self.buffer_samples // self.decimate))
            self._bufs[i] = _arrays(tuple(size if r else 0 for r in rows), shapes)
        return tuple(b[:r] for r, b in zip(rows, self._bufs[i]))

    def _fault(self, f) -> Fault:
        sample, axis, motor = int(f["sample"]), int(f["axis"]), int(f["motor"])
        return Fault(t_s=float(sample) * self.stage.sample_period_s, sample=sample,
                     what=FAULT_KINDS[int(f["code"]) - 1],
                     axis=AXES[axis] if axis >= 0 else None,
                     motor=MOTORS[motor] if motor >= 0 else None,
                     value=float(f["value"]), limit=float(f["limit"]))


def simulate(stage: Stage, ref_pos, ref_vel=None, ref_acc=None, *, initial_pose=None,
             ideal: bool = False, linear: bool = False, seed: int | None = None,
             feedforward: bool = False, decimate: int = 1, substeps: int = 1, plant: Stage | None = None,
             commutation: str | None = None, ref_wrench=None) -> SimResult:
    """Run the closed loop once over ref_pos (N, 6); see Simulator."""
    sim = Simulator(stage, ideal=ideal, linear=linear, seed=seed, feedforward=feedforward,
                    initial_pose=initial_pose, decimate=decimate, substeps=substeps, plant=plant,
                    commutation=commutation)
    return sim.run(ref_pos, ref_vel, ref_acc, ref_wrench=ref_wrench)
