"""Scenario files: the shipped ones load, errors name the key."""

import pytest

from imekf.errors import ImekfError
from imekf.scenarios.scenario_file import library_names, load_scenario, scenario_from_mapping


@pytest.mark.parametrize("name", library_names())
def test_shipped_scenarios_load(name):
    scenario = load_scenario(name)
    assert scenario.name == name and scenario.description
    assert scenario.duration > scenario.steady_window > 0


def test_plant_scaling_changes_only_the_plant():
    scenario = load_scenario("hot-motor")
    assert scenario.plant_motor.rotor_resistance == pytest.approx(
        1.5 * scenario.motor.rotor_resistance)
    assert scenario.plant_motor.stator_resistance == pytest.approx(
        1.3 * scenario.motor.stator_resistance)


BASE = {"scenario": {"motor": "motulator-2.2kw", "duration": 1.0,
                     "speed_reference": {"times": [0.0], "values": [100.0]}}}


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: d["scenario"].update(motor="nope"), "unknown motor 'nope'"),
        (lambda d: d["scenario"].update(duraton=1.0), "unknown key 'duraton'"),
        (lambda d: d["scenario"].pop("duration"), "missing key 'duration'"),
        (lambda d: d["scenario"]["speed_reference"].update(times=[1.0, 0.5], values=[0, 1]),
         "strictly increasing"),
        (lambda d: d["scenario"].update(plant_scaling={"rotor_resistanse": 1.5}),
         "did you mean 'rotor_resistance'"),
        (lambda d: d.update(drive={"inverter": "magic"}), "drive.inverter"),
        (lambda d: d.update(ekf={"discretization": "rk4"}), "ekf.discretization"),
        (lambda d: d.update(estimator={"mras_kp": -1.0}), "estimator.mras_kp"),
        (lambda d: d.update(drive={"estimator": "kalman"}), "drive.estimator must be one of"),
        (lambda d: d["scenario"].update(load_torque={"times": [0], "values": [1],
                                                     "unit": "kg"}), "unit must be"),
    ],
)
def test_errors_name_the_problem(change, words):
    import copy

    document = copy.deepcopy(BASE)
    change(document)
    with pytest.raises(ImekfError, match=words.replace("(", r"\(").replace(")", r"\)")):
        scenario_from_mapping(document, "s.toml")


def test_a_drive_sample_period_carries_the_ekf_with_it():
    """[drive] sample_period alone sets the EKF's too; a contradicting [ekf] one is named."""
    document = {**BASE, "drive": {"sample_period": 2e-4}, "ekf": {"process_noise_speed": 0.3}}
    scenario = scenario_from_mapping(document, "s.toml")
    assert scenario.drive.sample_period == 2e-4
    assert scenario.drive.resolve(scenario.motor).ekf.sample_period == 2e-4
    document["ekf"] = {"sample_period": 1e-4}
    with pytest.raises(ImekfError, match="contradicts"):
        scenario_from_mapping(document, "s.toml")
