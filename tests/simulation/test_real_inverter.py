"""What a drive does about its inverter and sensors: dead-time compensation, the
reconstructed voltage for the estimator, current offsets calibrated at power-up."""

import math

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.inverter.config import (
    REAL_INVERTER,
    REAL_INVERTER_MODEL,
    TYPICAL_THRESHOLD_VOLTAGE,
    InverterConfig,
)
from imekf.metrics.compare import cell_metrics
from imekf.scenarios.batch import run_scenarios
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.drive import DriveConfig, calibrated_offsets, simulate_drive
from imekf.simulation.drive_config import SensingConfig
from imekf.simulation.profiles import Profile


def test_the_calibration_measures_the_offsets(loaded_motor):
    config = DriveConfig(sensing=SensingConfig(adc_offset=(0.02, -0.015), current_noise=0.03,
                                               offset_calibration_samples=1000)).resolve(loaded_motor)
    measured = calibrated_offsets(config)
    lsb = 2 * config.sensing.adc_full_scale / 2**config.sensing.adc_bits
    bound = 4 * 0.03 / math.sqrt(1000) + lsb / 2
    np.testing.assert_allclose(measured, (0.02, -0.015), atol=bound)
    assert calibrated_offsets(config.with_changes(sensing={"offset_calibration_samples": 0})) == (
        0.0, 0.0)


def test_compensation_needs_an_inverter_with_errors_and_single_update():
    with pytest.raises(ParameterError, match="dead_time_compensation needs"):
        DriveConfig(inverter=InverterConfig(dead_time_compensation=True))
    with pytest.raises(ParameterError, match="dead_time_compensation needs"):
        DriveConfig(inverter=InverterConfig(dead_time_compensation=True, model="switched",
                                            pwm_update="double"))
    with pytest.raises(ParameterError, match="compensation_dead_time .* must be shorter"):
        DriveConfig(inverter=InverterConfig(compensation_dead_time=1e-4, model="switched",
                                            dead_time_compensation=True))
    with pytest.raises(ParameterError, match="compensation_dead_time .* must be shorter"):
        DriveConfig(inverter=InverterConfig(compensation_dead_time=1e-4),
                    sensing=SensingConfig(estimator_voltage="reconstructed"))
    DriveConfig(inverter=InverterConfig(compensation_dead_time=1e-4))  # a model not used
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


TRUTH, MODEL = REAL_INVERTER, REAL_INVERTER_MODEL


def _voltage_error(motor, **inverter):
    """Mean |applied - commanded| over the last 50 ms of a sensored start to 600 rpm, V
    (the command computed at t_k-1 is applied over [t_k, t_k+1)), and the run."""
    config = DriveConfig(inverter=InverterConfig(**inverter),
                         sensing=SensingConfig(sensorless=False))
    result = simulate_drive(motor, config, Profile((0.0, 0.4, 0.7), (0.0, 0.0, 600.0)), 0.0,
                            0.8)
    error = result.applied_voltage[1:] - result.voltage_reference[:-1]
    late = result.time[1:] > 0.75
    return float(np.mean(np.hypot(*error[late].T))), result


def test_the_averaged_plant_with_errors_runs_like_the_switched(loaded_motor):
    """The same inverter errors as each period's average: the same drive within 0.5 rpm
    and 2 V (the switched plant's current ripple and edge timing apart), and an error of
    the size of the six-step pattern of the pole errors, 4/3 (u_dc T_d / T + u_th)."""
    switched, s_run = _voltage_error(loaded_motor, model="switched", **TRUTH)
    averaged, a_run = _voltage_error(loaded_motor, model="averaged-errors", **TRUTH)
    assert np.max(np.abs(s_run.speed_rpm - a_run.speed_rpm)) < 0.5
    assert np.max(np.abs(s_run.applied_voltage - a_run.applied_voltage)) < 2.0
    u_dc = s_run.config.inverter.dc_link_voltage
    scale = 4.0 / 3.0 * (u_dc * 2e-6 / 1e-4 + TYPICAL_THRESHOLD_VOLTAGE)
    for error in (switched, averaged):
        assert 0.8 * scale < error < 1.2 * scale


def test_the_compensation_uses_the_drives_model_not_the_truth(loaded_motor):
    """A model equal to the truth removes the error (to 2 % of it); the default model
    (hard dead time with a linear zone, no device drops) leaves about the drops; a model
    of 2 us on a 1 us inverter over-compensates by 4/3 u_dc (1 us) / T."""
    uncompensated, _ = _voltage_error(loaded_motor, model="switched", **TRUTH)
    for model in ("switched", "averaged-errors"):
        exact, _ = _voltage_error(loaded_motor, model=model, dead_time_compensation=True,
                                  **TRUTH, **MODEL)
        assert exact < 0.02 * uncompensated
    default, _ = _voltage_error(loaded_motor, model="switched", dead_time_compensation=True,
                                **TRUTH)
    assert 4.0 / 3.0 * 0.5 * TYPICAL_THRESHOLD_VOLTAGE < default < 0.2 * uncompensated
    over, run = _voltage_error(loaded_motor, model="switched", dead_time=1e-6,
                               dead_time_compensation=True)
    expected = 4.0 / 3.0 * run.config.inverter.dc_link_voltage * 1e-6 / 1e-4
    assert over == pytest.approx(expected, rel=0.2)
