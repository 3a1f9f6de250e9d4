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
    st.floats(min_value=-2.0, max_value=3.0),
    st.floats(min_value=0.0, max_value=10.0),
    st.floats(min_value=0.0, max_value=1e3),
)
def test_output_is_the_clipped_pi_law_and_the_integrator_stops_only_into_saturation(
        error, integral, kp, ki):
    """The documented law (module docstring of control/pi.py), not only its bounds:
    u = clip(kp e + I); I moves by exactly ki T e unless the output is saturated
    and the step points further in, then it holds."""
    T, low, high = 1e-3, -2.0, 3.0
    output, new_integral = pi_step(error, integral, kp, ki, T, low, high)
    unsaturated = kp * error + integral
    assert output == min(max(unsaturated, low), high)
    step = ki * T * error
    if (unsaturated >= high and step > 0) or (unsaturated <= low and step < 0):
        assert new_integral == integral
    else:
        assert new_integral == min(max(integral + step, low), high)


@pytest.mark.parametrize("args, expected", [
    # inside the limits: u = 2 * 0.5 + 1.0 = 2.0, I = 1.0 + 100 * 1e-3 * 0.5 = 1.05
    ((0.5, 1.0, 2.0, 100.0, 1e-3, -2.0, 3.0), (2.0, 1.05)),
    # saturated high (2 * 2 + 1 = 5 > 3), step +0.2 into saturation: u = 3, I holds
    ((2.0, 1.0, 2.0, 100.0, 1e-3, -2.0, 3.0), (3.0, 1.0)),
    # saturated high, error negative (-0.5 * 2 + 5 = 4 > 3 only by an I above the
    # limit): the step -0.05 leads out, I = 5 - 0.05 clipped to 3
    ((-0.5, 5.0, 2.0, 100.0, 1e-3, -2.0, 3.0), (3.0, 3.0)),
    # not saturated (u = 2.9) but the step 1.0 takes I past the limit: I = 3
    ((1.0, 2.9, 0.0, 1000.0, 1e-3, -2.0, 3.0), (2.9, 3.0)),
    # saturated low (-3 * 1 - 1.5 = -4.5 < -2), step -0.3 into it: u = -2, I holds
    ((-3.0, -1.5, 1.0, 100.0, 1e-3, -2.0, 3.0), (-2.0, -1.5)),
])
def test_known_answers(args, expected):
    output, integral = pi_step(*args)
    assert output == pytest.approx(expected[0], abs=1e-15)
    assert integral == pytest.approx(expected[1], abs=1e-15)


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
