"""Pack a Stage's model into the kernel's parameter record, and build the initial loop state.

Everything the loop needs per period comes from the stage's physics.model.Model, derived once
per simulator: the controller's record from what the controller believes, the plant's and the
sensors' from what the simulator integrates: the nominal ``stage`` and the true ``plant``
(a Stage of its own, ``--plant``; the stage itself when not given). See records.py for the
fields and kernel.py for the loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maglevctl.physics.model import Model
from maglevctl.physics.motor import commutation_angles, phase_currents_for_wrench
from maglevctl.sim import records as R
from maglevctl.sim.noise import channels, disturbance_model, noise_model, seed_state, stationary_start, ziggurat_tables
from maglevctl.stage.description import Stage


@dataclass(frozen=True, slots=True)
class Mode:
    """Which imperfections are on. ``ideal``: no noise, no quantisation. ``linear``: ideal plus
    no gap dependence, no commutation error and no saturation (exactly LTI)."""

    ideal: bool = False
    linear: bool = False

    @property
    def name(self) -> str:
        return "linear" if self.linear else ("ideal" if self.ideal else "full")


@dataclass(frozen=True)
class KernelParams:
    """params (1,) records.PARAMS, read-only: the kernel's parameters; noise: noise.draw_block's
    parameter arguments."""

    params: np.ndarray
    noise: tuple

    @property
    def options(self):
        return self.params["options"][0]


_LAT = (0, 1, 5)  # x, y, phi
_VERT = (2, 3, 4)  # z, theta, psi


def plant_structure(Ad: np.ndarray, Bd: np.ndarray) -> int:
    """records.PLANT_VBLOCK when (Ad, Bd) couple nothing but [z, theta, psi] (the gap-law spring:
    each lateral axis its own 2x2, exact zeros elsewhere), else records.PLANT_DENSE (e.g. the
    products of inertia couple phi with the tilts)."""
    mask_a = np.zeros((12, 12), dtype=bool)
    mask_b = np.zeros((12, 6), dtype=bool)
    for i in _LAT:
        for r in (i, 6 + i):
            mask_a[r, [i, 6 + i]] = True
            mask_b[r, i] = True
    vs = [*_VERT, *(6 + i for i in _VERT)]
    mask_a[np.ix_(vs, vs)] = True
    mask_b[np.ix_(vs, list(_VERT))] = True
    if np.all(Ad[~mask_a] == 0.0) and np.all(Bd[~mask_b] == 0.0):
        return R.PLANT_VBLOCK
    return R.PLANT_DENSE


def check_allocation_blocks(Tm: np.ndarray, Tinv: np.ndarray) -> None:
    """The kernel uses T and T^-1 as two 3x3 blocks: the lateral forces u[0:3] act on x, y,
    phi only and the vertical ones u[3:6] on z, theta, psi only (stage.allocation builds T
    so); anything else is a geometry bug, not a stage to simulate."""
    lat, vert = list(_LAT), list(_VERT)
    if (np.any(Tm[np.ix_(vert, [0, 1, 2])] != 0.0) or np.any(Tm[np.ix_(lat, [3, 4, 5])] != 0.0)
            or np.any(Tinv[np.ix_([0, 1, 2], vert)] != 0.0) or np.any(Tinv[np.ix_([3, 4, 5], lat)] != 0.0)):
        raise ValueError("allocation matrix is not lateral/vertical block diagonal")


def _reciprocal(q: float) -> float:
    return 1.0 / q if q > 0 else 0.0


def controller_record(m: Model) -> np.ndarray:
    """(1,) records.CONTROLLER: what the controller believes (the nominal model)."""
    fl = m.stage.force_law
    return R.record(R.CONTROLLER, biquad=m.biquads, hover_N=m.stage.mass.weight_N,
                    lateral_inv=m.lateral_sensors_inv, vertical_inv=m.vertical_sensors_inv,
                    allocation_inv=m.allocation_inv, inv_force_constant=1.0 / fl.force_constant_NpA,
                    gamma1=fl.gamma1_per_m, motor_xy=m.motor_xy, lateral_x=m.lateral_x.astype(np.int64),
                    clarke_inv=m.clarke_inv)


def drive_record(stage: Stage) -> np.ndarray:
    """(1,) records.DRIVE: the DAC and the amplifiers."""
    co, T = stage.coils, stage.sample_period_s
    return R.record(R.DRIVE, dac_quantum=stage.dac.quantum_A, inv_dac_quantum=1.0 / stage.dac.quantum_A,
                    max_current=co.max_current_A, trip_current=co.trip_current_A,
                    # a phase may sit clipped for trip_saturated_s; the next clipped period trips
                    trip_periods=max(1, int(math.floor(co.trip_saturated_s / T + 1e-9))))


def plant_record(m: Model, mode: Mode, substeps: int) -> np.ndarray:
    """(1,) records.PLANT: the plant the simulator integrates, stepped ``substeps`` times a period."""
    stage, fl = m.stage, m.stage.force_law
    T = stage.sample_period_s
    Ad, Bd, coupled = m.zoh(T / substeps, fl.gap_dependence and not mode.linear)
    check_allocation_blocks(m.allocation, m.allocation_inv)
    return R.record(R.PLANT, Ad=Ad, Bd=Bd, structure=plant_structure(Ad, Bd) if coupled else R.PLANT_AXIS,
                    half_step_s=0.5 * T / substeps, home=np.array(stage.home.pose, dtype=float),
                    z_home=stage.home.pose[2], allocation=m.allocation, force_constant=fl.force_constant_NpA,
                    gamma1=fl.gamma1_per_m, motor_xy=m.motor_xy, lateral_x=m.lateral_x.astype(np.int64),
                    clarke=m.clarke, weight_N=stage.mass.weight_N, resistance=stage.coils.resistance_ohm)


def sensors_record(m: Model) -> np.ndarray:
    """(1,) records.SENSORS: the sensors as they are."""
    se = m.stage.sensors
    lres, vres = se.interferometer_resolution_m, se.vertical_resolution_m
    return R.record(R.SENSORS, lateral=m.lateral_sensors, vertical=m.vertical_sensors,
                    lateral_res=lres, inv_lateral_res=_reciprocal(lres),
                    vertical_res=vres, inv_vertical_res=_reciprocal(vres),
                    vertical_lo=se.vertical_range_m[0], vertical_hi=se.vertical_range_m[1])


def pack(stage: Stage, mode: Mode, *, feedforward: bool, decimate: int, substeps: int = 1,
         error_summary: bool = True, plant: Stage | None = None, commutation: str = "measured") -> KernelParams:
    """The kernel's parameters for the nominal ``stage`` (what the controller believes) and the
    true ``plant`` (what the simulator integrates; default the stage itself) in ``mode``,
    read-only. ``commutation``: "measured" (the paper's loop) or "predicted" (kernel.py). Not
    cached: packing costs a few ms (the six controller designs), far below what a simulation
    of any length costs."""
    if commutation not in ("measured", "predicted"):
        raise ValueError(f"commutation must be 'measured' or 'predicted', got {commutation!r}")
    nominal = Model.of(stage)
    true = nominal if plant is None else Model.of(plant)
    real = true.stage
    se = real.sensors
    hx, hy = se.x_range_m, se.y_range_m  # where the true stage's sensors lose it
    nm, dm = noise_model(real), disturbance_model(real)
    ideal = mode.ideal or mode.linear
    quantise_sensors = not ideal and (se.interferometer_resolution_m > 0 or se.vertical_resolution_m > 0)
    if quantise_sensors and (se.interferometer_resolution_m <= 0 or se.vertical_resolution_m <= 0):
        raise ValueError("sensor resolutions must both be positive to quantise (or both zero)")
    options = R.record(
        R.OPTIONS, noise=not ideal and bool(np.any(nm.sigma > 0)), disturbance=not ideal and bool(np.any(dm.sigma > 0)),
        quantise_sensors=quantise_sensors,
        quantise_dac=not ideal, gap_law=real.force_law.gap_dependence and not mode.linear,
        commutation_error=not mode.linear, saturation=not mode.linear, feedforward=feedforward,
        commutation_predicted=commutation == "predicted",
        error_summary=error_summary, delay=stage.controllers.computation_delay_samples, substeps=substeps,
        decimate=decimate, period_s=stage.sample_period_s)
    params = R.record(
        R.PARAMS, controller=controller_record(nominal), drive=drive_record(real),
        plant=plant_record(true, mode, substeps), sensors=sensors_record(true),
        travel=R.record(R.TRAVEL, x_min=hx[0], x_max=hx[1], y_min=hy[0], y_max=hy[1]),  # the hard range
        options=options)
    params.setflags(write=False)
    ki, wi, fi = ziggurat_tables()
    noise = (*channels(real), ki, wi, fi)
    return KernelParams(params=params, noise=noise)


@dataclass
class LoopState:
    """Everything the loop carries from one period (and one chunk) to the next: the kernel's
    state (1,) records.STATE and delay line (D + 1,) records.SLOT, and the noise generator's
    rng (4,) uint64 and filter state ar (6, 2) (noise.py)."""

    state: np.ndarray
    line: np.ndarray
    rng: np.ndarray
    ar: np.ndarray

    @property
    def step(self) -> int:
        """Global index of the next period."""
        return int(self.state["step"][0])


def initial_state(stage: Stage, p: KernelParams, initial_pose: np.ndarray, seed: int,
                  plant: Stage | None = None) -> LoopState:
    """At rest at ``initial_pose`` with the controllers at zero and the delay line holding
    the hover currents the controller commands (gravity bias only, the nominal ``stage``'s)
    commutated there, as if hovering before t = 0; the noise of the true ``plant``."""
    pose = np.asarray(initial_pose, dtype=float)
    par = p.params[0]
    opt, drv = par["options"], par["drive"]
    w = np.zeros(6)
    w[2] = stage.mass.weight_N
    # the hover currents in numpy (physics.motor), so a warm start loads one numba function only
    ang = commutation_angles(stage, pose)
    ph = phase_currents_for_wrench(stage, w, pose)
    if opt["quantise_dac"]:
        ph = np.rint(ph * (1.0 / drv["dac_quantum"])) * drv["dac_quantum"]
    if opt["saturation"]:
        ph = np.clip(ph, -drv["max_current"], drv["max_current"])
    comm = R.record(R.COMMUTATION, angle=ang, cos=np.cos(ang), sin=np.sin(ang))
    line = np.zeros(int(opt["delay"]) + 1, R.SLOT)
    line["phase"] = ph
    line["comm"] = comm[0]
    state = R.record(R.STATE, x=np.concatenate([pose - par["plant"]["home"], np.zeros(6)]),
                     e_hist=np.zeros((6, 2)), u_hist=np.zeros((6, 2)), comm=comm, meas_prev=pose.copy(),
                     clipped=np.zeros(9, dtype=np.int64), step=0)
    rng = seed_state(seed)
    ar = stationary_start(plant or stage, np.random.default_rng(np.random.SeedSequence([int(seed), 1])))
    return LoopState(state=state, line=line, rng=rng, ar=ar)
