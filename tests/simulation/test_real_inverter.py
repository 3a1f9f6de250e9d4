"""What a drive does about its inverter and sensors: dead-time compensation, the
reconstructed voltage for the estimator, current offsets calibrated at power-up."""

import math

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.inverter.config import InverterConfig
from imekf.metrics.compare import cell_metrics
from imekf.scenarios.batch import run_scenarios
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.drive import DriveConfig, calibrated_offsets
from imekf.simulation.drive_config import SensingConfig


def test_the_calibration_measures_the_offsets(loaded_motor):
    config = DriveConfig(sensing=SensingConfig(adc_offset=(0.02, -0.015), current_noise=0.03,
                                               offset_calibration_samples=1000)).resolve(loaded_motor)
    measured = calibrated_offsets(config)
    lsb = 2 * config.sensing.adc_full_scale / 2**config.sensing.adc_bits
    bound = 4 * 0.03 / math.sqrt(1000) + lsb / 2
    np.testing.assert_allclose(measured, (0.02, -0.015), atol=bound)
    assert calibrated_offsets(config.with_changes(sensing={"offset_calibration_samples": 0})) == (
        0.0, 0.0)


def test_compensation_needs_the_switched_inverter_with_single_update():
    with pytest.raises(ParameterError, match="dead_time_compensation needs"):
        DriveConfig(inverter=InverterConfig(dead_time_compensation=True))
    with pytest.raises(ParameterError, match="dead_time_compensation needs"):
        DriveConfig(inverter=InverterConfig(dead_time_compensation=True, model="switched",
                                            pwm_update="double"))
    DriveConfig(inverter=InverterConfig(dead_time_compensation=True, model="switched"))


def test_realism_compensated_meets_the_targets():
    """Steady speed-estimate error RMS: ekf <= 3 rpm, ekf-load <= 2 rpm (realism without
    these: 16.6 and 5.5 rpm); the MRAS, which runs away in realism, holds."""
    scenario = load_scenario("realism-compensated")
    estimators = ("ekf", "ekf-load", "mras")
    results = run_scenarios([scenario.with_drive(estimator={"name": e}) for e in estimators])
    rows = {e: cell_metrics(scenario, e, r) for e, r in zip(estimators, results, strict=True)}
    assert rows["ekf"]["speed_error_rms_rpm_steady"] <= 3.0
    assert rows["ekf-load"]["speed_error_rms_rpm_steady"] <= 2.0
    assert rows["mras"]["verdict"] == "ok"
    assert all(not r.runaway for r in results)
