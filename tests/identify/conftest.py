"""Fixtures of the identification tests (logs made once, tests/identify_data.py)."""

import pytest
from identify_data import designed_logs

from imekf.identify import runs
from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="session")
def motulator_logs():
    return designed_logs("motulator-2.2kw")


@pytest.fixture(scope="session")
def motulator_running():
    motor = load_motor("motulator-2.2kw")
    return runs.running_log(motor)
