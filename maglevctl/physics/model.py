"""The stage's physics, derived once: one frozen value that ``physics``, ``check`` and ``sim`` read.

``Model.of(stage)`` computes every matrix the loop and its analysis need from the stage
description, in one place, so the simulator, the linear prediction of ``check`` and the
loop analysis cannot drift apart. Its arrays are read-only; axis order is AXES
(x, y, z, theta, psi, phi), motor order A, B, C; units are SI (N, N*m, m, rad, kg).

A second Model built from another stage file is how a controller's *nominal* model and the
*true* plant can differ: ``sim.params.pack`` takes what the controller believes from one
model and what the simulator integrates from the other (issue 10's ``--plant``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglevctl.physics import controllers
from maglevctl.physics.hover import gap_stiffness
from maglevctl.physics.motor import clarke_inverse_matrix, clarke_matrix
from maglevctl.physics.plant import discretise
from maglevctl.stage.description import AXES, Stage
from maglevctl.stage.geometry import (allocation_inverse, allocation_matrix, lateral_sensor_matrix, mass_matrix,
                                      motor_positions, stiffness_vector, vertical_sensor_matrix)


@dataclass(frozen=True, eq=False)
class Model:
    """What the stage implies, derived by ``Model.of``. Shapes and units:

    mass (6, 6): M, diag(m, m, m) and the inertia tensor J (kg, kg*m^2).
    springs (6, 6): the measured springs (eqs. 10, 20), diagonal (N/m, N*m/rad).
    gap_springs (3, 3): the gap law's stiffness at hover for [z, theta, psi]
        (physics.hover.gap_stiffness).
    allocation (6, 6): T, modal wrench w = T u for motor forces u (stage.allocation);
        allocation_inv (6, 6): T^-1.
    motor_xy (3, 2): motor force centres [x, y] in the platen frame (m); lateral_x (3,)
        bool: the motor pushes along x (else y).
    lateral_sensors (3, 3): S_l, interferometer readings [x_i, y_1, y_2] = S_l [x, y, phi];
        vertical_sensors (3, 3): S_v, readings [z_1, z_2, z_3] = S_v [z, theta, psi];
        lateral_sensors_inv, vertical_sensors_inv: their inverses (the measured pose).
    clarke (2, 3): [i_alpha, i_beta] = clarke @ phase currents; clarke_inv (3, 2) the other
        way (coils.transform).
    controllers: the six discrete lead-lags as the loop runs them (AXES order);
        biquads (6, 5): their rows [b0, b1, b2, a1, a2].
    """

    stage: Stage
    period_s: float
    mass: np.ndarray
    springs: np.ndarray
    gap_springs: np.ndarray
    allocation: np.ndarray
    allocation_inv: np.ndarray
    motor_xy: np.ndarray
    lateral_x: np.ndarray
    lateral_sensors: np.ndarray
    lateral_sensors_inv: np.ndarray
    vertical_sensors: np.ndarray
    vertical_sensors_inv: np.ndarray
    clarke: np.ndarray
    clarke_inv: np.ndarray
    controllers: tuple[controllers.DiscreteLeadLag, ...]
    biquads: np.ndarray

    @classmethod
    def of(cls, stage: Stage) -> Model:
        ctrl = tuple(controllers.discrete(stage, a) for a in AXES)
        Sl, Sv = lateral_sensor_matrix(stage), vertical_sensor_matrix(stage)
        arrays = dict(
            mass=mass_matrix(stage), springs=np.diag(stiffness_vector(stage)), gap_springs=gap_stiffness(stage),
            allocation=allocation_matrix(stage), allocation_inv=allocation_inverse(stage),
            motor_xy=motor_positions(stage), lateral_x=np.array([m.lateral_axis == "x" for m in stage.motors]),
            lateral_sensors=Sl, lateral_sensors_inv=np.linalg.inv(Sl),
            vertical_sensors=Sv, vertical_sensors_inv=np.linalg.inv(Sv),
            clarke=clarke_matrix(stage.coils.transform), clarke_inv=clarke_inverse_matrix(stage.coils.transform),
            biquads=np.array([c.biquad() for c in ctrl]))
        for a in arrays.values():
            a.setflags(write=False)
        return cls(stage=stage, period_s=stage.sample_period_s, controllers=ctrl, **arrays)

    def stiffness(self, gap_law: bool) -> np.ndarray:
        """(6, 6) the plant's spring about home.

        The paper's springs (eq. 10) are the *measured* total stiffness in z, theta, psi. Eq. 19
        derives that spring from the gap law e^(-gamma1 dgap), which the simulator applies in
        the force itself when ``gap_law`` is on; its hover stiffness (``gap_springs``, gamma1 M g
        = 7146 N/m in z, three times the measured 2382 N/m) is then taken out of the plant's
        spring, so the linearised stiffness at hover is exactly the measured one and the spring
        is not counted twice. The remainder is a (negative) residual spring.
        """
        K = self.springs.copy()
        if gap_law:
            K[2:5, 2:5] -= self.gap_springs
        return K

    def zoh(self, dt: float, gap_law: bool = False) -> tuple[np.ndarray, np.ndarray, bool]:
        """(Ad (12, 12), Bd (12, 6), coupled): the exact ZOH of M q'' + K q = f over dt for the
        state [q - home, q'], K = ``stiffness(gap_law)`` (plant.discretise)."""
        return discretise(self.mass, self.stiffness(gap_law), dt)
