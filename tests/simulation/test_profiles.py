"""Tests of the piecewise-linear time profiles."""

import math

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.simulation.profiles import Profile, as_profile, evaluate


def test_constant_ramp_and_steps_evaluate():
    assert Profile.constant(3.0)(np.array([-1.0, 0.0, 5.0])).tolist() == [3.0, 3.0, 3.0]
    ramp = Profile.ramp(1.0, 2.0, 0.0, 100.0)
    assert ramp(0.5) == 0.0 and ramp(1.5) == pytest.approx(50.0) and ramp(9.0) == 100.0
    steps = Profile.steps(1.0, [(0.5, 2.0), (1.0, -3.0)])
    assert steps(0.5) == 1.0  # a step at t: the old value at t itself
    assert steps(0.5000001) == 2.0
    assert steps(2.0) == -3.0
    assert Profile.steps(4.0, []) == Profile.constant(4.0)


def test_compiled_evaluation_gives_value_and_slope():
    ramp = Profile.ramp(1.0, 2.0, 0.0, 100.0)
    times, values = ramp.times_array, ramp.values_array
    assert evaluate(0.0, times, values, 1e-4) == (0.0, 0.0)
    value, slope = evaluate(1.25, times, values, 1e-4)
    assert value == pytest.approx(25.0) and slope == pytest.approx(100.0)
    assert evaluate(3.0, times, values, 1e-4) == (100.0, 0.0)
    assert evaluate(1.25, times, values, 2.0) == (pytest.approx(25.0), 0.0)  # "a step"
    for step_time in (0.5, 3e-4, 0.7):
        steps = Profile.steps(0.0, [(step_time, 10.0)])
        for k in range(10000):  # the drive's sample instants k T never see a slope
            t = k * 1e-4
            value, slope = evaluate(t, steps.times_array, steps.values_array, 1e-4)
            assert slope == 0.0
            assert value == (0.0 if t <= step_time else 10.0)


@pytest.mark.parametrize(
    "times, values, field",
    [
        ((), (), "at least one"),
        ((0.0, 1.0), (1.0,), "profile.values"),
        ((0.0, 0.0, 0.0), (1.0, 2.0, 3.0), "given three times"),
        ((1.0, 0.5), (1.0, 2.0), "must be increasing: entry 1"),
        ((0.0, math.inf), (1.0, 2.0), r"profile.times\[1\]"),
        ((0.0,), (math.nan,), r"profile.values\[0\]"),
        (("a",), (1.0,), "profile.times"),
    ],
)
def test_invalid_profiles_name_the_field(times, values, field):
    with pytest.raises(ParameterError, match=field):
        Profile(times, values)


def test_a_time_given_twice_is_a_step():
    from imekf.simulation.profiles import evaluate

    step = Profile((0.0, 1.0, 1.0, 2.0), (0.0, 0.0, 5.0, 5.0))
    assert step.times == (0.0, 1.0, 1.0, 2.0)  # as written
    nudged = Profile.steps(0.0, [(1.0, 5.0)])  # the step the nextafter way
    assert np.array_equal(step.times_array[1:3], nudged.times_array)
    times, values = step.times_array, step.values_array
    assert evaluate(1.0, times, values, 1e-4) == (0.0, 0.0)  # at the step: the old value
    assert evaluate(1.0 + 1e-9, times, values, 1e-4) == (5.0, 0.0)  # after it, no slope
    assert step(np.array([0.5, 1.0, 1.5])).tolist() == [0.0, 0.0, 5.0]


def test_as_profile_accepts_numbers():
    assert as_profile("load_torque", 2) == Profile.constant(2.0)
    with pytest.raises(ParameterError, match="load_torque"):
        as_profile("load_torque", "fast")
    with pytest.raises(ParameterError, match="speed_reference"):
        as_profile("speed_reference", math.nan)
