"""Issue 12's first target on `magnetise-from-zero` (the peer's 2.80 / 6.78 rpm speed
error RMS / max and a flux angle error under 3 degrees, t >= 0.2 s)."""

from dataclasses import replace

import numpy as np
import pytest

from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.drive import DEFAULT_EKF


def errors(scenario):
    result = run_scenario(scenario)
    after = result.time >= 0.2
    e = result.speed_error_rpm[after]
    return (float(np.sqrt(np.mean(e**2))), float(np.abs(e).max()),
            float(np.degrees(np.abs(result.flux_angle_error[after])).max()))


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("magnetise-from-zero")


def test_the_shipped_scenario_meets_the_target(scenario):
    rms, worst, angle = errors(scenario)  # measured 2.08 / 4.01 rpm, 0.08 deg
    assert rms < 2.80 and worst < 6.78 and angle < 3.0


def test_with_the_defaults_the_ekf_with_mechanics_meets_it_and_the_paper_ekf_lags(scenario):
    defaults = replace(scenario, drive=replace(scenario.drive, ekf=DEFAULT_EKF))
    rms, worst, angle = errors(defaults.with_drive(estimator="ekf-load"))
    assert rms < 2.80 and worst < 6.78 and angle < 3.0  # measured 0.06 / 0.18 rpm
    # the paper's EKF with the defaults: the random-walk lag at low flux (docs/drive.md)
    rms, worst, _ = errors(defaults)
    assert worst > 6.78  # measured 20.2 / 33.7 rpm
