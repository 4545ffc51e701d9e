"""The figures the paper prints, and the figures derived from it by hand, that the model report sits beside.

These are citations, not model inputs: nothing in the model reads them. Every model figure
is computed from the Stage at run time (the report's ``build``). Paper: Kim & Hu, "Controller
design and implementation of six-degree-of-freedom magnetically levitated positioning system
with high precision"; the derived figures (``MD_*``, ``md_*``) and their reasoning:
docs/model.md, "Readings of the paper".
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class LoopRef:
    """The paper's design figures for one loop (§4) and the derived figures of docs/model.md §Controllers."""

    phase_margin_deg: float
    crossover_hz: float
    dominant: tuple[float, float] | None  # upper pole (re, im) rad/s, None if not printed
    source: str
    md_phase_margin_deg: float
    md_crossover_hz: float
    md_dominant: tuple[float, float] | None


LOOPS: dict[str, LoopRef] = {
    "x": LoopRef(58.0, 21.0, None, "paper §4.2", 57.6, 22.8, None),
    "y": LoopRef(58.0, 21.0, None, "paper §4.2", 57.6, 22.8, None),
    "z": LoopRef(50.0, 55.0, (-289.0, 192.0), "paper §4.1 (eq. 21)", 48.5, 60.0, (-289.3, 192.1)),
    "theta": LoopRef(50.0, 35.0, (-185.0, 130.0), "paper §4.1 (eq. 23)", 47.5, 37.5, (-150.0, 128.0)),
    "psi": LoopRef(50.0, 36.0, (-185.0, 130.0), "paper §4.1", 47.6, 38.7, None),
    "phi": LoopRef(63.0, 38.0, None, "paper §4.2", 62.6, 37.8, None),
}

# [paper §2.2] "The force constant value ... is 20.3695 N/A"; current quantum 1.1348/2^12 A;
# "the force quantization level is ... 5.6433e-3 N".
FORCE_CONSTANT_NPA = 20.3695
CURRENT_QUANTUM_A = 1.1348 / 2**12
FORCE_QUANTUM_N = 5.6433e-3
# [paper §3.1] weight 57.98 N; [paper Table 1] nominal phase current 0.56 A;
# [paper eq. 18] 9 x 6.0964 W = 54.8675 W and 0.946 W/N.
WEIGHT_N = 57.98
PHASE_CURRENT_A = 0.56
POWER_W = 54.8675
W_PER_N = 0.946
# [paper eq. 20] magnetic spring "obtained by experiment".
KZ_NPM = 2382.0
# [paper §4.1, Fig. 7] resonance peak of the z loop at 3.18 Hz.
Z_RESONANCE_HZ = 3.18

# [docs/model.md §Geometry, §Power] hover allocation and power-invariant hover figures with K_f = 20.3695.
MD_HOVER_FORCE_N = {"A": 19.74, "B": 18.12, "C": 20.12}
MD_PHASE_RMS_A = {"A": 0.560, "B": 0.514, "C": 0.570}
MD_POWER_W = 52.6
MD_W_PER_N = 0.907

# [paper §5.2, Figs. 8-9] "the rise time is less than 3 ms, the settling time is around
# 100 ms without any steady state error, and the overshoot is about 20 per cent".
STEP_RISE_MAX_S = 3e-3
STEP_OVERSHOOT_PCT = 20.0
STEP_SETTLING_S = 0.1
STEP_SSE_M = 0.0
# [docs/model.md §Controllers] linear z loop: rise 2.6-2.9 ms, overshoot about 30 %, 2 % settling about 17 ms.
MD_Z_STEP = {"rise_s": (2.6e-3, 2.9e-3), "overshoot_pct": 30.0, "settling_s": 17e-3}
