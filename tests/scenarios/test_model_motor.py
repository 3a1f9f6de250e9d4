"""A scenario file's model_motor: the controller's and the estimator's motor apart from the
plant's, the same run as simulate_drive(..., model_motor=...)."""

import copy
from pathlib import Path

import numpy as np
import pytest

from imekf.errors import ImekfError
from imekf.motor.motor_file import load_motor, preset_path
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import (
    load_scenario,
    scenario_from_mapping,
    scenario_input_files,
)
from imekf.simulation.drive import simulate_drive

SCENARIO = """
[scenario]
name = "model-motor"
motor = "motulator-2.2kw"
model_motor = "cold.toml"
duration = 0.6
steady_window = 0.1
[scenario.speed_reference]
times = [0.0, 0.4, 0.5]
values = [0.0, 0.0, 300.0]
"""


@pytest.fixture
def scenario_file(tmp_path: Path) -> Path:
    """A scenario whose drive knows a motor with 0.8 x the plant's rotor resistance, from a
    motor file beside it (a relative path)."""
    text = preset_path("motulator-2.2kw").read_text()
    cold = text.replace('name = "motulator-2.2kw"', 'name = "cold"').replace(
        "rotor_resistance = 2.1 ", "rotor_resistance = 1.68")
    assert cold.count("1.68") == 1
    (tmp_path / "cold.toml").write_text(cold)
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    return path


def test_the_file_runs_as_the_python_call(scenario_file):
    scenario = load_scenario(scenario_file)
    plant = load_motor("motulator-2.2kw")
    model = load_motor(scenario_file.parent / "cold.toml")
    assert scenario.plant_motor == plant and scenario.model == model
    assert model.rotor_resistance == 1.68 != plant.rotor_resistance
    from_file = run_scenario(scenario)
    from_python = simulate_drive(plant, scenario.drive, scenario.speed_reference,
                                 scenario.load_torque, scenario.duration, model_motor=model)
    for name in ("speed_rpm", "estimated_speed_rpm", "estimated_flux", "rotor_flux",
                 "stator_current", "torque_reference", "applied_voltage"):
        np.testing.assert_array_equal(getattr(from_file, name), getattr(from_python, name))
    # and the model motor counts: the plant's own motor as model runs otherwise
    same = simulate_drive(plant, scenario.drive, scenario.speed_reference,
                          scenario.load_torque, scenario.duration)
    assert not np.array_equal(same.estimated_speed_rpm, from_file.estimated_speed_rpm)
    assert scenario_input_files(scenario_file) == [scenario_file,
                                                   scenario_file.parent / "cold.toml"]


BASE = {"scenario": {"motor": "motulator-2.2kw", "duration": 1.0,
                     "speed_reference": {"times": [0.0], "values": [100.0]}}}


@pytest.mark.parametrize("value, words", [
    ("nope", "s.toml [scenario] model_motor: unknown motor 'nope'"),
    ("missing.toml", "s.toml [scenario] model_motor: "),
    (3, "s.toml [scenario]: key 'model_motor' must be a string"),
])
def test_a_bad_model_motor_names_the_file_and_key(tmp_path, value, words):
    document = copy.deepcopy(BASE)
    document["scenario"]["model_motor"] = value
    with pytest.raises(ImekfError) as info:
        scenario_from_mapping(document, "s.toml", tmp_path)
    assert str(info.value).startswith(words)
    assert "\n" not in str(info.value)
