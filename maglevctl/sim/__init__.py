"""Closed-loop simulation of the stage at 5 kHz (numba kernel), with faults, noise, chunking.

    from maglevctl.sim import simulate, Simulator, SimResult, Fault

The kernel (numba) is imported on first use of simulate/Simulator, so importing Fault or
SimResult stays cheap.
"""

from __future__ import annotations

from maglevctl.sim.result import Fault, SimResult, Summary

__all__ = ["simulate", "Simulator", "SimResult", "Fault", "Summary", "SimulatorHalted"]


def __getattr__(name):
    if name in ("simulate", "Simulator", "SimulatorHalted"):
        from maglevctl.sim import loop

        return getattr(loop, name)
    raise AttributeError(f"module 'maglevctl.sim' has no attribute {name!r}")
