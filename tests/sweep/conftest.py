"""Fixtures of the sweep tests."""

from pathlib import Path

import pytest
from study_data import write_study


@pytest.fixture()
def tiny_study(tmp_path) -> Path:
    """A 12-run study file (3 x 2 grid x 2 draws) of 0.6 s runs."""
    return write_study(tmp_path)
