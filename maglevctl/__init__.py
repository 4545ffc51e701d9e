"""maglevctl: motion programming and closed-loop simulation for a 6-DOF maglev positioner.

    from maglevctl import run_program      # compile, check and run a program (api.py)
"""

__version__ = "0.1.0"

__all__ = ["run_program", "ProgramRun", "Program"]


def __getattr__(name):
    # the entry point loads the pipeline and the simulator: only when asked for, so that
    # `import maglevctl.units` stays cheap
    if name in __all__:
        from maglevctl import api

        return getattr(api, name)
    raise AttributeError(f"module 'maglevctl' has no attribute {name!r}")
