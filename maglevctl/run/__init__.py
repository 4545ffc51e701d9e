"""Execute setpoint streams on the simulated stage and report per statement, site and motor.

    result = execute(stage, setpoints, seed=0)      # chunked, bounded memory
    to_json(result) / to_text(result)               # the report
"""

from maglevctl.run.report import to_json
from maglevctl.run.text import to_text
from maglevctl.run.result import RunResult
from maglevctl.run.runner import DEFAULT_SETTLE_M, execute

__all__ = ["DEFAULT_SETTLE_M", "RunResult", "execute", "to_json", "to_text"]
