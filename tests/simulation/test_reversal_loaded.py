"""The reversal target: through zero speed under rated load, sensorless,
with the defaults, without divergence and without losing the flux angle."""

import numpy as np
import pytest

from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


@pytest.fixture(scope="module")
def run():
    scenario = load_scenario("reversal-loaded")
    return scenario, run_scenario(scenario, raise_on_divergence=False)


def test_the_scenario_is_a_rated_load_reversal_through_zero_frequency(run):
    scenario, result = run
    drive = scenario.drive
    assert drive.sensing.sensorless and drive.estimator.name == "ekf"
    assert scenario.load_torque(3.0) == pytest.approx(scenario.motor.rated_torque)
    assert scenario.speed_reference(1.8) == 1000.0 and scenario.speed_reference(5.8) == -1000.0
    # the true rotor flux (the stator frequency) stands still and turns back under load
    reversal = (result.time >= 1.8) & (result.time <= 5.8)
    angle = np.unwrap(result.flux_angle[reversal])
    omega_s = np.gradient(angle, result.time[reversal])  # electrical rad/s
    stopped = np.nonzero(np.diff(np.sign(omega_s)) != 0)[0]
    assert len(stopped) >= 1
    t0 = result.time[reversal][stopped[0]]
    k = np.searchsorted(result.time, t0)
    # there the rotor turns backwards at the slip speed (about -60 rpm), motor at rated load
    assert -120.0 < result.speed_rpm[k] < -20.0
    assert scenario.load_torque(t0) == pytest.approx(scenario.motor.rated_torque)


def test_no_divergence_and_the_flux_angle_is_kept(run):
    _, result = run
    assert not result.diverged and result.verdict == "ok"
    reversal = result.time >= 1.8
    # measured 0.16 deg and 6.7 rpm (docs/drive.md, "Reversal under load")
    assert np.degrees(np.abs(result.flux_angle_error[reversal])).max() < 1.0
    assert np.abs(result.speed_error_rpm[reversal]).max() < 15.0
    end = result.time >= result.time[-1] - 0.5
    assert abs(np.mean(result.speed_rpm[end]) + 1000.0) < 1.0
