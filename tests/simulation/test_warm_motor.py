"""The warm motor in closed loop: online R_s and sensorless R_r with the flux injection."""

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.metrics.compare import cell_metrics
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.drive import DriveConfig


@pytest.mark.parametrize("changes, words", [
    ({"controller.flux_injection_amplitude": -0.5}, "drive.controller.flux_injection_amplitude"),
    ({"controller.flux_injection_frequency": 0.0}, "drive.controller.flux_injection_frequency"),
    ({"controller.flux_injection_frequency": 6000.0}, "below half the sample rate"),
    ({"controller.flux_injection_amplitude": 6.0, "limits.current_limit": 10.0},
     "half the current limit"),
])
def test_bad_injection_settings_are_named(changes, words):
    with pytest.raises(ParameterError, match=words):
        DriveConfig().with_settings(changes)


def test_injection_is_off_by_default():
    assert DriveConfig().controller.flux_injection_amplitude == 0.0
    assert load_scenario("hot-motor").drive.controller.flux_injection_amplitude == 0.0


def test_hot_motor_with_injection_finds_both_resistances_sensorless():
    """The issue's target: hot-motor (plant R_r +50 %, R_s +30 %), sensorless, with the
    warm-motor estimates on: speed error 5 rpm or less, R_s and R_r within 5 %."""
    scenario = load_scenario("hot-motor-estimated").with_drive(estimator={"name": "ekf-rs-rr"})
    assert scenario.drive.controller.flux_injection_amplitude > 0
    result = run_scenario(scenario)
    steady = result.time > scenario.duration - scenario.steady_window
    error = result.speed_error_rpm[steady]
    assert np.sqrt(np.mean(error**2)) < 5.0
    plant = scenario.plant_motor
    assert result.estimated_extras[steady, 0].mean() == pytest.approx(plant.stator_resistance,
                                                                  rel=0.05)
    rr_error = abs(result.estimated_extras[steady, 1].mean() / plant.rotor_resistance - 1)
    assert rr_error < 0.05
    row = cell_metrics(scenario, "ekf-rs-rr", result)  # the compare table shows both
    assert row["verdict"] == "ok"
    assert row["extra_error"].startswith("R_s 4.81") and "; R_r 3.1" in row["extra_error"]
    # the same drive without the injection does not hold R_r: after the transients of
    # the start it drifts along the unobservable line (measured: +6 % at the end)
    plain = run_scenario(load_scenario("hot-motor").with_drive(estimator={"name": "ekf-rs-rr"}))
    plain_error = abs(plain.estimated_extras[steady, 1].mean() / plant.rotor_resistance - 1)
    assert plain_error > 5 * rr_error
