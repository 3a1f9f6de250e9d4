"""The inverter's voltage error (smooth-sign dead time, threshold voltage, on-state
resistance): the switched inverter's average over a PWM period against the formula,
written out here, and the compensation with a model equal to, or other than, the truth."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_inverter_switched import PERIOD, U_DC, time_average

from imekf import frames
from imekf.inverter.config import (
    PEER_SIGN_CURRENT,
    TYPICAL_ON_RESISTANCE,
    TYPICAL_THRESHOLD_VOLTAGE,
)
from imekf.inverter.svm import (
    average_voltage,
    average_voltage_with_errors,
    compensate_dead_time,
    current_sign,
    switched_segments,
)

DEAD_TIME = 2e-6
SHARE = DEAD_TIME / PERIOD
TRUTH = (DEAD_TIME, PEER_SIGN_CURRENT, TYPICAL_THRESHOLD_VOLTAGE, TYPICAL_ON_RESISTANCE)

duty = st.floats(0.0, 1.0)
current = st.floats(-20.0, 20.0)


def clarke(a, b, c):
    """Amplitude-invariant Clarke transform, written out."""
    return (2.0 / 3.0 * (a - 0.5 * (b + c)), (b - c) / math.sqrt(3.0))


def expected_error(i, dead_time, i_c, u_th, r_on, linear=False):
    """e(i) = (u_dc T_d / T + u_th) s(i) + r_on i, V; s the smooth, linear or hard sign."""
    if i_c <= 0:
        s = float(np.sign(i))
    elif linear:
        s = float(np.clip(i / i_c, -1.0, 1.0))
    else:
        s = 2.0 / math.pi * math.atan(i / i_c)
    return (U_DC * dead_time / PERIOD + u_th) * s + r_on * i, s


def expected_pole(d, i, dead_time, i_c, u_th, r_on):
    """A pole's average: u_dc d less the dead time's part (only while the leg switches,
    kept in [0, u_dc]) less the drops."""
    error, s = expected_error(i, dead_time, i_c, u_th, r_on)
    drop = u_th * s + r_on * i
    switched = U_DC * d - (error - drop) if 0.0 < d < 1.0 else U_DC * d
    return min(max(switched, 0.0), U_DC) - drop


def switched(d, i, truth):
    dead_time, i_c, u_th, r_on = truth
    n = 7
    duration, u_alpha, u_beta = np.zeros(n), np.zeros(n), np.zeros(n)
    count = switched_segments(*d, U_DC, dead_time, *i, PERIOD, duration, u_alpha, u_beta,
                              i_c, u_th, r_on)
    return time_average(duration[:count], u_alpha[:count], u_beta[:count])


def outside_the_cut(d, i, dead_time, i_c):
    """Not a leg whose falling edge the switched model cuts at the period's end."""
    return all(current_sign(ix, i_c) >= 0 or dx <= 1.0 - 2.0 * dead_time / PERIOD or dx >= 1
               for dx, ix in zip(d, i, strict=True))


@settings(max_examples=80)
@given(st.tuples(duty, duty, duty), st.tuples(current, current, current),
       st.floats(0.0, 4e-6), st.floats(0.0, 1.0), st.floats(0.0, 3.0), st.floats(0.0, 0.5))
def test_the_switched_average_is_the_averaged_formula(d, i, dead_time, i_c, u_th, r_on):
    """Over a PWM period the switched inverter's segments average to the poles' u_dc d -
    e(i): the averaged inverter with errors, hard (i_c = 0) or smooth sign."""
    assume(outside_the_cut(d, i, dead_time, i_c))
    formula = clarke(*(expected_pole(dx, ix, dead_time, i_c, u_th, r_on)
                       for dx, ix in zip(d, i, strict=True)))
    truth = (dead_time, i_c, u_th, r_on)
    np.testing.assert_allclose(switched(d, i, truth), formula, atol=1e-9 * U_DC)
    np.testing.assert_allclose(average_voltage_with_errors(*d, *i, U_DC, dead_time, PERIOD,
                                                           i_c, u_th, r_on),
                               formula, atol=1e-9 * U_DC)


inner = st.floats(0.1, 0.9)


