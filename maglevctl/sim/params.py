"""Pack a Stage into the flat arrays the kernel reads, and build the initial loop state.

Everything the loop needs per period is precomputed here once: allocation matrix and inverse,
sensor matrices and inverses, Clarke matrices, ZOH plant matrices, biquads, noise gains and
the ziggurat tables. See kernel.py for the index constants and the loop itself.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from maglevctl.physics.controllers import biquads
from maglevctl.physics.motor import (clarke_inverse_matrix, clarke_matrix, commutation_angles,
                                     phase_currents_for_wrench)
from maglevctl.physics.plant import expm_small, plant_stiffness, plant_zoh  # noqa: F401 - re-exported
from maglevctl.sim import kernel as K
from maglevctl.sim.noise import noise_model, seed_state, stationary_start, ziggurat_tables
from maglevctl.stage.description import Stage
from maglevctl.stage.geometry import (allocation_inverse, allocation_matrix, lateral_sensor_matrix,
                                      mass_matrix, motor_positions, vertical_sensor_matrix)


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
    sc: np.ndarray
    fl: np.ndarray
    bq: np.ndarray
    Tm: np.ndarray
    Tinv: np.ndarray
    Mm: np.ndarray
    mxy: np.ndarray
    latx: np.ndarray
    Sl: np.ndarray
    Sl_inv: np.ndarray
    Sv: np.ndarray
    Sv_inv: np.ndarray
    Cinv: np.ndarray
    Pcl: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    gn: np.ndarray
    ki: np.ndarray
    wi: np.ndarray
    fi: np.ndarray
    home: np.ndarray

    def args(self) -> tuple:
        """The kernel's parameter arguments (kernel.run)."""
        return (self.sc, self.fl, self.bq, self.Tm, self.Tinv, self.Mm, self.mxy, self.latx,
                self.Sl, self.Sl_inv, self.Sv, self.Sv_inv, self.Cinv, self.Pcl, self.Ad, self.Bd,
                self.home)

    def noise_args(self) -> tuple:
        """The noise generator's parameter arguments (noise.draw_block)."""
        sc = self.sc
        return (self.gn, sc[K.S_PHI1], sc[K.S_PHI2], sc[K.S_NOISESV], sc[K.S_NOISEB1], sc[K.S_NOISEB2],
                self.ki, self.wi, self.fi)


_LAT = (0, 1, 5)  # x, y, phi
_VERT = (2, 3, 4)  # z, theta, psi


