"""The truth an extra state is compared with in a simulation (metrics.extra_states)."""

import numpy as np
import pytest

from imekf.estimators.registry import MAGNETIZING_INDUCTANCE, STATOR_RESISTANCE
from imekf.metrics.extra_states import truth_trace
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


@pytest.fixture(scope="module")
def saturated_run():
    scenario = load_scenario("saturation").shortened(0.6).with_estimator("ekf-lm")
    return scenario, run_scenario(scenario)


def test_magnetizing_inductance_of_a_saturating_plant_is_its_curve_at_the_true_flux(
        saturated_run):
    scenario, result = saturated_run
    plant = scenario.plant_motor
    truth = truth_trace(MAGNETIZING_INDUCTANCE, result, plant)
    curve = plant.saturation
    by_hand = curve.unsaturated_inductance / (
        1.0 + (curve.flux_coefficient * result.flux_magnitude) ** curve.exponent)
    np.testing.assert_allclose(truth, by_hand, rtol=1e-12)
    assert truth.max() > 1.2 * truth.min()  # it follows the flux as it builds
    assert truth[-1] == pytest.approx(0.190, abs=0.001)  # the scenario's L_M (compare.md)


def test_a_constant_parameter_is_its_value_on_every_row(saturated_run):
    scenario, result = saturated_run
    unsaturated = scenario.plant_motor.with_changes(saturation=None)
    for extra, value in ((MAGNETIZING_INDUCTANCE, unsaturated.magnetizing_inductance),
                         (STATOR_RESISTANCE, unsaturated.stator_resistance)):
        truth = truth_trace(extra, result, unsaturated)
        assert truth.shape == result.time.shape and np.all(truth == value)
    assert truth_trace(MAGNETIZING_INDUCTANCE, result, None) is None