@settings(max_examples=60)
@given(st.tuples(inner, inner, inner), st.tuples(current, current, current))
def test_a_model_equal_to_the_truth_cancels_the_error(d, i):
    """Smooth sign and device drops: the compensated switched inverter applies the
    commanded average at any current (no band to stay out of), which uncompensated it
    misses by the error."""
    wanted = average_voltage(*d, U_DC)
    compensated = compensate_dead_time(*d, *i, U_DC, *TRUTH[:1], PERIOD, *TRUTH[1:])
    np.testing.assert_allclose(switched(compensated, i, TRUTH), wanted, atol=1e-9 * U_DC)
    missed = np.subtract(switched(d, i, TRUTH), wanted)
    errors = [expected_error(ix, *TRUTH)[0] for ix in i]
    np.testing.assert_allclose(missed, np.negative(clarke(*errors)), atol=1e-9 * U_DC)


@settings(max_examples=60)
@given(st.tuples(inner, inner, inner), st.tuples(current, current, current),
       st.floats(0.0, 1.0), st.floats(0.0, 2e-6), st.booleans())
def test_a_mismatched_model_leaves_the_difference_of_the_errors(d, i, model_i_c,
                                                                 model_dead_time, linear):
    """A hard-, linear- or smooth-sign model without device drops against a plant with
    them: the residual is the Clarke transform of e_model(i) - e_truth(i), phase by
    phase."""
    model = (model_dead_time, model_i_c, 0.0, 0.0)
    compensated = compensate_dead_time(*d, *i, U_DC, model_dead_time, PERIOD, model_i_c,
                                       0.0, 0.0, linear)
    residual = np.subtract(switched(compensated, i, TRUTH), average_voltage(*d, U_DC))
    difference = [expected_error(ix, *model, linear)[0] - expected_error(ix, *TRUTH)[0]
                  for ix in i]
    np.testing.assert_allclose(residual, clarke(*difference), atol=1e-9 * U_DC)


@settings(max_examples=60)
@given(st.tuples(duty, duty, duty), st.tuples(current, current, current))
def test_the_default_model_is_the_linear_zone_exactly(d, i):
    """The drive's default model (2 us, a 0.1 A linear zone, no drops) computes, to the
    last bit, d + (T_d / T) sign~(i) and u_dc (d - (T_d / T) sign~(i)) (legs at 0 or 1
    not switching): the compensation and reconstruction of the shipped scenarios."""
    share = DEAD_TIME / PERIOD
    sign = [min(1.0, max(-1.0, ix / 0.1)) for ix in i]
    model = (U_DC, DEAD_TIME, PERIOD, 0.1, 0.0, 0.0, True)
    assert compensate_dead_time(*d, *i, *model) == tuple(
        min(max(dx + share * sx, 0.0), 1.0) for dx, sx in zip(d, sign, strict=True))
    poles = [U_DC * (dx if dx <= 0 or dx >= 1 else min(max(dx - share * sx, 0.0), 1.0))
             for dx, sx in zip(d, sign, strict=True)]
    assert average_voltage_with_errors(*d, *i, *model) == frames.clarke(*poles)


def test_the_smooth_sign_and_its_hard_limit():
    assert current_sign(PEER_SIGN_CURRENT, PEER_SIGN_CURRENT) == pytest.approx(0.5)
    assert current_sign(-1.0, 0.1) == pytest.approx(-2 / math.pi * math.atan(10.0))
    assert current_sign(1e-3, 1e-9) == pytest.approx(1.0, abs=1e-6)  # i_c -> 0: the sign
    assert current_sign(0.0, 0.0) == 0.0 and current_sign(-1e-9, 0.0) == -1.0
    assert current_sign(0.0, 0.21) == 0.0
    assert current_sign(0.05, 0.1, True) == pytest.approx(0.5)  # the linear zone
    assert current_sign(-3.0, 0.1, True) == -1.0 and current_sign(3.0, 0.1, True) == 1.0


def test_the_drops_reach_legs_that_do_not_switch():
    """A leg held at 0 or 1 has no dead time but its devices still drop u_th + r_on |i|."""
    d, i = (1.0, 0.0, 0.5), (3.0, -2.0, -1.0)
    poles = [U_DC - (1.0 + 0.1 * 3.0), 1.0 + 0.1 * 2.0,
             U_DC * (0.5 + SHARE) + 1.0 + 0.1 * 1.0]
    np.testing.assert_allclose(switched(d, i, (DEAD_TIME, 0.0, 1.0, 0.1)), clarke(*poles),
                               atol=1e-9 * U_DC)
