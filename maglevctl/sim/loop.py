"""Python API of the closed-loop simulation: Simulator (stateful, chunkable) and simulate().

A Simulator keeps the loop state (plant, controllers, delay line, noise generator) between
``run`` calls, so running a reference in chunks gives bit-identical results to one call;
memory for long runs is bounded by the chunk size the caller chooses.
"""

from __future__ import annotations

import numpy as np

from maglevctl.arrays import carve
from maglevctl.sim import kernel as K
from maglevctl.sim.noise import draw_block
from maglevctl.sim.params import Mode, initial_state, pack
from maglevctl.sim.result import FAULT_KINDS, Fault, SimResult, Summary
from maglevctl.stage.description import AXES, MOTORS, Stage


_NO_NOISE = np.zeros((0, 6))  # the kernel reads no noise rows when the noise is off
_NO_WINDOW = np.full(6, np.inf)


class InPosition:
    """An in-position test for ``Simulator.advance``: stop after the period in which the
    measured error |ref - measured| has been inside ``window`` (6,) (m, rad; inf: that axis
    is not tested) for ``hold`` periods in a row. The count carries over between calls with
    the same object, so a wait may run in pieces; ``reached`` says whether it stopped so."""

    def __init__(self, window, hold: int):
        w = np.array(window, dtype=float)
        if w.shape != (6,) or np.any(np.isnan(w)) or np.any(w <= 0):
            raise ValueError(f"window must be 6 positive values (inf: not tested), got {window!r}")
        if int(hold) != hold or hold < 1:
            raise ValueError(f"hold must be a whole number of periods >= 1, got {hold!r}")
        self.window = w
        self.state = np.array([int(hold), 0, 0], dtype=np.int64)  # hold, count, reached

    @property
    def reached(self) -> bool:
        return bool(self.state[2])

    @property
    def count(self) -> int:
        """Periods in a row inside the window so far."""
        return int(self.state[1])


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

    stage: the Stage. ideal: no noise, no sensor or DAC quantisation. linear: ideal plus no
    gap dependence, no commutation error, no saturation (exactly LTI). seed: noise seed
    (default stage.noise.seed). feedforward: add M ref_acc to the controller output.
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
                 record: str = "all", error_summary: bool = True, buffer_samples: int = 0):
        if int(decimate) != decimate or decimate < 1:
            raise ValueError(f"decimate must be a positive integer, got {decimate!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        self.stage = stage
        self.mode = Mode(ideal=ideal, linear=linear)
        self.seed = stage.noise.seed if seed is None else int(seed)
        self.feedforward = bool(feedforward)
        self.decimate = int(decimate)
        pose0 = np.array(stage.home.pose if initial_pose is None else initial_pose, dtype=float)
        if pose0.shape != (6,) or not np.all(np.isfinite(pose0)):
            raise ValueError(f"initial_pose must be 6 finite numbers in AXES order, got {initial_pose!r}")
        self.error_summary = bool(error_summary)
        self.params = pack(stage, self.mode, feedforward=self.feedforward, decimate=self.decimate,
                           substeps=int(substeps), error_summary=self.error_summary)
        self.state = initial_state(stage, self.params, pose0, self.seed)
        self.fault: Fault | None = None
        if int(reuse_buffers) != reuse_buffers or reuse_buffers < 0:
            raise ValueError(f"reuse_buffers must be a count >= 0, got {reuse_buffers!r}")
        self.reuse_buffers = int(reuse_buffers)
        if int(buffer_samples) != buffer_samples or buffer_samples < 0:
            raise ValueError(f"buffer_samples must be a count >= 0, got {buffer_samples!r}")
        self.buffer_samples = int(buffer_samples)
        self._noise_on = bool(self.params.fl[K.F_NOISE])
        self._noise_drawn = 0  # periods of noise drawn so far (>= self.step)
        if record not in ("all", "pose"):
            raise ValueError(f"record must be 'all' or 'pose', got {record!r}")
        self.record = record
        self._bufs: list = []
        self._next_buf = 0

    @property
    def step(self) -> int:
        """Global index of the next sample."""
        return int(self.state.step[0])

    def draw_noise(self, n: int, out: np.ndarray | None = None) -> np.ndarray:
        """(n, 6) the measurement noise of the next n periods not yet drawn (m, rad, in pose
        space; zeros without noise), into ``out`` (n, 6) float64 when given. Pass the
        blocks to ``run`` in the order drawn."""
        n = int(n)
        if out is None:
            out = np.empty((n, 6))
        elif out.shape != (n, 6) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 ({n}, 6) array, got {out.shape}")
        if self._noise_on:
            draw_block(self.state.rng, self.state.ar, out, *self.params.noise_args())
        else:
            out[:] = 0.0
        self._noise_drawn += n
        return out

    def run(self, ref_pos, ref_vel=None, ref_acc=None, *, noise=None) -> SimResult:
        """Advance by len(ref_pos) periods. ref_pos (N, 6) absolute poses at 5 kHz; ref_vel is
        checked but unused (the plant has no damping, so velocity feedforward is zero);
        ref_acc (N, 6) is required with feedforward. noise (N, 6): this stretch's block from
        ``draw_noise`` (drawn here when None)."""
        if self.fault is not None:
            raise SimulatorHalted(f"the simulator stopped on a fault: {self.fault.message()}")
        return self.advance(self.inputs(ref_pos, ref_vel, ref_acc, noise=noise))

    def inputs(self, ref_pos, ref_vel=None, ref_acc=None, *, noise=None) -> tuple:
        """The checks of ``run``: (ref, acc, noise) arrays as the loop reads them, for
        ``advance``. With ``noise`` given this reads no loop state, so a caller may check the
        next stretch while another thread advances the current one (run.runner)."""
        ref = _as_stream("ref_pos", ref_pos, None)
        n = ref.shape[0]
        if ref_vel is not None:
            _as_stream("ref_vel", ref_vel, n)
        if self.feedforward:
            if ref_acc is None:
                raise ValueError("feedforward=True needs ref_acc (N, 6)")
            acc = _as_stream("ref_acc", ref_acc, n)
        else:
            if ref_acc is not None:
                _as_stream("ref_acc", ref_acc, n)
            acc = np.zeros((1, 6))
        if noise is None:
            g0 = self.step
            if self._noise_drawn != g0:
                raise ValueError(f"noise for samples {g0}..{self._noise_drawn - 1} was drawn ahead: pass it to run()")
            nzs = self.draw_noise(n) if self._noise_on else _NO_NOISE
            self._noise_drawn = g0 + n
        else:
            nzs = np.asarray(noise)
            if nzs.shape != (n, 6) or nzs.dtype != np.float64 or not nzs.flags.c_contiguous:
                raise ValueError(f"noise must be a C-contiguous float64 ({n}, 6) block from draw_noise, got {nzs.shape}")
        return ref, acc, nzs

    def advance(self, inputs: tuple, in_position: InPosition | None = None) -> SimResult:
        """Advance by the stretch ``inputs`` (from ``inputs``; the noise blocks in the order
        drawn). With ``in_position``, stop early once the stage is in position (InPosition);
        the result then has fewer than len(ref) steps and ``in_position.reached`` is set."""
        if self.fault is not None:
            raise SimulatorHalted(f"the simulator stopped on a fault: {self.fault.message()}")
        ref, acc, nzs = inputs
        n = ref.shape[0]
        g0 = self.step
        d = self.decimate
        first = -(-g0 // d) * d  # first recorded global index >= g0
        n_rec = max(0, -(-(g0 + n - first) // d))
        r_t, r_meas, r_true, r_ctrl, r_ph, r_pw, r_mpw = self._buffers(n_rec)
        summ = np.zeros(K.N_SUMM)
        fault = np.zeros(K.N_FAULT)
        if in_position is None:
            ipw, ips = _NO_WINDOW, np.zeros(3, dtype=np.int64)
        else:
            ipw, ips = in_position.window, in_position.state
        done = K.run(ref, acc, *self.params.args(), *self.state.args(),
                     nzs, r_t, r_meas, r_true, r_ctrl, r_ph, r_pw, r_mpw, summ, fault, ipw, ips)
        faults = []
        if fault[0] != 0:
            f = self._fault(fault)
            self.fault = f
            faults.append(f)
        kept = max(0, -(-(g0 + done - first) // d))
        nn = max(done, 1)
        es = self.error_summary
        summary = Summary(
            n=done, err_max=summ[K.U_ERRMAX:K.U_ERRMAX + 6].copy() if es else None,
            err_rms=np.sqrt(summ[K.U_ERRSQ:K.U_ERRSQ + 6] / nn) if es else None,
            true_err_max=summ[K.U_TERRMAX:K.U_TERRMAX + 6].copy() if es else None,
            true_err_rms=np.sqrt(summ[K.U_TERRSQ:K.U_TERRSQ + 6] / nn) if es else None,
            power_mean_W=float(summ[K.U_PSUM] / nn), power_peak_W=float(summ[K.U_PPEAK]),
            phase_peak_A=summ[K.U_PHPEAK:K.U_PHPEAK + 9].copy(),
            phase_sum_sq_A2=summ[K.U_PHSQ:K.U_PHSQ + 9].copy(),
            motor_power_peak_W=summ[K.U_MPEAK:K.U_MPEAK + 3].copy())
        return SimResult(
            t=r_t[:kept], measured=r_meas[:kept], true=r_true[:kept], control=r_ctrl[:kept],
            phase_currents=r_ph[:kept], power=r_pw[:kept], motor_power=r_mpw[:kept],
            dac_saturations=int(summ[K.U_DACSAT]), current_saturations=int(summ[K.U_CURSAT]),
            faults=faults, n_steps=int(done), decimate=d, summary=summary, seed=self.seed,
            mode=self.mode.name)

    def _buffers(self, n_rec: int):
        """Record arrays for n_rec samples: fresh ones, or with ``reuse_buffers`` = k the next
        of k sets in turn (first-touch page faults on fresh arrays cost about a third of the
        loop's time)."""
        shapes = ((), (6,), (6,), (6,), (9,), (), (3,))
        # with record="pose" t, control, phase currents and motor power get no rows
        rows = (n_rec,) * 7 if self.record == "all" else (0, n_rec, n_rec, 0, 0, n_rec, 0)
        if not self.reuse_buffers:
            return carve(rows, shapes)
        i = self._next_buf
        self._next_buf = (i + 1) % self.reuse_buffers
        if i == len(self._bufs):
            self._bufs.append(None)
        if self._bufs[i] is None or len(self._bufs[i][1]) < n_rec:
            # sized once for the longest stretch to come (buffer_samples), not regrown per stretch
            size = max(n_rec, -(-self.buffer_samples // self.decimate))
            self._bufs[i] = carve(tuple(size if r else 0 for r in rows), shapes)
        return tuple(b[:r] for r, b in zip(rows, self._bufs[i]))

    def _fault(self, fault: np.ndarray) -> Fault:
        code, sample, axis, motor, value, limit = fault
        return Fault(t_s=float(sample) * self.stage.sample_period_s, sample=int(sample),
                     what=FAULT_KINDS[int(code) - 1],
                     axis=AXES[int(axis)] if axis >= 0 else None,
                     motor=MOTORS[int(motor)] if motor >= 0 else None,
                     value=float(value), limit=float(limit))


def simulate(stage: Stage, ref_pos, ref_vel=None, ref_acc=None, *, initial_pose=None,
             ideal: bool = False, linear: bool = False, seed: int | None = None,
             feedforward: bool = False, decimate: int = 1, substeps: int = 1) -> SimResult:
    """Run the closed loop once over ref_pos (N, 6); see Simulator."""
    sim = Simulator(stage, ideal=ideal, linear=linear, seed=seed, feedforward=feedforward,
                    initial_pose=initial_pose, decimate=decimate, substeps=substeps)
    return sim.run(ref_pos, ref_vel, ref_acc)
