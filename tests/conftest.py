"""Shared fixtures: the shipped motors."""

import pytest

from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="session")
def paper_motor():
    return load_motor("paper-2.2kw")


@pytest.fixture(scope="session")
def loaded_motor():
    """The self-consistent 2.2 kW motor used for loaded work."""
    return load_motor("motulator-2.2kw")


from hypothesis import settings  # noqa: E402

# Reproducible property tests in CI and by default; `--hypothesis-profile=explore` searches anew.
settings.register_profile("default", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile("default")
