"""Tests of the discrete PI controller with anti-windup."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.control.pi import pi_step

# First-order plant y' = (gain * u - y) / time_constant, simulated by forward Euler.
PLANT_GAIN = 2.0
TIME_CONSTANT = 0.05  # s
SAMPLE_PERIOD = 1e-3  # s
KP = 0.5
KI = KP / TIME_CONSTANT  # pole-zero cancellation, 1/s


def plant_step(y: float, u: float) -> float:
    return y + SAMPLE_PERIOD / TIME_CONSTANT * (PLANT_GAIN * u - y)


def naive_pi_step(error, integral, kp, ki, sample_period, output_min, output_max):
    """PI with output saturation but no anti-windup (integrator runs free)."""
    output = min(max(kp * error + integral, output_min), output_max)
    return output, integral + ki * sample_period * error


def test_steady_state_error_vanishes_on_first_order_plant():
    y, integral = 0.0, 0.0
    reference = 1.5  # reachable: needs u = 0.75 within [-1, 1]
    for _ in range(3000):
        u, integral = pi_step(reference - y, integral, KP, KI, SAMPLE_PERIOD, -1.0, 1.0)
        y = plant_step(y, u)
    assert y == pytest.approx(reference, abs=1e-9)
    assert integral == pytest.approx(reference / PLANT_GAIN, abs=1e-9)


def steps_to_leave_saturation(step_function) -> int:
    """Saturate for a long time on an unreachable reference, then lower it."""
    y, integral = 0.0, 0.0
    for _ in range(2000):  # 2 s at an unreachable reference: u stuck at +1
        u, integral = step_function(10.0 - y, integral, KP, KI, SAMPLE_PERIOD, -1.0, 1.0)
        y = plant_step(y, u)
    assert u == 1.0
    for k in range(1, 5000):
        u, integral = step_function(0.5 - y, integral, KP, KI, SAMPLE_PERIOD, -1.0, 1.0)
        y = plant_step(y, u)
        if u < 1.0:
            return k
    return 5000


def test_anti_windup_leaves_saturation_quickly():
    with_anti_windup = steps_to_leave_saturation(pi_step)
    without_anti_windup = steps_to_leave_saturation(naive_pi_step)
    assert with_anti_windup <= 3
    assert without_anti_windup > 100


@settings(deadline=None)
@given(
    st.floats(min_value=-1e3, max_value=1e3),
    st.floats(min_value=-5.0, max_value=5.0),
    st.floats(min_value=0.0, max_value=10.0),
    st.floats(min_value=0.0, max_value=1e3),
)
def test_output_and_integrator_stay_within_limits(error, integral, kp, ki):
    output, new_integral = pi_step(error, integral, kp, ki, 1e-3, -2.0, 3.0)
    assert -2.0 <= output <= 3.0
    assert -2.0 <= new_integral <= 3.0
    if -2.0 < kp * error + integral < 3.0:
        assert output == kp * error + integral


def test_no_integration_into_saturation():
    # saturated high, positive error: the integrator must not grow
    _, integral = pi_step(1.0, 0.9, 1.0, 100.0, 1e-3, -1.0, 1.0)
    assert integral == 0.9
    # integrator at the limit, error of the other sign: integrate normally
    output, integral = pi_step(-0.05, 1.0, 2.0, 100.0, 1e-3, -1.0, 1.0)
    assert output == pytest.approx(0.9)
    assert integral == pytest.approx(1.0 - 100.0 * 1e-3 * 0.05)
    # saturated low, negative error: the integrator must not decrease
    _, integral = pi_step(-1.0, -0.9, 1.0, 100.0, 1e-3, -1.0, 1.0)
    assert integral == -0.9
