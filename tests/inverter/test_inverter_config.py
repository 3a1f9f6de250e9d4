"""InverterConfig: each setting validated, the message naming it in [drive.inverter]."""

import math
import re

import pytest

from imekf.errors import ParameterError
from imekf.inverter.config import (
    DEFAULT_COMPENSATION_SIGN_CURRENT,
    DEFAULT_DEAD_TIME,
    DEFAULT_ON_RESISTANCE,
    DEFAULT_SIGN_CURRENT,
    DEFAULT_THRESHOLD_VOLTAGE,
    MAX_DC_LINK_VOLTAGE,
    InverterConfig,
)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"dc_link_voltage": -540.0}, "drive.inverter.dc_link_voltage must be positive"),
        ({"dc_link_voltage": 2 * MAX_DC_LINK_VOLTAGE}, "drive.inverter.dc_link_voltage = "
                                                       "200000.0 is beyond reason"),
        ({"model": "ideal"}, "drive.inverter.model must be one of averaged, switched, "
                             "averaged-errors"),
        ({"dead_time": -1e-6}, "drive.inverter.dead_time must be zero or positive"),
        ({"dead_time": True}, "drive.inverter.dead_time must be a number"),
        ({"pwm_update": "triple"}, "drive.inverter.pwm_update must be one of single, double"),
        ({"carrier_frequency": 0.0}, "drive.inverter.carrier_frequency must be positive"),
        ({"overmodulation": 1}, "drive.inverter.overmodulation must be true or false"),
        ({"dead_time_compensation": "on"},
         "drive.inverter.dead_time_compensation must be true or false"),
        ({"sign_current": -0.1}, "drive.inverter.sign_current must be zero or positive"),
        ({"threshold_voltage": -1.0}, "drive.inverter.threshold_voltage must be zero or "
                                      "positive"),
        ({"on_resistance": math.nan}, "drive.inverter.on_resistance must be finite"),
        ({"compensation_dead_time": -1e-6}, "drive.inverter.compensation_dead_time must be "
                                            "zero or positive"),
        ({"compensation_sign": "atan"},
         "drive.inverter.compensation_sign must be one of linear, smooth"),
        ({"compensation_sign_current": -0.1}, "drive.inverter.compensation_sign_current must"),
        ({"compensation_threshold_voltage": "1"},
         "drive.inverter.compensation_threshold_voltage must be a number"),
        ({"compensation_on_resistance": -0.1}, "drive.inverter.compensation_on_resistance"),
        ({"dead_time_compensation": True},
         'drive.inverter.dead_time_compensation needs model = "switched" or '
         '"averaged-errors" and pwm_update = "single", got \'averaged\' and \'single\''),
        ({"dead_time_compensation": True, "model": "switched", "pwm_update": "double"},
         "got 'switched' and 'double'"),
    ],
)
def test_invalid_settings_name_the_field(changes, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        InverterConfig(**changes)


def test_defaults_and_their_sources():
    config = InverterConfig()
    assert config.dc_link_voltage is None  # from the nameplate (DriveConfig.resolve)
    assert (config.model, config.pwm_update) == ("averaged", "single")
    assert config.dead_time == DEFAULT_DEAD_TIME == 2e-6
    assert config.compensation_sign_current == DEFAULT_COMPENSATION_SIGN_CURRENT == 0.1
    assert config.compensation_sign == "linear"
    # the simulated inverter is ideal beyond its dead time unless asked: the hard sign
    assert (config.sign_current, config.threshold_voltage, config.on_resistance) == (
        DEFAULT_SIGN_CURRENT, DEFAULT_THRESHOLD_VOLTAGE, DEFAULT_ON_RESISTANCE) == (0, 0, 0)
    # the drive's model of its inverter is a setting of its own, with the same dead time
    assert config.compensation_dead_time == DEFAULT_DEAD_TIME
    assert (config.compensation_threshold_voltage, config.compensation_on_resistance) == (0, 0)
    assert not (config.overmodulation or config.dead_time_compensation)
    assert config.samples_per_carrier == 1
    assert InverterConfig(pwm_update="double").samples_per_carrier == 2
    assert InverterConfig(model="switched", dead_time_compensation=True).dead_time_compensation
    assert InverterConfig(model="averaged-errors",
                          dead_time_compensation=True).dead_time_compensation
    assert math.isclose(InverterConfig(dc_link_voltage=540).dc_link_voltage, 540.0)
