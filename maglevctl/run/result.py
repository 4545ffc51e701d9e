"""What a run gives (``run.runner.execute``): typed, frozen value objects.

Units are SI throughout: errors in m (x, y, z) or rad (theta, psi, phi), tuples of six in
AXES order; powers in W, currents in A, times in s. ``as_dict()`` gives the JSON form of the
report (run/report.py), so the names there and here are the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Six = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class ErrorStats:
    """Tracking error (true pose minus setpoint) and coil power over ``n`` samples."""

    n: int
    rms: Six
    max: Six
    mean_W: float
    peak_W: float

    @classmethod
    def of(cls, summary: dict) -> "ErrorStats":
        """From run.accumulate.GroupStats.summary."""
        return cls(int(summary["n"]), tuple(float(v) for v in summary["rms"]), tuple(float(v) for v in summary["max"]),
                   float(summary["mean_W"]), float(summary["peak_W"]))


@dataclass(frozen=True)
class MotorPower:
    mean_W: float | None
    peak_W: float | None
    rms_phase_A: float | None


@dataclass(frozen=True)
class Power:
    """Coil power over the run: Σ i²R of the nine applied phase currents per period. The
    measured figures are None for a run that stopped before its first sample."""

    mean_W: float | None
    peak_W: float | None
    energy_J: float | None
    w_per_n: float | None  # mean power per newton of levitated weight
    peak_phase_A: float | None
    rms_phase_A: float | None  # in the most loaded phase
    max_phase_A: float  # the amplifiers' limit
    nominal_phase_A: float
    dac_saturations: int
    current_saturations: int
    per_motor: dict[str, MotorPower]

    def as_dict(self) -> dict:
        return {"mean_W": self.mean_W, "peak_W": self.peak_W, "energy_J": self.energy_J, "w_per_n": self.w_per_n,
                "peak_phase_A": self.peak_phase_A, "rms_phase_A": self.rms_phase_A, "max_phase_A": self.max_phase_A,
                "nominal_phase_A": self.nominal_phase_A, "dac_saturations": self.dac_saturations,
                "current_saturations": self.current_saturations,
                "per_motor": {m: {"mean_W": v.mean_W, "peak_W": v.peak_W, "rms_phase_A": v.rms_phase_A}
                              for m, v in self.per_motor.items()}}

    def without_samples(self) -> "Power":
        """The figures of a run that stopped before its first sample: null, the limits kept."""
        none = MotorPower(None, None, None)
        return Power(None, None, None, None, None, None, self.max_phase_A, self.nominal_phase_A, self.dac_saturations,
                     self.current_saturations, {m: none for m in self.per_motor})


@dataclass(frozen=True)
class FaultReport:
    """A fault that stopped the run: its time, kind, axis or motor, value, limit, source line
    (-1: none)."""

    t_s: float
    what: str
    axis: str | None
    motor: str | None
    value: float
    limit: float
    line: int

    def as_dict(self) -> dict:
        return {"t_s": self.t_s, "what": self.what, "axis": self.axis, "motor": self.motor, "value": self.value,
                "limit": self.limit, "line": self.line}


@dataclass(frozen=True)
class Standstill:
    """The longest stretch at rest: err (n, 6) its measured error (the last 2^15 samples),
    from t0_s, of ``n`` samples in all, at source ``line``; true_err (n, 6) the true error of
    the same samples (the platen's own motion, which the sensors read with their noise)."""

    t0_s: float
    n: int
    err: np.ndarray
    line: int
    true_err: np.ndarray | None = None


@dataclass(frozen=True)
class Zoom:
    """Full-rate setpoint and true (x, y) (m, (m, 2)) around the largest planar error
    ``emax`` (m) at run sample ``sample``, row ``k`` of the arrays."""

    emax: float
    sample: int
    k: int
    ref: np.ndarray
    true: np.ndarray


@dataclass(frozen=True)
class RunResult:
    """Everything a report needs; arrays are decimated traces, figures are exact reductions.

    n_samples: the plan's samples; n_run: the periods run (the plan plus the waits for
    in-position, fewer when a fault stopped it). by_statement: statement index -> its
    ErrorStats (its approach move apart, in by_approach; -1 the end-of-program hold);
    by_iteration: (statement, iteration) -> ErrorStats. sites: run.sites.SiteResult in run
    order. trace: decimated series (t, ref, true, err, meas_err, power, line; the planned vel, stmt,
    site and approach flag) for plots;
    series: the --save time series, when asked for.
    """

    n_samples: int
    n_run: int
    period_s: float
    seed: int
    ideal: bool
    feedforward: bool
    settle_window_m: float
    overall: ErrorStats | None
    by_statement: dict
    by_iteration: dict
    by_approach: dict
    sites: tuple
    power: Power
    faults: tuple[FaultReport, ...]
    trace: dict
    standstill: Standstill | None
    statements: tuple = ()
    series: dict | None = None
    zoom: Zoom | None = None
    plan_error: np.ndarray | None = None  # (n_samples, 6) setpoint minus measured pose per plan sample, when asked
    feedforward_mode: str | None = None  # None, "ma" or "full"
    commutation: str = "measured"
    plant: str | None = None  # the plant file's source, when the plant differs from the stage
    extra: dict = field(default_factory=dict)
    excursions: tuple = ()  # sim.excursions.Excursion: the true pose past the soft range (and its noise margin)

    @property
    def exposure(self):
        """run.exposure.ExposureSummary of the sites (None without sites)."""
        from maglevctl.run.exposure import summarise

        return summarise(self.sites, self.period_s)

    @property
    def ok(self) -> bool:
        """No fault, no excursion past the soft range, and every site that asks for an exposure
        exposed in spec."""
        ex = self.exposure
        return not self.faults and not self.excursions and (ex is None or ex.ok)
