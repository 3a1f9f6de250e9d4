"""Tests of the averaged space-vector modulator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.errors import ParameterError
from imekf.inverter.svm import _sort_in_place, average_voltage, duty_cycles, limit_voltage

dc_links = st.floats(min_value=10.0, max_value=1000.0)
angles = st.floats(min_value=-math.pi, max_value=math.pi)
no_deadline = settings(deadline=None)


@no_deadline
@given(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), dc_links)
def test_duty_cycles_are_centred_and_realise_the_limited_line_voltages(u_alpha, u_beta, u_dc):
    """What the final clip to [0, 1] does not give: symmetric SVM splits the
    zero-vector time equally (max d + min d = 1), and the legs' differences are
    the line voltages of the limited reference over u_dc, for any reference."""
    d = duty_cycles(u_alpha, u_beta, u_dc)
    assert all(0.0 <= x <= 1.0 for x in d)
    assert max(d) + min(d) == pytest.approx(1.0, abs=1e-12)
    limited = limit_voltage(u_alpha, u_beta, u_dc)
    u_a, u_b = limited[0], -0.5 * limited[0] + math.sqrt(3.0) / 2.0 * limited[1]
    u_c = -u_a - u_b
    assert (d[0] - d[1]) * u_dc == pytest.approx(u_a - u_b, abs=1e-9 * u_dc)
    assert (d[1] - d[2]) * u_dc == pytest.approx(u_b - u_c, abs=1e-9 * u_dc)


@no_deadline
@given(st.floats(min_value=0.0, max_value=1.0), angles, dc_links)
def test_reference_inside_linear_range_is_reproduced(fraction, angle, u_dc):
    magnitude = fraction * u_dc / math.sqrt(3.0)
    u_alpha, u_beta = magnitude * math.cos(angle), magnitude * math.sin(angle)
    # unchanged (on the circle itself, fraction = 1, a rescaling by 1 may move the last bit)
    assert limit_voltage(u_alpha, u_beta, u_dc) == pytest.approx((u_alpha, u_beta), rel=1e-15,
                                                                 abs=1e-15 * u_dc)
    avg_alpha, avg_beta = average_voltage(*duty_cycles(u_alpha, u_beta, u_dc), u_dc)
    assert avg_alpha == pytest.approx(u_alpha, abs=1e-9 * u_dc)
    assert avg_beta == pytest.approx(u_beta, abs=1e-9 * u_dc)


@no_deadline
@given(st.floats(min_value=1.0001, max_value=100.0), angles, dc_links)
def test_reference_outside_linear_range_is_clamped(factor, angle, u_dc):
    radius = u_dc / math.sqrt(3.0)
    u_alpha, u_beta = factor * radius * math.cos(angle), factor * radius * math.sin(angle)
    avg_alpha, avg_beta = average_voltage(*duty_cycles(u_alpha, u_beta, u_dc), u_dc)
    assert math.hypot(avg_alpha, avg_beta) == pytest.approx(radius, abs=1e-9 * u_dc)
    assert avg_alpha == pytest.approx(radius * math.cos(angle), abs=1e-9 * u_dc)
    assert avg_beta == pytest.approx(radius * math.sin(angle), abs=1e-9 * u_dc)


@no_deadline
@given(st.floats(min_value=0.0, max_value=1.0), st.floats(min_value=0.0, max_value=math.pi / 3))
def test_matches_symmetric_svm_in_first_sector(fraction, angle):
    # Classic sector-1 dwell times of the active vectors 100 and 110, zero
    # vectors 000 and 111 sharing the rest equally.
    u_dc = 600.0
    magnitude = fraction * u_dc / math.sqrt(3.0)
    t1 = math.sqrt(3.0) * magnitude / u_dc * math.sin(math.pi / 3 - angle)
    t2 = math.sqrt(3.0) * magnitude / u_dc * math.sin(angle)
    t0 = 1.0 - t1 - t2
    expected = (t1 + t2 + 0.5 * t0, t2 + 0.5 * t0, 0.5 * t0)
    duties = duty_cycles(magnitude * math.cos(angle), magnitude * math.sin(angle), u_dc)
    assert duties == pytest.approx(expected, abs=1e-12)


def test_zero_reference_gives_half_duty():
    assert duty_cycles(0.0, 0.0, 540.0) == (0.5, 0.5, 0.5)


def test_limit_voltage_keeps_angle():
    u_alpha, u_beta = limit_voltage(300.0, 400.0, 300.0 * math.sqrt(3.0))
    assert u_alpha == pytest.approx(180.0)
    assert u_beta == pytest.approx(240.0)


@pytest.mark.parametrize("u_dc", [0.0, -10.0, float("nan")])
def test_non_positive_dc_link_is_rejected(u_dc):
    with pytest.raises(ParameterError, match="dc_link_voltage"):
        duty_cycles(1.0, 0.0, u_dc)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e-3, 1e-3, allow_nan=False), min_size=1, max_size=9))
def test_the_instants_sort_is_numpy_s(values):
    """The switching instants are sorted in place as np.sort sorts them (ties and signs
    included)."""
    array = np.array(values)
    expected = np.sort(array)
    _sort_in_place(array)
    np.testing.assert_array_equal(array, expected)
