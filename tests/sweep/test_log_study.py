"""Filter-only studies: the EKF over a log with the filter's motor detuned."""

import numpy as np
import pytest
from sim_data import loaded_steady_state_log

from imekf.io.tables import write_table
from imekf.sweep import load_study, sweep

STUDY = """
[study]
name = "log-rr"
description = "EKF over a logged steady state, Rr of the filter detuned"
log = "log.csv"
motor = "motulator-2.2kw"
metrics = ["speed_error_rms_rpm", "speed_error_mean_rpm", "final_speed_rpm"]

[axes]
"estimator.Rr" = [-20.0, 0.0, 20.0]
"ekf.measurement_noise" = [0.0025, 0.01]
"""


@pytest.fixture(scope="module")
def log_study(tmp_path_factory, loaded_motor):
    folder = tmp_path_factory.mktemp("log")
    voltage, current, states = loaded_steady_state_log(loaded_motor, 10.0, 0.6)
    n = len(voltage)
    write_table(folder / "log.csv", {
        "t": np.arange(n) * 1e-4, "u_alpha": voltage[:, 0], "u_beta": voltage[:, 1],
        "i_alpha": current[:, 0], "i_beta": current[:, 1],
        "speed_rpm": loaded_motor.rpm_from_electrical(states[:, 4])})
    (folder / "study.toml").write_text(STUDY)
    return folder / "study.toml"


def test_log_study_rows_and_the_detuning_shows(log_study):
    study = load_study(log_study)
    assert study.size == 6 and study.log is not None
    rows = sweep(study, workers=2).to_pylist()
    assert [r["status"] for r in rows] == ["ok"] * 6
    error = {(r["estimator.Rr"], r["ekf.measurement_noise"]): r["speed_error_mean_rpm"]
             for r in rows}
    for r_noise in (0.0025, 0.01):
        # a filter that believes Rr too high puts the slip too high: speed estimated low
        assert error[(20.0, r_noise)] < error[(0.0, r_noise)] < error[(-20.0, r_noise)]
        assert abs(error[(0.0, r_noise)]) < 5.0


def test_log_study_refuses_plant_and_drive_axes(log_study, tmp_path):
    text = log_study.read_text().replace('"ekf.measurement_noise"', '"plant.Rr"')
    (tmp_path / "study.toml").write_text(text)
    (tmp_path / "log.csv").write_bytes((log_study.parent / "log.csv").read_bytes())
    with pytest.raises(Exception, match="a log study has no plant"):
        load_study(tmp_path / "study.toml")
