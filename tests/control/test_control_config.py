"""ControllerConfig and LimitsConfig: each setting validated, the message naming it in
[drive.controller] or [drive.limits]."""

import math
import re

import pytest

from imekf.control.config import (
    CURRENT_LIMIT_FACTOR,
    DEFAULT_BREAKDOWN_FACTOR,
    DEFAULT_CURRENT_BANDWIDTH,
    DEFAULT_MAGNETIZING_TIME,
    DEFAULT_SPEED_BANDWIDTH,
    DEFAULT_VOLTAGE_UTILISATION,
    ControllerConfig,
    LimitsConfig,
    default_field_weakening_gain,
)
from imekf.errors import ParameterError


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"current_bandwidth": -1.0}, "drive.controller.current_bandwidth must be positive"),
        ({"speed_bandwidth": math.inf}, "drive.controller.speed_bandwidth must be finite"),
        ({"speed_controller": "pid"}, "drive.controller.speed_controller must be one of ip, 2dof"),
        ({"acceleration_feedforward": 1},
         "drive.controller.acceleration_feedforward must be true or false"),
        ({"field_weakening": "yes"}, "drive.controller.field_weakening must be true or false"),
        ({"field_weakening_gain": 0.0}, "drive.controller.field_weakening_gain must be positive"),
        ({"voltage_utilisation": 1.5}, "drive.controller.voltage_utilisation must be in (0, 1], "
                                       "got 1.5"),
        ({"voltage_utilisation": 0.0}, "drive.controller.voltage_utilisation must be in (0, 1]"),
        ({"flux_reference": 0.0}, "drive.controller.flux_reference must be positive"),
        ({"flux_margin": 0.0}, "drive.controller.flux_margin must be positive"),
        ({"flux_ramp_time": -0.1}, "drive.controller.flux_ramp_time must be zero or positive"),
        ({"magnetizing_time": math.nan}, "drive.controller.magnetizing_time must be finite"),
        ({"magnetizing_time": 0.1}, "drive.controller.magnetizing_time (0.1 s) must not be "
                                    "shorter than flux_ramp_time (0.3 s)"),
        ({"flux_injection_amplitude": -0.5},
         "drive.controller.flux_injection_amplitude must be zero or positive"),
        ({"flux_injection_frequency": 0.0},
         "drive.controller.flux_injection_frequency must be positive"),
    ],
)
def test_invalid_controller_settings_name_the_field(changes, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        ControllerConfig(**changes)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"torque_limit": 0.0}, "drive.limits.torque_limit must be positive"),
        ({"current_limit": -2.0}, "drive.limits.current_limit must be positive"),
        ({"torque_limited": "no"}, "drive.limits.torque_limited must be true or false"),
        ({"breakdown_factor": 11.0}, "drive.limits.breakdown_factor must be in 0..10 (0: off)"),
        ({"breakdown_factor": -1.0}, "drive.limits.breakdown_factor must be in 0..10"),
        ({"overcurrent_trip": -1.0}, "drive.limits.overcurrent_trip must be zero or positive"),
        ({"overspeed_trip": "fast"}, "drive.limits.overspeed_trip must be a number"),
    ],
)
def test_invalid_limits_name_the_field(changes, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        LimitsConfig(**changes)


def test_defaults_and_their_sources(loaded_motor):
    controller, limits = ControllerConfig(), LimitsConfig()
    assert controller.current_bandwidth == DEFAULT_CURRENT_BANDWIDTH == 2 * math.pi * 200
    assert controller.speed_bandwidth is None  # DEFAULT_SPEED_BANDWIDTH when resolved
    assert DEFAULT_SPEED_BANDWIDTH == 2 * math.pi * 5
    assert controller.voltage_utilisation == DEFAULT_VOLTAGE_UTILISATION
    assert controller.magnetizing_time == DEFAULT_MAGNETIZING_TIME
    assert (controller.flux_reference, controller.field_weakening_gain) == (None, None)
    assert ControllerConfig(flux_ramp_time=0.3, magnetizing_time=0.0).magnetizing_time == 0.0
    assert limits.breakdown_factor == DEFAULT_BREAKDOWN_FACTOR and limits.torque_limited
    assert (limits.torque_limit, limits.current_limit) == (None, None)  # from the nameplate
    assert CURRENT_LIMIT_FACTOR == 1.5
    # motulator's k_fw on the 2.2 kW motor (docs/drive.md)
    assert default_field_weakening_gain(loaded_motor) == pytest.approx(30.3, abs=0.1)
