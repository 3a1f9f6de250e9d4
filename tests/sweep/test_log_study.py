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


def test_log_rows_are_the_filter_run_by_hand(log_study):
    """Each row: the EKF over the log with the filter's R_r detuned by its percent and the
    row's R, scored here on the log after its first 10 % (estimated minus measured)."""
    from imekf.estimators.ekf import run_ekf
    from imekf.io.tables import read_table
    from imekf.motor.motor_file import load_motor

    study = load_study(log_study)
    rows = sweep(study, workers=1).to_pylist()
    log = read_table(log_study.parent / "log.csv")
    voltage = np.column_stack((log["u_alpha"], log["u_beta"]))
    current = np.column_stack((log["i_alpha"], log["i_beta"]))
    motor = load_motor("motulator-2.2kw")
    for row in (rows[0], rows[5]):
        filter_motor = motor.with_changes(
            rotor_resistance=motor.rotor_resistance * (1 + row["estimator.Rr"] / 100))
        config = study.log.ekf.with_changes(measurement_noise=row["ekf.measurement_noise"])
        result = run_ekf(filter_motor, voltage, current, config)
        start = int(np.ceil(0.1 * len(voltage)))
        error = result.speed_rpm[start:] - log["speed_rpm"][start:]
        assert row["speed_error_rms_rpm"] == pytest.approx(np.sqrt(np.mean(error**2)),
                                                           rel=1e-9)
        assert row["speed_error_mean_rpm"] == pytest.approx(np.mean(error), rel=1e-9)
        assert row["final_speed_rpm"] == pytest.approx(result.speed_rpm[-1], rel=1e-12)
        assert row["status"] == "ok" and row["message"] == ""


def test_log_rows_that_fail_diverge_or_are_refused(log_study):
    """A filter off by more than the tolerance fails (its metrics kept); inputs the motor
    cannot take are an error row with NaN metrics and the reason."""
    from dataclasses import replace

    from imekf.sweep.runs import ChunkTask, run_chunk

    study = load_study(log_study)
    metrics = ("speed_error_rms_rpm", "speed_error_max_rpm", "speed_error_mean_rpm",
               "final_speed_rpm")
    runs = ({"run": 0, "draw": 0, "estimator.Rr": 20.0},
            {"run": 1, "draw": 0, "estimator.Ls": -50.0})
    rows, seconds = run_chunk(ChunkTask(None, study.log, metrics, 1e-3, runs))
    assert seconds > 0 and [r["run"] for r in rows] == [0, 1]
    failed, refused = rows
    assert failed["status"] == "failed" and "speed estimate off by" in failed["message"]
    assert abs(failed["speed_error_mean_rpm"]) > 1e-3
    assert all(np.isfinite(failed[m]) for m in metrics)
    assert refused["status"] == "error" and "magnetizing_inductance" in refused["message"]
    assert all(np.isnan(refused[m]) for m in metrics)
    # a log without a measured speed: the final speed only, the errors NaN
    blind = replace(study.log, measured_speed_rpm=None)
    (row,), _ = run_chunk(ChunkTask(None, blind, metrics, 1e-3, runs[:1]))
    assert row["status"] == "ok" and np.isfinite(row["final_speed_rpm"])
    assert all(np.isnan(row[m]) for m in metrics[:3])


def test_a_diverging_filter_is_a_diverged_row(log_study):
    from imekf.sweep.runs import ChunkTask, run_chunk

    study = load_study(log_study)
    metrics = ("speed_error_rms_rpm", "final_speed_rpm")
    values = {"run": 0, "draw": 0, "ekf.process_noise_speed_density": 1e300}
    (row,), _ = run_chunk(ChunkTask(None, study.log, metrics, 1e3, (values,)))
    assert row["status"] == "diverged" and row["message"]
    assert all(np.isnan(row[m]) for m in metrics)
