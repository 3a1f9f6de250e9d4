"""The flux-reference (d-current) injection that makes R_r observable sensorless."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.control import foc
from imekf.control.config import ControllerConfig, LimitsConfig
from imekf.errors import ParameterError
from imekf.inverter.config import InverterConfig
from imekf.motor.motor_file import load_motor

T = 1e-4
PARAMS = load_motor("motulator-2.2kw").pack()


@given(st.floats(0.0, 10.0), st.floats(0.0, 3.0), st.floats(0.1, 50.0))
def test_injection_is_a_sinusoid_from_its_start(t, amplitude, frequency):
    start = 0.4
    value = foc.flux_injection(t, start, amplitude, frequency)
    if t < start or amplitude == 0.0:
        assert value == 0.0
    else:
        assert value == pytest.approx(amplitude * math.sin(2 * math.pi * frequency * (t - start)),
                                      abs=1e-12)
    assert abs(value) <= amplitude


def _settings(injection_amplitude=0.0, injection_frequency=5.0):
    controller = ControllerConfig(current_bandwidth=1256.6, speed_bandwidth=31.4,
                                  flux_reference=0.8, flux_ramp_time=0.3, magnetizing_time=0.4,
                                  flux_injection_amplitude=injection_amplitude,
                                  flux_injection_frequency=injection_frequency,
                                  field_weakening=False)
    return foc.controller_settings(PARAMS, T, InverterConfig(dc_link_voltage=537.0), controller,
                                   LimitsConfig(torque_limit=28.0, current_limit=10.6,
                                                breakdown_factor=0.0))


@pytest.mark.parametrize("t", [0.2, 0.4125, 0.5, 0.61])
def test_foc_adds_the_ripple_to_i_d_reference_after_magnetising(t):
    plain, injected = _settings(), _settings(injection_amplitude=1.0, injection_frequency=2.0)
    refs = []
    for settings in (plain, injected):
        state = foc.make_controller_state()
        out = np.zeros(foc.N_OUTPUTS)
        foc.foc_step(t, T, 100.0, 0.0, 3.0, 1.0, 0.8, 0.1, 100.0, PARAMS, settings, state, out)
        refs.append(out[foc.O_I_D_REF])
    ripple = 0.0 if t < 0.4 else math.sin(2 * math.pi * 2.0 * (t - 0.4))
    assert refs[1] - refs[0] == pytest.approx(ripple, abs=1e-9)


@pytest.mark.parametrize("frequency", [0.0, 5000.0, -1.0])
def test_bad_injection_frequency_is_named(frequency):
    with pytest.raises(ParameterError, match="injection_frequency"):
        _settings(injection_amplitude=1.0, injection_frequency=frequency)


def test_negative_injection_amplitude_is_named():
    with pytest.raises(ParameterError, match="injection_amplitude"):
        _settings(injection_amplitude=-1.0, injection_frequency=2.0)
