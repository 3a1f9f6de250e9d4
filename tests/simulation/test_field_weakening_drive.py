"""The shipped field-weakening scenario: twice rated speed on 540 V, sensorless."""

import numpy as np
import pytest

from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("field-weakening")


def _steady(result, window=0.5):
    n = len(result.time)
    return slice(n - int(round(window / result.config.sample_period)), n)


def test_twice_rated_speed_with_its_power_sensorless(scenario):
    result = run_scenario(scenario)
    steady = _steady(result)
    speed = result.speed_rpm[steady]
    reference = result.speed_reference_rpm[steady]
    assert reference.mean() == pytest.approx(2876.0)
    assert abs(np.mean(speed - reference)) < 0.005 * 2876.0  # steady speed error < 0.5 %
    error = result.speed_error_rpm[steady]
    assert np.sqrt(np.mean(error**2)) < 0.005 * 2876.0  # the estimate too
    assert result.torque[steady].mean() == pytest.approx(7.3, rel=0.02)
    # the flux angle is never lost after magnetising
    active = result.time >= scenario.drive.controller.magnetizing_time
    assert np.degrees(np.abs(result.flux_angle_error[active])).max() < 3.0
    # the flux is weakened: below 60 % of its reference at twice rated speed
    assert result.flux_magnitude[steady].mean() < 0.6 * result.config.controller.flux_reference
    # and the voltage stays on the SVM circle
    assert np.hypot(*result.voltage_reference.T).max() <= result.config.voltage_limit * (1 + 1e-9)


def test_field_weakening_is_on_by_default_and_off_in_the_papers_drive():
    from imekf.simulation.drive import DriveConfig

    assert DriveConfig().controller.field_weakening is True
    assert DriveConfig().inverter.overmodulation is False
    paper = load_scenario("paper-startup").drive
    assert not (paper.controller.field_weakening or paper.inverter.overmodulation)


def test_the_default_drive_holds_rated_load_at_rated_speed():
    """`load-step`: rated load at rated speed on the nameplate's DC link; the true speed
    stays at its reference under the load (without field weakening the voltage runs out
    and it sags by about 100 rpm)."""
    loaded = load_scenario("load-step")
    for drive, sag in (({}, None), ({"controller": {"field_weakening": False}}, 50.0)):
        result = run_scenario(loaded.with_drive(**drive))
        under_load = (result.time > 2.0) & (result.time < 2.5)
        shortfall = np.max(result.speed_reference_rpm[under_load]
                           - result.speed_rpm[under_load])
        if sag is None:
            assert shortfall < 0.5  # measured 0.22 rpm (docs/drive.md)
        else:
            assert shortfall > sag


def test_without_field_weakening_the_speed_is_not_reached(scenario):
    result = run_scenario(scenario.with_drive(controller={"field_weakening": False}))
    steady = _steady(result)
    assert result.speed_rpm[steady].mean() < 0.6 * 2876.0


def test_overmodulation_lets_the_drive_keep_more_flux(scenario):
    linear = run_scenario(scenario)
    over = run_scenario(scenario.with_drive(inverter={"overmodulation": True}))
    steady = _steady(over)
    assert over.flux_magnitude[steady].mean() > 1.03 * linear.flux_magnitude[steady].mean()
    voltage = np.hypot(*over.voltage_reference.T)
    assert voltage.max() > 1.02 * over.config.voltage_limit  # beyond the linear range
    assert voltage.max() <= 2.0 * 540.0 / 3.0 * (1 + 1e-9)  # never beyond the hexagon
    reference = over.speed_reference_rpm[steady]
    assert abs(np.mean(over.speed_rpm[steady] - reference)) < 0.005 * 2876.0
    assert np.sqrt(np.mean(over.speed_error_rpm[steady] ** 2)) < 0.005 * 2876.0
