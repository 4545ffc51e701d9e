"""Exposure-site grids for stepper recipes.

Pipeline: wafer + field -> :mod:`fields` (complete and partial fields, dies, the offset,
reachability: geometry only) -> :mod:`layout` (with :mod:`order`: raster, serpentine, fastest
under the compiler's move times) -> output (:mod:`formats` csv/json/prog, :mod:`g85` SEMI G85
XML, :mod:`plot` PNG).

The names below load their module on first use (PEP 562), so that importing
``maglevctl.grid.fields`` (as the language's ``wafer`` statement does) loads neither the
orders nor the planner behind them.
"""

__all__ = ["GridError", "Site", "Wafer", "WaferLayout", "plan_wafer"]


def __getattr__(name: str):
    if name in ("GridError", "Wafer"):
        from maglevctl.grid import geometry

        return getattr(geometry, name)
    if name == "Site":
        from maglevctl.grid import fields

        return fields.Site
    if name in ("WaferLayout", "plan_wafer"):
        from maglevctl.grid import layout

        return getattr(layout, name)
    raise AttributeError(f"module 'maglevctl.grid' has no attribute {name!r}")
