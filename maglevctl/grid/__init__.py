"""Exposure-site grids for stepper recipes.

Pipeline: wafer + field -> :mod:`fields` (complete and partial fields, dies, the offset,
reachability: geometry only) -> :mod:`layout` (with :mod:`order`: raster, serpentine, fastest
under the compiler's move times) -> output (:mod:`formats` csv/json/prog, :mod:`g85` SEMI G85
XML, :mod:`plot` PNG).

The names below load their module on first use (PEP 562), so that importing
``maglevctl.grid.fields`` (as the language's ``wafer`` statement does) loads neither the
orders nor the planner behind them.
"""

import importlib

_LAZY = {"GridError": "geometry", "Wafer": "geometry", "Site": "fields", "WaferLayout": "layout", "plan_wafer": "layout"}

__all__ = ["GridError", "Site", "Wafer", "WaferLayout", "plan_wafer"]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"maglevctl.grid.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'maglevctl.grid' has no attribute {name!r}")
