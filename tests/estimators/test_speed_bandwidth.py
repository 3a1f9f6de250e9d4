"""The bandwidth of the EKF's speed estimate, eta |psi_r| sqrt(q_w / q_i), against the
lag measured behind a speed ramp in the closed loop."""

import math
from dataclasses import replace

import numpy as np
import pytest

from imekf.estimators.ekf import EkfConfig, speed_bandwidth
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


def test_bandwidth_formula_and_no_sample_period_in_it():
    motor = load_motor("paper-2.2kw")
    ls, lr, lm = motor.stator_inductance, motor.rotor_inductance, motor.magnetizing_inductance
    eta = lm / ((1.0 - lm**2 / (ls * lr)) * ls * lr)  # written out, not from motor/model.py
    config = EkfConfig(process_noise_current_density=4.0, process_noise_speed_density=2500.0)
    assert speed_bandwidth(motor, 0.8, config) == pytest.approx(eta * 0.8 * 25.0, rel=1e-12)
    assert speed_bandwidth(motor, -0.8, config) == speed_bandwidth(motor, 0.8, config)
    for period in (100e-6, 200e-6):
        assert speed_bandwidth(motor, 0.8, config.with_changes(sample_period=period)) == (
            speed_bandwidth(motor, 0.8, config))


@pytest.fixture(scope="module")
def paper_ramp():
    """The paper's experiment up to the end of its 1500 rpm/s ramp (0.4 to 1.4 s)."""
    return load_scenario("paper-startup").shortened(1.4)


@pytest.mark.parametrize("q_i, q_w", [(4.0, 2500.0), (4.0, 1e4), (1.0, 2500.0)])
def test_the_ramp_lag_is_the_acceleration_over_the_bandwidth(paper_ramp, q_i, q_w):
    ekf = paper_ramp.drive.estimator.ekf.with_changes(process_noise_current_density=q_i,
                                            process_noise_speed_density=q_w)
    scenario = replace(paper_ramp, drive=paper_ramp.drive.with_changes(estimator={"ekf": ekf}))
    result = run_scenario(scenario)
    motor = scenario.motor
    ramp = (result.time > 0.9) & (result.time < 1.35)  # the lag settled, the ramp on
    lag_rpm = -np.mean(result.speed_error_rpm[ramp])
    accel = (np.polyfit(result.time[ramp], result.speed_rpm[ramp], 1)[0]
             * 2 * math.pi / 60 * motor.pole_pairs)  # electrical rad/s^2
    bandwidth = speed_bandwidth(motor, float(np.mean(result.flux_magnitude[ramp])), ekf)
    predicted_rpm = accel / bandwidth * 60 / (2 * math.pi * motor.pole_pairs)
    assert lag_rpm == pytest.approx(predicted_rpm, rel=0.2)  # measured 16 / 9.0 / 9.2 rpm
