import pytest
from tune_data import drive_log_columns, write_drive_log

from imekf.motor.motor_file import load_motor
from imekf.tune import LogSource


@pytest.fixture(scope="session")
def drive_columns():
    return drive_log_columns()


@pytest.fixture(scope="session")
def log_file(tmp_path_factory, drive_columns):
    path = tmp_path_factory.mktemp("tune-log") / "drive.csv"
    write_drive_log(path, drive_columns)
    return path


@pytest.fixture(scope="session")
def log_source(drive_columns):
    c = drive_columns
    import numpy as np

    return LogSource(load_motor("motulator-2.2kw"), np.column_stack([c["u_alpha"], c["u_beta"]]),
                     np.column_stack([c["i_alpha"], c["i_beta"]]), c["speed_rpm"], 1e-4)
