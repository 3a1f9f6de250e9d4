"""The shipped saturation scenario: the saturation-aware EKF meets the issue's target
(steady speed-estimate error RMS within 3 rpm) where the constant-Lm EKF is biased."""

import numpy as np
import pytest

from imekf.control.foc import magnetizing_current
from imekf.metrics.drive import windows
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


@pytest.fixture(scope="module")
def runs():
    scenario = load_scenario("saturation")
    out = {}
    for estimator in ("ekf", "ekf-sat"):
        s = scenario.with_drive(estimator={"name": estimator})
        result = run_scenario(s)
        _, steady = windows(result, s.steady_window)
        out[estimator] = (result, result.speed_error_rpm[steady])
    return scenario, out


def test_runs_above_rated_flux(runs):
    scenario, out = runs
    result, _ = out["ekf-sat"]
    curve = scenario.motor.saturation
    psi = result.flux_magnitude[result.time > 1.0].mean()
    assert psi > 1.04 * 0.948
    assert curve.inductance(psi) < 0.9 * scenario.motor.magnetizing_inductance


def test_saturation_aware_ekf_within_3_rpm(runs):
    _, out = runs
    result, error = out["ekf-sat"]
    assert not result.diverged
    assert np.sqrt(np.mean(error**2)) < 3.0
    assert abs(error.mean()) < 1.0


def test_constant_lm_ekf_is_biased(runs):
    _, out = runs
    result, error = out["ekf"]
    assert not result.diverged
    assert error.mean() < -10.0  # measured -38 rpm (docs/compare.md)


def test_magnetizing_current_follows_the_curve():
    scenario = load_scenario("saturation")
    motor = scenario.motor
    params = motor.pack()
    for psi, dpsi in ((0.5, 0.0), (1.0, 0.0), (1.0, 3.0)):
        expected = psi / motor.saturation.inductance(psi) + dpsi / motor.rotor_resistance
        assert magnetizing_current(psi, dpsi, params) == pytest.approx(expected, rel=1e-12)
    linear = motor.with_changes(saturation=None).pack()
    assert magnetizing_current(1.0, 0.0, linear) == pytest.approx(
        1.0 / motor.magnetizing_inductance, rel=1e-12)
