"""Settings of the fuzzers (language, stage files, streams): few examples in CI, many with
``HYPOTHESIS_PROFILE=long`` (tests/conftest.py registers the profiles).

    HYPOTHESIS_PROFILE=long .venv/bin/python -m pytest -q -p no:cacheprovider \\
        tests/test_lang_fuzz.py tests/test_stage_fuzz.py tests/test_stream_fuzz.py

runs LONG_EXAMPLES examples per fuzz test (FUZZ_EXAMPLES overrides it): 104,350 over the
nine tests, since the nested-repeats fuzzer exhausts its 350 cases (about 25 min on the
2-core VM, most of it loading and simulating stages).
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

LONG_EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", 13_000))
LONG = os.environ.get("HYPOTHESIS_PROFILE") == "long"
_QUIET = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                                    HealthCheck.filter_too_much, HealthCheck.data_too_large])


def fuzz(ci_examples: int) -> settings:
    """``ci_examples`` examples, or under the long profile the profile's LONG_EXAMPLES."""
    return settings(**_QUIET) if LONG else settings(max_examples=ci_examples, **_QUIET)
