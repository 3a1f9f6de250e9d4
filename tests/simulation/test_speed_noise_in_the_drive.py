"""The speed process noise that follows the commanded acceleration, in the closed loop:
a run whose reference never ramps is the constant-Q run bit for bit; a ramp raises the
speed entry of P while it lasts and the paper's experiment keeps its constant Q."""

import numpy as np

from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.drive_config import DEFAULT_EKF, EstimatorConfig
from imekf.simulation.profiles import Profile

MOTOR = load_motor("motulator-2.2kw")


def run(speed, follows, duration=0.9):
    config = DriveConfig(estimator=EstimatorConfig(ekf=DEFAULT_EKF.with_changes(
        speed_noise_follows_acceleration=follows, ramp_lag_budget_rpm=0.5)))
    load = Profile.steps(0.0, [(0.6, 7.0)])
    return simulate_drive(MOTOR, config, speed, load, duration)


def test_without_a_ramp_the_run_is_the_constant_q_run_bit_for_bit():
    speed = Profile.steps(0.0, [(0.5, 300.0)])  # a step: no commanded acceleration
    on, off = run(speed, True), run(speed, False)
    assert np.array_equal(on.estimated_electrical_speed, off.estimated_electrical_speed)
    assert np.array_equal(on.covariance_diagonal, off.covariance_diagonal)
    assert np.array_equal(on.stator_current, off.stator_current)


def test_a_ramp_raises_the_speed_covariance_while_it_lasts():
    speed = Profile.ramp(0.4, 0.8, 0.0, 600.0)
    on, off = run(speed, True), run(speed, False)
    before = on.time < 0.4  # magnetising: no commanded acceleration
    assert np.array_equal(on.covariance_diagonal[before], off.covariance_diagonal[before])
    ramp = (on.time > 0.5) & (on.time < 0.8)
    assert np.all(on.covariance_diagonal[ramp, 4] > 1.5 * off.covariance_diagonal[ramp, 4])
    lag_on = -np.mean(on.speed_error_rpm[ramp])
    lag_off = -np.mean(off.speed_error_rpm[ramp])
    assert lag_on < 0.5 * lag_off


def test_the_paper_experiment_keeps_its_constant_q():
    assert not load_scenario("paper-startup").drive.estimator.ekf.speed_noise_follows_acceleration
