"""Exposure-site grids for stepper recipes.

Pipeline: wafer + field -> :mod:`layout` (complete fields, offset search, reachability) ->
:mod:`order` (raster, serpentine, fastest under the compiler's move times) -> output
(:mod:`formats` csv/json/prog, :mod:`g85` SEMI G85 XML, :mod:`plot` PNG).
"""

from maglevctl.grid.layout import GridError, Site, Wafer, WaferLayout, plan_wafer

__all__ = ["GridError", "Site", "Wafer", "WaferLayout", "plan_wafer"]
