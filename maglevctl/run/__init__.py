"""Execute setpoint streams on the simulated stage and report per statement, site and motor.

    result = execute(stage, setpoints, seed=0)      # chunked, bounded memory
    to_json(result) / to_text(result)               # the report

The names load on first use: ``check`` takes the site tracker (run/sites.py) from here
without the runner and the simulator it imports (numba).
"""

__all__ = ["DEFAULT_SETTLE_M", "RunResult", "execute", "to_json", "to_text"]

_HOME = {"to_json": "maglevctl.run.report", "to_text": "maglevctl.run.text", "RunResult": "maglevctl.run.result",
         "DEFAULT_SETTLE_M": "maglevctl.run.runner", "execute": "maglevctl.run.runner"}


def __getattr__(name):
    if name in _HOME:
        import importlib

        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module 'maglevctl.run' has no attribute {name!r}")
