"""What a simulation run hands back: the recorded samples, summaries over every sample, faults."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from maglevctl.stage.description import AXES, MOTORS

FAULT_KINDS = ("travel", "vertical_range", "overcurrent", "numeric")


@dataclass(frozen=True, slots=True)
class Fault:
    """Why a run stopped.

    t_s, sample: time (s) and global sample index of the step that could not be taken.
    what: "travel" (true or measured x/y beyond sensors.x_range_m / y_range_m, the hard range), "vertical_range" (a vertical
    sensor reading outside sensors.vertical_range_m), "overcurrent" (a phase demand beyond
    coils.trip_current_A, or a phase held in saturation longer than coils.trip_saturated_s:
    then value is the demand and limit coils.max_current_A), "numeric" (a non-finite state).
    axis: AXES name or None; motor: "A"|"B"|"C" or None (for vertical_range the sensor at
    that motor); value, limit in SI units (m, rad, A).
    """

    t_s: float
    sample: int
    what: str
    axis: str | None
    motor: str | None
    value: float
    limit: float

    def message(self) -> str:
        where = " ".join(p for p in (f"axis {self.axis}" if self.axis else "",
                                     f"motor {self.motor}" if self.motor else "") if p)
        return (f"{self.what} fault at t = {self.t_s:.4f} s (sample {self.sample})"
                f"{': ' + where if where else ''}: value {self.value:.6g} beyond limit {self.limit:.6g}")


@dataclass(frozen=True, slots=True)
class Summary:
    """Statistics over *every* sample of a run (not only the recorded ones).

    err_* are measured - ref, true_err_* true - ref, per axis (m or rad; None when the
    simulator was built with error_summary=False); power in W;
    phase_peak_A (9,) the largest |applied phase current|; phase_sum_sq_A2 (9,) the sum of
    i^2 per phase, added sample by sample; motor_power_peak_W (3,) the peak power per motor.
    """

    n: int
    err_max: np.ndarray | None
    err_rms: np.ndarray | None
    true_err_max: np.ndarray | None
    true_err_rms: np.ndarray | None
    power_mean_W: float
    power_peak_W: float
    phase_peak_A: np.ndarray
    phase_sum_sq_A2: np.ndarray
    motor_power_peak_W: np.ndarray


@dataclass(frozen=True, slots=True)
class SimResult:
    """A run's record. Arrays hold every ``decimate``-th sample, truncated at a fault.

    t (N,) s; measured, true (N, 6) poses (m, rad, AXES order); control (N, 6) the modal
    wrench command as computed at that sample (N, N*m; gravity compensation and feedforward
    included, before the computation delay); phase_currents (N, 9) A as applied to the coils
    during that period (after DAC and saturation, after the delay), ordered A_a..C_c;
    power (N,) W total coil power sum(i^2 R); motor_power (N, 3) W per motor.
    n_steps: control periods simulated (< len(ref) when a fault stopped the run).
    dac_saturations: periods in which any phase was clipped to +-coils.max_current_A;
    current_saturations: clipped phase-periods (each of the 9 phases counted).
    """

    t: np.ndarray
    measured: np.ndarray
    true: np.ndarray
    control: np.ndarray
    phase_currents: np.ndarray
    power: np.ndarray
    motor_power: np.ndarray
    dac_saturations: int
    current_saturations: int
    faults: list[Fault]
    n_steps: int
    decimate: int
    summary: Summary
    seed: int | None = None
    mode: str = "full"
    meta: dict = field(default_factory=dict)

    @property
    def fault(self) -> Fault | None:
        return self.faults[0] if self.faults else None

    @property
    def ok(self) -> bool:
        return not self.faults

    def axis(self, name: str) -> int:
        return AXES.index(name)

    @staticmethod
    def motor_index(name: str) -> int:
        return MOTORS.index(name)
