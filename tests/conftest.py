import os

import pytest
from hypothesis import settings

from maglevctl.stage import load_stage

# CI runs the same examples every time (a failure there is then reproducible); local runs
# explore new ones and keep failures in .hypothesis/.
settings.register_profile("ci", derandomize=True, database=None)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(scope="session")
def stage():
    """The built-in paper stage."""
    return load_stage()
