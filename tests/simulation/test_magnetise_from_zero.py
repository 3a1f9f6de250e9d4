"""The target on `magnetise-from-zero` (the peer's 2.80 / 6.78 rpm speed
error RMS / max and a flux angle error under 3 degrees, t >= 0.2 s), met with the
drive's defaults: the speed process noise follows the commanded acceleration."""

from dataclasses import replace

import numpy as np
import pytest

from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.drive_config import DEFAULT_EKF


def errors(scenario):
    result = run_scenario(scenario)
    after = result.time >= 0.2
    e = result.speed_error_rpm[after]
    return (float(np.sqrt(np.mean(e**2))), float(np.abs(e).max()),
            float(np.degrees(np.abs(result.flux_angle_error[after])).max()))


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("magnetise-from-zero")


def test_the_shipped_scenario_meets_the_target_with_the_defaults(scenario):
    assert scenario.drive.estimator.ekf == DEFAULT_EKF  # no [ekf] table of its own
    assert DEFAULT_EKF.speed_noise_follows_acceleration
    rms, worst, angle = errors(scenario)  # measured 2.21 / 5.05 rpm, 0.09 deg
    assert rms < 2.80 and worst < 6.78 and angle < 3.0


def test_with_a_constant_q_the_paper_ekf_lags_and_the_ekf_with_mechanics_does_not(scenario):
    rms, worst, angle = errors(scenario.with_drive(estimator={"name": "ekf-load"}))
    assert rms < 2.80 and worst < 6.78 and angle < 3.0  # measured 0.07 / 0.21 rpm
    # the paper's EKF with the rule off: the random-walk lag at low flux (docs/drive.md)
    constant = replace(scenario,
                       drive=scenario.drive.with_changes(estimator={"ekf": DEFAULT_EKF.with_changes(
        speed_noise_follows_acceleration=False)}))
    rms, worst, _ = errors(constant)
    assert worst > 6.78  # measured 22.3 / 40.4 rpm
