"""The stage description (frozen, from TOML) and the geometry derived from it."""

from maglevctl.stage.description import AXES, MOTORS, Stage, StageError, load_stage, to_toml

__all__ = ["AXES", "MOTORS", "Stage", "StageError", "load_stage", "to_toml"]
