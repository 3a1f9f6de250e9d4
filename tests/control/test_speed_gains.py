"""The speed PI by its gains (speed_kp, speed_ki) besides the bandwidth form."""

import copy
import re

import numpy as np
import pytest

from imekf.control.config import DEFAULT_SPEED_BANDWIDTH, ControllerConfig
from imekf.errors import ImekfError, ParameterError
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import scenario_from_mapping
from imekf.simulation.drive import DriveConfig

BANDWIDTH = 20.0  # rad/s

DOCUMENT = {"scenario": {"motor": "motulator-2.2kw", "duration": 0.7, "steady_window": 0.1,
                         "speed_reference": {"times": [0.0, 0.4, 0.5],
                                             "values": [0.0, 0.0, 400.0]},
                         "load_torque": {"times": [0.0, 0.6, 0.6], "values": [0.0, 0.0, 5.0]}}}


def _scenario(controller: dict):
    document = copy.deepcopy(DOCUMENT)
    document["drive"] = {"controller": controller}
    return scenario_from_mapping(document, "s.toml")


@pytest.mark.parametrize("form", ["ip", "2dof"])
def test_the_bandwidth_forms_gains_give_the_same_run(loaded_motor, form):
    """k_p = 2 alpha_s J and k_i = alpha_s^2 J, written out here, run bit for bit as
    alpha_s (in the 2DOF form the reference gain alpha_s J = k_p / 2 too)."""
    J = loaded_motor.inertia
    by_bandwidth = run_scenario(_scenario({"speed_bandwidth": BANDWIDTH,
                                           "speed_controller": form}))
    by_gains = run_scenario(_scenario({"speed_kp": 2.0 * BANDWIDTH * J,
                                       "speed_ki": BANDWIDTH * BANDWIDTH * J,
                                       "speed_controller": form}))
    for name in ("speed_rpm", "estimated_speed_rpm", "torque_reference", "stator_current"):
        np.testing.assert_array_equal(getattr(by_gains, name), getattr(by_bandwidth, name))
    other = run_scenario(_scenario({"speed_kp": 3.0 * BANDWIDTH * J,
                                    "speed_ki": BANDWIDTH * BANDWIDTH * J,
                                    "speed_controller": form}))
    assert not np.array_equal(other.torque_reference, by_bandwidth.torque_reference)


def test_the_default_bandwidth_is_filled_in_unless_the_gains_are_given(loaded_motor):
    assert ControllerConfig().speed_bandwidth is None
    resolved = DriveConfig().resolve(loaded_motor).controller
    assert resolved.speed_bandwidth == DEFAULT_SPEED_BANDWIDTH == 2 * np.pi * 5
    gains = DriveConfig(controller=ControllerConfig(speed_kp=1.0, speed_ki=2.0))
    assert gains.resolve(loaded_motor).controller.speed_bandwidth is None


@pytest.mark.parametrize("changes, message", [
    ({"speed_bandwidth": 20.0, "speed_kp": 1.0, "speed_ki": 2.0},
     "drive.controller: give speed_bandwidth or speed_kp and speed_ki, not both"),
    ({"speed_kp": 1.0}, "drive.controller.speed_kp and speed_ki are given together"),
    ({"speed_ki": 1.0}, "drive.controller.speed_kp and speed_ki are given together"),
    ({"speed_kp": -1.0, "speed_ki": 2.0}, "drive.controller.speed_kp must be positive"),
    ({"speed_kp": 1.0, "speed_ki": float("nan")}, "drive.controller.speed_ki must be finite"),
])
def test_bad_gains_name_the_keys(changes, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        ControllerConfig(**changes)


def test_both_forms_in_a_scenario_file_name_the_file_the_table_and_both_keys():
    with pytest.raises(ImekfError) as info:
        _scenario({"speed_bandwidth": 20.0, "speed_kp": 1.0, "speed_ki": 2.0})
    assert str(info.value) == ("s.toml [drive.controller]: drive.controller: give "
                               "speed_bandwidth or speed_kp and speed_ki, not both (two "
                               "settings of the same speed PI)")
    with pytest.raises(ImekfError, match=re.escape("s.toml [drive.controller]: unknown key "
                                                   "'speed_k'")):
        _scenario({"speed_k": 1.0})
