import pytest

from maglevctl.stage import load_stage


@pytest.fixture(scope="session")
def stage():
    """The built-in paper stage."""
    return load_stage()
