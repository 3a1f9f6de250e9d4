import math

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.motor.parameters import LM, POLE_PAIRS, RS, MotorParameters, RatedValues

RATED = RatedValues(power=2200, voltage=400, current=5, speed=1438, frequency=50)
GOOD = dict(
    name="m",
    stator_resistance=3.7,
    rotor_resistance=2.1,
    stator_inductance=0.245,
    rotor_inductance=0.224,
    magnetizing_inductance=0.224,
    pole_pairs=2,
    inertia=0.015,
    friction=0.0,
    rated=RATED,
)


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("stator_resistance", -1.0, "positive"),
        ("rotor_resistance", 0.0, "positive"),
        ("stator_inductance", float("nan"), "finite"),
        ("rotor_inductance", float("inf"), "finite"),
        ("inertia", "heavy", "number"),
        ("friction", -0.1, "zero or positive"),
        ("pole_pairs", 2.5, "integer"),
        ("pole_pairs", 0, "integer"),
        ("magnetizing_inductance", 0.3, "below stator_inductance"),
    ],
)
def test_invalid_motor_field_is_named(field, value, words):
    with pytest.raises(ParameterError) as info:
        MotorParameters(**{**GOOD, field: value})
    assert field in str(info.value)
    assert words in str(info.value)


def test_magnetizing_above_rotor_inductance_is_rejected():
    with pytest.raises(ParameterError, match="magnetizing_inductance must not exceed rotor"):
        MotorParameters(**{**GOOD, "stator_inductance": 0.3, "magnetizing_inductance": 0.25})


@pytest.mark.parametrize("field", ["power", "voltage", "current", "speed", "frequency"])
def test_invalid_rated_field_is_named(field):
    values = dict(power=2200, voltage=400, current=5, speed=1438, frequency=50)
    values[field] = -3
    with pytest.raises(ParameterError, match=f"rated.{field}"):
        RatedValues(**values)


def test_bad_connection():
    with pytest.raises(ParameterError, match="rated.connection"):
        RatedValues(2200, 400, 5, 1438, 50, connection="zigzag")


def test_derived_values_by_hand():
    m = MotorParameters(**GOOD)
    assert m.leakage_factor == pytest.approx(1 - 0.224**2 / (0.245 * 0.224))
    assert m.rotor_time_constant == pytest.approx(0.224 / 2.1)
    assert m.rated_torque == pytest.approx(2200 / (1438 * 2 * math.pi / 60))
    assert m.synchronous_speed_rpm == pytest.approx(1500)
    assert m.rpm_from_electrical(m.electrical_from_rpm(1234.5)) == pytest.approx(1234.5)
    assert m.electrical_from_rpm(1500) == pytest.approx(2 * math.pi * 50)


def test_pack_slots():
    packed = MotorParameters(**GOOD).pack()
    assert packed.dtype == np.float64
    assert packed[RS] == 3.7 and packed[LM] == 0.224 and packed[POLE_PAIRS] == 2


def test_frozen_and_with_changes():
    m = MotorParameters(**GOOD)
    with pytest.raises(AttributeError):
        m.stator_resistance = 1.0
    hot = m.with_changes(rotor_resistance=2.1 * 1.5)
    assert hot.rotor_resistance == pytest.approx(3.15) and m.rotor_resistance == 2.1
    with pytest.raises(ParameterError, match="rotor_resistanse"):
        m.with_changes(rotor_resistanse=1.0)
    with pytest.raises(ParameterError, match="stator_resistance"):
        m.with_changes(stator_resistance=-1.0)


def test_paper_paper_values_paper_derived(paper_motor):
    # docs/motors.md: sigma = 0.2416, tau_r = 1.434 s, leakage 118.5 mH a side
    assert paper_motor.leakage_factor == pytest.approx(0.2416, abs=5e-5)
    assert paper_motor.rotor_time_constant == pytest.approx(1.434, abs=5e-4)
    assert paper_motor.stator_leakage_inductance == pytest.approx(0.1185, abs=5e-5)
