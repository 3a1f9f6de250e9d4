"""Double-update PWM: the halves of the carrier (imekf.inverter.svm.half_carrier_segments)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.inverter import svm

U_DC = 540.0


def _segments(fn, *args):
    d, a, b = (np.zeros(svm.MAX_SWITCHED_SEGMENTS) for _ in range(3))
    n = fn(*args, d, a, b)
    return d[:n].copy(), a[:n].copy(), b[:n].copy()


duty = st.floats(0.0, 1.0)
current = st.floats(-10.0, 10.0)


@given(duty, duty, duty, current, current, st.floats(0.0, 4e-6))
def test_the_two_halves_are_the_full_carrier_period(d_a, d_b, d_c, i_a, i_b, dead):
    half = 100e-6
    i_c = -i_a - i_b
    full = _segments(svm.switched_segments, d_a, d_b, d_c, U_DC, dead, i_a, i_b, i_c,
                     2 * half)
    rising = _segments(svm.half_carrier_segments, d_a, d_b, d_c, U_DC, dead, i_a, i_b, i_c,
                       half, False)
    falling = _segments(svm.half_carrier_segments, d_a, d_b, d_c, U_DC, dead, i_a, i_b, i_c,
                        half, True)
    for part in (rising, falling):
        assert part[0].sum() == pytest.approx(half, rel=1e-12)
    # volt-seconds: the halves add up to the full period
    for m in (1, 2):
        whole = np.dot(full[0], full[m])
        halves = np.dot(rising[0], rising[m]) + np.dot(falling[0], falling[m])
        assert halves == pytest.approx(whole, abs=1e-9)


@given(duty, duty, duty)
def test_each_half_averages_to_the_duty_cycles_without_dead_time(d_a, d_b, d_c):
    half = 100e-6
    expected = svm.average_voltage(d_a, d_b, d_c, U_DC)
    for falling in (False, True):
        d, a, b = _segments(svm.half_carrier_segments, d_a, d_b, d_c, U_DC, 0.0, 1.0, 1.0,
                            -2.0, half, falling)
        assert np.dot(d, a) / half == pytest.approx(expected[0], abs=1e-6)
        assert np.dot(d, b) / half == pytest.approx(expected[1], abs=1e-6)


def test_a_leg_is_high_at_the_end_of_the_rising_half_and_the_start_of_the_falling():
    half = 100e-6
    d, a, _ = _segments(svm.half_carrier_segments, 0.3, 0.0, 0.0, U_DC, 0.0, 0.0, 0.0, 0.0,
                        half, False)
    assert a[0] == 0.0 and a[-1] > 0.0 and d[-1] == pytest.approx(0.3 * half)
    d, a, _ = _segments(svm.half_carrier_segments, 0.3, 0.0, 0.0, U_DC, 0.0, 0.0, 0.0, 0.0,
                        half, True)
    assert a[0] > 0.0 and a[-1] == 0.0 and d[0] == pytest.approx(0.3 * half)