def plant_structure(Ad: np.ndarray, Bd: np.ndarray) -> int:
    """kernel.PLANT_VBLOCK when (Ad, Bd) couple nothing but [z, theta, psi] (the gap-law spring:
    each lateral axis its own 2x2, exact zeros elsewhere), else kernel.PLANT_DENSE (e.g. the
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
        return K.PLANT_VBLOCK
    return K.PLANT_DENSE


def check_allocation_blocks(Tm: np.ndarray, Tinv: np.ndarray) -> None:
    """The kernel uses T and T^-1 as two 3x3 blocks: the lateral forces u[0:3] act on x, y,
    phi only and the vertical ones u[3:6] on z, theta, psi only (geometry.allocation_matrix
    builds T so); anything else is a geometry bug, not a stage to simulate."""
    lat, vert = list(_LAT), list(_VERT)
    if (np.any(Tm[np.ix_(vert, [0, 1, 2])] != 0.0) or np.any(Tm[np.ix_(lat, [3, 4, 5])] != 0.0)
            or np.any(Tinv[np.ix_([0, 1, 2], vert)] != 0.0) or np.any(Tinv[np.ix_([3, 4, 5], lat)] != 0.0)):
        raise ValueError("allocation matrix is not lateral/vertical block diagonal")


@functools.lru_cache(maxsize=32)
def pack(stage: Stage, mode: Mode, *, feedforward: bool, decimate: int, substeps: int = 1,
         error_summary: bool = True) -> KernelParams:
    """The kernel's parameters for ``stage`` in ``mode``. Cached per (frozen, hashable) stage
    and options: designing the six controllers and the ZOH plant takes ~4 ms, and ``run``
    builds a simulator twice (a one-sample warm-up, then the run). The arrays are shared
    between simulators and only ever read."""
    T = stage.sample_period_s
    se, co, fl_ = stage.sensors, stage.coils, stage.force_law
    nm = noise_model(stage)
    lim = stage.limits
    sc = np.zeros(K.N_SC)
    sc[K.S_T] = T
    sc[K.S_KF] = fl_.force_constant_NpA
    sc[K.S_GAMMA1] = fl_.gamma1_per_m
    sc[K.S_ZHOME] = stage.home.pose[2]
    sc[K.S_R] = co.resistance_ohm
    sc[K.S_DACQ] = stage.dac.quantum_A
    sc[K.S_IMAX] = co.max_current_A
    sc[K.S_ITRIP] = co.trip_current_A
    sc[K.S_LATRES] = se.interferometer_resolution_m
    sc[K.S_VERTRES] = se.vertical_resolution_m
    sc[K.S_VLO], sc[K.S_VHI] = se.vertical_range_m
    sc[K.S_XMIN], sc[K.S_XMAX] = lim.x.min, lim.x.max
    sc[K.S_YMIN], sc[K.S_YMAX] = lim.y.min, lim.y.max
    sc[K.S_PHI1], sc[K.S_PHI2] = nm.phi1, nm.phi2
    sc[K.S_NOISESV], sc[K.S_NOISEB1], sc[K.S_NOISEB2] = nm.sv, nm.b1, nm.b2
    sc[K.S_MG] = stage.mass.weight_N
    ideal = mode.ideal or mode.linear
    gap_law = fl_.gap_dependence and not mode.linear
    Ad, Bd, coupled = plant_zoh(stage, T / substeps, gap_law)
    plant = plant_structure(Ad, Bd) if coupled else K.PLANT_AXIS
    fl = np.zeros(K.N_FL, dtype=np.int64)
    fl[K.F_NOISE] = not ideal and bool(np.any(nm.sigma > 0))
    fl[K.F_QSENS] = not ideal and (se.interferometer_resolution_m > 0 or se.vertical_resolution_m > 0)
    fl[K.F_QDAC] = not ideal
    fl[K.F_GAPDEP] = gap_law
    fl[K.F_COMMERR] = not mode.linear
    fl[K.F_SAT] = not mode.linear
    fl[K.F_DELAY] = stage.controllers.computation_delay_samples
    fl[K.F_SUBSTEPS] = substeps
    fl[K.F_PLANT] = plant
    # a phase may sit clipped for trip_saturated_s; the next clipped period trips
    fl[K.F_TRIPSAT] = max(1, int(math.floor(co.trip_saturated_s / T + 1e-9)))
    fl[K.F_FF] = feedforward
    fl[K.F_DECIMATE] = decimate
    fl[K.F_ERRSUMM] = error_summary
    if fl[K.F_QSENS] and (se.interferometer_resolution_m <= 0 or se.vertical_resolution_m <= 0):
        raise ValueError("sensor resolutions must both be positive to quantise (or both zero)")
    ki, wi, fi = ziggurat_tables()
    Tm, Tinv = allocation_matrix(stage), allocation_inverse(stage)
    check_allocation_blocks(Tm, Tinv)
    params = KernelParams(
        sc=sc, fl=fl, bq=np.ascontiguousarray(biquads(stage)), Tm=Tm, Tinv=Tinv, Mm=mass_matrix(stage), mxy=motor_positions(stage),
        latx=np.array([m.lateral_axis == "x" for m in stage.motors]),
        Sl=lateral_sensor_matrix(stage), Sl_inv=np.linalg.inv(lateral_sensor_matrix(stage)),
        Sv=vertical_sensor_matrix(stage), Sv_inv=np.linalg.inv(vertical_sensor_matrix(stage)),
        Cinv=np.ascontiguousarray(clarke_inverse_matrix(co.transform)),
        Pcl=np.ascontiguousarray(clarke_matrix(co.transform)), Ad=Ad, Bd=Bd,
        gn=nm.sigma.copy(), ki=ki, wi=wi, fi=fi,
        home=np.array(stage.home.pose, dtype=float))
    _check_shapes(params)
    return params


KERNEL_SHAPES = {"bq": (6, 5), "Tm": (6, 6), "Tinv": (6, 6), "Mm": (6, 6), "mxy": (3, 2), "Sl": (3, 3),
                 "Sl_inv": (3, 3), "Sv": (3, 3), "Sv_inv": (3, 3), "Cinv": (3, 2), "Pcl": (2, 3),
                 "Ad": (12, 12), "Bd": (12, 6)}
"""The shapes kernel.run indexes its flat views of these by (it hard-codes the row widths)."""


def _check_shapes(p: KernelParams) -> None:
    for name, shape in KERNEL_SHAPES.items():
        a = getattr(p, name)
        if a.shape != shape or not a.flags.c_contiguous:
            raise ValueError(f"kernel parameter {name} must be C-contiguous {shape}, got {a.shape}")


@dataclass
class LoopState:
    """Everything the loop carries from one period (and one chunk) to the next."""

    xs: np.ndarray  # (12,) [q - home, q']
    ce: np.ndarray  # (6, 2) controller error history e[n-1], e[n-2]
    cu: np.ndarray  # (6, 2) controller output history
    dbuf: np.ndarray  # (D + 1, 18) delay ring: phases, angles, cos, sin
    cm: np.ndarray  # (3, 3) last commutation [angle, cos, sin] per motor
    satc: np.ndarray  # (9,) int64 consecutive clipped periods per phase
    rng: np.ndarray  # (4,) uint64 generator state
    ar: np.ndarray  # (6, 2) noise filter state (noise.py, direct form II transposed)
    step: np.ndarray  # (1,) int64 global sample index

    def args(self) -> tuple:
        """The loop state the kernel advances (kernel.run); rng and ar belong to the noise."""
        return (self.xs, self.ce, self.cu, self.dbuf, self.cm, self.satc, self.step)


def initial_state(stage: Stage, p: KernelParams, initial_pose: np.ndarray, seed: int) -> LoopState:
    """At rest at ``initial_pose`` with the controllers at zero and the delay line holding
    the hover currents (gravity bias only) commutated there, as if hovering before t = 0."""
    pose = np.asarray(initial_pose, dtype=float)
    xs = np.zeros(12)
    xs[:6] = pose - p.home
    D = int(p.fl[K.F_DELAY])
    dbuf = np.zeros((D + 1, K.DB_W))
    w = np.zeros(6)
    w[2] = stage.mass.weight_N
    # hover currents in numpy (motor.py), so a warm start loads one cached numba function only
    slot = np.zeros(K.DB_W)
    ang = commutation_angles(stage, pose)
    slot[K.DB_A:K.DB_A + 3] = ang
    slot[K.DB_C:K.DB_C + 3] = np.cos(ang)
    slot[K.DB_S:K.DB_S + 3] = np.sin(ang)
    ph = phase_currents_for_wrench(stage, w, pose)
    if p.fl[K.F_QDAC]:
        ph = np.rint(ph * (1.0 / p.sc[K.S_DACQ])) * p.sc[K.S_DACQ]
    if p.fl[K.F_SAT]:
        ph = np.clip(ph, -p.sc[K.S_IMAX], p.sc[K.S_IMAX])
    slot[K.DB_PH:K.DB_PH + 9] = ph
    dbuf[:] = slot
    cm = np.column_stack([slot[K.DB_A:K.DB_A + 3], slot[K.DB_C:K.DB_C + 3], slot[K.DB_S:K.DB_S + 3]])
    rng = seed_state(seed)
    ar = stationary_start(noise_model(stage), np.random.default_rng(np.random.SeedSequence([int(seed), 1])))
    return LoopState(xs=xs, ce=np.zeros((6, 2)), cu=np.zeros((6, 2)), dbuf=dbuf, cm=np.ascontiguousarray(cm),
                     satc=np.zeros(9, dtype=np.int64), rng=rng, ar=ar, step=np.zeros(1, dtype=np.int64))
