import os
from pathlib import Path

import pytest
from hypothesis import settings

from maglevctl.stage import load_stage

from fuzzing import LONG_EXAMPLES

# CI runs the same examples every time (a failure there is then reproducible); local runs
# explore new ones and keep failures in .hypothesis/. HYPOTHESIS_PROFILE=long is the deep
# fuzzing run: LONG_EXAMPLES per fuzz test (tests/fuzzing.py), over 100,000 across the
# language, stage-file and stream fuzzers.
# No deadline in CI: hypothesis's per-example deadline is a timing assertion, and a loaded CI
# machine trips it (a 201 ms example against the 200 ms default, once).
settings.register_profile("ci", derandomize=True, database=None, deadline=None)
settings.register_profile("long", max_examples=LONG_EXAMPLES, deadline=None, database=None)
_profile = os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else None)
if _profile:
    settings.load_profile(_profile)

# Tests that start `python -m maglevctl` or a script in a scratch folder must run this
# checkout's package, not whichever one is installed (an editable install of another
# checkout, say): its root goes first on every child's path.
_ROOT = str(Path(__file__).resolve().parent.parent)
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [_ROOT, os.environ.get("PYTHONPATH")]))


@pytest.fixture(scope="session")
def stage():
    """The built-in paper stage."""
    return load_stage()
